/* shade.cl: deferred Phong / Blinn-Phong shading of a planar G-buffer.
 *
 * Provides the kernel `shade`: one work-item per pixel, summing every light, then fog.
 *   I = emission + ka*Ia + sum_l att_l * spot_l * I_l * [kd*max(N.L,0) + ks*S_l]
 *   S_l = (N.H)^ns (Blinn, H = normalize(L+V)) or (V.R)^ns (Phong, R = 2(N.L)N - L); 0 where N.L <= 0
 *   spot_l = 1 (point), cone * cos^a (spot), cone * flaps * cos^c (Warn), table candela(gamma, C) (goniometric)
 *
 * Build-time options (-D), chosen by the host (host/phongcl/shading.py):
 *   SPECULAR_PHONG   use the reflection vector; otherwise Blinn's halfway vector
 *   VIEWER_INFINITE  V = params->view_dir everywhere; otherwise V = normalize(eye - P)
 *   POW_IMPL         POW_POW | POW_POWR | POW_NATIVE | POW_EXP2 (default) | POW_SCHLICK | POW_SQUARING (pow.h)
 *   HAS_ALBEDO       planes 6..8 hold kd per pixel (replacing the material's kd)
 *   HAS_SPECULAR     planes 9..11 hold ks per pixel (replacing the material's ks)
 *   HAS_MATID        `matid` holds a material index per pixel (otherwise material 0)
 *   WRITE_AOVS       also write ambient+emission, diffuse and specular planes (linear RGB, before fog)
 *   OUTPUT_SPACE     convert each pixel to a colour space at the store (colour_output.h): `out` holds
 *                    OUTPUT_CH floats per pixel; otherwise linear RGBA
 *
 * G-buffer layout: `planes` holds float planes of n_pixels each: 0..2 P (x, y, z), 3..5 N, then the
 * optional ones. Vectors are in the shading space (see phong_types.h). A background pixel has
 * N = (0, 0, 0): the host folds every background rule (alpha 0, depth sentinel, NaN) into that.
 * No inf or NaN is relied on anywhere, so -cl-fast-relaxed-math stays an option.
 */
#include "phong_types.h"
#include "pow.h"
#include "goniometric.h"
#define OUTPUT_PARAMS params         /* colour_output.h's run-time constants: in this kernel's params */
#include "colour_output.h"

#ifndef POW_IMPL
#define POW_IMPL POW_EXP2
#endif

/* 3t^2 - 2t^3 on t = clamp((x - edge0)/(edge1 - edge0)); a hard step x >= edge0 where edge1 == edge0
 * (the host passes equal edges for softness 0, as in OpenGL's hard spot cutoff). */
inline float edge_factor(float edge0, float edge1, float x)
{
    if (edge1 == edge0)
        return x >= edge0 ? 1.0f : 0.0f;
    float t = clamp((x - edge0) / (edge1 - edge0), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

/* Flap (barndoor) window along one axis of the Warn light frame: 1 inside [lo, hi], 0 outside,
 * ramped over `soft` units inside each edge. Computed as a ratio so an unbounded flap (+-1e30)
 * never forms lo + soft (which would round back to lo). */
inline float flap_factor(float lo, float hi, float soft, float q)
{
    if (soft > 0.0f) {
        float a = clamp((q - lo) / soft, 0.0f, 1.0f);
        float b = clamp((hi - q) / soft, 0.0f, 1.0f);
        return a * a * (3.0f - 2.0f * a) * b * b * (3.0f - 2.0f * b);
    }
    return (q >= lo && q <= hi) ? 1.0f : 0.0f;
}

/* Diffuse and specular of one light with unit L (surface -> light), before colour and attenuation.
 * Returns 0 in both where N.L <= 0 (light behind the surface). */
inline float2 lobe(float3 N, float3 V, float3 L, float shininess)
{
    float ndotl = dot(N, L);
    if (ndotl <= 0.0f)
        return (float2)(0.0f, 0.0f);
#ifdef SPECULAR_PHONG
    /* V.R with R = 2(N.L)N - L, without forming R */
    float c = 2.0f * ndotl * dot(N, V) - dot(L, V);
#else
    float3 H = normalize(L + V);
    float c = dot(N, H);
#endif
    return (float2)(ndotl, spec_pow(fmax(c, 0.0f), shininess));
}

__kernel void shade(__constant ShadeParams *params,
                    __constant Light *lights,
                    __constant Material *materials,
                    __global const float *tables,  /* goniometric lights' intensity tables (goniometric.h) */
                    __global const float *planes,
                    __global const int *matid,
                    const int n_pixels,
                    __global float *out        /* n_pixels x OUTPUT_CH, interleaved: RGBA, or with
                                                  OUTPUT_SPACE that space's channels + alpha */
#ifdef WRITE_AOVS
                    , __global float *aovs     /* 9 planes: ambient+emission RGB, diffuse RGB, specular RGB */
#endif
                    )
{
    const int i = get_global_id(0);
    /* element k * n_pixels + i of a plane array, in size_t: as int it overflowed past 2^31 elements
     * (12 planes of 179 M pixels), below the 2^29 - 1 pixels the host allows */
#define AT(k) ((size_t)(k) * (size_t)n_pixels + (size_t)i)
    if (i >= n_pixels)
        return;

    float3 N = (float3)(planes[AT(3)], planes[AT(4)], planes[AT(5)]);
    float len2 = dot(N, N);
    if (!(len2 > 0.0f)) {                           /* background: early exit */
        STORE_OUTPUT(params->background.xyz, 0.0f, i, out);
#ifdef WRITE_AOVS
        for (int k = 0; k < 9; ++k) aovs[AT(k)] = 0.0f;
#endif
        return;
    }
    N *= rsqrt(len2);                               /* renormalise interpolated normals */
    const float3 P = (float3)(planes[i], planes[AT(1)], planes[AT(2)]);

#ifdef HAS_MATID
    /* The host refuses ids outside the table on surface pixels; the clamp keeps the read inside it
     * whatever a caller gives (as the fast kernel's). */
    __constant Material *m = &materials[clamp(matid[i], 0, params->n_materials - 1)];
#else
    __constant Material *m = &materials[0];
#endif
#ifdef HAS_ALBEDO
    const float3 kd = (float3)(planes[AT(6)], planes[AT(7)], planes[AT(8)]);
#else
    const float3 kd = m->diffuse.xyz;
#endif
#ifdef HAS_SPECULAR
    const float3 ks = (float3)(planes[AT(9)], planes[AT(10)], planes[AT(11)]);
#else
    const float3 ks = m->specular.xyz;
#endif
    const float ns = m->shininess;

    const float3 to_eye = params->eye.xyz - P;
#ifdef VIEWER_INFINITE
    const float3 V = params->view_dir.xyz;
#else
    const float3 V = normalize(to_eye);
#endif

    float3 diffuse = (float3)(0.0f);   /* sum of att*spot*I_l*max(N.L,0) */
    float3 specular = (float3)(0.0f);  /* sum of att*spot*I_l*S_l */

    const int n_dir = params->n_lights[LIGHT_DIRECTIONAL];
    const int n_point = params->n_lights[LIGHT_POINT];
    const int n_spot = params->n_lights[LIGHT_SPOT];
    const int n_warn = params->n_lights[LIGHT_WARN];
    const int n_gonio = params->n_lights[LIGHT_GONIOMETRIC];
    int l = 0;

    /* Directional: L = -direction, no attenuation. */
    for (int e = l + n_dir; l < e; ++l) {
        const float3 L = -lights[l].direction.xyz;
        float ndotl = dot(N, L);
        if (ndotl <= 0.0f) continue;
#if defined(VIEWER_INFINITE) && !defined(SPECULAR_PHONG)
        float c = dot(N, lights[l].halfway.xyz);   /* H is constant: precomputed on the host */
        float2 ds = (float2)(ndotl, spec_pow(fmax(c, 0.0f), ns));
#else
        float2 ds = lobe(N, V, L, ns);
#endif
        diffuse += lights[l].color.xyz * ds.x;
        specular += lights[l].color.xyz * ds.y;
    }

    /* Point: attenuation 1/(a0 + a1 d + a2 d^2), none beyond `range`. */
    for (int e = l + n_point; l < e; ++l) {
        float3 Lv = lights[l].position.xyz - P;
        float d = length(Lv);
        if (!(d > 0.0f) || d > lights[l].position.w) continue;   /* d = 0: L undefined, no light */
        float3 L = Lv / d;
        float2 ds = lobe(N, V, L, ns);
        if (ds.x <= 0.0f) continue;
        const float4 a = lights[l].attenuation;
        float3 I = lights[l].color.xyz / (a.x + d * (a.y + d * a.z));
        diffuse += I * ds.x;
        specular += I * ds.y;
    }

    /* Spot: cos^a of the angle to the axis, soft-edged cone cut at the cutoff half-angle. */
    for (int e = l + n_spot; l < e; ++l) {
        float3 Lv = lights[l].position.xyz - P;
        float d = length(Lv);
        if (!(d > 0.0f) || d > lights[l].position.w) continue;   /* d = 0: L undefined, no light */
        float3 L = Lv / d;
        const float4 cone = lights[l].cone;
        float cos_axis = -dot(L, lights[l].direction.xyz);
        float s = edge_factor(cone.x, cone.y, cos_axis);
        if (s <= 0.0f) continue;
        s *= falloff_pow(fmax(cos_axis, 0.0f), cone.z);
        float2 ds = lobe(N, V, L, ns);
        const float4 a = lights[l].attenuation;
        float3 I = lights[l].color.xyz * (s / (a.x + d * (a.y + d * a.z)));
        diffuse += I * ds.x;
        specular += I * ds.y;
    }

    /* Warn: concentration cos^c, cone, and flaps: a box in the light frame (x, y, z = axis). */
    for (int e = l + n_warn; l < e; ++l) {
        float3 Lv = lights[l].position.xyz - P;
        float d = length(Lv);
        if (!(d > 0.0f) || d > lights[l].position.w) continue;   /* d = 0: L undefined, no light */
        float3 L = Lv / d;
        const float4 cone = lights[l].cone;
        const float3 axis = lights[l].direction.xyz;
        float cos_axis = -dot(L, axis);
        float s = edge_factor(cone.x, cone.y, cos_axis);
        if (s <= 0.0f) continue;
        const float3 q = -Lv;                       /* P relative to the light */
        s *= flap_factor(lights[l].flap_min.x, lights[l].flap_max.x, cone.w, dot(q, lights[l].frame_x.xyz));
        s *= flap_factor(lights[l].flap_min.y, lights[l].flap_max.y, cone.w, dot(q, lights[l].frame_y.xyz));
        s *= flap_factor(lights[l].flap_min.z, lights[l].flap_max.z, cone.w, dot(q, axis));
        if (s <= 0.0f) continue;
        s *= falloff_pow(fmax(cos_axis, 0.0f), cone.z);
        float2 ds = lobe(N, V, L, ns);
        const float4 a = lights[l].attenuation;
        float3 I = lights[l].color.xyz * (s / (a.x + d * (a.y + d * a.z)));
        diffuse += I * ds.x;
        specular += I * ds.y;
    }

    /* Goniometric: I_l times the table's candela toward P (bilinear in gamma, C), attenuated. */
    for (int e = l + n_gonio; l < e; ++l) {
        float3 Lv = lights[l].position.xyz - P;
        float d = length(Lv);
        if (!(d > 0.0f) || d > lights[l].position.w) continue;   /* d = 0: L undefined, no light */
        float3 L = Lv / d;
        float2 ds = lobe(N, V, L, ns);
        if (ds.x <= 0.0f) continue;
        float s = goniometric_candela(tables, &lights[l], -L);
        const float4 a = lights[l].attenuation;
        float3 I = lights[l].color.xyz * (s / (a.x + d * (a.y + d * a.z)));
        diffuse += I * ds.x;
        specular += I * ds.y;
    }

    const float3 base = m->emission.xyz + m->ambient.xyz * params->ambient.xyz;
    float3 colour = base + kd * diffuse + ks * specular;

    if (params->fog_mode != FOG_NONE) {
        /* planar: depth along the view axis, 0 for a point behind the camera (as the reference) */
        float r = params->fog_planar ? fmax(dot(-to_eye, params->forward.xyz), 0.0f) : length(to_eye);
        const float4 fp = params->fog;
        float f;
        if (params->fog_mode == FOG_EXP)       f = exp(-fp.x * r);
        else if (params->fog_mode == FOG_EXP2) { float t = fp.x * r; f = exp(-t * t); }
        else                                   f = clamp((fp.z - r) / (fp.z - fp.y), 0.0f, 1.0f);
        /* full fog (f = 0) is the fog colour: f * colour is 0 * inf = NaN for a radiance beyond float32 */
        colour = f > 0.0f ? f * colour + (1.0f - f) * params->fog_color.xyz : params->fog_color.xyz;
    }
    STORE_OUTPUT(colour, 1.0f, i, out);
#ifdef WRITE_AOVS
    const float3 dif = kd * diffuse, spe = ks * specular;
    aovs[AT(0)] = base.x; aovs[AT(1)] = base.y; aovs[AT(2)] = base.z;
    aovs[AT(3)] = dif.x;  aovs[AT(4)] = dif.y;  aovs[AT(5)] = dif.z;
    aovs[AT(6)] = spe.x;  aovs[AT(7)] = spe.y;  aovs[AT(8)] = spe.z;
#endif
}
#undef AT
