/* bench_pow.cl: the specular power x^n of pow.h on its own, for the benchmark's accuracy and
 * speed table of each POW_IMPL (set with -DPOW_IMPL=..., as for shade.cl).
 *
 * Provides:
 *   pow_eval   out[i] = spec_pow(x[i], n): compared with float64 x^n on the host
 *   pow_speed  16 spec_pow per work-item on bases derived from x[i], summed: compute-bound, so
 *              its time over (global size * 16) is the cost of one x^n
 */
#include "pow.h"

#ifndef POW_IMPL
#define POW_IMPL POW_EXP2
#endif

__kernel void pow_eval(__global const float *x, const float n, __global float *out)
{
    const size_t i = get_global_id(0);
    out[i] = spec_pow(x[i], n);
}

__kernel void pow_speed(__global const float *x, const float n, __global float *out)
{
    const size_t i = get_global_id(0);
    const float base = x[i];
    float sum = 0.0f;
    for (int k = 0; k < 16; ++k)
        sum += spec_pow(base * (1.0f - 0.001f * (float)k), n);
    out[i] = sum;
}
