"""The NumPy reference of the lighting model: obvious, float64, written like the equations.

It shares nothing with the kernel path but the scene and G-buffer inputs and their checks (the
material table in force, shading.scene_materials): it works in world space (a view-space G-buffer
is moved to world with the camera matrix), reads lights from the Scene as written in the file, and
loops over them in file order. (The host of the kernels takes one convention from here,
HALFWAY_MIN_LENGTH, rather than state it twice.) Vectors: P the world position of the surface, N
its unit world normal, V the unit vector from P toward the viewer, L the unit vector from P toward
the light; d the distance from P to the light, r from the eye to P, in scene (world) units.

Per pixel and RGB channel:
    I = emission + ka*Ia + sum_l att_l * spot_l * I_l * [kd*max(N.L, 0) + ks*S_l]
    S_l = (N.H)^ns, H = normalize(L + V)           (Blinn; H = 0 where |L + V| <= HALFWAY_MIN_LENGTH)
        = (V.R)^ns, R = 2(N.L)N - L                (Phong), both 0 where N.L <= 0, base clamped at 0
    att_l = 1/(a0 + a1 d + a2 d^2) (1 for directional), 0 beyond the light's range and where
            att_l * max(I_l) (goniometric: times the table's peak candela) < [shading] light_threshold
    spot_l = 1 (point), edge(cos angle) * cos^a (spot), edge * flaps * cos^c (Warn),
             candela(gamma, C) (goniometric: bilinear in the light's table, 0 outside its vertical range)
    then fog: C = f C + (1 - f) fog_color with f = exp(-k r), exp(-(k r)^2) or (end - r)/(end - start)
"""
from __future__ import annotations

import math

import numpy as np

from .gbuffer import GBuffer, load_gbuffer
from .scene import Material, Scene


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _normalize(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


#: |L + V| at or below this (unit L and V less than 1e-6 rad from opposite: the light shines straight
#: at the viewer, up to rounding) leaves Blinn's H undefined: it is taken as 0, no highlight. A
#: rounding residue of L + V (~1e-17 after a change of space) would otherwise be normalised into an
#: arbitrary direction. shading.pack_lights applies it to a directional light with an infinite viewer.
HALFWAY_MIN_LENGTH = 1e-6


def _normalize_or_zero(v, min_length: float = 0.0):
    """v / |v|, and 0 where |v| <= min_length (as OpenCL's normalize(0) gives for 0)."""
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > min_length)


def smooth_edge(edge0: float, edge1: float, x):
    """3t^2 - 2t^3 of t = clamp((x - edge0)/(edge1 - edge0)); a hard step x >= edge0 where edge0 == edge1."""
    if edge1 == edge0:
        return (x >= edge0).astype(np.float64)
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def flap_window(lo: float, hi: float, soft: float, q):
    """1 inside [lo, hi], 0 outside, with smoothstep ramps `soft` wide inside each edge."""
    if soft > 0:
        a = np.clip((q - lo) / soft, 0.0, 1.0)
        b = np.clip((hi - q) / soft, 0.0, 1.0)
        return a * a * (3 - 2 * a) * b * b * (3 - 2 * b)
    return ((q >= lo) & (q <= hi)).astype(np.float64)


def cone_factor(light, L):
    """Spot/Warn cone and falloff cos^a of the angle between -L and the light's axis."""
    axis = _normalize(np.asarray(light.direction, np.float64))
    cos_axis = _dot(-L, axis)
    edge = smooth_edge(math.cos(math.radians(light.half_angle)),
                       math.cos(math.radians(light.half_angle - light.softness)), cos_axis)
    falloff = np.power(np.maximum(cos_axis, 0.0), light.exponent) if light.exponent > 0 else 1.0
    return edge * falloff


def warn_flaps(light, P):
    """The flap box of a Warn light: frame z = axis, y = up made orthogonal to it, x = y cross z."""
    z = _normalize(np.asarray(light.direction, np.float64))
    up = np.asarray(light.up, np.float64)
    y = _normalize(up - np.dot(up, z) * z)
    x = np.cross(y, z)
    q = P - np.asarray(light.position, np.float64)     # the point in the light's frame, world units
    softness = light.flap_softness
    return (flap_window(*light.flaps.x, softness, q @ x) * flap_window(*light.flaps.y, softness, q @ y)
            * flap_window(*light.flaps.z, softness, q @ z))


def bilinear_candela(photometry, gamma, c):
    """The table's candela at vertical angles gamma and horizontal angles c (degrees, c in [0, 360]):
    bilinear between the four surrounding samples; 0 outside the vertical range."""
    v, h, cd = photometry.vertical, photometry.horizontal, photometry.candela
    i = np.clip(np.searchsorted(v, gamma, side="right") - 1, 0, len(v) - 2)   # v[i] <= gamma < v[i+1]
    j = np.clip(np.searchsorted(h, c, side="right") - 1, 0, len(h) - 2)
    s = (gamma - v[i]) / (v[i + 1] - v[i])
    t = (c - h[j]) / (h[j + 1] - h[j])
    value = ((1 - s) * (1 - t) * cd[j, i] + s * (1 - t) * cd[j, i + 1]
             + (1 - s) * t * cd[j + 1, i] + s * t * cd[j + 1, i + 1])
    return np.where((gamma >= v[0]) & (gamma <= v[-1]), value, 0.0)


def goniometric_factor(light, L):
    """candela(gamma, C) toward each point: gamma = angle between -L and the axis (nadir); C from
    e0 (`up` made orthogonal to the axis) toward e90 = e0 x axis, counter-clockwise seen from above."""
    axis = _normalize(np.asarray(light.direction, np.float64))
    up = np.asarray(light.up, np.float64)
    e0 = _normalize(up - np.dot(up, axis) * axis)
    e90 = np.cross(e0, axis)
    toward_point = -L                                   # unit, from the light toward the point
    gamma = np.degrees(np.arccos(np.clip(_dot(toward_point, axis), -1.0, 1.0)))
    c = np.mod(np.degrees(np.arctan2(_dot(toward_point, e90), _dot(toward_point, e0))), 360.0)
    return bilinear_candela(light.photometry, gamma, c)


def light_terms(scene: Scene, light, P, N, V):
    """One light's uncoloured terms at every pixel: (factor, n_dot_l, lit, base) with factor =
    att * spot (the light's attenuation times its cone, flaps or candela), n_dot_l = max(N.L, 0),
    lit = N.L > 0, and base = N.H (Blinn) or V.R (Phong) before the power; the caller raises base
    to ns and multiplies by I_l. P, N, V: world space, as in shade."""
    if light.type == "directional":
        L = np.broadcast_to(-_normalize(np.asarray(light.direction, np.float64)), P.shape)
        factor = np.ones(P.shape[:-1])
    else:
        to_light = np.asarray(light.position, np.float64) - P
        d = np.linalg.norm(to_light, axis=-1)
        # a light at the point seen (d = 0): L is undefined, the light adds nothing there
        L = to_light / np.where(d > 0, d, 1.0)[..., None]
        a0, a1, a2 = light.attenuation
        with np.errstate(divide="ignore"):
            factor = 1.0 / (a0 + a1 * d + a2 * d * d)
        factor = np.where((d > 0) & (d <= light.range), factor, 0.0)
        threshold = scene.shading.light_threshold
        if threshold > 0:     # [shading] light_threshold: the light ends where att * its peak falls below it
            factor = np.where(factor * light.peak_intensity >= threshold, factor, 0.0)
        if light.type in ("spot", "warn"):
            factor = factor * cone_factor(light, L)
        if light.type == "warn":
            factor = factor * warn_flaps(light, P)
        if light.type == "goniometric":
            factor = factor * goniometric_factor(light, L)
    n_dot_l = _dot(N, L)
    lit = n_dot_l > 0
    if scene.shading.specular == "blinn":
        # where L = -V, H is undefined: taken as 0 (no highlight; HALFWAY_MIN_LENGTH). The kernels
        # differ only within 1e-5 of L = -V, where N.L > 0 needs N.V < 0 (a back-facing normal)
        H = _normalize_or_zero(L + V, HALFWAY_MIN_LENGTH)
        base = _dot(N, H)
    else:
        R = 2.0 * n_dot_l[..., None] * N - L
        base = _dot(V, R)
    return factor, np.where(lit, n_dot_l, 0.0), lit, base


def shade(scene: Scene, gbuffer: GBuffer | None = None, *, device=None, aovs: bool = False, size=None):
    """Same contract as phongcl.shade ([shading] light_threshold included): (H, W, 4) float32
    linear RGBA; with aovs=True also the passes."""
    if gbuffer is None:
        gbuffer = load_gbuffer(scene, size=size, device=device)
    from .shading import scene_materials  # the material table in force (validation of matid)

    materials: tuple[Material, ...] = scene_materials(scene, gbuffer)
    cam = scene.camera.world_from_camera()
    P = gbuffer.position.astype(np.float64)
    N = gbuffer.normal.astype(np.float64)
    if gbuffer.space == "view":                         # move the G-buffer into world space
        P = P @ cam[:3, :3].T + cam[:3, 3]
        N = N @ cam[:3, :3].T
    hit = gbuffer.hit
    N = _normalize_or_zero(N)                            # background: N = 0 stays 0

    eye = cam[:3, 3]
    camera_z = cam[:3, 2] / np.linalg.norm(cam[:3, 2])  # toward the viewer
    if scene.shading.viewer == "local":
        V = _normalize(np.where(hit[..., None], eye - P, camera_z))
    else:
        V = np.broadcast_to(camera_z, P.shape)

    # ids as stored (a GBuffer built in Python may hold float ones): whole numbers, as indices; a
    # background pixel's id is never used (material 0 there)
    mat_index = (np.where(hit, np.rint(gbuffer.matid), 0).astype(np.int64) if gbuffer.matid is not None
                 else np.zeros(gbuffer.shape, np.int64))
    def per_pixel(attr):                                 # a material value at every pixel
        return np.array([getattr(m, attr) for m in materials], np.float64)[mat_index]

    ka, kd, ks, emission = per_pixel("ka"), per_pixel("kd"), per_pixel("ks"), per_pixel("emission")
    ns = per_pixel("shininess")
    if gbuffer.albedo is not None:
        kd = gbuffer.albedo.astype(np.float64)
    if gbuffer.specular is not None:
        ks = gbuffer.specular.astype(np.float64)

    diffuse = np.zeros(P.shape)
    specular = np.zeros(P.shape)
    for light in scene.lights:
        factor, n_dot_l, lit, base = light_terms(scene, light, P, N, V)
        S = np.where(lit, np.power(np.maximum(base, 0.0), ns), 0.0)
        I_l = np.asarray(light.color, np.float64) * light.intensity
        diffuse += (factor * n_dot_l)[..., None] * I_l
        specular += (factor * S)[..., None] * I_l

    ambient_emission = emission + ka * np.asarray(scene.shading.ambient)
    colour = ambient_emission + kd * diffuse + ks * specular

    fog = scene.fog
    if fog.mode != "none":
        if fog.distance == "radial":
            r = np.linalg.norm(P - eye, axis=-1)
        else:
            r = np.maximum(_dot(P - eye, -camera_z), 0.0)   # a point behind the camera: no fog (exp(+k|r|) grew)
        if fog.mode == "exp":
            f = np.exp(-fog.density * r)
        elif fog.mode == "exp2":
            f = np.exp(-(fog.density * r) ** 2)
        else:
            f = np.clip((fog.end - r) / (fog.end - fog.start), 0.0, 1.0)
        colour = f[..., None] * colour + (1.0 - f[..., None]) * np.asarray(fog.color)

    out = np.zeros(gbuffer.shape + (4,), np.float64)
    out[..., :3] = np.where(hit[..., None], colour, np.asarray(scene.shading.background))
    out[..., 3] = hit
    out = out.astype(np.float32)
    if not aovs:
        return out
    keep = hit[..., None]
    passes = {"ambient_emission": np.where(keep, ambient_emission, 0.0), "diffuse": np.where(keep, kd * diffuse, 0.0),
              "specular": np.where(keep, ks * specular, 0.0)}
    return out, {k: v.astype(np.float32) for k, v in passes.items()}
