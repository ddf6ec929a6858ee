"""Scene-file validation: one message naming the file, the key path and what was expected."""
import textwrap

import pytest

from phongcl import cli
from phongcl.scene import FORMAT, Light, Material, Scene, SceneError, load_scene

GOOD = textwrap.dedent("""
    format = "phongcl/1"
    [gbuffer]
    procedural = "plane"
    width = 16
    height = 12
    [[lights]]
    type = "point"
    position = [0, 2, -3]
    [[lights]]
    type = "spot"
    position = [0, 3, -3]
    direction = [0, -1, 0]
    cutoff = 30
    """)

BAD = [
    # (replace this, with that, key path in the message, words of what was expected)
    ('type = "point"\n', 'type = "point"\ncolour = [1, 1, 1]\n', "lights[0].colour", "no such key"),
    ("cutoff = 30", 'cutoff = "wide"', "lights[1].cutoff", "a finite number"),
    ("cutoff = 30", "cutoff = 95", "lights[1].cutoff", "<= 90"),
    ('position = [0, 2, -3]', 'position = [0, 2, -3]\nattenuation = [1, -0.1, 0]', "lights[0].attenuation",
     "non-negative"),
    ("direction = [0, -1, 0]", "direction = [0, 0, 0]", "lights[1].direction", "non-zero"),
    ('procedural = "plane"', 'path = "missing.exr"', "gbuffer.path", "an existing file"),
    ('format = "phongcl/1"', 'format = "phongcl/9"', "format", "'phongcl/1'"),
    ("[gbuffer]", "[camera]\nfov_y = 200\n[gbuffer]", "camera.fov_y", "< 180"),
    ("width = 16", "width = 16.5", "gbuffer.width", "an integer"),
    ('type = "spot"', 'type = "torch"', "lights[1].type", "one of"),
    ("[gbuffer]", '[shading]\nspecular = "cook"\n[gbuffer]', "shading.specular", "'blinn'"),
    ("cutoff = 30", "cutoff = 30\nflaps = { x = [0, 1] }", "lights[1].flaps", "no such key"),
    ("[gbuffer]", '[fog]\nmode = "linear"\nstart = 5\nend = 2\n[gbuffer]', "fog.end", "> fog.start"),
    ("[gbuffer]", "[[materials]]\nshininess = -1\n[gbuffer]", "materials[0].shininess", "> 0"),
    ('type = "spot"', 'type = ["spot"]', "lights[1].type", "one of"),
    ('position = [0, 2, -3]', 'positon = [0, 2, -3]', "lights[0].positon", "did you mean 'position'?"),
    ('position = [0, 2, -3]', 'position = [1e39, 2, -3]', "lights[0].position[0]", "float32"),
    ("[gbuffer]", "[[materials]]\nshininess = 1e39\n[gbuffer]", "materials[0].shininess", "float32"),
    ("direction = [0, -1, 0]", "direction = [1e-200, 0, 0]", "lights[1].direction", "non-zero"),
    ("width = 16", 'width = 16\nspace = "view"', "gbuffer.space", "applies only to a G-buffer file"),
    ('type = "point"\n', 'type = "point"\nname = "light1_spot"\n', "lights[0].name",
     "the default name of lights[1]"),
    ('type = "point"\n', 'type = "point"\nname = "diffuse"\n', "lights[0].name", "the AOV layers'"),
    ('type = "point"\n', 'type = "point"\nintensity = 1' + "0" * 400 + "\n", "lights[0].intensity", "float32"),
    ("width = 16", "width = 70000", "gbuffer.width", "<= 65536"),
    ("width = 16\nheight = 12", "width = 60000\nheight = 60000", "gbuffer.width", "pixels"),
    # a denormal coefficient is 0 on the device and 1/a0 inf in the reference (it had shaded inf or black)
    ('position = [0, 2, -3]', 'position = [0, 2, -3]\nattenuation = [1e-39, 0, 0]', "lights[0].attenuation",
     "coefficients 0 or at least 1.18e-38"),
    # a NUL byte in a path had raised ValueError (a traceback, exit 1)
    ('type = "point"\nposition = [0, 2, -3]', 'type = "goniometric"\nposition = [0, 2, -3]\nies = "a\\u0000b.ies"',
     "lights[0].ies", "an existing IES file"),
]


def test_an_ies_path_that_loops_is_a_scene_error(tmp_path):
    """A symlink loop had raised RuntimeError from Path.resolve (a traceback, exit 1)."""
    (tmp_path / "loop.ies").symlink_to(tmp_path / "loop.ies")
    text = GOOD.replace('type = "point"\nposition = [0, 2, -3]', 'type = "goniometric"\nposition = [0, 2, -3]\nies = "loop.ies"')
    with pytest.raises(SceneError, match=r"lights\[0\]\.ies: expected an existing IES file"):
        load_scene(write(tmp_path, text))


def test_check_scene_refuses_what_no_file_holds(tmp_path):
    """A Scene made or changed in Python: None for a field whose default is a value, and parts that
    are not the model's classes, are refused with the scene's message (None had been read as the
    default by the check and shaded NaN: intensity, colour, ambient, fog density, shininess; or had
    raised TypeError / AttributeError: cutoff, fov_y, a dict for a light or its flaps, no shading).
    NumPy integers are integers (a gbuffer width of np.int64(32) had been refused)."""
    from dataclasses import replace

    import numpy as np

    from phongcl.scene import Fog, check_scene
    sc = load_scene(write(tmp_path, GOOD))
    point, spot = sc.lights
    refused = {
        "lights[0].intensity: expected a finite number, got None": replace(sc, lights=(replace(point, intensity=None), spot)),
        "lights[0].color: expected an RGB colour": replace(sc, lights=(replace(point, color=None), spot)),
        "lights[1].cutoff: expected a finite number, got None": replace(sc, lights=(point, replace(spot, cutoff=None))),
        "lights[0].type: expected one of": replace(sc, lights=(replace(point, type=None), spot)),
        "shading.ambient: expected an RGB colour": replace(sc, shading=replace(sc.shading, ambient=None)),
        "fog.density: expected a finite number, got None": replace(sc, fog=Fog(mode="exp", density=None)),
        "materials[0].shininess: expected a finite number, got None": replace(sc, materials=(Material(shininess=None),)),
        "camera.fov_y: expected a finite number, got None": replace(sc, camera=replace(sc.camera, fov_y=None),
                                                                   has_camera=True),
        "shading: expected a phongcl Shading, got NoneType": replace(sc, shading=None),
        "lights[0]: expected a phongcl Light, got dict": replace(sc, lights=({"type": "point"},)),
        "lights[1].flaps: expected a phongcl Flaps, got dict": replace(sc, lights=(point, replace(spot, flaps={}))),
        "lights: expected a tuple of Light, got NoneType": replace(sc, lights=None),
    }
    for message, scene in refused.items():
        with pytest.raises(SceneError, match=f"scene.toml: {message}".replace("[", r"\[").replace("]", r"\]")):
            check_scene(scene)
    sized = replace(sc, gbuffer=replace(sc.gbuffer, width=np.int64(32), height=np.int32(8)))
    assert check_scene(sized) is sized


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_good_scene_parses_with_defaults(tmp_path):
    sc = load_scene(write(tmp_path, GOOD))
    assert sc.lights[0] == Light(type="point", position=(0.0, 2.0, -3.0))
    assert sc.lights[1].cutoff == 30.0 and sc.lights[1].softness == 0.0
    assert sc.shading.specular == "blinn" and sc.fog.mode == "none" and sc.materials is None
    assert Material().shininess == 32.0 and FORMAT == "phongcl/1"


@pytest.mark.parametrize("old,new,key,expected", BAD, ids=[b[2] for b in BAD])
def test_bad_scene_message(tmp_path, old, new, key, expected):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(str(path)), message
    assert f": {key}:" in message and expected in message, message


@pytest.mark.parametrize("old,new,key,expected", BAD[:6], ids=[b[2] for b in BAD[:6]])
def test_cli_bad_scene_exits_nonzero_and_writes_nothing(tmp_path, capsys, old, new, key, expected):
    path = write(tmp_path, GOOD.replace(old, new, 1))
    out = tmp_path / "out.png"
    assert cli.main(["shade", str(path), "-o", str(out)]) != 0
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == [path], "no output or temporary file may be left"


def test_not_toml(tmp_path):
    path = write(tmp_path, "this is [not toml")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(path)


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "nope.toml")


def test_matid_beyond_materials_is_reported(tmp_path, device):
    import numpy as np

    import phongcl
    from phongcl.gbuffer import GBufferError, finalize

    sc = load_scene(write(tmp_path, GOOD + "[[materials]]\nkd = [1, 0, 0]\n"))
    gb = finalize(np.zeros((1, 2, 3)) - [0, 0, 3], np.ones((1, 2, 3)), space="world", matid=np.array([[0, 4]]))
    with pytest.raises(GBufferError, match=r"matid has values 0..4 on surface pixels, but .*\.toml defines 1 "
                                           r"material\(s\) \(materials\[0..0\]\): expected \[\[materials\]\] for ids 0..4"):
        phongcl.shade(sc, gb, device=device)
    # without [[materials]] the message says so (it had said the scene defines 1 material, the default)
    bare = load_scene(write(tmp_path, GOOD))
    with pytest.raises(GBufferError, match=r"\.toml has no \[\[materials\]\] \(only the default material 0\): "
                                           r"expected \[\[materials\]\] for ids 0..4"):
        phongcl.shade(bare, gb, device=device)
    negative = finalize(np.zeros((1, 2, 3)) - [0, 0, 3], np.ones((1, 2, 3)), space="world", matid=np.array([[-1, 0]]))
    with pytest.raises(GBufferError, match=r"matid has values -1..0"):
        phongcl.shade(sc, negative, device=device)
    # out-of-range ids on background pixels only (normal 0, alpha 0) are no error: nothing shades them
    normals = np.array([[[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    ids = np.array([[0, -7, 9]], np.int32)
    background = finalize(np.zeros((1, 3, 3)) - [0, 0, 3], normals, space="world", matid=ids, alpha=np.array([[1.0, 0, 0]]))
    for engine in ("fast", "simple"):
        image = phongcl.shade(sc, background, device=device, engine=engine)
        assert image[0, 0, 3] == 1 and not image[0, 1:, 3].any()


def test_scene_defaults_live_in_the_model():
    """The parser knows no default of its own: an empty document gives the dataclass defaults."""
    from phongcl.scene import parse_scene

    sc = parse_scene({"gbuffer": {"procedural": "plane"}})
    assert sc.camera == Scene().camera and sc.shading == Scene().shading


def test_scene_file_that_is_not_text(tmp_path):
    """An EXR given where the scene goes (an easy slip) is reported, not a UnicodeDecodeError."""
    path = tmp_path / "scene.toml"
    path.write_bytes(b"v/1\x01\xb2\x00\x00")
    with pytest.raises(SceneError, match="expected UTF-8 TOML text"):
        load_scene(path)


def test_fog_mode_defaults_to_exp_in_a_fog_table_only():
    from phongcl.scene import Fog, parse_scene

    assert parse_scene({"gbuffer": {"procedural": "plane"}}).fog == Fog() and Fog().mode == "none"
    assert parse_scene({"gbuffer": {"procedural": "plane"}, "fog": {"density": 0.2}}).fog.mode == "exp"


def test_unknown_key_without_a_near_name_has_no_hint(tmp_path):
    path = write(tmp_path, GOOD.replace('type = "point"\n', 'type = "point"\nzzz = 1\n', 1))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert "no such key; known keys are" in str(info.value) and "did you mean" not in str(info.value)


def test_camera_errors_come_without_numpy_warnings(tmp_path):
    import warnings

    path = write(tmp_path, GOOD.replace("[gbuffer]", "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, 0]\n[gbuffer]"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SceneError, match="camera.look_at"):
            load_scene(path)


def test_a_scene_without_lights_is_shaded_with_a_warning(tmp_path, capsys):
    text = GOOD[:GOOD.index("[[lights]]")]
    out = tmp_path / "out.exr"
    assert cli.main(["shade", str(write(tmp_path, text)), "-o", str(out)]) == 0 and out.exists()
    assert "no [[lights]]: the image is ambient and emission only" in capsys.readouterr().err


@pytest.mark.parametrize("table, key", [
    ({"mode": "linear", "density": 0.3}, "density"), ({"mode": "exp", "start": 5.0}, "start"),
    ({"mode": "exp2", "end": 3.0}, "end"), ({"mode": "none", "density": 5.0}, "density"),
    ({"mode": "none", "color": [1, 1, 1]}, "color")])
def test_fog_keys_of_another_mode_are_refused(table, key):
    """A [fog] key its mode does not read is an error, as a light's key its kind does not read (a
    linear fog's density had been accepted and ignored)."""
    from phongcl.scene import parse_scene
    with pytest.raises(SceneError, match=rf"fog\.{key}: applies only to fog\.mode"):
        parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"}, "fog": table})


@pytest.mark.parametrize("key, value", [("sensor_width", 36.0), ("sensor_height", 10.0), ("sensor_fit", "VERTICAL")])
def test_sensor_keys_without_a_focal_length_are_refused(key, value):
    from phongcl.scene import parse_scene
    with pytest.raises(SceneError, match=rf"camera\.{key}: applies only with camera\.focal_length"):
        parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"}, "camera": {key: value}})
    parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"}, "camera": {key: value, "focal_length": 50.0}})


def test_a_scene_file_with_a_utf8_bom_reads(tmp_path):
    """Windows editors write a BOM before UTF-8 text; it had been 'not valid TOML' at line 1."""
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + f'format = "{FORMAT}"\n[gbuffer]\nprocedural = "plane"\n'.encode())
    assert load_scene(path).gbuffer.procedural == "plane"


@pytest.mark.parametrize("camera, key", [({"focal_length": 1e-300}, "focal_length"), ({"fov_y": 1e-300}, "fov_y")])
def test_a_field_of_view_float32_rays_cannot_hold_is_refused(camera, key):
    """A focal length of 1e-300 had overflowed the rays (a blank image, a NumPy warning)."""
    from phongcl.scene import parse_scene
    with pytest.raises(SceneError, match=rf"camera\.{key}: expected a"):
        parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"}, "camera": camera})


def test_a_huge_value_is_not_echoed_whole():
    from phongcl.scene import parse_scene
    with pytest.raises(SceneError) as info:
        parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"},
                     "materials": [{"shininess": -int("9" * 400)}]})
    assert "materials[0].shininess" in str(info.value) and "(401 characters)" in str(info.value)
    assert len(str(info.value)) < 300


def test_the_field_of_view_check_reads_the_sensor_dimension_the_fit_uses():
    from phongcl.scene import parse_scene
    parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"},
                 "camera": {"focal_length": 50.0, "sensor_fit": "HORIZONTAL", "sensor_height": 1e-5}})
    with pytest.raises(SceneError, match="sensor_height / \\(2 focal_length\\)"):
        parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"},
                     "camera": {"focal_length": 50.0, "sensor_fit": "VERTICAL", "sensor_height": 1e-5}})


def test_the_field_of_view_message_states_a_bound_it_accepts():
    """The stated limits are rounded inwards (179.9999 had been refused by a message saying 179.9999)."""
    import re

    from phongcl.scene import parse_scene
    with pytest.raises(SceneError) as info:
        parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"}, "camera": {"fov_y": 179.9999}})
    low, high = (float(v) for v in re.search(r"from ([\d.]+) to ([\d.]+) degrees", str(info.value)).groups())
    for fov in (low, high):
        parse_scene({"format": FORMAT, "gbuffer": {"procedural": "plane"}, "camera": {"fov_y": fov}})
