"""The numpy dtypes in phongcl.structs mirror the C structs of kernels/phong_types.h."""
import pytest
from struct_probe import check_struct

from phongcl import structs
from phongcl.runtime import load_source


@pytest.mark.parametrize("struct_name", sorted(structs.STRUCTS))
def test_struct_matches_header(device, struct_name):
    check_struct(device, "phong_types.h", struct_name, structs.STRUCTS[struct_name])


def header_define(header: str, name: str) -> str:
    """The value of `#define NAME value` in kernels/HEADER (the first such line)."""
    for line in load_source(header).splitlines():
        words = line.split()
        if words[:2] == ["#define", name] and len(words) >= 3:
            return words[2]
    raise AssertionError(f"kernels/{header} defines no {name}")


def test_fast_kernel_constants_match_headers():
    """The host's copies of the fast kernels' constants are the headers' values, and the culling
    pass's per-pack boxes fill the per-tile buffer fast.shade sizes only while a pack is a tile wide."""
    assert int(header_define("pack16.h", "FAST_PACK")) == structs.FAST_PACK
    assert int(header_define("shade_fast.h", "FAST_TILE")) == structs.FAST_TILE
    assert int(header_define("fast_math.h", "FAST_POW_INT_MAX")) == structs.FAST_POW_INT_MAX
    assert structs.FAST_PACK == structs.FAST_TILE


def test_light_kinds_match_header():
    header = load_source("phong_types.h")
    for k, kind in enumerate(structs.LIGHT_KINDS):
        assert f"#define LIGHT_{kind.upper()}" in header
        line = next(l for l in header.splitlines() if l.startswith(f"#define LIGHT_{kind.upper()}"))
        assert int(line.split()[2]) == k
    for k, mode in enumerate(structs.FOG_MODES):
        line = next(l for l in header.splitlines() if l.startswith(f"#define FOG_{mode.upper()}"))
        assert int(line.split()[2]) == k


def test_pow_choices_have_kernel_defines():
    """Every [shading] pow a scene may name has its kernels/pow.h implementation (shading.POW_DEFINES)
    and a benchmark case (matrix.POW_IMPLS): a new choice in the scene model cannot reach shade
    unmapped."""
    from phongcl.benchmark.matrix import POW_IMPLS
    from phongcl.scene import Shading, field_choices
    from phongcl.shading import POW_DEFINES

    choices = field_choices(Shading, "pow")
    assert set(POW_DEFINES) == set(choices) == set(POW_IMPLS)
    for name in POW_DEFINES.values():
        assert header_define("pow.h", name).isdigit()
