"""The kernels build for GPUs: every kind of program variant the host builds, parsed by clang's
OpenCL C front end (libclang, from pip) for NVIDIA (nvptx64), AMD (amdgcn) and SPIR (spir64)
targets, OpenCL C 1.2. No x86 feature macro is defined there, so the portable paths are the ones
compiled (fast_math.h's FAST_MATH_PORTABLE, no gathers or prefetches).

A front-end check: declarations, types, address spaces and the OpenCL C 1.2 built-ins, as a GPU
driver's compiler sees them first. It is not a run on a GPU (none was available to this project's
sessions; bench/RESULTS.md), and the Intel CPU runtime runs those same portable paths
(PHONGCL_TEST, tests/conftest.py). Skipped where libclang is not installed."""
import itertools

import pytest

from phongcl import colour, runtime
from phongcl.colour_reference import SPACES
from phongcl.fast import BUILD_OPTIONS
from phongcl.shading import POW_DEFINES

cindex = pytest.importorskip("clang.cindex", reason="libclang is not installed (pip install libclang)")

TARGETS = ("nvptx64-nvidia-cuda", "amdgcn-amd-amdhsa", "spir64")
SCALARS = ("char", "uchar", "short", "ushort", "int", "uint", "long", "ulong", "float", "double")


def base_header() -> str:
    """What clang's -fdeclare-opencl-builtins expects in opencl-c-base.h, which the libclang wheel
    does not ship: the OpenCL C scalar and vector typedefs, as_<type>() and the constants the
    kernels use. (The built-in functions themselves are declared by clang.)"""
    lines = ["#define __opencl_c_named_address_space_builtins 1",   # vloadn/vstoren on __global etc.
             "typedef unsigned char uchar; typedef unsigned short ushort; typedef unsigned int uint;",
             "typedef unsigned long ulong; typedef __SIZE_TYPE__ size_t; typedef __PTRDIFF_TYPE__ ptrdiff_t;",
             "typedef __INTPTR_TYPE__ intptr_t; typedef __UINTPTR_TYPE__ uintptr_t;"]
    for t, n in itertools.product(SCALARS, (2, 3, 4, 8, 16)):
        lines.append(f"typedef {t} {t}{n} __attribute__((ext_vector_type({n})));")
    for t in SCALARS:
        lines += [f"#define as_{t}{n}(x) __builtin_astype((x), {t}{n})" for n in ("", 2, 3, 4, 8, 16)]
    lines += ["#define MAXFLOAT 0x1.fffffep127f", "#define FLT_MAX 0x1.fffffep127f", "#define FLT_MIN 0x1.0p-126f",
              "#define FLT_EPSILON 0x1.0p-23f", "#define INFINITY (__builtin_inff())", "#define INT_MAX 2147483647",
              "#define INT_MIN (-2147483647-1)", "#define M_PI_F 3.14159265358979323846f"]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def parse(tmp_path_factory):
    include = tmp_path_factory.mktemp("clang-include")
    (include / "opencl-c-base.h").write_text(base_header())
    index = cindex.Index.create()

    def run(source_name: str, defines: dict, options=(), target="nvptx64-nvidia-cuda") -> list[str]:
        """Diagnostics (warnings and errors) of one program variant, as 'file:line: message'."""
        args = ["-x", "cl", "-target", target, "-isystem", str(include), "-Xclang", "-fdeclare-opencl-builtins",
                "-Xclang", "-finclude-default-header", *runtime.compile_options(defines, tuple(options))]
        if target.startswith("amdgcn"):
            args.append("-nogpulib")                     # no ROCm device library needed to parse
        unit = index.parse(source_name, args=args, unsaved_files=[(source_name, runtime.load_source(source_name))])
        return [str(d) for d in unit.diagnostics if d.severity >= cindex.Diagnostic.Warning
                and "argument unused during compilation" not in d.spelling]   # driver flags such as denorms
    return run


def flag_variants(flags: list[str]) -> list[dict]:
    """None of the flags, all of them, each alone, and all but each one."""
    sets = [set(), set(flags)] + [{f} for f in flags] + [set(flags) - {f} for f in flags]
    return [dict.fromkeys(sorted(s)) for s in sets]


MODEL_FLAGS = ["SPECULAR_PHONG", "VIEWER_INFINITE", "HAS_ALBEDO", "HAS_SPECULAR", "HAS_MATID", "WRITE_AOVS"]
FAST_FLAGS = MODEL_FLAGS + ["CULLED", "GONIOMETRIC", "ATT_NO_LINEAR"]
OUTPUT_SPACES = [s for s in SPACES if s != "rgb"]


def variants():
    """(source, defines, options) of the program kinds the host builds (phongcl.fast, phongcl.shading,
    phongcl.colour, phongcl.gbuffer, the benchmark's limits)."""
    out = [("shade_fast.cl", d, BUILD_OPTIONS) for d in flag_variants(FAST_FLAGS)]
    out += [("shade_fast.cl", {**dict.fromkeys(FAST_FLAGS), **colour.output_defines(s)[0]}, BUILD_OPTIONS)
            for s in OUTPUT_SPACES]
    out += [("shade.cl", {"POW_IMPL": p, **d}, ()) for p in POW_DEFINES.values() for d in flag_variants(MODEL_FLAGS)[:2]]
    out += [("shade.cl", {"POW_IMPL": POW_DEFINES["exp2"], **d}, ()) for d in flag_variants(MODEL_FLAGS)[2:]]
    out += [("shade.cl", {"POW_IMPL": POW_DEFINES["exp2"], **dict.fromkeys(MODEL_FLAGS), **colour.output_defines(s)[0]},
             ()) for s in OUTPUT_SPACES]
    for name, options in (("colour.cl", ()), ("colour_fast.cl", BUILD_OPTIONS)):     # every decode and encode
        pairs = [("rgb", s) for s in SPACES] + [(s, "rgb") for s in OUTPUT_SPACES]
        out += [(name, colour.kernel_defines(src, dst, alpha), options) for (src, dst) in pairs for alpha in (False, True)]
    out += [("gbuffer.cl", {}, ()), ("limits.cl", {"CHAINS": 8}, ())]
    out += [("bench_pow.cl", {"POW_IMPL": p}, ()) for p in POW_DEFINES.values()]
    return out


@pytest.mark.parametrize("target", TARGETS)
def test_every_program_variant_parses_for_gpu_targets(parse, target):
    problems = {}
    for source, defines, options in variants():
        diagnostics = parse(source, defines, options, target)
        if diagnostics:
            problems[f"{source} {' '.join(runtime.compile_options(defines, options))}"] = diagnostics[:3]
    assert not problems, "\n".join(f"{k}:\n  " + "\n  ".join(v) for k, v in list(problems.items())[:5])


def test_the_check_sees_x86_only_code(parse):
    """The check can fail: forced onto the x86 path, the fast kernel's AVX-512 built-ins are unknown
    to a GPU target."""
    diagnostics = parse("shade_fast.cl", {"FAST_MATH": "FAST_MATH_AVX512"}, BUILD_OPTIONS)
    assert any("__builtin_ia32_" in d for d in diagnostics), diagnostics
