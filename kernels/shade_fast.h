/* shade_fast.h: the structs the host hands to kernels/shade_fast.cl.
 *
 * Provides: FastLight, FastGoniometric, FastMaterial, FastParams and FAST_TILE (the culling tile's edge;
 * FAST_PACK, the pixels per work-item, is pack16.h's).
 * Mirrored by numpy dtypes in host/phongcl/fast.py; tests/test_fast.py checks sizes and offsets on
 * the device. Only float4 and int members, float4s first (same layout everywhere, as phong_types.h).
 * Everything is in the shading space (the space of the G-buffer's P and N); per-light and
 * per-material constants are computed once on the host so the kernel does per-pixel work only.
 */
#ifndef PHONG_SHADE_FAST_H
#define PHONG_SHADE_FAST_H

#define FAST_TILE 16    /* culling tiles are FAST_TILE x FAST_TILE pixels: one work-group of 16 packs */

typedef struct {
    float4 position;     /* xyz: position (point, spot, Warn, goniometric); w: range^2 (capped at FLT_MAX, never inf) */
    float4 color;        /* xyz: I_l = colour * intensity */
    float4 attenuation;  /* xyz: a0, a1, a2 of 1/(a0 + a1 d + a2 d^2) */
    float4 direction;    /* xyz: directional: unit vector toward the light (L); spot, Warn, goniometric: unit axis it
                            travels along (Warn: frame z; goniometric: the nadir, vertical angle 0) */
    float4 halfway;      /* xyz: directional with an infinite viewer: constant H = normalize(L + V);
                            Warn, goniometric: frame y (`up` made orthogonal to the axis, unit; frame x = y cross z
                            in the kernel); goniometric: C0 is frame y, C90 frame x */
    float4 cone;         /* spot, Warn: x cos(cutoff or cone), y 1/(cos(angle - softness) - cos(angle)) (0: hard edge),
                            z exponent a of cos^a (Warn: concentration c), w the same a if it is an integer in
                            1..FAST_POW_INT_MAX (then squared, as FastMaterial.base.w), else 0; goniometric: unused (0) */
    float4 flap_min;     /* Warn: xyz lower corner of the flap box in the light frame (shading-space units, within
                            +-1e18); w: 1/flap softness (0: hard flap edges; capped at 1e18 so nothing overflows) */
    float4 flap_max;     /* Warn: xyz upper corner of the flap box; w unused */
} FastLight;

/* A goniometric light's measured table (IES type C), one per goniometric light in light order, on an
 * even grid of both angles (phongcl.ies.even_grid): n_vertical_cells steps of gamma from gamma_first
 * to gamma_last, n_horizontal_cells steps of C from 0 to 2 pi. Its cells are float4s of the
 * `gonio_quads` buffer from `table` on, row by row of C (cell (j, i) at table + j n_vertical_cells + i),
 * each the candela at its corners: (gamma_i, C_j), (gamma_i+1, C_j), (gamma_i, C_j+1), (gamma_i+1, C_j+1). */
typedef struct {
    float4 vertical;     /* x: first vertical angle gamma_first, y: last gamma_last (radians),
                            z: cells per radian, n_vertical_cells / (gamma_last - gamma_first); w unused */
    float4 horizontal;   /* x, y: first and last horizontal angle (0 and 2 pi), z: cells per radian; w unused */
    int    table;        /* first cell (float4) of the light's table in gonio_quads */
    int    n_vertical_cells, n_horizontal_cells;
    int    pad;
} FastGoniometric;

typedef struct {
    float4 diffuse;      /* xyz: kd; w: shininess n_s */
    float4 specular;     /* xyz: ks; w: skip threshold: below it the specular term is < 2^-24 (see shade_fast.cl) */
    float4 base;         /* xyz: emission + ka * I_a; w: the specular exponent (ns, Blinn ns/2) if it is an
                            integer in 1..FAST_POW_INT_MAX, else 0 (see specular_term in shade_fast.cl) */
} FastMaterial;

typedef struct {
    float4 eye;          /* xyz: camera position (local viewer) */
    float4 view_dir;     /* xyz: unit vector toward the viewer (infinite viewer) */
    float4 forward;      /* xyz: camera viewing axis (planar fog distance) */
    float4 background;   /* xyz: colour of background pixels (alpha 0) */
    float4 fog_color;    /* xyz: fog colour */
    float4 fog;          /* x: density, y: start, z: 1/(end - start), w: end */
    float4 output_encode;  /* OUTPUT_SPACE (colour_output.h): x 2^exposure, y 1/gamma, z log MIN, w 1/(log MAX - MIN) */
    float4 output_toe;     /* OUTPUT_SPACE: x the log code's toe point x0, y its slope */
    int    n_dir, n_point, n_spot, n_warn;   /* lights of each kind, in this order in the light array (then n_gonio) */
    int    n_materials;
    int    width;        /* pixels per row (the row pitch of every plane) */
    int    rows;         /* rows in this band */
    int    tiles_x;      /* culling tiles per band row: ceil(width / FAST_TILE) */
    int    list_stride;  /* entries per tile in the light lists (n_point + n_spot + n_warn + n_gonio) */
    int    fog_mode;     /* FOG_* of phong_types.h */
    int    fog_planar;   /* 1: r is planar depth along `forward`; 0: radial |P - eye| */
    int    row0;         /* row of the buffers where this band starts (0 when the buffers hold the band only) */
    int    stride_P, stride_N, stride_albedo, stride_specular;
                         /* layout of each xyz source: 0 interleaved (rows x width x 3), else planar with this
                            many floats from one plane to the next */
    int    n_gonio;      /* goniometric lights, after the Warn lights (last: the other members keep their offsets) */
    int    pad[3];       /* to the struct's 16-byte alignment (its float4s), which numpy does not add itself */
} FastParams;

#endif
