"""The fast colour kernel (kernels/colour_fast.cl: PACKS_PER_ITEM packs of 16 pixels per work-item)
and the colour stage fused into the shading kernels (kernels/colour_output.h), against the NumPy reference.

tests/test_colour.py runs every conversion test with both kernels; here: pixel counts that are not
a multiple of the pack of 16, every channel layout, buffers that are only float-aligned, the stated
error bounds of colour_fast.h's log2/exp2/reciprocal, and shade(space=...) against the separate pass."""
from __future__ import annotations

import numpy as np
import pytest

import testscenes as ts
from phongcl import colour
from phongcl.colour import reference

from test_colour import TOL, assert_close, rgba_image

COUNTS = (1, 15, 17, 16 * 5 + 9)        # one pixel, a partial pack alone, a pack and one, several + tail


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(61)


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("alpha", [False, True], ids=["rgb", "rgba"])
@pytest.mark.parametrize("dst", ["hsv", "yiq", "srgb", "log", "y"])
def test_fast_kernel_any_pixel_count(rng, n, alpha, dst, device):
    image = (rng.random((n, 3 + alpha), dtype=np.float32) * 1.2 - 0.1).astype(np.float32)
    got = colour.convert(image, "rgb", dst, device=device, kernel="fast")
    assert got.shape == (n, len(reference.CHANNELS[dst]) + alpha)
    assert_close(got, reference.convert(image, "rgb", dst), dst)
    if alpha:
        assert np.array_equal(got[:, -1], image[:, -1]), "alpha must pass through untouched"


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("alpha", [False, True], ids=["y", "ya"])
def test_fast_kernel_grey_input(rng, n, alpha, device):
    grey = rng.random((n, 1 + alpha), dtype=np.float32)
    for dst in ("rgb", "hsv", "y709"):
        got = colour.convert(grey, "y", dst, device=device, kernel="fast")
        assert_close(got, reference.convert(grey, "y", dst), dst)


def test_fast_and_simple_kernels_agree_on_hdr_and_negatives(rng, device):
    image = rgba_image(rng, 13, 29)                 # 377 pixels: 23 packs and a tail of 9
    image[1:, :, :3] = image[1:, :, :3] * 6.0 - 1.0
    for dst in ("cmy", "hsv", "yiq", "srgb", "gamma", "log"):
        fast = colour.convert(image, "rgb", dst, device=device, kernel="fast")
        simple = colour.convert(image, "rgb", dst, device=device, kernel="simple")
        assert_close(fast, reference.convert(image, "rgb", dst), dst)
        assert_close(fast, simple.astype(np.float64), dst)
        back = colour.convert(fast, dst, "rgb", device=device, kernel="fast")
        assert_close(back, reference.convert(fast, dst, "rgb"), "rgb")


def test_fast_kernel_on_a_float_aligned_host_buffer(rng, device):
    """A CL_MEM_USE_HOST_PTR buffer keeps the host address, which need not be 64-byte aligned
    (aligned float16 loads crashed on such a buffer)."""
    import pyopencl as cl
    rt = device
    n = 16 * 4 + 3
    backing = rng.random(n * 4 + 1, dtype=np.float32)
    image = backing[1:].reshape(n, 4)                # 4 bytes past an aligned start
    conv = colour.Converter("rgb", "hsv", alpha=True, device=rt, kernel="fast")
    src = cl.Buffer(rt.context, cl.mem_flags.READ_ONLY | cl.mem_flags.USE_HOST_PTR, hostbuf=image)
    out = np.empty(n * 4 + 1, np.float32)[1:].reshape(n, 4)
    dst = cl.Buffer(rt.context, cl.mem_flags.WRITE_ONLY | cl.mem_flags.USE_HOST_PTR, hostbuf=out)
    conv(src, dst, n).wait()
    cl.enqueue_copy(rt.queue, out, dst)
    rt.queue.finish()
    assert_close(out, reference.convert(image, "rgb", "hsv"), "hsv")


@pytest.mark.parametrize("kernel", ["fast", "simple"])
def test_convert_in_place_and_through_copies_agree(rng, kernel, device):
    """colour.convert wraps the arrays on a device sharing host memory (zero_copy None) and copies
    through device buffers otherwise: both give the reference's result, bit for bit the same."""
    image = rng.random((37, 11, 4), dtype=np.float32)[:, 3:, :]      # a non-contiguous view
    wrapped = colour.convert(image, "rgb", "hsv", device=device, kernel=kernel)
    copied = colour.convert(image, "rgb", "hsv", device=device, kernel=kernel, zero_copy=False)
    assert np.array_equal(wrapped, copied)
    assert_close(wrapped, reference.convert(image, "rgb", "hsv"), "hsv")


def test_portable_math_without_prefetch_agrees(rng, monkeypatch, device):
    """colour_fast.cl on fast_math.h's portable path (no x86 estimate or getmant instructions:
    log2_encode falls back to log2_colour) and without COLOUR_PREFETCH, as a non-x86 device builds
    it: every conversion still within the tolerances of the reference."""
    source, name, options, pixels = colour.KERNELS["fast"]
    options = tuple(o for o in options if not o.startswith("-DCOLOUR_PREFETCH")) + ("-DFAST_MATH=FAST_MATH_PORTABLE",)
    monkeypatch.setitem(colour.KERNELS, "fast", (source, name, options, pixels))
    image = rgba_image(rng, 9, 29)                  # 261 pixels: 16 packs and a tail of 5
    image[1:, :, :3] = image[1:, :, :3] * 6.0 - 1.0
    for dst in ("hsv", "srgb", "gamma", "log", "yiq"):
        fast = colour.convert(image, "rgb", dst, device=device, kernel="fast")
        assert_close(fast, reference.convert(image, "rgb", dst), dst)
        back = colour.convert(fast, dst, "rgb", device=device, kernel="fast")
        assert_close(back, reference.convert(fast, dst, "rgb"), "rgb")


def _relative_error(got, want):
    want = np.asarray(want, np.float64)
    return float((np.abs(got - want) / np.abs(want)).max())


def test_stated_error_bounds_of_the_fast_math(device):
    """colour_fast.h: x^e relative error <= 2.4e-7 + e ln2 1.4e-7 |log2 x| (log2_colour, exp2_fast) for
    e > 1/2 and <= 2.4e-7 + e ln2 4.1e-7 (log2_encode) for e <= 1/2, so <= 2.5e-6 for x in [2^-8, 2^8]
    and e <= 2.4 either way; the log code (16 stops) takes log2_encode: absolute error <= 4.1e-7 / 16 plus
    the code's rounding (1.2e-7 below 2)."""
    x = np.geomspace(2.0 ** -8, 2.0 ** 8, 3 * 20000).astype(np.float32).reshape(-1, 3)
    for gamma in (2.4, 1.0, 0.5, 1 / 2.2, 1 / 2.4):
        got = colour.convert(x, "gamma", "rgb", gamma=gamma, device=device)   # x^gamma
        assert _relative_error(got, reference.convert(x, "gamma", "rgb", gamma=gamma)) <= 2.5e-6
    code = colour.convert(x, "rgb", "log", device=device)     # (log2(x / 0.18) + 8) / 16
    assert np.abs(code - reference.convert(x, "rgb", "log")).max() <= 4.1e-7 / 16 + 1.2e-7
    y = np.geomspace(0.18 / 2 ** 0.5, 0.18 * 2 ** 0.5, 3 * 20000).astype(np.float32).reshape(-1, 3)
    narrow = colour.convert(y, "rgb", "log", log_stops=(-0.5, 0.5), device=device)   # span 1: the log2's own error
    assert np.abs(narrow - reference.convert(y, "rgb", "log", log_stops=(-0.5, 0.5))).max() <= 4.1e-7 + 1.2e-7
    hsv = colour.convert(x[:, [0, 2, 1]] * [1, 0.5, 0.25], "rgb", "hsv", device=device)   # 1/C, 1/V
    want = reference.convert(x[:, [0, 2, 1]].astype(np.float64) * [1, 0.5, 0.25], "rgb", "hsv")
    assert np.abs(hsv[:, 0] - want[:, 0]).max() <= 1e-4 and np.abs(hsv[:, 1] - want[:, 1]).max() <= 3e-7
    huge = (x[:, [0, 2, 1]].astype(np.float64) * [1, 0.5, 0.25] * 2.0 ** 116).astype(np.float32)  # 2^108..2^124
    hsv = colour.convert(huge, "rgb", "hsv", device=device)    # up to the stated 2^125
    want = reference.convert(huge, "rgb", "hsv")
    assert np.abs(hsv[:, 0] - want[:, 0]).max() <= 1e-4 and np.abs(hsv[:, 1] - want[:, 1]).max() <= 3e-7


# ---- the colour stage fused into shade ------------------------------------------------------------

def _scene():
    from phongcl import load_scene
    return load_scene(ts.SCENES / "spheres.toml")


@pytest.mark.parametrize("engine", ["fast", "simple"])
@pytest.mark.parametrize("space, options", [("hsv", {}), ("y", {}), ("srgb", {}),
                                            ("log", {"exposure": 1.5, "log_stops": (-6.0, 4.0)}),
                                            ("gamma", {"gamma": 1.8})], ids=["hsv", "y", "srgb", "log", "gamma"])
def test_shade_with_space_is_the_separate_pass(engine, space, options, device):
    from phongcl import shade
    scene = _scene()
    size = (37, 23)                                   # rows of 37: two packs of 16 and a tail of 5
    rgba = shade(scene, size=size, device=device, engine=engine)
    fused = shade(scene, size=size, space=space, colour_options=options, device=device, engine=engine)
    assert fused.shape == (23, 37, len(reference.CHANNELS[space]) + 1)
    separate = colour.convert(rgba, "rgb", space, device=device, **options)
    assert_close(fused, reference.convert(rgba, "rgb", space, **options), space)
    assert_close(fused, separate.astype(np.float64), space)
    assert np.array_equal(fused[..., -1], rgba[..., -1]), "alpha must pass through untouched"
    assert TOL == 1e-5


def test_convert_reuses_its_converter(device, monkeypatch):
    """colour.convert makes its Converter once per set of settings (its checks and program lookup
    had cost ~0.1 ms of every call), and a new exposure is a new one."""
    made = []
    init = colour.Converter.__init__
    monkeypatch.setattr(colour.Converter, "__init__", lambda self, *a, **k: made.append(k) or init(self, *a, **k))
    image = np.full((2, 3, 3), 0.25, np.float32)
    first = colour.convert(image, "rgb", "srgb", device=device, exposure=0.75)
    again = colour.convert(image, "rgb", "srgb", device=device, exposure=0.75)
    np.testing.assert_array_equal(first, again)
    assert len(made) <= 1
    brighter = colour.convert(image, "rgb", "srgb", device=device, exposure=1.75)
    assert len(made) <= 2 and (brighter > first).all()
