"""Colour spaces and encodings: kernels (phongcl.colour) against the NumPy reference, closed forms,
colorsys and scikit-image; round trips, monotonicity, alpha, the shading stage and `phongcl convert`."""
from __future__ import annotations

import colorsys
import functools
import itertools
import math

import numpy as np
import pytest

import testscenes as ts
from phongcl import colour
from phongcl.colour import reference
from phongcl.colour_reference import ColourError

SPACES_3 = ("rgb", "cmy", "hsv", "yiq", "srgb", "gamma", "log")   # three channels, invertible
GREY_SPACES = ("y", "y709")
TOL = 1e-5
HUE_TOL = 1e-3                                                      # degrees


def hue_distance(a, b):
    d = np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)) % 360.0
    return np.minimum(d, 360.0 - d)


def max_error(got, want, space):
    """Max error per channel: absolute for |values| <= 1, relative above (float32 holds ~7 digits
    of an HDR value); HSV hue in degrees around the circle (359.9999 vs 0 is close)."""
    want = np.asarray(want, np.float64)
    err = np.abs(np.asarray(got, np.float64) - want) / np.maximum(1.0, np.abs(want))
    if space == "hsv":
        err[..., 0] = hue_distance(got[..., 0], want[..., 0])
    return err.reshape(-1, err.shape[-1]).max(axis=0)


def assert_close(got, want, space, tol=TOL, hue_tol=HUE_TOL):
    err = max_error(got, want, space)
    limit = np.full(err.shape, tol)
    if space == "hsv":
        limit[0] = hue_tol
    assert np.all(err <= limit), f"{space}: max abs error per channel {err} exceeds {limit}"


EPS = 1e-6
EDGE_RGB = np.array([
    [0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5], [0.18, 0.18, 0.18], [1e-4, 1e-4, 1e-4],      # black, white, greys
    [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 1, 1], [1, 0, 1], [1, 1, 0],                    # primaries, secondaries
    [1, 1e-4, 0], [1, 0, 1e-4], [1, 0, 1e-7], [1, 1e-7, 0], [0.5, 0.25, 0.25 + 1e-6],    # hue near 0 / 360
    [1 - EPS, 1 - EPS, 1 - EPS], [1 - EPS, 0.5, 0.25], [1 + EPS, 0.5, 0.25],             # just below / above 1
    [1 + EPS, 1 + EPS, 1 + EPS], [0.25, 1 - EPS, 1 + EPS], [0.0031308, 0.04045, 0.003],  # sRGB break
    [0.3, 0.3, 0.2], [0.2, 0.3, 0.3], [0.3, 0.2, 0.3],                                    # ties in the max
], dtype=np.float32)


def rgba_image(rng, h=24, w=32):
    """Random linear RGBA with the edge cases in the first row."""
    img = rng.random((h, w, 4), dtype=np.float32)
    img[0, :len(EDGE_RGB), :3] = EDGE_RGB
    return img


@pytest.fixture(params=["fast", "simple"])
def convert(device, request):
    """phongcl.colour.convert on the device under test (PHONGCL_TEST, see conftest.py), with each
    kernel: the fast colour_fast.cl and the readable colour.cl (tests/test_colour_fast.py has more)."""
    return functools.partial(colour.convert, device=device, kernel=request.param)


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(20240604)


@pytest.fixture(scope="module")
def image(rng):
    return rgba_image(rng)


# ---- constants ---------------------------------------------------------------------------------

def test_yiq_matrix_is_the_specified_one_and_its_exact_inverse(convert):
    specified = np.array([[0.299, 0.587, 0.114], [0.596, -0.275, -0.321], [0.212, -0.523, 0.311]])
    assert np.array_equal(reference.YIQ_FROM_RGB, specified)
    assert np.allclose(reference.RGB_FROM_YIQ @ specified, np.eye(3), rtol=0, atol=1e-14)
    # the kernel's inverse: unit Y, I and Q vectors come back as the columns of the float64 inverse
    out = convert(np.eye(3, dtype=np.float32), "yiq", "rgb")
    assert np.allclose(out, reference.RGB_FROM_YIQ.T, rtol=0, atol=1e-6)


def test_luma_weights(convert):
    assert np.array_equal(reference.LUMA_601, [0.299, 0.587, 0.114])
    assert np.array_equal(reference.LUMA_709, [0.2126, 0.7152, 0.0722])
    out = convert(np.eye(3, dtype=np.float32), "rgb", "y709")
    assert np.allclose(out[:, 0], [0.2126, 0.7152, 0.0722], rtol=0, atol=1e-7)


# ---- kernels vs the reference ------------------------------------------------------------------

@pytest.mark.parametrize("dst", SPACES_3 + GREY_SPACES)
def test_encode_matches_reference(image, dst, convert):
    got = convert(image, "rgb", dst)
    want = reference.convert(image, "rgb", dst)
    assert got.shape == want.shape == image.shape[:-1] + (len(reference.CHANNELS[dst]) + 1,)
    assert_close(got, want, dst)
    assert np.array_equal(got[..., -1], image[..., -1]), "alpha must pass through untouched"


def random_in_space(rng, space, shape=(24, 32)):
    """Samples drawn in the space's own domain (not only encodings of RGB)."""
    u = rng.random(shape + (3,))
    if space == "hsv":
        u[..., 0] *= 360.0
        u[0, :6, 0] = [0.0, 1e-4, 359.9999, 360.0, 720.5, -30.0]     # hue wraps
    elif space == "yiq":
        u = u @ reference.YIQ_FROM_RGB.T
    elif space == "log":
        u = u * 1.2 - 0.1                                            # the toe below code 0 and above 1
    return u.astype(np.float32)


@pytest.mark.parametrize("src", SPACES_3)
def test_decode_matches_reference(rng, src, convert):
    img = random_in_space(rng, src)
    assert_close(convert(img, src, "rgb"), reference.convert(img, src, "rgb"), "rgb")


def test_any_pair_goes_through_rgb(image, convert):
    got = convert(convert(image, "rgb", "hsv"), "hsv", "yiq")
    want = reference.convert(image, "rgb", "yiq")
    assert_close(got, want, "yiq")
    direct = convert(reference.convert(image, "rgb", "log").astype(np.float32), "log", "hsv",
                            exposure=1.0)
    assert_close(direct, reference.convert(image, "rgb", "hsv", exposure=1.0), "hsv", tol=4e-5)


def test_three_channel_images_and_grey_input(rng, convert):
    rgb = rng.random((5, 7, 3), dtype=np.float32)
    assert_close(convert(rgb, "rgb", "hsv"), reference.convert(rgb, "rgb", "hsv"), "hsv")
    grey = rng.random((5, 7, 1), dtype=np.float32)
    out = convert(grey, "y", "rgb")
    assert out.shape == (5, 7, 3) and np.array_equal(out, np.repeat(grey, 3, axis=-1))


# ---- independent libraries ---------------------------------------------------------------------

def test_hsv_against_colorsys(image, convert):
    rgb = image[..., :3].reshape(-1, 3).astype(np.float64)
    theirs = np.array([colorsys.rgb_to_hsv(*p) for p in rgb])
    ours = convert(rgb.astype(np.float32), "rgb", "hsv")
    assert np.all(hue_distance(ours[:, 0], 360.0 * theirs[:, 0]) <= HUE_TOL)
    assert np.allclose(ours[:, 1:], theirs[:, 1:], rtol=0, atol=TOL)


def test_yiq_against_colorsys(image, convert):
    # colorsys uses rounded coefficients (Y = 0.30 R + 0.59 G + 0.11 B, I and Q from 0.74/0.27/0.48/0.41
    # on R-Y, B-Y), which differ from the specified matrix by up to 0.004 on [0, 1]^3: hence the tolerance.
    rgb = image[..., :3].reshape(-1, 3).astype(np.float64)
    theirs = np.array([colorsys.rgb_to_yiq(*p) for p in rgb])
    ours = convert(rgb.astype(np.float32), "rgb", "yiq")
    assert np.abs(ours - theirs).max() <= 0.0045
    back = convert(theirs.astype(np.float32), "yiq", "rgb")
    assert np.abs(back - np.array([colorsys.yiq_to_rgb(*p) for p in theirs])).max() <= 0.01


def test_against_scikit_image(image, convert):
    from skimage import color as skcolor          # a test dependency (setup.cfg [test])
    rgb = np.ascontiguousarray(image[..., :3])
    hsv = convert(rgb, "rgb", "hsv")
    theirs = skcolor.rgb2hsv(rgb.astype(np.float64))
    assert np.all(hue_distance(hsv[..., 0], 360.0 * theirs[..., 0]) <= HUE_TOL)
    assert np.allclose(hsv[..., 1:], theirs[..., 1:], rtol=0, atol=TOL)
    # scikit-image's YIQ rows are the inverse of a rounded inverse (0.59590059 for 0.596, ...): <= 5e-4 apart
    assert np.abs(convert(rgb, "rgb", "yiq") - skcolor.rgb2yiq(rgb.astype(np.float64))).max() <= 1e-3


# ---- HSV conventions, HDR and negative values ----------------------------------------------------

def test_hsv_conventions(convert):
    rgb = np.array([[0, 0, 0], [0.3, 0.3, 0.3], [1, 1, 1], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0],
                    [1, 0, 1e-6], [1, 0, 1e-8]], np.float32)       # the last: 6 - 1e-8 rounds to 6 in float32
    hsv = convert(rgb, "rgb", "hsv")
    assert np.array_equal(hsv[:3, :2], np.zeros((3, 2))), "greys and black: H = 0, S = 0"
    assert np.allclose(hsv[3:7, 0], [0, 120, 240, 60], atol=HUE_TOL)
    assert np.all((hsv[:, 0] >= 0) & (hsv[:, 0] < 360)), "H in [0, 360)"
    assert 359.99 < hsv[7, 0] < 360
    wrapped = np.array([[30, 1, 1], [390, 1, 1], [-330, 1, 1], [360, 0.5, 0.8], [0, 0.5, 0.8]], np.float32)
    back = convert(wrapped, "hsv", "rgb")
    assert np.allclose(back[0], back[1], atol=TOL) and np.allclose(back[0], back[2], atol=TOL)
    assert np.allclose(back[3], back[4], atol=TOL)
    assert np.allclose(back[0], [1, 0.5, 0], atol=TOL)


@pytest.mark.parametrize("impl", ["kernel", "reference"])
def test_hsv_above_one_and_below_zero(impl, convert):
    conv = convert if impl == "kernel" else reference.convert
    rgb = np.array([[2.0, 1.0, 0.5], [16.0, 16.0, 16.0],   # HDR: V > 1, S and H keep their meaning
                    [-0.25, 0.5, 0.25],                    # a negative channel with V > 0: S > 1, invertible
                    [-0.5, -0.2, -0.1]], np.float32)       # V <= 0: S = 0, comes back as grey V
    hsv = np.asarray(conv(rgb, "rgb", "hsv"))
    assert np.allclose(hsv[0], [60 * (1 - 0.5) / 1.5, 0.75, 2.0], atol=TOL)
    assert np.allclose(hsv[1], [0, 0, 16.0], atol=TOL)
    assert np.allclose(hsv[2], [60 * ((0.25 + 0.25) / 0.75 + 2), 1.5, 0.5], atol=HUE_TOL)
    assert hsv[3, 1] == 0 and hsv[3, 2] == np.float32(-0.1)
    back = np.asarray(conv(hsv.astype(np.float32), "hsv", "rgb"))
    assert np.allclose(back[:3], rgb[:3], rtol=1e-6, atol=TOL)
    assert np.allclose(back[3], [-0.1, -0.1, -0.1], atol=TOL)


# ---- encodings: closed forms, monotonicity ---------------------------------------------------------

def test_srgb_closed_forms(convert):
    x = np.array([[0, 1, 0.0031308], [0.18, 0.5, 2.0], [-0.18, -0.001, 1e-3]], np.float32)
    code = convert(x, "rgb", "srgb")

    def srgb(v):
        a = abs(v)
        c = 12.92 * a if a <= 0.0031308 else 1.055 * math.pow(a, 1 / 2.4) - 0.055
        return math.copysign(c, v)

    want = np.vectorize(srgb)(x.astype(np.float64))
    assert np.allclose(code, want, rtol=0, atol=1e-6)
    assert abs(code[0, 2] - 0.04045) < 1e-6 and code[0, 1] == pytest.approx(1.0, abs=1e-6)
    decoded = convert(np.array([[0.5, 0.04045, 1.0]], np.float32), "srgb", "rgb")
    assert np.allclose(decoded, [[((0.5 + 0.055) / 1.055) ** 2.4, 0.04045 / 12.92, 1.0]], atol=1e-6)


def test_srgb_matches_display_writer(convert):
    """The kernel and the display writers' images.srgb_encode both give IEC 61966-2-1's piecewise
    formula, written out here (not taken from the code under test)."""
    from phongcl.images import srgb_encode
    x = np.linspace(0, 1, 999, dtype=np.float32).reshape(-1, 3)
    xd = x.astype(np.float64)
    iec = np.where(xd <= 0.0031308, 12.92 * xd, 1.055 * xd ** (1 / 2.4) - 0.055)
    assert np.allclose(convert(x, "rgb", "srgb"), iec, rtol=0, atol=1e-6)
    assert np.allclose(srgb_encode(xd), iec, rtol=0, atol=1e-12)
    assert np.allclose(srgb_encode(np.array([-0.5, 2.0])), [0.0, 1.0], rtol=0, atol=1e-12)   # the writers clamp first


def test_log_closed_forms_and_exposure(convert):
    x = np.array([[0.18, 0.18 * 2 ** 8, 0.18 * 2 ** -8], [0.36, 0.0, -0.01]], np.float32)
    code = convert(x, "rgb", "log")
    black = -1.0 / (16 * math.log(2))                  # the toe's tangent line at 0
    slope = 1.0 / (0.18 * 2 ** -8 * math.log(2) * 16)
    want = [[0.5, 1.0, 0.0], [0.5 + 1 / 16, black, black - 0.01 * slope]]
    assert np.allclose(code, want, rtol=0, atol=2e-6)
    assert np.allclose(convert(x[:1], "rgb", "log", exposure=1.0)[0, 0], 0.5 + 1 / 16, atol=1e-6)
    narrow = convert(np.float32([[0.18 * 2 ** -2, 0.18, 0.18 * 2 ** 2]]), "rgb", "log", log_stops=(-2, 2))
    assert np.allclose(narrow, [[0, 0.5, 1]], atol=1e-6)


def test_gamma_closed_form(convert):
    x = np.array([[0.0, 0.25, 1.0], [2.0, -0.25, 0.5]], np.float32)
    code = convert(x, "rgb", "gamma", gamma=2.4)
    assert np.allclose(code, np.sign(x) * np.abs(x.astype(np.float64)) ** (1 / 2.4), rtol=0, atol=1e-6)


@pytest.mark.parametrize("space", ["srgb", "gamma", "log", "y", "y709"])
def test_encodings_are_monotonic(space, convert):
    ramp = np.linspace(-0.5, 4.0, 3 * 1500, dtype=np.float32)
    x = np.repeat(ramp[:, None], 3, axis=1)
    code = convert(x, "rgb", space)[:, 0]
    assert np.all(np.diff(code) > 0), f"{space} encoding is not increasing"
    if space not in GREY_SPACES:
        back = convert(np.repeat(code[:, None], 3, axis=1), space, "rgb")[:, 0]
        assert np.all(np.diff(back) > 0), f"{space} decoding is not increasing"


# ---- round trips --------------------------------------------------------------------------------

@pytest.mark.parametrize("space", SPACES_3)
def test_round_trip(image, space, convert):
    there = convert(image, "rgb", space)
    back = convert(there, space, "rgb")
    assert_close(back, image, "rgb")
    exposed = convert(convert(image, "rgb", space, exposure=2.5), space, "rgb", exposure=-2.5)
    assert_close(exposed, image, "rgb")


@pytest.mark.parametrize("space", GREY_SPACES)
def test_grey_round_trip(rng, space, convert):
    grey = np.repeat(rng.random((50, 1), dtype=np.float32), 3, axis=1)    # Y alone is invertible on greys
    y = convert(grey, "rgb", space)
    assert y.shape == (50, 1)
    assert_close(convert(y, space, "rgb"), grey, "rgb")


# ---- NaN, denormals, the log range ---------------------------------------------------------------

NAN_SOURCES = {"rgb": (0.5, 0.3, 0.2), "hsv": (40.0, 0.5, 0.6), "srgb": (0.7, 0.5, 0.3), "log": (0.6, 0.5, 0.4),
               "cmy": (0.5, 0.7, 0.8), "yiq": (0.4, 0.1, -0.05), "gamma": (0.7, 0.5, 0.3)}


@pytest.mark.parametrize("src", sorted(NAN_SOURCES))
@pytest.mark.parametrize("dst", SPACES_3 + GREY_SPACES)
def test_nan_propagates(src, dst, convert):
    """colour_reference's rule: a NaN channel stays NaN through the per-channel encodings, enters
    every output of CMY, YIQ and luma that uses it, and makes the whole pixel NaN through HSV; the
    other channels are the reference's. (The kernels had turned NaN into plausible values: sRGB 0.055,
    an HSV with V = 0.2, log 0.)"""
    if src == dst:
        pytest.skip("the identity")
    x = np.tile(np.asarray(NAN_SOURCES[src], np.float32), (4, 1))
    for c in range(3):
        x[c + 1, c] = np.nan                       # row 0 has none
    got = convert(x, src, dst)
    want = reference.convert(x, src, dst)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    assert np.isnan(want[1:]).any(axis=-1).all()  # every NaN input reaches the output
    np.testing.assert_allclose(got[~np.isnan(want)], want[~np.isnan(want)], rtol=1e-4, atol=1e-5)


INF_VALUES = (np.inf, -np.inf, 400.0, 1.0, 0.5, 0.0, -0.25)
INF_PIXELS = np.array([p for p in itertools.product(INF_VALUES, repeat=3) if np.isinf(p).any()], np.float32)


def non_finite_kind(a):
    """0 finite, 1 NaN, 2 +inf, 3 -inf, per value."""
    return np.select([np.isnan(a), a == np.inf, a == -np.inf], [1, 2, 3], 0)


@pytest.mark.parametrize("src, dst", [("rgb", d) for d in SPACES_3[1:] + GREY_SPACES]
                         + [(s, "rgb") for s in SPACES_3[1:]])
def test_infinite_channels_follow_the_reference(src, dst, convert):
    """An infinite channel (an HDR firefly at half float's inf, say), with every mix of ordinary and
    infinite others: each output is NaN, +inf or -inf exactly where the float64 reference's is, and
    the finite ones are the reference's. HSV, either way: an infinite channel gives a NaN pixel, as a
    NaN does (S = inf/inf has no value, an infinite H is no angle). (The fast kernel had given a NaN
    hue beside a finite S and V, and its log code had overflowed to inf above 6e37; the reference had
    failed on an infinite H and the readable kernel given a grey.)"""
    x = INF_PIXELS
    got = convert(x, src, dst)
    with np.errstate(all="ignore"):                     # inf - inf and the like, as expected
        want = reference.convert(x, src, dst)
    np.testing.assert_array_equal(non_finite_kind(got), non_finite_kind(want))
    finite = np.isfinite(want)
    if dst == "hsv":                                    # hue around the circle
        got, want = got.copy(), want.copy()
        both = finite[:, 0]
        got[both, 0] = hue_distance(got[both, 0], want[both, 0])
        want[both, 0] = 0.0
    np.testing.assert_allclose(got[finite], want[finite], rtol=1e-5, atol=1e-3 if dst == "hsv" else 1e-5)


def test_log_code_of_the_largest_floats(convert):
    """log2(x / 0.18) without forming x / 0.18, which overflows float32 above 6e37 (the code was inf
    there): up to FLT_MAX the code is finite and the reference's, and it stays monotonic across
    2^100, where the kernels change how they scale x."""
    x = np.array([[1e37, 6e37, 7e37], [1e38, 3.4e38, np.finfo(np.float32).max],
                  [2.0**100 * 0.999, 2.0**100, 2.0**100 * 1.001]], np.float32)
    code = convert(x, "rgb", "log")
    assert np.isfinite(code).all()
    np.testing.assert_allclose(code, reference.convert(x, "rgb", "log"), rtol=1e-6)
    assert code[2, 0] < code[2, 1] < code[2, 2]
    # and back: codes whose value reaches FLT_MAX decode finite (0.18 2^t: 2^t alone overflows at
    # t = 128), past it inf (the portable fast path had decoded a code of 400 finite)
    codes = np.array([[8.44, 8.5, 8.6], [8.65, 8.66, 400.0],                 # t = 127.0 .. 130.6, 6392
                      [8.654375, 8.6545, 8.6546]], np.float32)                 # just below FLT_MAX
    with np.errstate(over="ignore"):
        want = reference.convert(codes, "log", "rgb").astype(np.float32)
    np.testing.assert_allclose(convert(codes, "log", "rgb"), want, rtol=2e-6)


def test_denormal_inputs_give_finite_hsv(convert):
    """Channels below FLT_MIN count as 0 (a grey, as -cl-denorms-are-zero makes them): no inf or NaN
    hue from 1/chroma (the readable kernel had given NaN, +inf and -inf here)."""
    x = np.array([[1e-39, 0, 0], [1e-39, 5e-40, 0], [2e-39, 0, 1e-40], [1e-38, 2e-39, 0],
                  [1.5e-37, 1e-37, 0], [1e-37, 0, 0], [2e-38, 1e-38, 0]], np.float32)   # fast: 60/C overflowed
    hsv = convert(x, "rgb", "hsv")
    assert np.isfinite(hsv).all()
    assert ((hsv[:, 0] >= 0) & (hsv[:, 0] < 360)).all()


def test_a_chroma_below_the_kernel_s_threshold_gets_a_grey_s_hue(convert):
    """Below its chroma threshold (fast: 2^-122, readable: FLT_MIN) a pixel's H is 0, whichever
    channel is the max (both kernels had given the sector's 120 or 240 alone), S and V as they are;
    above it, the reference's hue."""
    kernel = convert.keywords["kernel"]
    below = np.array([[6.4e-37, 6.8e-37, 5.0e-37], [5.0e-37, 6.4e-37, 6.8e-37]] if kernel == "fast" else
                     [[1e-38, 1.5e-38, 1e-38], [1e-38, 1e-38, 1.5e-38]], np.float32)
    hsv = convert(below, "rgb", "hsv")
    want = reference.convert(below, "rgb", "hsv")
    np.testing.assert_array_equal(hsv[:, 0], 0.0)
    np.testing.assert_allclose(hsv[:, 1:], want[:, 1:], rtol=1e-6)
    above = np.array([[1e-30, 1.3e-30, 0.5e-30], [0.5e-30, 1e-30, 1.3e-30]], np.float32)
    assert_close(convert(above, "rgb", "hsv"), reference.convert(above, "rgb", "hsv"), "hsv")


def test_hue_wraps_in_both_kernels_as_stated(convert):
    """The readable kernel wraps any finite H exactly (fmod first; from ~1e9 degrees every channel
    had come out V, a grey: k = (n + H/60) mod 6 left [0, 6)), the fast one to about the spacing
    of float32 H for |H| < 2^22; the reference wraps in float64 (its H/60 had lost the sector
    near FLT_MAX)."""
    h = [5000.5, -4096.0, 4095.75, 1e5 + 0.25, -2.5e6, 4.1e6]
    if convert.keywords["kernel"] == "simple":
        h += [1e10, 3e9, -1e10, 2.0 ** 40 + 2.0 ** 17, 3.4e38]
    h = np.array(h, np.float32)
    hsv = np.stack([h, np.full_like(h, 1.0), np.full_like(h, 0.5)], axis=-1)
    got = convert(hsv, "hsv", "rgb")
    want = reference.convert(hsv, "hsv", "rgb")
    # d(channel)/dH is at most V S / 60 per degree; the fast kernel's H/60 rounds to float32
    slack = 1e-6 if convert.keywords["kernel"] == "simple" else 0.5 / 60 * 2 * np.spacing(np.abs(h))
    assert (np.abs(got - want) <= np.maximum(slack, 1e-6)[..., None] if np.ndim(slack) else
            np.abs(got - want) <= slack).all(), (got, want)
    wrapped = np.stack([np.fmod(h.astype(np.float64), 360.0), hsv[:, 1], hsv[:, 2]], axis=-1).astype(np.float32)
    np.testing.assert_allclose(reference.convert(wrapped, "hsv", "rgb"), want, atol=1e-12)
    assert (got.min(axis=1) <= 1e-6).all()                 # S = 1: a channel is 0, not a grey


def test_log_stops_0_01_apart_in_decimal_are_accepted(convert):
    """5 and 5.01 are 0.01 apart as the README says, though 5.01 - 5 is 0.009999999999999787 in binary."""
    code = convert(np.array([[0.18 * 2 ** 5.005, 0.0, 1.0]], np.float32), "rgb", "log", log_stops=(5.0, 5.01))
    assert code[0, 0] == pytest.approx(0.5, abs=1e-3)


@pytest.mark.parametrize("stops", [(-101, 8), (-8, 101), (1, 1.005), (4, 2), (float("nan"), 8)])
def test_log_stops_out_of_range_are_refused(stops, convert):
    """MIN and MAX within +-100 stops and at least 0.01 apart: beyond, x0 = 0.18 2^MIN or its toe
    slope left float32's normal numbers (MIN = -124: -inf for black; -135: NaN images)."""
    with pytest.raises(ColourError, match="log stops: expected -100 <= MIN < MAX <= 100"):
        convert(np.zeros((4, 3), np.float32), "rgb", "log", log_stops=stops)


@pytest.mark.parametrize("stops", [(-100, -99), (-100, 100), (99.99, 100)])
def test_log_stops_at_the_limits_stay_finite(stops, convert):
    x = np.array([[0, 1e-30, 0.18], [1e3, 1e30, -1], [0.5, 2.0, 1e-38]], np.float32)
    code = convert(x, "rgb", "log", log_stops=stops)
    assert np.isfinite(code).all()
    back = convert(code, "log", "rgb", log_stops=stops)
    assert np.isfinite(back).all()
    np.testing.assert_allclose(code, reference.convert(x, "rgb", "log", log_stops=stops), rtol=1e-4, atol=1e-5)


# ---- errors and device buffers ------------------------------------------------------------------

def test_bad_input_is_refused(convert):
    with pytest.raises(ColourError, match="needs 3 channels"):
        convert(np.zeros((4, 4, 2), np.float32), "rgb", "hsv")
    with pytest.raises(ColourError, match="holds complex64 values: expected real floats"):
        convert(np.zeros((4, 4, 3), np.complex64), "rgb", "srgb")      # had dropped the imaginary part
    with pytest.raises(ColourError, match="unknown colour space 'lab'"):
        convert(np.zeros((4, 4, 3), np.float32), "rgb", "lab")
    with pytest.raises(ColourError, match="gamma"):
        convert(np.zeros((4, 4, 3), np.float32), "rgb", "gamma", gamma=0)


def test_converter_on_preallocated_buffers(image, device):
    import pyopencl as cl
    conv = colour.Converter("rgb", "yiq", alpha=True, device=device)
    rt = conv.runtime
    n = image.shape[0] * image.shape[1]
    src = rt.buffer(image)
    dst = rt.empty(n * conv.out_channels * 4)
    assert conv.nbytes(n) == (n * 16, n * 16)
    conv(src, dst, n).wait()
    out = np.empty((n, conv.out_channels), np.float32)
    cl.enqueue_copy(rt.queue, out, dst)
    rt.queue.finish()
    assert_close(out, reference.convert(image.reshape(n, 4), "rgb", "yiq"), "yiq")


@pytest.mark.parametrize("zero_copy", [None, False], ids=["in place", "copies"])
def test_convert_into_a_given_output(image, convert, zero_copy):
    """convert(out=...): the result lands in the caller's array (returned as is), also one that is
    only float-aligned, and is the reference's; an out that is the input, or of the wrong shape or
    type, is refused before anything runs."""
    backing = np.full(image.size + 1, np.nan, np.float32)
    out = backing[1:].reshape(image.shape)
    for dst in ("hsv", "yiq"):
        assert convert(image, "rgb", dst, out=out, zero_copy=zero_copy) is out
        assert_close(out, reference.convert(image, "rgb", dst), dst)
    assert np.isnan(backing[0])
    grey = np.empty(image.shape[:-1] + (2,), np.float32)                # Y and alpha
    assert convert(image, "rgb", "y", out=grey, zero_copy=zero_copy) is grey
    assert_close(grey, reference.convert(image, "rgb", "y"), "y")
    before = image.copy()
    with pytest.raises(ValueError, match="shares memory with the input image"):
        convert(image, "rgb", "cmy", out=image)
    with pytest.raises(ValueError, match=r"shape \(\d+, \d+, 2\)"):
        convert(image, "rgb", "y", out=out)
    with pytest.raises(ValueError, match="float64"):
        convert(image, "rgb", "hsv", out=np.empty(image.shape))
    np.testing.assert_array_equal(image, before)


def test_converters_made_on_one_thread_run_on_others(image, device):
    """A Converter keeps its program, not a kernel object: converters made on one thread and run on
    several at once (frequent thread switches) each give their own exposure's result."""
    import sys
    from concurrent.futures import ThreadPoolExecutor

    import pyopencl as cl

    rt = device
    n = image.shape[0] * image.shape[1]
    exposures = (0.0, 1.0, -1.0, 2.0)
    convs = [colour.Converter("rgb", "srgb", alpha=True, device=rt, exposure=e) for e in exposures]
    src = rt.buffer(image)
    want = [reference.convert(image, "rgb", "srgb", exposure=e).reshape(n, 4) for e in exposures]

    def run(k):
        dst = rt.empty(n * 16)
        out = np.empty((n, 4), np.float32)
        wrong = 0
        for _ in range(2000):
            convs[k](src, dst, n).wait()
            cl.enqueue_copy(rt.queue, out, dst)
            rt.queue.finish()
            wrong += not np.allclose(out, want[k], atol=2e-6)
        return wrong

    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        with ThreadPoolExecutor(4) as pool:
            wrong = list(pool.map(run, range(4)))
    finally:
        sys.setswitchinterval(switch)
    assert wrong == [0, 0, 0, 0]


def _spheres_scene():
    from phongcl import load_scene
    return load_scene(ts.SCENES / "spheres.toml")


@pytest.mark.parametrize("space", ["yiq", "y"])
def test_shade_with_space(space, device):
    from phongcl import shade
    scene = _spheres_scene()
    rgba = shade(scene, size=(32, 24), device=device)
    converted = shade(scene, size=(32, 24), space=space, device=device)
    assert converted.shape == (24, 32, len(reference.CHANNELS[space]) + 1)
    assert_close(converted, reference.convert(rgba, "rgb", space), space)


@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_shade_with_space_rgb_applies_the_exposure(engine, device):
    """space="rgb" with an exposure is linear RGB times 2^exposure, as every other space takes it
    (it had been ignored there), alpha untouched."""
    from phongcl import shade
    scene = _spheres_scene()
    rgba = shade(scene, size=(32, 24), device=device, engine=engine)
    exposed = shade(scene, size=(32, 24), space="rgb", colour_options={"exposure": 1.5}, device=device, engine=engine)
    np.testing.assert_allclose(exposed[..., :3], rgba[..., :3] * 2.0 ** 1.5, rtol=1e-6)
    np.testing.assert_array_equal(exposed[..., 3], rgba[..., 3])


@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_a_new_exposure_or_log_range_is_not_a_new_program(engine, device):
    """The output space's exposure, gamma and log range are run-time constants of the shading
    kernel: as -D defines every new value had been a build (~1.2 s a call for an exposure slider)."""
    from phongcl import shade
    from phongcl.runtime import get_runtime
    rt = get_runtime(device)
    scene = _spheres_scene()
    rgba = shade(scene, size=(32, 24), device=rt, engine=engine)
    shade(scene, size=(32, 24), space="log", device=rt, engine=engine)          # the program, built once
    builds = len(rt.builds)
    for options in ({"exposure": 1.0}, {"exposure": -2.5, "log_stops": (-6, 10)}, {"log_stops": (-12, 3)}):
        got = shade(scene, size=(32, 24), space="log", colour_options=options, device=rt, engine=engine)
        assert_close(got, reference.convert(rgba, "rgb", "log", **options), "log")
    assert len(rt.builds) == builds


# ---- files through `phongcl convert` ------------------------------------------------------------

def _write(path, pixels, names):
    from phongcl.images import write_channels
    write_channels(path, pixels, names)


def _read(path):
    import OpenImageIO as oiio
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)       # the stored PNG values, not premultiplied
    inp = oiio.ImageInput.open(str(path), config)
    spec = inp.spec()
    data = inp.read_image(0, 0, 0, spec.nchannels, "float" if str(spec.format) == "float" else "uint8")
    inp.close()
    return np.asarray(data), list(spec.channelnames), spec


def test_exr_round_trip_through_cli(tmp_path, rng):
    """The linear EXR holds img premultiplied (OpenEXR's convention); the HSV EXR holds the HSV of
    the straight colour, and converting back premultiplies again."""
    from phongcl.cli import main
    img = rgba_image(rng, 6, 30)
    img[..., 3] = np.maximum(img[..., 3], 0.05)               # no 0/0: every pixel's colour is known
    straight = img.copy()
    img[..., :3] *= img[..., 3:4]
    src, hsv_file, back = tmp_path / "in.exr", tmp_path / "hsv.exr", tmp_path / "back.exr"
    _write(src, img, ["R", "G", "B", "A"])
    assert main(["convert", str(src), str(hsv_file), "--to", "hsv"]) == 0
    data, names, spec = _read(hsv_file)
    assert sorted(names) == ["A", "H", "S", "V"] and spec.getattribute("phongcl:colour_space") == "hsv"
    hsv = data[..., [names.index(c) for c in "HSVA"]]
    assert_close(hsv, reference.convert(straight, "rgb", "hsv"), "hsv")
    assert main(["convert", str(hsv_file), str(back), "--to", "rgb"]) == 0      # source found from the file
    data, names, _ = _read(back)
    assert_close(data[..., [names.index(c) for c in "RGBA"]], img, "rgb")
    for space, channels in (("yiq", "YIQ"), ("cmy", "CMY")):
        out = tmp_path / f"{space}.exr"
        assert main(["convert", str(src), str(out), "--to", space]) == 0
        assert set(_read(out)[1]) == set(channels) | {"A"}


def test_cli_convert_reports_nan_pixels_and_keeps_them(tmp_path, capsys):
    from phongcl.cli import main
    img = np.full((2, 3, 4), 0.5, np.float32)
    img[0, 1, 0] = img[1, 2, 2] = np.nan
    src, out = tmp_path / "nan.exr", tmp_path / "srgb.exr"
    _write(src, img, ["R", "G", "B", "A"])
    assert main(["convert", str(src), str(out), "--to", "srgb"]) == 0
    assert "nan.exr: 2 pixel(s) with NaN colour, kept as NaN" in capsys.readouterr().err
    data, names, _ = _read(out)
    np.testing.assert_array_equal(np.isnan(data[..., [names.index(c) for c in "RGBA"]]), np.isnan(img))


def test_cli_convert_reads_a_multi_part_files_beauty_and_refuses_deep_images(tmp_path, capsys):
    """Arnold writes parts in AOV order: of parts "N" then "rgba", convert reads the beauty (it had
    read part 0, the normals, as colour); with no beauty part it lists the parts and writes nothing.
    A deep image is refused (read flat, every channel had come out 0.5 of samples 0.5, 0.25, ...)."""
    import OpenImageIO as oiio

    from gbuffer_files import write_multipart
    from phongcl.cli import main
    grey, one = np.full((4, 8), 0.18, np.float32), np.ones((4, 8), np.float32)
    normal = {"R": 0 * one, "G": 0 * one, "B": one}
    path = write_multipart(tmp_path / "aovs.exr", [("N", normal), ("rgba", {"R": grey, "G": grey, "B": grey, "A": one})])
    assert main(["convert", str(path), str(tmp_path / "beauty.exr"), "--to", "srgb"]) == 0
    data, names, _ = _read(tmp_path / "beauty.exr")
    np.testing.assert_allclose(data[..., names.index("R")], reference.srgb_encode(0.18), rtol=1e-5)
    path = write_multipart(tmp_path / "two.exr", [("N", normal), ("P", normal)])
    assert main(["convert", str(path), str(tmp_path / "two_out.exr"), "--to", "srgb"]) == 2
    assert "a multi-part file ('N', 'P'): expected one beauty part" in capsys.readouterr().err
    spec = oiio.ImageSpec(2, 2, 4, "float")
    spec.channelnames, spec.deep = ("R", "G", "B", "A"), True
    buf = oiio.ImageBuf(spec)
    for y in range(2):
        for x in range(2):
            buf.set_deep_samples(x, y, 0, 2)
            for k in range(2):
                for c in range(4):
                    buf.set_deep_value(x, y, 0, c, k, 0.5 / (c + 1))
    assert buf.write(str(tmp_path / "deep.exr"))
    assert main(["convert", str(tmp_path / "deep.exr"), str(tmp_path / "deep_out.exr"), "--to", "rgb"]) == 2
    assert "deep.exr: a deep image (samples per pixel): expected a flat image" in capsys.readouterr().err
    assert not (tmp_path / "two_out.exr").exists() and not (tmp_path / "deep_out.exr").exists()
    tif = str(tmp_path / "pages.tif")                         # a multi-page TIFF: its first page, as before
    out = oiio.ImageOutput.create(tif)
    pages = [oiio.ImageSpec(4, 2, 3, "float"), oiio.ImageSpec(2, 2, 3, "float")]
    assert out.open(tif, tuple(pages)) and out.write_image(np.full((2, 4, 3), 0.5, np.float32))
    assert out.open(tif, pages[1], "AppendSubimage") and out.write_image(np.zeros((2, 2, 3), np.float32))
    out.close()
    assert main(["convert", tif, str(tmp_path / "page.exr"), "--to", "rgb"]) == 0
    assert _read(tmp_path / "page.exr")[0].shape[:2] == (2, 4)
    wide = oiio.ImageSpec(8, 4, 3, "float")                   # a JPEG of a 70000-wide frame: refused first
    wide.full_width, wide.full_height = 70000, 8
    out = oiio.ImageOutput.create(str(tmp_path / "wide.exr"))
    assert out.open(str(tmp_path / "wide.exr"), wide) and out.write_image(np.zeros((4, 8, 3), np.float32))
    out.close()
    assert main(["convert", str(tmp_path / "wide.exr"), str(tmp_path / "wide.jpg"), "--to", "srgb"]) == 2
    assert "wide.jpg: a JPEG holds at most 65500 pixels a side, the image is 70000x8" in capsys.readouterr().err
    for missing, what in ((tmp_path / "nope.exr", "file not found"), (tmp_path, "is a folder")):
        assert main(["convert", str(missing), str(tmp_path / "x.exr"), "--to", "rgb"]) == 2
        assert f"{missing}: {what}: expected an image file to read" in capsys.readouterr().err
    wide.full_width = 1_000_001                               # libpng's limit: refused first, in one line
    out = oiio.ImageOutput.create(str(tmp_path / "wider.exr"))
    assert out.open(str(tmp_path / "wider.exr"), wide) and out.write_image(np.zeros((4, 8, 3), np.float32))
    out.close()
    assert main(["convert", str(tmp_path / "wider.exr"), str(tmp_path / "wide.png"), "--to", "srgb"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"phongcl: error: {tmp_path / 'wide.png'}: libpng writes at most 1000000 pixels a side, the image " \
        "is 1000001x8: write TIFF or EXR" and not (tmp_path / "wide.png").exists()
    _write(tmp_path / "yc.exr", np.full((2, 3, 3), 0.5, np.float32), ["Y", "RY", "BY"])     # full-resolution Y RY BY
    assert main(["convert", str(tmp_path / "yc.exr"), str(tmp_path / "yc_out.png"), "--to", "srgb"]) == 2
    assert "yc.exr: luminance/chroma channels (" in capsys.readouterr().err    # they had been taken as R G B


@pytest.mark.parametrize("suffix, space", [(".tif", "hsv"), (".jpg", "cmy")])
def test_tiff_and_jpeg_keep_their_colour_space(tmp_path, capsys, suffix, space):
    """TIFF and JPEG hold no phongcl:colour_space attribute nor channel names: the space goes into
    their description, and `convert` without --from finds it (an HSV TIFF had been read back as rgb,
    a grey coming back blue; a CMY JPEG read as sRGB would bring grey 0.25 back as 0.52)."""
    from phongcl.cli import main
    img = np.full((6, 8, 4), 0.25, np.float32)
    img[..., 3] = 1.0
    img[:3, :, :3] = (0.6, 0.3, 0.1)
    src, hsv, back = tmp_path / "in.exr", tmp_path / f"hsv{suffix}", tmp_path / "back.exr"
    _write(src, img, ["R", "G", "B", "A"])
    assert main(["convert", str(src), str(hsv), "--to", space]) == 0
    capsys.readouterr()
    assert main(["convert", str(hsv), str(back), "--to", "rgb"]) == 0
    assert f"({space} -> rgb)" in capsys.readouterr().out
    data, names, _ = _read(back)
    rgb = data[..., [names.index(c) for c in "RGB"]]
    if suffix == ".tif":                                      # float values as they were
        np.testing.assert_allclose(rgb, img[..., :3], atol=1e-5)
    else:                                                     # JPEG: lossy 8-bit codes
        np.testing.assert_allclose(rgb[5:], 0.25, atol=0.05)


def test_hsv_into_a_jpeg_is_refused(tmp_path, capsys):
    """JPEG's chroma subsampling averages hues across the 0/360 wrap (reds of H 1.5 and 358.5 came
    back blue), so hsv into a JPEG is refused before any work, as yiq into a PNG is."""
    from phongcl.cli import main
    src, out = tmp_path / "in.exr", tmp_path / "hsv.jpg"
    _write(src, np.full((4, 4, 3), 0.5, np.float32), ["R", "G", "B"])
    assert main(["convert", str(src), str(out), "--to", "hsv"]) == 2
    assert "hsv.jpg: hsv in a JPEG" in capsys.readouterr().err and not out.exists()


def test_convert_reports_a_damaged_file_in_one_line(tmp_path, capsys):
    from phongcl.cli import main
    src = tmp_path / "in.exr"
    _write(src, np.full((64, 64, 4), 0.5, np.float32), ["R", "G", "B", "A"])
    (tmp_path / "cut.exr").write_bytes(src.read_bytes()[:300])
    assert main(["convert", str(tmp_path / "cut.exr"), str(tmp_path / "o.png"), "--to", "srgb"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cut.exr: cannot read" in err, err


def test_png_round_trip_through_cli(tmp_path, rng):
    """img is straight colour; the EXR holds it premultiplied (OpenEXR's convention), and a PNG
    holds straight alpha, so the PNG's codes are those of img itself."""
    from phongcl.cli import main
    img = rgba_image(rng, 6, 30)
    img[..., 3] = np.maximum(img[..., 3], 0.05)               # no 0/0: every pixel's colour is known
    src, png, back = tmp_path / "in.exr", tmp_path / "srgb.png", tmp_path / "back.exr"
    premultiplied = img.copy()
    premultiplied[..., :3] *= img[..., 3:]
    _write(src, premultiplied, ["R", "G", "B", "A"])
    assert main(["convert", str(src), str(png), "--to", "srgb"]) == 0
    data, names, spec = _read(png)
    assert str(spec.format) == "uint8" and data.shape == img.shape
    want = np.rint(np.clip(reference.srgb_encode(img[..., :3].astype(np.float64)), 0, 1) * 255)
    assert np.abs(data[..., :3].astype(np.int64) - want).max() <= 1
    assert np.abs(data[..., 3].astype(np.int64) - np.rint(img[..., 3] * 255)).max() <= 1
    assert main(["convert", str(png), str(back), "--to", "rgb"]) == 0          # an 8-bit file is sRGB
    out, names, _ = _read(back)
    decoded = reference.srgb_decode(data[..., :3] / 255.0)
    png_alpha = data[..., 3:] / 255.0                          # straight in the PNG, premultiplied in an EXR
    assert_close(out[..., [names.index(c) for c in "RGB"]], decoded * png_alpha, "rgb")
    # HSV in a PNG: H stored as H / 360, read back in degrees
    hsv_png, hsv_back = tmp_path / "hsv.png", tmp_path / "hsv_back.exr"
    assert main(["convert", str(src), str(hsv_png), "--to", "hsv"]) == 0
    assert main(["convert", str(hsv_png), str(hsv_back), "--to", "rgb", "--from", "hsv"]) == 0
    code = _read(hsv_png)[0][..., :3] / 255.0
    assert np.all(hue_distance(code[..., 0] * 360.0, reference.rgb_to_hsv(img[..., :3].astype(np.float64))[..., 0])
                  <= 0.5 * 360.0 / 255 + 1e-3)
    out, names, _ = _read(hsv_back)
    rgb = out[..., [names.index(c) for c in "RGB"]] / (_read(hsv_png)[0][..., 3:] / 255.0)   # straight again
    assert_close(rgb, reference.hsv_to_rgb(code * [360.0, 1.0, 1.0]), "rgb")
    assert np.abs(rgb - img[..., :3]).max() <= (0.5 * 6 + 1) / 255     # half an 8-bit step of H (x6), S and V


def test_cli_refuses_one_channel_and_yiq_png(tmp_path, capsys):
    from phongcl.cli import main
    grey = tmp_path / "grey.exr"
    _write(grey, np.full((4, 5, 1), 0.5, np.float32), ["Z"])
    out = tmp_path / "out.exr"
    assert main(["convert", str(grey), str(out), "--to", "hsv"]) == 2
    err = capsys.readouterr().err
    assert "grey.exr" in err and "1 channel" in err and "--from y" in err
    assert not out.exists()
    assert main(["convert", str(grey), str(out), "--to", "hsv", "--from", "y"]) == 0
    rgb = tmp_path / "rgb.exr"
    _write(rgb, np.full((4, 5, 3), 0.5, np.float32), ["R", "G", "B"])
    assert main(["convert", str(rgb), str(tmp_path / "yiq.png"), "--to", "yiq"]) == 2
    assert "signed" in capsys.readouterr().err and not (tmp_path / "yiq.png").exists()
    assert main(["convert", str(rgb), str(rgb), "--to", "hsv"]) == 2


def test_cli_shade_with_output_space(tmp_path):
    from phongcl import shade
    from phongcl.cli import main
    out = tmp_path / "hsv.exr"
    scene_file = ts.SCENES / "spheres.toml"
    assert main(["shade", str(scene_file), "-o", str(out), "--output-space", "hsv", "--size", "32x24"]) == 0
    data, names, spec = _read(out)
    assert sorted(names) == ["A", "H", "S", "V"] and spec.getattribute("phongcl:colour_space") == "hsv"
    want = reference.convert(shade(_spheres_scene(), size=(32, 24)), "rgb", "hsv")
    assert_close(data[..., [names.index(c) for c in "HSVA"]], want, "hsv")


@pytest.mark.parametrize("space, option, value", [("gamma", "--gamma", ["1.8"]), ("log", "--log-stops", ["-4", "4"])])
def test_cli_shade_takes_the_output_spaces_encoding(tmp_path, capsys, space, option, value):
    """shade --space gamma|log take --gamma / --log-stops (they had been fixed at 2.2 and -8..8), record
    them, and refuse them with another space."""
    from phongcl import shade
    from phongcl.cli import main
    out = tmp_path / f"{space}.exr"
    scene_file = ts.SCENES / "spheres.toml"
    assert main(["shade", str(scene_file), "-o", str(out), "--space", space, option, *value, "--size", "32x24"]) == 0
    data, names, spec = _read(out)
    options = {"gamma": float(value[0])} if space == "gamma" else {"log_stops": tuple(float(v) for v in value)}
    want = reference.convert(shade(_spheres_scene(), size=(32, 24)), "rgb", space, **options)
    assert_close(data[..., [names.index(c) for c in "RGBA"]], want, space)
    back = tmp_path / "back.exr"
    assert main(["convert", str(out), str(back), "--to", "rgb"]) == 0      # decoded with what it records
    assert main(["shade", str(scene_file), "-o", str(tmp_path / "x.exr"), "--space", "hsv", option, *value]) == 2
    assert f"{option} applies only with --space {space}" in capsys.readouterr().err


def test_shade_refuses_yiq_png_before_shading(tmp_path, capsys, monkeypatch):
    """The output's format is checked before any G-buffer is read or shaded."""
    from phongcl import cli, gbuffer

    scene = tmp_path / "s.toml"
    scene.write_text('[gbuffer]\nprocedural = "plane"\nwidth = 8\nheight = 6\n')

    def must_not_run(*args, **kwargs):
        raise AssertionError("the G-buffer was loaded before the output was checked")

    monkeypatch.setattr(gbuffer, "load_gbuffer", must_not_run)
    assert cli.main(["shade", str(scene), "-o", str(tmp_path / "x.png"), "--space", "yiq"]) == 2
    assert "signed" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def _premultiplied_exr(path):
    """Linear RGBA EXR, premultiplied as OpenEXR has it: straight colour (0.8, 0.4, 0.2) at coverage
    1, 0.5 and 0 (background, colour 0), in a data window (2, 1) of a 10x6 display window."""
    import OpenImageIO as oiio
    straight = np.array([0.8, 0.4, 0.2])
    alpha = np.array([[1.0, 0.5, 0.0]] * 2)
    pixels = np.concatenate([alpha[..., None] * straight, alpha[..., None]], axis=-1).astype(np.float32)
    spec = oiio.ImageSpec(3, 2, 4, "float")
    spec.channelnames = ("R", "G", "B", "A")
    spec.alpha_channel = 3
    spec.x, spec.y = 2, 1
    spec.full_x, spec.full_y, spec.full_width, spec.full_height = 0, 0, 10, 6
    spec.attribute("studio:shot", "B02")
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec)
    assert out.write_image(pixels)
    out.close()
    return straight, alpha


def test_convert_exr_to_png_and_tiff_unpremultiplies(tmp_path):
    """PNG and TIFF hold straight alpha: the half-covered pixel gets the surface's own colour
    (sRGB(0.8) = 0.906), as `phongcl shade -o x.png` writes it, not sRGB(0.4) = 0.665. They hold
    the display window (10x6), the data window's pixels at (2, 1) and alpha 0 around them."""
    from phongcl.cli import main
    straight, alpha = _premultiplied_exr(tmp_path / "in.exr")
    iec = lambda x: np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)  # noqa: E731
    assert main(["convert", str(tmp_path / "in.exr"), str(tmp_path / "o.png"), "--to", "srgb"]) == 0
    data, names, _ = _read(tmp_path / "o.png")
    want = np.rint(iec(straight) * 255)
    assert np.abs(data[1, 3, :3].astype(np.int64) - want).max() <= 1          # the half-covered pixel
    assert np.abs(data[1, 2, :3].astype(np.int64) - want).max() <= 1
    assert list(data[1, 2:5, 3]) == [255, 128, 0] and list(data[1, 4, :3]) == [0, 0, 0]
    assert data.shape[:2] == (6, 10) and data[..., 3].sum() == 2 * (255 + 128)
    assert main(["convert", str(tmp_path / "in.exr"), str(tmp_path / "o.tif"), "--to", "rgb"]) == 0
    data, _, spec = _read(tmp_path / "o.tif")
    np.testing.assert_allclose(data[1, 3, :3], straight, rtol=1e-6)
    assert spec.get_int_attribute("tiff:UnassociatedAlpha") == 1              # and says so
    # JPEG has no alpha: the premultiplied colour is the image over black
    assert main(["convert", str(tmp_path / "in.exr"), str(tmp_path / "o.jpg"), "--to", "srgb"]) == 0
    data, _, _ = _read(tmp_path / "o.jpg")
    over_black, straight_code = np.rint(iec(0.5 * straight) * 255), np.rint(iec(straight) * 255)
    luma = np.array([0.299, 0.587, 0.114])                      # JPEG keeps luma; its chroma is averaged
    got = data[1, 3, :3].astype(np.float64) @ luma              # (with the black frame beside it, too)
    assert abs(got - over_black @ luma) < 3 < abs(got - straight_code @ luma)


def test_convert_alpha_rule_between_exrs(tmp_path):
    """A linear rgb EXR is premultiplied, other spaces straight: to HSV the half-covered pixel is the
    surface's own HSV (closed form of (0.8, 0.4, 0.2): H 20, S 0.75, V 0.8), and back to an rgb EXR
    the premultiplied input again."""
    from phongcl.cli import main
    _premultiplied_exr(tmp_path / "in.exr")
    assert main(["convert", str(tmp_path / "in.exr"), str(tmp_path / "hsv.exr"), "--to", "hsv"]) == 0
    data, names, _ = _read(tmp_path / "hsv.exr")
    np.testing.assert_allclose(data[0, 1, [names.index(c) for c in "HSV"]], [20.0, 0.75, 0.8], rtol=1e-5)
    assert main(["convert", str(tmp_path / "hsv.exr"), str(tmp_path / "back.exr"), "--to", "rgb"]) == 0
    back, _, _ = _read(tmp_path / "back.exr")
    original, _, _ = _read(tmp_path / "in.exr")
    np.testing.assert_allclose(back, original, atol=1e-6)


@pytest.mark.parametrize("all_uint", [False, True], ids=["uint-alpha", "all-uint"])
def test_convert_reads_an_exr_s_integer_channels_as_their_integers(tmp_path, all_uint):
    """An EXR's UINT channel holds integers, as the G-buffer reader takes them: OpenImageIO's float
    conversion had divided them by 2^32 - 1 (alpha 1 became 2.3e-10: every pixel of a PNG black and
    transparent, V 2.1e9 through HSV), and an all-UINT file had been guessed to hold sRGB codes."""
    import OpenImageIO as oiio
    from gbuffer_files import write_exr

    from phongcl.cli import main
    h, w = 3, 4
    value = 2.0 if all_uint else 0.5
    path = str(tmp_path / "in.exr")
    if all_uint:                                # one UINT format: the integers as they are
        spec = oiio.ImageSpec(w, h, 4, "uint")
        spec.channelnames = ("R", "G", "B", "A")
        out = oiio.ImageOutput.create(path)
        assert out.open(path, spec) and out.write_image(np.tile(np.array([2, 2, 2, 1], np.uint32), (h, w, 1)))
        out.close()
    else:                                       # OpenImageIO writes a float x into a UINT channel as x (2^32 - 1)
        write_exr(path, {"R": np.full((h, w), value), "G": np.full((h, w), value), "B": np.full((h, w), value),
                         "A": np.full((h, w), 1.0 / (2.0 ** 32 - 1))}, types={"A": "uint"})
    inp = oiio.ImageInput.open(path)
    stored = [str(f) for f in inp.spec().channelformats] or [str(inp.spec().format)] * 4
    assert stored[inp.spec().channelnames.index("A")] == "uint"
    assert inp.read_image(0, 0, 0, 4, "uint").min() == 1                # the file holds the integer 1 (and 2)
    inp.close()
    assert main(["convert", str(tmp_path / "in.exr"), str(tmp_path / "hsv.exr"), "--to", "hsv"]) == 0
    data, names, _ = _read(tmp_path / "hsv.exr")
    np.testing.assert_allclose(data[..., [names.index(c) for c in "HSVA"]], [[[0.0, 0.0, value, 1.0]] * w] * h)


def test_an_associated_alpha_tiff_converts_as_its_png(tmp_path):
    """OpenImageIO writes TIFFs with associated alpha (ExtraSamples = 1) by default: the stored colour
    is premultiplied. Converted, it must give what the same image as a (straight) PNG gives; it had
    been taken as straight, multiplied by alpha twice (half as bright at alpha 0.5)."""
    import OpenImageIO as oiio

    from phongcl.cli import main
    premultiplied = np.zeros((4, 6, 4), np.float32)
    premultiplied[..., :3] = (0.4, 0.2, 0.1)
    premultiplied[..., 3] = 0.5
    premultiplied[0, 0] = 0.0                               # uncovered: no colour either way
    for name in ("img.png", "img.tif"):
        spec = oiio.ImageSpec(6, 4, 4, "uint16")
        spec.alpha_channel = 3
        out = oiio.ImageOutput.create(str(tmp_path / name))
        assert out.open(str(tmp_path / name), spec) and out.write_image(premultiplied)
        out.close()
        assert main(["convert", str(tmp_path / name), str(tmp_path / f"{name}.exr"), "--to", "rgb"]) == 0
    from_png, _, _ = _read(tmp_path / "img.png.exr")
    from_tif, _, _ = _read(tmp_path / "img.tif.exr")
    np.testing.assert_allclose(from_tif, from_png, atol=2e-4)
    np.testing.assert_allclose(from_png[1, 1], [*(0.5 * reference.srgb_decode(np.array([0.8, 0.4, 0.2]))), 0.5],
                               atol=2e-4)


def test_integer_tiffs_hold_codes_at_any_depth(tmp_path):
    """A 32-bit integer TIFF holds display codes as a 16-bit one does (only an EXR's integers are
    values): both are guessed srgb (the uint32 one had been read as linear rgb)."""
    import OpenImageIO as oiio

    from phongcl.cli import main
    for depth in ("uint16", "uint"):                 # "uint": 32 bits
        path = str(tmp_path / f"{depth}.tif")
        out = oiio.ImageOutput.create(path)
        assert out.open(path, oiio.ImageSpec(4, 2, 3, depth)) and out.write_image(np.full((2, 4, 3), 0.5, np.float32))
        out.close()
        assert main(["convert", path, str(tmp_path / f"{depth}.exr"), "--to", "rgb"]) == 0
        data, _, _ = _read(tmp_path / f"{depth}.exr")
        np.testing.assert_allclose(data, reference.srgb_decode(0.5), atol=1e-4)          # not 0.5


@pytest.mark.parametrize("space, pixel", [("rgb", (0.4, 0.2, 0.1, 0.5)), ("hsv", (120.0, 0.5, 0.8, 0.5)),
                                          ("srgb", (0.4, 0.2, 0.1, 0.25))])
def test_write_and_read_space_image_round_trip_a_tiff_with_alpha(tmp_path, space, pixel):
    """The library's writer and reader agree on a TIFF's alpha: straight, as every file but a linear EXR
    (written with OpenImageIO's default, associated alpha, it had read back divided by alpha: rgb
    doubled, an HSV's hue 240)."""
    image = np.array([[pixel] * 3] * 2, np.float32)
    colour.write_space_image(tmp_path / "x.tif", image, space)
    back, got_space = colour.read_space_image(tmp_path / "x.tif")
    assert got_space == space
    np.testing.assert_allclose(back, image, rtol=1e-6)


def test_convert_takes_the_background_a_phongcl_exr_was_composited_over(tmp_path):
    """A non-black [shading].background is in the beauty (alpha C + (1 - alpha) bg, phongcl.compositing);
    converting to a straight-alpha file recovers C, not C + bg (1 - alpha) / alpha."""
    import json

    import OpenImageIO as oiio

    from phongcl.cli import main
    straight, bg = np.array([0.8, 0.4, 0.2]), np.array([0.2, 0.1, 0.05])
    alpha = np.array([[1.0, 0.5, 0.0]])
    beauty = alpha[..., None] * straight + (1 - alpha[..., None]) * bg
    spec = oiio.ImageSpec(3, 1, 4, "float")
    spec.channelnames = ("R", "G", "B", "A")
    spec.alpha_channel = 3
    spec.attribute("phongcl:settings", json.dumps({"shading": {"background": list(bg)}}))
    out = oiio.ImageOutput.create(str(tmp_path / "in.exr"))
    assert out.open(str(tmp_path / "in.exr"), spec)
    assert out.write_image(np.concatenate([beauty, alpha[..., None]], axis=-1).astype(np.float32))
    out.close()
    assert main(["convert", str(tmp_path / "in.exr"), str(tmp_path / "o.tif"), "--to", "rgb"]) == 0
    data, _, _ = _read(tmp_path / "o.tif")
    np.testing.assert_allclose(data[0, 1, :3], straight, rtol=1e-5)    # the half-covered pixel
    np.testing.assert_allclose(data[0, 2, :3], bg, rtol=1e-6)          # background: as it was


def test_convert_exr_to_exr_keeps_the_windows(tmp_path):
    from phongcl.cli import main
    _premultiplied_exr(tmp_path / "in.exr")
    assert main(["convert", str(tmp_path / "in.exr"), str(tmp_path / "o.exr"), "--to", "hsv"]) == 0
    _, names, spec = _read(tmp_path / "o.exr")
    assert (spec.x, spec.y, spec.width, spec.height) == (2, 1, 3, 2)
    assert (spec.full_x, spec.full_y, spec.full_width, spec.full_height) == (0, 0, 10, 6)
    assert spec.getattribute("studio:shot") == "B02" and spec.getattribute("phongcl:colour_space") == "hsv"


def test_grey_display_files_hold_srgb_codes(tmp_path):
    """A one-channel PNG is a grey display image: `--from y` decodes its codes with sRGB, as an RGB
    PNG's are (they had been read as linear Y, brightening a round trip), and `--to y` writes
    sRGB-encoded Y (it had written linear Y codes, shown too dark)."""
    from phongcl.cli import main
    codes = np.arange(0, 256, 17, dtype=np.uint8).reshape(1, -1, 1)
    grey = tmp_path / "grey.png"
    _write(grey, codes.astype(np.float32) / 255.0, ["Y"])
    back = tmp_path / "back.exr"
    assert main(["convert", str(grey), str(back), "--from", "y", "--to", "rgb"]) == 0
    data, names, _ = _read(back)
    linear = reference.srgb_decode(codes[0, :, 0] / 255.0)
    for channel in "RGB":
        np.testing.assert_allclose(data[0, :, names.index(channel)], linear, atol=1e-6)
    again = tmp_path / "again.png"
    assert main(["convert", str(back), str(again), "--to", "y"]) == 0
    stored, _, _ = _read(again)
    np.testing.assert_array_equal(stored[0, :, 0], codes[0, :, 0])     # the same codes: an identity


def test_encoding_options_for_spaces_that_do_not_use_them_are_refused(tmp_path, capsys):
    from phongcl.cli import main
    src, out = tmp_path / "in.exr", tmp_path / "out.exr"
    _write(src, np.full((2, 2, 3), 0.5, np.float32), ["R", "G", "B"])
    assert main(["convert", str(src), str(out), "--to", "hsv", "--gamma", "1.8"]) == 2
    assert "gamma (--gamma) applies to the gamma space, not to rgb -> hsv" in capsys.readouterr().err
    assert not out.exists()
    assert main(["convert", str(src), str(out), "--to", "srgb", "--log-stops", "-2", "2"]) == 2
    assert "log_stops (--log-stops) applies to the log space" in capsys.readouterr().err and not out.exists()


def test_option_errors_name_the_option(tmp_path, capsys):
    """--gamma, --log-stops and --bits out of range name the option (they had said "gamma: ...",
    "log stops: ...", "16-bit output: ..."), for convert and shade alike; an existing folder as the
    output is refused before any work (it had been an unknown format without an extension, and
    "Is a directory" only after converting, shading or ray-casting)."""
    from phongcl.cli import main
    src = tmp_path / "in.exr"
    _write(src, np.full((2, 2, 3), 0.5, np.float32), ["R", "G", "B"])
    scene = ts.SCENES / "fog.toml"
    for argv in (["convert", str(src), str(tmp_path / "o.exr"), "--to", "gamma", "--gamma", "1000"],
                 ["shade", str(scene), "--size", "8x8", "--space", "gamma", "--gamma", "0.001", "-o", str(tmp_path / "o.exr")]):
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        assert exit_.value.code == 2 and "argument --gamma: expected a number from 0.01 to 100" in capsys.readouterr().err
    for argv in (["convert", str(src), str(tmp_path / "o.exr"), "--to", "log", "--log-stops", "0", "0.001"],
                 ["shade", str(scene), "--size", "8x8", "--space", "log", "--log-stops", "0", "0.001", "-o",
                  str(tmp_path / "o.exr")]):
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        assert exit_.value.code == 2 and "argument --log-stops: expected -100 <= MIN < MAX <= 100" in capsys.readouterr().err
    assert main(["convert", str(src), str(tmp_path / "o.jpg"), "--to", "srgb", "--bits", "16"]) == 2
    assert "o.jpg: --bits 16: expected 8, or 16 for .png" in capsys.readouterr().err
    folder = tmp_path / "folder.exr"
    (tmp_path / "plain").mkdir()
    folder.mkdir()
    for argv in (["convert", str(src), str(folder), "--to", "hsv"], ["convert", str(src), str(tmp_path / "plain"), "--to", "hsv"],
                 ["shade", str(scene), "--size", "8x8", "--space", "hsv", "-o", str(folder)],
                 ["shade", str(scene), "--size", "8x8", "-o", str(tmp_path / "plain")],
                 ["gbuffer", "spheres", "--size", "8x8", "-o", str(folder)]):
        assert main(argv) == 2
        assert "cannot write: is a folder (expected a file name in it)" in capsys.readouterr().err, argv
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.exr", "in.exr", "plain"]


def test_straight_colour_at_alpha_zero_premultiplies_to_nothing(tmp_path):
    """A straight-alpha PNG's transparent pixels (white at alpha 0, as editors leave them) hold no
    light: into a premultiplied EXR they become 0 (keeping them had made them additive light)."""
    from phongcl.cli import main
    src, out = tmp_path / "t.png", tmp_path / "t.exr"
    _write(src, np.float32([[[1, 1, 1, 0], [1, 0, 0, 1]]]), ["R", "G", "B", "A"])
    assert main(["convert", str(src), str(out), "--to", "rgb"]) == 0
    data, names, _ = _read(out)
    np.testing.assert_allclose(data[0][:, [names.index(c) for c in "RGBA"]], [[0, 0, 0, 0], [1, 0, 0, 1]],
                               atol=1e-6)


def _composited_exr(path, background, colour, alpha, extra=None):
    """A phongcl-style rgb EXR: straight `colour` at coverage `alpha` composited over `background`,
    which its phongcl:settings name."""
    import json

    from phongcl.images import write_channels
    a = np.float32(alpha).reshape(1, -1, 1)
    img = np.concatenate([np.float32(colour) * a + (1 - a) * np.float32(background), a], axis=-1)
    write_channels(path, img, ["R", "G", "B", "A"],
                   attributes={"phongcl:settings": json.dumps({"shading": {"background": list(background)}}),
                               **(extra or {})})
    return img


def test_rgb_exr_to_rgb_exr_keeps_the_composite_and_exposes_it_whole(tmp_path):
    """Over a non-black background: without an exposure the EXR comes back as it was, settings kept;
    --exposure 1 doubles the whole composite, as a JPEG of it shows it, and the kept settings name the
    doubled background (the old background had been kept beside the doubled pixels); other phongcl:
    attributes are dropped. Converted on, the exposed EXR gives the same straight colour as exposing
    its straight colour would."""
    from phongcl.cli import main
    from phongcl.compositing import file_background
    background, colour, alpha = (0.2, 0.1, 0.05), (0.8, 0.4, 0.2), (1.0, 0.5, 0.0)
    src = tmp_path / "bg.exr"
    img = _composited_exr(src, background, colour, alpha, {"phongcl:gamma": "1.8"})
    same, exposed = tmp_path / "same.exr", tmp_path / "exposed.exr"
    assert main(["convert", str(src), str(same), "--to", "rgb"]) == 0
    data, names, spec = _read(same)
    np.testing.assert_allclose(data[..., [names.index(c) for c in "RGBA"]], img, rtol=1e-6)
    assert spec.getattribute("phongcl:settings") and spec.getattribute("phongcl:gamma") is None
    assert main(["convert", str(src), str(exposed), "--to", "rgb", "--exposure", "1"]) == 0
    data, names, spec = _read(exposed)
    np.testing.assert_allclose(data[..., [names.index(c) for c in "RGB"]], 2 * img[..., :3], rtol=1e-5)
    np.testing.assert_allclose(file_background(spec), 2 * np.float32(background), rtol=1e-6)
    straight = tmp_path / "straight.tif"
    assert main(["convert", str(exposed), str(straight), "--to", "rgb"]) == 0
    data, names, _ = _read(straight)
    np.testing.assert_allclose(data[0, :2][:, [names.index(c) for c in "RGB"]], 2 * np.float32([colour] * 2),
                               rtol=1e-5)


def test_a_composited_exr_through_another_space_loses_its_background(tmp_path):
    """rgb EXR over a background -> hsv -> rgb EXR: straight colour, premultiplied over black, and
    no phongcl:settings to name a background that the pixels no longer hold."""
    from phongcl.cli import main
    background, colour, alpha = (0.2, 0.1, 0.05), (0.8, 0.4, 0.2), (1.0, 0.5, 0.25)
    src, hsv, back = tmp_path / "bg.exr", tmp_path / "hsv.exr", tmp_path / "back.exr"
    _composited_exr(src, background, colour, alpha)
    assert main(["convert", str(src), str(hsv), "--to", "hsv"]) == 0
    assert main(["convert", str(hsv), str(back), "--to", "rgb"]) == 0
    data, names, spec = _read(back)
    np.testing.assert_allclose(data[0][:, [names.index(c) for c in "RGB"]],
                               np.float32(colour) * np.float32(alpha)[:, None], rtol=1e-5)
    assert spec.getattribute("phongcl:settings") is None


@pytest.mark.parametrize("suffix", [".exr", ".png", ".tif", ".jpg"])
@pytest.mark.parametrize("space, option, value", [("gamma", "--gamma", ["1.61"]), ("log", "--log-stops", ["-4", "4"])])
def test_every_format_records_the_encoding_it_was_written_with(tmp_path, suffix, space, option, value):
    """A file written with --gamma 1.61 (or --log-stops -4 4) records it, and converting it back with
    no option uses it (the default had been used: 1.61 came back as 1.79, through log as 14.4). PNG
    keeps only text attributes, TIFF and JPEG only their description: the values go in as text."""
    from phongcl.cli import main
    img = np.linspace(0.05, 0.9, 48, dtype=np.float32).reshape(4, 4, 3)
    src, coded, back = tmp_path / "in.exr", tmp_path / f"coded{suffix}", tmp_path / "back.exr"
    _write(src, img, ["R", "G", "B"])
    assert main(["convert", str(src), str(coded), "--to", space, option, *value]) == 0
    assert main(["convert", str(coded), str(back), "--to", "rgb"]) == 0
    data, names, _ = _read(back)
    got = data[..., [names.index(c) for c in "RGB"]]
    if suffix == ".exr":
        np.testing.assert_allclose(got, img, rtol=1e-5)
    else:                                                    # 8-bit codes
        assert abs(np.median(got / img) - 1) < (0.05 if suffix == ".jpg" else 0.01)


def test_an_earlier_phongcl_grey_png_keeps_its_linear_codes(tmp_path):
    """A grey PNG that phongcl wrote before grey files held sRGB codes (phongcl:colour_space y, no
    phongcl:grey_transfer) is read as the linear Y it holds; any other grey file as sRGB codes."""
    from phongcl.cli import main
    from phongcl.images import write_channels
    codes = np.float32([[[0.2], [0.6]]])
    old = tmp_path / "old.png"
    write_channels(old, codes, ["Y"], attributes={"phongcl:colour_space": "y"}, pixel_type="uint8")
    back = tmp_path / "back.exr"
    assert main(["convert", str(old), str(back), "--to", "rgb"]) == 0
    data, names, _ = _read(back)
    np.testing.assert_allclose(data[0, :, names.index("R")], np.round(codes[0, :, 0] * 255) / 255, atol=1e-6)


def test_positional_channels_take_alpha_by_its_name(tmp_path):
    """--from cmy on an EXR whose channels are A H S V (OpenEXR sorts them): C M Y are the other three
    in order and A stays alpha (A had been read as C, and V as alpha)."""
    from phongcl.cli import main
    img = np.float32([[[0.25, 0.5, 0.75, 0.4]]])                 # H S V A as written
    src, out = tmp_path / "hsv.exr", tmp_path / "out.exr"
    _write(src, img[..., [3, 0, 1, 2]], ["A", "H", "S", "V"])
    assert main(["convert", str(src), str(out), "--from", "cmy", "--to", "cmy"]) == 0
    data, names, _ = _read(out)
    np.testing.assert_allclose(data[0, 0, [names.index(c) for c in "CMYA"]], img[0, 0], rtol=1e-6)


def test_integer_images_are_refused(device):
    """uint8 codes had been converted as values up to 255 (255 as srgb decoded to ~5e5)."""
    with pytest.raises(ColourError, match="holds uint8 values: expected floats"):
        colour.convert(np.full((2, 2, 3), 255, np.uint8), "srgb", "rgb", device=device)


def test_another_programs_description_is_not_read_as_ours(tmp_path):
    """Free text that merely contains phongcl words (not a phongcl description, which starts with
    phongcl:colour_space=) is not read: an 8-bit grey TIFF from another tool is sRGB codes."""
    from phongcl.colour import read_space_image
    from phongcl.images import write_channels
    path = tmp_path / "scan.tif"
    write_channels(path, np.float32([[[128 / 255]]]), ["Y"], pixel_type="uint8",
                   attributes={"ImageDescription": "scanned phongcl:colour_space=y by foo"})
    pixels, space = read_space_image(path, "y")
    np.testing.assert_allclose(pixels[0, 0, 0], reference.srgb_decode(128 / 255), rtol=1e-5)
