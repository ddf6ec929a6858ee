"""Colour conversion speed side by side in one process (issue 6): copy bandwidth, phongcl's fast
and readable colour kernels, OpenCV's cvtColor (float32, preallocated output) and NumPy, on one
seeded 1080p float32 image. Rounds alternate between the implementations, so background load hits
all alike; medians are printed as GB/s (bytes read + written) and as ratios in this run.

    python bench/colour_speed.py [--rounds 15] [--size 1920x1080] [--block 10]

--block K: each round runs each case K times in a row (after one untimed call), as the suite's
cases run: caches and thread pools stay warm, which favours OpenCV's pool far more than K=1 does.

Every output is checked against phongcl.colour_reference before it is timed.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import pyopencl as cl

from phongcl import colour
from phongcl.benchmark.limits import CopyBandwidth
from phongcl.colour import reference
from phongcl.runtime import event_seconds, get_runtime

CASES = [("rgb", "hsv", False), ("rgb", "hsv", True), ("hsv", "rgb", False), ("rgb", "srgb", False),
         ("srgb", "rgb", False), ("rgb", "yiq", False), ("rgb", "log", False), ("rgb", "y", False)]


def _error(got, want, dst):
    err = np.abs(got.astype(np.float64) - want) / np.maximum(1.0, np.abs(want))
    if dst == "hsv":
        dh = np.abs(got[..., 0].astype(np.float64) - want[..., 0]) % 360.0
        err[..., 0] = np.minimum(dh, 360.0 - dh) / 360.0
    return float(err.max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--cases", default="all", help="'hsv' for the RGB->HSV cases only")
    ap.add_argument("--block", type=int, default=1, help="back-to-back calls per case and round")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    n = w * h
    rt = get_runtime(None)
    rng = np.random.default_rng(5)
    timers = {}          # name -> (callable returning seconds, bytes)

    big = CopyBandwidth(rt)
    timers["copy kernel 128 MiB (suite)"] = (lambda: big.run_kernel().seconds, 2.0 * big.nbytes)
    same = CopyBandwidth(rt, nbytes=n * 12)
    timers["copy kernel 1080p RGB (same bytes as RGB->RGB)"] = (lambda: same.run_kernel().seconds, 2.0 * same.nbytes)

    cases = [c for c in CASES if args.cases == "all" or c[1] == args.cases or c[0] == args.cases]
    for src, dst, alpha in cases:
        image = rng.uniform(0.0, 1.0, (n, len(reference.CHANNELS[src]) + alpha)).astype(np.float32)
        if src == "hsv":
            image[:, 0] *= 360.0
        want = reference.convert(image, src, dst)
        src_buf = rt.buffer(image)
        for kind in ("fast", "simple"):
            conv = colour.Converter(src, dst, alpha=alpha, device=rt, kernel=kind)
            dst_buf = rt.empty(n * 4 * conv.out_channels)
            conv(src_buf, dst_buf, n).wait()
            out = np.empty((n, conv.out_channels), np.float32)
            cl.enqueue_copy(rt.queue, out, dst_buf)
            rt.queue.finish()
            err = _error(out, want, dst)
            assert err < 1e-5, f"{kind} {src}->{dst}: error {err:g}"
            name = f"phongcl {kind} {src}->{dst}{' +alpha' if alpha else ''}"
            timers[name] = ((lambda c=conv, s=src_buf, d=dst_buf: event_seconds(c(s, d, n))), sum(conv.nbytes(n)))

    try:
        import cv2
        for src, dst, code in (("rgb", "hsv", cv2.COLOR_RGB2HSV), ("hsv", "rgb", cv2.COLOR_HSV2RGB)):
            if not any(c[0] == src and c[1] == dst for c in cases):
                continue
            image = rng.uniform(0.0, 1.0, (h, w, 3)).astype(np.float32)
            if src == "hsv":
                image[..., 0] *= 359.0
            out = np.empty_like(image)
            cv2.cvtColor(image, code, dst=out)
            err = _error(out, reference.convert(image, src, dst), dst)
            assert err < 1e-4, f"OpenCV {src}->{dst}: error {err:g}"

            def run_cv(img=image, o=out, c=code):
                t = time.perf_counter()
                cv2.cvtColor(img, c, dst=o)
                return time.perf_counter() - t
            timers[f"OpenCV cvtColor {src}->{dst} ({cv2.getNumThreads()} threads)"] = (run_cv, 2 * image.nbytes)
    except ImportError:
        cv2 = None

    image = rng.uniform(0.0, 1.0, (h, w, 3)).astype(np.float32)

    def run_numpy():
        t = time.perf_counter()
        reference.convert(image, "rgb", "hsv")
        return time.perf_counter() - t
    timers["NumPy reference rgb->hsv (float64)"] = (run_numpy, 2 * image.nbytes)

    times = {k: [] for k in timers}
    for name, (fn, _) in timers.items():
        fn()                                           # warm-up
    for r in range(args.rounds):
        for name, (fn, _) in timers.items():
            if name.startswith("NumPy") and r >= 3:
                continue
            if args.block > 1:
                fn()                                   # untimed: warm this case
            times[name].extend(fn() for _ in range(args.block))

    copy_name = "copy kernel 128 MiB (suite)"
    copy_gbs = timers[copy_name][1] / np.median(times[copy_name]) / 1e9
    cv_name = next((k for k in timers if k.startswith("OpenCV cvtColor rgb->hsv")), None)
    cv_gbs = timers[cv_name][1] / np.median(times[cv_name]) / 1e9 if cv_name else float("nan")
    plat = rt.device.platform
    print(f"# {platform.processor() or platform.machine()}, {rt.device.name}; {plat.version}; "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {w}x{h}, {args.rounds} rounds x {args.block} calls, "
          f"medians; load {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"| case | ms | GB/s | / copy (suite) | / OpenCV RGB->HSV |")
    print("|---|---|---|---|---|")
    for name, (fn, nbytes) in timers.items():
        med = float(np.median(times[name]))
        gbs = nbytes / med / 1e9
        print(f"| {name} | {med * 1e3:.2f} | {gbs:.1f} | {gbs / copy_gbs:.2f} | {gbs / cv_gbs:.2f} |")


if __name__ == "__main__":
    main()
