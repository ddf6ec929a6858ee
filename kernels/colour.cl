/* colour.cl: convert an interleaved float image from one colour space to another through linear RGB.
 *
 * Provides the kernel `convert`: one work-item per pixel,
 *     out = ENCODE(exposure_scale * DECODE(in)),   alpha copied untouched.
 * Build-time options (-D), chosen by host/phongcl/colour.py, specialise it for one pair of spaces
 * so the per-pixel code holds no switch:
 *   DECODE_<SPACE>   RGB CMY HSV YIQ GREY SRGB GAMMA LOG  (GREY: one channel, R = G = B = Y)
 *   ENCODE_<SPACE>   RGB CMY HSV YIQ LUMA SRGB GAMMA LOG  (LUMA: one channel, weights LUMA)
 *   IN_CH, OUT_CH    floats per pixel in and out: 3 (or 1 for grey) colour channels, +1 with alpha
 * plus the constants listed in colour.h. Access is vload/vstore of whole pixels (float3 or float4),
 * so the kernel streams memory; with alpha, IN_CH and OUT_CH both include it.
 */
#include "colour.h"

__kernel void convert(__global const float *restrict src, __global float *restrict dst, const int n_pixels,
                      const float exposure_scale,
                      const float gamma, const float inv_gamma,
                      const float log_low, const float log_span, const float log_inv_span,
                      const float log_x0, const float log_slope, const float log_inv_slope)
{
    const int i = get_global_id(0);
    if (i >= n_pixels)
        return;

    /* ---- load one pixel ---- */
#if IN_CH == 4
    const float4 px = vload4(i, src);
    float3 c = px.xyz;
    const float alpha = px.w;
#elif IN_CH == 3
    float3 c = vload3(i, src);
#elif IN_CH == 2
    const float2 px = vload2(i, src);
    float3 c = (float3)(px.x);
    const float alpha = px.y;
#else
    float3 c = (float3)(src[i]);
#endif

    /* ---- to linear RGB, exposure, to the target space (colour.h) ---- */
    c = decode_to_rgb(c, gamma, log_low, log_span, log_x0, log_inv_slope) * exposure_scale;
    c = encode_from_rgb(c, inv_gamma, log_low, log_inv_span, log_x0, log_slope);

    /* ---- store one pixel ---- */
#if OUT_CH == 4
    vstore4((float4)(c, alpha), i, dst);
#elif OUT_CH == 3
    vstore3(c, i, dst);
#elif OUT_CH == 2
    vstore2((float2)(c.x, alpha), i, dst);
#else
    dst[i] = c.x;
#endif
}
