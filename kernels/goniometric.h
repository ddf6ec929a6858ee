/* goniometric.h: lookup in the measured intensity tables of goniometric (IES type C) lights.
 *
 * Provides goniometric_candela(tables, light, L): the candela of a light toward the point it
 * lights, by bilinear interpolation in (vertical angle gamma, horizontal angle C), wrapping in C.
 *
 * The host (host/phongcl/shading.py, phongcl.ies.Photometry.device_table) concatenates every light's
 * table into one __global float buffer; a Light holds its table's offset and sizes. One table is
 *   n_v vertical angles, radians, strictly increasing, within [0, pi] (the file's range)
 *   n_h horizontal angles, radians, strictly increasing, 0 .. 2 pi inclusive (symmetry expanded,
 *       so C = 2 pi repeats C = 0 and no index ever wraps)
 *   n_h x n_v candela, row h holding the values at horizontal angle h.
 * __global rather than __constant: a measured table (181 x 361 floats = 261 KB) outgrows the 64 KB
 * constant memory of many GPUs, and neighbouring pixels read different entries anyway.
 *
 * Frame: gamma is the angle to the axis (Light.direction, the nadir); C turns from frame_y (the
 * light's `up` made orthogonal to the axis: C0) toward frame_x = frame_y x axis (C90), i.e.
 * counter-clockwise seen from above the luminaire as LM-63 defines it. Outside the vertical range
 * the light emits nothing.
 */
#ifndef PHONG_GONIOMETRIC_H
#define PHONG_GONIOMETRIC_H

#include "phong_types.h"

/* Index k with a[k] <= x < a[k+1], clamped to 0 .. n-2 (a ascending, n >= 2): binary search, as
 * files may use uneven steps. */
inline int bracket_angle(__global const float *a, int n, float x)
{
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) >> 1;
        if (a[mid] <= x) lo = mid; else hi = mid;
    }
    return lo;
}

/* to_point: unit vector from the light toward the shaded point (-L). */
inline float goniometric_candela(__global const float *tables, __constant Light *light, float3 to_point)
{
    const int nv = light->table_n_vertical, nh = light->table_n_horizontal;
    __global const float *va = tables + light->table_offset;    /* vertical angles */
    __global const float *ha = va + nv;                           /* horizontal angles */
    __global const float *cd = ha + nh;                           /* candela, n_h rows of n_v */

    const float along = dot(to_point, light->direction.xyz);
    const float x = dot(to_point, light->frame_y.xyz);           /* toward C0 */
    const float y = dot(to_point, light->frame_x.xyz);           /* toward C90 */
    /* atan2 of the two components is accurate near the axis, where acos(along) is not */
    const float gamma = atan2(sqrt(x * x + y * y), along);
    if (gamma < va[0] || gamma > va[nv - 1])
        return 0.0f;
    float c = (x == 0.0f && y == 0.0f) ? 0.0f : atan2(y, x);   /* on the axis C is moot; atan2(0, 0) may not be 0 under fast math */
    c = clamp(c < 0.0f ? c + 2.0f * M_PI_F : c, 0.0f, ha[nh - 1]);

    const int i = bracket_angle(va, nv, gamma);
    const int j = bracket_angle(ha, nh, c);
    const float tv = clamp((gamma - va[i]) / (va[i + 1] - va[i]), 0.0f, 1.0f);
    const float th = clamp((c - ha[j]) / (ha[j + 1] - ha[j]), 0.0f, 1.0f);
    __global const float *row0 = cd + j * nv, *row1 = row0 + nv;
    return mix(mix(row0[i], row0[i + 1], tv), mix(row1[i], row1[i + 1], tv), th);
}

#endif
