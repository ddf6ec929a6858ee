/* colour_output.h: the shading kernels' last stage, at their final store: linear RGB + alpha -> the
 * output colour space of shading.shade(space=...) / `phongcl shade --space`, in registers, so the
 * shaded image is converted without a second pass over memory.
 *
 * Provides OUTPUT_CH (floats per output pixel, alpha included) and
 *   STORE_OUTPUT(rgb, alpha, i, out)         shade.cl: one pixel (float3 rgb), colour.h's per-pixel code
 *   output_space16(&r, &g, &b)               shade_fast.cl: 16 pixels in place, colour_fast.h's code
 *   STORE_OUTPUT_LANE(o, k, r, g, b, a, c)   shade_fast.cl: lane c of the float16s -> pixel k of o
 * Without OUTPUT_SPACE these are the plain RGBA store (OUTPUT_CH 4) and the identity. With it, the
 * host (phongcl.colour.output_defines) passes colour.cl's defines for rgb -> the space with alpha
 * (ENCODE_<SPACE>, OUT_CH, the matrices), and the scalars (exposure, gamma, log range) come at run
 * time in the kernel's params struct, `output_encode` and `output_toe` (phongcl.colour.output_constants),
 * through OUTPUT_PARAMS, the name the including kernel gives its params pointer: a new exposure is
 * not a new program (as -D defines, each value had cost a build, ~1.2 s). The result is that of the
 * separate colour pass (colour.cl / colour_fast.cl) on the RGBA image.
 */
#ifndef PHONG_COLOUR_OUTPUT_H
#define PHONG_COLOUR_OUTPUT_H

#ifdef OUTPUT_SPACE
#include "colour.h"
#define OUTPUT_CH OUT_CH
#define OUTPUT_ENCODE(c) encode_from_rgb((c) * OUTPUT_PARAMS->output_encode.x, OUTPUT_PARAMS->output_encode.y, \
                                         OUTPUT_PARAMS->output_encode.z, OUTPUT_PARAMS->output_encode.w, \
                                         OUTPUT_PARAMS->output_toe.x, OUTPUT_PARAMS->output_toe.y)
#else
#define OUTPUT_CH 4
#define OUTPUT_ENCODE(c) (c)
#endif

#if OUTPUT_CH == 4
#define STORE_OUTPUT(rgb, alpha, i, out) vstore4((float4)(OUTPUT_ENCODE(rgb), (alpha)), (i), (out))
#define STORE_OUTPUT_LANE(o, k, r, g, b, a, c) \
    { (o)[4 * (k)] = (r).s##c; (o)[4 * (k) + 1] = (g).s##c; (o)[4 * (k) + 2] = (b).s##c; (o)[4 * (k) + 3] = (a).s##c; }
#elif OUTPUT_CH == 2          /* one channel (luma) + alpha */
#define STORE_OUTPUT(rgb, alpha, i, out) vstore2((float2)(OUTPUT_ENCODE(rgb).x, (alpha)), (i), (out))
#define STORE_OUTPUT_LANE(o, k, r, g, b, a, c) { (o)[2 * (k)] = (r).s##c; (o)[2 * (k) + 1] = (a).s##c; }
#else
#error "colour_output.h: the shaded output has alpha: OUT_CH must be 4 or 2"
#endif

/* 16 pixels, for kernels that include fast_math.h first */
#ifdef PHONG_FAST_MATH_H
#ifdef OUTPUT_SPACE
#include "colour_fast.h"
FAST_INLINE void output_space16_with(float16 *r, float16 *g, float16 *b, float4 encode, float4 toe)
{
    *r *= encode.x; *g *= encode.x; *b *= encode.x;
    encode16_rgb(r, g, b, encode.y, encode.z, encode.w, toe.x, toe.y);
}
#define output_space16(r, g, b) output_space16_with((r), (g), (b), OUTPUT_PARAMS->output_encode, OUTPUT_PARAMS->output_toe)
#else
#define output_space16(r, g, b) ((void)0)
#endif
#endif

#endif
