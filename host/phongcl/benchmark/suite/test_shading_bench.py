"""Shading cases: phongcl.shade on the spheres G-buffer, kernel and end-to-end time per case;
and R/H pairs, Phong and Blinn in alternating rounds of one test, for the R-versus-H answer.

The pow sweep's cases (shininess fixed) also record their image's max error against the float64
reference, so each pow implementation's speed and error sit side by side."""
from phongcl.benchmark.measure import opencl_case, paired_case


def test_shading(benchmark, case, rounds, device):
    benchmark.group = "shading"
    opencl_case(benchmark, case, rounds, device=device, check=case.shininess is not None)


def test_rh_pair(benchmark, pair_case, rounds, device):
    benchmark.group = "R vs H"
    paired_case(benchmark, pair_case, rounds, device=device)
