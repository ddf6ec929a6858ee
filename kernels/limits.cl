/* limits.cl: kernels that measure what the device can do, for the benchmark's roofline.
 *
 * Provides:
 *   fma_peak   FP32 multiply-add throughput: CHAINS independent float16 chains x = x*a + b per
 *              work-item. Written as plain x*a+b (OpenCL C contracts it to an FMA where the device
 *              has one) and in explicit float16 vectors: on PoCL's CPU device the fma() built-in
 *              is a scalar library call and ran ~10x slower, and scalar code did not vectorise.
 *              FLOPs = global size * iterations * CHAINS * 16 lanes * 2.
 *   copy_float4  dst[i] = src[i]: bytes moved = 2 * buffer size (one read, one write).
 * a and b are kernel arguments so the compiler can fold nothing; the sum is written so no chain
 * is dead code.
 */
#ifndef CHAINS
#define CHAINS 8
#endif

/* vec_type_hint: see fast_math.h's PACKED_KERNEL (the peak must be measured as the fast kernels run) */
__kernel __attribute__((vec_type_hint(float16))) void fma_peak(__global float *out, const float a, const float b, const int iterations)
{
    const float seed = (float)get_global_id(0) * 1e-9f;
    const float16 lane = (float16)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f,
                                   8.0f, 9.0f, 10.0f, 11.0f, 12.0f, 13.0f, 14.0f, 15.0f) * 1e-3f;
    float16 x0 = lane + seed, x1 = lane + 0.1f, x2 = lane + 0.2f, x3 = lane + 0.3f;
#if CHAINS > 4
    float16 x4 = lane + 0.4f, x5 = lane + 0.5f, x6 = lane + 0.6f, x7 = lane + 0.7f;
#endif
    for (int k = 0; k < iterations; ++k) {
        x0 = x0 * a + b; x1 = x1 * a + b; x2 = x2 * a + b; x3 = x3 * a + b;
#if CHAINS > 4
        x4 = x4 * a + b; x5 = x5 * a + b; x6 = x6 * a + b; x7 = x7 * a + b;
#endif
    }
    float16 s = x0 + x1 + x2 + x3;
#if CHAINS > 4
    s += x4 + x5 + x6 + x7;
#endif
    float8 h8 = s.lo + s.hi;
    float4 h4 = h8.lo + h8.hi;
    out[get_global_id(0)] = h4.x + h4.y + h4.z + h4.w;
}

__kernel void copy_float4(__global const float4 *src, __global float4 *dst)
{
    const size_t i = get_global_id(0);
    dst[i] = src[i];
}
