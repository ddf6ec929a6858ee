"""Colour conversion: phongcl.colour's kernels (GB/s, and as a share of a copy of the same bytes
measured in the same rounds), OpenCV's cvtColor (float32, preallocated output) and NumPy
(phongcl.colour_reference), on the same 1080p float32 RGB image (seeded). The kernel and OpenCV
cases, which decide the colour target, run matrix.TARGET_ROUNDS_FACTOR times the suite's rounds.
Every implementation is checked against the NumPy reference before it is timed."""
import time

import numpy as np
import pytest

from phongcl.benchmark.matrix import TARGET_ROUNDS_FACTOR, colour_image_bytes, colour_size

PAIRS = (("rgb", "hsv"), ("hsv", "rgb"), ("rgb", "srgb"), ("rgb", "yiq"), ("rgb", "log"))
KERNELS = ("fast", "simple")          # phongcl.colour.KERNELS: colour_fast.cl and the readable colour.cl


_COPIES = {}


def _same_bytes_copy(device, preset):
    """The suite's copy kernel (limits.CopyBandwidth) on the bytes of one colour case (a 1080p float32
    RGB image in and out), one per device: run inside each colour round, so '% of copy' compares two
    figures taken at the same moment in the same cache state (the shared machine drifts between rounds)."""
    from phongcl.benchmark import limits

    key = (id(device), preset)
    if key not in _COPIES:
        _COPIES[key] = limits.CopyBandwidth(device, nbytes=colour_image_bytes(preset))
        _COPIES[key].run_kernel()
    return _COPIES[key]


def _image(preset):
    w, h = colour_size(preset)
    return np.random.default_rng(5).uniform(0.0, 1.0, (h, w, 3)).astype(np.float32)


def _hsv_error(got, ref):
    """Max error of HSV with hue compared on the circle (degrees; 0 == 360)."""
    dh = np.abs(got[..., 0].astype(np.float64) - ref[..., 0])
    dh = np.minimum(dh, 360.0 - dh) / 360.0
    return float(max(dh.max(), np.abs(got[..., 1:] - ref[..., 1:]).max()))


def _timed(benchmark, fn, rounds):
    fn()
    walls = []

    def one():
        t = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t)

    benchmark.pedantic(one, rounds=rounds, iterations=1, warmup_rounds=0)
    return walls


# Where the pixels live: "buffers" = the device's own buffers (PoCL: 4 KB pages); "numpy" = buffers
# wrapping the NumPy arrays (Runtime.wrap, what colour.convert does on CPU devices; huge pages where
# NumPy gets them), the memory OpenCV's cvtColor works on.
MEMORY = ("buffers", "numpy")


@pytest.mark.parametrize("memory", MEMORY)
@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("pair", PAIRS, ids=["-".join(p) for p in PAIRS])
def test_colour_kernel(benchmark, pair, kernel, memory, rounds, device, preset):
    colour = pytest.importorskip("phongcl.colour")
    import pyopencl as cl

    from phongcl.runtime import event_seconds

    if memory == "numpy" and (kernel != "fast" or not device.shares_host_memory):
        pytest.skip("NumPy-array buffers: the fast kernel on a device that shares host memory")
    benchmark.group = "colour"
    src, dst = pair
    image = _image(preset)
    if src == "hsv":
        image = image * np.float32([360.0, 1.0, 1.0])
    n = image.shape[0] * image.shape[1]
    conv = colour.Converter(src, dst, alpha=False, device=device, kernel=kernel)
    out = np.empty((n, conv.out_channels), np.float32)
    if memory == "numpy":
        pixels = np.ascontiguousarray(image.reshape(n, 3))
        src_buf, dst_buf = device.wrap(pixels), device.wrap(out, writable=True)
        conv(src_buf, dst_buf, n).wait()
        device.sync(dst_buf, out)
    else:
        src_buf = device.buffer(image.reshape(n, 3))
        dst_buf = device.empty(n * 4 * conv.out_channels)
        conv(src_buf, dst_buf, n).wait()
        cl.enqueue_copy(device.queue, out, dst_buf)
        device.queue.finish()
    ref = colour.reference.convert(image, src, dst).reshape(n, -1)
    err = _hsv_error(out, ref) if dst == "hsv" else float(np.abs(out - ref).max())
    assert err < 1e-4, f"colour kernel {src}->{dst} differs from the reference by {err:g}"
    nin, nout = conv.nbytes(n)
    copy = _same_bytes_copy(device, preset)
    rec = {k: [] for k in ("kernel_s", "call_s", "copy_rate")}

    def one():
        # a copy of the same bytes and the conversion, each the second of two calls in a row, so both
        # run in the same cache state and at the same moment of the shared machine
        copy.run_kernel()
        rec["copy_rate"].append(copy.run_kernel().rate)
        conv(src_buf, dst_buf, n).wait()
        t = time.perf_counter()
        event = conv(src_buf, dst_buf, n)
        event.wait()
        rec["call_s"].append(time.perf_counter() - t)     # enqueue to done: what OpenCV's wall time compares to
        rec["kernel_s"].append(event_seconds(event))

    benchmark.pedantic(one, rounds=TARGET_ROUNDS_FACTOR * rounds, iterations=1, warmup_rounds=0)
    nbytes = nin + nout
    med = float(np.median(rec["kernel_s"]))
    share = [nbytes / t / r for t, r in zip(rec["kernel_s"], rec["copy_rate"])]
    impl = f"opencl {kernel}" + (" (NumPy arrays)" if memory == "numpy" else "")
    benchmark.extra_info.update(kind="colour", impl=impl, pair=f"{src}->{dst}", pixels=n, bytes=nbytes,
                                time_s=rec["kernel_s"], time_median_s=med, bytes_per_s=nbytes / med,
                                call_s=rec["call_s"], call_median_s=float(np.median(rec["call_s"])), max_error=err,
                                copy_rate=rec["copy_rate"], copy_share_rounds=share,
                                copy_share_median=float(np.median(share)))


OPENCV_PAIRS = (("rgb", "hsv"), ("hsv", "rgb"))     # what cvtColor converts in float32 as phongcl does


@pytest.mark.parametrize("pair", OPENCV_PAIRS, ids=["-".join(p) for p in OPENCV_PAIRS])
def test_colour_against_opencv(benchmark, pair, rounds, device, preset):
    """phongcl's fast kernel (device buffers and NumPy-array buffers; and colour.convert(image, out=),
    the call a user writes, as cvtColor(image, code, dst=) is) and OpenCV's cvtColor in
    alternating rounds, so background load hits all alike: the figures are medians of per-round
    ratios of median call times. In a round each implementation runs a block: WARM untimed calls,
    then CALLS timed ones. Why blocks: both libraries keep thread pools, and OpenCV's workers spin
    for a while after a call (its pthreads pool waits actively); on a 2-core machine that takes a
    core from the next PoCL call (measured: 2.5 ms instead of 1.2), and a pool woken from sleep makes
    its first call slow (OpenCV 4.7 ms instead of 1.0 after a 20 ms pause). The untimed calls let
    each library reach its own steady state, as in a program that converts many images."""
    cv2 = pytest.importorskip("cv2")
    colour = pytest.importorskip("phongcl.colour")
    import pyopencl as cl

    from phongcl.runtime import event_seconds

    benchmark.group = "colour vs OpenCV"
    src, dst = pair
    code = {("rgb", "hsv"): cv2.COLOR_RGB2HSV, ("hsv", "rgb"): cv2.COLOR_HSV2RGB}[pair]
    image = _image(preset)
    if src == "hsv":
        image = image * np.float32([359.0, 1.0, 1.0])
    n = image.shape[0] * image.shape[1]
    ref = colour.reference.convert(image, src, dst).reshape(n, -1)
    conv = colour.Converter(src, dst, alpha=False, device=device, kernel="fast")
    cv_out = np.empty_like(image)
    pixels = np.ascontiguousarray(image.reshape(n, 3))
    out = np.empty((n, 3), np.float32)
    bufs = {"buffers": (device.buffer(pixels), device.empty(out.nbytes))}
    if device.shares_host_memory:
        bufs["numpy"] = (device.wrap(pixels), device.wrap(out, writable=True))

    def err(got):
        return _hsv_error(got, ref) if dst == "hsv" else float(np.abs(got - ref).max())

    cv2.cvtColor(image, code, dst=cv_out)
    assert err(cv_out.reshape(n, 3)) < 1e-4, "OpenCV differs from the reference"
    for name, (a, b) in bufs.items():
        conv(a, b, n).wait()
        if name == "numpy":
            device.sync(b, out)
        else:
            cl.enqueue_copy(device.queue, out, b)
            device.queue.finish()
        assert err(out) < 1e-4, f"phongcl ({name}) differs from the reference"

    # the library call a user writes, as cv2.cvtColor(image, code, dst=): colour.convert(image, out=)
    convert_out = np.empty_like(image)
    colour.convert(image, src, dst, device=device, out=convert_out)
    assert err(convert_out.reshape(n, 3)) < 1e-4, "phongcl.colour.convert differs from the reference"

    calls, warm = 5, 2
    times = {"opencv": [], **{f"kernel {k}": [] for k in bufs}, **{f"call {k}": [] for k in bufs},
             "call colour.convert(out=)": []}
    ratios = {k: [] for k in times if k != "opencv"}

    def one_round():
        here = {k: [] for k in times}
        for _ in range(warm):
            cv2.cvtColor(image, code, dst=cv_out)
        for _ in range(calls):
            t = time.perf_counter()
            cv2.cvtColor(image, code, dst=cv_out)
            here["opencv"].append(time.perf_counter() - t)
        for name, (a, b) in bufs.items():
            for _ in range(warm):
                conv(a, b, n).wait()
            for _ in range(calls):
                t = time.perf_counter()
                event = conv(a, b, n)
                event.wait()
                here[f"call {name}"].append(time.perf_counter() - t)
                here[f"kernel {name}"].append(event_seconds(event))
        for _ in range(warm):
            colour.convert(image, src, dst, device=device, out=convert_out)
        for _ in range(calls):
            t = time.perf_counter()
            colour.convert(image, src, dst, device=device, out=convert_out)
            here["call colour.convert(out=)"].append(time.perf_counter() - t)
        cv = float(np.median(here["opencv"]))
        for k, v in here.items():
            times[k] += v
            if k != "opencv":
                ratios[k].append(cv / float(np.median(v)))      # > 1: phongcl is faster

    benchmark.pedantic(one_round, rounds=TARGET_ROUNDS_FACTOR * rounds, iterations=1, warmup_rounds=0)
    benchmark.extra_info.update(kind="colour_vs_opencv", pair=f"{src}->{dst}", pixels=n, calls_per_round=calls,
                                warm_calls_per_round=warm,
                                threads=cv2.getNumThreads(), impl_time_s=times,
                                time_median_s=float(np.median(times["kernel numpy" if "call numpy" in times
                                                                   else "kernel buffers"])),
                                impl_time_median_s={k: float(np.median(v)) for k, v in times.items()},
                                speed_ratio_rounds=ratios,
                                speed_ratio_median={k: float(np.median(v)) for k, v in ratios.items()})


def test_colour_opencv(benchmark, rounds, preset):
    cv2 = pytest.importorskip("cv2")
    from phongcl.colour_reference import convert

    benchmark.group = "colour"
    image = _image(preset)
    out = np.empty_like(image)
    cv2.cvtColor(image, cv2.COLOR_RGB2HSV, dst=out)
    err = _hsv_error(out, convert(image, "rgb", "hsv"))
    assert err < 1e-4, f"OpenCV RGB2HSV differs from the reference by {err:g}"
    walls = _timed(benchmark, lambda: cv2.cvtColor(image, cv2.COLOR_RGB2HSV, dst=out), rounds)
    med = float(np.median(walls))
    benchmark.extra_info.update(kind="colour", impl="opencv", pair="rgb->hsv", pixels=image.shape[0] * image.shape[1],
                                bytes=2 * image.nbytes, time_s=walls, time_median_s=med,
                                bytes_per_s=2 * image.nbytes / med, max_error=err, threads=cv2.getNumThreads())


def test_colour_numpy(benchmark, rounds, preset):
    colour_reference = pytest.importorskip("phongcl.colour_reference")

    benchmark.group = "colour"
    image = _image(preset)
    walls = _timed(benchmark, lambda: colour_reference.convert(image, "rgb", "hsv"), rounds)
    med = float(np.median(walls))
    benchmark.extra_info.update(kind="colour", impl="numpy", pair="rgb->hsv", pixels=image.shape[0] * image.shape[1],
                                bytes=2 * image.nbytes, time_s=walls, time_median_s=med,
                                bytes_per_s=2 * image.nbytes / med, max_error=0.0)
