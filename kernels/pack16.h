/* pack16.h: moving 16 pixels between memory and float16 registers, for the kernels that work on
 * packs of 16 pixels (colour_fast.cl, shade_fast.cl, gbuffer.cl).
 *
 * Provides:
 *   FAST_PACK                 16, the pixels of a pack (one float16 lane each)
 *   float16_u                 clang: a float16 that may sit at any float-aligned address (unaligned
 *                             vector moves, no slower when aligned); elsewhere plain float16
 *   LOAD16U(p), STORE16U(v, p)  16 consecutive floats at any float-aligned address p (clang: one
 *                             unaligned vector move; elsewhere vload16 / vstore16)
 *   SHUF16(a, b, i0, .., i15) lanes of the 32-lane concatenation (a, b): OpenCL's shuffle2
 *   DEINTERLEAVE3(v0, v1, v2, c0, c1, c2)   16 interleaved 3-channel pixels (48 floats in three
 *                             float16) -> one float16 per channel
 *   INTERLEAVE4(c0, c1, c2, c3, k)  float16 number k (0..3) of 16 interleaved 4-channel pixels
 *   STORE16_FIRST(v, p, count)  lanes 0 .. count - 1 (count 1..16) of v to p[0 .. count - 1]: a full
 *                             pack is one STORE16U, a short one (the last of a row) lane by lane
 * Why: buffers made with CL_MEM_USE_HOST_PTR keep the host array's address, which NumPy aligns to
 * 16 bytes only (aligned float16 loads crashed there). Clang's __builtin_shufflevector becomes one
 * permute instruction (vpermt2ps) per SHUF16, where shuffle2 or a vector literal of swizzles was
 * lowered piece by piece (3x the instructions). shade_fast.cl used to gather its lanes with vector
 * literals: PoCL's LLVM turned the interleaved G-buffer read into gathers and the RGBA store into
 * ymm pieces; with DEINTERLEAVE3 and INTERLEAVE4 the 1080p 16-point-light case shades 1.12x (Blinn)
 * / 1.13x (Phong) faster from interleaved passes (what gbuffer.py gives for files) and 1.04x from
 * planar ones (PoCL 3.0, 2-core Xeon, 21 alternating rounds).
 * Index tables: channel k of pixel j sits at float CH*j + k, i.e. lane (CH*j + k) % 16 of vector
 * (CH*j + k) / 16.
 */
#ifndef PHONG_PACK16_H
#define PHONG_PACK16_H

#define FAST_PACK 16    /* pixels of one row per pack (and per work-item of shade_fast.cl and gbuffer.cl) */

#if defined(__clang__)
typedef float16 float16_u __attribute__((aligned(4)));
#define LOAD16U(p) (*(__global const float16_u *)(p))
#define STORE16U(v, p) (*(__global float16_u *)(p) = (v))
#define SHUF16(a, b, ...) __builtin_shufflevector((a), (b), __VA_ARGS__)
#else
typedef float16 float16_u;
#define LOAD16U(p) vload16(0, (p))
#define STORE16U(v, p) vstore16((v), 0, (p))
#define SHUF16(a, b, ...) shuffle2((a), (b), (uint16)(__VA_ARGS__))
#endif

#define DEINTERLEAVE3(v0, v1, v2, c0, c1, c2) do { \
    (c0) = SHUF16(SHUF16((v0), (v1), 0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30, 0, 0, 0, 0, 0), (v2), \
                  0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 17, 20, 23, 26, 29); \
    (c1) = SHUF16(SHUF16((v0), (v1), 1, 4, 7, 10, 13, 16, 19, 22, 25, 28, 31, 0, 0, 0, 0, 0), (v2), \
                  0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 18, 21, 24, 27, 30); \
    (c2) = SHUF16(SHUF16((v0), (v1), 2, 5, 8, 11, 14, 17, 20, 23, 26, 29, 0, 0, 0, 0, 0, 0), (v2), \
                  0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 16, 19, 22, 25, 28, 31); \
    } while (0)

#define STORE16_FIRST(v, p, count)                                                    \
    do {                                                                              \
        __global float *p16_ = (p);                                                   \
        const float16 v16_ = (v);                                                     \
        const int n16_ = (count);                                                     \
        if (n16_ == 16) {                                                             \
            STORE16U(v16_, p16_);                                                     \
        } else {                                                                      \
            if (0 < n16_) p16_[0] = v16_.s0;    if (1 < n16_) p16_[1] = v16_.s1;      \
            if (2 < n16_) p16_[2] = v16_.s2;    if (3 < n16_) p16_[3] = v16_.s3;      \
            if (4 < n16_) p16_[4] = v16_.s4;    if (5 < n16_) p16_[5] = v16_.s5;      \
            if (6 < n16_) p16_[6] = v16_.s6;    if (7 < n16_) p16_[7] = v16_.s7;      \
            if (8 < n16_) p16_[8] = v16_.s8;    if (9 < n16_) p16_[9] = v16_.s9;      \
            if (10 < n16_) p16_[10] = v16_.sa;  if (11 < n16_) p16_[11] = v16_.sb;    \
            if (12 < n16_) p16_[12] = v16_.sc;  if (13 < n16_) p16_[13] = v16_.sd;    \
            if (14 < n16_) p16_[14] = v16_.se;  if (15 < n16_) p16_[15] = v16_.sf;    \
        }                                                                             \
    } while (0)

/* pixels 4k .. 4k + 3: (c0, c1) pairs into lanes 0-1 of each pixel, (c2, c3) into lanes 2-3 */
#define INTERLEAVE4(c0, c1, c2, c3, k) \
    SHUF16(SHUF16((c0), (c1), 4 * (k), 16 + 4 * (k), 0, 0, 4 * (k) + 1, 17 + 4 * (k), 0, 0, \
                  4 * (k) + 2, 18 + 4 * (k), 0, 0, 4 * (k) + 3, 19 + 4 * (k), 0, 0), \
           SHUF16((c2), (c3), 0, 0, 4 * (k), 16 + 4 * (k), 0, 0, 4 * (k) + 1, 17 + 4 * (k), 0, 0, \
                  4 * (k) + 2, 18 + 4 * (k), 0, 0, 4 * (k) + 3, 19 + 4 * (k)), \
           0, 1, 18, 19, 4, 5, 22, 23, 8, 9, 26, 27, 12, 13, 30, 31)

#endif
