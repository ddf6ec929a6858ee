"""`phongcl shade` as one library call: a scene file shaded to an image file, with the command's
checks, warnings and time split. The CLI parses the arguments and prints; this does the work.

    result = shade_file("scenes/spheres.toml", "out.exr", aovs=True)
    result.stats.as_dict()     # seconds: scene, device, read, build, upload, kernel, download, write
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from .colour_reference import DEFAULT_GAMMA, DEFAULT_LOG_STOPS, check_options
from .compositing import check_output, light_band_seconds, output_setting, render, space_output, write_output
from . import gbuffer as gbuffer_io            # module attribute: tests replace its load_gbuffer
from .gbuffer import GBuffer, GBufferError, nan_report
from .images import OutputError, check_output_size, image_window, refuse_overwrite
from .runtime import Runtime, get_runtime
from .scene import Scene, load_scene
from .shading import ShadeStats, shade


@dataclass
class ShadeFileResult:
    """What shade_file shaded and how long it took: stats holds the split (stats.extra: scene, device,
    read, write); seconds is the whole call."""
    scene: Scene
    gbuffer: GBuffer
    runtime: Runtime
    stats: ShadeStats
    seconds: float


def shade_file(scene_path, output, *, specular: str | None = None, viewer: str | None = None,
               pow: str | None = None, engine: str | None = None, size: tuple[int, int] | None = None,
               device=None, space: str | None = None, aovs: bool = False, per_light: bool = False,
               exposure: float | None = None, tonemap: str | None = None, bits: int | None = None,
               half: bool = False, compression: str | None = None, gamma: float | None = None,
               log_stops=None, strict: bool = False, warn=None) -> ShadeFileResult:
    """Shade the scene file `scene_path` to `output` (.exr, .png, .tif, .jpg), as `phongcl shade` does.

    specular, viewer, pow, engine override the file's [shading]; size is the WxH of a procedural
    G-buffer. Output options left None (False) are not given: one given for a format, a space or
    layers it does not apply to is refused before any work (compositing.check_output,
    colour.check_space_output), as are gamma and log_stops without space "gamma" / "log". space
    other than None/"rgb" converts on the device (shade(..., space=)), else compositing.render and
    write_output make the output (coverage, AOVs, per-light layers in bands, display encoding).
    strict: pixels with NaN in a pass are an error rather than background. warn(message) gets each
    warning (NaN pixels, no surface pixels, no lights); default: warnings.warn. Bad input raises the
    library's errors (SceneError, GBufferError, OutputError, ColourError, ...), with no output written."""
    warn = warn or (lambda message: warnings.warn(message, stacklevel=3))
    t0 = time.perf_counter()
    scene = load_scene(scene_path).with_overrides(specular=specular, viewer=viewer, pow=pow, engine=engine)
    inputs = [Path(scene_path)] + ([scene.resolve(scene.gbuffer.path)] if scene.gbuffer.path else [])
    refuse_overwrite(Path(output), inputs)
    # the output options given (default None / False): one that cannot apply is refused, not ignored
    given = [name for name, value in (("--aovs", aovs), ("--per-light", per_light), ("--half", half),
                                      ("--compression", compression), ("--exposure", exposure),
                                      ("--tonemap", tonemap), ("--bits", bits))
             if value is not None and value is not False]      # identity: an exposure of 0 is given too
    exposure, tonemap, bits, compression = (output_setting(f"--{name}", value) for name, value in
                                            (("exposure", exposure), ("tonemap", tonemap), ("bits", bits),
                                             ("compression", compression)))
    if space in (None, "rgb"):                       # fail before shading if the output cannot be written
        check_output(Path(output), bits=bits, layers=aovs or per_light, options=given)
    else:
        from .colour import check_space_output
        linear_only = [name for name in ("--aovs", "--per-light", "--tonemap") if name in given]
        if linear_only:
            raise OutputError(f"{output}: {', '.join(linear_only)} cannot be used with --space {space}: "
                              "layers and tone mapping are made of linear RGB, which --space converts away")
        check_space_output(Path(output), space, bits, options=given)
    for name, value, needs in (("--gamma", gamma, "gamma"), ("--log-stops", log_stops, "log")):
        if value is not None and space != needs:                # refused, not ignored
            raise OutputError(f"{output}: {name} applies only with --space {needs}")
    check_options(DEFAULT_GAMMA if gamma is None else gamma, DEFAULT_LOG_STOPS if log_stops is None else log_stops)
    colour_options = {"exposure": exposure}
    if gamma is not None:
        colour_options["gamma"] = gamma
    if log_stops is not None:
        colour_options["log_stops"] = tuple(log_stops)

    t_setup = time.perf_counter()
    rt = get_runtime(device)
    stats = ShadeStats()
    stats.extra["scene"] = t_setup - t0
    stats.extra["device"] = time.perf_counter() - t_setup   # platform and context (PoCL's first start)
    t_read = time.perf_counter()
    gbuffer = gbuffer_io.load_gbuffer(scene, size=size, device=rt)
    stats.extra["read"] = time.perf_counter() - t_read
    window = image_window(gbuffer.meta.get("image"))     # a display file holds the display window
    check_output_size(output, *((window[4], window[5]) if window and Path(output).suffix.lower() != ".exr"
                                else (gbuffer.shape[1], gbuffer.shape[0])))
    if 0 in gbuffer.shape:                           # the library shades it to an empty array; no file holds one
        raise GBufferError(f"{gbuffer.source}: the G-buffer has no pixels ({gbuffer.shape[1]}x{gbuffer.shape[0]}): "
                           "expected at least 1x1")
    nan_message = nan_report(gbuffer, strict=strict)
    if nan_message and strict:
        raise GBufferError(nan_message)
    if nan_message:
        warn(nan_message)
    if not gbuffer.hit.any():                        # valid, but most likely a sign or channel mistake
        warn(f"{gbuffer.source}: no surface pixels (every pixel is background: alpha 0, N = 0, depth <= 0 or "
             ">= 1e9, or NaN; see phongcl inspect): the image is the background alone")
    if not scene.lights:                             # valid, but most likely a scene file missing its [[lights]]
        warn(f"{scene_path}: no [[lights]]: the image is ambient and emission only")

    if space not in (None, "rgb"):                   # exposure: stops, applied before the encoding
        rgba = shade(scene, gbuffer, device=rt, stats=stats, space=space, colour_options=colour_options)
        t_write = time.perf_counter()
        space_output(output, rgba, space, scene=scene, gbuffer=gbuffer, exposure=exposure, bits=bits, half=half,
                     compression=compression, gamma=gamma, log_stops=colour_options.get("log_stops"))
    else:                                            # coverage, AOVs, display encoding: phongcl.compositing
        # light_bands: per-light layers are shaded band by band as the EXR takes them (one band of
        # them at a time); that shading is counted as shading (kernel, ..., other), not as write.
        result = render(scene, gbuffer, aovs=aovs, per_light=per_light, device=rt, stats=stats, light_bands=True)
        t_write = time.perf_counter()
        write_output(output, result, scene=scene, gbuffer=gbuffer, exposure=exposure, tonemap=tonemap, bits=bits,
                     half=half, compression=compression, consume=True, device=rt)
        t_write += light_band_seconds(result)
    stats.extra["write"] = time.perf_counter() - t_write
    return ShadeFileResult(scene=scene, gbuffer=gbuffer, runtime=rt, stats=stats, seconds=time.perf_counter() - t0)
