/* gbuffer.cl: procedural G-buffers by ray casting spheres and infinite planes.
 *
 * Provides the kernel `raycast`: one work-item casts the rays of FAST_PACK (16) consecutive pixels
 * of a row as float16 lanes; writes planar P (world), N (world, unit) and the material id of the
 * nearest hit. Misses get P = N = 0 and matid 0 (background by the N = 0 rule of shade.cl).
 * Camera: `cam` holds the world-from-camera matrix rows 0..2 as three float4 (row-major 3x4);
 * the ray of pixel (i, j) in camera space is (x tan_x, y tan_y, -1) with x, y the pixel centre in
 * [-1, 1] (+y up, row 0 at the top): the camera looks down its -Z. Every other vector here is in
 * world space.
 * Why packs: PoCL's built-in dot/normalize/sqrt stay calls into its library and keep work-items
 * from being vectorised (see fast_math.h); written per pixel with plain arithmetic its 1080p spheres
 * G-buffer took 64-70 ms (100 with the built-ins), as float16 packs with fast_math.h's rsqrt 13 ms.
 */
#pragma OPENCL FP_CONTRACT ON

#include "fast_math.h"
#include "pack16.h"

PACKED_KERNEL void raycast(const float4 cam0, const float4 cam1, const float4 cam2,
                           const float tan_x, const float tan_y, const int width, const int height,
                           __constant float4 *spheres,    /* xyz centre, w radius */
                           __constant int *sphere_mat,
                           const int n_spheres,
                           __constant float4 *planes,     /* xyz unit normal n, w offset: n.P = w */
                           __constant int *plane_mat,
                           const int n_planes,
                           __global float *out_planes,    /* 6 planes: P xyz, N xyz */
                           __global int *matid)
{
    const int x0 = get_global_id(0) * FAST_PACK, j = get_global_id(1);
    if (x0 >= width || j >= height)
        return;
    const int count = width - x0 < FAST_PACK ? width - x0 : FAST_PACK;
    const int n_pixels = width * height, p0 = j * width + x0;
    const float16 i = (float)x0 + (float16)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f,
                                            8.0f, 9.0f, 10.0f, 11.0f, 12.0f, 13.0f, 14.0f, 15.0f);

    const float16 cx = (2.0f * (i + 0.5f) / (float)width - 1.0f) * tan_x;          /* camera space */
    const float cy = (1.0f - 2.0f * ((float)j + 0.5f) / (float)height) * tan_y;
    float16 dx = cam0.x * cx + (cam0.y * cy - cam0.z);                              /* world */
    float16 dy = cam1.x * cx + (cam1.y * cy - cam1.z);
    float16 dz = cam2.x * cx + (cam2.y * cy - cam2.z);
    const float16 inv_len = rsqrt_accurate(dx * dx + dy * dy + dz * dz);
    dx *= inv_len; dy *= inv_len; dz *= inv_len;
    const float ex = cam0.w, ey = cam1.w, ez = cam2.w;                              /* the eye */

    float16 best = 3.0e38f, nx = 0.0f, ny = 0.0f, nz = 0.0f;
    int16 id = 0;
    for (int s = 0; s < n_spheres; ++s) {
        const float4 sp = spheres[s];
        const float ox = ex - sp.x, oy = ey - sp.y, oz = ez - sp.z;                 /* eye - centre */
        const float16 b = ox * dx + oy * dy + oz * dz;
        /* disc = r^2 - |f|^2 with f = oc - b d, the centre's offset from the ray, rather than
         * b^2 - (|oc|^2 - r^2): for a sphere far from the eye that difference of two large squares
         * cancelled to 1e-5 of the distance in P (Haines et al., Ray Tracing Gems, ch. 7) */
        const float16 fx = ox - b * dx, fy = oy - b * dy, fz = oz - b * dz;
        const float16 disc = sp.w * sp.w - (fx * fx + fy * fy + fz * fz);
        const int16 crosses = disc >= 0.0f;
        if (!any16(crosses))
            continue;
        const float16 root = disc * rsqrt_fast(disc);                               /* sqrt(disc); 0 at 0 */
        const float16 t = -b - root;
        const int16 take = crosses & (t > 1e-4f) & (t < best);
        if (!any16(take))
            continue;
        const float inv_r = 1.0f / sp.w;
        best = take ? t : best;
        nx = take ? (ox + t * dx) * inv_r : nx;                                     /* (eye + t d - centre) / r */
        ny = take ? (oy + t * dy) * inv_r : ny;
        nz = take ? (oz + t * dz) * inv_r : nz;
        id = take ? (int16)sphere_mat[s] : id;
    }
    for (int k = 0; k < n_planes; ++k) {
        const float4 pl = planes[k];
        const float16 denom = pl.x * dx + pl.y * dy + pl.z * dz;
        const int16 crosses = (denom >= 1e-8f) | (denom <= -1e-8f);
        const float16 t = (pl.w - (pl.x * ex + pl.y * ey + pl.z * ez)) / (crosses ? denom : 1.0f);
        const int16 take = crosses & (t > 1e-4f) & (t < best);
        if (!any16(take))
            continue;
        best = take ? t : best;
        const int16 toward = denom < 0.0f;                                          /* face the camera */
        nx = take ? (toward ? pl.x : -pl.x) : nx;
        ny = take ? (toward ? pl.y : -pl.y) : ny;
        nz = take ? (toward ? pl.z : -pl.z) : nz;
        id = take ? (int16)plane_mat[k] : id;
    }
    const int16 hit = best < 3.0e38f;
    const float16 t = hit ? best : 0.0f;
    __global float *o = out_planes + p0;                                           /* pack16.h's stores */
    STORE16_FIRST(hit ? ex + t * dx : 0.0f, o, count);
    STORE16_FIRST(hit ? ey + t * dy : 0.0f, o + n_pixels, count);
    STORE16_FIRST(hit ? ez + t * dz : 0.0f, o + 2 * n_pixels, count);
    STORE16_FIRST(nx, o + 3 * n_pixels, count);
    STORE16_FIRST(ny, o + 4 * n_pixels, count);
    STORE16_FIRST(nz, o + 5 * n_pixels, count);
    STORE16_FIRST(as_float16(id), (__global float *)(matid + p0), count);
}
