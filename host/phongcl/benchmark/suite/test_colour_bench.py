"""Colour conversion: phongcl.colour's kernel on device buffers (GB/s, against the copy bandwidth
that test_limits measures), OpenCV's cvtColor (float32, preallocated output) and NumPy
(phongcl.colour_reference) in the same run, on the same 1080p float32 RGB image (seeded).
Every implementation is checked against the NumPy reference before it is timed."""
import time

import numpy as np
import pytest

from phongcl.benchmark.matrix import colour_size

PAIRS = (("rgb", "hsv"), ("hsv", "rgb"), ("rgb", "srgb"), ("rgb", "yiq"), ("rgb", "log"))
KERNELS = ("fast", "simple")          # phongcl.colour.KERNELS: colour_fast.cl and the readable colour.cl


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


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("pair", PAIRS, ids=["-".join(p) for p in PAIRS])
def test_colour_kernel(benchmark, pair, kernel, rounds, device, preset):
    colour = pytest.importorskip("phongcl.colour")
    import pyopencl as cl

    from phongcl.runtime import event_seconds

    benchmark.group = "colour"
    src, dst = pair
    image = _image(preset)
    if src == "hsv":
        image = image * np.float32([360.0, 1.0, 1.0])
    n = image.shape[0] * image.shape[1]
    conv = colour.Converter(src, dst, alpha=False, device=device, kernel=kernel)
    src_buf = device.buffer(image.reshape(n, 3))
    dst_buf = device.empty(n * 4 * conv.out_channels)
    out = np.empty((n, conv.out_channels), np.float32)
    conv(src_buf, dst_buf, n).wait()
    cl.enqueue_copy(device.queue, out, dst_buf)
    device.queue.finish()
    ref = colour.reference.convert(image, src, dst).reshape(n, -1)
    err = _hsv_error(out, ref) if dst == "hsv" else float(np.abs(out - ref).max())
    assert err < 1e-4, f"colour kernel {src}->{dst} differs from the reference by {err:g}"
    kernel_s = []
    benchmark.pedantic(lambda: kernel_s.append(event_seconds(conv(src_buf, dst_buf, n))), rounds=rounds,
                       iterations=1, warmup_rounds=0)
    nin, nout = conv.nbytes(n)
    med = float(np.median(kernel_s))
    benchmark.extra_info.update(kind="colour", impl=f"opencl {kernel}", pair=f"{src}->{dst}", pixels=n, bytes=nin + nout,
                                time_s=kernel_s, time_median_s=med, bytes_per_s=(nin + nout) / med,
                                max_error=err)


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
