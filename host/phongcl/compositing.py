"""Outputs for compositing: coverage, AOV layers that add up to the beauty, EXR headers, display images.

Coverage. The kernel shades each surface pixel as if fully covered (colour C, after fog). A pixel
of coverage alpha (0 on background, fractional on anti-aliased edges) is composited as

    beauty.rgb = alpha * C + (1 - alpha) * background,    beauty.a = alpha

With the default black [shading].background this is the premultiplied RGBA compositors expect.

AOVs (`--aovs`), each an RGB layer of the EXR, premultiplied the same way. With f the fog factor
(1 without fog) the kernel computes C = f (emission + ka Ia + kd D + ks S) + (1 - f) fog_colour, so

    ambient  = alpha f ka Ia          emission = alpha f emission
    diffuse  = alpha f kd D           specular = alpha f ks S
    fog      = alpha (1 - f) fog_colour            (only with fog)
    background = (1 - alpha) background            (only with a non-black background)

and ambient + emission + diffuse + specular + fog + background = beauty.rgb (to float rounding).
`--per-light` adds `<name>` (the light's `name`, default `light<k>_<type>`) = alpha f (kd D_k + ks S_k) for the k-th light of the scene
file (shaded on its own); they add up to diffuse + specular.

Display outputs (PNG, JPEG, TIFF): straight (un-premultiplied) colour C, times 2^exposure (stops),
optionally tone mapped with Reinhard's global operator on luminance (Reinhard et al. 2002, eq. 3
without a white point): L = 0.2126 R + 0.7152 G + 0.0722 B (Rec. 709, colour_reference.LUMA_709),
rgb *= (L / (1 + L)) / L, then clamped to [0, 1], sRGB-encoded (on the device, phongcl.colour) and
quantised to 8 or 16 bits. Alpha is written as is (straight alpha) where the format has it; JPEG has
none, so the image is composited over the background first.

Colour-space outputs (`phongcl shade --space`, space_output): the kernel's converted colour with the
coverage as straight alpha (the converted channels are not linear RGB; see space_output).
EXR outputs stay scene-linear: exposure, tone mapping and bits do not apply to them, as half and
compression do not apply to display formats; check_output refuses an option given for the wrong format
(FORMAT_OPTIONS) rather than ignoring it.
"""
from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .colour_reference import LUMA_709
from .gbuffer import PASS_TAILS, mark_checked
from .images import (DISPLAY_FORMATS, OutputError, carry_header, image_window, in_display_window, input_files,
                     output_folder, refuse_overwrite, write_image_spec)
from .scene import Fog, Scene, light_name

EXR_COMPRESSIONS = ("none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab")
TONEMAPS = ("none", "reinhard")
#: the command line's output options and the formats each applies to: "exr", or "display" (PNG, JPEG, TIFF)
FORMAT_OPTIONS = {"--aovs": "exr", "--per-light": "exr", "--half": "exr", "--compression": "exr",
                  "--exposure": "display", "--tonemap": "display", "--bits": "display"}
#: the output settings' defaults, by option: write_output's (and the CLI's, for an option not given)
OUTPUT_DEFAULTS = {"--exposure": 0.0, "--tonemap": "none", "--bits": 8, "--half": False, "--compression": "zip"}


def output_setting(option: str, value):
    """`value` of an output option, or its default where it is None (not given)."""
    return OUTPUT_DEFAULTS[option] if value is None else value


@dataclass
class Render:
    """A shaded frame: straight colour, coverage, and optional AOV and per-light layers."""
    colour: np.ndarray                       # (H, W, 3) float32, shaded C (after fog); background colour where alpha 0
    alpha: np.ndarray                        # (H, W) float32 coverage
    background: tuple = (0.0, 0.0, 0.0)
    passes: dict = field(default_factory=dict)   # name -> (H, W, 3), premultiplied; sum = beauty rgb
    lights: dict = field(default_factory=dict)   # name -> (H, W, 3), premultiplied; sum = diffuse + specular
    frame: np.ndarray | None = None          # (H, W, 4) float32 whose first three channels are `colour`
                                             # (the shading kernel's output), for take_beauty

    @property
    def beauty(self) -> np.ndarray:
        """(H, W, 4) float32: alpha * C + (1 - alpha) * background, alpha."""
        return self._composite(np.empty(self.colour.shape[:2] + (4,), np.float32))

    def take_beauty(self) -> np.ndarray:
        """beauty, composited in `frame` itself where there is one (no second frame: 531 MB at 8K).
        This spends the Render: colour and frame are None afterwards. Without a frame: beauty."""
        if self.frame is None:
            return self.beauty
        out = self._composite(self.frame)
        self.colour = self.frame = None
        return out

    def _composite(self, out: np.ndarray) -> np.ndarray:
        # float32 in place (float64 temporaries took ~0.3 s at 1080p); with the usual black background
        # alpha * C is the same correctly rounded product either way. out[..., :3] may be colour itself:
        # every step is element by element.
        a = np.asarray(self.alpha, np.float32)[..., None]
        np.multiply(self.colour, a, out=out[..., :3])
        if any(self.background):
            out[..., :3] += (1.0 - a) * np.asarray(self.background, np.float32)
        out[..., 3] = a[..., 0]
        return out


def fog_factor(scene: Scene, gbuffer) -> np.ndarray:
    """f per pixel (1 without fog), the fraction of the surface colour reaching the eye."""
    fog = scene.fog
    if fog.mode == "none":
        return np.ones(gbuffer.shape)
    cam = scene.camera.world_from_camera()
    eye = cam[:3, 3] if gbuffer.space == "world" else np.zeros(3)
    axis = (cam[:3, 2] if gbuffer.space == "world" else np.array([0.0, 0.0, 1.0]))
    to_p = gbuffer.position.astype(np.float64) - eye
    if fog.distance == "radial":
        r = np.linalg.norm(to_p, axis=-1)
    else:
        r = to_p @ (-axis / np.linalg.norm(axis))
    if fog.mode == "exp":
        return np.exp(-fog.density * r)
    if fog.mode == "exp2":
        return np.exp(-(fog.density * r) ** 2)
    return np.clip((fog.end - r) / (fog.end - fog.start), 0.0, 1.0)


def render(scene: Scene, gbuffer, *, aovs: bool = False, per_light: bool = False, device=None,
           stats=None, light_bands: bool = False) -> Render:
    """Shade `gbuffer` and build the layers (see the module doc). per_light shades each light alone.
    light_bands: the per-light layers are LightLayer objects, shaded a band of rows at a time (every
    light) as write_exr asks for the rows, so that only one band of them exists at once; for a
    caller that writes the Render once (the CLI). Otherwise they are (H, W, 3) arrays."""
    from .gbuffer import check_gbuffer
    from .shading import scene_materials, shade

    gbuffer = check_gbuffer(gbuffer)                 # as shade sees it (a no-op for a checked one)
    want_passes = aovs or per_light
    result = shade(scene, gbuffer, device=device, stats=stats, aovs=aovs)    # per_light needs no passes of it
    rgba, kernel_passes = result if aovs else (result, None)
    alpha = np.where(rgba[..., 3] > 0, np.asarray(gbuffer.alpha, np.float32), np.float32(0))
    own_frame = rgba.dtype == np.float32 and rgba.shape[-1] == 4 and rgba.flags.c_contiguous and rgba.flags.writeable
    out = Render(colour=rgba[..., :3], alpha=alpha, background=tuple(scene.shading.background),
                 frame=rgba if own_frame else None)
    if not want_passes:
        return out

    # float32, in place on this function's own arrays (the kernel's passes included): float64 products
    # and casts took ~0.8 s of a 1080p frame with AOVs. Each layer is then a few float32 roundings
    # from its float64 value, far inside what the sum rule is tested to (1e-5).
    a = alpha[..., None]
    f = fog_factor(scene, gbuffer).astype(np.float32)[..., None]
    af = a * f
    if aovs:
        materials = scene_materials(scene, gbuffer)
        # a background pixel's id is never checked (nor used: af is 0 there), so it is clipped into the table
        index = (np.clip(gbuffer.matid, 0, len(materials) - 1) if gbuffer.matid is not None
                 else np.zeros(gbuffer.shape, np.int32))
        ambient = np.array([m.ka for m in materials], np.float32)[index]
        ambient *= np.asarray(scene.shading.ambient, np.float32)
        ambient *= af
        emission = np.array([m.emission for m in materials], np.float32)[index]
        emission *= af
        diffuse, specular = kernel_passes["diffuse"], kernel_passes["specular"]
        diffuse *= af
        specular *= af
        out.passes = {"ambient": ambient, "emission": emission, "diffuse": diffuse, "specular": specular}
        if scene.fog.mode != "none":
            out.passes["fog"] = (a * (1.0 - f)) * np.asarray(scene.fog.color, np.float32)
        if any(scene.shading.background):
            out.passes["background"] = (1.0 - a) * np.asarray(scene.shading.background, np.float32)
    if per_light:
        # Every light alone into the same two scratch arrays (new ones per light cost the OS's
        # zeroing of ~110 MB a light at 1080p, inside the kernel); each layer is its own 3 planes
        # (a view of the scratch planes would have kept all 9 of each light's alive).
        alone = replace(scene, fog=Fog())
        if light_bands:
            bands = LightBands(alone, gbuffer, af[..., 0], device=device, stats=stats)
            for k, light in enumerate(scene.lights):
                out.lights[light_name(k, light)] = LightLayer(bands, k)
            return out
        rgba_scratch = np.empty(rgba.shape, np.float32)
        planes_scratch = np.empty((9,) + gbuffer.shape, np.float32)
        for k, light in enumerate(scene.lights):
            _, p = shade(replace(alone, lights=(light,)), gbuffer, device=device, stats=stats, aovs=True,
                         out=rgba_scratch, aov_out=planes_scratch)
            layer = np.add(p["diffuse"], p["specular"])
            layer *= af
            out.lights[light_name(k, light)] = layer
    return out



#: render(light_bands=True): the bytes of every light's layer in one band of rows (write_exr rounds
#: the band to whole bands of its own). All layers at once: 400 MB for 16 lights at 1080p, 1.6 GB at 4K.
LIGHT_BAND_BYTES = 64 << 20


class LightBands:
    """Every light's layer, alpha f (kd D_k + ks S_k), for one band of rows at a time: `rows(r0, r1)`
    shades the band holding them (each light alone on a G-buffer of those rows, into scratch arrays
    reused from band to band) unless it is the one shaded last. Bands start on a multiple of the fast
    kernel's culling tile (16 rows), so each tile sees the same pixels as in the whole frame and the
    layers are the whole-frame ones bit for bit. `band_rows` (a multiple of 16) is set from
    LIGHT_BAND_BYTES; write_exr rounds it to its own band of rows."""

    def __init__(self, alone: Scene, gbuffer, weight: np.ndarray, *, device=None, stats=None):
        from .fast import FAST_TILE

        # Passes that are not interleaved float32 (procedural ones are planar) are made so once:
        # their bands would otherwise be copied for every light of every band.
        from .gbuffer import check_gbuffer

        gbuffer = check_gbuffer(gbuffer)             # (nothing to do for a read or procedural one)
        interleaved = {name: np.ascontiguousarray(a, np.float32) for name in ("position", "normal", "albedo", "specular")
                       if (a := getattr(gbuffer, name)) is not None}
        gbuffer = mark_checked(replace(gbuffer, **interleaved))     # the same values, interleaved: clean too
        self.gbuffer, self.weight = gbuffer, weight                     # weight: (H, W) alpha f
        self.scenes = [replace(alone, lights=(light,)) for light in alone.lights]   # each light alone, made once
        self.device, self.stats = device, stats
        self.tile = FAST_TILE
        h, w = gbuffer.shape
        row_bytes = max(1, len(alone.lights)) * w * 3 * 4
        self.band_rows = max(self.tile, LIGHT_BAND_BYTES // row_bytes // self.tile * self.tile)
        self.shape = (h, w, 3)
        self.seconds = 0.0                           # wall time spent shading bands
        self._r0 = self._r1 = 0
        self._layers = None                          # (lights, rows, W, 3) float32 of rows _r0.._r1
        self._scratch = None

    def rows(self, k: int, r0: int, r1: int) -> np.ndarray:
        """Rows r0..r1 (within one band of band_rows from r0's tile row) of light k's layer."""
        if not (self._r0 <= r0 and r1 <= self._r1 and self._layers is not None):
            start = r0 - r0 % self.tile
            self._shade(start, min(self.shape[0], max(start + self.band_rows, r1)))
        return self._layers[k, r0 - self._r0:r1 - self._r0]

    def _shade(self, r0: int, r1: int) -> None:
        import time

        from .shading import shade

        t0 = time.perf_counter()
        gb, n = self.gbuffer, r1 - r0
        # rows of a checked G-buffer keep its rules (they are per pixel): marked, so no light's shade checks it
        band = mark_checked(replace(gb, **{name: getattr(gb, name)[r0:r1] for name in PASS_TAILS
                                           if getattr(gb, name) is not None}))
        w = self.shape[1]
        if self._scratch is None or self._scratch[0].shape[0] != n:
            self._scratch = (np.empty((n, w, 4), np.float32), np.empty((9, n, w), np.float32))
        if self._layers is None or self._layers.shape[1] < n:
            self._layers = np.empty((len(self.scenes), n, w, 3), np.float32)
        layers = self._layers[:, :n]
        weight = self.weight[r0:r1, :, None]
        for k, scene in enumerate(self.scenes):
            _, p = shade(scene, band, device=self.device, stats=self.stats,
                         aovs=True, out=self._scratch[0], aov_out=self._scratch[1])
            np.add(p["diffuse"], p["specular"], out=layers[k])
            layers[k] *= weight
        self._layers, self._r0, self._r1 = layers, r0, r1
        self.seconds += time.perf_counter() - t0


def light_bands_of(result: Render) -> set:
    """The LightBands behind a Render's LightLayer layers (render(light_bands=True)); none otherwise."""
    return {layer.bands for layer in result.lights.values() if isinstance(layer, LightLayer)}


def light_band_seconds(result: Render) -> float:
    """Wall time the Render's LightBands spent shading, so far."""
    return sum(b.seconds for b in light_bands_of(result))


class LightLayer:
    """One light's (H, W, 3) float32 layer from LightBands: rows by slicing (layer[r0:r1], a view into
    the current band), the whole layer by np.asarray (every band shaded: for tests and inspection)."""

    dtype = np.dtype(np.float32)

    def __init__(self, bands: LightBands, index: int):
        self.bands, self.index = bands, index
        self.shape = bands.shape

    def __getitem__(self, rows: slice) -> np.ndarray:
        r0, r1, step = rows.indices(self.shape[0])
        if step != 1:
            raise IndexError("LightLayer takes a slice of rows with step 1")
        return self.bands.rows(self.index, r0, max(r0, r1))

    def __array__(self, dtype=None, copy=None):
        whole = np.empty(self.shape, np.float32)
        for r0 in range(0, self.shape[0], self.bands.band_rows):
            r1 = min(self.shape[0], r0 + self.bands.band_rows)
            whole[r0:r1] = self[r0:r1]
        return whole if dtype is None else whole.astype(dtype)

# --- files ----------------------------------------------------------------------------------

def check_output(path, *, bits: int = 8, layers: bool = False, options=()) -> None:
    """Fail before any work if `path` cannot be written or the options do not fit its format.
    options: the names of the FORMAT_OPTIONS that were given; one that does not apply to the
    format is an error (silently ignored, it would look as if it had worked)."""
    path = Path(path)
    suffix = path.suffix.lower()
    directory = output_folder(path)
    if suffix != ".exr" and suffix not in DISPLAY_FORMATS:
        raise OutputError(f"{path}: unknown output format {suffix or '(none)'}: expected .exr, .png, .jpg or .tif")
    if layers and suffix != ".exr":
        raise OutputError(f"{path}: --aovs/--per-light write layers, which only EXR holds: use a .exr output")
    kind = "exr" if suffix == ".exr" else "display"
    wrong = [name for name in options if FORMAT_OPTIONS.get(name, kind) != kind]
    if wrong:
        applies = "EXR outputs" if kind == "display" else "PNG/JPEG/TIFF outputs (EXR stays scene-linear)"
        raise OutputError(f"{path}: {', '.join(wrong)} {'applies' if len(wrong) == 1 else 'apply'} only to "
                          f"{applies}, not to {suffix}")
    if bits not in (8, 16):
        raise OutputError(f"{path}: --bits: expected 8 or 16, got {bits}")
    if bits == 16 and suffix in (".jpg", ".jpeg"):
        raise OutputError(f"{path}: --bits 16: JPEG is 8-bit only; use .png or .tif")
    if not os.access(directory, os.W_OK):
        raise OutputError(f"{path}: cannot write: folder {directory} is not writable")
    if path.exists() and (path.is_dir() or not os.access(path, os.W_OK)):
        raise OutputError(f"{path}: cannot write: {'is a folder' if path.is_dir() else 'the file is read-only'}")


def scene_attributes(scene: Scene | None, gbuffer=None, **settings) -> dict:
    """Header attributes describing how the image was made (strings, so every format keeps them)."""
    from . import __version__

    attrs = {"Software": f"phongcl {__version__}"}
    if scene is not None:
        doc = {"camera": asdict(scene.camera), "gbuffer": asdict(scene.gbuffer), "shading": asdict(scene.shading),
               "fog": asdict(scene.fog), "lights": [asdict(light) for light in scene.lights],
               "materials": None if scene.materials is None else [asdict(m) for m in scene.materials]}
        attrs["phongcl:settings"] = json.dumps({**doc, **settings}, default=str)
        if scene.source is not None:
            attrs["phongcl:scene"] = str(scene.source)
            try:
                attrs["phongcl:sceneText"] = Path(scene.source).read_text()
            except OSError:
                pass
    if gbuffer is not None:
        attrs["phongcl:gbuffer"] = str(gbuffer.source)
        layout = gbuffer.meta.get("layout")
        if layout is not None:
            attrs["phongcl:layout"] = layout.describe()
    return attrs


def output_attributes(scene: Scene | None, gbuffer, settings: dict, *, passes=(), lights=()) -> dict:
    """Every output's header attributes: scene_attributes with the output settings, and for layered
    EXRs the sum rule of the layers (phongcl:passes)."""
    attrs = scene_attributes(scene, gbuffer, output=settings)
    if passes or lights:
        sum_rule = " + ".join(passes) if passes else ""
        attrs["phongcl:passes"] = (f"R,G,B = {sum_rule}" if sum_rule else "") + \
            (f"; diffuse + specular = {' + '.join(lights)}" if lights else "")
    return attrs


def unpremultiply(rgba: np.ndarray, background=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Straight colour of a (..., 4) float32 beauty, in place: (rgb - (1 - alpha) background) / alpha
    where alpha > 0 (the inverse of Render.rgba; with a black background, plain un-premultiplying,
    EXR's convention); pixels of alpha <= 0 keep their colour (the background, nothing to divide)."""
    alpha = rgba[..., 3:4]
    covered = alpha > 0
    if any(background):
        np.subtract(rgba[..., :3], (1.0 - alpha) * np.asarray(background, np.float32), out=rgba[..., :3],
                    where=covered)
    np.divide(rgba[..., :3], alpha, out=rgba[..., :3], where=covered)
    return rgba


def file_background(spec) -> tuple:
    """The [shading].background that a phongcl EXR's beauty was composited over (its phongcl:settings,
    scene_attributes), else black: what unpremultiply needs to recover the straight colour."""
    text = spec.get_string_attribute("phongcl:settings", "") if spec is not None else ""
    try:
        return tuple(float(v) for v in json.loads(text)["shading"]["background"]) if text else (0.0, 0.0, 0.0)
    except (ValueError, KeyError, TypeError):
        return (0.0, 0.0, 0.0)


def space_output(path, rgba: np.ndarray, space: str, *, scene: Scene | None = None, gbuffer=None,
                 exposure: float = 0.0, bits: int = 8, half: bool = False, compression: str = "zip",
                 gamma: float | None = None, log_stops=None) -> None:
    """Write a shading kernel's output converted to colour space `space` (shade(..., space=...)):
    its alpha (the kernel's hit mask) becomes the G-buffer's coverage, as render() does, and an EXR
    gets write_exr's header (the input's windows, pixel aspect and metadata; phongcl:settings and
    phongcl:sceneText). Straight alpha: the converted channels (H S V, sRGB codes ...) are not
    linear RGB, so premultiplying them would mean nothing; each pixel holds its surface's colour.
    gamma, log_stops: the shade's colour_options (None: the defaults), recorded in the file."""
    from .colour import DEFAULT_GAMMA, DEFAULT_LOG_STOPS, write_space_image

    path = Path(path)
    refuse_overwrite(path, input_files(scene, gbuffer))
    if gbuffer is not None and gbuffer.alpha is not None:
        coverage = np.asarray(gbuffer.alpha, np.float32)
        rgba[..., -1] = np.where(rgba[..., -1] > 0, coverage, np.float32(0))
    settings = {"space": space, "exposure": exposure, "bits": bits, "half": half, "compression": compression}
    attrs = output_attributes(scene, gbuffer, settings)
    image = gbuffer.meta.get("image") if gbuffer is not None else None
    exr = path.suffix.lower() == ".exr"
    if not exr:               # straight alpha, marked so (TIFF's ExtraSamples); no scene text in a display file
        attrs = {k: v for k, v in attrs.items() if k != "phongcl:sceneText"}
        attrs["oiio:UnassociatedAlpha"] = 1
    write_space_image(path, rgba, space, bits=bits, attributes=attrs, exposure=exposure,
                      gamma=DEFAULT_GAMMA if gamma is None else gamma,
                      log_stops=DEFAULT_LOG_STOPS if log_stops is None else log_stops,
                      source=image.spec if exr and image is not None else None, half=half, compression=compression,
                      window=None if exr else image_window(image),
                      background=tuple(2.0 ** float(exposure) * np.asarray(scene.shading.background))
                      if scene is not None else (0.0, 0.0, 0.0))


EXR_BAND_BYTES = 1 << 20
# Scanlines per compressed block of each EXR compression (OpenEXR): write_exr hands OpenImageIO
# bands of 4 blocks (at least 64 rows), so its two compression threads stay busy (1080p, 52
# channels, ZIP: 64-row bands 4.27 s against 4.37 for the whole image at once, 16-row ones 5.13).
EXR_MIN_BAND_ROWS = 64
EXR_BLOCK_ROWS = {"none": 1, "rle": 1, "zips": 1, "zip": 16, "piz": 32, "pxr24": 16, "b44": 32, "b44a": 32,
                  "dwaa": 32, "dwab": 256}


def exr_planes(result: Render, consume: bool = False) -> tuple[list, list[str]]:
    """The (H, W, k) arrays an EXR interleaves and their channel names: R G B A, then <layer>.R/G/B
    for each pass and light. consume: the beauty may be composited in the Render's own frame
    (Render.take_beauty)."""
    arrays, names = [result.take_beauty() if consume else result.beauty], ["R", "G", "B", "A"]
    for name, layer in list(result.passes.items()) + list(result.lights.items()):
        arrays.append(layer)
        names += [f"{name}.R", f"{name}.G", f"{name}.B"]
    return arrays, names


def interleave_rows(arrays: list, out: np.ndarray, r0: int, r1: int) -> None:
    """Rows r0..r1 of the arrays, channel after channel, into out[:r1 - r0]: in bands of ~1 MiB of
    out, each filled from every array while it is in the cache (the passes are planar views; going
    array by array over a whole frame was 7x slower with 16 per-light layers at 1080p)."""
    w = out.shape[1]
    step = max(1, EXR_BAND_BYTES // (w * out.shape[2] * 4))
    for a in range(r0, r1, step):
        b = min(r1, a + step)
        c = 0
        for array in arrays:
            out[a - r0:b - r0, :, c:c + array.shape[-1]] = array[a:b]
            c += array.shape[-1]


def exr_layers(result: Render, consume: bool = False) -> tuple[np.ndarray, list[str]]:
    """(H, W, C) float32 and channel names (exr_planes, interleaved)."""
    arrays, names = exr_planes(result, consume)
    if len(arrays) == 1:                             # beauty only: already float32, no copy
        return arrays[0], names
    h, w = arrays[0].shape[:2]
    pixels = np.empty((h, w, len(names)), np.float32)
    interleave_rows(arrays, pixels, 0, h)
    return pixels, names


def check_compression(path, compression: str) -> None:
    if compression not in EXR_COMPRESSIONS:
        raise OutputError(f"{path}: --compression: expected one of {', '.join(EXR_COMPRESSIONS)}, got {compression!r}")


def write_exr(path, result: Render, *, image=None, attributes: dict | None = None, half: bool = False,
              compression: str = "zip", consume: bool = False) -> None:
    """Scene-linear EXR: beauty RGBA plus layers. `image` (phongcl.layouts.ImageFile of the input)
    supplies the data/display windows, pixel aspect and metadata to keep. consume: see exr_layers."""
    import OpenImageIO as oiio

    path = Path(path)
    check_compression(path, compression)
    arrays, names = exr_planes(result, consume)
    h, w = arrays[0].shape[:2]
    c = len(names)

    spec = oiio.ImageSpec(w, h, c, "half" if half else "float")
    if image is not None and image.spec is not None:
        carry_header(spec, image.spec)
    spec.channelnames = tuple(names)
    spec.alpha_channel = 3
    spec.attribute("compression", compression)
    for key, value in (attributes or {}).items():
        spec.attribute(key, value)
    if len(arrays) == 1:
        write_image_spec(path, spec, arrays[0])
        return
    # With layers, the interleaved frame is never made whole: OpenImageIO takes it band by band
    # (with 16 light layers at 1080p it was 430 MB more at the peak, and its first touches).
    rows = max(EXR_MIN_BAND_ROWS, 4 * EXR_BLOCK_ROWS[compression])
    for bands in light_bands_of(result):             # whole file bands in each band of shaded lights
        bands.band_rows = max(rows, bands.band_rows // rows * rows)
    band = np.empty((min(rows, h), w, c), np.float32)

    def rows_of(r0: int, r1: int) -> np.ndarray:
        interleave_rows(arrays, band, r0, r1)
        return band[:r1 - r0]

    write_image_spec(path, spec, rows_of, band_rows=rows)


def tonemap_reinhard(rgb: np.ndarray) -> np.ndarray:
    """Reinhard's global operator on Rec. 709 luminance: rgb * (1 / (1 + L)); hue is kept. In the
    precision of rgb (float32 or float64)."""
    lum = rgb @ LUMA_709.astype(rgb.dtype)
    return rgb / (1.0 + np.maximum(lum, 0.0))[..., None]


def display_pixels(result: Render, *, exposure: float = 0.0, tonemap: str = "none", with_alpha: bool = True,
                   device=None) -> np.ndarray:
    """Encoded display values in [0, 1], float32: (H, W, 4) straight RGBA, or (H, W, 3) over the
    background. Exposure, tone mapping and the clip to [0, 1] are float32 NumPy; the sRGB encoding runs
    on the device (phongcl.colour's fast kernel; measured against the float64 formula, float32 result
    rounding included: at most 2.1e-7 absolute, 1.1e-6 relative just above the linear/power break at
    x ~ 0.0033, 6.3e-7 above 0.01; colour_fast.h's 5.2e-7 bounds x^e alone. A 16-bit code's step is
    1.5e-5. NumPy's float64 power took ~0.5 s of a 1080p PNG's ~0.6 s here)."""
    from .colour import check_exposure, convert

    exposure = check_exposure(exposure)
    if tonemap not in TONEMAPS:
        raise OutputError(f"--tonemap: expected one of {', '.join(TONEMAPS)}, got {tonemap!r}")
    h, w = np.shape(result.alpha)
    linear = np.empty((h, w, 4 if with_alpha else 3), np.float32)
    rgb = linear[..., :3]
    np.copyto(rgb, result.colour if with_alpha else result.beauty[..., :3])
    if exposure:
        rgb *= np.float32(2.0 ** float(exposure))
    if tonemap == "reinhard":
        rgb[...] = tonemap_reinhard(rgb)
    np.clip(rgb, 0.0, 1.0, out=rgb)
    if with_alpha:
        np.clip(result.alpha, 0.0, 1.0, out=linear[..., 3])
    return convert(linear, "rgb", "srgb", device=device)


def write_display(path, result: Render, *, exposure: float = 0.0, tonemap: str = "none", bits: int = 8,
                  attributes: dict | None = None, device=None, window=None) -> None:
    """PNG/JPEG/TIFF, sRGB, 8 or 16 bits (see the module doc); window: the G-buffer file's
    (images.image_window), whose display window the image fills (images.in_display_window)."""
    import OpenImageIO as oiio

    path = Path(path)
    jpeg = path.suffix.lower() in (".jpg", ".jpeg")
    check_output(path, bits=bits)
    encoded = display_pixels(result, exposure=exposure, tonemap=tonemap, with_alpha=not jpeg, device=device)
    scale, dtype, type_name = (255.0, np.uint8, "uint8") if bits == 8 else (65535.0, np.uint16, "uint16")
    encoded *= np.float32(scale)
    fill = None
    if window is not None:            # the surround is what a background pixel holds: the background, alpha 0
        bg = np.asarray(result.background, np.float32).reshape(1, 1, 3)
        empty = Render(colour=bg.copy(), alpha=np.zeros((1, 1), np.float32), background=tuple(result.background))
        fill = np.rint(display_pixels(empty, exposure=exposure, tonemap=tonemap, with_alpha=not jpeg, device=device)
                       * np.float32(scale))[0, 0].astype(dtype)
    data = in_display_window(np.rint(encoded, out=encoded).astype(dtype), window, fill)
    h, w, c = data.shape

    spec = oiio.ImageSpec(w, h, c, type_name)
    spec.channelnames = ("R", "G", "B", "A")[:c]
    if c == 4:
        spec.alpha_channel = 3
        spec.attribute("oiio:UnassociatedAlpha", 1)
    spec.attribute("oiio:ColorSpace", "sRGB")
    for key, value in (attributes or {}).items():
        spec.attribute(key, value)
    write_image_spec(path, spec, data)


def write_output(path, result: Render, *, scene: Scene | None = None, gbuffer=None, exposure: float | None = None,
                 tonemap: str | None = None, bits: int | None = None, half: bool | None = None,
                 compression: str | None = None, consume: bool = False, device=None) -> None:
    """Write `result` to `path` by its suffix: .exr (linear, layers) or a display format (its sRGB
    encoding on `device`, default: phongcl's default device); never over the scene or G-buffer file
    given as `scene` / `gbuffer` (OutputError).
    consume=True lets an EXR's beauty be composited in the Render's own frame (Render.take_beauty),
    which spends `result`: for a caller that writes it once and drops it (the CLI).
    exposure, tonemap, bits, half, compression: None is OUTPUT_DEFAULTS'; a setting that differs
    from it where the format does not use it is refused (check_output)."""
    path = Path(path)
    refuse_overwrite(path, input_files(scene, gbuffer))
    given = {"--exposure": exposure, "--tonemap": tonemap, "--bits": bits, "--half": half, "--compression": compression}
    changed = [name for name, value in given.items() if output_setting(name, value) != OUTPUT_DEFAULTS[name]]
    exposure, tonemap, bits, half, compression = (output_setting(name, value) for name, value in given.items())
    check_output(path, bits=bits, layers=bool(result.passes or result.lights), options=changed)
    settings = {"exposure": exposure, "tonemap": tonemap, "bits": bits, "half": half, "compression": compression,
                "layers": list(result.passes) + list(result.lights)}
    attrs = output_attributes(scene, gbuffer, settings, passes=list(result.passes), lights=list(result.lights))
    if path.suffix.lower() == ".exr":
        image = gbuffer.meta.get("image") if gbuffer is not None else None
        write_exr(path, result, image=image, attributes=attrs, half=half, compression=compression,
                  consume=consume)
    else:
        attrs = {k: v for k, v in attrs.items() if k != "phongcl:sceneText"}
        image = gbuffer.meta.get("image") if gbuffer is not None else None
        write_display(path, result, exposure=exposure, tonemap=tonemap, bits=bits, attributes=attrs, device=device,
                      window=image_window(image))
