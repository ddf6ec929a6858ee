/* colour.h: per-pixel colour-space conversions to and from linear RGB, on float3.
 *
 * Provides rgb_to_X / X_to_rgb for X = cmy, hsv, yiq, luma (grey), and the perceptual encodings
 * srgb_encode/srgb_decode, gamma_encode/gamma_decode, log_encode/log_decode; decode_to_rgb and
 * encode_from_rgb pick one of them by the build's DECODE_<SPACE> / ENCODE_<SPACE> (see colour.cl). The equations and
 * every constant come from host/phongcl/colour_reference.py (the NumPy reference): the host passes
 * the constants as -D defines generated from it, so there is one source of truth.
 *   YIQ_Rk, RGB_Qk   (k = 0, 1, 2) float3 rows of YIQ_FROM_RGB and of its float64 inverse
 *   LUMA             float3 luma weights (Rec. 601 or Rec. 709)
 *   SRGB_*           the sRGB constants; LOG_MID_GREY
 * No branches, selects only (the HSV hue sector too); no inf or NaN is formed for finite inputs whose
 * results fit float32 (an S = C/V beyond 3.4e38, a negative channel of a tiny V, or a log code below
 * -FLT_MAX overflow to inf as the reference's float64 values do when stored as float32), and
 * NaN propagates (colour_reference's rule): a NaN channel stays NaN through the per-channel encodings
 * (and CMY, YIQ, luma by their arithmetic), and makes the whole pixel NaN through HSV either way
 * (as an infinite channel does there).
 * pow() is avoided: PoCL's pow/powr were slow (see pow.h); exp2(e * log2 a) is used for a > 0.
 */
#ifndef PHONG_COLOUR_H
#define PHONG_COLOUR_H

/* NaN tests on the bits, which no fast-math option can fold away (isnan() could be, in a shading
 * kernel built with -cl-fast-relaxed-math that includes this file through colour_output.h) */
#define ISNAN3(c) ((as_int3(c) & 0x7fffffff) > 0x7f800000)
#define KEEP_NAN3(c, y) select((y), (c), ISNAN3(c))
/* HSV, either way: any channel NaN or infinite makes the pixel NaN (an infinite H is no angle, an
 * infinite S or V meets 0 in the hexcone's products, and an infinite R, G or B has S = inf/inf) */
#define NAN_PIXEL_HSV(c, y) (any((as_int3(c) & 0x7fffffff) >= 0x7f800000) ? (float3)(as_float(0x7fc00000)) : (y))

/* |x|^e for e > 0, 0 at x = 0 (the log2 argument is kept >= FLT_MIN so no -inf appears). */
inline float3 abs_pow3(float3 x, float e)
{
    float3 a = fabs(x);
    return select(exp2(e * log2(fmax(a, FLT_MIN))), (float3)(0.0f), a == (float3)(0.0f));
}

/* ---- CMY ---- */
inline float3 rgb_to_cmy(float3 c) { return (float3)(1.0f) - c; }
inline float3 cmy_to_rgb(float3 c) { return (float3)(1.0f) - c; }

/* ---- HSV (hexcone): H in degrees [0, 360), S = C / V (0 where V <= 0), V = max ---- */
inline float3 rgb_to_hsv(float3 c)
{
    float v = fmax(fmax(c.x, c.y), c.z);
    float chroma = v - fmin(fmin(c.x, c.y), c.z);
    /* greys: every hue term is 0; a chroma below FLT_MIN gets H = 0, a grey's (1/chroma would
     * overflow) */
    float inv_chroma = chroma >= FLT_MIN ? 1.0f / chroma : 0.0f;
    /* the hue sector of the max (R first, then G, then B on ties), as selects: all three candidates
     * are computed, which vectorises across work-items where a branch would not */
    float h_red = (c.y - c.z) * inv_chroma;
    float h_green = (c.z - c.x) * inv_chroma + 2.0f;
    float h_blue = (c.x - c.y) * inv_chroma + 4.0f;
    float h = select(select(h_blue, h_green, v == c.y), h_red, v == c.x);
    h = h < 0.0f ? h + 6.0f : h;
    h = chroma >= FLT_MIN ? h : 0.0f;               /* H = 0, not the sector's 2 or 4 alone */
    float hue = 60.0f * h;
    hue = hue >= 360.0f ? hue - 360.0f : hue;                  /* -tiny + 6 can round to 6 */
    float s = v > 0.0f ? chroma / v : 0.0f;
    return (float3)(hue, s, v);
}

/* Branchless inverse: channel n = V - V S clamp(min(k, 4 - k), 0, 1), k = (n + H/60) mod 6,
 * n = 5, 3, 1 for R, G, B. Any finite H wraps (negative or >= 360): fmod(H, 360) first, exact in
 * float32, since k's own mod 6 leaves [0, 6) once the ulp of H/60 passes 6 (H ~1e9: every channel
 * had been V, a grey). */
inline float3 hsv_to_rgb(float3 c)
{
    float3 k = (float3)(5.0f, 3.0f, 1.0f) + fmod(c.x, 360.0f) * (1.0f / 60.0f);
    k = k - 6.0f * floor(k * (1.0f / 6.0f));
    float3 ramp = clamp(fmin(k, (float3)(4.0f) - k), 0.0f, 1.0f);
    return c.z - c.z * c.y * ramp;
}

/* ---- YIQ and luma: the matrices come from the host ---- */
inline float3 rgb_to_yiq(float3 c) { return (float3)(dot(YIQ_R0, c), dot(YIQ_R1, c), dot(YIQ_R2, c)); }
inline float3 yiq_to_rgb(float3 c) { return (float3)(dot(RGB_Q0, c), dot(RGB_Q1, c), dot(RGB_Q2, c)); }
inline float3 rgb_to_luma(float3 c) { return (float3)(dot(LUMA, c)); }

/* ---- sRGB, extended: odd below 0, the power segment continues above 1 ---- */
inline float3 srgb_encode(float3 x)
{
    float3 a = fabs(x);
    float3 power = (1.0f + SRGB_OFFSET) * abs_pow3(a, 1.0f / SRGB_EXPONENT) - SRGB_OFFSET;
    return copysign(select(power, SRGB_SLOPE * a, a <= (float3)(SRGB_LINEAR_BREAK)), x);
}

inline float3 srgb_decode(float3 code)
{
    float3 a = fabs(code);
    float3 power = abs_pow3((a + SRGB_OFFSET) * (1.0f / (1.0f + SRGB_OFFSET)), SRGB_EXPONENT);
    return copysign(select(power, a * (1.0f / SRGB_SLOPE), a <= (float3)(SRGB_ENCODED_BREAK)), code);
}

/* ---- plain gamma, odd below 0 ---- */
inline float3 gamma_encode(float3 x, float inv_gamma) { return copysign(abs_pow3(x, inv_gamma), x); }
inline float3 gamma_decode(float3 code, float gamma) { return copysign(abs_pow3(code, gamma), code); }

/* ---- log: code = (log2(x / mid grey) - low) / span for x >= x0 = mid grey * 2^low, and the
 * tangent line (slope at x0) below, so black and negatives stay finite and invertible. ---- */
inline float3 log_encode(float3 x, float low, float inv_span, float x0, float slope)
{
    /* x / mid grey overflows above 6e37: there, x * (2^-8 / mid grey) and 8 stops back (elsewhere
     * not, to keep log2's small absolute error near mid grey) */
    const float3 m = fmax(x, x0);
    const int3 huge = m > 0x1p100f;
    float3 stops = log2(m * select((float3)(1.0f / LOG_MID_GREY), (float3)(0x1p-8f / LOG_MID_GREY), huge))
                   + select((float3)0.0f, (float3)8.0f, huge);
    return (stops - low) * inv_span + fmin(x - x0, 0.0f) * slope;
}

inline float3 log_decode(float3 code, float low, float span, float x0, float inv_slope)
{
    /* 2^t overflows from t = 128 where 0.18 2^t does only from 130.47: there 16 0.18 2^(t - 4) */
    const float3 stops = low + fmax(code, 0.0f) * span;
    return select(LOG_MID_GREY * exp2(stops) + fmin(code, 0.0f) * inv_slope,   /* as it was: the toe's bits */
                  (16.0f * LOG_MID_GREY) * exp2(stops - 4.0f), stops > (float3)(127.0f));
}

/* The build's DECODE_<SPACE> (channels of the space -> linear RGB; GREY: c holds Y everywhere) and
 * ENCODE_<SPACE> (linear RGB -> channels of the space, LUMA: in .x), for colour.cl and the fused
 * output stage of the shading kernels (colour_output.h). No DECODE_/ENCODE_ define: identity. */
inline float3 decode_to_rgb(float3 c, float gamma, float log_low, float log_span, float log_x0, float log_inv_slope)
{
#if defined(DECODE_CMY)
    c = cmy_to_rgb(c);
#elif defined(DECODE_HSV)
    c = NAN_PIXEL_HSV(c, hsv_to_rgb(c));
#elif defined(DECODE_YIQ)
    c = yiq_to_rgb(c);
#elif defined(DECODE_SRGB)
    c = KEEP_NAN3(c, srgb_decode(c));
#elif defined(DECODE_GAMMA)
    c = KEEP_NAN3(c, gamma_decode(c, gamma));
#elif defined(DECODE_LOG)
    c = KEEP_NAN3(c, log_decode(c, log_low, log_span, log_x0, log_inv_slope));
#endif                       /* DECODE_RGB, DECODE_GREY: already linear RGB */
    return c;
}

inline float3 encode_from_rgb(float3 c, float inv_gamma, float log_low, float log_inv_span, float log_x0,
                              float log_slope)
{
#if defined(ENCODE_CMY)
    c = rgb_to_cmy(c);
#elif defined(ENCODE_HSV)
    c = NAN_PIXEL_HSV(c, rgb_to_hsv(c));
#elif defined(ENCODE_YIQ)
    c = rgb_to_yiq(c);
#elif defined(ENCODE_LUMA)
    c = rgb_to_luma(c);
#elif defined(ENCODE_SRGB)
    c = KEEP_NAN3(c, srgb_encode(c));
#elif defined(ENCODE_GAMMA)
    c = KEEP_NAN3(c, gamma_encode(c, inv_gamma));
#elif defined(ENCODE_LOG)
    c = KEEP_NAN3(c, log_encode(c, log_low, log_inv_span, log_x0, log_slope));
#endif
    return c;
}

#endif
