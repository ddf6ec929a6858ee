"""Coverage and premultiplication rules, AOV/per-light layers adding up to the beauty, EXR headers,
display encodings. Expected values come from the NumPy reference or closed forms."""
import json

import numpy as np
import OpenImageIO as oiio
import pytest
from gbuffer_files import vector, write_exr

from phongcl import reference
from phongcl.compositing import Render, display_pixels, fog_factor, render, tonemap_reinhard, write_output
from phongcl.gbuffer import finalize, load_gbuffer, read_gbuffer
from phongcl.scene import Camera, GBufferSpec, parse_scene

LIGHTS = [
    {"type": "directional", "direction": [-0.3, -1.0, -0.5], "color": [1.0, 0.9, 0.8], "intensity": 0.7},
    {"type": "point", "position": [-2.0, 1.5, -4.0], "color": [1.0, 0.5, 0.2], "intensity": 4.0,
     "attenuation": [1.0, 0.2, 0.1]},
    {"type": "spot", "position": [0.0, 3.0, -4.0], "direction": [0.0, -1.0, -0.6], "intensity": 3.0,
     "exponent": 4.0, "cutoff": 40.0, "softness": 5.0, "attenuation": [1.0, 0.0, 0.05]},
    {"type": "warn", "position": [0.0, 2.5, -1.0], "direction": [0.0, -0.1, -1.0], "intensity": 5.0,
     "cone": 50.0, "flaps": {"x": [-2.0, 2.0], "y": [-1.2, 1.2]}, "attenuation": [1.0, 0.0, 0.05]},
]


def studio_scene(tmp_path, **extra):
    data = {"camera": {"position": [0.0, 0.6, 2.0], "look_at": [0.0, 0.2, -6.0], "fov_y": 50.0},
            "gbuffer": {"procedural": "studio", "width": 40, "height": 24},
            "shading": {"ambient": [0.1, 0.1, 0.12], "background": [0.2, 0.1, 0.05]},
            "materials": [{"kd": [0.5, 0.5, 0.5], "ks": [0.1, 0.1, 0.1], "shininess": 8.0},
                          {"kd": [0.7, 0.7, 0.7], "emission": [0.05, 0.0, 0.02]},
                          {"kd": [0.7, 0.15, 0.1], "ks": [0.6, 0.6, 0.6], "shininess": 64.0}],
            "fog": {"mode": "exp", "density": 0.08, "color": [0.5, 0.55, 0.6]},
            "lights": LIGHTS}
    data.update(extra)
    return parse_scene(data, tmp_path / "studio.toml")


def with_edge(gb):
    """Give the G-buffer an anti-aliased column: coverage 0.25 on every surface pixel of column 5."""
    gb.alpha = gb.alpha.copy()
    gb.alpha[:, 5] = np.where(gb.alpha[:, 5] > 0, 0.25, 0.0)
    return gb


def test_aovs_add_up_to_the_beauty(tmp_path, device):
    scene = studio_scene(tmp_path)
    gb = with_edge(load_gbuffer(scene, device=device))
    r = render(scene, gb, aovs=True, per_light=True, device=device)
    assert list(r.passes) == ["ambient", "emission", "diffuse", "specular", "fog", "background"]
    assert list(r.lights) == ["light0_directional", "light1_point", "light2_spot", "light3_warn"]
    beauty = r.beauty
    total = sum(r.passes[k].astype(np.float64) for k in r.passes)
    np.testing.assert_allclose(total, beauty[..., :3], rtol=1e-5, atol=1e-6)
    lights = sum(v.astype(np.float64) for v in r.lights.values())
    np.testing.assert_allclose(lights, r.passes["diffuse"] + r.passes["specular"], rtol=1e-5, atol=1e-6)
    assert np.all(r.passes["emission"][gb.matid == 1][:, [0, 2]] > 0)   # the wall glows (emission 0.05, 0, 0.02)


def test_per_light_layers_hold_only_their_own_planes(tmp_path, device):
    """Each light's layer is its own 3 planes, not a view that keeps the kernel's 9 AOV planes of
    that light alive (16 lights at 1080p: 1.86 GB peak against 1.08)."""
    scene = studio_scene(tmp_path)
    r = render(scene, load_gbuffer(scene, device=device), per_light=True, device=device)
    for layer in r.lights.values():
        owner = layer if layer.base is None else layer.base
        assert owner.nbytes == layer.nbytes


RANGED = [LIGHTS[0]] + [dict(light, range=r) for light, r in zip(LIGHTS[1:], (3.0, 6.0, 5.0))] + [
    {"type": "point", "position": [1.5, 0.5, -3.0], "color": [0.3, 0.6, 1.0], "intensity": 2.0, "range": 2.5}]


@pytest.mark.parametrize("engine", ["auto", "simple"])
@pytest.mark.parametrize("lights", [LIGHTS, RANGED], ids=["unbounded", "ranged-culled"])
def test_per_light_bands_are_the_whole_frame_layers(tmp_path, monkeypatch, device, engine, lights):
    """render(light_bands=True) shades the per-light layers a band of rows at a time (the CLI's way,
    so that one band of them exists at once): each layer is the whole-frame one, in 16-row bands and
    in write_exr's own, and the EXR holds the same pixels either way. Bit for bit with the fast
    kernel (float16 packs: a pixel's code does not depend on the launch); the readable one to 1e-5,
    since a runtime that vectorises across work-items (Intel's) gives the launch's last pixels its
    scalar remainder code, whose math differs (6e-6 measured)."""
    from phongcl import compositing

    scene = studio_scene(tmp_path, lights=lights, shading={"engine": engine, "ambient": [0.1, 0.1, 0.12]})
    gb = with_edge(load_gbuffer(scene, size=(37, 83), device=device))
    eager = render(scene, gb, aovs=True, per_light=True, device=device)
    monkeypatch.setattr(compositing, "LIGHT_BAND_BYTES", 1)          # 16-row bands, the smallest
    lazy = render(scene, gb, aovs=True, per_light=True, device=device, light_bands=True)
    assert list(lazy.lights) == list(eager.lights)
    bands = next(iter(lazy.lights.values())).bands
    assert bands.band_rows == 16
    same = np.testing.assert_array_equal if engine == "auto" else \
        (lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-8))
    for name, layer in eager.lights.items():
        same(np.asarray(lazy.lights[name]), layer)
        same(lazy.lights[name][20:45], layer[20:45])      # across a band edge
    write_output(tmp_path / "eager.exr", eager)
    write_output(tmp_path / "lazy.exr", lazy, consume=True)
    assert bands.band_rows == 64                      # rounded to write_exr's bands (4 ZIP blocks, >= 64 rows)
    a, b = (oiio.ImageBuf(str(tmp_path / f)) for f in ("eager.exr", "lazy.exr"))
    assert a.spec().channelnames == b.spec().channelnames
    same(a.get_pixels(oiio.FLOAT), b.get_pixels(oiio.FLOAT))


def test_light_bands_hold_one_band(tmp_path, monkeypatch, device):
    """Only one band of every light's layer exists at once, sized by LIGHT_BAND_BYTES."""
    from phongcl import compositing

    scene = studio_scene(tmp_path)
    gb = load_gbuffer(scene, size=(40, 200), device=device)
    monkeypatch.setattr(compositing, "LIGHT_BAND_BYTES", 4 * 40 * 3 * 4 * 50)     # 50 rows of 4 lights
    r = render(scene, gb, per_light=True, device=device, light_bands=True)
    bands = next(iter(r.lights.values())).bands
    assert bands.band_rows == 48
    for r0 in range(0, 200, 48):
        r.lights["light1_point"][r0:min(200, r0 + 48)]
        assert bands._layers.nbytes <= 4 * 48 * 40 * 3 * 4


def test_per_light_bands_of_a_loaded_gbuffer_check_nothing(tmp_path, monkeypatch, device):
    """A loaded G-buffer is clean by construction, and so are its interleaved copy and its bands:
    render(per_light, light_bands) runs no background check (one per render had cost ~24 ms at
    1080p, one per band and light more)."""
    import phongcl.gbuffer as gbuffer_module

    scene = studio_scene(tmp_path)
    gb = load_gbuffer(scene, size=(40, 200), device=device)
    calls = []
    keeps = gbuffer_module._keeps_background_rule
    monkeypatch.setattr(gbuffer_module, "_keeps_background_rule", lambda g: calls.append(1) or keeps(g))
    r = render(scene, gb, per_light=True, device=device, light_bands=True)
    for layer in r.lights.values():
        layer[0:200]
    assert calls == []


@pytest.mark.parametrize("band_bytes", [1, 700, 1 << 20], ids=["one-row-bands", "odd-rows", "one-band"])
def test_exr_layers_interleave_like_concatenate(monkeypatch, band_bytes):
    """exr_layers fills its (H, W, C) array in row bands from planar and interleaved layers: the
    channels NumPy's concatenate gives, whatever the band."""
    from phongcl import compositing

    monkeypatch.setattr(compositing, "EXR_BAND_BYTES", band_bytes)
    rng = np.random.default_rng(3)
    h, w = 13, 7
    beauty = rng.random((h, w, 4), dtype=np.float32)
    planar = np.moveaxis(rng.random((3, h, w), dtype=np.float32), 0, -1)
    result = Render(colour=beauty[..., :3].copy(), alpha=beauty[..., 3].copy(), background=(0.0, 0.0, 0.0))
    result.passes = {"diffuse": rng.random((h, w, 3), dtype=np.float32)}
    result.lights = {"key": planar}
    pixels, names = compositing.exr_layers(result)
    assert names == ["R", "G", "B", "A", "diffuse.R", "diffuse.G", "diffuse.B", "key.R", "key.G", "key.B"]
    np.testing.assert_array_equal(pixels, np.concatenate([result.beauty, result.passes["diffuse"], planar], axis=-1))


def test_beauty_and_layers_match_the_numpy_reference(tmp_path, device):
    scene = studio_scene(tmp_path)
    gb = with_edge(load_gbuffer(scene, device=device))
    r = render(scene, gb, aovs=True, per_light=True, device=device)
    ref = reference.shade(scene, gb).astype(np.float64)
    a = gb.alpha[..., None].astype(np.float64)
    bg = np.array(scene.shading.background)
    np.testing.assert_allclose(r.beauty[..., :3], a * ref[..., :3] + (1 - a) * bg, atol=2e-4, rtol=1e-4)
    np.testing.assert_allclose(r.beauty[..., 3], gb.alpha)
    # fog factor in closed form, f = exp(-k |P - eye|)
    f = np.exp(-0.08 * np.linalg.norm(gb.position - np.array([0.0, 0.6, 2.0]), axis=-1))[..., None]
    np.testing.assert_allclose(fog_factor(scene, gb)[gb.hit], f[gb.hit][..., 0], rtol=1e-6)
    for k, light in enumerate(scene.lights):
        alone = parse_scene({"camera": {"position": [0.0, 0.6, 2.0], "look_at": [0.0, 0.2, -6.0], "fov_y": 50.0},
                             "gbuffer": {"procedural": "studio", "width": 40, "height": 24},
                             "shading": {"ambient": [0, 0, 0]},
                             "materials": [{"kd": [0.5, 0.5, 0.5], "ks": [0.1, 0.1, 0.1], "shininess": 8.0},
                                           {"kd": [0.7, 0.7, 0.7]},
                                           {"kd": [0.7, 0.15, 0.1], "ks": [0.6, 0.6, 0.6], "shininess": 64.0}],
                             "lights": [LIGHTS[k]]}, tmp_path / "one.toml")
        ref_k = reference.shade(alone, gb)[..., :3].astype(np.float64)
        expected = np.where(gb.hit[..., None], a * f * ref_k, 0.0)
        np.testing.assert_allclose(r.lights[f"light{k}_{light.type}"], expected, atol=2e-4, rtol=1e-4)


@pytest.mark.parametrize("band_bytes", [1, 1 << 20], ids=["one-row-bands", "one-band"])
@pytest.mark.parametrize("inplace", [False, True], ids=["copied", "in-place"])
def test_antialiased_edge_rules(monkeypatch, inplace, band_bytes):
    """A Blender-style silhouette pixel at 4 spp: alpha 0.25, N and kd averaged with misses as 0,
    P and depth single-sample (missed: P = 0, depth 1e10). Rules: N renormalised, kd divided by
    alpha, P taken from the neighbour; shaded colour composited with alpha."""
    h, w = 3, 4
    n = np.array([0.0, 0.0, 1.0])
    P = np.zeros((h, w, 3)); P[..., 2] = -5.0; P[..., 0] = np.arange(w)[None, :] * 0.1
    N = np.broadcast_to(n, (h, w, 3)).copy()
    kd = np.full((h, w, 3), [0.6, 0.3, 0.1])
    alpha = np.ones((h, w)); depth = np.full((h, w), 5.0)
    alpha[:, 3] = 0; N[:, 3] = 0; kd[:, 3] = 0; P[:, 3] = 0; depth[:, 3] = 1e10      # background column
    alpha[:, 2] = 0.25; N[:, 2] *= 0.25; kd[:, 2] *= 0.25; P[:, 2] = 0; depth[:, 2] = 1e10   # edge column
    P, N, kd, alpha = (np.asarray(a, np.float32) for a in (P, N, kd, alpha))
    import phongcl.gbuffer as gbuffer_module
    monkeypatch.setattr(gbuffer_module, "BAND_VECTOR_BYTES", band_bytes)   # one row per band, or one band
    gb = finalize(P, N, space="view", alpha=alpha, depth=depth, albedo=kd, inplace=inplace)
    assert gb.meta["edge_filled"] == h and gb.meta["fractional_pixels"] == h
    np.testing.assert_allclose(gb.alpha[:, 2], 0.25)
    np.testing.assert_allclose(gb.normal[:, 2], np.broadcast_to(n, (h, 3)), atol=1e-7)
    np.testing.assert_allclose(gb.albedo[:, 2], np.broadcast_to([0.6, 0.3, 0.1], (h, 3)), atol=1e-6)
    np.testing.assert_allclose(gb.position[:, 2], gb.position[:, 1])
    assert not gb.hit[:, 3].any()

    scene = parse_scene({"camera": {}, "gbuffer": {"procedural": "plane"}, "shading": {"viewer": "infinite"},
                         "lights": [{"type": "directional", "direction": [0, 0, -1]}]})
    r = Render(colour=reference.shade(scene, gb)[..., :3], alpha=gb.alpha)
    expected = 0.1 + np.array([0.6, 0.3, 0.1]) * 1.0 + 0.5 * 1.0       # ka Ia + kd (N.L = 1) + ks (N.H = 1)
    np.testing.assert_allclose(r.beauty[:, 1, :3], np.broadcast_to(expected, (h, 3)), rtol=1e-6)
    np.testing.assert_allclose(r.beauty[:, 2, :3], np.broadcast_to(0.25 * expected, (h, 3)), rtol=1e-6)
    np.testing.assert_allclose(r.beauty[:, 3], 0.0)


def test_take_beauty_composites_in_the_kernels_frame(tmp_path, device):
    """take_beauty gives the reference's composite (background colour included) in the shading
    kernel's own (H, W, 4) buffer, and spends the Render; without a frame it is beauty."""
    scene = studio_scene(tmp_path)
    gb = with_edge(load_gbuffer(scene, device=device))
    r = render(scene, gb, device=device)
    frame = r.frame
    assert frame is not None and np.shares_memory(frame, r.colour)
    out = r.take_beauty()
    assert out is frame and r.colour is None and r.frame is None
    ref = reference.shade(scene, gb).astype(np.float64)
    a = gb.alpha[..., None].astype(np.float64)
    bg = np.array(scene.shading.background)
    assert any(bg)
    np.testing.assert_allclose(out[..., :3], a * ref[..., :3] + (1 - a) * bg, atol=2e-4, rtol=1e-4)
    np.testing.assert_allclose(out[..., 3], gb.alpha)
    plain = Render(colour=np.full((1, 2, 3), 0.5, np.float32), alpha=np.array([[1.0, 0.5]], np.float32))
    np.testing.assert_allclose(plain.take_beauty(), [[[0.5, 0.5, 0.5, 1.0], [0.25, 0.25, 0.25, 0.5]]])
    assert plain.colour is not None


def _messy_passes(h=9, w=11, seed=5):
    """Every rule at once: NaN and inf in several passes, fractional coverage, an edge column whose
    P missed, a depth pass with the 1e10 sentinel, non-whole float material ids."""
    rng = np.random.default_rng(seed)
    P = np.stack([rng.uniform(-1, 1, (h, w)), rng.uniform(-1, 1, (h, w)), rng.uniform(-6, -3, (h, w))], -1)
    N = rng.normal(size=(h, w, 3)); N[..., 2] = np.abs(N[..., 2]) + 0.5
    kd = rng.uniform(0.1, 0.9, (h, w, 3)); ks = rng.uniform(0, 0.5, (h, w, 3))
    alpha = np.ones((h, w)); depth = -P[..., 2]
    matid = rng.uniform(0, 3, (h, w))
    alpha[:, 0] = 0; N[:, 0] = 0; depth[:, 0] = 1e10                       # background column
    alpha[:, 4] = 0.5; N[:, 4] *= 0.5; kd[:, 4] *= 0.5; P[:, 4] = 0; depth[:, 4] = 1e10   # edge, P missed
    alpha[2, 6] = 0.25
    N[1, 2, 0] = np.nan; P[3, 3, 1] = np.inf; kd[5, 7, 2] = np.nan; alpha[6, 8] = np.nan; matid[7, 9] = np.nan
    f32 = lambda a: np.asarray(a, np.float32)
    return dict(position=f32(P), normal=f32(N), albedo=f32(kd), specular=f32(ks), alpha=f32(alpha),
                depth=f32(depth), matid=f32(matid))


@pytest.mark.parametrize("band_bytes", [1, 1 << 20], ids=["one-row-bands", "one-band"])
def test_finalize_in_place_gives_the_copied_result_and_copying_leaves_the_inputs(monkeypatch, band_bytes):
    """inplace=True (the file reader's path) cleans the caller's arrays themselves; the default
    copies them first. Same G-buffer either way, on passes that exercise every rule, whether the
    rows are cleaned one band at a time or all in one (gbuffer.BAND_VECTOR_BYTES)."""
    import phongcl.gbuffer as gbuffer_module
    monkeypatch.setattr(gbuffer_module, "BAND_VECTOR_BYTES", band_bytes)
    passes = _messy_passes()
    before = {k: v.copy() for k, v in passes.items()}
    copied = finalize(space="view", **passes)
    for k, v in passes.items():                                # the default leaves the inputs alone
        np.testing.assert_array_equal(v, before[k])
    assert copied.nan_pixels == 5 and copied.meta["edge_filled"] == 9 and copied.meta["fractional_pixels"] == 10
    work = {k: v.copy() for k, v in passes.items()}
    in_place = finalize(space="view", inplace=True, **work)
    for name in ("position", "normal", "albedo", "specular", "alpha"):
        out = getattr(in_place, "alpha" if name == "alpha" else name)
        assert np.shares_memory(out, work[name]), name        # the point of it: no new arrays
        np.testing.assert_array_equal(out, getattr(copied, name), err_msg=name)
    np.testing.assert_array_equal(in_place.matid, copied.matid)
    assert in_place.matid.dtype == np.int32 and set(np.unique(in_place.matid)) <= {0, 1, 2, 3}
    assert in_place.meta == copied.meta and in_place.nan_pixels == copied.nan_pixels


def test_normals_facing_away_are_bent_or_flipped(tmp_path):
    h, w = 1, 3
    P = np.zeros((h, w, 3)); P[..., 2] = -5.0                 # straight ahead of a camera at the origin
    V = np.array([0.0, 0.0, 1.0])
    slight = np.array([0.0, np.sqrt(1 - 0.01 ** 2), -0.01])   # N.V = -0.01: a smooth silhouette
    N = np.array([[[0.0, 0.0, 1.0], slight, [0.0, 0.0, -1.0]]])
    path = write_exr(tmp_path / "f.exr", {**vector("P", P), **vector("N", N)})
    gb = read_gbuffer(path, GBufferSpec(path="x", space="view"), Camera())
    assert gb.meta["faced_viewer"] == 2
    np.testing.assert_allclose(gb.normal[0, 0], [0, 0, 1])
    np.testing.assert_allclose(gb.normal[0, 1], [0, 1, 0], atol=1e-6)      # bent to N.V = 0
    np.testing.assert_allclose(gb.normal[0, 2], [0, 0, 1])                 # a back face: flipped
    assert np.all(gb.normal @ V >= -1e-7)


# --- files -----------------------------------------------------------------------------------

@pytest.mark.parametrize("band_rows", [None, 1, 4], ids=["one-band", "row-bands", "uneven-bands"])
def test_exr_output_keeps_window_aspect_metadata_and_adds_settings(tmp_path, device, monkeypatch, band_rows):
    """Also written in bands of scanlines (write_exr with layers): the data window's rows each once."""
    from phongcl import compositing

    if band_rows is not None:
        monkeypatch.setattr(compositing, "EXR_MIN_BAND_ROWS", band_rows)
        monkeypatch.setattr(compositing, "EXR_BLOCK_ROWS", {k: 0 for k in compositing.EXR_BLOCK_ROWS})
    h, w = 6, 8
    P = np.zeros((h, w, 3)); P[..., 2] = -4.0
    N = np.zeros((h, w, 3)); N[..., 2] = 1.0
    write_exr(tmp_path / "in.exr", {**vector("P", P), **vector("N", N), "A": np.ones((h, w))},
                    window=(3, 2, 16, 12), attributes={"studio:shot": "A01", "PixelAspectRatio": 1.0})
    scene = parse_scene({"camera": {}, "gbuffer": {"path": "in.exr", "space": "view"},
                         "lights": [{"type": "point", "position": [0, 1, 0]}]}, tmp_path / "s.toml")
    (tmp_path / "s.toml").write_text("format = 'phongcl/1'\n")
    gb = load_gbuffer(scene)
    r = render(scene, gb, aovs=True, per_light=True, device=device)
    write_output(tmp_path / "out.exr", r, scene=scene, gbuffer=gb, half=True, compression="piz")
    inp = oiio.ImageInput.open(str(tmp_path / "out.exr"))
    spec = inp.spec()
    pixels = inp.read_image(0, 0, 0, spec.nchannels, "float")
    inp.close()
    assert (spec.x, spec.y, spec.width, spec.height) == (3, 2, w, h)
    assert (spec.full_width, spec.full_height) == (16, 12)
    assert spec.getattribute("studio:shot") == "A01"
    assert spec.getattribute("compression") == "piz" and str(spec.format) == "half"
    assert spec.get_float_attribute("PixelAspectRatio") == 1.0
    settings = json.loads(spec.getattribute("phongcl:settings"))
    assert settings["lights"][0]["position"] == [0, 1, 0] and settings["output"]["half"] is True
    assert spec.getattribute("phongcl:sceneText") == "format = 'phongcl/1'\n"
    names = list(spec.channelnames)
    for layer in ("ambient", "emission", "diffuse", "specular", "light0_point"):
        assert f"{layer}.R" in names and f"{layer}.B" in names
    rgb = pixels[..., [names.index(c) for c in "RGB"]]
    layers = sum(pixels[..., [names.index(f"{k}.{c}") for c in "RGB"]] for k in ("ambient", "emission", "diffuse", "specular"))
    np.testing.assert_allclose(layers, rgb, rtol=3e-3)                   # half precision per layer
    np.testing.assert_allclose(pixels[..., names.index("light0_point.R")], r.lights["light0_point"][..., 0], rtol=1e-3)
    np.testing.assert_array_equal(pixels[..., names.index("A")], r.beauty[..., 3])


def test_display_exposure_tonemap_bits_alpha(tmp_path):
    colour = np.array([[[0.2, 0.1, 0.05], [3.0, 1.0, 0.5]]], np.float32)
    r = Render(colour=colour, alpha=np.array([[1.0, 0.5]], np.float32))
    enc = display_pixels(r, exposure=1.0)
    decode = lambda v: np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)  # noqa: E731
    # the device's sRGB encoding: <= 6.3e-7 relative above 0.01 (measured, display_pixels), at most
    # 2.4x that once decoded (the power law's exponent)
    np.testing.assert_allclose(decode(enc[0, 0, :3].astype(np.float64)), 2 * colour[0, 0], rtol=1.6e-6)
    np.testing.assert_allclose(enc[0, :, 3], [1.0, 0.5])                    # straight alpha kept
    lum = 0.2126 * 3.0 + 0.7152 * 1.0 + 0.0722 * 0.5
    np.testing.assert_allclose(tonemap_reinhard(colour[0, 1].astype(np.float64)), colour[0, 1] / (1 + lum), rtol=1e-6)
    write_output(tmp_path / "o16.png", r, bits=16, tonemap="reinhard")
    buf = oiio.ImageBuf(str(tmp_path / "o16.png"))
    assert str(buf.spec().format) == "uint16" and buf.spec().nchannels == 4
    write_output(tmp_path / "o.jpg", r)
    assert oiio.ImageBuf(str(tmp_path / "o.jpg")).spec().nchannels == 3
    write_output(tmp_path / "o.tif", r, bits=16)
    assert str(oiio.ImageBuf(str(tmp_path / "o.tif")).spec().format) == "uint16"


def test_named_lights_name_their_layers(tmp_path, device):
    named = [dict(LIGHTS[0], name="sun"), dict(LIGHTS[1]), dict(LIGHTS[2], name="key-spot")]
    scene = studio_scene(tmp_path, lights=named)
    r = render(scene, load_gbuffer(scene, device=device), per_light=True, device=device)
    assert list(r.lights) == ["sun", "light1_point", "key-spot"]


@pytest.mark.parametrize("names,expected", [(["a.b"], "letters, digits"), (["key", "key"], "no other light")])
def test_bad_light_names(tmp_path, names, expected):
    from phongcl.scene import SceneError

    lights = [dict(LIGHTS[1], name=n) for n in names]
    with pytest.raises(SceneError, match=rf"lights\[{len(names) - 1}\]\.name: expected .*{expected}"):
        studio_scene(tmp_path, lights=lights)


@pytest.mark.parametrize("dtype", [np.float32, np.int32])
def test_an_edge_pixel_whose_sample_missed_takes_its_neighbours_material_id(dtype):
    """Blender's IndexMA is single-sample like P: where the centre sample missed, the edge pixel's
    id is the miss's 0. It takes its id with its P from the neighbour it borrows P from (it had kept
    material 0: up to 80 8-bit codes off its neighbours on Suzanne)."""
    h, w = 2, 3
    P = np.zeros((h, w, 3), np.float32); P[..., 2] = -5.0
    N = np.zeros((h, w, 3), np.float32); N[..., 2] = 1.0
    alpha = np.ones((h, w), np.float32); depth = np.full((h, w), 5.0)
    ids = np.full((h, w), 2, dtype)
    alpha[:, 2] = 0.5; N[:, 2] *= 0.5; P[:, 2] = 0; depth[:, 2] = 1e10; ids[:, 2] = 0     # the missed edge
    gb = finalize(P, N, space="view", alpha=alpha, depth=depth, matid=ids)
    assert gb.meta["edge_filled"] == h
    np.testing.assert_array_equal(gb.matid[:, 2], [2, 2])
    np.testing.assert_array_equal(ids[:, 2], [0, 0])                 # the caller's pass is left as it was
