"""The procedural G-buffers (kernels/gbuffer.cl) against ray casting written out in float64 NumPy.

The reference below is independent of the kernel: the ray of each pixel centre from the camera's
world-from-camera matrix and tangents, the nearest hit of the layout's spheres (|o + t d - c| = r)
and planes (n.P = w), its point, outward normal (planes: facing the camera) and material id.
"""
import numpy as np
import pytest

import phongcl
from phongcl.gbuffer import procedural_layout
from phongcl.scene import parse_scene

CAMERA = {"position": [0.5, 1.0, 2.0], "look_at": [0.0, -0.5, -8.0], "fov_y": 55.0}


def raycast_reference(name, width, height, camera):
    """(P, N, matid, margin, incidence) per pixel; margin: how far the pixel is from changing what it
    hits (the smallest |disc| / r^2 of a grazed sphere, and the relative gap between the two nearest
    hits); incidence: |cos| between the ray and the plane it hits (1 for spheres and misses), which
    bounds how well t = (w - n.eye) / n.d is conditioned."""
    layout = procedural_layout(name)
    m = camera.world_from_camera()
    tx, ty = camera.tan_half_fov(width, height)
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    dc = np.stack([(2.0 * (i + 0.5) / width - 1.0) * tx, (1.0 - 2.0 * (j + 0.5) / height) * ty,
                   -np.ones(i.shape)], axis=-1)                                   # camera space
    d = dc @ m[:3, :3].T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)                                  # world
    eye = m[:3, 3]
    hits = []                                                                       # (t, N, id) per object
    margin = np.full(i.shape, np.inf)
    for (cx, cy, cz, r), mat in zip(layout.spheres, layout.sphere_mat):
        oc = eye - np.array([cx, cy, cz])
        b = d @ oc
        disc = b * b - (oc @ oc - r * r)
        t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        t = np.where(t > 1e-4, t, np.inf)
        margin = np.minimum(margin, np.abs(disc) / (r * r))
        n = (eye + t[..., None] * d - np.array([cx, cy, cz])) / r
        hits.append((t, n, mat, np.ones(i.shape)))
    for (nx, ny, nz, w), mat in zip(layout.planes, layout.plane_mat):
        normal = np.array([nx, ny, nz])
        denom = d @ normal
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(np.abs(denom) >= 1e-8, (w - normal @ eye) / denom, np.inf)
        t = np.where(t > 1e-4, t, np.inf)
        n = np.where((denom < 0)[..., None], normal, -normal)
        hits.append((t, np.broadcast_to(n, d.shape), mat, np.abs(denom)))
    ts = np.stack([h[0] for h in hits])
    order = np.argsort(ts, axis=0)
    nearest = order[0]
    t_best = np.take_along_axis(ts, order[:1], 0)[0]
    t_next = np.take_along_axis(ts, order[1:2], 0)[0] if len(hits) > 1 else np.full(i.shape, np.inf)
    with np.errstate(invalid="ignore"):
        margin = np.minimum(margin, np.where(np.isfinite(t_next), (t_next - t_best) / t_best, np.inf))
    hit = np.isfinite(t_best)
    P = np.where(hit[..., None], eye + np.where(hit, t_best, 0.0)[..., None] * d, 0.0)
    N = np.zeros(d.shape)
    matid = np.zeros(i.shape, np.int32)
    incidence = np.ones(i.shape)
    for k, (_, n, mat, cosine) in enumerate(hits):
        here = hit & (nearest == k)
        N[here] = n[here]
        matid[here] = mat
        incidence[here] = cosine[here]
    return P, N, matid, margin, incidence


@pytest.mark.parametrize("name, width, height", [("spheres", 96, 64), ("studio", 96, 64), ("plane", 96, 64),
                                                 ("spheres", 37, 21), ("studio", 5, 3)])
def test_procedural_matches_float64_ray_casting(device, name, width, height):
    """Sizes that are and are not multiples of the kernel's 16-pixel packs."""
    camera = parse_scene({"camera": CAMERA, "gbuffer": {"procedural": name}}).camera
    gb = phongcl.procedural(name, width, height, camera, device=device)
    P, N, matid, margin, incidence = raycast_reference(name, width, height, camera)
    clear = margin > 1e-3                         # pixels no float32 rounding can move to another object
    assert clear.mean() > 0.9
    hit = (N != 0).any(-1)
    assert hit[clear].any()
    np.testing.assert_array_equal(gb.matid[clear], matid[clear])
    np.testing.assert_array_equal(gb.hit[clear], hit[clear])
    # float32: P to a few roundings of the distance over the incidence cosine (the ray direction's own
    # rounding; measured <= 6.5e-7 of it; the textbook b^2 - c form of the sphere test gave 1e-5 of
    # the distance where the cosine is 1, see gbuffer.cl), N = (P - c)/r to a few roundings of |P - eye| / r
    distance = np.linalg.norm(P - camera.world_from_camera()[:3, 3], axis=-1)
    assert np.all(np.abs(gb.position - P).max(-1)[clear] <= 2e-6 * distance[clear] / incidence[clear] + 1e-6)
    assert np.all(np.abs(gb.normal - N).max(-1)[clear] <= 3e-5)
    assert np.all(gb.position[~gb.hit] == 0) and np.all(gb.alpha == gb.hit)
