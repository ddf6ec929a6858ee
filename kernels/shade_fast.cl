/* shade_fast.cl: the fast path of Phong / Blinn-Phong shading (same model as shade.cl).
 *
 * Provides three kernels:
 *   shade_fast   one work-item shades FAST_PACK (16) consecutive pixels of a row as float16 lanes;
 *                with -DCULLED it reads each 16x16 tile's list of point, spot, Warn and goniometric
 *                lights (from cull_tiles) instead of looping over every light.
 *   pack_bounds  one work-item per pack: the bounding box of its surface points P (for cull_tiles);
 *   cull_tiles   one work-item per 16x16 tile: the union of its packs' boxes, and
 *                the point/spot/Warn/goniometric lights whose range sphere meets that box (a
 *                conservative test: a light left out cannot reach any pixel of the tile).
 *   I = emission + ka*Ia + sum_l att_l * spot_l * I_l * [kd*max(N.L,0) + ks*S_l], then fog,
 *   spot_l = 1 (point), cone * cos^a (spot), cone * flaps * cos^c (Warn), table candela(gamma, C)
 *   (goniometric: bilinear in the light's measured table, as goniometric.h),
 *   S_l = (N.H)^ns (Blinn) or (V.R)^ns (Phong), 0 where N.L <= 0.
 *
 * Why it is written this way: explicit float16 vectors and plain x*a+b (FP_CONTRACT gives FMAs) are
 * what PoCL turns into full-width AVX-512 code; no built-in function is called anywhere on the hot
 * path (see fast_math.h for why and for the error bounds); on x86 CPUs each work-item prefetches the
 * lines of the pack PREFETCH_AHEAD packs on. Blinn uses (N.H)^ns = (c^2)^(ns/2) with
 * c^2 = (N.h)^2 / |h|^2, both from the vector h = L + V (see spec_lv), no normalised H; Phong uses
 * V.R = L.R_V with R_V = 2 (N.V) N - V formed once per pixel. Packs where no lane is lit by a light skip it (lights behind the surface,
 * out of range, outside the cone or a Warn light's flaps); packs where no lane's specular term can
 * reach 2^-24 skip the pow (material threshold, host-computed). Background packs exit at once. A pack of one material whose
 * exponent is an integer up to 256 (ns, Blinn ns/2: the usual case) raises to it by repeated
 * squaring (pow_int_fast, 1.4-1.5x faster kernel than exp2/log2 at ns 32; -DFAST_POW_EXP2_ONLY
 * turns it off for comparisons).
 *
 * Build-time options (-D), chosen by host/phongcl/fast.py: SPECULAR_PHONG, VIEWER_INFINITE,
 * HAS_ALBEDO, HAS_SPECULAR, HAS_MATID, WRITE_AOVS (as shade.cl), CULLED (use the tile lists), GONIOMETRIC
 * (the scene has goniometric lights: their loop), ATT_NO_LINEAR (no
 * point light has a linear attenuation term a1: one reciprocal fewer per Phong point light), OUTPUT_SPACE
 * (convert to a colour space at the store, colour_output.h: out holds OUTPUT_CH floats per pixel).
 *
 * Layout: P, N, albedo and specular are the G-buffer's own (H, W, 3) float32 arrays, interleaved or
 * planar as they are in memory (FastParams.stride_*; no host-side re-layout; a full pack of interleaved
 * pixels is three vector loads and pack16.h's permutes); matid (H, W) int32; out (H, W, 4) RGBA float32
 * (a full pack: four permuted vector stores); goniometric tables: FastGoniometric (shade_fast.h);
 * WRITE_AOVS: aovs, 9 float planes aov_plane floats apart
 * (ambient + emission, kd D, ks S; pixel p at plane + p). A band is rows [row0, row0 + rows) of these buffers.
 * A background pixel has N = (0, 0, 0). Nothing relies on inf or NaN.
 */
#pragma OPENCL FP_CONTRACT ON

#include "phong_types.h"
#include "shade_fast.h"
#include "fast_math.h"
#include "pack16.h"
#define OUTPUT_PARAMS prm            /* colour_output.h's run-time constants: in this kernel's params */
#include "colour_output.h"

/* Per-lane code without private arrays (PoCL copies a private array once per work-item of the
 * group and keeps it in memory): M(c, k) is expanded for every lane, c its component letter
 * (v.s##c) and k its index. */
#define FOR_LANES(M) M(0, 0) M(1, 1) M(2, 2) M(3, 3) M(4, 4) M(5, 5) M(6, 6) M(7, 7) \
                     M(8, 8) M(9, 9) M(a, 10) M(b, 11) M(c, 12) M(d, 13) M(e, 14) M(f, 15)
#define VEC_OF_LANES(E) ((float16)(E(0, 0), E(1, 1), E(2, 2), E(3, 3), E(4, 4), E(5, 5), E(6, 6), E(7, 7), \
                                   E(8, 8), E(9, 9), E(a, 10), E(b, 11), E(c, 12), E(d, 13), E(e, 14), E(f, 15)))
#define LANE_INDEX (int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)

/* x, y, z of `count` (1..16) pixels from pixel p0 of an xyz source: planar (three planes `stride`
 * floats apart) or, stride 0, interleaved; a short pack repeats its last pixel so that nothing past
 * the band is read. */
FAST_INLINE void load_xyz(__global const float *src, int stride, int p0, int count, float16 *x, float16 *y, float16 *z)
{
    if (stride != 0) {
        if (count == FAST_PACK) {
            __global const float *q = src + p0;
            *x = LOAD16U(q);
            *y = LOAD16U(q + stride);
            *z = LOAD16U(q + 2 * stride);
        } else {
            const int16 idx = p0 + (LANE_INDEX < count ? LANE_INDEX : (int16)(count - 1));
#define PLANE_X(c, k) src[idx.s##c]
#define PLANE_Y(c, k) src[idx.s##c + stride]
#define PLANE_Z(c, k) src[idx.s##c + 2 * stride]
            *x = VEC_OF_LANES(PLANE_X);
            *y = VEC_OF_LANES(PLANE_Y);
            *z = VEC_OF_LANES(PLANE_Z);
#undef PLANE_X
#undef PLANE_Y
#undef PLANE_Z
        }
        return;
    }
    if (count == FAST_PACK) {
        __global const float *q = src + 3 * p0;
        DEINTERLEAVE3(LOAD16U(q), LOAD16U(q + 16), LOAD16U(q + 32), *x, *y, *z);
        return;
    }
    const int16 idx = 3 * (p0 + (LANE_INDEX < count ? LANE_INDEX : (int16)(count - 1)));
#define TAIL_X(c, k) src[idx.s##c]
#define TAIL_Y(c, k) src[idx.s##c + 1]
#define TAIL_Z(c, k) src[idx.s##c + 2]
    *x = VEC_OF_LANES(TAIL_X);
    *y = VEC_OF_LANES(TAIL_Y);
    *z = VEC_OF_LANES(TAIL_Z);
#undef TAIL_X
#undef TAIL_Y
#undef TAIL_Z
}

/* Software prefetch, on x86 CPUs (the FAST_MATH_AVX paths: clang's __builtin_prefetch, reached
 * through size_t as gather16 is; prefetches never fault, so a pack past the band's end is harmless):
 * the lines that the work-item PREFETCH_AHEAD packs on will read (P, N, matid, albedo, specular) and
 * write (out, for writing). Why: the pack's first loads and its stores stalled on memory (perf: ~10%
 * of the kernel's samples on them), which the hardware prefetcher did not hide; 1080p Blinn 1.01x,
 * Phong 1.06x, 4K 1.04x / 1.08x (alternating rounds; bench/RESULTS.md, tenth session). Elsewhere, nothing. */
#define PREFETCH_AHEAD 4
#if FAST_MATH != FAST_MATH_PORTABLE
#define PREFETCH_LINE(ptr, write) __builtin_prefetch((const void *)(size_t)(ptr), write, 3)
FAST_INLINE void prefetch_xyz(__global const float *src, int stride, int p)
{
    if (stride != 0) {                             /* planar: 16 floats of each plane */
        PREFETCH_LINE(src + p, 0); PREFETCH_LINE(src + p + stride, 0); PREFETCH_LINE(src + p + 2 * stride, 0);
    } else {                                       /* interleaved: 48 floats */
        PREFETCH_LINE(src + 3 * p, 0); PREFETCH_LINE(src + 3 * p + 16, 0); PREFETCH_LINE(src + 3 * p + 32, 0);
    }
}
#define PREFETCH_OUT(ptr) do { for (int i_ = 0; i_ < OUTPUT_CH * FAST_PACK; i_ += 16) PREFETCH_LINE((ptr) + i_, 1); } while (0)
#else
#define PREFETCH_LINE(ptr, write) ((void)0)
#define prefetch_xyz(src, stride, p) ((void)0)
#define PREFETCH_OUT(ptr) ((void)0)
#endif

/* The pack of this work-item, as statements of a kernel whose FastParams is prm: gx its pack in the
 * row, y its row in the band, x0 its first pixel's column, count its pixels (1..16: a row's last pack
 * may be short) and p0 its first pixel's index in the buffers. Work-items past the band's rows or the
 * row's end return. */
#define PACK_OF_WORK_ITEM()                                                          \
    const int gx = get_global_id(0), y = get_global_id(1);                           \
    const int width = prm->width;                                                    \
    const int x0 = gx * FAST_PACK;                                                   \
    if (y >= prm->rows || x0 >= width)                                               \
        return;                                                                      \
    const int count = width - x0 < FAST_PACK ? width - x0 : FAST_PACK;               \
    const int p0 = (prm->row0 + y) * width + x0;

FAST_INLINE float hmin16(float16 v)
{
    float8 a = v.lo < v.hi ? v.lo : v.hi;
    float4 b = a.lo < a.hi ? a.lo : a.hi;
    float2 c = b.lo < b.hi ? b.lo : b.hi;
    return c.x < c.y ? c.x : c.y;
}

FAST_INLINE float hmax16(float16 v)
{
    float8 a = v.lo > v.hi ? v.lo : v.hi;
    float4 b = a.lo > a.hi ? a.lo : a.hi;
    float2 c = b.lo > b.hi ? b.lo : b.hi;
    return c.x > c.y ? c.x : c.y;
}

/* Early exits of a pack: skip a light no lane sees. -DFAST_NO_SKIP turns them off (benchmarks: the
 * same kernel shading every light at every pixel). */
#ifdef FAST_NO_SKIP
#define SKIP_IF_NONE(mask) ((void)0)
#define SKIP_LIGHTS_IF_NONE(mask) ((void)0)
#define SPECULAR_MAY_SHOW(mask) 1
#else
#define SKIP_IF_NONE(mask) if (!any16(mask)) continue
#define SKIP_LIGHTS_IF_NONE(mask) if (!any16(mask)) break   /* POINT_LIGHTS' do-while: these lights */
#define SPECULAR_MAY_SHOW(mask) any16(mask)
#endif

/* Specular term times `scale` (the light's attenuation) of the lanes in `lit`, 0 elsewhere and where
 * it is below 2^-24 (`skip` from the material: c^2 < skip for Blinn, c < skip for Phong).
 * `exponent` is applied to the base; `int_exponent` is the same as an integer when every lane has
 * it and it is in 1..FAST_POW_INT_MAX (then repeated squaring, far cheaper), else 0. The select comes
 * last: the other lanes' values are dropped, not multiplied by 0. */
FAST_INLINE float16 specular_term(int16 lit, float16 base, float16 skip, float16 exponent, int int_exponent,
                                  float16 scale)
{
    const int16 on = lit & (base > skip);
#ifndef FAST_NO_SKIP
    if (!any16(on))
        return 0.0f;
#endif
#ifndef FAST_POW_EXP2_ONLY
    if (int_exponent)
        return on ? pow_int_fast(base, int_exponent) * scale : 0.0f;
#endif
    return on ? pow_fast(base, exponent) * scale : 0.0f;
}

/* What the specular base needs of L besides N.L, for L = (lx, ly, lz) s (unit up to rounding: s = 1/d
 * for a positional light, 1 for a directional one) and the pixel's specular vector W = (wx, wy, wz).
 * Phong: W = R_V = 2 (N.V) N - V, V mirrored about N (formed once per pixel), and the result is the
 * base itself, L.R_V = V.R (*ndoth unused): R = 2 (N.L) N - L, the mirrored L, is never formed, and
 * per light that is one dot product instead of 2 (N.L)(N.V) - L.V, one multiply fewer.
 * Blinn: W = V, and the result is |h|^2 and *ndoth = N.h for h = L + V, both from the vector h itself:
 * - |h|^2 not as 2 + 2 L.V: that form takes |L| = |V| = 1, and where L is near -V (a rim light
 *   behind the surface) the few roundings by which they are not cancel against the 2 into a large
 *   relative error of |h|^2, which x^ns then multiplies by ns: with the Blender scene's rim light at
 *   ns = 500, 1.4e-4 of the image that way, 2.9e-5 this way, 1.2e-5 with N.h below (tests/test_fast.py);
 * - N.h not as N.L + N.V: near L = -V that sum cancels independently of |h|^2, and c^2 = (N.h)^2/|h|^2
 *   came out far above 1 (x^16 = 3.4e8 for L = -V exactly); from the same rounded h it stays <= 1 up
 *   to a few roundings (Cauchy-Schwarz). Two instructions more per light, off the dependency chain.
 * |h|^2 carries + 1e-10 (on its first FMA, free): never 0, so the shared reciprocal below needs no
 * clamp and L = -V exactly keeps its attenuation; where |h| < ~1e-5 (L within ~1e-5 rad of -V) h is
 * a few roundings of L and V pointing anywhere, and the highlight fades out instead of following it
 * (the reference: no highlight where L = -V); above |h|^2 = 1e-4 c^2 changes by < 1e-6 relative
 * (the rim-light test above: no change). */
FAST_INLINE float16 spec_lv(float16 lx, float16 ly, float16 lz, float16 s, float16 wx, float16 wy, float16 wz,
                            float16 nx, float16 ny, float16 nz, float16 *ndoth)
{
#ifdef SPECULAR_PHONG
    *ndoth = 0.0f;
    return (wx * lx + wy * ly + wz * lz) * s;
#else
    const float16 hx = lx * s + wx, hy = ly * s + wy, hz = lz * s + wz;
    *ndoth = nx * hx + ny * hy + nz * hz;
    return hz * hz + (hy * hy + (hx * hx + 1e-10f));
#endif
}

/* |L|^2 + 1e-30 for the vector L to a light (the 1e-30 rides on the first FMA): never 0, so
 * rsqrt_fast_pos needs no clamp. The 1e-30 changes |L|^2 only where it is below ~1e-23 (a light
 * within ~3e-12 of the point), where it is what keeps 1/d finite. */
FAST_INLINE float16 dist2(float16 lx, float16 ly, float16 lz)
{
    return lz * lz + (ly * ly + (lx * lx + 1e-30f));
}

/* Blinn: base c^2 = (N.h)^2 / |h|^2 for h = L + V, with lv = |h|^2 and ndoth = N.h from spec_lv; the
 * caller's exponent is ns/2. Phong: spec_lv's lv is the base V.R. */
FAST_INLINE float16 spec_base(float16 lv, float16 ndoth)
{
#ifdef SPECULAR_PHONG
    return lv;
#else
    const float16 c2 = ndoth * ndoth * recip_fast_pos(lv);   /* lv >= 1e-10 (spec_lv) */
    return ndoth > 0.0f ? c2 : 0.0f;
#endif
}

/* The specular base of a point/spot light (lv as for spec_base) and its attenuation 1/att_den,
 * sharing one reciprocal for Blinn (1/(att_den |L+V|^2) gives both 1/att_den and 1/|L+V|^2; its
 * + 1e-30 keeps it finite for any att_den >= 0 and costs nothing: the multiply becomes an FMA; with
 * the host's attenuation scaled to a largest coefficient of 1 it stays below 1e-7 of the product
 * but for points within ~1e-6 of a light). */
FAST_INLINE float16 spec_base_att(float16 lv, float16 ndoth, float16 att_den, float16 *att)
{
#ifdef SPECULAR_PHONG
    *att = recip_fast(att_den);
    return lv;
#else
    const float16 q = recip_fast_pos(att_den * lv + 1e-30f);
    *att = lv * q;
    return ndoth > 0.0f ? ndoth * ndoth * (att_den * q) : 0.0f;
#endif
}

/* Attenuated contribution of one point or spot light at distance^2 d2 (vector Lv to the light). */
/* Warn flap window along one frame axis, soft edges: smoothstep ramps 1/inv_soft wide inside [lo, hi]
 * (the host keeps lo, hi within +-1e18 and inv_soft <= 1e18, so the products stay finite). */
FAST_INLINE float16 flap_window(float16 q, float lo, float hi, float inv_soft)
{
    float16 a = (q - lo) * inv_soft, b = (hi - q) * inv_soft;
    a = a < 0.0f ? 0.0f : (a > 1.0f ? 1.0f : a);
    b = b < 0.0f ? 0.0f : (b > 1.0f ? 1.0f : b);
    return a * a * (3.0f - 2.0f * a) * (b * b * (3.0f - 2.0f * b));
}

/* The cell coordinate x (>= 0, up to n_cells) split into a cell index in 0 .. n_cells - 1 and the
 * fraction t in [0, 1] within it. The index is floor(x) or, where x is an integer, possibly x - 1
 * with t = 1 (round to nearest of x - 1/2): the same point either way. */
FAST_INLINE int16 cell_of(float16 x, int n_cells, float16 *t)
{
    int16 k = round_to_int16(x - 0.5f);
    k = k < 0 ? 0 : (k > n_cells - 1 ? (int16)(n_cells - 1) : k);
    *t = x - int16_to_float16(k);
    return k;
}

#if FAST_MATH == FAST_MATH_AVX512
/* t[idx] of 16 lanes by one vgatherdps. Clang's builtin takes a generic pointer, reached through
 * size_t: valid where __global and private memory share one address space, as on CPU devices
 * (the only ones that define __AVX512F__). */
FAST_INLINE float16 gather16(__global const float *t, int16 idx)
{
    fast_ibits16 index;
    fast_bits16 zero, out;
    index.v = idx; zero.v = 0.0f;
    out.x = __builtin_ia32_gathersiv16sf(zero.x, (const void *)(size_t)t, index.x, (unsigned short)0xffff, 4);
    return out.v;
}
#endif

/* The candela of goniometric light g toward angles gamma (to the axis) and C (from C0 toward C90), both
 * radians, C in [0, 2 pi]: bilinear between the four samples around (gamma, C), 0 outside the vertical
 * range, as goniometric.h (kernels/shade.cl) and phongcl.reference.bilinear_candela. The host has put
 * the table on an even grid of both angles that keeps every angle of the file (phongcl.ies.even_grid:
 * bilinear values at the added angles, so the interpolant is the file's), so a cell is found by one
 * multiply, and stores each cell's four corners together (FastGoniometric). A pack within two
 * consecutive cells reads them once; any other reads per lane: with AVX-512 four gathers (one per
 * corner), elsewhere one 16-byte load per lane (OpenCL C has no gather). These are the only
 * per-lane loads of the light loops. */
#define CORNERS_LANE(c, k) const float4 q##c = quads[cell.s##c];
#define CORNER(m) ((float16)(q0.m, q1.m, q2.m, q3.m, q4.m, q5.m, q6.m, q7.m, \
                             q8.m, q9.m, qa.m, qb.m, qc.m, qd.m, qe.m, qf.m))
FAST_INLINE float16 goniometric_candela16(__global const float4 *quads, __global const FastGoniometric *g,
                                          float16 gamma, float16 c)
{
    const int nv = g->n_vertical_cells, nh = g->n_horizontal_cells;
    float16 x = (gamma - g->vertical.x) * g->vertical.z, y = (c - g->horizontal.x) * g->horizontal.z;
    x = x > 0.0f ? (x < (float)nv ? x : (float)nv) : 0.0f;
    y = y > 0.0f ? (y < (float)nh ? y : (float)nh) : 0.0f;
    float16 tv, th;
    const int16 cell = cell_of(y, nh, &th) * nv + cell_of(x, nv, &tv) + g->table;
    float16 c00, c01, c10, c11;
    /* Neighbouring pixels mostly fall in one cell, or in two consecutive cells of one C row: then
     * the pack reads those cells once and picks per lane (1.22-1.31x the per-lane reads below,
     * alternating rounds, bench/RESULTS.md; the same test with a 2x2 block of cells was 1.09x: the
     * selects cost more than the reads they save). Lanes 0 and 15 give the first cell; a pack whose lanes do
     * not all fit reads per lane. */
    const int first = cell.s0 < cell.sf ? cell.s0 : cell.sf;
    const int16 second = cell == first + 1;
    if (all16((cell == first) | second)) {
        const int last = g->table + nv * nh - 1;          /* first + 1 may lie past the light's table */
        const float4 lower = quads[first], upper = quads[first < last ? first + 1 : first];
        c00 = second ? upper.x : lower.x; c01 = second ? upper.y : lower.y;
        c10 = second ? upper.z : lower.z; c11 = second ? upper.w : lower.w;
    } else {
#if FAST_MATH == FAST_MATH_AVX512
        /* four gathers, one per corner: 1.16x the 16-byte loads and their transposes below (1080p,
         * 16 lights, 15 alternating rounds) */
        __global const float *corners = (__global const float *)quads;
        const int16 at = 4 * cell;
        c00 = gather16(corners, at); c01 = gather16(corners, at + 1);
        c10 = gather16(corners, at + 2); c11 = gather16(corners, at + 3);
#else
        FOR_LANES(CORNERS_LANE)
        c00 = CORNER(x); c01 = CORNER(y); c10 = CORNER(z); c11 = CORNER(w);
#endif
    }
    const float16 lo = (c01 - c00) * tv + c00, hi = (c11 - c10) * tv + c10;
    const float16 value = (hi - lo) * th + lo;
    return ((gamma >= g->vertical.x) & (gamma <= g->vertical.y)) ? value : 0.0f;
}
#undef CORNERS_LANE
#undef CORNER

#define ACCUMULATE(I, fd, fs)                          \
    do {                                               \
        dr += (fd) * (I).x; dg += (fd) * (I).y; db += (fd) * (I).z; \
        sr += (fs) * (I).x; sg += (fs) * (I).y; sb += (fs) * (I).z; \
    } while (0)

/* Point lights, written once as steps of light k (every name carries the suffix k; lt##k is its
 * FastLight) and expanded by POINT_LIGHTS for two lights side by side (TWO_LIGHTS: each step for
 * light 0, then for light 1) or for one. Why two: the chain of one light's dependent operations
 * (d^2, rsqrt, h, |h|^2, the shared reciprocal, the squarings: ~100 cycles) is far longer than the
 * ~22 cycles its instructions need on the two vector ports, and the out-of-order core cannot look
 * far enough ahead to overlap the next light's chain (llvm-mca: 45.7 cycles per light); written
 * interleaved, two independent chains are in flight. 1080p, 16 point lights, 21 alternating rounds
 * against one light at a time: Blinn 1.06x, Phong 1.04x (planar passes; 1.06x / 0.99x interleaved);
 * three at a time measured 1.00x / 0.94x against two, four at a time spilled registers (1.05x /
 * 0.97x against one). Left to LLVM, two lights written one after the other were not interleaved.
 * The skips are per pair: a light no lane sees is computed and masked when the other one is seen
 * (spot lights in pairs ran 0.87x for that reason: a cone lights few packs). */
#define TWO_LIGHTS(STEP) STEP(0) STEP(1)
#define ONE_LIGHT(STEP) STEP(0)
#define LIT_IN_TWO(v) (v##0 | v##1)
#define LIT_IN_ONE(v) (v##0)

#define PT_GEOMETRY(k) \
    const float16 lx##k = lt##k->position.x - px, ly##k = lt##k->position.y - py, lz##k = lt##k->position.z - pz; \
    const float16 d2##k = dist2(lx##k, ly##k, lz##k); \
    const float16 ndl##k = nx * lx##k + ny * ly##k + nz * lz##k;        /* N.L times d */ \
    const int16 lit##k = surface & (ndl##k > 0.0f) & (d2##k <= lt##k->position.w);
#if defined(ATT_NO_LINEAR) && defined(SPECULAR_PHONG)
/* a1 = 0: att_den = a0 + a2 d^2 needs no d, so one rsqrt gives r = 1/(d att_den) and with it
 * 1/d = att_den r and att = 1/att_den = d2 (1/d) r (no reciprocal). That holds while dd = d2 att_den^2
 * (+ 1e-30, on its last FMA, for rsqrt_fast_pos) stays below float32's overflow: the host
 * (fast.phong_point_ranges) keeps each light's range within d att_den <= 1e18 where what lies beyond
 * is below 2^-24, and builds the general path otherwise (a light ~1e6 units off with a2 = 1 and
 * intensity 1e12 had come out 8x too bright, or NaN), so the cap at 1e36 only guards lanes out of
 * range. The host also scales each light's attenuation to a largest coefficient of 1 (its colour by
 * the same), so the 1e-30 stays below 1e-7 of dd wherever d att_den > 3e-12. Every light gets
 * base##k (V.R), scale##k (what the specular power is multiplied by: the attenuation) and fd##k. */
#define PT_STEP1(k) const float16 att_den##k = lt##k->attenuation.x + d2##k * lt##k->attenuation.z;
#define PT_STEP2(k) float16 dd##k = (d2##k * att_den##k) * att_den##k + 1e-30f; dd##k = dd##k < 1e36f ? dd##k : 1e36f;
#define PT_STEP3(k) const float16 r##k = rsqrt_fast_pos(dd##k);
#define PT_STEP4(k) const float16 inv_d##k = att_den##k * r##k;
#define PT_STEP5(k) const float16 base##k = (wx * lx##k + wy * ly##k + wz * lz##k) * inv_d##k;   /* L.R_V */
#define PT_STEP6(k) const float16 scale##k = d2##k * inv_d##k * r##k;
#define PT_STEP7(k) const float16 fd##k = lit##k ? ndl##k * r##k : 0.0f;
#else
#ifdef ATT_NO_LINEAR
#define PT_ATT_DEN(k) (lt##k->attenuation.x + d2##k * lt##k->attenuation.z)
#else
#define PT_ATT_DEN(k) (lt##k->attenuation.x + d##k * (lt##k->attenuation.y + d##k * lt##k->attenuation.z))
#endif
#define PT_STEP1(k) const float16 inv_d##k = rsqrt_fast_pos(d2##k);
#define PT_STEP2(k) const float16 d##k = d2##k * inv_d##k;
#define PT_STEP3(k) const float16 ndotl##k = ndl##k * inv_d##k;
#define PT_STEP4(k) float16 ndoth##k; \
    const float16 lv##k = spec_lv(lx##k, ly##k, lz##k, inv_d##k, wx, wy, wz, nx, ny, nz, &ndoth##k);
#define PT_STEP5(k) const float16 att_den##k = PT_ATT_DEN(k);
#define PT_STEP6(k) float16 scale##k; \
    const float16 base##k = spec_base_att(lv##k, ndoth##k, att_den##k, &scale##k);
#define PT_STEP7(k) const float16 fd##k = lit##k ? ndotl##k * scale##k : 0.0f;
#endif
/* The specular term as specular_term does it, the power of both lights at once. */
#define PT_ON(k) const int16 on##k = lit##k & (base##k > skip); float16 fs##k = 0.0f, power##k = base##k;
#define PT_POW_FAST(k) power##k = pow_fast(base##k, exponent);
#define PT_SPECULAR(k) fs##k = on##k ? power##k * scale##k : 0.0f;
#define PT_ACCUMULATE(k) ACCUMULATE(lt##k->color, fd##k, fs##k);

/* The body for lights lt0 (and lt1): EACH is TWO_LIGHTS or ONE_LIGHT, LIT_IN the matching "any of
 * them" mask, POW_INT the integer power of power0 (and power1) to int_exponent. */
#ifdef FAST_POW_EXP2_ONLY
#define PT_USE_POW_INT 0
#else
#define PT_USE_POW_INT int_exponent
#endif
#define POINT_LIGHTS(EACH, LIT_IN, POW_INT)                                          \
    do {                                                                             \
        EACH(PT_GEOMETRY)                                                            \
        SKIP_LIGHTS_IF_NONE(LIT_IN(lit));                                              \
        EACH(PT_STEP1) EACH(PT_STEP2) EACH(PT_STEP3) EACH(PT_STEP4) EACH(PT_STEP5)   \
        EACH(PT_STEP6) EACH(PT_STEP7)                                                \
        EACH(PT_ON)                                                                  \
        if (SPECULAR_MAY_SHOW(LIT_IN(on))) {                                         \
            if (PT_USE_POW_INT) {                                                    \
                POW_INT;                                                             \
            } else {                                                                 \
                EACH(PT_POW_FAST)                                                    \
            }                                                                        \
            EACH(PT_SPECULAR)                                                        \
        }                                                                            \
        EACH(PT_ACCUMULATE)                                                          \
    } while (0)

/* The parts that spot, Warn and goniometric lights share, on the names of their loops (lt, lx, ly, lz,
 * d2, ndl, inv_d, cos_axis, s, lit). LOCAL_LIGHT_START (statements of the loop body, not one
 * statement: it declares those names and may `continue`): the vector L d to the light, d^2, N.L d, the
 * lanes it may light (in front of the surface, within the range), skipped when none, and 1/d.
 * CONE_EDGE: s = the cone's smooth edge (1 for a hard one) and lit narrowed to the lanes inside the
 * cone. LOCAL_LIGHT_TAIL: s times the full attenuation 1/(a0 + a1 d + a2 d^2), both terms,
 * accumulated; CONE_LIGHT_TAIL does cos^a of the angle to the axis (Warn: cos^c) first, by repeated squaring
 * where a is an integer up to FAST_POW_INT_MAX (FastLight.cone.w, as the material's exponent). */
#define LOCAL_LIGHT_START()                                                          \
    const float16 lx = lt->position.x - px, ly = lt->position.y - py, lz = lt->position.z - pz; \
    const float16 d2 = dist2(lx, ly, lz);                                            \
    const float16 ndl = nx * lx + ny * ly + nz * lz;                                 \
    int16 lit = surface & (ndl > 0.0f) & (d2 <= lt->position.w);                     \
    SKIP_IF_NONE(lit);                                                               \
    const float16 inv_d = rsqrt_fast_pos(d2);
/* q_x, q_y of q = P - position = -(L d) in the frame of a Warn or goniometric light (x = y cross z,
 * y = fy, `up` made orthogonal to the axis, z = fz, the axis); as LOCAL_LIGHT_START, statements. */
#define LIGHT_FRAME_XY(fy, fz)                                                       \
    const float fxx = fy.y * fz.z - fy.z * fz.y, fxy = fy.z * fz.x - fy.x * fz.z,    \
                fxz = fy.x * fz.y - fy.y * fz.x;     /* frame x = y cross z (per light, scalar) */ \
    const float16 qx = -(lx * fxx + ly * fxy + lz * fxz);                            \
    const float16 qy = -(lx * fy.x + ly * fy.y + lz * fy.z);
#define CONE_EDGE()                                                                  \
    do {                                                                             \
        if (lt->cone.y == 0.0f) {                                 /* hard edge */    \
            s = 1.0f;                                                                \
            lit &= cos_axis >= lt->cone.x;                                           \
        } else {                                                                     \
            float16 t = (cos_axis - lt->cone.x) * lt->cone.y;                        \
            t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);                             \
            s = t * t * (3.0f - 2.0f * t);                                           \
            lit &= s > 0.0f;                                                         \
        }                                                                            \
    } while (0)
#define CONE_LIGHT_TAIL()                                                            \
    do {                                                                             \
        if (lt->cone.w != 0.0f)                   /* an integer exponent: squaring */ \
            s *= pow_int_fast(cos_axis > 0.0f ? cos_axis : 0.0f, (int)lt->cone.w);   \
        else if (lt->cone.z != 0.0f)                                                 \
            s *= pow_fast(cos_axis > 1e-30f ? cos_axis : 1e-30f, (float16)lt->cone.z); \
        LOCAL_LIGHT_TAIL();                                                          \
    } while (0)
#define LOCAL_LIGHT_TAIL()                                                           \
    do {                                                                             \
        const float16 d = d2 * inv_d;                                                \
        const float16 ndotl = ndl * inv_d;                                           \
        float16 ndoth;                                                               \
        const float16 lv = spec_lv(lx, ly, lz, inv_d, wx, wy, wz, nx, ny, nz, &ndoth); \
        float16 att;                                                                 \
        const float16 base = spec_base_att(lv, ndoth,                                \
            lt->attenuation.x + d * (lt->attenuation.y + d * lt->attenuation.z), &att); \
        att *= s;                                                                    \
        const float16 fs = specular_term(lit, base, skip, exponent, int_exponent, att); \
        const float16 fd = lit ? ndotl * att : 0.0f;                                 \
        ACCUMULATE(lt->color, fd, fs);                                               \
    } while (0)

PACKED_KERNEL void shade_fast(__constant FastParams *prm,
                         __constant FastLight *lights,
                         __constant FastMaterial *materials,
                         __global const float *P,          /* band rows x width x 3 */
                         __global const float *N,
                         __global const float *albedo,     /* HAS_ALBEDO, else unused */
                         __global const float *spec_plane, /* HAS_SPECULAR, else unused */
                         __global const int *matid,        /* HAS_MATID, else unused */
                         __global const int *tile_counts,  /* CULLED: per tile (all, point, point + spot,
                                                              point + spot + Warn) entries */
                         __global const ushort *tile_lists,/* CULLED: per tile, ascending cullable-light indices */
                         __global float *out,              /* band rows x width x 4 */
                         __global float *aovs,             /* WRITE_AOVS: 9 planes (see there), else unused */
                         const int aov_plane,              /* WRITE_AOVS: floats from one plane to the next */
                         __global const FastGoniometric *gonio,   /* GONIOMETRIC: per such light, in light order */
                         __global const float4 *gonio_quads)      /* GONIOMETRIC: their tables' cells */
{
    PACK_OF_WORK_ITEM()
    {                                                /* see PREFETCH_AHEAD */
        const int ahead = p0 + PREFETCH_AHEAD * FAST_PACK;
        prefetch_xyz(N, prm->stride_N, ahead);
        prefetch_xyz(P, prm->stride_P, ahead);
#ifdef HAS_MATID
        PREFETCH_LINE(matid + ahead, 0);
#endif
#ifdef HAS_ALBEDO
        prefetch_xyz(albedo, prm->stride_albedo, ahead);
#endif
#ifdef HAS_SPECULAR
        prefetch_xyz(spec_plane, prm->stride_specular, ahead);
#endif
        PREFETCH_OUT(out + OUTPUT_CH * (size_t)ahead);
    }
    const float16 lane = (float16)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f,
                                   8.0f, 9.0f, 10.0f, 11.0f, 12.0f, 13.0f, 14.0f, 15.0f);
    const int16 in_pack = lane < (float)count;

    float16 nx, ny, nz;
    load_xyz(N, prm->stride_N, p0, count, &nx, &ny, &nz);
    const float16 nlen2 = nx * nx + ny * ny + nz * nz;
    const int16 surface = (nlen2 > 0.0f) & in_pack;

    float16 out_r, out_g, out_b, out_a;
#ifdef WRITE_AOVS
    /* shade.cl's AOV planes, linear and before fog: ambient + emission, kd D, ks S (0 on background) */
    float16 aov_ar = 0.0f, aov_ag = 0.0f, aov_ab = 0.0f, aov_dr = 0.0f, aov_dg = 0.0f, aov_db = 0.0f,
            aov_sr = 0.0f, aov_sg = 0.0f, aov_sb = 0.0f;
#endif
    if (!any16(surface)) {                               /* background pack: early exit */
        out_r = prm->background.x; out_g = prm->background.y; out_b = prm->background.z; out_a = 0.0f;
    } else {
        const float16 inv_n = rsqrt_accurate(nlen2);
        nx *= inv_n; ny *= inv_n; nz *= inv_n;
        float16 px, py, pz;
        load_xyz(P, prm->stride_P, p0, count, &px, &py, &pz);
        const float16 ex = prm->eye.x - px, ey = prm->eye.y - py, ez = prm->eye.z - pz;
        float16 eye_d2 = ex * ex + ey * ey + ez * ez;
        /* Points more than 1e18 from the eye (|E|^2 overflows float32 from 1.8e19: V had been NaN,
         * and the image with it) take E 2^-64 for V and the distance, far the lanes that do; one
         * test per pack: old/new 0.99-1.02 at 1080p, 16 point lights, 27 alternating rounds (noise) */
        int16 far = 0;
        float16 ux = ex, uy = ey, uz = ez;
        if (any16(eye_d2 > 1e36f)) {
            far = eye_d2 > 1e36f;
            ux = far ? ex * 0x1p-64f : ex; uy = far ? ey * 0x1p-64f : ey; uz = far ? ez * 0x1p-64f : ez;
            eye_d2 = ux * ux + uy * uy + uz * uz;
        }
        const float16 inv_eye = rsqrt_accurate(eye_d2);
#ifdef VIEWER_INFINITE
        const float16 vx = prm->view_dir.x, vy = prm->view_dir.y, vz = prm->view_dir.z;
#else
        const float16 vx = ux * inv_eye, vy = uy * inv_eye, vz = uz * inv_eye;
#endif
#ifdef SPECULAR_PHONG
        const float16 ndotv = nx * vx + ny * vy + nz * vz;
        /* the specular vector W of spec_lv: R_V, V mirrored about N (in the light loops its 3 registers
         * replace V's 3 and 2 N.V's) */
        const float16 wx = (2.0f * ndotv) * nx - vx, wy = (2.0f * ndotv) * ny - vy, wz = (2.0f * ndotv) * nz - vz;
#else
        const float16 wx = vx, wy = vy, wz = vz;
#endif

        /* material: one table entry for the whole pack when its ids agree, else per lane */
        float16 kdr, kdg, kdb, ksr, ksg, ksb, ber, beg, beb, ns, skip;
        int int_exponent = 0;                            /* see specular_term; 0 for a mixed pack */
#ifdef HAS_MATID
        int16 id;
        if (count == FAST_PACK) {     /* one vector load of the 16 ids' bits (per-lane loads: ~80 instructions) */
            id = as_int16(LOAD16U((__global const float *)(matid + p0)));
        } else {
#define MATID_LANE(c, k) matid[p0 + (k < count ? k : count - 1)]
            id = (int16)(MATID_LANE(0, 0), MATID_LANE(1, 1), MATID_LANE(2, 2), MATID_LANE(3, 3), MATID_LANE(4, 4),
                         MATID_LANE(5, 5), MATID_LANE(6, 6), MATID_LANE(7, 7), MATID_LANE(8, 8), MATID_LANE(9, 9),
                         MATID_LANE(a, 10), MATID_LANE(b, 11), MATID_LANE(c, 12), MATID_LANE(d, 13), MATID_LANE(e, 14),
                         MATID_LANE(f, 15));
#undef MATID_LANE
        }
        id = id < 0 ? 0 : (id >= prm->n_materials ? (int16)(prm->n_materials - 1) : id);
        if (all16(id == (int16)id.s0)) {
            __constant FastMaterial *m = &materials[id.s0];
#else
        {
            __constant FastMaterial *m = &materials[0];
#endif
            kdr = m->diffuse.x; kdg = m->diffuse.y; kdb = m->diffuse.z; ns = m->diffuse.w;
            ksr = m->specular.x; ksg = m->specular.y; ksb = m->specular.z; skip = m->specular.w;
            ber = m->base.x; beg = m->base.y; beb = m->base.z;
            int_exponent = (int)m->base.w;
        }
#ifdef HAS_MATID
        else {                                           /* mixed pack (silhouettes): per lane */
#define M_KDR(c, k) materials[id.s##c].diffuse.x
#define M_KDG(c, k) materials[id.s##c].diffuse.y
#define M_KDB(c, k) materials[id.s##c].diffuse.z
#define M_NS(c, k) materials[id.s##c].diffuse.w
#define M_KSR(c, k) materials[id.s##c].specular.x
#define M_KSG(c, k) materials[id.s##c].specular.y
#define M_KSB(c, k) materials[id.s##c].specular.z
#define M_SKIP(c, k) materials[id.s##c].specular.w
#define M_BER(c, k) materials[id.s##c].base.x
#define M_BEG(c, k) materials[id.s##c].base.y
#define M_BEB(c, k) materials[id.s##c].base.z
            kdr = VEC_OF_LANES(M_KDR); kdg = VEC_OF_LANES(M_KDG); kdb = VEC_OF_LANES(M_KDB); ns = VEC_OF_LANES(M_NS);
            ksr = VEC_OF_LANES(M_KSR); ksg = VEC_OF_LANES(M_KSG); ksb = VEC_OF_LANES(M_KSB); skip = VEC_OF_LANES(M_SKIP);
            ber = VEC_OF_LANES(M_BER); beg = VEC_OF_LANES(M_BEG); beb = VEC_OF_LANES(M_BEB);
        }
#endif
#ifdef HAS_ALBEDO
        load_xyz(albedo, prm->stride_albedo, p0, count, &kdr, &kdg, &kdb);
#endif
#ifdef HAS_SPECULAR
        load_xyz(spec_plane, prm->stride_specular, p0, count, &ksr, &ksg, &ksb);
#endif
#ifdef SPECULAR_PHONG
        const float16 exponent = ns;
#else
        const float16 exponent = 0.5f * ns;                  /* (c^2)^(ns/2) */
#endif

        float16 dr = 0.0f, dg = 0.0f, db = 0.0f, sr = 0.0f, sg = 0.0f, sb = 0.0f;

        /* Directional lights: L constant, no attenuation, never culled. */
        for (int l = 0; l < prm->n_dir; ++l) {
            __constant FastLight *lt = &lights[l];
            float16 ndotl = nx * lt->direction.x + ny * lt->direction.y + nz * lt->direction.z;
            const int16 lit = surface & (ndotl > 0.0f);
            SKIP_IF_NONE(lit);
            ndotl = lit ? ndotl : 0.0f;
#if defined(VIEWER_INFINITE) && !defined(SPECULAR_PHONG)
            const float16 c = nx * lt->halfway.x + ny * lt->halfway.y + nz * lt->halfway.z;
            const float16 fs = specular_term(lit & (c > 0.0f), c * c, skip, exponent, int_exponent, 1.0f);
#else
            float16 ndoth;
            const float16 lv = spec_lv(lt->direction.x, lt->direction.y, lt->direction.z, 1.0f, wx, wy, wz,
                                       nx, ny, nz, &ndoth);
            const float16 fs = specular_term(lit, spec_base(lv, ndoth), skip, exponent, int_exponent, 1.0f);
#endif
            ACCUMULATE(lt->color, ndotl, fs);
        }

#ifdef CULLED
        const int tile = (y / FAST_TILE) * prm->tiles_x + gx;
        __global const ushort *list = tile_lists + (size_t)tile * prm->list_stride;
#define LIGHT_INDEX(e) (prm->n_dir + (int)list[e])
        const int gonio_end = tile_counts[4 * tile], point_end = tile_counts[4 * tile + 1],
                  spot_end = tile_counts[4 * tile + 2], warn_end = tile_counts[4 * tile + 3];
#else
#define LIGHT_INDEX(e) (prm->n_dir + (e))
        const int point_end = prm->n_point, spot_end = prm->n_point + prm->n_spot, warn_end = spot_end + prm->n_warn,
                  gonio_end = warn_end + prm->n_gonio;
#endif

        /* Point lights: 1/(a0 + a1 d + a2 d^2), nothing beyond the range. Two at a time (see
         * POINT_LIGHTS), then the one left over when there is an odd number. */
        {
            int e = 0;                               /* this block's: the spot and Warn loops have their own */
            for (; e + 1 < point_end; e += 2) {
                __constant FastLight *lt0 = &lights[LIGHT_INDEX(e)], *lt1 = &lights[LIGHT_INDEX(e + 1)];
                POINT_LIGHTS(TWO_LIGHTS, LIT_IN_TWO, pow_int_fast2(&power0, &power1, int_exponent));
            }
            if (e < point_end) {
                __constant FastLight *lt0 = &lights[LIGHT_INDEX(e)];
                POINT_LIGHTS(ONE_LIGHT, LIT_IN_ONE, power0 = pow_int_fast(power0, int_exponent));
            }
        }

        /* Spot lights: as point lights, times the smooth-edged cone and cos^a of the angle to the axis
         * (CONE_EDGE, CONE_LIGHT_TAIL; one light at a time: in pairs they ran 0.87x, bench/RESULTS.md). */
        for (int e = point_end; e < spot_end; ++e) {
            __constant FastLight *lt = &lights[LIGHT_INDEX(e)];
            LOCAL_LIGHT_START()
            const float16 cos_axis = -(lx * lt->direction.x + ly * lt->direction.y + lz * lt->direction.z) * inv_d;
            float16 s;
            CONE_EDGE();
            SKIP_IF_NONE(lit);
            CONE_LIGHT_TAIL();
        }

        /* Warn lights: as spot lights (cone edge, concentration cos^c), times the flaps: the box
         * [flap_min, flap_max] in the light frame (x = y cross z, y, z = axis) around q = P - position. */
        for (int e = spot_end; e < warn_end; ++e) {
            __constant FastLight *lt = &lights[LIGHT_INDEX(e)];
            LOCAL_LIGHT_START()
            const float4 fz = lt->direction, fy = lt->halfway;
            const float16 qz = -(lx * fz.x + ly * fz.y + lz * fz.z);   /* q = -(L d) in the light frame */
            const float16 cos_axis = qz * inv_d;
            float16 s;
            CONE_EDGE();
            SKIP_IF_NONE(lit);
            LIGHT_FRAME_XY(fy, fz)
            const float4 lo = lt->flap_min, hi = lt->flap_max;
            if (lo.w == 0.0f) {                                       /* hard flap edges */
                lit &= (qx >= lo.x) & (qx <= hi.x) & (qy >= lo.y) & (qy <= hi.y) & (qz >= lo.z) & (qz <= hi.z);
            } else {
                s *= flap_window(qx, lo.x, hi.x, lo.w) * flap_window(qy, lo.y, hi.y, lo.w)
                     * flap_window(qz, lo.z, hi.z, lo.w);
                lit &= s > 0.0f;
            }
            SKIP_IF_NONE(lit);
            CONE_LIGHT_TAIL();
        }

        /* Goniometric lights: as point lights, times the candela of the light's measured table toward P
         * (goniometric_candela16), with the full attenuation. The angles come from q = P - position
         * in the light frame (x = y cross z, y = C0, z = the axis), unnormalised (atan2 needs no |q|):
         * gamma = atan2(|q_xy|, q_z), accurate near the axis where acos(q_z / |q|) is not, and
         * C = atan2(q_x, q_y), turning from C0 toward C90, in [0, 2 pi). Compiled only for scenes that
         * have such lights (-DGONIOMETRIC), so that other scenes get the same machine code as before
         * the loop existed (compiled in, it put the 16-point-light kernel at 0.97-1.08x in two runs of
         * 21 alternating rounds, and changed its register allocation throughout). */
#ifdef GONIOMETRIC
        for (int e = warn_end; e < gonio_end; ++e) {
            const int l = LIGHT_INDEX(e);
            __constant FastLight *lt = &lights[l];
            LOCAL_LIGHT_START()
            const float4 fz = lt->direction, fy = lt->halfway;
            LIGHT_FRAME_XY(fy, fz)
            const float16 qz = -(lx * fz.x + ly * fz.y + lz * fz.z);   /* q = -(L d) in the light frame */
            const float16 rho2 = qx * qx + qy * qy;
            const float16 gamma = atan2_fast(rho2 * rsqrt_fast(rho2), qz);   /* |q_xy| is 0 on the axis */
            float16 c = atan2_fast(qx, qy);
            c = c < 0.0f ? c + 6.2831855f : c;
            float16 s = goniometric_candela16(gonio_quads, &gonio[l - prm->n_dir - prm->n_point - prm->n_spot
                                                                   - prm->n_warn], gamma, c);
            lit &= s > 0.0f;
            SKIP_IF_NONE(lit);
            LOCAL_LIGHT_TAIL();
        }
#endif
#undef LIGHT_INDEX

        float16 r = ber + kdr * dr + ksr * sr;
        float16 g = beg + kdg * dg + ksg * sg;
        float16 b = beb + kdb * db + ksb * sb;
#ifdef WRITE_AOVS
        aov_ar = surface ? ber : 0.0f; aov_ag = surface ? beg : 0.0f; aov_ab = surface ? beb : 0.0f;
        aov_dr = surface ? kdr * dr : 0.0f; aov_dg = surface ? kdg * dg : 0.0f; aov_db = surface ? kdb * db : 0.0f;
        aov_sr = surface ? ksr * sr : 0.0f; aov_sg = surface ? ksg * sg : 0.0f; aov_sb = surface ? ksb * sb : 0.0f;
#endif

        if (prm->fog_mode != FOG_NONE) {
            const float16 planar = -(ex * prm->forward.x + ey * prm->forward.y + ez * prm->forward.z);
            const float16 radial = eye_d2 * inv_eye;          /* |E|, or |E| 2^-64 in far lanes */
            const float16 dist = prm->fog_planar ? (planar > 0.0f ? planar : 0.0f)  /* behind the camera: 0 */
                                                 : (far ? radial * 0x1p64f : radial);
            float16 f;
            /* exponents clamped at -200 (f = 0): k r or (k r)^2 beyond float32 is -inf, and
             * exp2_fast(-inf) NaN */
            if (prm->fog_mode == FOG_EXP) {
                const float16 t = -1.44269504f * prm->fog.x * dist;
                f = exp2_fast(t > -200.0f ? t : -200.0f);
            } else if (prm->fog_mode == FOG_EXP2) {
                const float16 t = prm->fog.x * dist, e = -1.44269504f * t * t;
                f = exp2_fast(e > -200.0f ? e : -200.0f);
            } else {
                f = (prm->fog.w - dist) * prm->fog.z;                     /* (end - r) / (end - start) */
                f = f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
            }
            /* full fog (f = 0) is the fog colour: f * r is 0 * inf = NaN for a radiance beyond float32 */
            const int16 clear = f > 0.0f;
            r = clear ? f * r + (1.0f - f) * prm->fog_color.x : prm->fog_color.x;
            g = clear ? f * g + (1.0f - f) * prm->fog_color.y : prm->fog_color.y;
            b = clear ? f * b + (1.0f - f) * prm->fog_color.z : prm->fog_color.z;
        }
        out_r = surface ? r : prm->background.x;
        out_g = surface ? g : prm->background.y;
        out_b = surface ? b : prm->background.z;
        out_a = surface ? 1.0f : 0.0f;
    }

    output_space16(&out_r, &out_g, &out_b);          /* colour_output.h: OUTPUT_SPACE, else nothing */
    __global float *o = out + OUTPUT_CH * (size_t)p0;
#define STORE_LANE(c, k) STORE_OUTPUT_LANE(o, k, out_r, out_g, out_b, out_a, c)
#define STORE_LANE_IF(c, k) if (k < count) { STORE_LANE(c, k) }
#if OUTPUT_CH == 4
    if (count == FAST_PACK) {                        /* four vector stores of interleaved RGBA (pack16.h) */
        STORE16U(INTERLEAVE4(out_r, out_g, out_b, out_a, 0), o);
        STORE16U(INTERLEAVE4(out_r, out_g, out_b, out_a, 1), o + 16);
        STORE16U(INTERLEAVE4(out_r, out_g, out_b, out_a, 2), o + 32);
        STORE16U(INTERLEAVE4(out_r, out_g, out_b, out_a, 3), o + 48);
    } else
#else
    if (count == FAST_PACK) {
        FOR_LANES(STORE_LANE)
    } else
#endif
    {
        FOR_LANES(STORE_LANE_IF)
    }
#undef STORE_LANE
#undef STORE_LANE_IF
#ifdef WRITE_AOVS
#define STORE_AOV(plane, v) STORE16_FIRST((v), aovs + (size_t)(plane) * aov_plane + p0, count)
    STORE_AOV(0, aov_ar); STORE_AOV(1, aov_ag); STORE_AOV(2, aov_ab);
    STORE_AOV(3, aov_dr); STORE_AOV(4, aov_dg); STORE_AOV(5, aov_db);
    STORE_AOV(6, aov_sr); STORE_AOV(7, aov_sg); STORE_AOV(8, aov_sb);
#undef STORE_AOV
#endif
}

/* Per pack of 16 pixels of the band (one work-item each, so that consecutive work-items read
 * consecutive bytes of every plane and the hardware prefetcher streams them): the box around the
 * pack's surface points P, as 8 floats at bounds + 8 (y tiles_x + pack): min x, y, z, max x, y, z
 * and 2 unused; an empty box (min 1e30 > max -1e30) for a background pack. Why a pass of its own:
 * when cull_tiles read its tile's 16 rows of P and N itself, each row lay a page or more from the
 * last, which no prefetcher follows (its reads ran at about half the copy bandwidth). */
__kernel void pack_bounds(__constant FastParams *prm,
                          __global const float *P,
                          __global const float *N,
                          __global float *bounds)          /* rows x tiles_x x 8 floats */
{
    PACK_OF_WORK_ITEM()
    const float big = 1e30f;
    float lox = big, loy = big, loz = big, hix = -big, hiy = -big, hiz = -big;
    float16 nx, ny, nz;
    load_xyz(N, prm->stride_N, p0, count, &nx, &ny, &nz);       /* a short pack repeats its last pixel */
    const int16 s = (nx * nx + ny * ny + nz * nz) > 0.0f;
    if (any16(s)) {
        float16 px, py, pz;
        load_xyz(P, prm->stride_P, p0, count, &px, &py, &pz);
        lox = hmin16(s ? px : big); loy = hmin16(s ? py : big); loz = hmin16(s ? pz : big);
        hix = hmax16(s ? px : -big); hiy = hmax16(s ? py : -big); hiz = hmax16(s ? pz : -big);
    }
    __global float *b = bounds + 8 * ((size_t)y * prm->tiles_x + gx);
    b[0] = lox; b[1] = loy; b[2] = loz; b[3] = hix; b[4] = hiy; b[5] = hiz;
}

/* Per 16x16 tile of the band: the union of its packs' boxes (pack_bounds), then every
 * point/spot/Warn/goniometric light (cull arrays: centre x, y, z and range^2, n_cull_padded each,
 * padding has range^2 = -1) whose sphere meets the box. Writes the tile's entries in ascending order
 * (point, spot, Warn, then goniometric lights, as in the light array), their count, and how many are
 * point lights, point + spot lights and point + spot + Warn lights. */
__kernel void cull_tiles(__constant FastParams *prm,
                         __global const float *bounds,        /* pack_bounds' boxes of this band */
                         __global const float *cull_lights,   /* 4 x n_cull_padded floats, SoA */
                         const int n_cull_padded,
                         __global int *tile_counts,
                         __global ushort *tile_lists)
{
    const int tx = get_global_id(0), ty = get_global_id(1);
    const int tiles_y = (prm->rows + FAST_TILE - 1) / FAST_TILE;
    if (tx >= prm->tiles_x || ty >= tiles_y)
        return;
    const int y1 = (ty + 1) * FAST_TILE < prm->rows ? (ty + 1) * FAST_TILE : prm->rows;
    const float big = 1e30f;
    float bx0 = big, by0 = big, bz0 = big, bx1 = -big, by1 = -big, bz1 = -big;
    for (int y = ty * FAST_TILE; y < y1; ++y) {
        __global const float *b = bounds + 8 * ((size_t)y * prm->tiles_x + tx);
        bx0 = b[0] < bx0 ? b[0] : bx0; by0 = b[1] < by0 ? b[1] : by0; bz0 = b[2] < bz0 ? b[2] : bz0;
        bx1 = b[3] > bx1 ? b[3] : bx1; by1 = b[4] > by1 ? b[4] : by1; bz1 = b[5] > bz1 ? b[5] : bz1;
    }
    const int tile = ty * prm->tiles_x + tx;
    __global ushort *list = tile_lists + (size_t)tile * prm->list_stride;
    int n = 0, n_point = 0, n_point_spot = 0, n_point_spot_warn = 0;
    const int spot_end = prm->n_point + prm->n_spot, warn_end = spot_end + prm->n_warn;
    if (bx0 <= bx1) {                                        /* the tile has a surface pixel */
        for (int k = 0; k < n_cull_padded; k += 16) {
            const float16 cx = LOAD16U(cull_lights + k), cy = LOAD16U(cull_lights + n_cull_padded + k),
                          cz = LOAD16U(cull_lights + 2 * n_cull_padded + k),
                          r2 = LOAD16U(cull_lights + 3 * n_cull_padded + k);
            /* distance from the centre to the box, per axis: 0 inside the slab */
            const float16 dx = cx < bx0 ? bx0 - cx : (cx > bx1 ? cx - bx1 : 0.0f);
            const float16 dy = cy < by0 ? by0 - cy : (cy > by1 ? cy - by1 : 0.0f);
            const float16 dz = cz < bz0 ? bz0 - cz : (cz > bz1 ? cz - bz1 : 0.0f);
            const int16 hit = (dx * dx + dy * dy + dz * dz) <= r2;
            if (!any16(hit))
                continue;
#define TAKE_LANE(c, j) if (hit.s##c) { list[n++] = (ushort)(k + j); n_point += k + j < prm->n_point; \
                                        n_point_spot += k + j < spot_end; n_point_spot_warn += k + j < warn_end; }
            FOR_LANES(TAKE_LANE)
#undef TAKE_LANE
        }
    }
    tile_counts[4 * tile] = n;
    tile_counts[4 * tile + 1] = n_point;
    tile_counts[4 * tile + 2] = n_point_spot;
    tile_counts[4 * tile + 3] = n_point_spot_warn;
}
