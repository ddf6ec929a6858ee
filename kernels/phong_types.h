/* phong_types.h: the structs the host hands to the shading kernels.
 *
 * Provides: Light, Material, ShadeParams, and the light-kind and fog-mode numbers.
 * Mirrored by numpy dtypes in host/phongcl/structs.py; tests/test_structs.py checks sizes and
 * offsets on the device (a numpy (4,) float32 field is a float4 here; other array fields are C arrays). Only float4 and float/int members, float4s first, so the layout is the
 * same on every OpenCL implementation (float4 is 16-byte aligned everywhere; float3 is not portable).
 *
 * Every vector is in the *shading space*: the space of the G-buffer's P and N passes (world or
 * view). The host moves the camera and lights into it, so the kernels never transform a pixel.
 */
#ifndef PHONG_TYPES_H
#define PHONG_TYPES_H

/* Light kinds. The host sorts lights by kind so the kernel runs one loop per kind. */
#define LIGHT_DIRECTIONAL 0
#define LIGHT_POINT       1
#define LIGHT_SPOT        2
#define LIGHT_WARN        3
#define LIGHT_GONIOMETRIC 4   /* measured (IES type C) intensity table: goniometric.h */

/* Fog modes, f = fraction of the surface colour that reaches the eye. */
#define FOG_NONE   0
#define FOG_EXP    1   /* f = exp(-density r)          */
#define FOG_EXP2   2   /* f = exp(-(density r)^2)      */
#define FOG_LINEAR 3   /* f = (end - r) / (end - start), clamped to [0, 1] */

typedef struct {
    float4 position;     /* xyz: light position (point, spot, warn, goniometric), shading space; w: range, the
                          * distance (shading-space units) beyond which the light is 0 */
    float4 direction;    /* xyz: unit vector the light travels along, shading space (directional; spot axis; warn
                          * axis = frame z; goniometric: the photometric axis, nadir) */
    float4 color;        /* xyz: I_l = colour * intensity, linear RGB */
    float4 attenuation;  /* xyz: a0, a1, a2 of 1/(a0 + a1 d + a2 d^2), d in shading-space units; directional
                          * lights carry (1, 0, 0) */
    float4 halfway;      /* xyz: constant H = normalize(L + V) of a directional light seen by an infinite viewer */
    float4 frame_x;      /* xyz: Warn light frame x = y cross z (unit); goniometric: the C90 direction */
    float4 frame_y;      /* xyz: Warn light frame y, `up` made orthogonal to the axis (unit); goniometric: C0 */
    float4 flap_min;     /* xyz: lower corner of the Warn flap box in the light frame (shading-space units) */
    float4 flap_max;     /* xyz: upper corner of the flap box */
    float4 cone;         /* x: cos(cutoff), y: cos(cutoff - softness), z: exponent (spot cos^a, Warn concentration c),
                            w: flap softness (shading-space units; 0 = hard edge) */
    int    table_offset;        /* goniometric: first float of its table in the `tables` buffer */
    int    table_n_vertical;    /* goniometric: n_v vertical angles */
    int    table_n_horizontal;  /* goniometric: n_h horizontal angles (0 .. 2 pi inclusive) */
    int    pad_table;
} Light;

typedef struct {
    float4 ambient;      /* xyz: ka */
    float4 diffuse;      /* xyz: kd (replaced by the albedo pass where there is one) */
    float4 specular;     /* xyz: ks */
    float4 emission;     /* xyz: added as is */
    float  shininess;    /* n_s */
    float  pad[3];
} Material;

typedef struct {
    float4 eye;          /* xyz: camera position (local viewer); shading space */
    float4 view_dir;     /* xyz: unit vector toward the viewer for an infinite viewer (camera +Z axis) */
    float4 forward;      /* xyz: camera viewing axis (camera -Z), for planar fog distance */
    float4 ambient;      /* xyz: I_a */
    float4 background;   /* xyz: colour of background pixels (alpha 0) */
    float4 fog_color;    /* xyz: fog colour */
    float4 fog;          /* x: density, y: start, z: end (linear) */
    float4 output_encode;  /* OUTPUT_SPACE (colour_output.h): x 2^exposure, y 1/gamma, z log MIN, w 1/(log MAX - MIN) */
    float4 output_toe;     /* OUTPUT_SPACE: x the log code's toe point x0, y its slope */
    int    n_lights[8];  /* count of lights of each kind, in kind order; they follow one another in the array
                            (8 slots for 5 kinds: room to grow without moving the members below) */
    int    n_materials;
    int    fog_mode;     /* FOG_* */
    int    fog_planar;   /* 1: r is planar depth along `forward`; 0: radial |P - eye| */
    int    pad3;
} ShadeParams;

#endif
