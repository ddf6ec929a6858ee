"""The numpy dtypes in phongcl.structs mirror the C structs of kernels/phong_types.h."""
import pytest
from struct_probe import check_struct

from phongcl import structs
from phongcl.runtime import load_source


@pytest.mark.parametrize("struct_name", sorted(structs.STRUCTS))
def test_struct_matches_header(device, struct_name):
    check_struct(device, "phong_types.h", struct_name, structs.STRUCTS[struct_name])


def test_light_kinds_match_header():
    header = load_source("phong_types.h")
    for k, kind in enumerate(structs.LIGHT_KINDS):
        assert f"#define LIGHT_{kind.upper()}" in header
        line = next(l for l in header.splitlines() if l.startswith(f"#define LIGHT_{kind.upper()}"))
        assert int(line.split()[2]) == k
    for k, mode in enumerate(structs.FOG_MODES):
        line = next(l for l in header.splitlines() if l.startswith(f"#define FOG_{mode.upper()}"))
        assert int(line.split()[2]) == k
