"""The fast path (kernels/shade_fast.cl, phongcl.fast) against the float64 NumPy reference.

Error bound of the fast path, stated once and used by every comparison below:
    |fast - reference| <= 1e-4 where |reference| <= 1, and <= 1e-4 * |reference| above 1
(the same bound the readable kernel is held to). It comes from fast_math.h's approximations:
1/sqrt and 1/x to 8e-8 (2.2e-7 on the AVX path), log2 to 1.1e-5 relative, which bounds the specular
term's absolute error by 1.1e-5/e per unit of ks * I_l * att whatever the shininess (see
fast_math.h), exp2 to 2.4e-7; specular terms below 2^-24 are skipped. What the approximations do
not bound is float32 itself: the power multiplies the base's rounding by ns, which the kernel keeps
small by forming Blinn's |L + V|^2 from the vector (the rim-light test below).
Culling and bands must not change the image at all: they are compared bit for bit.
"""
from dataclasses import replace

import numpy as np
import pyopencl as cl
import pytest

import testscenes as ts
from conftest import assert_close
from struct_probe import check_struct
from phongcl import colour_reference, fast, reference
from phongcl.benchmark.workload import light_dicts
from phongcl.gbuffer import finalize, procedural
from phongcl.runtime import load_source
from phongcl.scene import UNBOUNDED, SceneError, parse_scene
from phongcl.shading import ShadeStats
from phongcl.shading import shade as shade_any

ATOL = RTOL = 1e-4
LIGHTS = [light for kind in ts.LIGHTS.values() for light in kind]     # every kind, goniometric included


def run_fast(scene, gbuffer, device, **options):
    return fast.shade(scene, gbuffer, device, ShadeStats(), **options)


def check(scene, gbuffer, device, **options):
    got = run_fast(scene, gbuffer, device, **options)
    assert np.isfinite(got).all()
    assert_close(got, reference.shade(scene, gbuffer), atol=ATOL, rtol_above_one=RTOL)
    return got


# --- structs and math ---------------------------------------------------------------------------

_MACROS = {}


def _defines_macro(device, name):
    """Whether the device's OpenCL C compiler predefines `name` (which fast_math.h path it picks)."""
    key = (device.info.index, name)
    if key not in _MACROS:
        src = f"__kernel void k(__global int *o) {{\n#ifdef {name}\n o[0] = 1;\n#else\n o[0] = 0;\n#endif\n}}\n"
        prog = cl.Program(device.context, src).build()
        flag = np.zeros(1, np.int32)
        buf = cl.Buffer(device.context, cl.mem_flags.WRITE_ONLY, flag.nbytes)
        prog.k(device.queue, (1,), None, buf)
        cl.enqueue_copy(device.queue, flag, buf)
        _MACROS[key] = bool(flag[0])
    return _MACROS[key]


@pytest.mark.parametrize("struct_name", sorted(fast.FAST_STRUCTS))
def test_struct_matches_header(device, struct_name):
    """Each 4-byte slot of each field read back through the C struct, and sizeof."""
    check_struct(device, "shade_fast.h", struct_name, fast.FAST_STRUCTS[struct_name])


MATH_PROBE = """
__kernel void probe(__global const float *x, __global const float *n, __global float *out)
{
    const int i = get_global_id(0);
    const float16 v = LOAD(x, i), e = LOAD(n, i);
    STORE(out, 0, i, rsqrt_fast(v));
    STORE(out, 1, i, recip_fast(v));
    STORE(out, 2, i, log2_fast(v));
    STORE(out, 3, i, exp2_fast(-v));
    STORE(out, 4, i, (v <= 1.0f) ? pow_fast(v, e) : 0.0f);
    STORE(out, 5, i, rsqrt_accurate(v));
}
"""


@pytest.mark.parametrize("math", [None, "FAST_MATH_AVX", "FAST_MATH_PORTABLE"], ids=["default", "avx", "portable"])
def test_math_error_bounds(device, math):
    """The bounds fast_math.h states, over float values spread log-uniformly (1e-30 .. 1e30) and
    densely around 1 (where log2 and pow matter most, 1 itself and its float neighbours included);
    pow over exponents 0.5 .. 256. The AVX path is forced where the compiler targets an AVX CPU."""
    rng = np.random.default_rng(3)
    x = np.concatenate([np.geomspace(1e-30, 1e30, 1 << 14), rng.uniform(0.5, 2.0, 1 << 14),
                        rng.uniform(1e-3, 125.0, 1 << 14), np.ones(16),
                        1.0 + np.arange(-8, 8) * 2.0 ** -23]).astype(np.float32)
    n = np.exp2(rng.uniform(-1, 8, x.size)).astype(np.float32)
    loads = ("#define LOAD(p, i) ((float16)(" + ", ".join(f"(p)[16 * (i) + {k}]" for k in range(16)) + "))\n"
             "#define STORE(p, f, i, v) do { float16 t_ = (v); " +
             " ".join(f"(p)[(f) * get_global_size(0) * 16 + 16 * (i) + {k}] = t_.s{k:x};" for k in range(16)) +
             " } while (0)\n")
    defines = f"#define FAST_MATH {math}\n" if math else ""
    src = defines + load_source("fast_math.h") + loads + MATH_PROBE
    if math == "FAST_MATH_AVX" and not _defines_macro(device, "__AVX__"):
        pytest.skip("the OpenCL compiler does not target an AVX CPU")
    prog = cl.Program(device.context, src).build(options=["-cl-denorms-are-zero"])
    mf = cl.mem_flags
    out = np.empty((6, x.size), np.float32)
    bufs = [cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=a) for a in (x, n)]
    o_buf = cl.Buffer(device.context, mf.WRITE_ONLY, out.nbytes)
    prog.probe(device.queue, (x.size // 16,), None, *bufs, o_buf)
    cl.enqueue_copy(device.queue, out, o_buf)
    device.queue.finish()
    x64, n64 = x.astype(np.float64), n.astype(np.float64)
    avx = math == "FAST_MATH_AVX" or (math is None and _defines_macro(device, "__AVX__")
                                      and not _defines_macro(device, "__AVX512F__"))
    assert np.max(np.abs(out[0] * np.sqrt(x64) - 1)) <= (2.2e-7 if avx else 8e-8)
    assert np.max(np.abs(out[1] * x64 - 1)) <= (1.2e-7 if avx else 8e-8)
    assert np.max(np.abs(out[5] * np.sqrt(x64) - 1)) <= 8e-8
    one = x == 1.0
    assert np.all(out[5][one] == 1.0)
    if not avx:
        assert np.all(out[0][one] == 1.0) and np.all(out[1][one] == 1.0)
    log2 = np.log2(x64)
    assert np.max(np.abs(out[2] - log2) / np.maximum(np.abs(log2), 1.0)) <= 1.2e-5
    normal = x64 < 125.0                                 # 2^-x stays a normal float
    assert np.max(np.abs(out[3][normal] * np.exp2(x64[normal]) - 1)) <= 3e-7
    assert np.all(out[3][x64 > 127.0] <= 2.0 ** -126)     # flushed (0, or below the normal range)
    unit = x64 <= 1.0
    assert np.max(np.abs(out[4][unit] - x64[unit] ** n64[unit])) <= 5e-6


POW_INT_PROBE = """
__kernel void probe_int(__global const float *x, const int n, __global float *out)
{
    const int i = get_global_id(0), packs = get_global_size(0);
    STORE(out, 0, i, pow_int_fast(LOAD(x, i), n));
    float16 a = LOAD(x, i), b = LOAD(x, (i + 1) % packs);      /* two bases at once (point-light pairs) */
    pow_int_fast2(&a, &b, n);
    STORE(out, packs, i, a);
    STORE(out, 2 * packs, (i + 1) % packs, b);
}
"""


def test_pow_int_error_bound(device):
    """pow_int_fast(x, n) and both results of pow_int_fast2, x in (0, 1], every integer n = 1 ..
    FAST_POW_INT_MAX: relative error within the (n - 1) 2^-24 that fast_math.h states (plus one
    rounding of the float64 comparison)."""
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(0.9, 1.0, 1 << 12), np.geomspace(1e-3, 1.0, 1 << 12)]).astype(np.float32)
    loads = ("#define LOAD(p, i) ((float16)(" + ", ".join(f"(p)[16 * (i) + {k}]" for k in range(16)) + "))\n"
             "#define STORE(p, f, i, v) do { float16 t_ = (v); " +
             " ".join(f"(p)[16 * ((f) + (i)) + {k}] = t_.s{k:x};" for k in range(16)) + " } while (0)\n")
    prog = cl.Program(device.context, load_source("fast_math.h") + loads + POW_INT_PROBE).build(
        options=["-cl-denorms-are-zero"])
    mf = cl.mem_flags
    x_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=x)
    out = np.empty((3, x.size), np.float32)
    o_buf = cl.Buffer(device.context, mf.WRITE_ONLY, out.nbytes)
    kernel = cl.Kernel(prog, "probe_int")
    for n in range(1, fast.POW_INT_MAX + 1):
        kernel(device.queue, (x.size // 16,), None, x_buf, np.int32(n), o_buf)
        cl.enqueue_copy(device.queue, out, o_buf)
        exact = x.astype(np.float64) ** n
        tiny = exact < 1e-30                             # below the normal range: flushed, not compared
        for got in out:
            rel = np.abs(got[~tiny] / exact[~tiny] - 1)
            assert rel.max() <= n * 2.0 ** -24, n


ATAN2_PROBE = """
__kernel void probe_atan2(__global const float *y, __global const float *x, __global float *out)
{
    const int i = get_global_id(0);
    STORE(out, 0, i, atan2_fast(LOAD(y, i), LOAD(x, i)));
}
"""


@pytest.mark.parametrize("math", [None, "FAST_MATH_AVX", "FAST_MATH_PORTABLE"], ids=["default", "avx", "portable"])
def test_atan2_error_bound(device, math):
    """atan2_fast against numpy's float64 atan2: absolute error <= 4e-7 rad (fast_math.h) at every
    angle (all four quadrants, dense near the axes and the diagonals, where the octant reduction
    switches) and magnitude 1e-20 .. 1e20; atan2(0, 0) = 0."""
    rng = np.random.default_rng(9)
    n = 1 << 16
    angle = np.concatenate([rng.uniform(-np.pi, np.pi, n),
                            np.repeat(np.arange(-4, 5) * np.pi / 4, 256) + rng.normal(0, 1e-6, 9 * 256)])
    size = np.exp(rng.uniform(np.log(1e-20), np.log(1e20), angle.size))
    y = np.concatenate([np.sin(angle) * size, [0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1e-30, 1.0]])
    x = np.concatenate([np.cos(angle) * size, [0.0, 1.0, 0.0, 0.0, -1.0, 2.0, 1.0, 1e-30]])
    pad = -y.size % 16
    y = np.concatenate([y, np.ones(pad)]).astype(np.float32)
    x = np.concatenate([x, np.ones(pad)]).astype(np.float32)
    if math == "FAST_MATH_AVX" and not _defines_macro(device, "__AVX__"):
        pytest.skip("the OpenCL compiler does not target an AVX CPU")
    loads = ("#define LOAD(p, i) ((float16)(" + ", ".join(f"(p)[16 * (i) + {k}]" for k in range(16)) + "))\n"
             "#define STORE(p, f, i, v) do { float16 t_ = (v); " +
             " ".join(f"(p)[16 * (i) + {k}] = t_.s{k:x};" for k in range(16)) + " } while (0)\n")
    defines = f"#define FAST_MATH {math}\n" if math else ""
    prog = cl.Program(device.context, defines + load_source("fast_math.h") + loads + ATAN2_PROBE).build(
        options=["-cl-denorms-are-zero"])
    mf = cl.mem_flags
    bufs = [cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=a) for a in (y, x)]
    out = np.empty(y.size, np.float32)
    o_buf = cl.Buffer(device.context, mf.WRITE_ONLY, out.nbytes)
    cl.Kernel(prog, "probe_atan2")(device.queue, (y.size // 16,), None, *bufs, o_buf)
    cl.enqueue_copy(device.queue, out, o_buf)
    exact = np.arctan2(y.astype(np.float64), x.astype(np.float64))
    both_zero = (x == 0) & (y == 0)
    assert both_zero.sum() == 1 and out[both_zero][0] == 0.0
    assert np.abs(out[~both_zero] - exact[~both_zero]).max() <= 4e-7


# --- shading against the reference --------------------------------------------------------------

@pytest.mark.parametrize("specular", ["blinn", "phong"])
@pytest.mark.parametrize("viewer", ["local", "infinite"])
def test_spheres_match_reference(device, specular, viewer):
    """Procedural spheres (whole packs share a material), every supported light kind."""
    scene = ts.scene(LIGHTS, specular=specular, viewer=viewer, materials=[{}])
    gb = procedural("spheres", 61, 37, scene.camera, device=device)
    check(replace(scene, materials=None), gb, device, cull=False)


@pytest.mark.parametrize("specular", ["blinn", "phong"])
@pytest.mark.parametrize("shininess", [32.0, 37.5, 600.0], ids=["squared", "fractional", "above-squaring"])
def test_quadratic_attenuation_and_exponent_paths(device, specular, shininess):
    """Point lights with no linear attenuation term (the ATT_NO_LINEAR path) and one material
    whose exponent pow_int_fast takes (32) or leaves to exp2/log2 (37.5, and 600 above its range)."""
    lights = [dict(light, attenuation=[0.5, 0.0, 0.3]) for light in ts.LIGHTS["point"]] + ts.LIGHTS["directional"]
    scene = ts.scene(lights, specular=specular, materials=[{"shininess": shininess, "ks": [0.8, 0.8, 0.8]}])
    assert not fast.pack(scene, ts.synthetic_gbuffer(4, 4))[1]["attenuation"][2:4, 1].any()
    check(scene, ts.synthetic_gbuffer(37, 23, seed=11), device)


@pytest.mark.parametrize("kind", ["spot", "warn"])
@pytest.mark.parametrize("exponent", [6.0, 7.5, 300.0], ids=["squared", "fractional", "above-squaring"])
def test_cone_exponent_paths(device, kind, exponent):
    """cos^a of spot and Warn lights: an integer a up to 256 is packed for repeated squaring
    (FastLight.cone.w), any other a for exp2/log2; both against the reference."""
    lights = [dict(light, exponent=exponent) for light in ts.LIGHTS[kind]]
    scene = ts.scene(lights, specular="phong")
    cone = fast.pack(scene, ts.synthetic_gbuffer(4, 4))[1]["cone"]
    assert list(cone[:, 2]) == [exponent] * len(lights)
    assert list(cone[:, 3]) == [exponent if exponent == 6.0 else 0.0] * len(lights)
    check(scene, ts.synthetic_gbuffer(37, 23, seed=12), device)


# Point lights of the pair tests: lit from in front of the plane z = -5 (facing +Z), one behind it
# (N.L < 0 at every pixel, bright enough to show if it leaked in) and one whose range reaches no pixel.
_IN_FRONT = {"type": "point", "position": [1.0, 0.5, -2.0], "color": [1.0, 0.6, 0.3], "intensity": 3.0,
             "attenuation": [1.0, 0.0, 0.2]}
_BEHIND = {"type": "point", "position": [0.0, 0.0, -9.0], "intensity": 1000.0}
_OUT_OF_RANGE = {"type": "point", "position": [0.0, 6.0, -2.0], "intensity": 1000.0, "range": 0.5}
_RAKING = {"type": "point", "position": [-3.0, -0.5, -4.5], "color": [0.3, 0.5, 1.0], "intensity": 2.0,
           "attenuation": [0.5, 0.3, 0.1]}


@pytest.mark.parametrize("specular", ["blinn", "phong"])
@pytest.mark.parametrize("cull", [False, True])
@pytest.mark.parametrize("order", ["seen-first", "unseen-first"])
def test_point_lights_in_pairs_and_the_odd_one(device, specular, cull, order):
    """The fast kernel takes point lights two at a time (one pair's lanes masked per light) and the
    odd one alone: 1 to 6 lights where one of each pair lights no pixel (behind the surface or out
    of range) and the other does, in both orders, with and without culling."""
    seen, unseen = [_IN_FRONT, _RAKING, _IN_FRONT], [_BEHIND, _OUT_OF_RANGE, _BEHIND]
    pairs = [pair if order == "seen-first" else pair[::-1] for pair in zip(seen, unseen)]
    lights = [light for pair in pairs for light in pair]
    xs, ys = np.meshgrid(np.linspace(-2, 2, 37), np.linspace(-1.5, 1.5, 19))
    points = np.stack([xs, ys, np.full_like(xs, -5.0)], -1)
    normals = np.broadcast_to([0.0, 0.0, 1.0], points.shape)
    gb = finalize(points, normals, space="world")
    for count in range(1, len(lights) + 1):
        scene = ts.scene(lights[:count], specular=specular, materials=[{"shininess": 16.0, "ks": [0.6, 0.6, 0.6]}])
        got = check(scene, gb, device, cull=cull)
        seen_only = ts.scene([light for light in lights[:count] if light in seen], specular=specular,
                             materials=[{"shininess": 16.0, "ks": [0.6, 0.6, 0.6]}])
        assert_close(got, reference.shade(seen_only, gb), atol=ATOL, rtol_above_one=RTOL)   # no leak


@pytest.mark.parametrize("fog", sorted(ts.FOGS))
def test_synthetic_mixed_materials_and_fog(device, fog):
    """Random points and normals, a material id per pixel (mixed packs), background pixels, fog."""
    scene = ts.scene(LIGHTS, fog=ts.FOGS[fog])
    check(scene, ts.synthetic_gbuffer(37, 23, matid=True), device)


def test_albedo_and_specular_passes(device):
    gb = ts.synthetic_gbuffer(33, 17, albedo=True, seed=5)
    rng = np.random.default_rng(8)
    gb = replace(gb, specular=np.where(gb.hit[..., None], rng.uniform(0, 1, gb.position.shape), 0).astype(np.float32))
    check(ts.scene(LIGHTS, specular="phong"), gb, device)


@pytest.mark.parametrize("size", [(1, 1), (3, 2), (17, 1), (16, 16), (1, 19)])
def test_tiny_images(device, size):
    w, h = size
    check(ts.scene(LIGHTS), ts.synthetic_gbuffer(w, h, seed=w * 31 + h, background_fraction=0.3), device, cull=True)


@pytest.mark.parametrize("size", [(0, 8), (6, 0)], ids=["no-rows", "no-columns"])
def test_empty_gbuffer_gives_empty_images(device, size):
    """A G-buffer with no pixels shades to empty arrays of the reference's shapes (both engines, the
    AOV passes, a colour space), where it had raised ZeroDivisionError or a 0-byte buffer error."""
    h, w = size
    gb = ts.synthetic_gbuffer(8, 6, matid=True)
    empty = replace(gb, position=gb.position[:h, :w], normal=gb.normal[:h, :w], alpha=gb.alpha[:h, :w],
                    matid=gb.matid[:h, :w])
    scene = ts.scene(LIGHTS)
    ref_rgba, ref_passes = reference.shade(scene, empty, aovs=True)
    for engine in ("fast", "simple"):
        rgba, passes = shade_any(scene, empty, device=device, engine=engine, aovs=True)
        assert rgba.shape == ref_rgba.shape == (h, w, 4) and rgba.dtype == np.float32
        assert {k: v.shape for k, v in passes.items()} == {k: v.shape for k, v in ref_passes.items()}
        assert shade_any(scene, empty, device=device, engine=engine, space="hsv").shape == (h, w, 4)
        assert shade_any(scene, empty, device=device, engine=engine, space="y").shape == (h, w, 2)


def test_all_background(device):
    gb = ts.synthetic_gbuffer(20, 5, background_fraction=1.0)
    scene = ts.scene(LIGHTS, background=[0.25, 0.5, 0.75])
    got = check(scene, gb, device)
    np.testing.assert_array_equal(got, np.broadcast_to([0.25, 0.5, 0.75, 0.0], got.shape).astype(np.float32))


@pytest.mark.parametrize("flap_softness", [0.0, 0.25])
def test_warn_light_flaps_closed_form(device, flap_softness):
    """The Warn light of tests/test_closed_forms.py on the fast path: outside a flap exactly 0; inside,
    cos^c * N.L (N.L = 1) times each flap's smoothstep window (1 with hard edges)."""
    c = 3.0
    light = {"type": "warn", "position": [0, 0, 0], "direction": [0, 0, -1], "up": [0, 1, 0], "exponent": c,
             "cone": 80.0, "flaps": {"x": [-1.0, 1.0], "y": [-0.5, 2.0]}, "flap_softness": flap_softness}
    # Light frame: z = (0,0,-1), y = (0,1,0), x = y cross z = (-1,0,0): q_x = -P_x, q_y = P_y.
    pts = np.array([[-0.9, 0, -4], [-1.1, 0, -4], [0.9, 0, -4], [1.1, 0, -4], [0, 1.9, -4], [0, -0.6, -4],
                    [0.3, 0.2, -4], [-0.2, -0.45, -4]])
    q_x, q_y = -pts[:, 0], pts[:, 1]

    def window(q, lo, hi):
        if flap_softness == 0:
            return ((q >= lo) & (q <= hi)).astype(np.float64)
        a, b = np.clip((q - lo) / flap_softness, 0, 1), np.clip((hi - q) / flap_softness, 0, 1)
        return a * a * (3 - 2 * a) * b * b * (3 - 2 * b)

    cos = 4 / np.linalg.norm(pts, axis=1)
    expected = cos**c * window(q_x, -1.0, 1.0) * window(q_y, -0.5, 2.0)
    assert (expected == 0).sum() == 3 and (expected > 0).sum() == 5
    scene = parse_scene({"gbuffer": {"procedural": "plane"}, "shading": {"ambient": [0.0, 0.0, 0.0]},
                         "materials": [{"ka": [0, 0, 0], "kd": [1, 1, 1], "ks": [0, 0, 0], "shininess": 10.0}],
                         "lights": [light]})
    gb = finalize(pts[None], -pts[None], space="world")   # normals facing the light: N.L = 1
    assert fast.unsupported(scene, gb) is None
    got = shade_any(scene, gb, device=device, engine="fast")[0, :, :3]
    for channel in range(3):
        np.testing.assert_allclose(got[:, channel], expected, rtol=2e-5, atol=1e-7)
    assert np.all(got[expected == 0] == 0.0)


def test_portable_math_matches_reference(device):
    """The implementation-independent code path (what a GPU or non-x86 CPU runs)."""
    check(ts.scene(LIGHTS), ts.synthetic_gbuffer(29, 11, matid=True), device,
          defines={"FAST_MATH": "FAST_MATH_PORTABLE"})


@pytest.fixture(scope="module")
def blender():
    """The Blender Cycles scene shipped in scenes/ (640x360) and its G-buffer."""
    from phongcl.gbuffer import load_gbuffer
    from phongcl.scene import load_scene

    scene = load_scene(ts.SCENES / "blender_suzanne.toml")
    return scene, load_gbuffer(scene)


@pytest.mark.parametrize("kind", ["directional", "point", "spot", "warn"])
@pytest.mark.parametrize("math", [None, "FAST_MATH_PORTABLE"], ids=["default", "portable"])
def test_blinn_rim_light_at_high_shininess(device, blender, kind, math):
    """The Blender scene's rim light alone (behind the objects: L near -V) with every material at
    ns = 1000. Blinn's |L + V|^2 is small there, so a rounding in it is magnified by 1/|L + V|^2 and
    then by ns/2 in the power. As 2 + 2 L.V (which takes |L| = |V| = 1) it broke the bound at ns =
    500 already (1.4e-4; 1.9e-4 at 1000); from the vector L + V: 4.5e-5, with N.h from the same vector
    2.2e-5 (the readable kernel: 3.2e-5)."""
    scene, gbuffer = blender
    rim = next(light for light in scene.lights if light.name == "rim")
    if kind == "directional":
        away = np.array(rim.position) / np.linalg.norm(rim.position)
        rim = replace(rim, type="directional", direction=tuple(-away), intensity=1.0)
    else:
        rim = replace(rim, type=kind)
    scene = replace(scene, lights=[rim], materials=[replace(m, shininess=1000.0) for m in scene.materials])
    check(scene, gbuffer, device, **({"defines": {"FAST_MATH": math}} if math else {}))


# --- culling, bands, layouts: the same image ----------------------------------------------------

def ranged_scene(count, width, height, specular="blinn"):
    data = {"camera": {"position": [0.0, 0.0, 0.0], "look_at": [0.0, -0.15, -1.0], "fov_y": 60.0},
            "gbuffer": {"procedural": "spheres", "width": width, "height": height},
            "shading": {"specular": specular, "ambient": [0.05, 0.05, 0.05]},
            "lights": (light_dicts("point", count // 2, ranged=True) + light_dicts("spot", count // 4, ranged=True)
                       + light_dicts("warn", count - count // 2 - count // 4, ranged=True))}
    return parse_scene(data)


@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_256_ranged_lights_culled_equals_brute_force(device, specular):
    scene = ranged_scene(256, 70, 40, specular)
    gb = procedural("spheres", 70, 40, scene.camera, device=device)
    culled = check(scene, gb, device, cull=True)
    brute = run_fast(scene, gb, device, cull=False)
    np.testing.assert_array_equal(culled, brute)          # a culled light contributes exactly nothing
    assert fast.should_cull(scene)


def test_cpu_work_group_shape():
    """Whole rows of packs by the most rows (a power of two <= 16) that leave 16 groups per unit."""
    assert fast.cpu_local_size(32, 512, 2, 4096) == (32, 16)      # 512x512: 32 groups, not PoCL's 4
    assert fast.cpu_local_size(120, 1088, 2, 4096) == (120, 16)
    assert fast.cpu_local_size(40, 368, 2, 4096) == (40, 8)       # 640x360: 46 groups
    assert fast.cpu_local_size(61, 560, 2, 4096) == (61, 16)      # a prime number of packs per row
    assert fast.cpu_local_size(300, 1088, 2, 4096) == (300, 8)    # 4800 pixels wide: the item limit
    assert fast.cpu_local_size(1, 16, 2, 4096) == (1, 1)
    assert fast.cpu_local_size(5000, 16, 2, 4096) is None         # a row of packs alone is too many


@pytest.mark.parametrize("size", [(45, 70), (333, 41)])
def test_work_group_shapes_do_not_change_the_image(device, size):
    """The launch is padded to whole groups (work-items past a row's end or the band's last row
    return at once): every shape gives the same image bit for bit, culled or not."""
    w, h = size
    ranged = ranged_scene(12, w, h)
    unbounded = replace(ranged, lights=tuple(replace(l, range=UNBOUNDED) for l in ranged.lights))
    assert fast.should_cull(ranged) and not fast.should_cull(unbounded)
    for scene in (unbounded, ranged):
        gb = procedural("spheres", w, h, scene.camera, device=device)
        whole = run_fast(scene, gb, device, local_size=None)
        assert_close(whole, reference.shade(scene, gb), atol=ATOL, rtol_above_one=RTOL)   # the baseline is right
        for shape in ("auto", (3, 2), (16, 4)):
            np.testing.assert_array_equal(run_fast(scene, gb, device, local_size=shape), whole, err_msg=str(shape))


def test_bands_and_copies_do_not_change_the_image(device):
    scene = ranged_scene(40, 45, 70)
    gb = procedural("spheres", 45, 70, scene.camera, device=device)
    whole = run_fast(scene, gb, device)
    assert_close(whole, reference.shade(scene, gb), atol=ATOL, rtol_above_one=RTOL)       # the baseline is right
    for band_pixels, zero_copy in ((16 * 45, None), (32 * 45, False), (1 << 20, False)):
        np.testing.assert_array_equal(run_fast(scene, gb, device, band_pixels=band_pixels, zero_copy=zero_copy), whole)


@pytest.mark.parametrize("band_pixels, zero_copy", [(None, None), (16 * 23, False), (16 * 23, None)],
                         ids=["whole", "band copies", "bands in place"])
def test_fast_aovs_match_the_reference_passes(device, band_pixels, zero_copy):
    """WRITE_AOVS: ambient + emission, kd D and ks S (before fog, 0 on background) as the reference
    computes them, per-pixel kd/ks and material ids, ranged lights culled, in bands and copies; and
    the RGBA beside them is the image shade_fast writes without AOVs."""
    scene = fast.threshold_ranges(ts.scene(LIGHTS, fog=ts.FOGS["exp"], light_threshold=0.05))
    assert fast.should_cull(scene)
    gb = ts.synthetic_gbuffer(23, 37, matid=True, albedo=True, seed=4)
    gb = replace(gb, specular=np.where(gb.hit[..., None], np.random.default_rng(5).uniform(0, 0.6, gb.shape + (3,)),
                                       0.0).astype(np.float32))
    options = {} if band_pixels is None else {"band_pixels": band_pixels, "zero_copy": zero_copy}
    rgba, passes = fast.shade(scene, gb, device, ShadeStats(), aovs=True, **options)
    ref_rgba, ref = reference.shade(scene, gb, aovs=True)
    assert set(passes) == set(ref) == {"ambient_emission", "diffuse", "specular"}
    for name in ref:
        assert passes[name].shape == gb.shape + (3,) and passes[name].dtype == np.float32
        assert_close(np.concatenate([passes[name], np.ones(gb.shape + (1,), np.float32)], axis=-1),
                     np.concatenate([ref[name], np.ones(gb.shape + (1,), np.float32)], axis=-1),
                     atol=ATOL, rtol_above_one=RTOL)
        assert not passes[name][~gb.hit].any()
    np.testing.assert_array_equal(rgba, run_fast(scene, gb, device, **options))
    assert_close(rgba, ref_rgba, atol=ATOL, rtol_above_one=RTOL)


def test_planar_and_interleaved_layouts_agree(device):
    scene = ts.scene(LIGHTS)
    gb = procedural("spheres", 40, 24, scene.camera, device=device)
    planar_view = finalize(np.moveaxis(np.ascontiguousarray(np.moveaxis(gb.position, -1, 0)), 0, -1),
                           np.moveaxis(np.ascontiguousarray(np.moveaxis(gb.normal, -1, 0)), 0, -1),
                           space="world", alpha=gb.alpha, matid=gb.matid)
    interleaved = replace(gb, position=np.ascontiguousarray(gb.position), normal=np.ascontiguousarray(gb.normal))
    assert fast._source(interleaved.position, np.float32)[1] == 0
    scene = replace(scene, materials=gb.materials)
    a = run_fast(scene, interleaved, device)
    assert_close(a, reference.shade(scene, interleaved), atol=ATOL, rtol_above_one=RTOL)  # the baseline is right
    b = run_fast(scene, replace(planar_view, materials=gb.materials), device)
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)   # same values; the compiler may fuse differently


# --- goniometric lights: the even grid, the fallback, culling ----------------------------------

def test_goniometric_table_off_any_even_grid_takes_the_readable_kernel(device):
    """Angles with no common step of a multiple of 1e-4 degree: the fast path declines (with the
    reason), "auto" shades with the readable kernel, "fast" says why it cannot."""
    third = [0.0, 100.0 / 3.0, 200.0 / 3.0, 90.0]
    light = {"type": "goniometric", "position": [0.5, 4.0, -4.0], "direction": [0.0, -1.0, -0.3],
             "intensity": 0.02, "distribution": {"vertical": third, "horizontal": [0.0],
                                                  "candela": [[300.0, 200.0, 60.0, 0.0]]}}
    scene = ts.scene([light] + ts.LIGHTS["point"])
    gb = ts.synthetic_gbuffer(17, 9)
    assert "no even grid" in fast.unsupported(scene, gb)
    assert_close(shade_any(scene, gb, device=device), reference.shade(scene, gb), atol=ATOL, rtol_above_one=RTOL)
    with pytest.raises(SceneError, match="engine = 'fast'"):
        shade_any(scene, gb, device=device, engine="fast")


def goniometric_scene(count, width, height, specular="blinn"):
    """`count` ranged goniometric lights (the test scenes' two tables in turn) at the positions and
    aims of light_dicts' spot lights, beside 8 ranged point lights: culled with the others."""
    tables = ts.LIGHTS["goniometric"]
    lights = []
    for k, spot in enumerate(light_dicts("spot", count, ranged=True)):
        lights.append({"type": "goniometric", "position": spot["position"], "direction": spot["direction"],
                       "up": [0.0, 0.0, -1.0], "color": spot["color"], "intensity": 0.2 / count,
                       "attenuation": [1.0, 0.0, 0.15], "range": spot["range"],
                       "distribution": tables[k % 2]["distribution"]})
    return parse_scene({"camera": {"position": [0.0, 0.0, 0.0], "look_at": [0.0, -0.15, -1.0], "fov_y": 60.0},
                        "gbuffer": {"procedural": "spheres", "width": width, "height": height},
                        "shading": {"specular": specular, "ambient": [0.05, 0.05, 0.05]},
                        "lights": lights + light_dicts("point", 8, ranged=True)})


@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_ranged_goniometric_lights_culled_equal_brute_force(device, specular):
    scene = goniometric_scene(48, 70, 40, specular)
    gb = procedural("spheres", 70, 40, scene.camera, device=device)
    assert fast.should_cull(scene) and fast.unsupported(scene, gb) is None
    culled = check(scene, gb, device, cull=True)
    np.testing.assert_array_equal(culled, run_fast(scene, gb, device, cull=False))
    for band_pixels, zero_copy in ((16 * 70, None), (32 * 70, False)):
        np.testing.assert_array_equal(run_fast(scene, gb, device, band_pixels=band_pixels, zero_copy=zero_copy),
                                      culled)


def test_goniometric_threshold_range_closed_form():
    """A goniometric light's range for [shading] light_threshold uses its table's peak candela."""
    light = ts.scene([dict(ts.LIGHTS["goniometric"][0], attenuation=[0.0, 0.0, 1.0])]).lights[0]
    peak = light.photometry.peak
    assert peak == pytest.approx(600.0)                    # 400 cos^2(0) (1 + 0.5 sin^2(90))
    d = fast.threshold_range(light, 0.01)
    assert max(light.color) * light.intensity * peak / d ** 2 == pytest.approx(0.01, rel=1e-9)


# --- scene rules and the engine choice ----------------------------------------------------------

@pytest.mark.parametrize("attenuation, intensity, distance", [
    ([0.0, 0.0, 1.0], 1e12, 2e6),      # d att_den = 8e18: past the Phong shortcut's float32 (had been 8x)
    ([0.0, 0.0, 1.0], 1e16, 1e8),      # had been NaN
    ([1e20, 0.0, 0.0], 1e20, 1.0),     # had been NaN
    ([0.0, 0.0, 1e-20], 1e-20, 1.0),   # the + 1e-30 beside d^2 att_den^2 = 1e-40 (had been 1e-5)
    ([1e-30, 0.0, 0.0], 1e-30, 1.0),   # the + 1e-30 beside att_den |L+V|^2 (Blinn: had been 0.8)
    ([1.0, 0.0, 0.5], 2.0, 3.0)])      # an ordinary light: the shortcut still taken
@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_point_lights_of_any_attenuation_scale(device, specular, attenuation, intensity, distance):
    """The fast kernel at the ends of float32's range of 1/(a0 + a2 d^2), against the reference: the
    host scales each light's attenuation to a largest coefficient of 1 (its colour with it) and
    keeps the Phong point-light shortcut (one rsqrt of d^2 att_den^2) to ranges float32 holds,
    building the general path where a light beyond them is still visible."""
    scene = parse_scene({"camera": {"position": [0.0, 0.0, 10.0], "look_at": [0.0, 0.0, 0.0]},
                         "gbuffer": {"procedural": "plane"},
                         "shading": {"specular": specular, "ambient": [0.0, 0.0, 0.0]},
                         "materials": [{"kd": [1.0, 1.0, 1.0], "ks": [0.5, 0.5, 0.5]}],
                         "lights": [{"type": "point", "position": [0.0, 0.0, distance], "intensity": intensity,
                                     "attenuation": attenuation}]})
    gb = finalize(np.zeros((1, 1, 3)), np.array([[[0.0, 0.0, 1.0]]]), space="world")
    want = reference.shade(scene, gb)
    got = fast.shade(scene, gb, device, ShadeStats())
    np.testing.assert_allclose(got, want, rtol=2e-6)
    lights = fast.pack(scene, gb)[1]
    shortcut = fast.phong_point_ranges(lights, 0, 1) is not None
    assert shortcut == (attenuation != [0.0, 0.0, 1.0])       # the far, bright lights take the general path
    if attenuation == [1e20, 0.0, 0.0]:                      # constant: cut at d = 1e18, beyond any G-buffer
        assert fast.phong_point_ranges(lights, 0, 1)[0] == pytest.approx(0.99 ** 2 * 1e36)


@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_fog_at_the_ends_of_its_range(device, engine):
    """Linear fog over a span above 8.5e37: 1/span had been a denormal that the fast build reads as 0
    (full fog everywhere). Planar exp fog at a point behind the camera: its negative depth had made
    exp(+k|r|) overflow (NaN in both kernels, inf in the reference); such a point takes no fog."""
    import phongcl
    camera = {"position": [0.0, 0.0, 10.0], "look_at": [0.0, 0.0, 0.0]}
    light = [{"type": "directional", "direction": [0.0, 0.0, -1.0]}]
    gb = finalize(np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 20.0]]]), np.array([[[0.0, 0.0, 1.0]] * 2]), space="world")
    for fog in ({"mode": "linear", "start": 0.0, "end": 9e37, "color": [0.0, 0.0, 1.0]},
                {"mode": "exp", "density": 100.0, "distance": "planar", "color": [0.0, 0.0, 1.0]}):
        scene = parse_scene({"camera": camera, "gbuffer": {"procedural": "plane"}, "fog": fog, "lights": light})
        want = reference.shade(scene, gb)
        assert np.isfinite(want).all()
        np.testing.assert_allclose(phongcl.shade(scene, gb, device=device, engine=engine), want, rtol=1e-6, atol=1e-6)
    # a radiance beyond float32 (inf in the kernels) under full fog is the fog colour, as in the
    # reference (f * colour had been 0 * inf = NaN in both kernels)
    bright = [{"type": "point", "position": [0.0, 0.0, 1.0], "intensity": 3e38, "attenuation": [1e-5, 0.0, 0.0]}]
    for fog in ({"mode": "linear", "start": 0.0, "end": 5.0, "color": [0.0, 0.5, 1.0]},
                {"mode": "exp", "density": 100.0, "color": [0.0, 0.5, 1.0]},
                {"mode": "exp2", "density": 10.0, "color": [0.0, 0.5, 1.0]}):
        scene = parse_scene({"camera": camera, "gbuffer": {"procedural": "plane"}, "fog": fog, "lights": bright})
        want = reference.shade(scene, gb)
        with np.errstate(over="ignore"):                    # the reference's cast to float32: inf
            assert np.isinf(reference.shade(replace(scene, fog=replace(scene.fog, mode="none")), gb)[0, 0, :3]).all()
        np.testing.assert_array_equal(want[..., :3], [[[0.0, 0.5, 1.0]] * 2])
        np.testing.assert_array_equal(phongcl.shade(scene, gb, device=device, engine=engine), want)


@pytest.mark.parametrize("specular", ["blinn", "phong"])
@pytest.mark.parametrize("fog", [None, {"density": 0.05}, {"mode": "exp2", "density": 1e-19},
                                 {"mode": "linear", "start": 0.0, "end": 3e19},
                                 {"density": 1e-19, "distance": "planar"}], ids=["none", "exp", "exp2", "linear", "planar"])
def test_surfaces_beyond_1e18_from_the_eye(device, specular, fog):
    """|E|^2 overflows float32 from |E| = 1.8e19: the fast kernel's V had been NaN there (the image
    NaN under fog, the highlight lost without it: 0.1 off here); such lanes take E 2^-64."""
    data = {"camera": {"position": [0.0, 2e19, 0.0], "look_at": [0.0, 0.0, -2e19]}, "gbuffer": {"procedural": "plane"},
            "shading": {"specular": specular}, "lights": [{"type": "directional", "direction": [0.0, -1.0, 0.3]}]}
    if fog:
        data["fog"] = fog
    scene = parse_scene(data)
    gb = procedural("plane", 48, 27, scene.camera)
    hit = gb.normal.any(-1)
    assert gb.space == "world" and np.linalg.norm((gb.position[hit] - scene.camera.position) / 1e19, axis=-1).min() > 1.8
    want = reference.shade(scene, gb)
    got = shade_any(scene, gb, device=device, engine="fast")
    assert_close(got, want, atol=ATOL, rtol_above_one=RTOL)


def test_a_light_beyond_1e19_from_the_surfaces_takes_the_readable_kernel(device):
    """The fast kernel's |L|^2 is a float32 (inf from 1.8e19, the light then out of range: a point
    light 2e19 away had been dropped, the image ambient only): engine auto shades such a scene with
    the readable kernel, saying why, and engine fast refuses it."""
    for y, engine in ((1e17, "fast"), (2e19, "simple"), (1e20, "simple")):
        scene = parse_scene({"gbuffer": {"procedural": "spheres"},
                             "lights": [{"type": "point", "position": [0.0, y, 0.0], "attenuation": [1.0, 0.0, 0.0]}]})
        gb = procedural("spheres", 48, 27, scene.camera)
        stats = ShadeStats()
        got = shade_any(scene, gb, device=device, stats=stats)
        assert stats.engine == engine and (engine == "fast") == (stats.fallback is None)
        assert_close(got, reference.shade(scene, gb), atol=ATOL, rtol_above_one=RTOL)
        if engine == "simple":
            assert "more than 1e+19 units from a surface point" in stats.fallback
            with pytest.raises(SceneError, match="engine = 'fast' cannot shade a light that may be more than 1e"):
                shade_any(scene, gb, device=device, engine="fast")


def test_the_far_light_check_follows_the_coverage_and_ignores_nan(device):
    """position_bound: background points 2e19 away that later become surface (a GBuffer of another
    alpha over the same position array) are seen (the bound had been cached with the array alone,
    and the fast kernel dropped the light for them: 0.6 off); a NaN background point no longer turns
    the check off (min/max had given NaN, and NaN > limit is False)."""
    from phongcl.gbuffer import check_gbuffer

    scene = parse_scene({"gbuffer": {"procedural": "plane"},
                         "lights": [{"type": "point", "position": [0.0, 1.0, 0.0], "attenuation": [1.0, 0.0, 0.0]}]})
    gb = procedural("plane", 16, 8, scene.camera)
    hit = gb.alpha > 0
    assert hit.any() and not hit.all()
    position = gb.position.copy()
    position[~hit] = (0.0, -2e19, 0.0)
    first = replace(gb, position=position)
    stats = ShadeStats()
    shade_any(scene, first, device=device, stats=stats)
    assert stats.engine == "fast"                             # the far points are background
    normal = first.normal.copy()
    normal[~hit] = (0.0, 1.0, 0.0)
    covered = replace(first, normal=normal, alpha=np.ones_like(first.alpha))
    got = shade_any(scene, covered, device=device, stats=stats)
    assert stats.engine == "simple" and "1e+19" in stats.fallback
    assert_close(got, reference.shade(scene, covered), atol=ATOL, rtol_above_one=RTOL)
    far = parse_scene({"gbuffer": {"procedural": "plane"},
                       "lights": [{"type": "point", "position": [0.0, 2e19, 0.0], "attenuation": [1.0, 0.0, 0.0]}]})
    with_nan = gb.position.copy()
    with_nan[~hit] = np.nan
    checked = check_gbuffer(replace(gb, position=with_nan))
    assert np.isnan(checked.position).any()
    assert fast.unsupported(far, checked) is not None and fast.unsupported(scene, checked) is None


def test_fast_path_limits_send_the_scene_to_the_readable_kernel(device):
    """A differential fuzzing review's cases: a Warn light more than 1e18 from a surface (its flaps,
    unbounded ones too, are clamped to +-1e18: the fast kernel gave 0) and a constant-attenuation
    Phong point light beyond 1e15 (the one-rsqrt shortcut's cut: 0 at 2e18) take the readable
    kernel under engine auto, saying why; a light that never reaches [shading] light_threshold
    lights nothing, in every engine, as in the reference (its range of 1e-6 had lit a surface
    1e-7 away: 0.1 where the reference gives 0)."""
    gb = finalize(np.zeros((1, 1, 3)), np.array([[[0.0, 0.0, 1.0]]]), space="world")
    camera = {"position": [0.0, 0.0, 1.0], "look_at": [0.0, 0.0, 0.0]}
    cases = {
        "Warn light": {"shading": {"ambient": [0.0, 0.0, 0.0]}, "lights": [
            {"type": "warn", "position": [0.0, 0.0, 1.5e18], "direction": [0.0, 0.0, -1.0], "attenuation": [1.0, 0.0, 0.0]}]},
        "Phong point light": {"shading": {"specular": "phong", "ambient": [0.0, 0.0, 0.0]}, "lights": [
            {"type": "point", "position": [0.0, 0.0, 2e18], "attenuation": [1.0, 0.0, 0.0]}]},
    }
    for why, data in cases.items():
        scene = parse_scene({"camera": camera, "gbuffer": {"procedural": "plane"}, **data})
        want = reference.shade(scene, gb)
        assert want[0, 0, 0] > 0.1
        stats = ShadeStats()
        got = shade_any(scene, gb, device=device, stats=stats)
        assert stats.engine == "simple" and why in stats.fallback, stats.fallback
        assert_close(got, want, atol=ATOL, rtol_above_one=RTOL)
    dim = parse_scene({"camera": {"position": [0.0, 0.0, 1e-6], "look_at": [0.0, 0.0, 0.0]}, "gbuffer": {"procedural": "plane"},
                       "shading": {"ambient": [0.0, 0.0, 0.0], "light_threshold": 0.5},
                       "materials": [{"kd": [1.0, 1.0, 1.0], "ks": [0.0, 0.0, 0.0]}],
                       "lights": [{"type": "point", "position": [0.0, 0.0, 5e-7], "intensity": 0.1,
                                   "attenuation": [1.0, 0.0, 0.0]}]})
    assert reference.shade(dim, gb)[0, 0, 0] == 0.0
    for engine in ("fast", "simple"):
        assert shade_any(dim, gb, device=device, engine=engine)[0, 0, :3].max() == 0.0, engine
    # ... also a subnormal distance away (a range of FLT_MIN had let the readable kernel light it)
    touching = replace(dim, lights=(replace(dim.lights[0], position=(0.0, 0.0, 1e-39)),))
    for engine in ("fast", "simple"):
        assert shade_any(touching, gb, device=device, engine=engine)[0, 0, :3].max() == 0.0, engine
    # a linear term that packs to 0 (1e-30 beside a0 = 1e30) takes the shortcut, so the far rule too
    tiny_linear = parse_scene({"camera": camera, "gbuffer": {"procedural": "plane"},
                               "shading": {"specular": "phong", "ambient": [0.0, 0.0, 0.0]},
                               "lights": [{"type": "point", "position": [0.0, 0.0, 2e18], "intensity": 1e30,
                                           "attenuation": [1e30, 1e-30, 0.0]}]})
    stats = ShadeStats()
    got = shade_any(tiny_linear, gb, device=device, stats=stats)
    assert stats.engine == "simple"
    assert_close(got, reference.shade(tiny_linear, gb), atol=ATOL, rtol_above_one=RTOL)
    # a background point holding a far sentinel is no surface: a near scene keeps the fast kernel
    pair = finalize(np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]]), np.array([[[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]]),
                    space="world")
    position = pair.position.copy()
    position[0, 1] = 1e16
    sentinel = replace(pair, position=position)
    for data in cases.values():
        near = parse_scene({"camera": camera, "gbuffer": {"procedural": "plane"},
                            **{**data, "lights": [{**data["lights"][0], "position": [0.0, 0.0, 3.0]}]}})
        stats = ShadeStats()
        got = shade_any(near, sentinel, device=device, stats=stats)
        assert stats.engine == "fast", stats.fallback
        assert_close(got, reference.shade(near, sentinel), atol=ATOL, rtol_above_one=RTOL)


def test_threshold_range_closed_form():
    light = parse_scene({"lights": [{"type": "point", "intensity": 3.0, "color": [1.0, 0.5, 0.2],
                                     "attenuation": [1.0, 0.5, 0.25]}], "gbuffer": {"procedural": "plane"}}).lights[0]
    d = fast.threshold_range(light, 0.01)
    assert 3.0 / (1.0 + 0.5 * d + 0.25 * d * d) == pytest.approx(0.01, rel=1e-9)
    assert fast.threshold_range(light, 0.0) == fast.UNBOUNDED
    # a2 far below a1: the textbook root (-a1 + sqrt(a1^2 + 4 a2 c)) / 2 a2 cancels to 0 (the light off)
    for attenuation in ([1.0, 1.0, 1e-20], [1.0, 2.0, 0.0], [0.5, 1e-12, 3.0]):
        a0, a1, a2 = attenuation
        d = fast.threshold_range(replace(light, attenuation=tuple(attenuation)), 0.01)
        assert 3.0 / (a0 + a1 * d + a2 * d * d) == pytest.approx(0.01, rel=1e-9), attenuation
    assert fast.threshold_range(replace(light, attenuation=(1.0, 0.0, 0.0)), 0.01) == fast.UNBOUNDED


def test_light_threshold_shades_like_reference(device):
    """[shading] light_threshold: the kernels (through the host's finite ranges, fast.threshold_ranges)
    and the reference (att * peak against the threshold, per pixel) end the lights alike, and the
    threshold changes the image (against the same scene without it)."""
    scene = ts.scene(LIGHTS, light_threshold=0.5)      # 0.05 ends the lights beyond this G-buffer
    cut = fast.threshold_ranges(scene)
    assert any(l.range < fast.UNBOUNDED for l in cut.lights if l.type == "point")
    gb = ts.synthetic_gbuffer(31, 13)
    expected = reference.shade(scene, gb)
    for engine in ("fast", "simple"):
        assert_close(shade_any(scene, gb, device=device, engine=engine), expected, atol=ATOL, rtol_above_one=RTOL)
    assert np.abs(expected - reference.shade(ts.scene(LIGHTS), gb)).max() > 10 * ATOL


@pytest.mark.parametrize("specular", ["blinn", "phong"])
@pytest.mark.parametrize("viewer", ["local", "infinite"])
def test_both_engines_match_reference(device, specular, viewer):
    """The readable kernel stays tested now that 'auto' picks the fast one for such scenes."""
    scene = ts.scene(LIGHTS, specular=specular, viewer=viewer, fog=ts.FOGS["exp"])
    gb = ts.synthetic_gbuffer(23, 9, matid=True, seed=11)
    expected = reference.shade(scene, gb)
    for engine in ("simple", "fast"):
        assert_close(shade_any(scene, gb, device=device, engine=engine), expected, atol=ATOL, rtol_above_one=RTOL)


@pytest.mark.parametrize("engine, path", [("simple", "in place"), ("fast", "in place"), ("fast", "band copies")])
def test_shading_into_a_given_output(device, engine, path):
    """shade(out=...): the image lands in the caller's array (returned as is), filled anew each time,
    also when the array is only float-aligned (a view one float into a larger one), in bands or
    copies, and converted to a colour space; the float64 reference decides what it must hold."""
    scene = ts.scene(LIGHTS, fog=ts.FOGS["exp"])
    gb = ts.synthetic_gbuffer(29, 21, matid=True, seed=12)
    expected = reference.shade(scene, gb)
    backing = np.full(21 * 29 * 4 + 1, np.nan, np.float32)
    out = backing[1:].reshape(21, 29, 4)
    options = {"engine": engine}
    for _ in range(2):                            # the second round finds -1 there
        if path == "band copies":
            got = fast.shade(scene, gb, device, ShadeStats(), out=out, band_pixels=16 * 29, zero_copy=False)
        else:
            got = shade_any(scene, gb, device=device, out=out, **options)
        assert got is out
        assert_close(out, expected, atol=ATOL, rtol_above_one=RTOL)
        out[:] = -1.0
    assert np.isnan(backing[0])                   # nothing written before the array
    hsv = np.empty((21, 29, 4), np.float32)
    assert shade_any(scene, gb, device=device, space="hsv", out=hsv, **options) is hsv
    want = colour_reference.rgb_to_hsv(expected[..., :3])     # S and V (H is undefined where S = 0)
    assert_close(hsv[..., 1:], np.concatenate([want[..., 1:], expected[..., 3:]], axis=-1), atol=1e-3,
                 rtol_above_one=1e-3)


def test_threads_shading_at_once_on_one_runtime(device):
    """Threads share the runtime's programs but not its kernel objects (whose arguments are state):
    scenes with different lights (and kernels built differently: culled or not), both engines and
    a colour conversion, shaded from four threads at once, each match their own reference."""
    import sys
    from concurrent.futures import ThreadPoolExecutor

    from phongcl import colour
    gb = ts.synthetic_gbuffer(37, 29, matid=True, seed=14)
    scenes = [ts.scene(LIGHTS), ts.scene(LIGHTS[:3], specular="phong"),
              fast.threshold_ranges(ts.scene(LIGHTS, light_threshold=0.05))]
    expected = [reference.shade(sc, gb) for sc in scenes]
    jobs = [(k % len(scenes), engine) for k in range(30) for engine in ("fast", "simple")]

    def one(job):
        index, engine = job
        image = shade_any(scenes[index], gb, device=device, engine=engine)
        return image, colour.convert(image, "rgb", "hsv", device=device)

    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)                 # switch threads often, so a shared kernel would be caught
    try:
        with ThreadPoolExecutor(4) as pool:
            results = list(pool.map(one, jobs))
    finally:
        sys.setswitchinterval(switch)
    for (index, _), (image, hsv) in zip(jobs, results):
        assert_close(image, expected[index], atol=ATOL, rtol_above_one=RTOL)
        want = colour_reference.rgb_to_hsv(expected[index][..., :3])
        np.testing.assert_allclose(hsv[..., 2], want[..., 2], atol=1e-3)   # V (H, S are tested elsewhere)


def test_a_given_output_that_does_not_fit_is_refused(device):
    scene = ts.scene(LIGHTS)
    gb = ts.synthetic_gbuffer(16, 8, seed=13)
    memory = np.zeros(2 * 8 * 16 * 4, np.float32)
    position = memory[8:8 + 8 * 16 * 3].reshape(8, 16, 3)     # the G-buffer's P inside the would-be output
    position[:] = gb.position
    overlapping = replace(gb, position=position)
    for out, message in [
            (np.empty((8, 16, 3), np.float32), r"shape \(8, 16, 4\).*got a float32 array of shape \(8, 16, 3\)"),
            (np.empty((8, 16, 4)), "float64 array"),
            (np.empty((16, 8, 4), np.float32).transpose(1, 0, 2), "non-contiguous"),
            (np.empty((8, 16, 4), np.float32)[::-1], "non-contiguous")]:
        with pytest.raises(ValueError, match=message):
            shade_any(scene, gb, device=device, out=out)
    frozen = np.empty((8, 16, 4), np.float32)
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        shade_any(scene, gb, device=device, out=frozen)
    with pytest.raises(TypeError, match="NumPy array"):
        shade_any(scene, gb, device=device, out=[[0.0]])
    for engine in ("simple", "fast"):
        with pytest.raises(ValueError, match="position pass"):
            shade_any(scene, overlapping, device=device, engine=engine, out=memory[:8 * 16 * 4].reshape(8, 16, 4))
        with pytest.raises(ValueError, match=r"aov_out: .*shape \(9, 8, 16\)"):
            shade_any(scene, gb, device=device, engine=engine, aovs=True, aov_out=np.empty((3, 8, 16), np.float32))
        shared = np.zeros(9 * 8 * 16 + 4 * 8 * 16, np.float32)      # out inside aov_out's memory
        with pytest.raises(ValueError, match="shares memory with aov_out"):
            shade_any(scene, gb, device=device, engine=engine, aovs=True, out=shared[:512].reshape(8, 16, 4),
                      aov_out=shared[:1152].reshape(9, 8, 16))
        with pytest.raises(ValueError, match="aov_out: given without aovs=True"):
            shade_any(scene, gb, device=device, engine=engine, aov_out=np.empty((9, 8, 16), np.float32))
        image = np.full((8, 16, 4), -1.0, np.float32)
        with pytest.raises(ValueError, match="aov_out: .*float64"):     # refused before any work
            shade_any(scene, gb, device=device, engine=engine, aovs=True, out=image, aov_out=np.empty((9, 8, 16)))
        assert (image == -1.0).all()
        planes = np.full((9, 8, 16), np.nan, np.float32)
        _, passes = shade_any(scene, gb, device=device, engine=engine, aovs=True, aov_out=planes)
        assert np.shares_memory(passes["diffuse"], planes) and not np.isnan(planes).any()
        _, ref = reference.shade(scene, gb, aovs=True)
        assert_close(np.concatenate([passes["diffuse"], np.ones((8, 16, 1), np.float32)], axis=-1),
                     np.concatenate([ref["diffuse"], np.ones((8, 16, 1))], axis=-1), atol=ATOL, rtol_above_one=RTOL)
    np.testing.assert_array_equal(overlapping.position, gb.position)     # the input is untouched


def test_engine_choice(device):
    gb = ts.synthetic_gbuffer(18, 7)
    supported = ts.scene(LIGHTS)
    assert fast.unsupported(supported, gb) is None
    other_pow = ts.scene(LIGHTS, pow="powr")
    assert "pow" in fast.unsupported(other_pow, gb)
    for engine in ("auto", "fast", "simple"):
        assert_close(shade_any(supported, gb, device=device, engine=engine), reference.shade(supported, gb),
                     atol=ATOL, rtol_above_one=RTOL)
    assert_close(shade_any(other_pow, gb, device=device), reference.shade(other_pow, gb),
                 atol=ATOL, rtol_above_one=RTOL)
    with pytest.raises(SceneError, match="engine = 'fast'"):
        shade_any(other_pow, gb, device=device, engine="fast")


def _on_axis_scene(specular, light, **shading):
    """Eye at the origin looking down -Z, no ambient, one white material (kd 1, ks 0.5, ns 8): for
    closed forms on hand-placed surface points (finalize(points, normals))."""
    return parse_scene({"camera": {"position": [0, 0, 0], "look_at": [0, 0, -1], "fov_y": 60.0},
                        "gbuffer": {"procedural": "plane"},
                        "shading": {"ambient": [0.0, 0.0, 0.0], "specular": specular, **shading},
                        "materials": [{"ka": [0, 0, 0], "kd": [1, 1, 1], "ks": [0.5, 0.5, 0.5], "shininess": 8.0}],
                        "lights": [light]})


@pytest.mark.parametrize("specular", ["blinn", "phong"])
@pytest.mark.parametrize("kind", ["point", "spot"])
@pytest.mark.parametrize("math", [None, "FAST_MATH_PORTABLE"], ids=["default", "portable"])
def test_light_exactly_behind_the_point_seen(device, specular, kind, math):
    """A light exactly behind the surface point as seen from the eye (L = -V) on surfaces facing it
    (N.L = 0.8, so N.V = -0.8): the diffuse term is N.L / (1 + 0.15 d^2) exactly, and there is no
    highlight (Blinn's H = L + V is 0; Phong's V.R = -0.28). In the fast kernel Blinn's shared
    reciprocal had lost the attenuation there (diffuse 0), and N.L + N.V for N.H made x^ns of rounding
    noise (3.4e8); the reference had taken normalize(0) as NaN."""
    pts = np.array([[0.0, 0.0, -4.0], [0.0, 0.0, -2.0], [0.0, 0.0, -5.0]])
    normals = np.array([[0.0, 0.6, -0.8], [0.6, 0.0, -0.8], [-0.48, 0.36, -0.8]])
    light = {"type": kind, "position": [0.0, 0.0, -8.0], "attenuation": [1.0, 0.0, 0.15]}
    if kind == "spot":
        light |= {"direction": [0.0, 0.0, 1.0], "cutoff": 30.0}
    scene = _on_axis_scene(specular, light)
    gb = finalize(pts[None], normals[None], space="world")
    got = run_fast(scene, gb, device, **({"defines": {"FAST_MATH": math}} if math else {}))[0, :, :3]
    d = 8.0 + pts[:, 2]
    expected = 0.8 / (1.0 + 0.15 * d * d)
    for channel in range(3):
        np.testing.assert_allclose(got[:, channel], expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(reference.shade(scene, gb)[0, :, 0], expected, rtol=1e-6)   # float32 output
    if math is None:                                             # the readable kernel too
        readable = shade_any(scene, gb, device=device, engine="simple")[0, :, 0]
        np.testing.assert_allclose(readable, expected, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("specular", ["blinn", "phong"])
@pytest.mark.parametrize("engine", ["fast", "simple"])
def test_directional_light_toward_an_infinite_viewer(device, specular, engine):
    """A directional light shining straight at an infinite viewer (L = -V for every pixel): Blinn's
    constant H is undefined and taken as 0, so only surfaces facing the light are lit, by N.L, with
    no highlight; the host's H used to be 0/0 (a NaN it warned about, which the kernels masked)."""
    import warnings

    pts = np.array([[0.0, 0.0, -4.0], [0.3, 0.0, -2.0], [0.0, 0.2, -5.0]])
    normals = np.array([[0.0, 0.6, -0.8], [0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    scene = _on_axis_scene(specular, {"type": "directional", "direction": [0.0, 0.0, 1.0]}, viewer="infinite")
    gb = finalize(pts[None], normals[None], space="world")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        got = shade_any(scene, gb, device=device, engine=engine)[0, :, :3]
        ref = reference.shade(scene, gb)[0, :, 0]
    expected = np.array([0.8, 0.0, 0.0])                  # N.L, L = (0, 0, -1)
    for channel in range(3):
        np.testing.assert_allclose(got[:, channel], expected, atol=1e-6)
    np.testing.assert_allclose(ref, expected, atol=1e-6)


#: the highlight's error per unit of shininess (README, "Two kernels"): x^ns magnifies the float32
#: rounding of its base x by ns. Measured on PoCL at ns 150-2000 (Phong, the worse model): readable
#: kernel <= 6.6e-7 ns, fast kernel <= 2.6e-7 ns; the bounds leave room for another device's rounding.
SPECULAR_ERROR_PER_NS = {"simple": 1e-6, "fast": 4e-7}


@pytest.mark.parametrize("specular", ["phong", "blinn"])
@pytest.mark.parametrize("shininess", [1000.0, 2000.0])
def test_a_sharp_highlights_error_grows_with_shininess_as_stated(device, specular, shininess):
    """4096 normals within 0.3 rad of a directional and a point light's highlight, a pure specular
    material: |kernel - reference| <= SPECULAR_ERROR_PER_NS * ns (ks = I = 1, so S <= 1 per light)."""
    from phongcl.gbuffer import GBuffer
    n = 4096
    t = np.linspace(0.0, 0.3, n)
    rng = np.random.default_rng(0)
    normal = np.column_stack([np.sin(t) * np.cos(7 * t), np.sin(t) * np.sin(7 * t), np.cos(t)])
    position = np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n), np.full(n, -5.0)])
    gb = GBuffer(position=position.astype(np.float32).reshape(1, n, 3), normal=normal.astype(np.float32).reshape(1, n, 3),
                 alpha=np.ones((1, n), np.float32), source="highlight sweep")
    sc = ts.scene([{"type": "directional", "direction": [0.05, 0.02, -1]}, {"type": "point", "position": [0.3, 0.2, 0]}],
                  specular=specular, camera={"position": [0, 0, 0], "look_at": [0, 0, -1]}, ambient=[0, 0, 0],
                  materials=[{"ka": [0, 0, 0], "kd": [0, 0, 0], "ks": [1, 1, 1], "shininess": shininess}])
    expected = reference.shade(sc, gb)
    assert expected[..., 0].max() > 0.5                     # the sweep crosses the highlight
    for engine, per_ns in SPECULAR_ERROR_PER_NS.items():
        err = np.abs(shade_any(sc, gb, device=device, engine=engine) - expected).max()
        assert err <= per_ns * shininess, (engine, err)


def test_an_exception_after_a_launch_waits_for_the_kernel(device, monkeypatch):
    """The fast kernel writes into the caller's arrays in place: an exception between its launch and
    the wait (Ctrl-C, a timeout's signal) now finishes the queue before unwinding (the freed output
    had been reused while the kernel still wrote into it)."""
    import pyopencl as cl

    class Interrupted(Exception):
        pass

    def interrupt(event):
        raise Interrupted

    finished = []
    real_finish = cl.CommandQueue.finish
    monkeypatch.setattr(fast, "event_seconds", interrupt)
    scene, gb = ts.scene(LIGHTS[:4]), ts.synthetic_gbuffer(33, 17)
    monkeypatch.setattr(cl.CommandQueue, "finish", lambda queue: (finished.append(queue), real_finish(queue))[1])
    with pytest.raises(Interrupted):
        run_fast(scene, gb, device)
    assert device.queue in finished, "the queue was not finished before the exception left shade"
