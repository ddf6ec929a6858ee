"""Shading host: packs a scene into the kernel's structs and runs kernels/shade.cl.

Everything is moved into the G-buffer's own space (world or view) here, once per frame: the eye,
the viewing axis and every light. Per-light constants (cosines of cone angles, the Warn frame, the
constant halfway vector of a directional light with an infinite viewer) are computed here too, so
the kernel does only per-pixel work.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pyopencl as cl

from . import structs
from .gbuffer import PASS_TAILS, GBuffer, GBufferError, check_gbuffer, load_gbuffer
from .reference import HALFWAY_MIN_LENGTH
from .runtime import Runtime, event_seconds, get_runtime, output_array
from .scene import UNBOUNDED, Material, Scene, SceneError, Shading, check_scene, field_choices

POW_DEFINES = {"pow": "POW_POW", "powr": "POW_POWR", "native_powr": "POW_NATIVE", "exp2": "POW_EXP2",
               "schlick": "POW_SCHLICK", "squaring": "POW_SQUARING"}


@dataclass
class ShadeStats:
    """Where the time went, seconds. kernel is device time from profiling events."""
    build: float = 0.0
    upload: float = 0.0
    kernel: float = 0.0
    download: float = 0.0
    extra: dict = field(default_factory=dict)
    engine: str = ""                 # the kernel that shaded: "fast" or "simple"
    fallback: str | None = None      # engine "auto" took "simple": why the fast path could not shade

    def as_dict(self) -> dict:
        return {"build": self.build, "upload": self.upload, "kernel": self.kernel, "download": self.download,
                **self.extra}


def _unit(v) -> np.ndarray:
    """v (a vector, or each row of an array of them) over its length, in float64."""
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def shading_from_world(scene: Scene, space: str) -> np.ndarray:
    """4x4 matrix taking world coordinates into the G-buffer's space."""
    if space == "world":
        return np.eye(4)
    return np.linalg.inv(scene.camera.world_from_camera())


def scene_materials(scene: Scene, gbuffer: GBuffer) -> tuple:
    """The material table in force: the scene's, else the G-buffer's own (procedural), else one default."""
    materials = scene.materials or gbuffer.materials or (Material(),)
    if gbuffer.matid is not None and gbuffer.matid.size:
        # The whole pass in range settles it without the surface mask (its temporaries cost ~4 ms a
        # call at 1080p, as much as the rest of a relighting call's host work); one pass over the
        # ids read as unsigned (a negative one is then above any count); else look closer.
        ids = gbuffer.matid
        top_unsigned = int(ids.view(np.uint32).max()) if ids.dtype == np.int32 else None
        if top_unsigned is not None and top_unsigned < len(materials):
            return materials
        hit_ids = gbuffer.matid[gbuffer.hit]
        top = int(hit_ids.max()) if hit_ids.size else 0
        low = int(hit_ids.min()) if hit_ids.size else 0
        if low < 0 or top >= len(materials):
            where = scene.source or "the scene"
            if scene.materials:
                table = f"{where} defines {len(materials)} material(s) (materials[0..{len(materials) - 1}])"
            elif gbuffer.materials:
                table = (f"{where} has no [[materials]] and the G-buffer's own table (its phongcl:materials) "
                         f"holds {len(materials)} (0..{len(materials) - 1})")
            else:
                table = f"{where} has no [[materials]] (only the default material 0)"
            need = f"[[materials]] for ids 0..{top}" if low >= 0 else "ids from 0"
            raise GBufferError(f"{gbuffer.source}: pass matid has values {low}..{top} on surface pixels, but "
                               f"{table}: expected {need}")
    return materials


def pack_materials(materials) -> np.ndarray:
    out = np.zeros(len(materials), structs.material_dtype)
    for k, m in enumerate(materials):
        out[k]["ambient"][:3] = m.ka
        out[k]["diffuse"][:3] = m.kd
        out[k]["specular"][:3] = m.ks
        out[k]["emission"][:3] = m.emission
        out[k]["shininess"] = m.shininess
    return out


def goniometric_tables(scene: Scene) -> tuple[np.ndarray, dict]:
    """All goniometric lights' tables in one float32 array (kernels/goniometric.h), each shared
    Photometry once; returns it and {id(photometry): offset}."""
    parts, offsets, size = [], {}, 0
    for light in scene.lights:
        if light.type == "goniometric" and light.photometry is None:
            raise ValueError("a goniometric light needs its table (Light.photometry): build scenes with "
                             "phongcl.scene.parse_scene or load_scene, which read `ies` or `distribution`")
        if light.type == "goniometric" and id(light.photometry) not in offsets:
            offsets[id(light.photometry)] = size
            parts.append(light.photometry.device_table())
            size += parts[-1].size
    return (np.concatenate(parts) if parts else np.zeros(1, np.float32)), offsets


def lights_in_kernel_order(scene: Scene) -> list:
    """The scene's lights sorted by kind (structs.LIGHT_KINDS), each kind in scene order: the order of
    the kernels' light arrays, one loop per kind."""
    return sorted(scene.lights, key=lambda l: structs.LIGHT_KINDS.index(l.type))


def pack_lights(scene: Scene, to_space: np.ndarray, view_dir: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Lights in the shading space, sorted by kind; returns the array and the count of each kind.
    Column by column over all lights (a per-light loop cost ~20 us a light: 5 ms of a 256-light call)."""
    rot, shift = to_space[:3, :3], to_space[:3, 3]
    ordered = lights_in_kernel_order(scene)
    n = len(ordered)
    out = np.zeros(max(n, 1), structs.light_dtype)
    counts = [sum(1 for l in ordered if l.type == kind) for kind in structs.LIGHT_KINDS]
    if not n:
        return out, counts
    column = lambda get: np.array([get(l) for l in ordered], np.float64)  # noqa: E731
    kinds = np.array([l.type for l in ordered])
    directional = kinds == "directional"
    axis = _unit(column(lambda l: l.direction) @ rot.T)
    out["position"][:n, :3] = column(lambda l: l.position) @ rot.T + shift
    out["position"][:n, 3] = np.where(directional, UNBOUNDED, column(lambda l: l.range))
    out["direction"][:n, :3] = axis
    out["color"][:n, :3] = column(lambda l: l.color) * column(lambda l: l.intensity)[:, None]
    out["attenuation"][:n, :3] = np.where(directional[:, None], (1.0, 0.0, 0.0), column(lambda l: l.attenuation))
    # L = -V (a light shining straight at an infinite viewer, to rounding: HALFWAY_MIN_LENGTH): H is
    # undefined, taken as 0 (no highlight), as in the reference and OpenCL's normalize(0)
    l_plus_v = view_dir - axis
    length = np.linalg.norm(l_plus_v, axis=-1, keepdims=True)
    halfway = np.divide(l_plus_v, length, out=np.zeros_like(l_plus_v), where=length > HALFWAY_MIN_LENGTH)
    out["halfway"][:n, :3] = np.where(directional[:, None], halfway, 0.0)
    out["cone"][:n] = [(math.cos(math.radians(l.half_angle)), math.cos(math.radians(l.half_angle - l.softness)),
                        l.exponent, l.flap_softness) for l in ordered]
    framed = np.flatnonzero((kinds == "warn") | (kinds == "goniometric"))   # goniometric: y = C0, x = C90
    if framed.size:
        up = column(lambda l: l.up)[framed] @ rot.T
        z = axis[framed]
        fy = _unit(up - np.sum(up * z, axis=-1, keepdims=True) * z)
        out["frame_x"][framed, :3] = np.cross(fy, z)          # x = y cross z: right-handed (x, y, z = axis)
        out["frame_y"][framed, :3] = fy
        flaps = [ordered[k].flaps for k in framed]
        out["flap_min"][framed, :3] = [(f.x[0], f.y[0], f.z[0]) for f in flaps]
        out["flap_max"][framed, :3] = [(f.x[1], f.y[1], f.z[1]) for f in flaps]
    _, table_offsets = goniometric_tables(scene)
    for k in np.flatnonzero(kinds == "goniometric"):
        ph = ordered[k].photometry
        out["table_offset"][k] = table_offsets[id(ph)]
        out["table_n_vertical"][k], out["table_n_horizontal"][k] = len(ph.vertical), len(ph.horizontal)
    return out, counts


def pack_params(scene: Scene, gbuffer: GBuffer, n_materials: int) -> tuple[np.ndarray, np.ndarray]:
    """ShadeParams for the kernel (n_lights left 0: pack_lights counts them), and the
    shading-from-world matrix used."""
    to_space = shading_from_world(scene, gbuffer.space)
    cam = to_space @ scene.camera.world_from_camera()
    p = np.zeros(1, structs.shade_params_dtype)
    p["eye"][0, :3] = cam[:3, 3]
    p["view_dir"][0, :3] = _unit(cam[:3, 2])
    p["forward"][0, :3] = -_unit(cam[:3, 2])
    p["ambient"][0, :3] = scene.shading.ambient
    p["background"][0, :3] = scene.shading.background
    p["fog_color"][0, :3] = scene.fog.color
    p["fog"][0, :3] = (scene.fog.density, scene.fog.start, scene.fog.end)
    p["n_materials"] = n_materials
    p["fog_mode"] = structs.FOG_MODES.index(scene.fog.mode)
    p["fog_planar"] = int(scene.fog.distance == "planar")
    return p, to_space


def model_defines(scene: Scene, gbuffer: GBuffer) -> dict:
    """The -D options both shading kernels share: specular model, viewer, and which optional passes exist."""
    defines = {}
    if scene.shading.specular == "phong":
        defines["SPECULAR_PHONG"] = None
    if scene.shading.viewer == "infinite":
        defines["VIEWER_INFINITE"] = None
    if gbuffer.albedo is not None:
        defines["HAS_ALBEDO"] = None
    if gbuffer.specular is not None:
        defines["HAS_SPECULAR"] = None
    if gbuffer.matid is not None:
        defines["HAS_MATID"] = None
    return defines


AOV_PASSES = ("ambient_emission", "diffuse", "specular")    # the kernels' 9 AOV planes, 3 per pass, in order


def aov_passes(planes: np.ndarray) -> dict:
    """The (9, H, W) AOV planes both kernels write (WRITE_AOVS) as {pass: (H, W, 3) view}."""
    return {name: np.moveaxis(planes[3 * k:3 * k + 3], 0, -1) for k, name in enumerate(AOV_PASSES)}


ENGINES = field_choices(Shading, "engine")   # shade(engine=...)


def output_space(space: str | None, colour_options: dict | None = None) -> tuple[dict, int, tuple]:
    """-D options, floats per output pixel and the params' run-time constants (colour.output_constants)
    of a shade's output in `space`: colour.output_defines for a colour space, none and RGBA for linear
    rgb (None) unless colour_options set an exposure (rgb times 2^exposure: applied, as for every
    other space, not ignored)."""
    from .colour import output_constants, output_defines
    constants = output_constants(**(colour_options or {}))
    if space is None or (space == "rgb" and not (colour_options or {}).get("exposure")):
        return {}, 4, constants
    return (*output_defines(space, **(colour_options or {})), constants)


def output_arrays(out, aov_out, shape: tuple, gbuffer: GBuffer, aovs: bool) -> tuple:
    """The arrays a shade writes into, checked before any work (runtime.output_array): the image
    (the caller's `out` or a new one) and, with aovs, the (9, H, W) AOV planes (`aov_out` or new);
    neither may share memory with a G-buffer pass or with the other. aov_out without aovs is an
    error rather than ignored."""
    if aov_out is not None and not aovs:
        raise ValueError("aov_out: given without aovs=True, where no AOV planes are written")
    inputs = {f"the G-buffer's {k} pass": getattr(gbuffer, k) for k in PASS_TAILS}
    image = output_array(out, shape, {**inputs, "aov_out": aov_out}, "out")
    planes = output_array(aov_out, (9,) + tuple(shape[:2]), {**inputs, "out": image}, "aov_out") \
        if aovs else None
    return image, planes


def build_defines(scene: Scene, gbuffer: GBuffer, *, aovs: bool = False) -> dict:
    """-D options of kernels/shade.cl."""
    defines = {"POW_IMPL": POW_DEFINES[scene.shading.pow], **model_defines(scene, gbuffer)}
    if aovs:
        defines["WRITE_AOVS"] = None
    return defines


def gbuffer_planes(gbuffer: GBuffer) -> np.ndarray:
    """The planar float32 layout shade.cl reads: P xyz, N xyz, [albedo rgb], [specular rgb]."""
    parts = [gbuffer.position, gbuffer.normal]
    if gbuffer.albedo is not None or gbuffer.specular is not None:
        parts.append(gbuffer.albedo if gbuffer.albedo is not None else np.zeros_like(gbuffer.position))
    if gbuffer.specular is not None:
        parts.append(gbuffer.specular)
    h, w = gbuffer.shape
    return np.ascontiguousarray(np.concatenate([np.moveaxis(p, -1, 0) for p in parts]).reshape(-1, h * w),
                                dtype=np.float32)


def shade(scene: Scene, gbuffer: GBuffer | None = None, *, device=None, stats: ShadeStats | None = None,
          aovs: bool = False, size: tuple[int, int] | None = None, space: str | None = None,
          colour_options: dict | None = None, engine: str | None = None, out: np.ndarray | None = None,
          aov_out: np.ndarray | None = None):
    """Shade a G-buffer on an OpenCL device. Returns (H, W, 4) float32 linear RGBA (alpha 1 on
    surfaces, 0 on background); with aovs=True also a dict of (H, W, 3) passes. With `space`
    (a phongcl.colour space, options in colour_options) the shading kernel converts each pixel before
    its final store (kernels/colour_output.h, no extra pass): (H, W, channels of the space + alpha).
    `engine` overrides [shading] engine: the fast
    path (phongcl.fast) where it supports the scene, else this readable kernel.
    `out`: a writable C-contiguous float32 array of the returned image's shape to shade into (it is
    returned): for shading a G-buffer again and again, whose fresh image would otherwise cost the
    OS's zeroing of its pages each time (see runtime.output_array). `aov_out`: with aovs, the same for the
    (9, H, W) float32 planes the passes are views of (ambient + emission, diffuse, specular; 3 each)."""
    scene = check_scene(scene)                       # one made or changed in Python: a file's checks
    if engine is not None and engine not in ENGINES:
        raise SceneError(f"shade: engine: expected one of {', '.join(map(repr, ENGINES))}, got {engine!r}")
    rt: Runtime = get_runtime(device)
    stats = stats if stats is not None else ShadeStats()
    stats.fallback = None                            # a reused ShadeStats says this call's engine choice
    if colour_options and space is None:
        raise ValueError("shade: colour_options apply to an output space: give space= too")
    if gbuffer is None:
        gbuffer = load_gbuffer(scene, size=size, device=rt)
    elif size is not None:
        raise ValueError("shade: size applies to the G-buffer shade loads (gbuffer=None), not to a given one")
    else:
        gbuffer = check_gbuffer(gbuffer)             # a GBuffer built in Python: sizes and types
    from . import fast
    if 0 in gbuffer.shape:                           # nothing to shade: empty arrays, as the reference gives
        image, planes = output_arrays(out, aov_out, gbuffer.shape + (output_space(space, colour_options)[1],),
                                      gbuffer, aovs)
        return (image, aov_passes(planes)) if aovs else image
    scene = fast.threshold_ranges(scene)             # [shading] light_threshold -> finite ranges, every engine
    engine = engine or scene.shading.engine
    if engine != "simple":
        why_not = fast.unsupported(scene, gbuffer, runtime=rt)
        if why_not is None:
            stats.engine = "fast"
            return fast.shade_to_space(scene, gbuffer, rt, stats, space=space, colour_options=colour_options,
                                       aovs=aovs, out=out, aov_out=aov_out)
        stats.fallback = why_not
        if engine == "fast":
            raise SceneError(f"{scene.source or 'scene'}: [shading] engine = 'fast' cannot shade {why_not}; "
                             "use engine 'auto' or 'simple'")
    stats.engine = "simple"
    materials = scene_materials(scene, gbuffer)
    params, to_space = pack_params(scene, gbuffer, len(materials))
    lights, counts = pack_lights(scene, to_space, params["view_dir"][0, :3].astype(np.float64))
    params["n_lights"][0, :len(counts)] = counts

    builds_before = rt.build_seconds
    colour_defines, out_channels, constants = output_space(space, colour_options)   # last stage, at the store
    params["output_encode"][0], params["output_toe"][0] = constants
    defines = {**build_defines(scene, gbuffer, aovs=aovs), **colour_defines}    # (colour_output.h)
    kernel = rt.kernel("shade.cl", "shade", defines)
    stats.build += rt.build_seconds - builds_before

    h, w = gbuffer.shape
    n = h * w
    out, raw = output_arrays(out, aov_out, (h, w, out_channels), gbuffer, aovs)
    t0 = time.perf_counter()
    planes = gbuffer_planes(gbuffer)
    bufs = [rt.buffer(params), rt.buffer(lights), rt.buffer(pack_materials(materials)),
            rt.buffer(goniometric_tables(scene)[0]), rt.buffer(planes),
            rt.buffer(gbuffer.matid.reshape(-1) if gbuffer.matid is not None else np.zeros(1, np.int32))]
    out_buf = rt.empty(n * 4 * out_channels)
    extra = [rt.empty(9 * n * 4)] if aovs else []
    rt.queue.finish()
    stats.upload += time.perf_counter() - t0

    event = kernel(rt.queue, (n,), None, *bufs, np.int32(n), out_buf, *extra)
    stats.kernel += event_seconds(event)

    t0 = time.perf_counter()
    cl.enqueue_copy(rt.queue, out, out_buf)
    passes = None
    if aovs:
        cl.enqueue_copy(rt.queue, raw, extra[0])
        passes = aov_passes(raw)
    rt.queue.finish()
    stats.download += time.perf_counter() - t0
    return (out, passes) if aovs else out
