"""FLOPs per pixel-light of each kernel variant, counted by hand from the equations the kernel
evaluates (kernels/shade.cl), for the compute roofline.

Counting rules (the usual ones for rooflines):
  +, -, *, /, min, max, one clamp side: 1 each; a fused x*a+b: 2; sqrt, rsqrt, log2, exp2: 1 each;
  dot of two 3-vectors: 5 (3 mul + 2 add); comparisons and branches: 0.
Work that depends on the pixel only (N.V, normalising N and V, fog) is per pixel and not counted;
work that depends on the light only (its colour times intensity, cosines of its cone, the constant
halfway vector of a directional light under an infinite viewer) is done on the host: 0.
Every pixel-light of the image is counted, as the rate is (W x H x lights per kernel second, the
issue's definition): background pixels, and lights behind the surface, out of range or outside a
cone, which the kernels skip, count as done. So a kernel's % of roofline compares its rate with the
roof's rate for the same count; it overstates how busy the FMA units are, and can pass 100% where
few pixel-lights are lit. The headline G-buffer (spheres, 1080p, 16 point lights): 34% of the
pixels are background, 58% of the counted pixel-lights are lit (workload.lobe_fractions); the
512x512 sweep's 64 Warn lights light 7%, spot lights 26%.

Per pixel-light, point light, Blinn, local viewer:
  Lv = pos - P 3 | d = sqrt(Lv.Lv) 6 | L = Lv * (1/d) 4 | N.L 5
  H = normalize(L + V): 3 + 5 + 1 (rsqrt) + 3 = 12 | N.H and max(.,0) 6 | pow 3 (log2, mul, exp2)
  attenuation a0 + d (a1 + d a2) 4, I = colour / att 4 | diffuse += I N.L 6, specular += I S 6
  = 59
Phong replaces H and N.H (18) by V.R = 2 (N.L)(N.V) - L.V and max: 2 + 5 + 1 + 1 = 9  ->  50.
"""
from __future__ import annotations

import math

# Pieces, FLOPs each (see the module docstring).
TO_LIGHT = 3 + 6 + 4            # Lv, d, L: point, spot and Warn (goniometric lights are not counted)
N_DOT_L = 5
HALFWAY = 12 + 6                # H = normalize(L + V), then max(N.H, 0)
HALFWAY_CONSTANT = 6            # N.H with the host's constant H, max
REFLECTION = 9                  # V.R = 2 (N.L)(N.V) - L.V, max
ATTENUATION = 8                 # a0 + d (a1 + d a2), colour / att
ACCUMULATE = 12                 # diffuse and specular RGB: colour * term + sum
DIRECTIONAL_COLOUR = 0          # the light's colour is already premultiplied on the host
SPOT_CONE = 6 + 9 + 4           # cos to the axis (dot, negate), smooth edge, cos^a (max, log2, mul, exp2)
WARN_FLAPS = 3 + 15 + 3 * 17 + 3   # q = -Lv, q in the light frame, three soft windows, their product

POW_FLOPS = {"pow": 3, "powr": 3, "native_powr": 3, "exp2": 3, "schlick": 4}


def pow_flops(impl: str, shininess: float | None) -> int:
    """x^n: the library functions count as log2, mul, exp2 (3); Schlick's x / (n - n x + x) is 4;
    repeated squaring is one product per squaring and per set bit beyond the first: the needed
    products (pow.h's loop also squares once after the top bit and multiplies 1 by the first
    power, 2 more, not counted: 7 executed for n = 32 against 5)."""
    if impl == "squaring":
        n = 32.0 if shininess is None else float(shininess)   # the spheres' mixed table: 32 as typical
        if not (n.is_integer() and 1 <= n <= 65535):
            return 3                                          # the kernel falls back to exp2
        return int(math.floor(math.log2(n))) + bin(int(n)).count("1") - 1
    return POW_FLOPS[impl]


def flops_per_pixel_light(specular: str, viewer: str, kind: str, pow_impl: str = "exp2",
                          shininess: float | None = None) -> int:
    """Hand-counted FLOPs of one light at one pixel for a kernel variant."""
    if specular not in ("phong", "blinn") or viewer not in ("local", "infinite"):
        raise ValueError(f"unknown variant {specular}/{viewer}")
    if specular == "blinn":
        if kind == "directional" and viewer == "infinite":
            lobe = HALFWAY_CONSTANT
        else:
            lobe = HALFWAY
    else:
        lobe = REFLECTION
    total = N_DOT_L + lobe + pow_flops(pow_impl, shininess) + ACCUMULATE
    if kind == "directional":
        return total + DIRECTIONAL_COLOUR
    total += TO_LIGHT + ATTENUATION
    if kind in ("spot", "warn"):
        total += SPOT_CONE
    if kind == "warn":
        total += WARN_FLAPS
    if kind not in ("point", "spot", "warn"):
        raise ValueError(f"unknown light kind {kind!r}")
    return total


#: The fast kernel's own arithmetic per point light (kernels/shade_fast.cl, -DATT_NO_LINEAR, exp2 pow,
#: local viewer), counted by the same rules, for comparison with the model's count above (which the
#: roofline and the speed targets use, as the issue defines them):
#:   both: L d = pos - P 3, |L d|^2 3 FMAs 6, N.(L d) 5 | x^n 3 | S att 1 | diffuse and specular RGB 12
#:   Blinn (59, the same as the model's): 1/d 1, N.L 1, h = L + V 6, N.h 5, |h|^2 6, att_den 2,
#:     one reciprocal for 1/att_den and 1/|h|^2 3, att 1, c^2 3, fd 1
#:   Phong (47, the model's 50): att_den 2, d^2 att_den^2 3 and its cap 1, its rsqrt 1, 1/d 1, V.R =
#:     (R_V.L d)/d 6 (R_V = 2 (N.V) N - V formed once per pixel, not per light), att 2, fd 1
#: Phong's share of the roof counted by the kernel's own FLOPs is so 47/50 of the model-count figure.
FAST_POINT_FLOPS = {"blinn": 59, "phong": 47}

# Bytes each pixel moves: P and N planes (6 float32) and the material id read, RGBA float32 written.
BYTES_PER_PIXEL = 6 * 4 + 4 + 16


def arithmetic_intensity(flops_per_pl: int, lights: int) -> float:
    """FLOPs per byte of DRAM traffic for one frame (lights and materials sit in constant memory)."""
    return flops_per_pl * lights / BYTES_PER_PIXEL

