/* fast_math.h: inline float16 approximations of rsqrt, log2 and exp2 for the fast shading kernel.
 *
 * Provides: PACKED_KERNEL (kernel qualifier: work-items already vectorised), any16/all16 (lane
 * masks -> int), rsqrt_fast, rsqrt_accurate, recip_fast (and rsqrt_fast_pos, recip_fast_pos: the same
 * without the clamp of x below 1e-30, for callers that bound x themselves), log2_fast, exp2_fast, pow_fast,
 * pow_int_fast, pow_int_fast2 (two bases at once), atan2_fast (float16); with AVX-512 also log2_split
 * (x = (1 + f) 2^e).
 * Why: on the pip build of PoCL the built-in library (compiled for target-cpu skylake-avx512, with
 * +clwb) is never inlined into kernels compiled for the host CPU when LLVM's feature set for that CPU
 * lacks one of those features (e.g. 'rocketlake' has no clwb): LLVM only inlines a callee whose
 * target features are a subset of the caller's. Every dot/sqrt/log2/exp2/fmax/select then stays a
 * scalar call and nothing vectorises. These functions use only arithmetic, comparisons, the vector
 * ?: operator and as_type bit casts, so they inline and vectorise on any OpenCL 1.2 implementation,
 * whatever CPU or builtin library it has. All are reassociation-safe (rounding tricks go through
 * bit casts), and none produces or relies on inf or NaN for finite inputs.
 *
 * Errors (measured over every float of the stated range, see tests/test_fast.py):
 *   rsqrt_fast, recip_fast  x >= 1e-30: relative error <= 8e-8 (AVX-512: 14-bit estimate + 1 Newton step;
 *                                    portable: bit-trick seed + 3 steps), 2.2e-7 / 1.2e-7 (AVX: 12-bit
 *                                    estimate + 1 step); exactly 1 at x = 1 except on AVX; the same for
 *                                    rsqrt_fast_pos and recip_fast_pos
 *   rsqrt_accurate          x >= 1e-30: relative error <= 8e-8 on every path, exactly 1 at x = 1
 *   log2_fast   x > 0 normal:        absolute error <= 7.5e-6, relative <= 7.7e-6 (degree-5 minimax of log2(1+f),
 *                                    f in [sqrt(1/2) - 1, sqrt(2) - 1] or, AVX-512, [-1/4, 1/2])
 *   exp2_fast   -126 < t <= 127:     relative error <= 2.4e-7 (degree-5 minimax of 2^r, |r| <= 1/2); t <= -126
 *                                    gives 0 (or, AVX-512, a value below 2^-126 that flush-to-zero makes 0)
 *   pow_fast(x, n) = exp2(n log2 x): absolute error <= 3e-6 for x in (0, 1] and any n > 0, because
 *                                    d(x^n) = x^n * n|ln x| * rel(log2) and x^n * n|ln x| <= 1/e.
 *   atan2_fast(y, x)  |x|, |y| >= 1e-30 or 0: absolute error <= 4e-7 rad (degree-15 odd minimax of atan on
 *                                    [0, 1], 1.1e-7, plus the reciprocal and the roundings of pi/2 and pi)
 */
#ifndef PHONG_FAST_MATH_H
#define PHONG_FAST_MATH_H

/* Helpers must be inlined for the float16 code to stay in registers (PoCL does not inline a large
 * function on its own and then spills every out-parameter to per-work-item stack arrays). */
#ifdef __clang__
#define FAST_INLINE inline __attribute__((always_inline))
#else
#define FAST_INLINE inline
#endif

/* Integer <-> float through the bits, for |k| < 2^22 and |x| < 2^22: exact, no built-in, and no
 * reassociation can undo them (adding 1.5 * 2^23 puts the integer in the low mantissa bits).
 * round_to_int16 rounds to nearest, ties to even. */
FAST_INLINE float16 int16_to_float16(int16 k) { return as_float16(k + 0x4B400000) - 12582912.0f; }
FAST_INLINE int16 round_to_int16(float16 x) { return as_int16(x + 12582912.0f) - 0x4B400000; }

/* For kernels whose work-items already work on float16 packs. A compiler that vectorises across
 * work-items (Intel's CPU runtime: 16 work-items at a time) would otherwise widen every float16 by
 * 16 again and spill. Measured with Intel's runtime 2026.2 on this 2-core Xeon, alternating rounds:
 * shading the 1080p 16-point-light case 3.9x (Blinn) / 4.9x (Phong) faster, colour conversions
 * 2.8-4.5x; PoCL 3.0 ran within +-2% either way (bench/RESULTS.md). */
#ifndef PACKED_KERNEL    /* overridable only to measure the hint's effect */
#define PACKED_KERNEL __kernel __attribute__((vec_type_hint(float16)))
#endif

/* Which rsqrt/reciprocal: FAST_MATH_AVX512 / FAST_MATH_AVX use the x86 estimate instructions
 * (clang's __builtin_ia32_* on the vector bits) plus one Newton step; FAST_MATH_PORTABLE uses only
 * arithmetic and bit casts. The default follows the target the OpenCL compiler itself reports
 * (__AVX512F__ / __AVX__ are defined by clang-based compilers, PoCL included, from the target CPU),
 * so the choice is right on any x86-64 CPU and falls back to portable code everywhere else. */
#define FAST_MATH_PORTABLE 1
#define FAST_MATH_AVX      2
#define FAST_MATH_AVX512   3
#ifndef FAST_MATH
#  if defined(__clang__) && defined(__AVX512F__)
#    define FAST_MATH FAST_MATH_AVX512
#  elif defined(__clang__) && defined(__AVX__)
#    define FAST_MATH FAST_MATH_AVX
#  else
#    define FAST_MATH FAST_MATH_PORTABLE
#  endif
#endif

/* Lane masks are -1 (true) or 0 (false), as vector comparisons give. any16/all16 test them: with
 * AVX-512 through the mask register (vpmovd2m folds into the compare, then kortest), elsewhere by
 * a tree of ORs/ANDs. Neither calls a built-in. */
#if FAST_MATH == FAST_MATH_AVX512
typedef int fast_v16si __attribute__((__vector_size__(64)));
typedef union { int16 v; fast_v16si x; } fast_ibits16;
FAST_INLINE int any16(int16 m)
{
    fast_ibits16 u;
    u.v = m;
    return __builtin_ia32_cvtd2mask512(u.x) != 0;
}
FAST_INLINE int all16(int16 m)
{
    fast_ibits16 u;
    u.v = m;
    return __builtin_ia32_cvtd2mask512(u.x) == (unsigned short)0xffff;
}
#else
FAST_INLINE int any16(int16 m)
{
    int8 a = m.lo | m.hi;
    int4 b = a.lo | a.hi;
    int2 c = b.lo | b.hi;
    return (c.x | c.y) != 0;
}

FAST_INLINE int all16(int16 m)
{
    int8 a = m.lo & m.hi;
    int4 b = a.lo & a.hi;
    int2 c = b.lo & b.hi;
    return (c.x & c.y) != 0;
}

#endif

#if FAST_MATH == FAST_MATH_AVX512
typedef float fast_v16sf __attribute__((__vector_size__(64)));
typedef union { float16 v; fast_v16sf x; } fast_bits16;
/* estimates with relative error <= 2^-14 */
FAST_INLINE float16 rsqrt_estimate(float16 a)
{
    fast_bits16 in, zero, out;
    in.v = a; zero.v = 0.0f;
    out.x = __builtin_ia32_rsqrt14ps512_mask(in.x, zero.x, (unsigned short)0xffff);
    return out.v;
}
FAST_INLINE float16 recip_estimate(float16 a)
{
    fast_bits16 in, zero, out;
    in.v = a; zero.v = 0.0f;
    out.x = __builtin_ia32_rcp14ps512_mask(in.x, zero.x, (unsigned short)0xffff);
    return out.v;
}
#define FAST_NEWTON_STEPS 1
#elif FAST_MATH == FAST_MATH_AVX
typedef float fast_v8sf __attribute__((__vector_size__(32)));
typedef union { float8 v; fast_v8sf x; } fast_bits8;
/* estimates with relative error <= 1.5 * 2^-12, two 8-lane halves */
FAST_INLINE float8 rsqrt_estimate8(float8 a) { fast_bits8 u; u.v = a; u.x = __builtin_ia32_rsqrtps256(u.x); return u.v; }
FAST_INLINE float8 recip_estimate8(float8 a) { fast_bits8 u; u.v = a; u.x = __builtin_ia32_rcpps256(u.x); return u.v; }
FAST_INLINE float16 rsqrt_estimate(float16 a) { float16 r; r.lo = rsqrt_estimate8(a.lo); r.hi = rsqrt_estimate8(a.hi); return r; }
FAST_INLINE float16 recip_estimate(float16 a) { float16 r; r.lo = recip_estimate8(a.lo); r.hi = recip_estimate8(a.hi); return r; }
#define FAST_NEWTON_STEPS 1
#else
/* bit-trick seeds: relative error <= 3.5e-2 (rsqrt), 12% (reciprocal) */
FAST_INLINE float16 rsqrt_estimate(float16 a) { return as_float16((int16)0x5f375a86 - (as_int16(a) >> 1)); }
FAST_INLINE float16 recip_estimate(float16 a)
{
    const float16 r = as_float16((int16)0x7EF311C3 - as_int16(a));
    return r * (2.0f - a * r);
}
#define FAST_NEWTON_STEPS 3
#endif

/* rsqrt_fast_pos, recip_fast_pos: 1/sqrt(x) and 1/x for x >= 1e-30 that the caller guarantees, usually
 * by folding "+ 1e-30" into an FMA it computes anyway (|L|^2 = lz lz + (ly ly + (lx lx + 1e-30))).
 * Why: the per-light work is one long dependency chain (|L|^2, rsqrt, |L + V|^2, reciprocal, x^n)
 * and the out-of-order window holds only a few lights (llvm-mca: the Blinn light loop is bound by
 * register dependencies, not by ports); folding its two clamps into FMAs made the 1080p 16-light
 * Blinn case 1.05-1.07x faster (bench/RESULTS.md). */
FAST_INLINE float16 rsqrt_fast_pos(float16 x)
{
    float16 y = rsqrt_estimate(x);
    const float16 hx = 0.5f * x;
    /* Newton, e -> 1.5 e^2, written as y + y (1/2 - (x/2) y^2): the correction is small and added
     * last (two FMAs and a multiply, as y (3/2 - (x/2) y^2) would take), so the result is within
     * about one rounding and exactly 1 at x = 1 (a unit normal stays unit). */
    for (int k = 0; k < FAST_NEWTON_STEPS; ++k)
        y = y + y * (0.5f - (hx * y) * y);
    return y;
}

/* 1/sqrt(x) for x >= 1e-30; smaller x (0 included) is taken as 1e-30, so the result is always finite
 * (the x86 estimate of 0 would be inf). */
FAST_INLINE float16 rsqrt_fast(float16 x)
{
    return rsqrt_fast_pos(x > 1e-30f ? x : 1e-30f);
}

/* rsqrt_fast plus one more Newton step: within about one rounding on every path (the AVX estimate's
 * single step leaves 2.2e-7) and exactly 1 at x = 1. For the per-pixel normalisations (N, V), where
 * the step is paid once per pixel rather than once per light, and the base of x^ns (which multiplies
 * its relative error by ns) must not start a few roundings off. */
FAST_INLINE float16 rsqrt_accurate(float16 x)
{
    x = x > 1e-30f ? x : 1e-30f;
    const float16 y = rsqrt_fast_pos(x);
    return y + y * (0.5f - (0.5f * x * y) * y);
}

/* 1/x for x >= 1e-30 guaranteed by the caller (see rsqrt_fast_pos). Newton: e -> e^2. */
FAST_INLINE float16 recip_fast_pos(float16 x)
{
    float16 r = recip_estimate(x);
    for (int k = 0; k < FAST_NEWTON_STEPS; ++k)   /* r + r (1 - x r): the small correction last, as above */
        r = r + r * (1.0f - x * r);
    return r;
}

/* 1/x for x >= 1e-30 (smaller x is taken as 1e-30). */
FAST_INLINE float16 recip_fast(float16 x)
{
    return recip_fast_pos(x > 1e-30f ? x : 1e-30f);
}

#if FAST_MATH == FAST_MATH_AVX512
/* x = (1 + f) 2^e for normal x > 0, with 1 + f in [3/4, 3/2): the mantissa from vgetmantps, e from
 * vgetexpps, one more where the mantissa was halved. Exact; the log2s below are e + log2(1 + f). */
FAST_INLINE float16 log2_split(float16 x, float16 *f)
{
    fast_bits16 in, zero, mant, expo;
    in.v = x; zero.v = 0.0f;
    mant.x = __builtin_ia32_getmantps512_mask(in.x, 3, zero.x, (unsigned short)0xffff, 4);
    expo.x = __builtin_ia32_getexpps512_mask(in.x, zero.x, (unsigned short)0xffff, 4);
    *f = mant.v - 1.0f;
    return mant.v < 1.0f ? expo.v + 1.0f : expo.v;
}

FAST_INLINE float16 log2_fast(float16 x)
{
    float16 f;
    const float16 e = log2_split(x, &f);
    float16 p = -0.15224721f;
    p = p * f + 0.29514375f;
    p = p * f - 0.36952305f;
    p = p * f + 0.48124748f;
    p = p * f - 0.7211709f;
    p = p * f + 1.4426913f;
    return e + f * p;
}

/* 2^t = 2^r 2^k, k = round(t) (vrndscaleps), 2^k applied by vscalefps, which also gives 0 for
 * t far below -126 (with denormals flushed), so no clamping is needed. */
FAST_INLINE float16 exp2_fast(float16 t)
{
    fast_bits16 in, zero, k, y;
    in.v = t; zero.v = 0.0f;
    k.x = __builtin_ia32_rndscaleps_mask(in.x, 8, zero.x, (unsigned short)0xffff, 4);
    const float16 r = t - k.v;
    float16 p = 0.0013276471f;
    p = p * r + 0.009675542f;
    p = p * r + 0.05550713f;
    p = p * r + 0.2402212f;
    p = p * r + 0.69314694f;
    p = p * r + 1.0000001f;
    y.v = p;
    y.x = __builtin_ia32_scalefps512_mask(y.x, k.x, zero.x, (unsigned short)0xffff, 4);
    return y.v;
}
#else
FAST_INLINE float16 log2_fast(float16 x)
{
    /* x = 2^e * m with m in [sqrt(1/2), sqrt(2)); log2 x = e + log2(1 + f), f = m - 1 */
    const int16 i = as_int16(x);
    const int16 e = (i - 0x3f3504f3) >> 23;
    const float16 f = as_float16(i - as_int16(as_uint16(e) << 23)) - 1.0f;
    const float16 ef = int16_to_float16(e);
    float16 p = -0.20619093f;
    p = p * f + 0.3182f;
    p = p * f - 0.36649176f;
    p = p * f + 0.47981185f;
    p = p * f - 0.72120637f;
    p = p * f + 1.4427016f;
    return ef + f * p;
}

FAST_INLINE float16 exp2_fast(float16 t)
{
    const int16 keep = t > -126.0f;                                /* below: flush to zero */
    t = keep ? t : -126.0f;
    t = t < 127.0f ? t : 127.0f;
    const int16 k = round_to_int16(t);
    const float16 r = t - int16_to_float16(k);                      /* in [-1/2, 1/2] */
    float16 p = 0.0013276471f;
    p = p * r + 0.009675542f;
    p = p * r + 0.05550713f;
    p = p * r + 0.2402212f;
    p = p * r + 0.69314694f;
    p = p * r + 1.0000001f;
    const float16 y = as_float16(as_int16(p) + as_int16(as_uint16(k) << 23));
    return keep ? y : 0.0f;
}
#endif

/* x^n for x > 0, n > 0 (callers mask x <= 0 themselves). */
FAST_INLINE float16 pow_fast(float16 x, float16 n)
{
    return exp2_fast(n * log2_fast(x));
}

/* x^n for an integer 1 <= n <= FAST_POW_INT_MAX that is the same for every lane (a scalar, so the
 * loops are uniform branches): binary exponentiation, (bits of n - 1) squarings and (set bits - 1)
 * multiplies; x^16 is 4 multiplies where pow_fast is ~21 instructions. Each product's rounding
 * adds <= 2^-24 relative and the factors' errors add, so the relative error is <= (n - 1) 2^-24
 * (<= 1.5e-5 for n <= 256; for x in (0, 1] the absolute error is no larger). That is below what
 * one rounding of the base itself (2^-24 relative) does to x^n in any pow, n 2^-24, so for the
 * shading bases (each already a few roundings off) it adds less than their own error does. */
#define FAST_POW_INT_MAX 256
FAST_INLINE float16 pow_int_fast(float16 x, int n)
{
    while (!(n & 1)) {                           /* trailing zero bits: square */
        x = x * x;
        n >>= 1;
    }
    float16 r = x;
    for (n >>= 1; n != 0; n >>= 1) {
        x = x * x;
        if (n & 1)
            r = r * x;
    }
    return r;
}

/* pow_int_fast of two bases at once (two lights of one pack): the same uniform loops, two
 * independent multiply chains side by side. */
FAST_INLINE void pow_int_fast2(float16 *a, float16 *b, int n)
{
    float16 x = *a, y = *b;
    while (!(n & 1)) {
        x = x * x; y = y * y;
        n >>= 1;
    }
    float16 r = x, s = y;
    for (n >>= 1; n != 0; n >>= 1) {
        x = x * x; y = y * y;
        if (n & 1) {
            r = r * x; s = s * y;
        }
    }
    *a = r; *b = s;
}

/* atan2(y, x) in radians, in [-pi, pi], for finite x and y whose magnitudes are >= 1e-30 or 0
 * (the reciprocal's clamp); atan2(0, 0) = 0, and the sign of a zero is ignored (atan2(+-0, -0) = 0,
 * not +-pi). Octant reduction to a = min/max in [0, 1], then atan(a) = a + a s p(s), s = a^2, with p
 * a degree-6 minimax polynomial (fitted here for the absolute error of atan: 1.1e-7 in float32). For
 * the goniometric lights' angles (shade_fast.cl), where PoCL's atan2 stays a scalar call. */
FAST_INLINE float16 atan2_fast(float16 y, float16 x)
{
    const float16 ax = as_float16(as_int16(x) & 0x7fffffff), ay = as_float16(as_int16(y) & 0x7fffffff);
    const int16 steep = ay > ax;
    const float16 a = (steep ? ax : ay) * recip_fast(steep ? ay : ax);     /* in [0, 1] */
    const float16 s = a * a;
    float16 p = -0.0043553165f;
    p = p * s + 0.023039838f;
    p = p * s - 0.0577732f;
    p = p * s + 0.09794209f;
    p = p * s - 0.13976574f;
    p = p * s + 0.19962703f;
    p = p * s - 0.3333166f;
    float16 r = (a * s) * p + a;
    r = steep ? 1.5707964f - r : r;
    r = x < 0.0f ? 3.1415927f - r : r;
    return y < 0.0f ? -r : r;
}

#endif
