"""The fast shading path: kernels/shade_fast.cl, with tiled light culling and banded (bounded-memory) work.

`shading.shade` uses this path when `unsupported(...)` returns None (engine "auto" or "fast") and
the readable kernels/shade.cl otherwise (engine "simple", a pow implementation other than exp2, more
than MAX_LIGHTS lights, a goniometric table with no even grid, a device whose __constant memory
cannot hold the light table). Both compute the model of
phongcl.reference; the fast one
uses the inline approximations of kernels/fast_math.h (error bounds stated there and tested in
tests/test_fast.py).

What makes it fast, besides the kernel itself:
- The G-buffer's own interleaved (H, W, 3) arrays go to the device as they are (no planar re-layout,
  no float conversion); on a device sharing host memory (PoCL CPU) the buffers wrap the numpy
  arrays (CL_MEM_USE_HOST_PTR) and the kernel writes straight into the output array.
- Culling: where point/spot/Warn/goniometric lights have finite ranges, `pack_bounds` finds the box
  around each 16-pixel pack's surface points (one pass in row order), `cull_tiles` lists for each
  16x16 tile the lights whose range sphere meets the union of its packs' boxes, and the shading kernel
  loops over that list only. The result is the same as shading every light (a light left out
  contributes exactly 0 to the tile), so culling needs no error bound of its own.
- Bands: the image is shaded in bands of whole rows of at most `band_pixels` pixels, so the device
  working set (band inputs, band output, tile lists, pack boxes) is bounded whatever the image size.
- Goniometric tables go on an even grid of both angles that keeps every angle of the file
  (phongcl.ies.even_grid: the added angles get the file's bilinear values, so the interpolated light is the
  same), so the kernel finds a cell with a multiply instead of two binary searches, and each cell's
  four corners sit together (`goniometric_pack`).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pyopencl as cl

from . import structs
from .gbuffer import GBuffer
from .ies import EVEN_GRID_MAX_CELLS, EVEN_GRID_UNIT, even_grid
from .runtime import Runtime, event_seconds
from .scene import FLOAT32_MAX, FLOAT32_MIN_NORMAL, UNBOUNDED, Scene
from .shading import aov_passes, model_defines, output_arrays, output_space

FAST_PACK = structs.FAST_PACK     # pixels per work-item (kernels/pack16.h), of shade_fast.cl and gbuffer.cl
FAST_TILE = structs.FAST_TILE     # culling tile edge, pixels
SUPPORTED_KINDS = ("directional", "point", "spot", "warn", "goniometric")
MAX_LIGHTS = 512          # 128 B each: stays inside the 64 KiB of __constant every OpenCL 1.2 device has
DEFAULT_BAND_PIXELS = 1 << 21   # ~2 M pixels per band: 1080p in one band, 8K in 16
BUILD_OPTIONS = structs.FAST_BUILD_OPTIONS
LOCAL_SIZE = "auto"   # cpu_local_size on CPU devices, else the driver's choice (None)
GROUPS_PER_UNIT = 16  # cpu_local_size: at least this many work-groups per compute unit where rows allow
MAX_GROUP_ROWS = 16   # cpu_local_size: rows of packs per work-group at most (a power of two)
SPEC_FLOOR = 2.0 ** -24         # specular terms below this are skipped (absolute error < 6e-8 * ks * I)
POW_INT_MAX = structs.FAST_POW_INT_MAX   # integer exponents up to it are squared (kernels/fast_math.h)

_F4 = (np.float32, 4)
fast_light_dtype = np.dtype([("position", _F4), ("color", _F4), ("attenuation", _F4), ("direction", _F4),
                             ("halfway", _F4), ("cone", _F4), ("flap_min", _F4), ("flap_max", _F4)], align=True)
fast_material_dtype = np.dtype([("diffuse", _F4), ("specular", _F4), ("base", _F4)], align=True)
fast_params_dtype = np.dtype([("eye", _F4), ("view_dir", _F4), ("forward", _F4), ("background", _F4),
                              ("fog_color", _F4), ("fog", _F4), ("output_encode", _F4), ("output_toe", _F4),
                              ("n_dir", np.int32), ("n_point", np.int32), ("n_spot", np.int32),
                              ("n_warn", np.int32), ("n_materials", np.int32), ("width", np.int32), ("rows", np.int32),
                              ("tiles_x", np.int32), ("list_stride", np.int32), ("fog_mode", np.int32),
                              ("fog_planar", np.int32), ("row0", np.int32), ("stride_P", np.int32),
                              ("stride_N", np.int32), ("stride_albedo", np.int32), ("stride_specular", np.int32),
                              ("n_gonio", np.int32), ("pad", np.int32, 3)],
                             align=True)
FLAP_LIMIT = 1e18              # flap bounds are clamped to +-this and 1/flap softness to at most this (no overflow)
fast_goniometric_dtype = np.dtype([("vertical", _F4), ("horizontal", _F4), ("table", np.int32),
                                   ("n_vertical_cells", np.int32), ("n_horizontal_cells", np.int32),
                                   ("pad", np.int32)], align=True)
FAST_STRUCTS = {"FastLight": fast_light_dtype, "FastGoniometric": fast_goniometric_dtype,
                "FastMaterial": fast_material_dtype, "FastParams": fast_params_dtype}


def integer_exponents(exponents: np.ndarray) -> np.ndarray:
    """Each exponent where repeated squaring can take it (an integer in 1..POW_INT_MAX: pow_int_fast), else 0."""
    exponents = np.asarray(exponents, np.float64)
    return np.where((exponents == np.floor(exponents)) & (exponents >= 1) & (exponents <= POW_INT_MAX), exponents, 0.0)


# --- scene-level rules ------------------------------------------------------------------------

def threshold_range(light, threshold: float) -> float:
    """Distance where att * max(colour * intensity) (goniometric: times the table's peak candela) falls
    to `threshold` (UNBOUNDED if it never does).

    Solves a0 + a1 d + a2 d^2 = I_max / threshold for d >= 0."""
    if threshold <= 0 or light.type not in ("point", "spot", "warn", "goniometric"):
        return UNBOUNDED                              # directional: no distance
    a0, a1, a2 = light.attenuation
    k = light.peak_intensity / threshold
    if k <= a0:
        # never as bright as the threshold: range 0, which every engine's d > 0 test excludes (1e-6,
        # then FLT_MIN, had lit surfaces within them, where the reference's threshold gives no light)
        return 0.0
    if a1 <= 0 and a2 <= 0:
        return UNBOUNDED                              # constant attenuation: no finite range
    # the root as 2c / (b + sqrt(b^2 + 4ac)): (-b + sqrt(...)) / 2a cancels to 0 where a2 << a1
    # (a2 = 1e-20 beside a1 = 1 had given range 0, the light off), and this form is a1's linear root at a2 = 0
    return 2.0 * (k - a0) / (a1 + math.sqrt(a1 * a1 + 4.0 * a2 * (k - a0)))


def threshold_ranges(scene: Scene) -> Scene:
    """The scene with each light's range cut to where it falls below [shading] light_threshold.

    Every engine (and the reference, given this scene) then sees the same finite ranges; the
    difference to the unthresholded scene is at most threshold * (kd + ks) per light and pixel."""
    threshold = getattr(scene.shading, "light_threshold", 0.0)
    if not threshold:
        return scene
    lights = tuple(replace(l, range=min(l.range, threshold_range(l, threshold))) for l in scene.lights)
    return replace(scene, lights=lights)


#: how far a positional light may be from every surface point for the fast path: its |L|^2 is a float32,
#: which overflows from 1.8e19 (the light was then out of range: a point light 2e19 away had been
#: dropped, the image ambient only); the readable kernel's length() takes any distance
FAR_LIGHT = 1e19

_POSITION_BOUNDS: dict = {}      # id(position array) -> (weak reference to it, largest |value| in it)


def position_bound(gbuffer: GBuffer, *, hits_only: bool = False) -> float:
    """The largest |coordinate| in the G-buffer's position pass: the whole array's (a minimum and a
    maximum, ~1.7 ms at 1080p, once per array; NaN where a background point holds a NaN, which the
    background rule leaves, and a far sentinel's where one holds that), or with hits_only the hit
    pixels' own finite points, computed per call since it depends on the coverage too (cached with
    the array alone, a GBuffer of another alpha over the same positions had reused it). Values
    changed in place are not seen again."""
    import weakref

    position = gbuffer.position
    if hits_only:
        hit = position[gbuffer.hit]
        hit = hit[np.isfinite(hit).all(axis=-1)]
        return float(np.abs(hit).max()) if hit.size else 0.0
    entry = _POSITION_BOUNDS.get(id(position))
    if entry is not None and entry[0]() is position:
        return entry[1]
    bound = float(max(-position.min(), position.max())) if position.size else 0.0   # no |P| temporary
    key = id(position)
    try:
        _POSITION_BOUNDS[key] = (weakref.ref(position, lambda _, key=key: _POSITION_BOUNDS.pop(key, None)), bound)
    except TypeError:                # not weakly referable (a subclass without slots): not cached
        pass
    return bound


def _far_light_reason(scene: Scene, positional: list, shift: float, bound: float) -> str | None:
    """Why a positional light may be too far from a surface point for the fast path, given the
    largest |coordinate| of the points (`bound`; NaN counts as too far) and of the eye for a
    view-space G-buffer (`shift`)."""
    farthest = {id(l): math.sqrt(3.0) * (float(np.abs(l.position).max()) + shift + bound) for l in positional}
    if not max(farthest.values()) <= FAR_LIGHT:
        return (f"a light that may be more than {FAR_LIGHT:.0e} units from a surface point (fast path: "
                "|L|^2 in float32)")
    # a Warn light's flaps are clamped to +-FLAP_LIMIT along its axes (unbounded ones too)
    if any(l.type == "warn" and farthest[id(l)] > FLAP_LIMIT for l in positional):
        return f"a Warn light that may be more than {FLAP_LIMIT:.0e} units from a surface point (its flaps)"
    # the Phong point lights' one-rsqrt path assumes no surface beyond PHONG_SHORTCUT_FAR from a light
    # whose d att_den stays small (phong_point_ranges); it is taken where no point light has a linear
    # term once packed: a0, a1, a2 scaled by the largest and stored as float32, as shade decides
    points = [l for l in positional if l.type == "point"]
    if scene.shading.specular == "phong" and points:
        colour = np.array([np.asarray(l.color, np.float64) * l.intensity for l in points])
        _, scaled = scaled_attenuation(colour, np.array([l.attenuation for l in points], np.float64))
        linear = scaled[:, 1].astype(np.float32)
        if not linear.any() and any(farthest[id(l)] > PHONG_SHORTCUT_FAR for l in points):
            return (f"a Phong point light that may be more than {PHONG_SHORTCUT_FAR:.0e} units from a surface "
                    "point (the fast path's one-rsqrt shortcut)")
    return None


def unsupported(scene: Scene, gbuffer: GBuffer, *, runtime: Runtime | None = None) -> str | None:
    """Why the fast path cannot shade this, or None when it can (AOVs included: WRITE_AOVS)."""
    kinds = sorted({l.type for l in scene.lights} - set(SUPPORTED_KINDS))
    if kinds:
        return f"light kind(s) {', '.join(kinds)} (fast path: {', '.join(SUPPORTED_KINDS)})"
    if scene.shading.pow != "exp2":
        return f"[shading] pow = {scene.shading.pow!r} (fast path: its own exp2(ns log2 x))"
    for light in scene.lights:
        if light.type == "goniometric" and even_grid(light.photometry) is None:
            return (f"goniometric light table {light.photometry.source}: its angles are on no even grid of at "
                    f"most {EVEN_GRID_MAX_CELLS} cells with a step a multiple of {EVEN_GRID_UNIT} degree")
    if len(scene.lights) > MAX_LIGHTS:
        return f"{len(scene.lights)} lights (fast path: at most {MAX_LIGHTS})"
    positional = [l for l in scene.lights if l.type != "directional"]
    if positional:
        # |L| <= sqrt(3) (max |light coordinate| + max |point coordinate|), in the G-buffer's space:
        # a view-space one's lights are moved by the eye, so the eye's distance is added
        shift = float(np.abs(scene.camera.world_from_camera()[:3, 3]).max()) if gbuffer.space == "view" else 0.0
        reason = _far_light_reason(scene, positional, shift, position_bound(gbuffer))
        if reason is not None:       # the whole array's bound may be a background sentinel's or NaN: the hits'
            reason = _far_light_reason(scene, positional, shift, position_bound(gbuffer, hits_only=True))
        if reason is not None:
            return reason
    if runtime is not None and runtime.device.max_constant_buffer_size < MAX_LIGHTS * fast_light_dtype.itemsize:
        return "device constant memory too small"
    return None


# --- packing ----------------------------------------------------------------------------------

def goniometric_pack(lights) -> tuple[np.ndarray, np.ndarray]:
    """(FastGoniometric records, float4 cell corners) of the goniometric lights among `lights` (kernel
    order; each has an even grid, see `unsupported`): each distinct Photometry's cells once
    (kernels/shade_fast.h)."""
    gonio = [l for l in lights if l.type == "goniometric"]
    records = np.zeros(max(len(gonio), 1), fast_goniometric_dtype)
    parts, offsets, size = [], {}, 0
    for k, light in enumerate(gonio):
        v, h, cd = even_grid(light.photometry)
        if id(light.photometry) not in offsets:
            offsets[id(light.photometry)] = size
            corners = np.stack([cd[:-1, :-1], cd[:-1, 1:], cd[1:, :-1], cd[1:, 1:]], axis=-1)
            parts.append(corners.reshape(-1, 4).astype(np.float32))
            size += parts[-1].shape[0]
        rec = records[k]
        first_v, last_v, first_h, last_h = (math.radians(a) for a in (v[0], v[-1], h[0], h[-1]))
        rec["vertical"] = (first_v, last_v, (len(v) - 1) / (last_v - first_v), 0.0)
        rec["horizontal"] = (first_h, last_h, (len(h) - 1) / (last_h - first_h), 0.0)
        rec["table"] = offsets[id(light.photometry)]
        rec["n_vertical_cells"], rec["n_horizontal_cells"] = len(v) - 1, len(h) - 1
    if size >= 2 ** 29:
        raise ValueError(f"goniometric tables of {size} cells: the fast kernel indexes their floats (4 per cell) "
                         "with 32-bit ints")
    return records, (np.concatenate(parts) if parts else np.zeros((1, 4), np.float32))


def scaled_attenuation(colour: np.ndarray, attenuation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each light's attenuation (a0, a1, a2) and its colour divided by its largest coefficient:
    colour / (a0 + a1 d + a2 d^2) is the same, and the fast kernel's + 1e-30 terms
    (which keep 1/d and 1/att_den finite) stay far below the sums they are added to (a0 = 1e-30 with
    intensity 1e-30 had come out 0.8 of its brightness, a2 = 1e-20 1e-5 of it). A light whose colour
    would leave float32 keeps its own (float64 in, float64 out)."""
    colour, attenuation = np.asarray(colour, np.float64), np.asarray(attenuation, np.float64)
    largest = attenuation.max(axis=-1, keepdims=True)
    scale = np.where(largest > 0, largest, 1.0)
    ok = np.all(colour / scale <= FLOAT32_MAX, axis=-1, keepdims=True)
    scale = np.where(ok, scale, 1.0)
    return colour / scale, attenuation / scale


#: the Phong point-light path of shade_fast.cl without a linear term (ATT_NO_LINEAR) takes one rsqrt of
#: d^2 att_den^2, which float32 holds for d att_den up to about 1e18 (see there)
PHONG_SHORTCUT_D_ATT_MAX = 1e18
#: distances from a light beyond which no G-buffer is taken to hold a surface it lights (a light of
#: constant attenuation reaches d att_den = 1e18 only there)
PHONG_SHORTCUT_FAR = 1e15


def phong_point_ranges(lights: np.ndarray, n_dir: int, n_point: int) -> np.ndarray | None:
    """Range^2 of each point light for that path (packed lights, attenuation scaled as
    scaled_attenuation does): its own, or cut where d att_den reaches PHONG_SHORTCUT_D_ATT_MAX if
    that is beyond PHONG_SHORTCUT_FAR or what lies beyond (colour / att_den there) is below 2^-24;
    None where a light's is not, and the general path must shade (a light ~1e6 units off with a2 = 1 and intensity 1e12 had come out 8x
    too bright through the shortcut, or NaN)."""
    point = lights[n_dir:n_dir + n_point]
    a0, a2 = (point["attenuation"][:, i].astype(np.float64) for i in (0, 2))
    peak = point["color"][:, :3].astype(np.float64).max(axis=-1)
    # d where a2 d^3 + a0 d = C: the cubic's one real root, as u - p / (3 u) (no cancellation)
    c = PHONG_SHORTCUT_D_ATT_MAX
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        p, q = a0 / a2, c / a2
        u = np.cbrt(q / 2 + np.sqrt(q * q / 4 + p ** 3 / 27))
        linear = c / np.where(a0 > 0, a0, 1.0)            # a2 = 0 (or the cubic's root not finite): a0 d = C
        cut = np.where(a2 > 0, u - p / (3 * u), linear)
        cut = np.where(np.isfinite(cut), cut, linear) * 0.99
        beyond = peak / (a0 + a2 * cut * cut)
    range2 = point["position"][:, 3].astype(np.float64)
    cut2 = cut * cut
    if np.any((range2 > cut2) & ~(beyond < SPEC_FLOOR) & (cut < PHONG_SHORTCUT_FAR)):
        return None
    return np.minimum(range2, cut2)


def _recip_where_positive(x: np.ndarray) -> np.ndarray:
    """1/x where x > 0, else 0 (float64)."""
    x = np.asarray(x, np.float64)
    return np.divide(1.0, x, out=np.zeros_like(x), where=x > 0)


def pack(scene: Scene, gbuffer: GBuffer):
    """(params, lights, materials, counts, goniometric records, goniometric tables) for shade_fast.cl;
    counts = (n_dir, n_point, n_spot, n_warn, n_gonio)."""
    from .shading import lights_in_kernel_order, pack_lights, pack_params, scene_materials

    materials = scene_materials(scene, gbuffer)
    base_params, to_space = pack_params(scene, gbuffer, len(materials))
    view_dir = base_params["view_dir"][0, :3].astype(np.float64)
    records, kind_counts = pack_lights(scene, to_space, view_dir)
    counts = tuple(kind_counts[structs.LIGHT_KINDS.index(k)] for k in SUPPORTED_KINDS)

    n = sum(counts)
    lights = np.zeros(max(n, 1), fast_light_dtype)
    rec = records[:n]                                 # in kernel order: directional, point, spot, Warn, goniometric
    first_warn, first_gonio = sum(counts[:3]), sum(counts[:4])
    lights["position"][:n, :3] = rec["position"][:, :3]
    # range^2, capped at float32's largest (the kernel compares d^2 in float32; a cap at 1e30 had
    # dropped unbounded lights beyond 1e15 units; now beyond 1.8e19, where d^2 itself overflows)
    lights["position"][:n, 3] = np.minimum(rec["position"][:, 3].astype(np.float64) ** 2, FLOAT32_MAX)
    colour, attenuation = scaled_attenuation(rec["color"][:, :3], rec["attenuation"][:, :3])
    lights["color"][:n, :3], lights["attenuation"][:n, :3] = colour, attenuation
    sign = np.where(np.arange(n) < counts[0], -1.0, 1.0)[:, None]  # directional: toward the light
    lights["direction"][:n, :3] = sign * rec["direction"][:, :3]
    lights["halfway"][:n, :3] = rec["halfway"][:, :3]
    cos_outer, cos_inner, exponent = (rec["cone"][:, i].astype(np.float64) for i in range(3))
    lights["cone"][:n] = np.stack([cos_outer, _recip_where_positive(cos_inner - cos_outer), exponent,
                                   integer_exponents(exponent)], axis=-1)
    lights["halfway"][first_warn:n, :3] = rec["frame_y"][first_warn:, :3]     # Warn, goniometric: frame y
    lights["cone"][first_gonio:n] = 0.0                                       # goniometric: the table is elsewhere
    warn = slice(first_warn, first_gonio)                                     # Warn: the flap box
    lights["flap_min"][warn, :3] = np.clip(rec["flap_min"][warn, :3], -FLAP_LIMIT, FLAP_LIMIT)
    lights["flap_max"][warn, :3] = np.clip(rec["flap_max"][warn, :3], -FLAP_LIMIT, FLAP_LIMIT)
    lights["flap_min"][warn, 3] = np.minimum(_recip_where_positive(rec["cone"][warn, 3]), FLAP_LIMIT)

    phong = scene.shading.specular == "phong"
    ambient = np.asarray(scene.shading.ambient, np.float64)
    mats = np.zeros(len(materials), fast_material_dtype)
    if materials:                                     # as arrays: per material, this had cost ~15 us each call
        shininess = np.array([m.shininess for m in materials], np.float64)
        mats["diffuse"][:, :3] = [m.kd for m in materials]
        mats["diffuse"][:, 3] = shininess
        # S = base^e < 2^-24 where base < 2^(-24/e): e = ns (Phong, base V.R) or ns/2 (Blinn, base (N.H)^2)
        exponent = shininess if phong else 0.5 * shininess
        mats["specular"][:, :3] = [m.ks for m in materials]
        mats["specular"][:, 3] = SPEC_FLOOR ** (1.0 / exponent)
        mats["base"][:, :3] = (np.array([m.emission for m in materials], np.float64)
                               + np.array([m.ka for m in materials], np.float64) * ambient)
        mats["base"][:, 3] = integer_exponents(exponent)

    fog = scene.fog
    p = np.zeros(1, fast_params_dtype)
    for key in ("eye", "view_dir", "forward"):
        p[key] = base_params[key]
    p["background"][0, :3] = scene.shading.background
    p["fog_color"][0, :3] = fog.color
    span = fog.end - fog.start
    # 1/(end - start) kept a normal float32: above 8.5e37 it is a denormal, which -cl-denorms-are-zero
    # made 0 (full fog everywhere); FLT_MIN instead changes f only for points ~1e37 away
    p["fog"][0] = (fog.density, fog.start, max(1.0 / span, FLOAT32_MIN_NORMAL) if span > 0 else 0.0, fog.end)
    p["n_dir"], p["n_point"], p["n_spot"], p["n_warn"], p["n_gonio"] = counts
    p["n_materials"] = len(materials)
    p["fog_mode"] = structs.FOG_MODES.index(fog.mode)
    p["fog_planar"] = int(fog.distance == "planar")
    gonio, gonio_quads = goniometric_pack(lights_in_kernel_order(scene))
    return p, lights, mats, counts, gonio, gonio_quads


def build_defines(scene: Scene, gbuffer: GBuffer, culled: bool) -> dict:
    """The scene's -D options of kernels/shade_fast.cl: those shade.cl shares, and CULLED (use the tile
    lists). shade adds ATT_NO_LINEAR, GONIOMETRIC and WRITE_AOVS, and the output space's."""
    defines = model_defines(scene, gbuffer)
    if culled:
        defines["CULLED"] = None
    return defines


def should_cull(scene: Scene) -> bool:
    """Cull when at least two point/spot/Warn/goniometric lights exist and one of them has a finite range."""
    local = [l for l in scene.lights if l.type != "directional"]
    return len(local) >= 2 and any(l.range < UNBOUNDED / 2 for l in local)


def kernels(rt: Runtime, scene: Scene, gbuffer: GBuffer, culled: bool, defines: dict | None = None) -> tuple:
    """(shade_fast, cull_tiles, pack_bounds) of shade_fast.cl built for the scene; the last two None
    unless culled. The runtime's cached kernels: a cl.Kernel made anew each call cost ~1 ms of
    pyopencl's argument-handler set-up."""
    names = ("shade_fast", "cull_tiles", "pack_bounds") if culled else ("shade_fast",)
    found = rt.kernels("shade_fast.cl", names, {**build_defines(scene, gbuffer, culled), **(defines or {})},
                       BUILD_OPTIONS)
    return found if culled else (found[0], None, None)


# --- running ----------------------------------------------------------------------------------

def _source(a: np.ndarray | None, dtype) -> tuple[np.ndarray | None, int]:
    """(array to hand to the device, plane stride in elements) for an (H, W, 3) or (H, W) pass, with
    no copy when it already is float32/int32 and either interleaved-contiguous (stride 0) or planar
    in memory (np.moveaxis(a, -1, 0) contiguous, as procedural G-buffers are: stride H*W)."""
    if a is None:
        return None, 0
    if a.dtype == dtype and a.flags.c_contiguous:
        return a, 0
    if a.ndim == 3 and a.dtype == dtype:
        planes = np.moveaxis(a, -1, 0)
        if planes.flags.c_contiguous:
            return planes, a.shape[0] * a.shape[1]
    return np.ascontiguousarray(a, dtype=dtype), 0


def _band(a: np.ndarray, stride: int, r0: int, r1: int) -> np.ndarray:
    """Rows r0..r1 of a source as a contiguous array (a copy only for planar sources)."""
    if stride:
        return np.ascontiguousarray(a[:, r0:r1])
    return a[r0:r1]


def cpu_local_size(packs_x: int, rows: int, compute_units: int, max_items: int) -> tuple[int, int] | None:
    """The work-group shape for shade_fast on a CPU device: whole rows of packs (consecutive memory)
    by a power of two <= 16 rows (which divides the launch's rows, a multiple of 16), the most rows
    that still leave GROUPS_PER_UNIT groups per compute unit. Why: PoCL's own choice makes as few
    groups as fit its 4096-item limit, e.g. 4 of (32 packs x 128 rows) at 512x512, which the two
    threads could not share evenly (1.28x slower than (32, 16)); at 1080p it made 32 and was as
    fast as any shape tried, while 2000 small groups cost 3-6%. None where a row of packs alone
    exceeds max_items (the driver's choice)."""
    if packs_x > max_items:
        return None
    rows_per_group = MAX_GROUP_ROWS
    while rows_per_group > 1 and (packs_x * rows_per_group > max_items
                                  or rows // rows_per_group < GROUPS_PER_UNIT * compute_units):
        rows_per_group //= 2
    return packs_x, rows_per_group


def shade(scene: Scene, gbuffer: GBuffer, rt: Runtime, stats, *, cull: bool | None = None,
          band_pixels: int | None = None, local_size: tuple[int, int] | str | None = LOCAL_SIZE,
          defines: dict | None = None, zero_copy: bool | None = None, out_channels: int = 4,
          aovs: bool = False, out: np.ndarray | None = None, aov_out: np.ndarray | None = None,
          output_constants: tuple | None = None):
    """Shade with shade_fast.cl. Returns (H, W, 4) float32 linear RGBA like shading.shade; with
    aovs=True also its passes ("ambient_emission", "diffuse" = kd D, "specular" = ks S: (H, W, 3)
    float32, linear, before fog, 0 on background), as shading.shade gives them.

    cull: None = `should_cull(scene)`; band_pixels: most pixels per band (rows are whole, a band is a
    multiple of 16 rows unless it is the last); local_size: work-group shape (None: the driver's;
    "auto": cpu_local_size on CPU devices, else the driver's);
    defines: extra -D options (e.g. {"FAST_MATH": "FAST_MATH_PORTABLE"} to test the portable math);
    zero_copy: None = where the device shares host memory; False forces band copies (tests);
    out_channels: floats per output pixel (4 = RGBA; fewer with OUTPUT_SPACE defines, see shade_to_space);
    output_constants: the params' output_encode and output_toe for OUTPUT_SPACE (colour.output_constants).
    out: the array to shade into (shading.output_arrays: (H, W, out_channels) float32), else a new one.
    aov_out: with aovs, the (9, H, W) float32 array of the AOV planes (the passes are views of it), else a new one.

    Memory: on a device sharing host memory the buffers wrap the G-buffer's arrays and the output
    array (nothing is copied) and only one band's tile lists and pack boxes are extra; elsewhere each
    band is copied in and out, so the device holds one band of inputs, outputs, lists and boxes."""
    import time

    culled = should_cull(scene) if cull is None else bool(cull)
    params, lights, mats, counts, gonio, gonio_quads = pack(scene, gbuffer)
    if output_constants is not None:
        params["output_encode"][0], params["output_toe"][0] = output_constants
    n_cull = sum(counts[1:])
    culled = culled and n_cull > 0

    if counts[1] and not lights["attenuation"][counts[0]:counts[0] + counts[1], 1].any():
        ranges = phong_point_ranges(lights, counts[0], counts[1]) if scene.shading.specular == "phong" else None
        if scene.shading.specular != "phong" or ranges is not None:    # a cheaper point-light path (shade_fast.cl)
            defines = {"ATT_NO_LINEAR": None, **(defines or {})}
            if ranges is not None:
                lights["position"][counts[0]:counts[0] + counts[1], 3] = ranges
    if aovs:
        defines = {"WRITE_AOVS": None, **(defines or {})}
    if counts[4]:
        defines = {"GONIOMETRIC": None, **(defines or {})}     # the goniometric loop (shade_fast.cl)
    builds_before = rt.build_seconds
    shade_kernel, cull_kernel, bounds_kernel = kernels(rt, scene, gbuffer, culled, defines)
    stats.build += rt.build_seconds - builds_before

    h, w = gbuffer.shape
    band_rows = max(FAST_TILE, (int(band_pixels or DEFAULT_BAND_PIXELS) // w) // FAST_TILE * FAST_TILE)
    tiles_x = -(-w // FAST_TILE)
    packs_x = -(-w // FAST_PACK)
    params["width"] = w
    params["tiles_x"] = tiles_x
    params["list_stride"] = max(n_cull, 1)

    t0 = time.perf_counter()
    names = ("P", "N", "albedo", "specular")
    sources = dict(zip(names, (_source(a, np.float32) for a in
                               (gbuffer.position, gbuffer.normal, gbuffer.albedo, gbuffer.specular))))
    matid, _ = _source(gbuffer.matid, np.int32)
    # zero copy: the kernel writes into them; aov: the planes, as shade.cl writes them
    out, aov = output_arrays(out, aov_out, (h, w, out_channels), gbuffer, aovs)
    zero_copy = rt.shares_host_memory if zero_copy is None else bool(zero_copy)
    dummy = rt.empty(16)
    lights_buf = rt.buffer(lights)
    mats_buf = rt.buffer(mats)
    gonio_buf = rt.buffer(gonio)
    gonio_quads_buf = rt.buffer(gonio_quads)
    if culled:
        padded = -(-n_cull // 16) * 16
        soa = np.zeros((4, padded), np.float32)
        soa[3] = -1.0                                  # padding: range^2 < 0 never meets a box
        cullable = lights[counts[0]:counts[0] + n_cull]
        soa[:3, :n_cull] = cullable["position"][:, :3].T
        soa[3, :n_cull] = cullable["position"][:, 3]
        soa_buf = rt.buffer(soa)
        max_tiles = -(-band_rows // FAST_TILE) * tiles_x
        counts_buf = rt.empty(max_tiles * 4 * 4)      # per tile: (all, point, point + spot, point + spot + Warn)
        bounds_buf = rt.empty(band_rows * tiles_x * 8 * 4)   # per pack: its box (pack_bounds)
        lists_buf = rt.empty(max_tiles * int(params["list_stride"][0]) * 2)
    else:
        counts_buf = lists_buf = dummy
    if zero_copy:
        # The device reads the host arrays in place and writes into `out`: bands only pick rows.
        whole = [dummy if a is None else rt.wrap(a) for a in [sources[k][0] for k in names] + [matid]]
        out_buf = rt.wrap(out, writable=True)
        aov_buf = rt.wrap(aov, writable=True) if aovs else dummy
        for k in names:
            params[f"stride_{k}"] = sources[k][1]
    else:
        out_buf = rt.empty(band_rows * w * 4 * out_channels)
        aov_buf = rt.empty(9 * band_rows * w * 4) if aovs else dummy
    stats.upload += time.perf_counter() - t0

    # "auto" work-group shapes: (compute units, most items per group) on a CPU device, else None
    cpu_units = ((rt.device.max_compute_units,
                  shade_kernel.get_work_group_info(cl.kernel_work_group_info.WORK_GROUP_SIZE, rt.device))
                 if local_size == "auto" and rt.device.type & cl.device_type.CPU else None)
    kernel_s = cull_s = 0.0
    try:
        for r0 in range(0, h, band_rows):
            r1 = min(h, r0 + band_rows)
            rows = r1 - r0
            t0 = time.perf_counter()
            params["rows"] = rows
            if zero_copy:
                params["row0"] = r0
                ins = whole
            else:
                params["row0"] = 0
                ins = []
                for k in names:
                    a, stride = sources[k]
                    params[f"stride_{k}"] = rows * w if stride else 0
                    ins.append(dummy if a is None else rt.buffer(_band(a, stride, r0, r1)))
                ins.append(dummy if matid is None else rt.buffer(matid[r0:r1]))
            params_buf = rt.buffer(params)
            stats.upload += time.perf_counter() - t0

            if culled:
                tiles_y = -(-rows // FAST_TILE)
                bounds_kernel.set_args(params_buf, ins[0], ins[1], bounds_buf)
                cull_s += event_seconds(cl.enqueue_nd_range_kernel(rt.queue, bounds_kernel, (packs_x, rows), None))
                cull_kernel.set_args(params_buf, bounds_buf, soa_buf, np.int32(padded), counts_buf, lists_buf)
                cull_s += event_seconds(cl.enqueue_nd_range_kernel(rt.queue, cull_kernel, (tiles_x, tiles_y), None))
            aov_plane = (h if zero_copy else rows) * w         # the whole image's planes, or the band's
            shade_kernel.set_args(params_buf, lights_buf, mats_buf, *ins, counts_buf, lists_buf, out_buf, aov_buf,
                                  np.int32(aov_plane), gonio_buf, gonio_quads_buf)
            global_size = (packs_x, -(-rows // FAST_TILE) * FAST_TILE)
            shape = local_size
            if local_size == "auto":
                shape = cpu_local_size(packs_x, global_size[1], *cpu_units) if cpu_units else None
            if shape is not None:              # whole groups: the work-items past the row's end return at once
                global_size = (-(-packs_x // shape[0]) * shape[0], -(-global_size[1] // shape[1]) * shape[1])
            kernel_s += event_seconds(cl.enqueue_nd_range_kernel(rt.queue, shade_kernel, global_size, shape))

            if not zero_copy:
                t0 = time.perf_counter()
                cl.enqueue_copy(rt.queue, out[r0:r1], out_buf)
                for k in range(9 if aovs else 0):            # plane k of the band -> rows r0..r1 of plane k
                    cl.enqueue_copy(rt.queue, aov[k, r0:r1], aov_buf, src_offset=4 * k * aov_plane)
                rt.queue.finish()
                stats.download += time.perf_counter() - t0
    except BaseException:
        # an exception between a launch and its wait (Ctrl-C, a timeout's signal) must not free the
        # arrays a running kernel reads and writes in place: they had been reused while it wrote
        try:
            rt.queue.finish()
        except Exception:        # (a failing device): the exception that came is the one to report
            pass
        raise
    if zero_copy:
        t0 = time.perf_counter()
        rt.sync(out_buf, out)                          # the kernel wrote into `out`; the map makes it visible
        if aovs:
            rt.sync(aov_buf, aov)
        stats.download += time.perf_counter() - t0
    stats.kernel += kernel_s + cull_s
    if culled:
        stats.extra["cull (in kernel)"] = stats.extra.get("cull (in kernel)", 0.0) + cull_s
    if not aovs:
        return out
    return out, aov_passes(aov)


def shade_to_space(scene: Scene, gbuffer: GBuffer, rt: Runtime, stats, *, space: str | None = None,
                   colour_options: dict | None = None, **options) -> np.ndarray:
    """`shade`, converted to a phongcl.colour space inside the shading kernel (shading.output_space:
    linear rgb without an exposure is the plain store), at its final store (kernels/colour_output.h):
    no second kernel, no second pass over memory."""
    colour_defines, channels, constants = output_space(space, colour_options)
    if not colour_defines:
        return shade(scene, gbuffer, rt, stats, **options)
    defines = {**colour_defines, **(options.pop("defines", None) or {})}
    return shade(scene, gbuffer, rt, stats, defines=defines, out_channels=channels, output_constants=constants,
                 **options)
