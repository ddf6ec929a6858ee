"""The `phongcl` command: a thin layer over the library (each subcommand calls one API)."""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from .colour import MAX_EXPOSURE_STOPS, check_exposure
from .console import interrupted
from .colour_reference import DEFAULT_GAMMA, DEFAULT_LOG_STOPS, GAMMA_LIMITS, ColourError, check_options
from .colour_reference import SPACES as COLOUR_SPACES
from .benchmark.matrix import PRESETS
from .benchmark.runner import DEFAULT_REPORT, DEFAULT_ROUNDS
from .compositing import EXR_COMPRESSIONS, OUTPUT_DEFAULTS, TONEMAPS
from .gbuffer import GBufferError
from .ies import IESError
from .images import OutputError, refuse_overwrite
from .runtime import DeviceError, KernelBuildError
from .scene import IMAGE_SIZE_RULE, MAX_IMAGE_SIDE, GBufferSpec, image_size_ok, SceneError, Shading, field_choices

USER_ERRORS = (SceneError, GBufferError, OutputError, DeviceError, KernelBuildError, ColourError, IESError)


MAX_SIDE = MAX_IMAGE_SIDE           # --size: as a scene's gbuffer.width/height (scene.py says why)
GBUFFER_SIZE = (GBufferSpec.width, GBufferSpec.height)   # `phongcl gbuffer`'s default --size: the model's


# argparse types: argparse prefixes their messages with "argument --NAME: ", so they do not name the option
def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if not image_size_ok(w, h):
            raise ValueError
        return w, h
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT (e.g. 1920x1080), {IMAGE_SIZE_RULE}, "
                                         f"got {text!r}") from None


def parse_stops(text: str) -> float:
    try:
        return check_exposure(float(text))
    except (ValueError, ColourError):
        raise argparse.ArgumentTypeError(f"expected a finite number of stops from {-MAX_EXPOSURE_STOPS:g} to "
                                         f"{MAX_EXPOSURE_STOPS:g}, got {text!r}") from None


def parse_gamma(text: str) -> float:
    """--gamma: checked here, so that the message names the option (the library's says "gamma")."""
    low, high = GAMMA_LIMITS
    try:
        value = float(text)
        if not low <= value <= high:
            raise ValueError
        return value
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number from {low:g} to {high:g}, got {text!r}") from None


def check_log_stops(parser: argparse.ArgumentParser, args) -> None:
    """--log-stops MIN MAX as a pair (argparse types see one value at a time): parser.error naming it."""
    if getattr(args, "log_stops", None) is not None:
        try:
            check_options(DEFAULT_GAMMA, args.log_stops)
        except ColourError as exc:
            parser.error(f"argument --log-stops: {str(exc).removeprefix('log stops: ')}")


def parse_seed(text: str) -> int:
    try:
        value = int(text)
        if value < 0:
            raise ValueError
        return value
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None


def cmd_devices(args) -> int:
    from .runtime import list_devices, select_device

    devices = list_devices()
    if not devices:
        print("no OpenCL devices found")
        return 1
    try:
        default = select_device().index
    except DeviceError as exc:                       # a bad PHONGCL_DEVICE: still list what there is to choose from
        print(f"phongcl: warning: {exc}", file=sys.stderr)
        default = None
    for d in devices:
        mark = "*" if d.index == default else " "
        print(f"{mark}{d.index}: {d.platform} | {d.name} | {d.version} | driver {d.device.driver_version.strip()} | "
              f"{d.device_type} | {d.compute_units} compute units | {d.global_mem_bytes / 2**30:.1f} GiB")
    print("(* = default; choose with --device N|NAME or PHONGCL_DEVICE)")
    return 0


def cmd_shade(args) -> int:
    from .shade_file import shade_file

    def warn(message: str) -> None:
        print(f"phongcl: warning: {message}", file=sys.stderr)

    done = shade_file(args.scene, args.output, specular=args.specular, viewer=args.viewer, pow=args.pow,
                      engine=args.engine, size=args.size, device=args.device, space=args.space, aovs=args.aovs,
                      per_light=args.per_light, exposure=args.exposure, tonemap=args.tonemap, bits=args.bits,
                      half=args.half, compression=args.compression, gamma=args.gamma,
                      log_stops=args.log_stops, strict=args.strict, warn=warn)
    if args.verbose:
        print_time_split(done)
    print(f"wrote {args.output}")
    return 0


def print_time_split(done) -> None:
    """`shade -v`: the device, the case, the engine and where the time went (stderr)."""
    stats, (h, w) = done.stats, done.gbuffer.shape
    print(f"device: {done.runtime.info.label}", file=sys.stderr)
    print(f"{w}x{h}, {len(done.scene.lights)} lights, specular {done.scene.shading.specular}, "
          f"viewer {done.scene.shading.viewer}", file=sys.stderr)
    if stats.engine:
        why = f" (the fast path cannot shade {stats.fallback})" if stats.fallback else ""
        print(f"engine: {stats.engine}{why}", file=sys.stderr)
    times = stats.as_dict()
    order = ["scene", "device", "read", "build", "upload", "kernel", "cull (in kernel)", "download", "write"]
    for key in [k for k in order if k in times] + [k for k in times if k not in order]:
        print(f"  {key:16s} {times[key] * 1e3:9.2f} ms", file=sys.stderr)
    listed = sum(v for k, v in times.items() if k != "cull (in kernel)")   # cull is inside kernel
    print(f"  {'other':16s} {(done.seconds - listed) * 1e3:9.2f} ms", file=sys.stderr)   # shading host, checks
    print(f"  {'total':16s} {done.seconds * 1e3:9.2f} ms", file=sys.stderr)


def cmd_inspect(args) -> int:
    from .inspect import inspect_file

    camera, spec, path = None, None, Path(args.file)
    if path.suffix.lower() == ".toml":               # a scene: its [gbuffer] settings and camera
        from .scene import load_scene

        scene = load_scene(path)
        if scene.gbuffer.path is None:
            raise GBufferError(f"{path}: gbuffer: inspect needs a G-buffer file (gbuffer.path), not a procedural one")
        spec, path = scene.gbuffer, scene.resolve(scene.gbuffer.path)
        camera = scene.camera if scene.has_camera else None
    if args.layer is not None:
        from dataclasses import replace

        from .scene import GBufferSpec
        spec = replace(spec or GBufferSpec(path=str(path)), layer=args.layer)
    print(inspect_file(path, spec, camera))
    return 0


def cmd_gbuffer(args) -> int:
    from .gbuffer import check_gbuffer_output, procedural, write_gbuffer_exr

    check_gbuffer_output(args.output)                # before the ray casting, not after
    w, h = args.size
    gb = procedural(args.name, w, h, seed=args.seed, device=args.device)
    write_gbuffer_exr(gb, args.output)
    print(f"wrote {args.output}")
    return 0


def cmd_convert(args) -> int:
    from .colour import check_space_output, convert_file
    from .compositing import output_setting

    refuse_overwrite(Path(args.output), [Path(args.input)])
    bits = output_setting("--bits", args.bits)
    check_space_output(Path(args.output), args.to, bits, options=["--bits"] if args.bits else [])
    report = {}
    src, dst = convert_file(args.input, args.output, args.to, args.from_, device=args.device, bits=bits,
                            exposure=args.exposure, gamma=args.gamma,
                            log_stops=tuple(args.log_stops) if args.log_stops else None, report=report)
    if report["nan_pixels"]:
        print(f"phongcl: warning: {args.input}: {report['nan_pixels']} pixel(s) with NaN colour, kept as NaN "
              "(0 in an 8/16-bit file)", file=sys.stderr)
    print(f"wrote {args.output} ({src} -> {dst})")
    return 0


def cmd_light_info(args) -> int:
    from .ies import info_text

    print(info_text(args.file))
    return 0


def cmd_light_plot(args) -> int:
    from .ies import plot_polar

    print(f"wrote {plot_polar(args.file, args.output)}")
    return 0


def cmd_bench(args) -> int:
    from .benchmark.runner import BenchError, run_bench

    if args.full and args.preset not in (None, "full"):
        print(f"phongcl: error: --full is --preset full: not with --preset {args.preset}", file=sys.stderr)
        return 2
    preset = "full" if args.full else (args.preset or "quick")
    try:
        return run_bench(preset=preset, rounds=args.rounds, json_path=args.json,
                         compare=args.compare, report_dir=args.report, device=args.device, keyword=args.keyword,
                         progress=not args.no_progress, disable=args.benchmark_disable, warm_cache=args.warm_cache,
                         verbose=args.verbose)
    except BenchError as exc:
        print(f"phongcl: error: {exc}", file=sys.stderr)
        return 2


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="phongcl", description="Deferred Phong / Blinn-Phong shading on OpenCL.")
    p.add_argument("--version", action="version", version=f"phongcl {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    d = sub.add_parser("devices", help="list OpenCL platforms and devices")
    d.set_defaults(func=cmd_devices)

    s = sub.add_parser("shade", help="shade a scene's G-buffer to an image")
    s.add_argument("scene", help="scene file (.toml, format phongcl/1)")
    s.add_argument("-o", "--output", required=True,
                   help="output image: .exr (float RGBA, linear, premultiplied), .png/.tif/.tiff (8- or 16-bit sRGB, "
                        "straight alpha) or .jpg/.jpeg (8-bit sRGB over the background)")
    s.add_argument("--specular", choices=field_choices(Shading, "specular"), help="override [shading].specular")
    s.add_argument("--viewer", choices=field_choices(Shading, "viewer"), help="override [shading].viewer")
    s.add_argument("--pow", choices=field_choices(Shading, "pow"), help="override [shading].pow")
    s.add_argument("--engine", choices=field_choices(Shading, "engine"),
                   help="override [shading].engine: fast (tiled culling, phongcl.fast), simple (readable kernel)")
    s.add_argument("--size", type=parse_size, help=f"WxH for procedural G-buffers (each side 1 to {MAX_SIDE})")
    s.add_argument("--device", help="device index or name (see 'phongcl devices'); default PHONGCL_DEVICE or PoCL CPU")
    s.add_argument("-v", "--verbose", action="store_true",
                   help="report the device, the engine and the time split: scene, device set-up, read, build, "
                        "upload, kernel, download, write, other, total")
    s.add_argument("--space", "--output-space", dest="space", type=str.lower, choices=COLOUR_SPACES,
                   help="convert the shaded image to this colour space on the device, as the last stage; alpha is "
                        "the coverage, straight (not premultiplied); not with --aovs, --per-light, --tonemap. "
                        "rgb: the default output (linear; the same as no --space)")
    s.add_argument("--gamma", type=parse_gamma,
                   help=f"with --space gamma: the exponent of x^(1/gamma) (default {DEFAULT_GAMMA})")
    s.add_argument("--log-stops", type=float, nargs=2, metavar=("MIN", "MAX"),
                   help="with --space log: stops around mid grey 0.18 mapped to [0, 1] "
                        f"(default {DEFAULT_LOG_STOPS[0]:g} {DEFAULT_LOG_STOPS[1]:g})")
    s.add_argument("--aovs", action="store_true",
                   help="EXR: also write layers ambient, emission, diffuse, specular (+ fog, background) that add up to RGB")
    s.add_argument("--per-light", action="store_true",
                   help="EXR: also write one layer per light, named by the light's `name` (default light<k>_<type>: "
                        "its index in the scene file and its kind, e.g. light0_point)")
    # defaults None: an option given for a format it does not apply to is refused (compositing.check_output)
    s.add_argument("--exposure", type=parse_stops, metavar="STOPS",
                   help=f"PNG/JPEG/TIFF (or with --space): exposure in stops, x 2^STOPS, from {-MAX_EXPOSURE_STOPS:g} "
                        f"to {MAX_EXPOSURE_STOPS:g} (default {OUTPUT_DEFAULTS['--exposure']:g})")
    s.add_argument("--tonemap", choices=TONEMAPS,
                   help="PNG/JPEG/TIFF: Reinhard's global operator on luminance, L/(1+L) "
                        f"(default {OUTPUT_DEFAULTS['--tonemap']}: clip)")
    s.add_argument("--bits", type=int, choices=(8, 16),
                   help=f"PNG/JPEG/TIFF: bits per channel (default {OUTPUT_DEFAULTS['--bits']}; with --space: PNG/JPEG "
                        "only, a colour-space TIFF holds floats)")
    s.add_argument("--half", action="store_true", help="EXR: half-float channels (default float)")
    s.add_argument("--compression", choices=EXR_COMPRESSIONS,
                   help=f"EXR compression (default {OUTPUT_DEFAULTS['--compression']})")
    s.add_argument("--strict", action="store_true", help="pixels with NaN in a pass are an error (default: background)")
    s.set_defaults(func=cmd_shade)

    ins = sub.add_parser("inspect", help="report what a G-buffer file holds: layout, passes, coverage, normals")
    ins.add_argument("file", help="G-buffer file (.exr, .npz), or a scene (.toml) to use its [gbuffer] and camera")
    ins.add_argument("--layer", help="Blender view layer (or channel prefix) to read")
    ins.set_defaults(func=cmd_inspect)

    c = sub.add_parser("convert", help="convert an image between colour spaces and encodings on the device")
    c.add_argument("input", help="image (.exr, .tif, .png, .jpg)")
    c.add_argument("output", help=".exr/.tif: float, channels named for the space; .png/.jpg: code values")
    c.add_argument("--to", required=True, type=str.lower, choices=COLOUR_SPACES, help="target space")
    c.add_argument("--from", dest="from_", type=str.lower, choices=COLOUR_SPACES,
                   help="source space (default: from the file: its phongcl:colour_space, its channel names "
                        "(H S V, Y I Q, C M Y), else rgb for float files and srgb for 8/16-bit ones)")
    c.add_argument("--exposure", type=parse_stops, default=0.0, metavar="STOPS",
                   help=f"stops applied to linear RGB before encoding, from {-MAX_EXPOSURE_STOPS:g} to "
                        f"{MAX_EXPOSURE_STOPS:g} (default 0)")
    c.add_argument("--gamma", type=parse_gamma,
                   help="exponent of the gamma encoding, with --to or --from gamma (default: the one the input "
                        f"records, else {DEFAULT_GAMMA}; a given value is both sides')")
    c.add_argument("--log-stops", type=float, nargs=2, metavar=("MIN", "MAX"),
                   help="stops around mid grey 0.18 that the log encoding maps to [0, 1], with --to or --from log "
                        f"(default: the input's recorded ones, else {DEFAULT_LOG_STOPS[0]:g} {DEFAULT_LOG_STOPS[1]:g})")
    c.add_argument("--bits", type=int, choices=(8, 16), help="bits per channel of .png output (default 8)")
    c.add_argument("--device", help="device index or name (see 'phongcl devices')")
    c.set_defaults(func=cmd_convert)

    g = sub.add_parser("gbuffer", help="write a procedural G-buffer to an EXR")
    g.add_argument("name", choices=field_choices(GBufferSpec, "procedural"), help="which procedural scene to ray-cast")
    g.add_argument("-o", "--output", required=True, help="G-buffer file to write (.exr, canonical channels)")
    g.add_argument("--size", type=parse_size, default=GBUFFER_SIZE,
                   help=f"WxH (each side 1 to {MAX_SIDE}; default {GBUFFER_SIZE[0]}x{GBUFFER_SIZE[1]})")
    g.add_argument("--seed", type=parse_seed, default=GBufferSpec.seed,
                   help="random seed of the scene's layout, a whole number >= 0 (default %(default)s)")
    g.add_argument("--device", help="device index or name (see 'phongcl devices'); default PHONGCL_DEVICE or PoCL CPU")
    g.set_defaults(func=cmd_gbuffer)

    light = sub.add_parser("light", help="inspect IES LM-63 photometric files (goniometric lights)")
    light_sub = light.add_subparsers(dest="light_command", metavar="info|plot", required=True)
    li = light_sub.add_parser("info", help="header, symmetry, angle ranges, peak, beam (50%%) and field (10%%) angles")
    li.add_argument("file", help="IES LM-63 file (type C)")
    li.set_defaults(func=cmd_light_info)
    lp = light_sub.add_parser("plot", help="polar candela diagram of the C0-C180 and C90-C270 planes")
    lp.add_argument("file", help="IES LM-63 file (type C)")
    lp.add_argument("-o", "--output", required=True, help="image to write: .png, .svg or .pdf")
    lp.set_defaults(func=cmd_light_plot)

    b = sub.add_parser("bench", help="benchmark the shading and colour kernels against peers and device limits")
    b.add_argument("--full", action="store_true",
                   help="a larger subset of the matrix (hours on a 2-core CPU; phongcl.benchmark.matrix); "
                        "same as --preset full")
    b.add_argument("--preset", choices=PRESETS,
                   help="which cases: quick (default, < 3 min on 2 cores), results (bench/RESULTS.md, ~10 min), "
                        "full, tiny (seconds, for tests)")
    b.add_argument("--rounds", type=int, default=DEFAULT_ROUNDS,
                   help="timed rounds per case after one warm-up (default %(default)s)")
    b.add_argument("--json", metavar="FILE", help="keep pytest-benchmark's JSON of the run in FILE")
    b.add_argument("--compare", metavar="OLD.json", help="show the change against an earlier --json file")
    b.add_argument("--report", metavar="DIR", default=DEFAULT_REPORT,
                   help="folder for summary.md and the PNG plots (default ./%(default)s)")
    b.add_argument("-k", dest="keyword", metavar="EXPR", help="only cases whose name matches (pytest -k)")
    b.add_argument("--device", help="device index or name (see 'phongcl devices')")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.add_argument("--warm-cache", action="store_true", help="keep PoCL's on-disk kernel cache (build times then "
                                                              "measure cache hits)")
    b.add_argument("--benchmark-disable", action="store_true", help="run every case once, untimed (a smoke test)")
    b.add_argument("-v", "--verbose", action="store_true", help="pytest's verbose output, one line per case")
    b.set_defaults(func=cmd_bench)
    return p


class _Terminated(SystemExit):
    """SIGTERM as an exception, so that the temporary files of an output being written are removed
    (images.atomic_write) instead of the process dying on the spot."""


def _on_sigterm(signum, frame):
    raise _Terminated(128 + signum)


def main(argv: list[str] | None = None) -> int:
    try:
        return _run(argv)
    except BaseException as exc:    # while parsing, or restoring SIGTERM's handler after the work;
        if not interrupted(exc):    # or wrapped by a library imported on first use during it
            raise
        print("phongcl: interrupted", file=sys.stderr)
        return 130


def _run(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_log_stops(parser, args)
    installed = threading.current_thread() is threading.main_thread()   # signal.signal works there only
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if installed else None
    try:
        output = getattr(args, "output", None)
        if isinstance(output, str) and output.endswith(("/", os.sep)):   # Path() would drop the slash
            raise OutputError(f"{output}: cannot write: expected a file name, not a folder")
        return args.func(args)
    except USER_ERRORS as exc:
        print(f"phongcl: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError as exc:                       # NumPy's says how much it asked for
        print(f"phongcl: error: not enough memory for {args.command}: {exc or 'an allocation failed'} "
              "(a smaller --size or image needs less)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("phongcl: interrupted", file=sys.stderr)
        return 130                                   # 128 + SIGINT, as shells report it
    except _Terminated as exc:
        print("phongcl: terminated", file=sys.stderr)
        return exc.code
    except BrokenPipeError:
        # the reader went away (`phongcl light info x.ies | head`): not an error of ours; point
        # stdout at /dev/null so that Python's flush at exit does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if installed:                                # back to the caller's (tests call main in-process)
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


if __name__ == "__main__":
    sys.exit(main())
