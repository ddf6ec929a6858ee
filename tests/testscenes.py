"""Small scenes and synthetic G-buffers built in code for the tests, and where the shipped scenes are."""
from pathlib import Path

import numpy as np

from phongcl import ies
from phongcl.gbuffer import finalize
from phongcl.scene import parse_scene

SCENES = Path(__file__).resolve().parents[1] / "scenes"     # the repository's scenes/ folder

CAMERA = {"position": [1.0, 2.0, 3.0], "look_at": [0.0, 0.0, -5.0], "up": [0.0, 1.0, 0.0], "fov_y": 50.0}

LIGHTS = {
    "directional": [
        {"type": "directional", "direction": [-0.3, -1.0, -0.5], "color": [1.0, 0.9, 0.8], "intensity": 0.7},
        {"type": "directional", "direction": [0.6, -0.2, -1.0], "color": [0.2, 0.4, 1.0]},
    ],
    "point": [
        {"type": "point", "position": [-2.0, 3.0, -3.0], "color": [1.0, 0.5, 0.2], "intensity": 4.0,
         "attenuation": [1.0, 0.2, 0.1]},
        {"type": "point", "position": [2.0, 1.0, -6.0], "color": [0.3, 1.0, 0.4], "intensity": 2.0,
         "attenuation": [0.5, 0.0, 0.3], "range": 4.0},
    ],
    "spot": [
        {"type": "spot", "position": [0.0, 4.0, -4.0], "direction": [0.1, -1.0, -0.2], "color": [1, 1, 1],
         "intensity": 3.0, "exponent": 4.0, "cutoff": 35.0, "attenuation": [1.0, 0.0, 0.05]},
        {"type": "spot", "position": [-3.0, 2.0, -2.0], "direction": [1.0, -0.6, -1.0], "color": [1.0, 0.3, 0.3],
         "intensity": 2.0, "exponent": 0.0, "cutoff": 25.0, "softness": 8.0},
    ],
    "warn": [
        {"type": "warn", "position": [1.0, 4.0, -3.0], "direction": [-0.2, -1.0, -0.3], "up": [0.0, 0.0, -1.0],
         "color": [1.0, 1.0, 0.8], "intensity": 3.0, "exponent": 2.0, "cone": 60.0, "softness": 5.0,
         "flaps": {"x": [-1.5, 1.0], "y": [-2.0, 0.5]}, "attenuation": [1.0, 0.0, 0.05]},
        {"type": "warn", "position": [-2.0, 3.0, -5.0], "direction": [0.5, -1.0, 0.0], "up": [0.0, 1.0, 0.0],
         "color": [0.4, 0.6, 1.0], "intensity": 2.0, "exponent": 7.5, "cone": 40.0,
         "flaps": {"x": [-1.0, 1.0], "z": [0.0, 4.0]}, "flap_softness": 0.4},
    ],
    # inline IES-style tables (phongcl.ies): uneven vertical steps, finer near the beam as files have them,
    # on a quadrant-symmetric file (0-90); and a full 0-180 x 0-360 table with a finite range
    "goniometric": [
        {"type": "goniometric", "position": [0.5, 4.0, -4.0], "direction": [-0.1, -1.0, -0.3],
         "up": [0.0, 0.0, -1.0], "color": [1.0, 0.9, 0.7], "intensity": 0.02,
         "distribution": {
             "vertical": [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0],
             "horizontal": [0.0, 30.0, 60.0, 90.0],
             "candela": ies.sample(lambda g, c: 400.0 * np.cos(np.radians(np.minimum(g, 90.0))) ** 2
                                   * (1.0 + 0.5 * np.sin(np.radians(c)) ** 2),
                                   [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0],
                                   [0.0, 30.0, 60.0, 90.0]).tolist()}},
        {"type": "goniometric", "position": [-2.0, 2.5, -6.0], "direction": [0.6, -0.8, 0.4],
         "up": [0.0, 1.0, 0.0], "color": [0.5, 0.7, 1.0], "intensity": 0.03, "attenuation": [0.5, 0.0, 0.5],
         "range": 6.0,
         "distribution": {
             "vertical": list(range(0, 181, 15)), "horizontal": list(range(0, 361, 45)),
             "candela": ies.sample(lambda g, c: 80.0 * (1.2 + np.sin(np.radians(g + c))),
                                   list(range(0, 181, 15)), list(range(0, 361, 45))).tolist()}},
    ],
}

MATERIALS = [
    {"ka": [0.2, 0.2, 0.2], "kd": [0.8, 0.3, 0.2], "ks": [0.9, 0.9, 0.9], "shininess": 32.0},
    {"ka": [1.0, 1.0, 1.0], "kd": [0.2, 0.6, 0.9], "ks": [0.3, 0.3, 0.3], "shininess": 8.0,
     "emission": [0.05, 0.0, 0.02]},
    {"kd": [0.5, 0.5, 0.5], "ks": [1.0, 0.8, 0.6], "shininess": 200.0},
]

FOGS = {
    "none": None,
    "exp": {"mode": "exp", "density": 0.08, "color": [0.5, 0.6, 0.7]},
    "exp2": {"mode": "exp2", "density": 0.1, "color": [0.2, 0.2, 0.2], "distance": "planar"},
    "linear": {"mode": "linear", "start": 2.0, "end": 12.0, "color": [1.0, 1.0, 1.0]},
}


def scene(lights, *, specular="blinn", viewer="local", fog=None, materials=MATERIALS, camera=CAMERA, **shading):
    data = {"format": "phongcl/1", "camera": dict(camera), "gbuffer": {"procedural": "plane"},
            "shading": {"specular": specular, "viewer": viewer, "ambient": [0.1, 0.12, 0.08], **shading},
            "materials": [dict(m) for m in materials], "lights": [dict(l) for l in lights]}
    if fog is not None:
        data["fog"] = dict(fog)
    return parse_scene(data)


def synthetic_gbuffer(width=40, height=30, *, seed=1, albedo=False, matid=False, n_materials=3,
                      background_fraction=0.15):
    """Random surface points in front of the default test camera, normals mostly facing it, and a
    sprinkling of background pixels (N = 0). World space."""
    rng = np.random.default_rng(seed)
    shape = (height, width)
    P = np.stack([rng.uniform(-4, 4, shape), rng.uniform(-1.5, 2.5, shape), rng.uniform(-9, -1, shape)], -1)
    eye = np.array(CAMERA["position"])
    toward_eye = eye - P
    toward_eye /= np.linalg.norm(toward_eye, axis=-1, keepdims=True)
    N = toward_eye + rng.normal(0, 0.6, P.shape)
    N /= np.linalg.norm(N, axis=-1, keepdims=True)
    N *= rng.uniform(0.5, 1.5, shape)[..., None]            # not unit: the kernel renormalises
    N[rng.random(shape) < background_fraction] = 0.0
    return finalize(P, N, space="world",
                    albedo=rng.uniform(0, 1, P.shape) if albedo else None,
                    matid=rng.integers(0, n_materials, shape) if matid else None,
                    source="synthetic")
