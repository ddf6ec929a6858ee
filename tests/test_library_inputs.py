"""Inputs a library user builds in Python (a GBuffer, a Scene changed with dataclasses.replace,
device buffers): checked as the files' are, instead of crashing the kernels or shading garbage."""
import re
from dataclasses import replace

import numpy as np
import pyopencl as cl
import pytest

import phongcl
from phongcl.gbuffer import GBufferError
from phongcl.scene import Light, Material, SceneError, parse_scene
from testscenes import LIGHTS, scene, synthetic_gbuffer


@pytest.fixture(scope="module")
def ids_scene():
    return scene(LIGHTS["point"], materials=[{"kd": [0.2, 0.5, 0.8]}, {"kd": [0.9, 0.1, 0.1], "ks": [0.4] * 3}] * 2)


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int64, np.uint8])
@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_material_ids_of_any_number_type_shade_as_int32(device, ids_scene, dtype, engine):
    """float32 ids (as EXR files store them) had been uploaded as int32 bytes: the readable kernel
    read past the material table (a segfault); int64 ones gave a wrong image."""
    gb = synthetic_gbuffer(matid=True)
    want = phongcl.shade(ids_scene, gb, device=device, engine=engine)
    np.testing.assert_allclose(want, phongcl.reference.shade(ids_scene, gb), rtol=1e-4, atol=1e-4)   # the baseline
    got = phongcl.shade(ids_scene, replace(gb, matid=gb.matid.astype(dtype)), device=device, engine=engine)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_passes_of_another_size_or_type_are_refused(device, engine):
    sc = scene(LIGHTS["point"])
    gb = synthetic_gbuffer(albedo=True)
    for change, fragment in ((dict(position=np.zeros((1, 1, 3), np.float32)), "pass position has shape (1, 1, 3)"),
                             (dict(albedo=gb.albedo[:, :-1]), "pass albedo has shape"),
                             (dict(alpha=gb.alpha.astype(bool).astype(object)), "pass alpha has dtype object"),
                             (dict(matid=np.full(gb.shape, 2.0**40)), "pass matid has values"),
                             (dict(normal=gb.normal[..., :2]), "pass normal has shape")):
        with pytest.raises(GBufferError, match=re.escape(f"synthetic: {fragment}")):
            phongcl.shade(sc, replace(gb, **change), device=device, engine=engine)


def _three_pixels(alpha, normal_z=(1.0, 1.0, 1.0), **passes):
    """Three pixels of a plane at z = -5 facing the camera, the given coverage (and N.z) per pixel."""
    from phongcl.gbuffer import GBuffer
    position = np.float32([[[0, 0, -5], [1, 0, -5], [0, 1, -5]]])
    normal = np.zeros((1, 3, 3), np.float32)
    normal[0, :, 2] = normal_z
    return GBuffer(position=position, normal=normal, alpha=np.float32([alpha]), source="hand-made", **passes)


BACKGROUND = (0.2, 0.3, 0.4)
SUN = parse_scene({"format": "phongcl/1", "gbuffer": {"procedural": "plane"}, "shading": {"background": BACKGROUND},
                   "lights": [{"type": "directional", "direction": [0, 0, -1]}]})


@pytest.mark.parametrize("engine", ["fast", "simple"])
@pytest.mark.parametrize("case", ["alpha 0 with a normal", "alpha 1 without one", "wild id where alpha is 0",
                                  "NaN albedo"])
def test_a_hand_made_gbuffer_gets_the_files_background_rule(device, engine, case):
    """The middle pixel is background whichever pass says so (alpha 0, N = 0, a NaN), in both engines
    and the reference alike: background colour, alpha 0. Before, the kernels (N = 0 the one test)
    shaded an alpha-0 pixel with a normal, reading its unchecked material id past the table (garbage,
    or a segfault for 10^8), while the reference left it background; N = 0 with alpha 1 was
    ambient in the reference. The caller's arrays are left as they were."""
    passes = {}
    alpha, normal_z = [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]
    if case == "alpha 1 without one":
        normal_z[1] = 0.0
    else:
        alpha[1] = 0.0
    if case == "wild id where alpha is 0":
        passes["matid"] = np.int32([[0, 100_000_000, 0]])
    if case == "NaN albedo":
        alpha[1] = 1.0
        passes["albedo"] = np.float32([[[0.5] * 3, [np.nan] * 3, [0.5] * 3]])
    gb = _three_pixels(alpha, normal_z, **passes)
    before = {name: np.copy(getattr(gb, name)) for name in ("normal", "alpha")}
    got = phongcl.shade(SUN, gb, device=device, engine=engine)
    expected = phongcl.reference.shade(SUN, phongcl.gbuffer.check_gbuffer(gb))
    np.testing.assert_allclose(got[0, 1], [*BACKGROUND, 0.0], atol=1e-7)
    np.testing.assert_allclose(expected[0, 1], [*BACKGROUND, 0.0], atol=1e-7)
    np.testing.assert_allclose(got[0, [0, 2]], expected[0, [0, 2]], rtol=1e-4)   # the others: shaded
    assert (expected[0, [0, 2], 3] == 1).all()
    for name, array in before.items():
        np.testing.assert_array_equal(getattr(gb, name), array)


def test_check_gbuffer_checks_a_gbuffer_once_per_set_of_passes():
    """A clean GBuffer comes back as itself (and again without a new check); assigning a new pass
    makes the next call check again."""
    from phongcl.gbuffer import check_gbuffer
    gb = _three_pixels([1.0, 1.0, 1.0])
    assert check_gbuffer(gb) is gb and check_gbuffer(gb) is gb
    gb.alpha[0, 1] = 0.0                                       # changed in place, then a new GBuffer:
    fresh = check_gbuffer(replace(gb, source="another name"))     # checked afresh, the pixel made background
    assert not fresh.normal[0, 1].any()
    gb.alpha[0, 1] = 1.0
    with_float64 = replace(gb, position=gb.position.astype(np.float64))
    converted = check_gbuffer(with_float64)
    assert converted is not with_float64 and check_gbuffer(converted) is converted   # kept: checked once
    gb.alpha = np.float32([[1.0, 0.0, 1.0]])                   # the middle pixel's normal now disagrees
    fixed = check_gbuffer(gb)
    assert fixed is not gb and not fixed.normal[0, 1].any() and fixed.alpha[0, 1] == 0


def test_float64_passes_shade_as_float32(device):
    sc = scene(LIGHTS["spot"])
    gb = synthetic_gbuffer(albedo=True)
    wide = replace(gb, position=gb.position.astype(np.float64), normal=gb.normal.astype(np.float64),
                   albedo=gb.albedo.astype(np.float64))
    np.testing.assert_array_equal(phongcl.shade(sc, wide, device=device), phongcl.shade(sc, gb, device=device))
    np.testing.assert_allclose(phongcl.shade(sc, wide, device=device), phongcl.reference.shade(sc, gb),
                               rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("change,fragment", [
    (lambda s: replace(s, shading=replace(s.shading, specular="Phong")), "shading.specular: expected one of"),
    (lambda s: replace(s, shading=replace(s.shading, viewer="far")), "shading.viewer: expected one of"),
    (lambda s: replace(s, shading=replace(s.shading, pow="bogus")), "shading.pow: expected one of"),
    (lambda s: replace(s, shading=replace(s.shading, engine="gpu")), "shading.engine: expected one of"),
    (lambda s: replace(s, materials=(Material(shininess=0.0),)), "materials[0].shininess: expected a value > 0"),
    (lambda s: replace(s, lights=(replace(s.lights[0], type="Point"),)), "lights[0].type: expected one of"),
    (lambda s: replace(s, lights=(Light(type="spot", cutoff=10.0, softness=20.0),)),
     "lights[0].softness: expected at most the cone half-angle"),
    (lambda s: replace(s, lights=(Light(color=(-1.0, 0.0, 0.0)),)), "lights[0].color: expected non-negative"),
    (lambda s: replace(s, fog=replace(s.fog, mode="Exp")), "fog.mode: expected one of")])
def test_a_scene_changed_with_replace_is_checked_as_a_file_is(device, change, fragment):
    """dataclasses.replace runs no checks: 'Phong' had been Blinn in the kernels and Phong in the
    reference, shininess 0 a ZeroDivisionError, a softness past the cutoff two engines' disagreement."""
    bad = change(scene(LIGHTS["point"]))
    with pytest.raises(SceneError, match=re.escape(f"<scene>: {fragment}")):
        phongcl.shade(bad, synthetic_gbuffer(), device=device)


def test_a_changed_scene_shades_as_the_same_scene_file(device):
    """What a relighting loop does: replace() of lights and materials, NumPy numbers included, gives
    the image of the same values parsed from a file's table."""
    base = scene(LIGHTS["point"])
    moved = replace(base, lights=(replace(base.lights[0], position=np.array([0.5, 1.0, 0.5]),
                                          intensity=np.float32(2.5)),))
    light = dict(LIGHTS["point"][0], position=(0.5, 1.0, 0.5), intensity=np.float32(2.5))   # tuple, NumPy scalar
    same = scene([light])
    gb = synthetic_gbuffer()
    np.testing.assert_array_equal(phongcl.shade(moved, gb, device=device), phongcl.shade(same, gb, device=device))


def test_shade_arguments_that_cannot_apply_are_refused(device):
    sc = scene(LIGHTS["point"])
    gb = synthetic_gbuffer()
    with pytest.raises(SceneError, match="shade: engine: expected one of 'auto', 'fast', 'simple', got 'gpu'"):
        phongcl.shade(sc, gb, device=device, engine="gpu")
    with pytest.raises(ValueError, match="size applies to the G-buffer shade loads"):
        phongcl.shade(sc, gb, device=device, size=(8, 8))
    with pytest.raises(ValueError, match="colour_options apply to an output space"):
        phongcl.shade(sc, gb, device=device, colour_options={"exposure": 1.0})
    for size in ((0, 0), (70000, 2), (8.5, 4)):
        with pytest.raises(GBufferError, match="size: expected"):
            phongcl.shade(sc, device=device, size=size)
    with pytest.raises(SceneError, match="expected a phongcl Scene"):
        phongcl.shade({"lights": []}, gb, device=device)


def test_a_reused_stats_object_reports_this_calls_engine(device):
    from phongcl.shading import ShadeStats
    stats = ShadeStats()
    gb = synthetic_gbuffer()
    phongcl.shade(scene(LIGHTS["point"], pow="pow"), gb, device=device, stats=stats)      # auto: the readable one
    assert stats.engine == "simple" and stats.fallback
    phongcl.shade(scene(LIGHTS["point"]), gb, device=device, stats=stats)
    assert stats.engine == "fast" and stats.fallback is None


def test_converter_refuses_buffers_too_small_or_the_same(device):
    """n_pixels beyond the buffers had the kernel write past them (a segfault)."""
    from phongcl.colour import Converter
    from phongcl.runtime import get_runtime
    rt = get_runtime(device)
    conv = Converter("rgb", "hsv", alpha=True, device=rt)
    a = cl.Buffer(rt.context, cl.mem_flags.READ_WRITE, 16 * 16)
    b = cl.Buffer(rt.context, cl.mem_flags.READ_WRITE, 16 * 16)
    with pytest.raises(ValueError, match="10000000 pixels need 160000000 bytes in"):
        conv(a, b, 10_000_000)
    with pytest.raises(ValueError, match="must be different buffers"):
        conv(a, a, 16)
    conv(a, b, 16).wait()


def test_write_output_never_overwrites_the_g_buffer_file(tmp_path, device):
    import shutil

    from phongcl.compositing import render, write_output
    from phongcl.images import OutputError
    shutil.copy("scenes/blender_cycles_suzanne_640x360.exr", tmp_path / "g.exr")
    sc = parse_scene({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
                      "gbuffer": {"path": "g.exr"}, "materials": [{}] * 5,
                      "lights": [{"type": "point", "position": [0, 2, 2]}]},
                     tmp_path / "s.toml")
    gb = phongcl.load_gbuffer(sc, device=device)
    before = (tmp_path / "g.exr").read_bytes()
    with pytest.raises(OutputError, match="refusing to overwrite an input file"):
        write_output(tmp_path / "g.exr", render(sc, gb, device=device), scene=sc, gbuffer=gb)
    assert (tmp_path / "g.exr").read_bytes() == before


def test_photometry_tables_are_read_only():
    """The even grid and device table are cached per Photometry: a table changed in place had shaded
    with the fast kernel's stale copy."""
    from phongcl import ies
    p = ies.photometry_from_table([0, 45, 90], [0], [[100, 50, 0]])
    with pytest.raises(ValueError, match="read-only"):
        p.candela *= 3


def test_a_blank_device_name_is_refused(monkeypatch):
    from phongcl.runtime import DeviceError, select_device
    monkeypatch.setenv("PHONGCL_DEVICE", " ")
    with pytest.raises(DeviceError, match="expected a device index or a part of its name"):
        select_device()


def test_parse_scene_takes_python_sequences_and_numpy_values():
    """Notebook code: tuples, 1-D arrays, a 4 x 4 matrix array and NumPy scalars, as lists and floats."""
    m = np.eye(4)
    m[:3, 3] = (0.0, 1.0, 5.0)
    sc = parse_scene({"camera": {"matrix": m}, "gbuffer": {"procedural": "plane"},
                      "lights": [{"type": "point", "position": np.array([0.0, 2.0, 1.0]),
                                  "color": (1.0, np.float32(0.5), 0.25), "intensity": np.float64(3.0)}]})
    assert sc.camera.matrix == tuple(m.ravel())
    assert sc.lights[0].position == (0.0, 2.0, 1.0) and sc.lights[0].color == (1.0, 0.5, 0.25)
    with pytest.raises(SceneError, match=r"lights\[0\]\.position: expected a 3-vector"):
        parse_scene({"gbuffer": {"procedural": "plane"}, "lights": [{"type": "point", "position": (1.0, 2.0)}]})


def test_light_colour_times_intensity_must_be_a_float32():
    """Each within float32 but their product not: the kernels' I_l had been inf (inf / NaN pixels)."""
    with pytest.raises(SceneError, match=r"lights\[0\]\.intensity: expected color x intensity within float32"):
        parse_scene({"gbuffer": {"procedural": "plane"},
                     "lights": [{"type": "point", "color": [1e20, 1, 1], "intensity": 1e20}]})


def test_checked_scenes_keep_camera_replacements_and_loaded_tables(tmp_path, monkeypatch, device):
    """What check_scene must not refuse or redo: a camera matrix or focal length replacing the file's
    position/look_at or fov_y (flat, 4 x 4 array, nested tuples); a goniometric light whose IES file
    is gone since it was read (its table is loaded); a Python-made Light: a Warn light aimed down
    with the default up takes a file's orientation, a goniometric one with only a distribution gets
    its table."""
    import shutil

    from phongcl.scene import check_scene, load_scene
    gb = synthetic_gbuffer()
    base = load_scene("scenes/spheres.toml")
    m = base.camera.world_from_camera()
    for matrix in (tuple(m.ravel()), m, tuple(map(tuple, m))):
        phongcl.shade(replace(base, camera=replace(base.camera, matrix=matrix)), gb, device=device)
    phongcl.shade(replace(base, camera=replace(base.camera, focal_length=35.0)), gb, device=device)

    shutil.copytree("scenes/ies", tmp_path / "ies")
    shutil.copy("scenes/goniometric.toml", tmp_path / "g.toml")
    gonio = load_scene(tmp_path / "g.toml")
    shutil.rmtree(tmp_path / "ies")
    checked = check_scene(gonio.with_overrides(specular="phong"))
    assert [l.photometry for l in checked.lights] == [l.photometry for l in gonio.lights]

    table = {"vertical": [0.0, 45.0, 90.0], "horizontal": [0.0], "candela": [[10.0, 5.0, 0.0]]}
    made = replace(base, lights=(Light(type="warn", position=(0.0, 3.0, -4.0), direction=(0.0, -1.0, 0.0)),
                                 Light(type="goniometric", position=(0.0, 3.0, -4.0), direction=(0.0, -1.0, 0.0),
                                       distribution=parse_scene({"gbuffer": {"procedural": "plane"}, "lights": [
                                           {"type": "goniometric", "distribution": table}]}).lights[0].distribution)))
    checked = check_scene(made)
    assert checked.lights[0].up == (0.0, 0.0, -1.0) and checked.lights[1].photometry is not None
    assert check_scene(made) is checked                              # once per object
    image = phongcl.shade(made, gb, device=device)
    np.testing.assert_allclose(image, phongcl.reference.shade(checked, gb), atol=1e-4, rtol=1e-4)


def test_array_like_passes_are_taken_as_arrays(device):
    """A list pass (a notebook's) is an array of that shape, not 'shape (4, 6), expected (4, 6)'."""
    sc = scene(LIGHTS["point"])
    gb = synthetic_gbuffer()
    listed = replace(gb, alpha=gb.alpha.tolist(), matid=None)
    np.testing.assert_array_equal(phongcl.shade(sc, listed, device=device), phongcl.shade(sc, gb, device=device))


def test_a_python_made_goniometric_light_is_inverse_square(device):
    """Light(type="goniometric") without attenuation gets the kind's default [0, 0, 1], as a file's
    light does (it had been [1, 0, 0]: 16x too bright at 4 units); one given explicitly is kept."""
    from phongcl.scene import Distribution, check_scene
    table = Distribution(vertical=(0.0, 90.0), horizontal=(0.0,), candela=((100.0, 100.0),))
    made = Light(type="goniometric", position=(0.0, 0.0, -1.0), direction=(0.0, 0.0, -1.0), up=(0.0, 1.0, 0.0),
                 distribution=table)
    assert made.attenuation == (0.0, 0.0, 1.0)
    assert Light(type="goniometric", attenuation=(1.0, 0.0, 0.0)).attenuation == (1.0, 0.0, 0.0)
    assert Light(type="point").attenuation == (1.0, 0.0, 0.0)
    sc = parse_scene({"format": "phongcl/1", "gbuffer": {"procedural": "plane"}, "shading": {"ambient": [0, 0, 0]},
                      "materials": [{"kd": [1, 1, 1], "ks": [0, 0, 0]}],
                      "lights": [{"type": "point", "position": [0, 0, -1]}]})
    sc = check_scene(replace(sc, lights=(made,)))
    assert sc.lights[0].attenuation == (0.0, 0.0, 1.0)
    gb = _three_pixels([1.0, 1.0, 1.0])                      # P (0, 0, -5): 4 units straight below the light
    got = phongcl.shade(sc, gb, device=device)
    np.testing.assert_allclose(got[0, 0, :3], 100.0 / 16.0, rtol=1e-4)   # E = I / d^2, N.L = 1, kd = 1


@pytest.mark.parametrize("engine", ["fast", "simple"])
@pytest.mark.parametrize("length", [1e-25, 1e20])
def test_normals_of_any_finite_nonzero_length_shade_as_unit_ones(device, engine, length):
    """A hand-made normal of length 1e20 or 1e-25 is renormalised (the kernels' float32 |N|^2 had
    overflowed to N = 0, shading ambient only, or flushed to background)."""
    gb = _three_pixels([1.0, 1.0, 1.0])
    big = replace(gb, normal=gb.normal * np.float32(length))
    np.testing.assert_allclose(phongcl.shade(SUN, big, device=device, engine=engine),
                               phongcl.reference.shade(SUN, gb), rtol=1e-5)


@pytest.mark.parametrize("name", ["spheres", "plane", "studio"])
def test_procedural_gbuffers_keep_the_background_rule_they_are_marked_with(device, name):
    """procedural() marks its G-buffers checked (check_gbuffer then skips them): the rule would
    indeed change nothing."""
    from phongcl.gbuffer import _apply_background_rule, procedural
    gb = procedural(name, 64, 40, device=device)
    assert gb.hit.any()
    assert _apply_background_rule(gb) is gb                  # the per-pixel look, not the whole-array test


def test_a_light_that_never_gave_attenuation_takes_its_kinds_default():
    """Light's kind default applies to a Light made without attenuation, also through replace(...,
    type=) and after copies, pickles or asdict (the default is one instance); a value written out is
    kept."""
    import copy
    import pickle
    from dataclasses import asdict
    point = Light(type="point")
    for same in (copy.deepcopy(point), pickle.loads(pickle.dumps(point)), Light(**asdict(point))):
        assert replace(same, type="goniometric").attenuation == (0.0, 0.0, 1.0)
    assert replace(point, type="goniometric").attenuation == (0.0, 0.0, 1.0)
    written = Light(type="point", attenuation=(1.0, 0.0, 0.0))
    assert replace(written, type="goniometric").attenuation == (1.0, 0.0, 0.0)
    assert pickle.loads(pickle.dumps(Light(type="goniometric"))).attenuation == (0.0, 0.0, 1.0)


@pytest.mark.parametrize("engine", ["fast", "simple"])
@pytest.mark.parametrize("component", [1e-15, 1e-16, 1e-17, 9e-19])
def test_short_normals_the_fast_kernels_rsqrt_cannot_take_are_renormalised(device, engine, component):
    """The fast kernel's rsqrt_accurate needs |N|^2 >= 1e-30: hand-made normals with components of
    1e-16 .. 9e-19 had been mis-shaded by up to 1.45 (the host renormalised below 1e-18 only)."""
    gb = _three_pixels([1.0, 1.0, 1.0])
    short = replace(gb, normal=np.full_like(gb.normal, np.float32(component)))
    unit = replace(gb, normal=np.full_like(gb.normal, np.float32(1 / np.sqrt(3))))
    np.testing.assert_allclose(phongcl.shade(SUN, short, device=device, engine=engine),
                               phongcl.reference.shade(SUN, unit), rtol=1e-5, atol=1e-6)


def test_negative_alpha_on_background_becomes_zero():
    from phongcl.gbuffer import check_gbuffer
    gb = _three_pixels([1.0, -0.5, 1.0], [1.0, 0.0, 1.0])
    assert check_gbuffer(gb).alpha[0, 1] == 0


def test_a_default_attenuation_follows_the_lights_kind_both_ways():
    gonio = Light(type="goniometric")
    assert replace(gonio, type="point").attenuation == (1.0, 0.0, 0.0)
    assert replace(replace(gonio, type="point"), type="goniometric").attenuation == (0.0, 0.0, 1.0)
    assert Light(type="goniometric", attenuation=(1.0, 0.0, 0.0)).attenuation == (1.0, 0.0, 0.0)


def test_a_file_lights_default_attenuation_follows_its_type_as_a_python_ones():
    """A goniometric light parsed without attenuation holds the same kind default as Light(type=
    "goniometric"): replace(type="point") gives [1, 0, 0] for both (the parser's plain (0, 0, 1) had
    stayed inverse square)."""
    sc = parse_scene({"format": "phongcl/1", "gbuffer": {"procedural": "plane"},
                      "lights": [{"type": "goniometric", "distribution": {"vertical": [0, 90], "candela": [[1, 1]]}}]})
    assert sc.lights[0].attenuation == (0.0, 0.0, 1.0)
    assert replace(sc.lights[0], type="point").attenuation == (1.0, 0.0, 0.0)


def test_copies_of_a_gbuffer_are_checked_afresh():
    """The verdict is kept outside the GBuffer: a copy made after its arrays were changed in place is
    checked again, and GBuffer(**vars(gb)) still works."""
    import copy

    from phongcl.gbuffer import GBuffer, check_gbuffer
    gb = _three_pixels([1.0, 1.0, 1.0])
    assert check_gbuffer(gb) is gb
    gb.alpha[0, 1] = 0.0
    assert not check_gbuffer(copy.copy(gb)).normal[0, 1].any()
    assert isinstance(GBuffer(**vars(gb)), GBuffer)


def test_a_gbuffer_like_object_without_weak_references_still_shades(device):
    """The check's verdict is kept by weak reference; an object that has none (a SimpleNamespace
    with a GBuffer's fields) is checked each time instead of failing with TypeError."""
    from types import SimpleNamespace
    gb = _three_pixels([1.0, 1.0, 1.0])
    duck = SimpleNamespace(**vars(gb), shape=gb.shape, hit=gb.hit)
    np.testing.assert_allclose(phongcl.shade(SUN, duck, device=device), phongcl.shade(SUN, gb, device=device))


def test_an_explicit_attenuation_survives_the_scene_check():
    """scene_document writes an attenuation given explicitly, equal to the default or not, so the
    checked scene's light keeps it (a kind default would follow a later change of type)."""
    from phongcl.scene import check_scene, scene_document
    sc = parse_scene({"format": "phongcl/1", "gbuffer": {"procedural": "plane"}, "lights": [{"type": "point"}]})
    sc = replace(sc, lights=(Light(type="point", attenuation=(1.0, 0.0, 0.0)),))
    assert scene_document(sc)["lights"][0]["attenuation"] == [1.0, 0.0, 0.0]
    assert "attenuation" not in scene_document(replace(sc, lights=(Light(type="point"),)))["lights"][0]
    assert check_scene(sc).lights[0].attenuation == (1.0, 0.0, 0.0)
    gonio = parse_scene({"format": "phongcl/1", "gbuffer": {"procedural": "plane"},
                         "lights": [{"type": "goniometric", "attenuation": [0, 0, 1],
                                     "distribution": {"vertical": [0, 90], "candela": [[1, 1]]}}]})
    assert scene_document(gonio)["lights"][0]["attenuation"] == [0.0, 0.0, 1.0]       # given: written
    assert replace(gonio.lights[0], type="point").attenuation == (0.0, 0.0, 1.0)


def test_the_package_loads_its_names_on_first_use():
    """`import phongcl` imports nothing heavy (so Ctrl-C while the command's modules load can be
    answered, phongcl.console) but sets PoCL's environment defaults; every exported name and every
    submodule (phongcl.gbuffer, phongcl.scene, ...) resolves on first use, as from the eager package."""
    import subprocess
    import sys

    code = """
import sys, phongcl
assert "numpy" not in sys.modules and "pyopencl" not in sys.modules, sorted(sys.modules)
for name in phongcl.__all__:
    getattr(phongcl, name)
for name in ("gbuffer", "scene", "runtime", "shading", "images", "layouts", "compositing", "benchmark"):
    assert getattr(phongcl, name).__name__ == "phongcl." + name
from phongcl import shade, load_scene, Scene
assert phongcl.shade is shade and set(phongcl.__all__) <= set(dir(phongcl))
try:
    phongcl.no_such_name
except AttributeError:
    pass
else:
    raise SystemExit("no AttributeError")
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
