"""The NumPy reference of the colour conversions: float64, written like the equations.

This module is also the one source of truth for every constant of the colour spaces (the YIQ
matrix and its inverse, the luma weights, the sRGB and log-encoding constants): phongcl.colour
turns these very numbers into the kernel's build-time constants.

Every conversion goes through linear RGB:  out = encode_dst(2**exposure * decode_src(image)).
Spaces (channels):
    rgb    linear RGB (R G B)
    cmy    C M Y = 1 - R G B
    hsv    H in degrees [0, 360), S, V = max(R, G, B)  (hexcone model, also called HSB)
    yiq    NTSC YIQ with exactly YIQ_FROM_RGB; back with its float64 numerical inverse
    y      grey: Y = Rec. 601 luma (the Y of YIQ); decodes to R = G = B = Y
    y709   grey: Y = Rec. 709 luma; decodes to R = G = B = Y
    srgb   sRGB transfer function (IEC 61966-2-1), extended: odd below 0, power law above 1
    gamma  code = x^(1/gamma), odd below 0
    log    stops above/below mid grey 0.18, LOG_STOPS = (-8, +8) mapped to [0, 1], linear toe below
NaN propagates: a NaN channel stays NaN through the per-channel encodings (srgb, gamma, log, either
way) and, by their arithmetic, through CMY, YIQ and luma (into every output it enters); through HSV,
either way, it makes the whole pixel NaN (each output depends on every input). The kernels follow
this rule. Infinities follow IEEE arithmetic of these equations (inf - inf is NaN), except that
through HSV, either way, an infinite channel makes the pixel NaN as a NaN does; the kernels follow it.
"""
from __future__ import annotations

import math

import numpy as np

# --- constants (the kernels are built from these) --------------------------------------------

#: NTSC YIQ from linear RGB, exactly as specified (rows Y, I, Q).
YIQ_FROM_RGB = np.array([[0.299, 0.587, 0.114],
                         [0.596, -0.275, -0.321],
                         [0.212, -0.523, 0.311]], dtype=np.float64)
#: Its exact numerical inverse (float64), not a rounded published matrix.
RGB_FROM_YIQ = np.linalg.inv(YIQ_FROM_RGB)

LUMA_601 = YIQ_FROM_RGB[0].copy()                      # Y of YIQ: Rec. 601 weights
LUMA_709 = np.array([0.2126, 0.7152, 0.0722], dtype=np.float64)

# sRGB (IEC 61966-2-1): linear segment below the break, offset power law above it.
SRGB_LINEAR_BREAK = 0.0031308        # in linear light
SRGB_ENCODED_BREAK = 0.04045         # in code values
SRGB_SLOPE = 12.92
SRGB_OFFSET = 0.055
SRGB_EXPONENT = 2.4

DEFAULT_GAMMA = 2.2

LOG_MID_GREY = 0.18                  # linear value at 0 stops
DEFAULT_LOG_STOPS = (-8.0, 8.0)      # stops mapped to code 0 and 1

#: channel names of each space (alpha, when present, follows as "A")
CHANNELS = {
    "rgb": ("R", "G", "B"), "cmy": ("C", "M", "Y"), "hsv": ("H", "S", "V"), "yiq": ("Y", "I", "Q"),
    "y": ("Y",), "y709": ("Y",), "srgb": ("R", "G", "B"), "gamma": ("R", "G", "B"), "log": ("R", "G", "B"),
}
SPACES = tuple(CHANNELS)


class ColourError(ValueError):
    """A colour conversion cannot be done as asked (unknown space, wrong channel count, bad option)."""


def check_space(name: str) -> str:
    key = str(name).lower()
    if key not in CHANNELS:
        raise ColourError(f"unknown colour space {name!r}: expected one of {', '.join(SPACES)}")
    return key


#: the log encoding's range of stops around mid grey: MIN and MAX within +-LOG_STOPS_LIMIT and at
#: least LOG_MIN_SPAN apart, so that x0 = 0.18 2^MIN, its toe slope and 0.18 2^MAX stay normal
#: float32 numbers (at MIN = -124 the kernels' x0 is a denormal, flushed to 0; below -135 the
#: images were NaN)
LOG_STOPS_LIMIT = 100.0
LOG_MIN_SPAN = 0.01


#: gamma's range: beyond, 1/gamma or x^(1/gamma) leave float32 for ordinary values (--gamma 1e-50 had
#: turned every pixel into inf or NaN)
GAMMA_LIMITS = (0.01, 100.0)


def check_options(gamma: float, log_stops) -> tuple[float, float, float]:
    low, high = (float(v) for v in log_stops)
    if not (GAMMA_LIMITS[0] <= gamma <= GAMMA_LIMITS[1]):
        raise ColourError(f"gamma: expected {GAMMA_LIMITS[0]:g} to {GAMMA_LIMITS[1]:g}, got {gamma:g}")
    # the span with a margin of 1e-12: decimal stops 0.01 apart differ by a little less in binary
    # (5.01 - 5 = 0.009999999999999787), and the README's "at least 0.01 apart" means those too
    if not (-LOG_STOPS_LIMIT <= low and high <= LOG_STOPS_LIMIT and high - low >= LOG_MIN_SPAN - 1e-12):
        raise ColourError(f"log stops: expected {-LOG_STOPS_LIMIT:g} <= MIN < MAX <= {LOG_STOPS_LIMIT:g}, "
                          f"at least {LOG_MIN_SPAN:g} apart, got {low:g}, {high:g}")
    return float(gamma), low, high


def split_alpha(image: np.ndarray, space: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(colour channels, alpha or None) of an (..., C) image: C = channels of the space, +1 with alpha."""
    n = len(CHANNELS[space])
    c = image.shape[-1] if image.ndim else 0
    if c == n:
        return image, None
    if c == n + 1:
        return image[..., :n], image[..., n:]
    want = " ".join(CHANNELS[space])
    got = f"{c} channel(s)" if image.ndim else "a scalar"
    hint = " (a grey image: convert it with src='y')" if n == 3 and c in (1, 2) else ""
    raise ColourError(f"{space} image needs {n} channels ({want}) or {n + 1} with alpha, got {got}{hint}")


# --- the equations ------------------------------------------------------------------------------

def rgb_to_hsv(rgb):
    """Hexcone HSV. V = max, C = max - min, S = C/V (0 where V <= 0), H from the sector of the max.

    Greys (C = 0) get H = 0, S = 0. Above 1 (HDR) V exceeds 1 and H, S keep their meaning. A channel
    below 0 (with V > 0) gives S > 1, which hsv_to_rgb inverts exactly; where V <= 0, S = 0 and the
    pixel comes back as the grey (V, V, V). A NaN or infinite channel makes the pixel NaN (an
    infinite max has S = inf/inf), as hsv_to_rgb does.
    """
    nan = ~np.isfinite(rgb).all(axis=-1)
    rgb = np.where(nan[..., None], 0.0, rgb)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    v = np.max(rgb, axis=-1)
    c = v - np.min(rgb, axis=-1)
    safe_c = np.where(c > 0, c, 1.0)
    h = np.select([c <= 0, v == r, v == g],
                  [0.0, ((g - b) / safe_c) % 6.0, (b - r) / safe_c + 2.0],
                  (r - g) / safe_c + 4.0)
    hue = 60.0 * h
    hue = np.where(hue >= 360.0, hue - 360.0, hue)
    s = np.where(v > 0, c / np.where(v > 0, v, 1.0), 0.0)
    return np.where(nan[..., None], np.nan, np.stack([hue, s, v], axis=-1))


def hsv_to_rgb(hsv):
    """The classic sector table: i = floor(H/60) mod 6, f = H/60 - floor(H/60), p = V(1-S),
    q = V(1-fS), t = V(1-(1-f)S); (R, G, B) = (V,t,p) (q,V,p) (p,V,t) (p,q,V) (t,p,V) (V,p,q). H wraps
    (H mod 360 first, exact in float64 for any float32 H: H/60 of a huge H had lost its sector);
    a NaN or infinite channel makes the pixel NaN (an infinite H is no angle; an infinite S or V
    meets 0 in these products)."""
    nan = ~np.isfinite(hsv).all(axis=-1)
    hsv = np.where(nan[..., None], 0.0, hsv)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    h6 = np.mod(np.asarray(h, np.float64), 360.0) / 60.0
    sector = np.floor(h6)
    f = h6 - sector
    i = np.mod(sector, 6).astype(int)
    p = v * (1 - s)
    q = v * (1 - f * s)
    t = v * (1 - (1 - f) * s)
    table = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)]
    rgb = np.stack([np.choose(i, [row[k] for row in table]) for k in range(3)], axis=-1)
    return np.where(nan[..., None], np.nan, rgb)


def srgb_encode(x):
    """Extended sRGB: 12.92 x below 0.0031308, 1.055 x^(1/2.4) - 0.055 above (also above 1), odd below 0."""
    a = np.abs(x)
    code = np.where(a <= SRGB_LINEAR_BREAK, SRGB_SLOPE * a,
                    (1 + SRGB_OFFSET) * np.power(a, 1.0 / SRGB_EXPONENT) - SRGB_OFFSET)
    return np.copysign(code, x)


def srgb_decode(code):
    a = np.abs(code)
    x = np.where(a <= SRGB_ENCODED_BREAK, a / SRGB_SLOPE,
                 np.power((a + SRGB_OFFSET) / (1 + SRGB_OFFSET), SRGB_EXPONENT))
    return np.copysign(x, code)


def gamma_encode(x, gamma):
    return np.copysign(np.power(np.abs(x), 1.0 / gamma), x)


def gamma_decode(code, gamma):
    return np.copysign(np.power(np.abs(code), gamma), code)


def log_toe(log_stops):
    """(x0, slope): the linear value at the low end of the range and the code's slope there.
    Below x0 the encoding continues as the tangent line, so it is finite, monotonic and invertible
    for every real value, black (code -1/(span ln 2), about -0.09 for 16 stops) and negatives included."""
    low, high = log_stops
    x0 = LOG_MID_GREY * 2.0 ** low
    return x0, 1.0 / (x0 * math.log(2.0) * (high - low))


def log_encode(x, log_stops):
    """code = (log2(x / 0.18) - low) / (high - low) for x >= x0 = 0.18 * 2^low; the tangent line below."""
    low, high = log_stops
    x0, slope = log_toe(log_stops)
    stops = np.log2(np.maximum(x, x0)) - math.log2(LOG_MID_GREY)   # not log2(x / 0.18): that overflows
    return np.where(x >= x0, (stops - low) / (high - low), slope * np.minimum(x - x0, 0.0))


def log_decode(code, log_stops):
    low, high = log_stops
    x0, slope = log_toe(log_stops)
    return np.where(code >= 0, LOG_MID_GREY * np.power(2.0, low + np.maximum(code, 0) * (high - low)),
                    x0 + code / slope)


def decode(colour, space, gamma=DEFAULT_GAMMA, log_stops=DEFAULT_LOG_STOPS):
    """Colour channels of `space` -> linear RGB, shape (..., 3)."""
    if space == "rgb":
        return colour
    if space == "cmy":
        return 1.0 - colour
    if space == "hsv":
        return hsv_to_rgb(colour)
    if space == "yiq":
        return colour @ RGB_FROM_YIQ.T
    if space in ("y", "y709"):
        return np.repeat(colour, 3, axis=-1)
    if space == "srgb":
        return srgb_decode(colour)
    if space == "gamma":
        return gamma_decode(colour, gamma)
    if space == "log":
        return log_decode(colour, log_stops)
    raise ColourError(f"unknown colour space {space!r}")


def encode(rgb, space, gamma=DEFAULT_GAMMA, log_stops=DEFAULT_LOG_STOPS):
    """Linear RGB (..., 3) -> colour channels of `space`."""
    if space == "rgb":
        return rgb
    if space == "cmy":
        return 1.0 - rgb
    if space == "hsv":
        return rgb_to_hsv(rgb)
    if space == "yiq":
        return rgb @ YIQ_FROM_RGB.T
    if space == "y":
        return rgb @ LUMA_601[:, None]
    if space == "y709":
        return rgb @ LUMA_709[:, None]
    if space == "srgb":
        return srgb_encode(rgb)
    if space == "gamma":
        return gamma_encode(rgb, gamma)
    if space == "log":
        return log_encode(rgb, log_stops)
    raise ColourError(f"unknown colour space {space!r}")


def convert(image, src: str, dst: str, *, device=None, exposure: float = 0.0, gamma: float = DEFAULT_GAMMA,
            log_stops=DEFAULT_LOG_STOPS) -> np.ndarray:
    """Convert an (..., C) image from space `src` to `dst` in float64; alpha (a last extra channel)
    passes through untouched. `exposure` (stops) scales linear RGB by 2**exposure before encoding.
    `device` is accepted for the same signature as phongcl.colour.convert and ignored."""
    src, dst = check_space(src), check_space(dst)
    gamma, low, high = check_options(gamma, log_stops)
    image = np.asarray(image, dtype=np.float64)
    colour, alpha = split_alpha(image, src)
    rgb = decode(colour, src, gamma, (low, high)) * 2.0 ** float(exposure)
    out = encode(rgb, dst, gamma, (low, high))
    return out if alpha is None else np.concatenate([out, alpha], axis=-1)
