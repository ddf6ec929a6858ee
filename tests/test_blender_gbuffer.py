"""The real Blender Cycles G-buffer shipped in scenes/ (a copy of ../shared/gbuffers): its passes
must agree with its sidecar camera, and the relighting scene must shade it. Expected numbers are
from the sidecar JSON and README (measured with OpenImageIO by whoever made the file)."""
import json

import numpy as np
import pytest

from phongcl import cli, reference
from phongcl.compositing import render
from phongcl.gbuffer import load_gbuffer, position_from_depth
from phongcl.layouts import read_passes
from phongcl.scene import Camera, GBufferSpec, load_scene
from testscenes import SCENES

EXR = SCENES / "blender_cycles_suzanne_640x360.exr"
SIDECAR = json.loads((SCENES / "blender_cycles_suzanne_640x360.json").read_text())


@pytest.fixture(scope="module")
def passes():
    return read_passes(EXR, GBufferSpec(path=str(EXR)))


def sidecar_camera():
    cam = SIDECAR["camera"]
    return Camera(matrix=tuple(np.ravel(cam["camera_to_world"])), focal_length=cam["focal_length_mm"],
                  sensor_width=cam["sensor_width_mm"], sensor_fit=cam["sensor_fit"])


def test_detected_as_blender_with_mixed_types(passes):
    p, info = passes
    assert info["layout"].name == "blender" and info["layout"].layer == "ViewLayer"
    assert set(p) == {"position", "normal", "depth", "albedo", "specular", "matid", "alpha"}
    assert info["types"]["albedo"] == ("half",) * 3 and info["types"]["depth"] == ("float",)


def test_position_rebuilt_from_planar_depth_agrees_with_the_position_pass(passes):
    p, _ = passes
    hit = p["alpha"] > 0
    rebuilt = position_from_depth(p["depth"].astype(np.float64), sidecar_camera(), "world", "planar")
    err = np.linalg.norm(rebuilt - p["position"], axis=-1)[hit]
    assert err.max() < 1e-3
    radial = position_from_depth(p["depth"].astype(np.float64), sidecar_camera(), "world", "radial")
    assert np.linalg.norm(radial - p["position"], axis=-1)[hit].max() > 0.1   # the depth is not radial


def test_coverage_materials_and_specular_colour():
    scene = load_scene(SCENES / "blender_suzanne.toml")
    gb = load_gbuffer(scene)
    assert int(gb.hit.sum()) == 147747 and int((~gb.hit).sum()) == 82653
    assert gb.meta["faced_viewer"] == 1                           # the sidecar: 1 pixel with N.V < 0
    for m in SIDECAR["materials"]:
        sel = gb.matid == m["index"]
        np.testing.assert_allclose(gb.albedo[sel], np.broadcast_to(m["diffuse_color"], (sel.sum(), 3)), atol=1e-3)
        np.testing.assert_allclose(gb.specular[sel], np.broadcast_to(m["specular_color"], (sel.sum(), 3)), atol=1e-3)
    np.testing.assert_allclose(scene.camera.tan_half_fov(640, 360),
                               (SIDECAR["camera"]["tan_half_fov_x"], SIDECAR["camera"]["tan_half_fov_y"]), rtol=1e-6)


def test_relit_scene_matches_reference_and_aovs_add_up(device):
    scene = load_scene(SCENES / "blender_suzanne.toml")
    gb = load_gbuffer(scene)
    r = render(scene, gb, aovs=True, per_light=True, device=device)
    ref = reference.shade(scene, gb)
    np.testing.assert_allclose(r.beauty[..., :3], ref[..., :3] * gb.alpha[..., None], atol=2e-3, rtol=2e-3)
    np.testing.assert_allclose(sum(r.passes.values()), r.beauty[..., :3], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(sum(r.lights.values()), r.passes["diffuse"] + r.passes["specular"], rtol=1e-5, atol=1e-6)


def test_inspect_the_scene(capsys):
    assert cli.main(["inspect", str(SCENES / "blender_suzanne.toml")]) == 0
    out = capsys.readouterr().out
    assert "coverage: 230400 pixels: 147747 hit (alpha 1), 82653 background, 0 fractional" in out
    assert "normals facing away from the eye (N.V < 0): 1" in out
    assert "material ids on surface pixels: 1: 114412, 2: 10811, 3: 12438, 4: 10086" in out
