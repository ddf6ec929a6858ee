/* colour_fast.h: the conversions of colour.h on 16 pixels at once, as planar float16 (one vector per
 * channel), for kernels/colour_fast.cl and the fused store of the shading kernels.
 *
 * Provides, on float16 *c0, *c1, *c2 (channels in, channels out; 1-channel spaces use c0 only):
 *   decode16_rgb(&c0, &c1, &c2, scalars...)  the DECODE_<SPACE> chosen at build time, to linear RGB
 *   encode16_rgb(...)                        the ENCODE_<SPACE> chosen at build time, from linear RGB
 * and the per-space functions rgb_to_hsv16, hsv_to_rgb16, srgb_encode16, ... they call, plus
 * log2_colour and log2_encode (float16 log2s, more accurate than fast_math.h's log2_fast).
 * The equations and constants are colour.h's (same -D constants from host/phongcl/colour.py).
 * Why a second copy of the equations: PoCL's pip build does not inline its built-ins (fast_math.h
 * says why), so colour.h's fmax/select/exp2/log2/copysign stay scalar calls per pixel. Here only
 * arithmetic, comparisons, the vector ?: operator and as_type bit casts are used, so everything
 * inlines and vectorises; the readable colour.cl stays the reference kernel.
 *
 * Errors against colour.h (and the float64 reference), measured in tests/test_colour.py:
 *   log2_colour  x > 0 normal: absolute error <= 1.4e-7 * max(1, |log2 x|) (degree-8 fit of
 *                log2(1+f)/f, f in [sqrt(1/2) - 1, sqrt(2) - 1], relative error 1.4e-7 in float32)
 *   exp2_fast    relative <= 2.4e-7 (fast_math.h)
 *   x^e = exp2(e log2 x): relative error <= 2.4e-7 + e ln2 * 1.4e-7 |log2 x|, i.e. <= 2.5e-6 for
 *                x in [2^-8, 256] and e <= 2.4 (sRGB, gamma 2.2): well inside the tests' 1e-5;
 *                for e <= 1/2 (encoding) through log2_encode (absolute 4.1e-7 with AVX-512, else
 *                log2_colour): <= 2.4e-7 + e ln2 (4.1e-7 + 2^-24 |log2 x|), i.e. <= 5.2e-7 for x in
 *                [2^-8, 256] (4.9e-7 measured at e = 1/2.2)
 *   log code:    log2_encode / span + the code's own rounding (16 stops: <= 2.6e-8 + 1.2e-7)
 *   hsv: 1/C and 1/V by recip16 (relative error <= 1.2e-7, so H within 1e-4 degrees and S
 *        within 2e-7 S), valid for max(R, G, B) < 2^125 (an infinite channel: a NaN pixel, either
 *        way, as colour.h and the reference); a chroma below 2^-122 (1.9e-37) counts as a grey
 *        (H = 0; S and V as they are); the hue sector by selects as in colour.h;
 *        hsv_to_rgb16 wraps H to within 2 ulp of H for |H| < 2^22 degrees (its floor's rounding
 *        trick is exact there; colour.h wraps any finite H exactly)
 *   every other space: the same multiply-adds as colour.h (contraction into FMAs may differ by 1 ulp)
 * Requires fast_math.h (FAST_INLINE, exp2_fast) included first.
 */
#ifndef PHONG_COLOUR_FAST_H
#define PHONG_COLOUR_FAST_H

#define C16_ABS(x) as_float16(as_int16(x) & 0x7fffffff)
/* |m| with the sign of s */
#define C16_COPYSIGN(m, s) as_float16((as_int16(m) & 0x7fffffff) | (as_int16(s) & (int16)0x80000000))
#define C16_MAX(a, b) ((a) > (b) ? (a) : (b))
#define C16_MIN(a, b) ((a) < (b) ? (a) : (b))
/* NaN in, NaN out (colour_reference's rule), and +-inf in, +-inf out through the per-channel
 * encodings (each maps +-inf to itself): integer tests of the bits, which no fast-math option can
 * fold away. C16_KEEP_NONFINITE: x where x is NaN or infinite, else y (the polynomial log2 and exp2
 * hold for finite x only: on the portable path an infinite channel had come out finite). */
#define C16_NONFINITE(x) ((as_int16(x) & 0x7fffffff) >= 0x7f800000)
#define C16_KEEP_NONFINITE(x, y) (C16_NONFINITE(x) ? (x) : (y))
/* every channel NaN where any channel is (HSV: each output depends on every input) */
#define C16_NAN_PIXEL(nan, c0, c1, c2) do { const float16 q_ = as_float16((int16)0x7fc00000); \
    *(c0) = (nan) ? q_ : *(c0); *(c1) = (nan) ? q_ : *(c1); *(c2) = (nan) ? q_ : *(c2); } while (0)
/* NaN or infinite anywhere (HSV: either way such a pixel is NaN) */
#define C16_ANY_NONFINITE(c0, c1, c2) (C16_NONFINITE(*(c0)) | C16_NONFINITE(*(c1)) | C16_NONFINITE(*(c2)))

/* log2 for x > 0 (x <= 0 is the caller's business: callers clamp to FLT_MIN). x = 2^e m,
 * m in [sqrt(1/2), sqrt(2)), log2 x = e + f p(f), f = m - 1 (exact). */
FAST_INLINE float16 log2_colour(float16 x)
{
    const int16 i = as_int16(x);
    const int16 e = (i - 0x3f3504f3) >> 23;
    const float16 f = as_float16(i - as_int16(as_uint16(e) << 23)) - 1.0f;
    const float16 ef = int16_to_float16(e);
    float16 p = 0.12581043f;
    p = p * f - 0.20723819f;
    p = p * f + 0.21571124f;
    p = p * f - 0.23894897f;
    p = p * f + 0.28791705f;
    p = p * f - 0.36070353f;
    p = p * f + 0.48091063f;
    p = p * f - 0.72134733f;
    p = p * f + 1.4426950f;
    return ef + f * p;
}

/* log2 for the encodings (x^e with e <= 1/2, the log code): absolute error <= 4.1e-7. With AVX-512,
 * fast_math.h's log2_split (vgetmantps/vgetexpps, 1 + f in [3/4, 3/2)) and a degree-7 fit of
 * log2(1 + f) on [-1/4, 1/2]: 12 instructions where log2_colour takes 17; elsewhere log2_colour. */
#if FAST_MATH == FAST_MATH_AVX512
FAST_INLINE float16 log2_encode(float16 x)
{
    float16 f;
    const float16 e = log2_split(x, &f);
    float16 p = 0.11452071f;
    p = p * f - 0.24070191f;
    p = p * f + 0.29976597f;
    p = p * f - 0.36200979f;
    p = p * f + 0.48052114f;
    p = p * f - 0.72130936f;
    p = p * f + 1.4426985f;
    return e + f * p;
}
#else
#define log2_encode log2_colour
#endif

/* |x|^e for e > 0, 0 at x = 0. Exponents e <= 1/2 (sRGB and gamma encoding) take log2_encode, which adds
 * at most e ln2 4.1e-7 <= 1.5e-7 relative (and its rounding); larger ones (decoding, x^2.4) log2_colour. e is the same
 * for every work-item, so the branch is uniform. */
FAST_INLINE float16 abs_pow16(float16 x, float e)
{
    const float16 a = C16_ABS(x);
    const float16 b = C16_MAX(a, FLT_MIN);
    const float16 y = exp2_fast(e * (e <= 0.5f ? log2_encode(b) : log2_colour(b)));
    return a == 0.0f ? 0.0f : y;
}

/* floor(t) for |t| < 2^22: round to nearest through the bits (no reassociation can undo it), then
 * one step down where that rounded up */
FAST_INLINE float16 floor16(float16 t)
{
    const float16 r = int16_to_float16(round_to_int16(t));
    return r > t ? r - 1.0f : r;
}

/* 1/x for FLT_MIN <= x < 2^125: fast_math.h's recip_fast_pos (relative error <= 1.2e-7, see there;
 * its estimates hold down to FLT_MIN, below the 1e-30 it states) instead of a division, which costs
 * more than the rest of rgb_to_hsv16 together. */
FAST_INLINE float16 recip16(float16 x)
{
    return recip_fast_pos(x);
}

/* ---- HSV (colour.h's rgb_to_hsv, 16 pixels) ---- */
FAST_INLINE void rgb_to_hsv16(float16 *c0, float16 *c1, float16 *c2)
{
    const float16 r = *c0, g = *c1, b = *c2;
    const float16 v = C16_MAX(C16_MAX(r, g), b);
    const float16 chroma = v - C16_MIN(C16_MIN(r, g), b);
    /* below 2^-122 a grey (H = 0): 60 / chroma would overflow float32 (below 1.8e-37 the hue had
     * been inf or NaN; denormals count as 0 anyway) */
    const int16 coloured = chroma >= 0x1p-122f;
    /* the sector's difference and offset first, then one multiply-add with 60 degrees folded into
     * 1/C (colour.h computes each sector's h and picks one; same result within rounding, and
     * 1.09x faster RGB->HSV here, 25 interleaved rounds, two runs) */
    const float16 deg_per_chroma = coloured ? 60.0f * recip16(coloured ? chroma : 1.0f) : 0.0f;
    const int16 red = v == r, green = !red & (v == g);
    const float16 diff = red ? g - b : (green ? b - r : r - g);
    /* the sector's offset in units of chroma, inside the product: a grey's deg_per_chroma of 0 then
     * gives H = 0 (an offset of 120 or 240 added after it had stayed; masking the sector by
     * `coloured` instead measured 1.15-1.2x slower in the OpenCV case, this the same speed) */
    const float16 sector = red ? 0.0f : (green ? 2.0f : 4.0f);
    float16 hue = (sector * chroma + diff) * deg_per_chroma;
    hue = hue < 0.0f ? hue + 360.0f : hue;
    hue = hue >= 360.0f ? hue - 360.0f : hue;
    const int16 lit = v >= FLT_MIN;
    *c0 = hue;
    *c1 = lit ? chroma * recip16(lit ? v : 1.0f) : 0.0f;
    *c2 = v;
}

FAST_INLINE float16 hsv_channel16(float n, float16 h60, float16 s, float16 v)
{
    float16 k = n + h60;
    k = k - 6.0f * floor16(k * (1.0f / 6.0f));
    float16 ramp = C16_MIN(k, 4.0f - k);
    ramp = ramp < 0.0f ? 0.0f : (ramp > 1.0f ? 1.0f : ramp);
    return v - v * s * ramp;
}

/* H wraps through floor16 (exact for |k/6| < 2^22) and float32's H/60, so to within 2 ulp of H for
 * |H| < 2^22 degrees (4.2e6; colour.h's fmod wraps any finite H exactly): a reduction by fmod for
 * packs beyond that, behind one any16 test, measured 1.1x slower for every image. */
FAST_INLINE void hsv_to_rgb16(float16 *c0, float16 *c1, float16 *c2)
{
    const float16 h60 = *c0 * (1.0f / 60.0f), s = *c1, v = *c2;
    *c0 = hsv_channel16(5.0f, h60, s, v);
    *c1 = hsv_channel16(3.0f, h60, s, v);
    *c2 = hsv_channel16(1.0f, h60, s, v);
}

/* ---- matrices (rows are the float3 -D constants) ---- */
#define C16_ROW(M, u, v, w) ((M).s0 * (u) + (M).s1 * (v) + (M).s2 * (w))

FAST_INLINE void rgb_to_yiq16(float16 *c0, float16 *c1, float16 *c2)
{
    const float16 r = *c0, g = *c1, b = *c2;
    *c0 = C16_ROW(YIQ_R0, r, g, b);
    *c1 = C16_ROW(YIQ_R1, r, g, b);
    *c2 = C16_ROW(YIQ_R2, r, g, b);
}

FAST_INLINE void yiq_to_rgb16(float16 *c0, float16 *c1, float16 *c2)
{
    const float16 y = *c0, i = *c1, q = *c2;
    *c0 = C16_ROW(RGB_Q0, y, i, q);
    *c1 = C16_ROW(RGB_Q1, y, i, q);
    *c2 = C16_ROW(RGB_Q2, y, i, q);
}

/* ---- sRGB, extended (odd below 0) ---- */
FAST_INLINE float16 srgb_encode16(float16 x)
{
    const float16 a = C16_ABS(x);
    const float16 power = (1.0f + SRGB_OFFSET) * abs_pow16(a, 1.0f / SRGB_EXPONENT) - SRGB_OFFSET;
    return C16_COPYSIGN(a <= SRGB_LINEAR_BREAK ? SRGB_SLOPE * a : power, x);
}

FAST_INLINE float16 srgb_decode16(float16 code)
{
    const float16 a = C16_ABS(code);
    const float16 power = abs_pow16((a + SRGB_OFFSET) * (1.0f / (1.0f + SRGB_OFFSET)), SRGB_EXPONENT);
    return C16_COPYSIGN(a <= SRGB_ENCODED_BREAK ? a * (1.0f / SRGB_SLOPE) : power, code);
}

/* ---- log (colour.h's log_encode / log_decode) ---- */
FAST_INLINE float16 log_encode16(float16 x, float low, float inv_span, float x0, float slope)
{
    /* x / mid grey overflows above 6e37: there, x * (2^-8 / mid grey) and 8 stops back (colour.h) */
    const float16 m = C16_MAX(x, x0);
    const int16 huge = m > 0x1p100f;
    const float16 stops = log2_encode(m * (huge ? (float16)(0x1p-8f / LOG_MID_GREY) : (float16)(1.0f / LOG_MID_GREY)))
                          + (huge ? (float16)8.0f : (float16)0.0f);
    return (stops - low) * inv_span + C16_MIN(x - x0, 0.0f) * slope;
}

FAST_INLINE float16 log_decode16(float16 code, float low, float span, float inv_slope)
{
    /* exp2_fast holds for t <= 127: up to FLT_MAX (t < 130.474) through 2^(t - 4) 16, past it inf,
     * as IEEE overflows (on the portable path a code of 400 had decoded finite) */
    const float16 stops = low + C16_MAX(code, 0.0f) * span;
    const float16 high = stops < 131.0f ? (16.0f * LOG_MID_GREY) * exp2_fast(stops - 4.0f)   /* inf past FLT_MAX */
                                        : as_float16((int16)0x7f800000);
    /* the usual codes' expression as it was (its contraction into FMAs: the toe's bits unchanged);
     * a toe code (below 0) has stops = low <= 100, so the high branch needs no toe term */
    return stops <= 127.0f ? LOG_MID_GREY * exp2_fast(stops) + C16_MIN(code, 0.0f) * inv_slope : high;
}

/* The build's DECODE_<SPACE>: channels of the space -> linear RGB (GREY: c0 holds Y). */
FAST_INLINE void decode16_rgb(float16 *c0, float16 *c1, float16 *c2, float gamma, float log_low,
                              float log_span, float log_inv_slope)
{
#if defined(DECODE_CMY)
    *c0 = 1.0f - *c0; *c1 = 1.0f - *c1; *c2 = 1.0f - *c2;
#elif defined(DECODE_HSV)
    const int16 nan = C16_ANY_NONFINITE(c0, c1, c2);     /* colour.h's NAN_PIXEL_HSV says why */
    hsv_to_rgb16(c0, c1, c2);
    C16_NAN_PIXEL(nan, c0, c1, c2);
#elif defined(DECODE_YIQ)
    yiq_to_rgb16(c0, c1, c2);
#elif defined(DECODE_GREY)
    *c1 = *c0; *c2 = *c0;
#elif defined(DECODE_SRGB)
    *c0 = C16_KEEP_NONFINITE(*c0, srgb_decode16(*c0));
    *c1 = C16_KEEP_NONFINITE(*c1, srgb_decode16(*c1));
    *c2 = C16_KEEP_NONFINITE(*c2, srgb_decode16(*c2));
#elif defined(DECODE_GAMMA)
    *c0 = C16_KEEP_NONFINITE(*c0, C16_COPYSIGN(abs_pow16(*c0, gamma), *c0));
    *c1 = C16_KEEP_NONFINITE(*c1, C16_COPYSIGN(abs_pow16(*c1, gamma), *c1));
    *c2 = C16_KEEP_NONFINITE(*c2, C16_COPYSIGN(abs_pow16(*c2, gamma), *c2));
#elif defined(DECODE_LOG)
    *c0 = C16_KEEP_NONFINITE(*c0, log_decode16(*c0, log_low, log_span, log_inv_slope));
    *c1 = C16_KEEP_NONFINITE(*c1, log_decode16(*c1, log_low, log_span, log_inv_slope));
    *c2 = C16_KEEP_NONFINITE(*c2, log_decode16(*c2, log_low, log_span, log_inv_slope));
#endif                       /* DECODE_RGB: already linear RGB; CMY, YIQ, GREY: arithmetic keeps NaN */
}

/* The build's ENCODE_<SPACE>: linear RGB -> channels of the space (LUMA: into c0). */
FAST_INLINE void encode16_rgb(float16 *c0, float16 *c1, float16 *c2, float inv_gamma, float log_low,
                              float log_inv_span, float log_x0, float log_slope)
{
#if defined(ENCODE_CMY)
    *c0 = 1.0f - *c0; *c1 = 1.0f - *c1; *c2 = 1.0f - *c2;
#elif defined(ENCODE_HSV)
    const int16 nan = C16_ANY_NONFINITE(c0, c1, c2);     /* colour.h's NAN_PIXEL_HSV says why */
    rgb_to_hsv16(c0, c1, c2);
    C16_NAN_PIXEL(nan, c0, c1, c2);
#elif defined(ENCODE_YIQ)
    rgb_to_yiq16(c0, c1, c2);
#elif defined(ENCODE_LUMA)
    *c0 = C16_ROW(LUMA, *c0, *c1, *c2);
#elif defined(ENCODE_SRGB)
    *c0 = C16_KEEP_NONFINITE(*c0, srgb_encode16(*c0));
    *c1 = C16_KEEP_NONFINITE(*c1, srgb_encode16(*c1));
    *c2 = C16_KEEP_NONFINITE(*c2, srgb_encode16(*c2));
#elif defined(ENCODE_GAMMA)
    *c0 = C16_KEEP_NONFINITE(*c0, C16_COPYSIGN(abs_pow16(*c0, inv_gamma), *c0));
    *c1 = C16_KEEP_NONFINITE(*c1, C16_COPYSIGN(abs_pow16(*c1, inv_gamma), *c1));
    *c2 = C16_KEEP_NONFINITE(*c2, C16_COPYSIGN(abs_pow16(*c2, inv_gamma), *c2));
#elif defined(ENCODE_LOG)
    *c0 = C16_KEEP_NONFINITE(*c0, log_encode16(*c0, log_low, log_inv_span, log_x0, log_slope));
    *c1 = C16_KEEP_NONFINITE(*c1, log_encode16(*c1, log_low, log_inv_span, log_x0, log_slope));
    *c2 = C16_KEEP_NONFINITE(*c2, log_encode16(*c2, log_low, log_inv_span, log_x0, log_slope));
#endif                       /* ENCODE_RGB: linear RGB as it is; CMY, YIQ, LUMA: arithmetic keeps NaN */
}

#endif
