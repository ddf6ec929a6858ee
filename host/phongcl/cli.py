"""The `phongcl` command: a thin layer over the library (each subcommand calls one API)."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .gbuffer import GBufferError
from .images import OutputError
from .runtime import DeviceError, KernelBuildError
from .scene import SceneError

USER_ERRORS = (SceneError, GBufferError, OutputError, DeviceError, KernelBuildError)


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w <= 0 or h <= 0:
            raise ValueError
        return w, h
    except ValueError:
        raise argparse.ArgumentTypeError(f"--size: expected WIDTHxHEIGHT (e.g. 1920x1080), got {text!r}") from None


def _refuse_overwrite(output: Path, inputs: list[Path]) -> None:
    out = output.resolve()
    for src in inputs:
        if src is not None and out == Path(src).resolve():
            raise OutputError(f"{output}: refusing to overwrite an input file")


def cmd_devices(args) -> int:
    from .runtime import list_devices, select_device

    devices = list_devices()
    if not devices:
        print("no OpenCL devices found")
        return 1
    default = select_device().index
    for d in devices:
        mark = "*" if d.index == default else " "
        print(f"{mark}{d.index}: {d.platform} | {d.name} | {d.version} | {d.device_type} | "
              f"{d.compute_units} compute units | {d.global_mem_bytes / 2**30:.1f} GiB")
    print("(* = default; choose with --device N|NAME or PHONGCL_DEVICE)")
    return 0


def cmd_shade(args) -> int:
    from .gbuffer import load_gbuffer
    from .images import write_image
    from .runtime import get_runtime
    from .scene import load_scene
    from .shading import ShadeStats, shade

    t0 = time.perf_counter()
    scene = load_scene(args.scene).with_overrides(specular=args.specular, viewer=args.viewer, pow=args.pow)
    inputs = [Path(args.scene)] + ([scene.resolve(scene.gbuffer.path)] if scene.gbuffer.path else [])
    _refuse_overwrite(Path(args.output), inputs)
    rt = get_runtime(args.device)
    stats = ShadeStats()
    t_read = time.perf_counter()
    gbuffer = load_gbuffer(scene, size=args.size, device=rt)
    stats.extra["read"] = time.perf_counter() - t_read
    rgba = shade(scene, gbuffer, device=rt, stats=stats)
    t_write = time.perf_counter()
    write_image(args.output, rgba, attributes={"phongcl:scene": str(Path(args.scene).resolve()),
                                               "phongcl:specular": scene.shading.specular,
                                               "phongcl:viewer": scene.shading.viewer})
    stats.extra["write"] = time.perf_counter() - t_write
    if args.verbose:
        h, w = gbuffer.shape
        print(f"device: {rt.info.label}", file=sys.stderr)
        print(f"{w}x{h}, {len(scene.lights)} lights, specular {scene.shading.specular}, viewer {scene.shading.viewer}",
              file=sys.stderr)
        for key, value in stats.as_dict().items():
            print(f"  {key:9s} {value * 1e3:9.2f} ms", file=sys.stderr)
        print(f"  {'total':9s} {(time.perf_counter() - t0) * 1e3:9.2f} ms", file=sys.stderr)
    print(f"wrote {args.output}")
    return 0


def cmd_gbuffer(args) -> int:
    from .gbuffer import procedural, write_gbuffer_exr

    w, h = args.size
    gb = procedural(args.name, w, h, seed=args.seed, device=args.device)
    write_gbuffer_exr(gb, args.output)
    print(f"wrote {args.output}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="phongcl", description="Deferred Phong / Blinn-Phong shading on OpenCL.")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("devices", help="list OpenCL platforms and devices")
    d.set_defaults(func=cmd_devices)

    s = sub.add_parser("shade", help="shade a scene's G-buffer to an image")
    s.add_argument("scene", help="scene file (.toml, format phongcl/1)")
    s.add_argument("-o", "--output", required=True, help="output image: .exr (float RGBA, linear) or .png (8-bit sRGB)")
    s.add_argument("--specular", choices=("phong", "blinn"), help="override [shading].specular")
    s.add_argument("--viewer", choices=("local", "infinite"), help="override [shading].viewer")
    s.add_argument("--pow", choices=("pow", "powr", "native_powr", "exp2", "schlick", "squaring"), help="override [shading].pow")
    s.add_argument("--size", type=parse_size, help="WxH for procedural G-buffers")
    s.add_argument("--device", help="device index or name (see 'phongcl devices'); default PHONGCL_DEVICE or PoCL CPU")
    s.add_argument("-v", "--verbose", action="store_true", help="report build, upload, kernel, download times")
    s.set_defaults(func=cmd_shade)

    g = sub.add_parser("gbuffer", help="write a procedural G-buffer to an EXR")
    g.add_argument("name", choices=("spheres", "plane", "studio"))
    g.add_argument("-o", "--output", required=True)
    g.add_argument("--size", type=parse_size, default=(640, 360))
    g.add_argument("--seed", type=int, default=7)
    g.add_argument("--device")
    g.set_defaults(func=cmd_gbuffer)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except USER_ERRORS as exc:
        print(f"phongcl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
