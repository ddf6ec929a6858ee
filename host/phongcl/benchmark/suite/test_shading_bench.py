"""Shading cases: phongcl.shade on the spheres G-buffer, kernel and end-to-end time per case.

The pow sweep's cases (shininess fixed) also record their image's max error against the float64
reference, so each pow implementation's speed and error sit side by side."""
from phongcl.benchmark.measure import opencl_case


def test_shading(benchmark, case, rounds, device):
    benchmark.group = "shading"
    opencl_case(benchmark, case, rounds, device=device, check=case.shininess is not None)
