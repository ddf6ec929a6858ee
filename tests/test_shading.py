"""The shading kernel against the NumPy reference over the whole option matrix."""
import numpy as np
import pytest

import phongcl
from phongcl import fast
from phongcl.gbuffer import finalize
from testscenes import FOGS, LIGHTS, scene, synthetic_gbuffer


@pytest.mark.parametrize("engine", ["simple", "fast"])
@pytest.mark.parametrize("material", ["uniform", "albedo+matid"])
@pytest.mark.parametrize("fog", sorted(FOGS))
@pytest.mark.parametrize("kind", sorted(LIGHTS))
@pytest.mark.parametrize("viewer", ["local", "infinite"])
@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_kernel_matches_reference(device, close, specular, viewer, kind, fog, material, engine):
    """Both engines: the readable kernel (shade.cl) and the fast path (shade_fast.cl)."""
    with_passes = material == "albedo+matid"
    sc = scene(LIGHTS[kind], specular=specular, viewer=viewer, fog=FOGS[fog])
    gb = synthetic_gbuffer(albedo=with_passes, matid=with_passes)
    if engine == "fast":
        why_not = fast.unsupported(sc, gb, runtime=device)
        assert why_not is None, why_not
    expected = phongcl.reference.shade(sc, gb)
    actual = phongcl.shade(sc, gb, device=device, engine=engine)
    lit = expected[..., :3] - phongcl.reference.shade(scene([], specular=specular, fog=FOGS[fog]), gb)[..., :3]
    assert np.abs(lit).max() > 1e-3, "the lights must actually reach some pixels"
    close(actual, expected)


@pytest.mark.parametrize("pow_impl", ["pow", "powr", "native_powr", "exp2"])
def test_pow_implementations_match(device, close, pow_impl):
    sc = scene(LIGHTS["point"] + LIGHTS["spot"], pow=pow_impl)
    gb = synthetic_gbuffer(matid=True)
    # native_powr has implementation-defined accuracy: bound it looser, and say so.
    atol = 2e-3 if pow_impl == "native_powr" else 1e-4
    close(phongcl.shade(sc, gb, device=device), phongcl.reference.shade(sc, gb), atol=atol, rtol_above_one=atol)


def test_view_space_gbuffer_shades_like_world_space(device, close):
    """The same surface given in view space (P, N moved by the camera) gives the same image."""
    lights = LIGHTS["spot"] + LIGHTS["warn"] + LIGHTS["directional"]
    sc = scene(lights, fog=FOGS["exp"])
    world = synthetic_gbuffer(matid=True)
    view_from_world = np.linalg.inv(sc.camera.world_from_camera())
    P = world.position @ view_from_world[:3, :3].T + view_from_world[:3, 3]
    N = world.normal @ view_from_world[:3, :3].T
    view = finalize(P, N, space="view", matid=world.matid, alpha=world.alpha)
    expected = phongcl.reference.shade(sc, world)
    close(phongcl.shade(sc, view, device=device), expected)
    close(phongcl.reference.shade(sc, view), expected)


def test_all_kinds_together_on_procedural_studio(device, close):
    lights = [l for kind in LIGHTS.values() for l in kind]
    sc = scene(lights, materials=[{"kd": [0.6, 0.6, 0.6]}] * 3)
    gb = phongcl.procedural("studio", 48, 32, sc.camera, device=device)
    close(phongcl.shade(sc, gb, device=device), phongcl.reference.shade(sc, gb))


def test_background_pixels_get_background_and_zero_alpha(device):
    sc = scene(LIGHTS["point"], background=[0.25, 0.5, 0.75])
    gb = synthetic_gbuffer(background_fraction=0.3)
    out = phongcl.shade(sc, gb, device=device)
    bg = ~gb.hit
    assert bg.sum() > 0
    np.testing.assert_array_equal(out[bg], np.tile([0.25, 0.5, 0.75, 0.0], (bg.sum(), 1)).astype(np.float32))
    np.testing.assert_array_equal(out[~bg][:, 3], 1.0)
