/* colour_fast.cl: colour.cl's `convert` in packs of 16 pixels, for CPU devices like PoCL's.
 *
 * Provides the kernel `convert_fast`: the same arguments, build options (DECODE_<SPACE>,
 * ENCODE_<SPACE>, IN_CH, OUT_CH and colour.h's constants, from host/phongcl/colour.py) and result as
 * colour.cl's `convert` (within the errors stated in colour_fast.h), but a pack is pixels
 * 16p .. 16p+15: IN_CH float16 loads of the interleaved pixels, deinterleaved by shuffles into one
 * float16 per channel, colour_fast.h's planar conversion, re-interleaved by shuffles, OUT_CH float16
 * stores. No built-in is called on the way (PoCL does not inline them, see fast_math.h), so the
 * whole pack stays in vector registers. The last pack of an image whose pixel count is not a
 * multiple of 16 goes through private arrays (zero-padded) with the same code.
 * PACKS_PER_ITEM (-D, from host/phongcl/colour.py; default 1): work-item g converts that many
 * consecutive packs, pixels 16 PACKS_PER_ITEM g onwards (on PoCL, 4 packs per work-item ran ~15%
 * faster than 1 at 1080p RGB->HSV, measured side by side: bench/RESULTS.md).
 * Buffers need only float alignment: a buffer made with CL_MEM_USE_HOST_PTR keeps the host array's
 * address, which NumPy aligns to 16 bytes only (aligned float16 loads crashed there).
 */
#include "fast_math.h"
#include "pack16.h"
#include "colour_fast.h"

#ifndef PACKS_PER_ITEM
#define PACKS_PER_ITEM 1
#endif

/* COLOUR_PREFETCH (-D, pixels; from host/phongcl/colour.py): software prefetch of the input and
 * output that far ahead, where the compiler has clang's __builtin_prefetch (PoCL). Why: between two
 * packs' loads a work-item runs 40-70 instructions, so the out-of-order window holds few loads and a
 * pass over an image in DRAM stalls on them (30% of the samples sat on the loads); prefetching
 * 512 pixels ahead made RGB->HSV 1.2x and RGB->sRGB 1.27x faster from DRAM (after a 128 MiB copy
 * evicted the caches), 1.03x YIQ, and no change on cache-resident images (side by side, 21 rounds). */
#if defined(COLOUR_PREFETCH) && defined(__has_builtin)
#if __has_builtin(__builtin_prefetch)
#define HAS_PREFETCH 1
#endif
#endif
#ifndef HAS_PREFETCH
#define HAS_PREFETCH 0
#endif

/* LOAD_PACK(V): V[0 .. IN_CH-1] (float16 each, 16 interleaved pixels) -> c0, c1, c2 (colour) and a (alpha);
 * STORE_PACK(V): c0, c1, c2, a -> V[0 .. OUT_CH-1] through PUT(V, k, value). Index tables as in
 * pack16.h (3-channel input and 4-channel output are pack16.h's, shared with shade_fast.cl). */
#if IN_CH == 4
#define LOAD_PACK(V) do { \
    c0 = SHUF16(SHUF16((V)[0], (V)[1], 0, 4, 8, 12, 16, 20, 24, 28, 0, 0, 0, 0, 0, 0, 0, 0), \
                    SHUF16((V)[2], (V)[3], 0, 0, 0, 0, 0, 0, 0, 0, 0, 4, 8, 12, 16, 20, 24, 28), \
                    0, 1, 2, 3, 4, 5, 6, 7, 24, 25, 26, 27, 28, 29, 30, 31); \
    c1 = SHUF16(SHUF16((V)[0], (V)[1], 1, 5, 9, 13, 17, 21, 25, 29, 0, 0, 0, 0, 0, 0, 0, 0), \
                    SHUF16((V)[2], (V)[3], 0, 0, 0, 0, 0, 0, 0, 0, 1, 5, 9, 13, 17, 21, 25, 29), \
                    0, 1, 2, 3, 4, 5, 6, 7, 24, 25, 26, 27, 28, 29, 30, 31); \
    c2 = SHUF16(SHUF16((V)[0], (V)[1], 2, 6, 10, 14, 18, 22, 26, 30, 0, 0, 0, 0, 0, 0, 0, 0), \
                    SHUF16((V)[2], (V)[3], 0, 0, 0, 0, 0, 0, 0, 0, 2, 6, 10, 14, 18, 22, 26, 30), \
                    0, 1, 2, 3, 4, 5, 6, 7, 24, 25, 26, 27, 28, 29, 30, 31); \
    a = SHUF16(SHUF16((V)[0], (V)[1], 3, 7, 11, 15, 19, 23, 27, 31, 0, 0, 0, 0, 0, 0, 0, 0), \
                    SHUF16((V)[2], (V)[3], 0, 0, 0, 0, 0, 0, 0, 0, 3, 7, 11, 15, 19, 23, 27, 31), \
                    0, 1, 2, 3, 4, 5, 6, 7, 24, 25, 26, 27, 28, 29, 30, 31); \
    } while (0)
#elif IN_CH == 3
#define LOAD_PACK(V) DEINTERLEAVE3((V)[0], (V)[1], (V)[2], c0, c1, c2)
#elif IN_CH == 2
#define LOAD_PACK(V) do { \
    c0 = SHUF16((V)[0], (V)[1], 0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30); \
    a = SHUF16((V)[0], (V)[1], 1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31); \
    } while (0)
#elif IN_CH == 1
#define LOAD_PACK(V) do { c0 = (V)[0]; } while (0)
#endif

/* PUT(V, k, value): V[k] = value (one place to change how packs are stored; non-temporal stores were
 * tried on PoCL and measured no faster at 1080p). */
#define PUT(V, k, value) ((V)[k] = (value))

#if OUT_CH == 4
#define STORE_PACK(V) do { \
    PUT(V, 0, INTERLEAVE4(c0, c1, c2, a, 0)); PUT(V, 1, INTERLEAVE4(c0, c1, c2, a, 1)); \
    PUT(V, 2, INTERLEAVE4(c0, c1, c2, a, 2)); PUT(V, 3, INTERLEAVE4(c0, c1, c2, a, 3)); \
    } while (0)
#elif OUT_CH == 3
#define STORE_PACK(V) do { \
    PUT(V, 0, SHUF16(SHUF16(c0, c1, 0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 4, 20, 0, 5), c2, \
                    0, 1, 16, 3, 4, 17, 6, 7, 18, 9, 10, 19, 12, 13, 20, 15)); \
    PUT(V, 1, SHUF16(SHUF16(c0, c1, 21, 0, 6, 22, 0, 7, 23, 0, 8, 24, 0, 9, 25, 0, 10, 26), c2, \
                    0, 21, 2, 3, 22, 5, 6, 23, 8, 9, 24, 11, 12, 25, 14, 15)); \
    PUT(V, 2, SHUF16(SHUF16(c0, c1, 0, 11, 27, 0, 12, 28, 0, 13, 29, 0, 14, 30, 0, 15, 31, 0), c2, \
                    26, 1, 2, 27, 4, 5, 28, 7, 8, 29, 10, 11, 30, 13, 14, 31)); \
    } while (0)
#elif OUT_CH == 2
#define STORE_PACK(V) do { \
    PUT(V, 0, SHUF16(c0, a, 0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23)); \
    PUT(V, 1, SHUF16(c0, a, 8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31)); \
    } while (0)
#elif OUT_CH == 1
#define STORE_PACK(V) do { PUT(V, 0, c0); } while (0)
#endif

PACKED_KERNEL void convert_fast(__global const float *restrict src, __global float *restrict dst, const int n_pixels,
                           const float exposure_scale,
                           const float gamma, const float inv_gamma,
                           const float log_low, const float log_span, const float log_inv_span,
                           const float log_x0, const float log_slope, const float log_inv_slope)
{
    /* work-item g converts packs PACKS_PER_ITEM g .. PACKS_PER_ITEM g + PACKS_PER_ITEM - 1 */
    for (int k_pack = 0; k_pack < PACKS_PER_ITEM; ++k_pack) {
        const int p0 = 16 * (PACKS_PER_ITEM * (int)get_global_id(0) + k_pack);
        if (p0 >= n_pixels)
            return;
        const int count = n_pixels - p0 < 16 ? n_pixels - p0 : 16;
#if HAS_PREFETCH
        if (p0 + COLOUR_PREFETCH < n_pixels) {           /* the pack COLOUR_PREFETCH pixels ahead */
            __global const float *ahead = src + (size_t)IN_CH * (p0 + COLOUR_PREFETCH);
            __global float *ahead_out = dst + (size_t)OUT_CH * (p0 + COLOUR_PREFETCH);
            for (int k = 0; k < IN_CH; ++k)
                __builtin_prefetch(ahead + 16 * k);
            for (int k = 0; k < OUT_CH; ++k)
                __builtin_prefetch(ahead_out + 16 * k, 1);     /* for writing: no read-for-ownership stall */
        }
#endif
        float16 c0 = 0.0f, c1 = 0.0f, c2 = 0.0f, a = 0.0f;
        (void)a;

        if (count == 16) {
            __global const float16_u *in = (__global const float16_u *)(src + (size_t)IN_CH * p0);
            LOAD_PACK(in);
        } else {
            float16 part[IN_CH];
            float *flat = (float *)part;
            for (int k = 0; k < 16 * IN_CH; ++k)
                flat[k] = k < IN_CH * count ? src[(size_t)IN_CH * p0 + k] : 0.0f;
            LOAD_PACK(part);
        }
#if IN_CH <= 2
        c1 = c0; c2 = c0;          /* one-channel input is grey */
#endif

        decode16_rgb(&c0, &c1, &c2, gamma, log_low, log_span, log_inv_slope);
        c0 *= exposure_scale; c1 *= exposure_scale; c2 *= exposure_scale;
        encode16_rgb(&c0, &c1, &c2, inv_gamma, log_low, log_inv_span, log_x0, log_slope);

        if (count == 16) {
            __global float16_u *out = (__global float16_u *)(dst + (size_t)OUT_CH * p0);
            STORE_PACK(out);
        } else {
            float16 part[OUT_CH];
            const float *flat = (const float *)part;
            STORE_PACK(part);
            for (int k = 0; k < OUT_CH * count; ++k)
                dst[(size_t)OUT_CH * p0 + k] = flat[k];
        }
    }
}
