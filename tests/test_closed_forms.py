"""Closed-form cases of the lighting model, on the device (and on the reference, which must agree)."""
import math

import numpy as np
import pytest

import phongcl
from phongcl.gbuffer import finalize
from phongcl.scene import parse_scene

MATTE = {"ka": [0.0, 0.0, 0.0], "kd": [1.0, 1.0, 1.0], "ks": [0.0, 0.0, 0.0], "shininess": 10.0}


def row_gbuffer(points, normals):
    """A 1-row world-space G-buffer with the given surface points and normals."""
    P = np.asarray(points, np.float64)[None]
    N = np.asarray(normals, np.float64)[None]
    return finalize(P, N, space="world")


def make_scene(lights, materials=(MATTE,), ambient=(0.0, 0.0, 0.0), fog=None, **shading):
    data = {"gbuffer": {"procedural": "plane"}, "shading": {"ambient": list(ambient), **shading},
            "materials": [dict(m) for m in materials], "lights": lights}
    if fog:
        data["fog"] = fog
    return parse_scene(data)


def both(scene, gb, device):
    """Kernel and reference RGB."""
    return phongcl.shade(scene, gb, device=device)[..., :3], phongcl.reference.shade(scene, gb)[..., :3]


@pytest.mark.parametrize("viewer", ["local", "infinite"])
@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_head_on_directional_light(device, specular, viewer):
    """V = L = N: I = ka*Ia + kd*I_l + ks*I_l, whatever the shininess."""
    ka, kd, ks, Ia, I = np.array([0.3, 0.2, 0.1]), np.array([0.5, 0.25, 0.125]), np.array([0.2, 0.4, 0.6]), \
        np.array([0.1, 0.2, 0.3]), np.array([0.9, 0.8, 0.7])
    material = {"ka": list(ka), "kd": list(kd), "ks": list(ks), "shininess": 77.0}
    sc = make_scene([{"type": "directional", "direction": [0, 0, -1], "color": list(I)}], [material], list(Ia),
                    specular=specular, viewer=viewer)
    gb = row_gbuffer([[0, 0, -5.0]] * 3, [[0, 0, 1.0]] * 3)
    for rgb in both(sc, gb, device):
        np.testing.assert_allclose(rgb[0], np.tile(ka * Ia + kd * I + ks * I, (3, 1)), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("softness", [0.0, 4.0])
def test_spot_cutoff_edge(device, softness):
    """Just inside the cutoff: cos^a of the angle (times the soft edge); just outside: 0."""
    cutoff, a = 30.0, 5.0
    angles = [cutoff - 0.05, cutoff + 0.05, cutoff - softness - 0.05, 0.0]
    light = {"type": "spot", "position": [0, 0, 0], "direction": [0, 0, -1], "exponent": a, "cutoff": cutoff,
             "softness": softness}
    pts = [[5 * math.sin(math.radians(t)), 0.0, -5 * math.cos(math.radians(t))] for t in angles]
    normals = [[-p for p in pt] for pt in pts]           # facing the light: N.L = 1
    sc = make_scene([light])
    gb = row_gbuffer(pts, normals)
    cos = np.cos(np.radians(angles))
    outer, inner = math.cos(math.radians(cutoff)), math.cos(math.radians(cutoff - softness))
    edge = np.where(cos >= outer, 1.0, 0.0) if softness == 0 else \
        (lambda t: t * t * (3 - 2 * t))(np.clip((cos - outer) / (inner - outer), 0, 1))
    expected = edge * cos ** a
    assert expected[1] == 0.0 and expected[0] > 0.0
    if softness == 0:
        assert expected[0] == pytest.approx(math.cos(math.radians(cutoff - 0.05)) ** a)
    for rgb in both(sc, gb, device):
        np.testing.assert_allclose(rgb[0, :, 0], expected, atol=2e-6, rtol=2e-5)


def test_inverse_square_attenuation(device):
    d = 1.5
    light = {"type": "point", "position": [0, 0, 0], "attenuation": [0.0, 0.0, 1.0], "intensity": 3.0}
    pts = [[0, 0, -d], [0, 0, -2 * d], [0, -2 * d, 0]]
    sc = make_scene([light])
    gb = row_gbuffer(pts, [[0, 0, 1], [0, 0, 1], [0, 1, 0]])
    for rgb in both(sc, gb, device):
        np.testing.assert_allclose(rgb[0, :, 1], [3 / d**2, 3 / (4 * d**2), 3 / (4 * d**2)], rtol=1e-5)


def test_range_cuts_light(device):
    light = {"type": "point", "position": [0, 0, 0], "range": 2.0}
    sc = make_scene([light])
    gb = row_gbuffer([[0, 0, -1.99], [0, 0, -2.01]], [[0, 0, 1]] * 2)
    for rgb in both(sc, gb, device):
        assert rgb[0, 0, 0] == pytest.approx(1.0, rel=1e-6) and rgb[0, 1, 0] == 0.0


@pytest.mark.parametrize("distance", ["radial", "planar"])
def test_exponential_fog_is_exp_minus_kr(device, distance):
    k = 0.13
    glow = {"ka": [0, 0, 0], "kd": [0, 0, 0], "ks": [0, 0, 0], "emission": [1.0, 1.0, 1.0]}
    sc = make_scene([], [glow], fog={"mode": "exp", "density": k, "color": [0, 0, 0], "distance": distance})
    pts = np.array([[0, 0, -1.0], [2, 1, -4.0], [-3, 0.5, -9.0]])
    gb = row_gbuffer(pts, [[0, 0, 1]] * 3)
    r = np.linalg.norm(pts, axis=1) if distance == "radial" else -pts[:, 2]
    for rgb in both(sc, gb, device):
        np.testing.assert_allclose(rgb[0, :, 2], np.exp(-k * r), rtol=2e-6)


def test_warn_light_flaps(device):
    """Outside a flap the Warn light gives exactly 0; inside, cos^c * N.L (no cone edge here)."""
    c = 3.0
    light = {"type": "warn", "position": [0, 0, 0], "direction": [0, 0, -1], "up": [0, 1, 0], "exponent": c,
             "cone": 80.0, "flaps": {"x": [-1.0, 1.0], "y": [-0.5, 2.0]}}
    # Light frame: z = (0,0,-1), y = (0,1,0), x = y cross z = (-1,0,0).
    pts = [[-0.9, 0, -4], [-1.1, 0, -4], [0.9, 0, -4], [1.1, 0, -4], [0, 1.9, -4], [0, -0.6, -4]]
    inside = [True, False, True, False, True, False]
    normals = [[-v for v in p] for p in pts]
    sc = make_scene([light])
    gb = row_gbuffer(pts, normals)
    pts = np.array(pts)
    cos = 4 / np.linalg.norm(pts, axis=1)
    expected = np.where(inside, cos**c, 0.0)
    for rgb in both(sc, gb, device):
        np.testing.assert_allclose(rgb[0, :, 0], expected, rtol=2e-5, atol=0)


def test_two_lights_are_the_sum_of_each(device):
    a = {"type": "point", "position": [1, 2, 0], "color": [1, 0.5, 0.2], "attenuation": [1, 0.1, 0.05]}
    b = {"type": "spot", "position": [-1, 3, -2], "direction": [0.2, -1, -0.4], "cutoff": 40, "exponent": 2}
    shiny = {"ka": [0, 0, 0], "kd": [0.6, 0.5, 0.4], "ks": [0.5, 0.5, 0.5], "shininess": 20.0}
    rng = np.random.default_rng(3)
    pts = np.stack([rng.uniform(-2, 2, 50), rng.uniform(-1, 1, 50), rng.uniform(-6, -2, 50)], -1)
    normals = rng.normal(size=(50, 3)) + [0, 0.5, 1.5]
    gb = row_gbuffer(pts, normals)
    parts = [phongcl.shade(make_scene(ls, [shiny]), gb, device=device)[..., :3] for ls in ([a], [b], [a, b])]
    np.testing.assert_allclose(parts[2], parts[0] + parts[1], rtol=1e-5, atol=1e-7)
    assert np.abs(parts[0]).max() > 0.01 and np.abs(parts[1]).max() > 0.01
    np.testing.assert_allclose(parts[2], phongcl.reference.shade(make_scene([a, b], [shiny]), gb)[..., :3],
                               rtol=1e-4, atol=1e-4)            # and the sum is the model's


@pytest.mark.parametrize("engine", ["fast", "simple"])
@pytest.mark.parametrize("off_degrees", [0.0, 2.0])
def test_blinn_light_shining_straight_at_an_infinite_viewer(device, engine, off_degrees):
    """A directional light toward an infinite viewer (L = -V): H = (L + V)/|L + V| is undefined and
    taken as 0, no highlight, also on a view-space G-buffer, where L + V is a rounding residue
    (~1e-17) after the change of space and was normalised into an arbitrary H (specular 0.38 here).
    2 degrees off (toward N): H is defined, and the specular is the closed form (N.H)^ns."""
    cam = np.array([2.0, 1.0, 4.0])
    toward_cam = cam / np.linalg.norm(cam)                           # world: V of the infinite viewer
    # the view basis of a camera at cam looking at the origin (+Y up): view (x, y, z) -> world
    forward = -toward_cam
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    view_to_world = np.array([right, np.cross(right, forward), -forward])
    N = np.array([[[0.3, -0.4, -0.9]] * 16], np.float32)            # view space: faces away from the eye
    n_world = N[0, 0].astype(np.float64) @ view_to_world
    n_world /= np.linalg.norm(n_world)
    side = n_world - (n_world @ toward_cam) * toward_cam             # N's part across V
    side /= np.linalg.norm(side)
    tilt = math.radians(off_degrees)
    L = math.cos(tilt) * -toward_cam + math.sin(tilt) * side        # world: toward the light
    P = np.tile(np.array([0.0, 0.0, -4.0], np.float32), (1, 16, 1))
    gb = finalize(P, N, space="view", alpha=np.ones((1, 16), np.float32))
    scene = parse_scene({"camera": {"position": cam.tolist(), "look_at": [0, 0, 0]}, "gbuffer": {"procedural": "plane"},
                         "shading": {"specular": "blinn", "viewer": "infinite", "ambient": [0, 0, 0], "engine": engine},
                         "materials": [{"kd": [0, 0, 0], "ks": [1, 1, 1], "shininess": 4.0}],
                         "lights": [{"type": "directional", "direction": (-L).tolist()}]})
    rgb = phongcl.shade(scene, gb, device=device)[..., :3]
    ref = phongcl.reference.shade(scene, gb)[..., :3]
    if off_degrees == 0.0:
        np.testing.assert_array_equal(rgb, 0.0)
        np.testing.assert_array_equal(ref, 0.0)
    else:
        assert n_world @ L > 0                                       # lit
        H = (L + toward_cam) / np.linalg.norm(L + toward_cam)
        expected = (n_world @ H) ** 4.0
        assert expected > 0.03                                       # a real highlight (N.H = 0.47)
        np.testing.assert_allclose(rgb, expected, rtol=1e-4)
        np.testing.assert_allclose(ref, expected, rtol=1e-6)      # its float32 result


@pytest.mark.parametrize("engine", ["fast", "simple"])
@pytest.mark.parametrize("light", [
    {"type": "point", "attenuation": [1.0, 0.0, 0.0]},
    {"type": "point", "attenuation": [0.0, 0.0, 1.0]},                  # inverse square: 1/0 at d = 0
    {"type": "point", "attenuation": [1.0, 0.5, 0.0], "range": 20.0},
    {"type": "spot", "direction": [0.0, 0.0, -1.0], "cutoff": 60.0},
    {"type": "warn", "direction": [0.0, 0.0, -1.0], "cone": 80.0}], ids=["point", "inverse-square", "ranged", "spot", "warn"])
def test_light_on_a_surface_sample_adds_nothing_there(device, engine, light):
    """A light exactly at a pixel's point (d = 0): L is undefined, so the light adds nothing at that
    pixel, and every other pixel is the reference's (the readable kernel had written NaN there, and
    the reference NaN with inverse-square attenuation)."""
    xs = np.linspace(-4.0, 4.0, 9)
    X, Y = np.meshgrid(xs, xs[::-1])
    P = np.stack([X, Y, np.full_like(X, -10.0)], -1)
    N = np.zeros_like(P)
    N[..., 2] = 1.0
    gb = finalize(P, N, space="world")
    scene = make_scene([{**light, "position": [0.0, 0.0, -10.0]}],
                       materials=({"ka": [1, 1, 1], "kd": [0.5, 0.5, 0.5], "ks": [0.5, 0.5, 0.5], "shininess": 8.0},),
                       ambient=(0.1, 0.1, 0.1), engine=engine)
    rgb, ref = both(scene, gb, device)
    assert np.isfinite(rgb).all() and np.isfinite(ref).all()
    np.testing.assert_allclose(rgb[4, 4], 0.1, rtol=1e-6)              # ambient only at the light's pixel
    np.testing.assert_allclose(ref[4, 4], 0.1, rtol=1e-7)               # its float32 result
    np.testing.assert_allclose(rgb, ref, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_unbounded_light_far_away_still_lights(device, engine):
    """A point light with no range 1.1e15 units away (a sun stand-in, constant attenuation): N.L, as
    the reference (the fast kernel had capped range^2 at 1e30 and dropped it)."""
    gb = row_gbuffer([[x, 0.0, -5.0] for x in range(8)], [[0.0, 0.0, 1.0]] * 8)
    scene = make_scene([{"type": "point", "position": [0.0, 8e14, 8e14], "attenuation": [1.0, 0.0, 0.0]}],
                       engine=engine)
    rgb, ref = both(scene, gb, device)
    np.testing.assert_allclose(ref, math.sqrt(0.5), rtol=1e-6)          # N.L = cos 45 degrees
    np.testing.assert_allclose(rgb, ref, rtol=1e-5)
