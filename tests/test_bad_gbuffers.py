"""Bad G-buffer input and outputs, through the CLI: one clear message naming the file and field,
exit status 2, and no output file left behind."""
import numpy as np
import pytest
from gbuffer_files import vector, write_exr, write_multipart

from phongcl import cli

H, W = 4, 6


def passes():
    P = np.zeros((H, W, 3)); P[..., 2] = -4.0; P[..., 0] = np.linspace(-1, 1, W)
    N = np.zeros((H, W, 3)); N[..., 2] = 1.0
    return P, N


def scene_file(tmp_path, gbuffer: str, camera=True, extra=""):
    text = "format = 'phongcl/1'\n"
    if camera:
        text += "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\n"
    text += f"[gbuffer]\npath = '{gbuffer}'\n{extra}\n[[lights]]\ntype = 'point'\nposition = [0, 2, 0]\n"
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def run(tmp_path, scene, *args, output="out.exr"):
    out = tmp_path / output
    rc = cli.main(["shade", str(scene), "-o", str(out), *args])
    return rc, out


def expect_error(capsys, rc, out, *fragments):
    err = capsys.readouterr().err
    assert rc == 2, err
    assert not out.exists()
    if out.parent.is_dir():
        assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.stem}.")]   # no temp file left
    for f in fragments:
        assert f in err, err


def test_no_normals(tmp_path, capsys):
    P, _ = passes()
    write_exr(tmp_path / "g.exr", {**vector("P", P), "A": np.ones((H, W))})
    rc, out = run(tmp_path, scene_file(tmp_path, "g.exr"))
    expect_error(capsys, rc, out, "g.exr: no normal pass", "N.X/Y/Z")


def test_world_position_without_a_camera(tmp_path, capsys):
    P, N = passes()
    write_exr(tmp_path / "g.exr", {**vector("P", P), **vector("N", N)})
    rc, out = run(tmp_path, scene_file(tmp_path, "g.exr", camera=False))
    expect_error(capsys, rc, out, "g.exr: a world-space position pass needs the camera", "[camera]")


def test_depth_without_a_camera(tmp_path, capsys):
    _, N = passes()
    write_exr(tmp_path / "g.exr", {**vector("N", N), "Z": np.full((H, W), 4.0)})
    rc, out = run(tmp_path, scene_file(tmp_path, "g.exr", camera=False, extra="space = 'view'"))
    expect_error(capsys, rc, out, "g.exr: a depth pass (no position pass) needs the camera")


def test_channels_of_unequal_size_multipart(tmp_path, capsys):
    P, N = passes()
    write_multipart(tmp_path / "g.exr", [("P", vector("P", P)), ("N", vector("N", N[:2, :3]))])
    rc, out = run(tmp_path, scene_file(tmp_path, "g.exr"))
    expect_error(capsys, rc, out, "g.exr: channels of unequal size", "P: 6x4", "N: 3x2")


def test_two_parts_of_one_name_are_refused(tmp_path, capsys):
    """OpenEXR requires unique part names; a file whose two parts are both 'N' (here renamed in the
    bytes, as OpenEXR will not write it) had shaded with the later one's normals, silently."""
    P, N = passes()
    path = write_multipart(tmp_path / "g.exr", [("N", {c: N[..., k] for k, c in enumerate("XYZ")}),
                                                ("Q", {c: -N[..., k] for k, c in enumerate("XYZ")}),
                                                ("P", {c: P[..., k] for k, c in enumerate("XYZ")})])
    key = b"name\x00string\x00\x01\x00\x00\x00"
    path.write_bytes(path.read_bytes().replace(key + b"Q", key + b"N"))
    rc, out = run(tmp_path, scene_file(tmp_path, "g.exr"))
    expect_error(capsys, rc, out, "g.exr: 3 parts, with the name 'N' more than once")


def test_channels_of_unequal_size_npz(tmp_path, capsys):
    P, N = passes()
    np.savez(tmp_path / "g.npz", P=P, N=N[:2])
    rc, out = run(tmp_path, scene_file(tmp_path, "g.npz"))
    expect_error(capsys, rc, out, "g.npz: pass", "all passes must have the same size")


@pytest.mark.parametrize("damage", ["truncated", "not_exr"])
def test_truncated_or_not_an_exr(tmp_path, capsys, damage):
    P, N = passes()
    good = write_exr(tmp_path / "good.exr", {**vector("P", P), **vector("N", N)})
    data = good.read_bytes()
    bad = tmp_path / "g.exr"
    bad.write_bytes(data[: len(data) // 2] if damage == "truncated" else b"format = 'not an image'\n" * 10)
    rc, out = run(tmp_path, scene_file(tmp_path, "g.exr"))
    expect_error(capsys, rc, out, "g.exr: cannot read")


def test_nan_pixels_are_counted_and_become_background(tmp_path, capsys):
    P, N = passes()
    N[1, 2] = np.nan
    P[2, 3, 0] = np.nan
    write_exr(tmp_path / "g.exr", {**vector("P", P), **vector("N", N)})
    scene = scene_file(tmp_path, "g.exr")
    rc, out = run(tmp_path, scene)
    err = capsys.readouterr().err
    assert rc == 0 and out.exists()
    assert "g.exr: 2 pixel(s) with NaN or inf values (position 1, normal 1)" in err
    import OpenImageIO as oiio
    img = oiio.ImageBuf(str(out)).get_pixels(oiio.FLOAT)
    assert img[1, 2, 3] == 0 and img[2, 3, 3] == 0 and img[0, 0, 3] == 1
    rc, out = run(tmp_path, scene, "--strict", output="strict.exr")
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists() and "2 pixel(s) with NaN" in err and "--strict makes them an error" in err
    assert "shaded as background" not in err, err


def test_unwritable_output(tmp_path, capsys):
    P, N = passes()
    write_exr(tmp_path / "g.exr", {**vector("P", P), **vector("N", N)})
    scene = scene_file(tmp_path, "g.exr")
    rc, out = run(tmp_path, scene, output="missing/out.exr")
    expect_error(capsys, rc, out, "missing/out.exr: cannot write: folder", "does not exist")
    (tmp_path / "adir.exr").mkdir()
    rc = cli.main(["shade", str(scene), "-o", str(tmp_path / "adir.exr")])
    assert rc == 2 and "is a folder" in capsys.readouterr().err
    rc, out = run(tmp_path, scene, "--aovs", output="out.png")
    expect_error(capsys, rc, out, "out.png: --aovs/--per-light write layers, which only EXR holds")
    rc, out = run(tmp_path, scene, "--bits", "16", output="out.jpg")
    expect_error(capsys, rc, out, "JPEG is 8-bit only")


def test_npz_pass_with_the_wrong_channel_count(tmp_path, capsys):
    P, N = passes()
    np.savez(tmp_path / "g.npz", P=P[..., :2], N=N)
    rc, out = run(tmp_path, scene_file(tmp_path, "g.npz"))
    expect_error(capsys, rc, out, "g.npz: pass position has 2 channel(s) per pixel, expected 3")


def test_npz_that_is_not_numbers_or_not_an_archive(tmp_path, capsys):
    _, N = passes()
    np.savez(tmp_path / "g.npz", P=np.array("x"), N=N)
    rc, out = run(tmp_path, scene_file(tmp_path, "g.npz"))
    expect_error(capsys, rc, out, "g.npz: array 'P' (position) holds <U1 values: expected numbers")
    (tmp_path / "g.npz").write_bytes(b"\x80\x04 not a zip archive" * 8)
    rc, out = run(tmp_path, scene_file(tmp_path, "g.npz"))
    expect_error(capsys, rc, out, "g.npz: not an .npz archive")


def test_one_channel_pass_named_by_a_vector_prefix(tmp_path, capsys):
    """matid = "N" would silently take N.Z (the first scalar suffix found): refused, with the candidates."""
    P, N = passes()
    write_exr(tmp_path / "g.exr", {**vector("P", P), **vector("N", N)})
    scene = scene_file(tmp_path, "g.exr", extra="channels = { position = 'P', normal = 'N', matid = 'N' }")
    rc, out = run(tmp_path, scene)
    expect_error(capsys, rc, out, "gbuffer.channels.matid = 'N'", "prefix matches 3 (N.X, N.Y, N.Z)")


def test_material_ids_beyond_int32(tmp_path, capsys):
    """A float id of 1e12 is reported by the materials check, without NumPy's cast warning first."""
    import warnings

    P, N = passes()
    ids = np.zeros((H, W)); ids[1, 1] = 1e12
    write_exr(tmp_path / "g.exr", {**vector("P", P), **vector("N", N), "matid": ids})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc, out = run(tmp_path, scene_file(tmp_path, "g.exr"))
    expect_error(capsys, rc, out, "matid has values 0..")


@pytest.mark.parametrize("ids,shown", [([0, 2**32 + 1, -2**32], "-4294967296..4294967297"),
                                       ([0, 2**31], "0..2147483648")], ids=["int64", "one-past"])
def test_integer_ids_beyond_int32_are_refused_as_stored(tmp_path, capsys, ids, shown):
    """int64 ids from an .npz: 2^32 + 1 had wrapped to 1 (a valid material) in the int32 cast."""
    P, N = passes()
    matid = np.zeros((H, W), np.int64)
    matid[0, :len(ids)] = ids
    np.savez(tmp_path / "g.npz", P=P, N=N, matid=matid)
    rc, out = run(tmp_path, scene_file(tmp_path, "g.npz"))
    expect_error(capsys, rc, out, f"g.npz: pass matid has values {shown} on surface pixels", "int32")


@pytest.mark.parametrize("table,fragment", [
    ('{"kd": 1}', "header attribute: phongcl:materials: expected a non-empty array of tables"),
    ('[1, 2]', "phongcl:materials[0]: expected a table"),
    ('[{"kd": "abc"}]', "phongcl:materials[0].kd: expected"),
    ('[{"ka": [-5, 0, 0]}]', "phongcl:materials[0].ka: expected non-negative colour components"),
    ('[{"shininess": -3}]', "phongcl:materials[0].shininess: expected"),
    ('[{"kd": [1e39, 0, 0]}]', "phongcl:materials[0].kd[0]: expected a number a float32 holds"),
    ('[{"gloss": 1}]', "phongcl:materials[0].gloss: no such key"),
    ('[{', "expected a JSON list of materials")])
def test_header_material_table_is_checked_like_a_scene(tmp_path, capsys, table, fragment):
    """A G-buffer's phongcl:materials header (write_gbuffer_exr's) gets a scene file's checks: it had
    given tracebacks, or negative colour and inf pixels."""
    P, N = passes()
    write_exr(tmp_path / "g.exr", {**vector("P", P), **vector("N", N)}, attributes={"phongcl:materials": table})
    rc, out = run(tmp_path, scene_file(tmp_path, "g.exr", extra="space = 'view'"))
    expect_error(capsys, rc, out, "g.exr: header attribute", fragment)


def test_deep_exr_is_refused(tmp_path, capsys):
    """A deep EXR (samples per pixel, as Arnold or RenderMan write them) read as flat scanlines gave
    uninitialised values; it is refused with the way out."""
    import OpenImageIO as oiio

    spec = oiio.ImageSpec(W, H, 7, "float")
    spec.channelnames = ("N.X", "N.Y", "N.Z", "P.X", "P.Y", "P.Z", "Z")
    spec.deep = True
    buf = oiio.ImageBuf(spec)
    for y in range(H):
        for x in range(W):
            buf.set_deep_samples(x, y, 0, 1)
            for c, v in enumerate((0, 0, 1, x, y, -5, 5)):
                buf.set_deep_value(x, y, 0, c, 0, float(v))
    assert buf.write(str(tmp_path / "deep.exr"))
    rc, out = run(tmp_path, scene_file(tmp_path, "deep.exr", extra="space = 'view'"))
    expect_error(capsys, rc, out, "deep.exr: part 0 is a deep image", "flatten it first")
    assert cli.main(["inspect", str(tmp_path / "deep.exr")]) == 2
    assert "deep image" in capsys.readouterr().err


def test_one_channel_pass_with_a_trailing_axis_is_the_same_pass(tmp_path, capsys):
    """alpha stored (H, W, 1) reads as (H, W): the image equals the one from an (H, W) alpha."""
    import OpenImageIO as oiio

    P, N = passes()
    outs = []
    for name, alpha in (("flat", np.ones((H, W))), ("axis", np.ones((H, W, 1)))):
        np.savez(tmp_path / f"{name}.npz", P=P, N=N, alpha=alpha)
        scene = scene_file(tmp_path, f"{name}.npz")
        rc, out = run(tmp_path, scene, output=f"{name}.exr")
        assert rc == 0, capsys.readouterr().err
        outs.append(oiio.ImageBuf(str(out)).get_pixels(oiio.FLOAT))
    np.testing.assert_array_equal(outs[0], outs[1])


@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_depth_at_or_behind_the_eye_is_background(tmp_path, capsys, engine):
    """Depth <= 0 is a no-hit value (Mitsuba's depth AOV writes 0, a 1/z pass 0 for the far
    background): background, not a surface at the eye (which a light at the camera turned into NaN
    pixels on the readable kernel)."""
    import OpenImageIO as oiio

    _, N = passes()
    depth = np.full((H, W), 4.0)
    depth[:, :2] = 0.0
    depth[0, 3] = -2.0
    np.savez(tmp_path / "g.npz", N=N, depth=depth)
    scene = scene_file(tmp_path, "g.npz", extra=f"space = 'view'\n[shading]\nengine = '{engine}'").read_text()
    scene = scene.replace("position = [0, 2, 0]", "position = [0, 0, 0]")    # the light at the eye
    (tmp_path / "s.toml").write_text(scene)
    rc, out = run(tmp_path, tmp_path / "s.toml")
    assert rc == 0, capsys.readouterr().err
    pixels = oiio.ImageBuf(str(out)).get_pixels(oiio.FLOAT)
    assert np.isfinite(pixels).all()
    hit = depth > 0
    np.testing.assert_array_equal(pixels[..., 3], hit.astype(np.float32))
    assert (pixels[hit][:, :3] > 0).all() and (pixels[~hit] == 0).all()


def test_a_g_buffer_without_pixels_is_a_bad_input(tmp_path, capsys):
    """0 rows: the input is named (it had been reported as the EXR writer's error about the output)."""
    np.savez(tmp_path / "g.npz", P=np.zeros((0, W, 3)), N=np.zeros((0, W, 3)))
    rc, out = run(tmp_path, scene_file(tmp_path, "g.npz", extra="space = 'view'"))
    expect_error(capsys, rc, out, "g.npz: the G-buffer has no pixels (6x0): expected at least 1x1")


def test_a_files_huge_normals_are_renormalised_not_zeroed():
    """finalize squares N in float32: a band with |N| ~ 1e20 (overflowing squares) is measured
    again with hypot, so its pixels stay surfaces with unit normals (they had become N = 0 on
    surface pixels: a blank image, with NumPy's overflow warning)."""
    import warnings

    from phongcl.gbuffer import finalize
    rng = np.random.default_rng(3)
    normal = rng.normal(size=(4, 5, 3)).astype(np.float32)
    unit = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gb = finalize(np.zeros((4, 5, 3), np.float32), normal * np.float32(1e20), space="world")
    assert gb.hit.all()
    np.testing.assert_allclose(gb.normal, unit, atol=1e-6)


def test_npz_values_beyond_float32_are_reported_once(tmp_path, capsys):
    """A float64 position of 1e300 becomes inf in float32: the one warning is phongcl's count of
    non-finite pixels (NumPy's overflow warning had been printed first)."""
    import warnings

    P, N = passes()
    P = P.astype(np.float64)
    P[0, 0] = 1e300
    np.savez(tmp_path / "g.npz", P=P, N=N)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc, out = run(tmp_path, scene_file(tmp_path, "g.npz"))
    err = capsys.readouterr().err
    assert rc == 0 and out.is_file() and "RuntimeWarning" not in err
    assert "1 pixel(s) with NaN or inf" in err


def test_a_written_g_buffers_recorded_space_must_be_the_scenes(tmp_path):
    """write_gbuffer_exr records phongcl:space; a view-space file read as world space (the default
    where [gbuffer] sets none) had shaded from the wrong points without a word. Now refused, naming
    the field and the value to set; the same space reads."""
    from phongcl.gbuffer import GBufferError, finalize, read_gbuffer, write_gbuffer_exr
    from phongcl.scene import Camera, GBufferSpec
    P = np.zeros((4, 8, 3), np.float32)
    P[..., 2] = -5.0
    N = np.zeros_like(P)
    N[..., 2] = 1.0
    path = tmp_path / "view.exr"
    write_gbuffer_exr(finalize(P, N, space="view", alpha=np.ones((4, 8), np.float32)), path)
    with pytest.raises(GBufferError, match=r"view.exr: the file records phongcl:space = 'view', but gbuffer.space "
                                           r"is 'world' .*expected space = \"view\" in \[gbuffer\]"):
        read_gbuffer(path, GBufferSpec(path=str(path)), Camera())
    gb = read_gbuffer(path, GBufferSpec(path=str(path), space="view"), Camera())
    np.testing.assert_array_equal(gb.position, P)
