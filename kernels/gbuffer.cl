/* gbuffer.cl: procedural G-buffers by ray casting spheres and infinite planes.
 *
 * Provides the kernel `raycast`: one work-item per pixel; writes planar P (world), N (world, unit),
 * and the material id of the nearest hit. Misses get P = N = 0 and matid 0 (background by the
 * N = 0 rule of shade.cl).
 * Camera: `cam` holds the world-from-camera matrix rows 0..2 as three float4 (row-major 3x4);
 * the ray of pixel (i, j) in camera space is (x tan_x, y tan_y, -1) with x, y the pixel centre in
 * [-1, 1] (+y up, row 0 at the top): the camera looks down its -Z.
 * Written with plain arithmetic and SQRT (clang's __builtin_sqrtf, an LLVM intrinsic, where the
 * compiler is clang): PoCL's built-in dot/normalize/sqrt stay calls into its library and keep the
 * work-items from being vectorised (see fast_math.h).
 */
#ifdef __clang__
#define SQRT(x) __builtin_sqrtf(x)
#else
#define SQRT(x) sqrt(x)
#endif
#define DOT3(a, b) ((a).x * (b).x + (a).y * (b).y + (a).z * (b).z)

__kernel void raycast(const float4 cam0, const float4 cam1, const float4 cam2,
                      const float tan_x, const float tan_y, const int width, const int height,
                      __constant float4 *spheres,    /* xyz centre, w radius (world) */
                      __constant int *sphere_mat,
                      const int n_spheres,
                      __constant float4 *planes,     /* xyz unit normal n, w offset: n.P = w */
                      __constant int *plane_mat,
                      const int n_planes,
                      __global float *out_planes,    /* 6 planes: P xyz, N xyz */
                      __global int *matid)
{
    const int i = get_global_id(0), j = get_global_id(1);
    if (i >= width || j >= height)
        return;
    const int n_pixels = width * height, p = j * width + i;

    float3 dc = (float3)((2.0f * (i + 0.5f) / width - 1.0f) * tan_x,
                         (1.0f - 2.0f * (j + 0.5f) / height) * tan_y, -1.0f);        /* camera space */
    const float3 eye = (float3)(cam0.w, cam1.w, cam2.w);                                /* world */
    float3 d = (float3)(DOT3(cam0, dc), DOT3(cam1, dc), DOT3(cam2, dc));                  /* world */
    d *= 1.0f / SQRT(DOT3(d, d));

    float best = 3.0e38f;
    float3 n = (float3)(0.0f);
    int id = 0;
    for (int s = 0; s < n_spheres; ++s) {
        float3 oc = eye - spheres[s].xyz;
        float r = spheres[s].w;
        float b = DOT3(oc, d);
        /* disc = r^2 - |f|^2 with f = oc - b d, the centre's offset from the ray, rather than
         * b^2 - (|oc|^2 - r^2): for a sphere far from the eye that difference of two large squares
         * cancelled to 1e-5 of the distance in P (Haines et al., Ray Tracing Gems, ch. 7) */
        float3 f = oc - b * d;
        float disc = r * r - DOT3(f, f);
        if (disc < 0.0f) continue;
        float t = -b - SQRT(disc);
        if (t > 1e-4f && t < best) {
            best = t;
            n = (eye + t * d - spheres[s].xyz) / r;
            id = sphere_mat[s];
        }
    }
    for (int k = 0; k < n_planes; ++k) {
        float denom = DOT3(planes[k], d);
        if (denom < 1e-8f && denom > -1e-8f) continue;
        float t = (planes[k].w - DOT3(planes[k], eye)) / denom;
        if (t > 1e-4f && t < best) {
            best = t;
            n = denom < 0.0f ? planes[k].xyz : -planes[k].xyz;   /* face the camera */
            id = plane_mat[k];
        }
    }
    float3 P = (float3)(0.0f);
    if (best < 3.0e38f)
        P = eye + best * d;
    out_planes[0 * n_pixels + p] = P.x; out_planes[1 * n_pixels + p] = P.y; out_planes[2 * n_pixels + p] = P.z;
    out_planes[3 * n_pixels + p] = n.x; out_planes[4 * n_pixels + p] = n.y; out_planes[5 * n_pixels + p] = n.z;
    matid[p] = id;
}
