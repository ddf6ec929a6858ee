"""Layout detection by channel name, on small files each test writes in a renderer's naming.

Every check compares what phongcl read with the arrays the test wrote (or a closed form)."""
import math

import numpy as np
import pytest
from gbuffer_files import synthetic, vector, write_exr, write_multipart

from phongcl.gbuffer import GBufferError, read_gbuffer
from phongcl.inspect import inspect_file
from phongcl.layouts import detect, read_passes
from phongcl.scene import Camera, ChannelMap, GBufferSpec, parse_scene

VIEW = GBufferSpec(path="x", space="view")     # synthetic passes are in view space (camera at the origin)
CAM = Camera()                                  # at the origin, looking down -Z, fov_y 60


def blender_channels(d, layer="ViewLayer"):
    ch = {}
    ch.update(vector(f"{layer}.Position", d["P"]))
    ch.update(vector(f"{layer}.Normal", d["N"]))
    ch[f"{layer}.Depth.Z"] = d["depth"]
    ch.update(vector(f"{layer}.DiffCol", d["kd"], "RGB"))
    ch.update(vector(f"{layer}.GlossCol", d["ks"], "RGB"))
    ch[f"{layer}.IndexMA.X"] = d["matid"]
    ch[f"{layer}.IndexOB.X"] = d["matid"]
    ch.update(vector(f"{layer}.Combined", d["kd"], "RGB"))
    ch[f"{layer}.Combined.A"] = d["alpha"]
    return ch


def check_passes(gb, d, *, albedo=True, specular=False, matid=False):
    hit = d["alpha"] > 0
    assert np.array_equal(gb.hit, hit)
    np.testing.assert_allclose(gb.position[hit], d["P"][hit], atol=1e-5)
    np.testing.assert_allclose(gb.normal[hit], d["N"][hit], atol=1e-6)
    if albedo:
        np.testing.assert_allclose(gb.albedo[hit], d["kd"][hit], atol=1e-3)   # half-float tolerance
    if specular:
        np.testing.assert_allclose(gb.specular[hit], d["ks"][hit], atol=1e-3)
    if matid:
        assert np.array_equal(gb.matid[hit], d["matid"][hit].astype(int))


def test_blender_multilayer_with_any_layer_name_and_mixed_types(tmp_path):
    d = synthetic()
    ch = blender_channels(d, layer="RenderLayer")
    types = {n: "half" for n in ch if any(k in n for k in ("DiffCol", "GlossCol", "Combined"))}
    path = write_exr(tmp_path / "b.exr", ch, types=types)
    gb = read_gbuffer(path, VIEW, CAM)
    layout = gb.meta["layout"]
    assert layout.name == "blender" and layout.layer == "RenderLayer"
    assert gb.meta["types"]["albedo"] == ("half",) * 3 and gb.meta["types"]["position"] == ("float",) * 3
    check_passes(gb, d, specular=True, matid=True)


def test_blender_several_view_layers_need_layer(tmp_path):
    a, b = synthetic(seed=1), synthetic(seed=2)
    path = write_exr(tmp_path / "two.exr", {**blender_channels(a, "Front"), **blender_channels(b, "Back")})
    with pytest.raises(GBufferError, match=r"several view layers \(.*Front.*Back|Back.*Front"):
        read_gbuffer(path, VIEW, CAM)
    gb = read_gbuffer(path, GBufferSpec(path="x", space="view", layer="Back"), CAM)
    check_passes(gb, b)
    with pytest.raises(GBufferError, match="no view layer 'Side'"):
        read_gbuffer(path, GBufferSpec(path="x", space="view", layer="Side"), CAM)


@pytest.mark.parametrize("naming", ["arnold_xyz", "arnold_rgb", "nuke_red_green_blue", "lowercase"])
def test_arnold_and_nuke_names(tmp_path, naming):
    d = synthetic()
    comps = {"arnold_xyz": ("X", "Y", "Z"), "arnold_rgb": ("R", "G", "B"),
             "nuke_red_green_blue": ("red", "green", "blue"), "lowercase": ("x", "y", "z")}[naming]
    colour = ("red", "green", "blue") if naming.startswith("nuke") else ("R", "G", "B")
    ch = {**vector("P", d["P"], comps), **vector("N", d["N"], comps)}
    if naming.startswith("nuke"):
        ch.update(vector("albedo", d["kd"], colour))
        ch["depth.Z"] = d["depth"]
        ch["rgba.alpha"] = d["alpha"]
    else:
        ch.update(vector("diffuse_albedo", d["kd"], colour))
        ch["Z"] = d["depth"]
        ch["A"] = d["alpha"]
    ch.update(vector("specular", d["ks"] * 3.0, colour))    # Arnold's specular *lighting*: not ks
    gb = read_gbuffer(write_exr(tmp_path / "a.exr", ch), VIEW, CAM)
    assert gb.meta["layout"].name == "arnold/nuke"
    assert gb.specular is None
    check_passes(gb, d)


def test_canonical_names_take_specular_as_ks(tmp_path):
    d = synthetic()
    ch = {**vector("P", d["P"]), **vector("N", d["N"]), **vector("albedo", d["kd"], "RGB"),
          **vector("specular", d["ks"], "RGB"), "matid": d["matid"], "A": d["alpha"]}
    gb = read_gbuffer(write_exr(tmp_path / "c.exr", ch), VIEW, CAM)
    assert gb.meta["layout"].name == "canonical"
    check_passes(gb, d, specular=True, matid=True)


def test_explicit_channel_table_mitsuba_style(tmp_path):
    d = synthetic()
    ch = {**vector("nn", d["N"]), "dd.y.T": d["depth"], **vector("alb", d["kd"], "RGB"), "si.I": d["matid"],
          "A": d["alpha"], **vector("pp", d["P"])}
    path = write_exr(tmp_path / "m.exr", ch)
    scene = parse_scene({"gbuffer": {"path": "m.exr", "space": "view", "channels": {
        "normal": "nn", "depth": "dd.y.T", "albedo": "alb", "matid": "si.I", "alpha": "A"}}},
        tmp_path / "s.toml")
    gb = read_gbuffer(path, scene.gbuffer, CAM)
    # no position entry: P is rebuilt from planar depth dd.y.T with the camera
    assert set(gb.meta["layout"].explicit) == {"normal", "depth", "albedo", "matid", "alpha"}
    hit = d["alpha"] > 0
    h, w = d["depth"].shape
    t = math.tan(math.radians(30.0))
    i, j = np.meshgrid(np.arange(w), np.arange(h))
    x = (2 * (i + 0.5) / w - 1) * t * w / h
    y = (1 - 2 * (j + 0.5) / h) * t
    expected = np.stack([x, y, -np.ones_like(x)], -1) * d["depth"][..., None]
    np.testing.assert_allclose(gb.position[hit], expected[hit], atol=1e-5)
    np.testing.assert_allclose(gb.normal[hit], d["N"][hit], atol=1e-6)
    assert np.array_equal(gb.matid[hit], d["matid"][hit].astype(int))


def test_explicit_table_overrides_detection_and_takes_lists(tmp_path):
    d = synthetic()
    path = write_exr(tmp_path / "b.exr", blender_channels(d))
    spec = GBufferSpec(path="x", space="view", channels=ChannelMap(
        albedo="ViewLayer.GlossCol", normal=("ViewLayer.Normal.X", "ViewLayer.Normal.Y", "ViewLayer.Normal.Z")))
    gb = read_gbuffer(path, spec, CAM)
    assert gb.meta["layout"].name == "blender" and set(gb.meta["layout"].explicit) == {"albedo", "normal"}
    hit = d["alpha"] > 0
    np.testing.assert_allclose(gb.albedo[hit], d["ks"][hit], atol=1e-6)


def test_explicit_entry_naming_a_missing_channel(tmp_path):
    path = write_exr(tmp_path / "b.exr", blender_channels(synthetic()))
    spec = GBufferSpec(path="x", channels=ChannelMap(normal="nrm"))
    with pytest.raises(GBufferError, match=r"b\.exr: gbuffer\.channels\.normal = 'nrm': expected channels nrm\.X/Y/Z"):
        read_gbuffer(path, spec, CAM)


def test_multipart_exr(tmp_path):
    d = synthetic()
    parts = [("rgba", {"R": d["kd"][..., 0], "G": d["kd"][..., 1], "B": d["kd"][..., 2], "A": d["alpha"]}),
             ("normal", {"R": d["N"][..., 0], "G": d["N"][..., 1], "B": d["N"][..., 2]}),   # same bare names
             ("P", vector("P", d["P"])),
             ("depth", {"Z": d["depth"]})]
    path = write_multipart(tmp_path / "mp.exr", parts)
    passes, info = read_passes(path, VIEW)
    assert info["image"].parts == ["rgba", "normal", "P", "depth"]
    assert info["layout"].passes["normal"] == ("normal.R", "normal.G", "normal.B")
    gb = read_gbuffer(path, VIEW, CAM)
    check_passes(gb, d, albedo=False)


def test_multipart_exr_whose_first_part_names_its_bare_channels(tmp_path, capsys):
    """Parts named by their pass, each with bare R, G, B: the first part's channels are found as
    N.R/G/B too (they had been only R, G, B, and no normal pass was found); inspect lists each
    stored channel once."""
    from phongcl.cli import main
    d = synthetic()
    parts = [("N", {"R": d["N"][..., 0], "G": d["N"][..., 1], "B": d["N"][..., 2]}),
             ("P", {"R": d["P"][..., 0], "G": d["P"][..., 1], "B": d["P"][..., 2]}),
             ("rgba", {"A": d["alpha"]})]
    path = write_multipart(tmp_path / "mp.exr", parts)
    passes, info = read_passes(path, VIEW)
    assert info["layout"].passes["normal"] == ("N.R", "N.G", "N.B")
    assert info["layout"].passes["position"] == ("P.R", "P.G", "P.B")
    gb = read_gbuffer(path, VIEW, CAM)
    check_passes(gb, d, albedo=False)
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "7 channels" in out and "not used" not in out


def test_a_part_of_bare_xyz_is_no_depth_pass_too(tmp_path):
    """Part "N" with bare X, Y, Z: N.X/Y/Z is the normal, and its bare Z is not also taken as the
    depth pass (with depth <= 0 as background, a floor had become all background)."""
    d = synthetic()
    N = np.zeros_like(d["N"])
    N[..., 1] = 1.0                                              # a floor: N.z = 0
    parts = [("N", {"X": N[..., 0], "Y": N[..., 1], "Z": N[..., 2]}),
             ("P", {"X": d["P"][..., 0], "Y": d["P"][..., 1], "Z": d["P"][..., 2]}),
             ("rgba", {"A": d["alpha"]})]
    gb = read_gbuffer(write_multipart(tmp_path / "mp.exr", parts), VIEW, CAM)
    assert "depth" not in gb.meta["layout"].passes
    np.testing.assert_array_equal(gb.alpha > 0, d["alpha"] > 0)


@pytest.mark.parametrize("with_position", [True, False], ids=["P and depth", "depth only"])
def test_depth_comes_from_the_depth_part_not_another_layers_bare_z(tmp_path, with_position):
    """A "Pref" part of bare X, Y, Z before the "depth" part (whose Z is then depth.Z): Pref's bare Z
    had been taken as the depth (half the image background, the rest up to 38000x off); with no P,
    the "N" part's shadowing Z had left no depth at all ("neither a position pass ... nor a depth
    pass"). The depth part's Z is the depth; a "Z" part's bare Z and a "matid" part's matid are
    still found."""
    d = synthetic()
    pref = np.stack([d["P"][..., 0], d["P"][..., 1], np.linspace(-1, 1, d["P"].shape[1])[None, :]
                     + 0 * d["P"][..., 2]], axis=-1)
    parts = [("rgba", {"R": d["kd"][..., 0], "G": d["kd"][..., 1], "B": d["kd"][..., 2], "A": d["alpha"]}),
             ("Pref", {"X": pref[..., 0], "Y": pref[..., 1], "Z": pref[..., 2]}),
             ("N", {"X": d["N"][..., 0], "Y": d["N"][..., 1], "Z": d["N"][..., 2]})]
    if with_position:
        parts.append(("P", vector("P", d["P"])))
    parts.append(("depth", {"Z": d["depth"]}))
    path = write_multipart(tmp_path / "mp.exr", parts)
    passes, info = read_passes(path, VIEW)
    assert info["layout"].passes["depth"] == ("depth.Z",)
    gb = read_gbuffer(path, VIEW, CAM)
    if with_position:
        check_passes(gb, d, albedo=False)
    else:                                   # P rebuilt from the planar depth: its z is the depth's
        np.testing.assert_array_equal(gb.hit, d["alpha"] > 0)
        np.testing.assert_allclose(gb.position[gb.hit][:, 2], d["P"][gb.hit][:, 2], rtol=1e-6)
    named = [("rgba", {"A": d["alpha"]}), ("N", vector("N", d["N"])), ("Z", {"Z": d["depth"]}),
             ("matid", {"matid": np.zeros_like(d["depth"])})]
    passes, info = read_passes(write_multipart(tmp_path / "named.exr", named), VIEW)
    assert info["layout"].passes["depth"] == ("Z",) and info["layout"].passes["matid"] == ("matid",)
    # a part's bare Z or A beside no vector of its own is the file's, whatever the part is named
    for parts in ([("rgba", {"A": d["alpha"]}), ("N", vector("N", d["N"])), ("zdepth", {"Z": d["depth"]})],
                  [("Ci", {"R": d["kd"][..., 0], "G": d["kd"][..., 1], "B": d["kd"][..., 2], "A": d["alpha"]}),
                   ("P", vector("P", d["P"])), ("N", vector("N", d["N"])), ("Z_depth", {"Z": d["depth"]})],
                  [("P", vector("P", d["P"])), ("N", vector("N", d["N"])), ("mask", {"A": d["alpha"]}),
                   ("zdepth", {"Z": d["depth"]})]):
        passes, info = read_passes(write_multipart(tmp_path / "other.exr", parts), VIEW)
        assert info["layout"].passes["depth"] == ("Z",) and info["layout"].passes["alpha"] == ("A",), parts[-1][0]


def test_a_signed_depth_beside_a_position_pass_is_no_background(tmp_path):
    """Depth <= 0 is background only where P is rebuilt from it: beside a P pass a signed view-z
    depth (negative in front of the camera) is a legitimate channel."""
    d = synthetic()
    ch = {**vector("P", d["P"]), **vector("N", d["N"]), "A": d["alpha"], "Z": d["P"][..., 2]}   # z < 0
    gb = read_gbuffer(write_exr(tmp_path / "z.exr", ch), VIEW, CAM)
    np.testing.assert_array_equal(gb.alpha > 0, d["alpha"] > 0)


def test_npz_layout(tmp_path):
    d = synthetic()
    np.savez(tmp_path / "g.npz", position=d["P"], normal=d["N"], albedo=d["kd"], specular=d["ks"],
             matid=d["matid"].astype(np.int32), alpha=d["alpha"])
    gb = read_gbuffer(tmp_path / "g.npz", VIEW, CAM)
    assert gb.meta["layout"].name == "npz"
    check_passes(gb, d, specular=True, matid=True)


def test_layer_prefix_on_a_non_blender_file(tmp_path):
    d = synthetic()
    ch = {**vector("beauty.P", d["P"]), **vector("beauty.N", d["N"]), "beauty.A": d["alpha"],
          **vector("other.N", -d["N"])}
    gb = read_gbuffer(write_exr(tmp_path / "l.exr", ch), GBufferSpec(path="x", space="view", layer="beauty"), CAM)
    check_passes(gb, d, albedo=False)


def test_detect_unknown_names():
    layout = detect(["foo.R", "bar"], source="f.exr")
    assert layout.name == "unknown" and layout.passes == {}


# --- camera: Blender lens --------------------------------------------------------------------

def test_blender_focal_length_and_sensor_fit():
    # 35 mm lens on a 36 mm sensor, 640x360 (the values of the shared Blender sidecar)
    cam = Camera(focal_length=35.0, sensor_width=36.0, sensor_fit="HORIZONTAL")
    tx, ty = cam.tan_half_fov(640, 360)
    assert tx == pytest.approx(0.5142857212923012, abs=1e-7) and ty == pytest.approx(0.2892857182269194, abs=1e-7)
    auto = Camera(focal_length=50.0, sensor_width=36.0)                 # AUTO: width spans the larger side
    assert auto.tan_half_fov(300, 600)[1] == pytest.approx(36.0 / 100.0)
    assert auto.tan_half_fov(600, 300)[0] == pytest.approx(36.0 / 100.0)
    vertical = Camera(focal_length=50.0, sensor_height=24.0, sensor_fit="VERTICAL")
    assert vertical.tan_half_fov(640, 360)[1] == pytest.approx(0.24)


def test_focal_length_and_fov_y_together_is_an_error():
    from phongcl.scene import SceneError

    with pytest.raises(SceneError, match="camera.focal_length: expected either focal_length"):
        parse_scene({"camera": {"focal_length": 35.0, "fov_y": 40.0}, "gbuffer": {"procedural": "plane"}})


# --- inspect ----------------------------------------------------------------------------------

def test_inspect_reports_layout_passes_coverage(tmp_path):
    d = synthetic()
    d["alpha"][:, 1] = 0.5                    # one fractional column
    d["N"][:, 1] *= 0.5
    ch = blender_channels(d)
    ch["ViewLayer.Normal.X"] = ch["ViewLayer.Normal.X"].copy()
    ch["ViewLayer.Normal.X"][2, 3] = np.nan
    text = inspect_file(write_exr(tmp_path / "b.exr", ch, types={"ViewLayer.DiffCol.R": "half"}), VIEW)
    h, w = d["alpha"].shape
    assert "layout: blender (view layer 'ViewLayer')" in text
    assert "albedo    ViewLayer.DiffCol.R, ViewLayer.DiffCol.G, ViewLayer.DiffCol.B  [float/half]" in text
    assert f"coverage: {h * w} pixels: {h * (w - 2) - 1} hit (alpha 1), {h + 1} background, {h} fractional" in text
    assert "normal length on surface pixels: 0.50000 .. 1.00000" in text
    assert "NaN/inf: 1 pixel(s) (normal 1)" in text
    assert "depth >= 1e+09" in text and "alpha == 0 (ViewLayer.Combined.A)" in text


def test_depth_rebuild_honours_pixel_aspect(tmp_path):
    """Non-square pixels (EXR pixelAspectRatio = pixel width / height) widen the horizontal field:
    tan_x = tan_y * W * aspect / H, closed form for a planar depth t: P = t (x tan_x, y tan_y, -1)."""
    w, h, aspect, t = 8, 6, 2.0, 3.0
    normal = np.zeros((h, w))
    path = write_exr(tmp_path / "anamorphic.exr", {"Z": np.full((h, w), t), "N.X": normal, "N.Y": normal,
                                                   "N.Z": np.ones((h, w))},
                     attributes={"PixelAspectRatio": aspect})
    camera = Camera(fov_y=40.0)
    gb = read_gbuffer(path, GBufferSpec(path=str(path), space="view"), camera)
    tan_y = math.tan(math.radians(20.0))
    tan_x = tan_y * w * aspect / h
    i, j = np.arange(w) + 0.5, np.arange(h) + 0.5
    np.testing.assert_allclose(gb.position[0, :, 0], t * (2 * i / w - 1) * tan_x, rtol=1e-6)
    np.testing.assert_allclose(gb.position[:, 0, 1], t * (1 - 2 * j / h) * tan_y, rtol=1e-6)
    np.testing.assert_allclose(gb.position[..., 2], -t)


# --- reading band by band -------------------------------------------------------------------

def _whole_read(path):
    """OpenImageIO's own whole-image read, channel name -> float32 (H, W): the reference."""
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    return {name: pixels[..., k] for k, name in enumerate(buf.spec().channelnames)}


@pytest.mark.parametrize("storage", ["zip", "none", "piz", "tiled", "tiled-offset"])
@pytest.mark.parametrize("band_bytes", [1, 1 << 22], ids=["one-chunk-bands", "default-bands"])
def test_passes_read_band_by_band_match_a_whole_image_read(tmp_path, monkeypatch, storage, band_bytes):
    """45 x 37 pixels (not a multiple of any chunk or tile), unused channels between the used ones,
    half and float channels, a data window off the origin: every pass equals OpenImageIO's
    whole-image read of its channels, in bands of one chunk (1 byte asked) or of the default size."""
    import OpenImageIO as oiio
    import phongcl.layouts as layouts
    monkeypatch.setattr(layouts, "BAND_BYTES", band_bytes)
    h, w = 45, 37
    rng = np.random.default_rng(3)
    channels = {**vector("N", rng.normal(size=(h, w, 3))), **vector("P", rng.uniform(-5, 5, (h, w, 3))),
                "A": rng.uniform(0, 1, (h, w)), "matid": rng.integers(0, 9, (h, w)).astype(np.float32),
                "O.R": rng.normal(size=(h, w)), "M.G": rng.normal(size=(h, w))}    # never read
    names = sorted(channels)
    types = {n: "half" if n.startswith(("N.", "O.")) else "float" for n in names}
    spec = oiio.ImageSpec(w, h, len(names), "float")
    spec.channelnames = tuple(names)
    spec.channelformats = tuple(oiio.TypeDesc(types[n]) for n in names)
    spec.attribute("compression", "zip" if storage.startswith("tiled") else storage)
    if storage.startswith("tiled"):
        spec.tile_width, spec.tile_height = 16, 8
    if storage == "tiled-offset":
        spec.x, spec.y, spec.full_width, spec.full_height = 5, 7, 64, 64
    path = tmp_path / "g.exr"
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), oiio.geterror()
    assert out.write_image(np.stack([np.asarray(channels[n], np.float32) for n in names], axis=-1))
    out.close()

    passes, info = read_passes(path, VIEW)
    whole = _whole_read(path)
    assert info["owned"] and info["image"].data_window == (spec.x, spec.y, w, h)
    for what, expected_names in (("normal", ("N.X", "N.Y", "N.Z")), ("position", ("P.X", "P.Y", "P.Z")),
                                 ("alpha", ("A",)), ("matid", ("matid",))):
        assert info["layout"].passes[what] == expected_names
        expected = np.stack([whole[n] for n in expected_names], axis=-1) if len(expected_names) > 1 \
            else whole[expected_names[0]]
        assert passes[what].dtype == np.float32 and passes[what].flags.c_contiguous
        np.testing.assert_array_equal(passes[what], expected)
    arrays = list(passes.values())
    assert not any(np.shares_memory(a, b) for i, a in enumerate(arrays) for b in arrays[i + 1:])


def test_integer_material_ids_keep_their_values(tmp_path):
    """A 32-bit integer id channel (EXR UINT, as Arnold's ID AOVs are written) in its own part:
    the ids are the integers stored, not OpenImageIO's normalised float (3 -> 3 / (2^32 - 1))."""
    import OpenImageIO as oiio
    d = synthetic()
    h, w = d["alpha"].shape
    ids = np.arange(h * w, dtype=np.uint32).reshape(h, w) % 5
    ids[0, 1] = 70000                                         # well above a half's or a byte's range
    float_part = {**vector("P", d["P"]), **vector("N", d["N"]), "A": d["alpha"]}
    specs = [oiio.ImageSpec(w, h, len(float_part), "float"), oiio.ImageSpec(w, h, 1, "uint")]
    specs[0].channelnames, specs[1].channelnames = tuple(float_part), ("matid",)
    specs[0].attribute("name", "rgba")
    specs[1].attribute("name", "ids")
    path = str(tmp_path / "ids.exr")
    out = oiio.ImageOutput.create(path)
    assert out.open(path, tuple(specs)), out.geterror()
    assert out.write_image(np.stack([np.asarray(v, np.float32) for v in float_part.values()], axis=-1))
    assert out.open(path, specs[1], "AppendSubimage")
    assert out.write_image(ids[..., None])
    out.close()
    passes, info = read_passes(path, VIEW)
    assert info["types"]["matid"] == ("uint",)
    np.testing.assert_array_equal(passes["matid"], ids.astype(np.float32))
    np.testing.assert_array_equal(passes["position"], d["P"])
    gb = read_gbuffer(path, VIEW, CAM)
    hit = gb.hit
    np.testing.assert_array_equal(gb.matid[hit], ids[hit].astype(np.int32))


@pytest.mark.parametrize("crypto_first", [False, True], ids=["crypto-last", "crypto-first"])
def test_a_part_no_pass_reads_may_have_its_own_window(tmp_path, crypto_first):
    """An autocropped part (a cryptomatte, an AOV) beside full-frame passes: the file had been refused
    as 'channels of unequal size'; the passes' parts give the window (also where the cropped part is
    part 0, whose header then is not the one outputs carry), and a part they read with another window
    is still refused."""
    import OpenImageIO as oiio

    d = synthetic()
    h, w = d["alpha"].shape
    full = {**vector("P", d["P"]), **vector("N", d["N"]), "A": d["alpha"]}
    main = oiio.ImageSpec(w, h, len(full), "float")
    main.channelnames = tuple(full)
    main.attribute("name", "rgba")
    main.attribute("custom:from", "passes")
    crypto = oiio.ImageSpec(3, 2, 2, "float")
    crypto.attribute("custom:from", "crypto")
    crypto.channelnames = ("crypto.R", "crypto.G")
    crypto.attribute("name", "crypto")
    crypto.x, crypto.y, crypto.full_width, crypto.full_height = 2, 1, w, h
    parts = [(crypto, np.ones((2, 3, 2), np.float32)), (main, np.stack([np.asarray(v, np.float32) for v in full.values()], -1))]
    if not crypto_first:
        parts.reverse()
    path = str(tmp_path / "cropped.exr")
    out = oiio.ImageOutput.create(path)
    assert out.open(path, tuple(spec for spec, _ in parts)), out.geterror()
    for k, (spec, pixels) in enumerate(parts):
        assert k == 0 or out.open(path, spec, "AppendSubimage")
        assert out.write_image(pixels)
    out.close()
    gb = read_gbuffer(path, VIEW, CAM)
    np.testing.assert_array_equal(gb.position[gb.hit], d["P"][gb.hit])
    passes, info = read_passes(path, VIEW)
    assert info["image"].data_window == (0, 0, w, h) and info["image"].display_window == (0, 0, w, h)
    assert (info["image"].spec.x, info["image"].spec.width) == (0, w)        # what outputs carry
    assert info["image"].spec.getattribute("custom:from") == "passes"       # the passes' header, not crypto's
    with pytest.raises(GBufferError, match=r"channels of unequal size .*crypto: 3x2 at \(2, 1\)"):
        read_passes(path, GBufferSpec(path=path, space="view", channels=ChannelMap(albedo=("crypto.R", "crypto.G",
                                                                                           "crypto.R"))))


def test_inverse_depth_is_nukes_one_over_z(tmp_path):
    """gbuffer.depth = "inverse": a Nuke ScanlineRender depth.Z holds 1 / the planar distance and 0
    where nothing was hit; read as a distance it had put the surface 25x too near (an inverse-square
    light 625x too bright). P rebuilt from it is P rebuilt from the planar depth itself."""
    from dataclasses import replace
    d = synthetic()
    hit = d["alpha"] > 0
    inverse = np.where(hit, 1.0 / np.where(hit, d["depth"], 1.0), 0.0).astype(np.float32)
    ch = {**vector("N", d["N"]), "A": d["alpha"]}
    planar = read_gbuffer(write_exr(tmp_path / "planar.exr", {**ch, "depth.Z": d["depth"]}), VIEW, CAM)
    nuke = read_gbuffer(write_exr(tmp_path / "nuke.exr", {**ch, "depth.Z": inverse}),
                        replace(VIEW, depth="inverse"), CAM)
    np.testing.assert_array_equal(nuke.hit, planar.hit)
    np.testing.assert_allclose(nuke.position[nuke.hit], planar.position[planar.hit], rtol=1e-6)
    # beside a P pass too, a 1/z of 0 is a missed sample: an edge pixel (alpha 0.5) whose single
    # sample missed takes P from a neighbour (it had kept P = 0, shaded at the eye)
    y, x = np.argwhere(hit[1:-1, 1:-1])[0] + 1
    P = d["P"].copy()
    P[y, x] = 0.0
    alpha = d["alpha"].copy()
    alpha[y, x] = 0.5
    edge = inverse.copy()
    edge[y, x] = 0.0
    gb = read_gbuffer(write_exr(tmp_path / "edge.exr", {**vector("P", P), **vector("N", d["N"]), "A": alpha,
                                                         "depth.Z": edge}), replace(VIEW, depth="inverse"), CAM)
    assert gb.hit[y, x] and np.abs(gb.position[y, x]).max() > 0
    text = inspect_file(tmp_path / "nuke.exr", replace(VIEW, path=str(tmp_path / "nuke.exr"), depth="inverse"))
    assert "1/depth <= 1e-09 or infinite (depth.Z, gbuffer.depth = inverse)" in text
    with pytest.raises(Exception, match="gbuffer.depth: expected one of 'planar', 'radial', 'inverse', got '1/z'"):
        parse_scene({"gbuffer": {"path": "x.exr", "depth": "1/z"}})
