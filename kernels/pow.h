/* pow.h: x^n for the specular and falloff terms, implementation chosen at build time.
 *
 * Provides spec_pow(x, n) for x in [0, 1], n > 0, and falloff_pow(x, a) for a >= 0 (a = 0 gives 1).
 * Why a choice: PoCL's pow/powr/native_powr took ~92% of a plain shading kernel's time on the
 * pip build; exp2(n*log2 x) was 3.3x faster with the same error. POW_IMPL selects:
 *   POW_POW     pow(x, n)               the reference definition
 *   POW_POWR    powr(x, n)              x >= 0 variant
 *   POW_NATIVE  native_powr(x, n)       implementation-defined accuracy
 *   POW_EXP2    exp2(n * log2(x))       same error as pow on PoCL, much faster (default)
 *   POW_SCHLICK x / (n - n x + x)       Schlick's rational approximation (an approximation, not pow)
 *   POW_SQUARING repeated squaring      integer n in [1, 65535]: a loop over n's bits, ~log2(n)
 *                                       squarings + popcount(n) - 1 products; exp2 for any other n
 * x = 0 is handled without forming log2(0) = -inf, so nothing relies on infinities.
 */
#ifndef PHONG_POW_H
#define PHONG_POW_H

#define POW_POW     1
#define POW_POWR    2
#define POW_NATIVE  3
#define POW_EXP2    4
#define POW_SCHLICK 5
#define POW_SQUARING 6

inline float spec_pow(float x, float n)
{
#if POW_IMPL == POW_POW
    return pow(x, n);
#elif POW_IMPL == POW_POWR
    return powr(x, n);
#elif POW_IMPL == POW_NATIVE
    return x > 0.0f ? native_powr(x, n) : 0.0f;
#elif POW_IMPL == POW_SCHLICK
    return x / (n - n * x + x);
#elif POW_IMPL == POW_SQUARING
    /* Shininess is per material (a runtime value), so the exponent's bits are walked at run time. */
    if (n >= 1.0f && n <= 65535.0f && n == floor(n)) {
        uint e = (uint)n;
        float result = 1.0f, square = x;
        while (e != 0u) {
            if (e & 1u)
                result *= square;
            square *= square;
            e >>= 1;
        }
        return result;
    }
    return x > 0.0f ? exp2(n * log2(x)) : 0.0f;
#else
    return x > 0.0f ? exp2(n * log2(x)) : 0.0f;
#endif
}

/* cos^a falloff of spot and Warn lights: exact (exp2/log2) whatever POW_IMPL is, 1 for a = 0. */
inline float falloff_pow(float x, float a)
{
    if (a == 0.0f)
        return 1.0f;
    return x > 0.0f ? exp2(a * log2(x)) : 0.0f;
}

#endif
