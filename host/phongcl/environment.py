"""Environment defaults for OpenCL implementations, set when phongcl is imported, before any device
query starts one (phongcl/__init__ imports this module and nothing heavy; phongcl.runtime too)."""
import os

# PoCL's CPU device pins its worker threads to cores when POCL_AFFINITY=1 (read when PoCL starts,
# i.e. at the first device query; `import phongcl` runs this module before any). Unpinned, Linux
# often ran both workers of a kernel of a few ms on one core: 512x512 with 16 point lights 1.39x / 1.49x
# faster pinned, 1080p 1.05x / 1.36x, 4K 1.01x / 1.07x, the colour kernels 1.02x / 1.04x (Phong /
# Blinn medians of per-pair ratios, 6 alternating processes; slower in none). A value the
# environment already has is kept (POCL_AFFINITY=0 turns it off). Only where the process may run
# on every CPU: PoCL pins worker i to CPU i whatever the process's mask, so under taskset or a
# cpuset it would put workers on CPUs the user excluded.
POCL_DEFAULTS = {"POCL_AFFINITY": "1"}


def _may_use_every_cpu() -> bool:
    try:
        return len(os.sched_getaffinity(0)) == os.cpu_count()
    except (AttributeError, OSError):      # no affinity masks here (not Linux): nothing to respect
        return True


if _may_use_every_cpu():
    for _name, _value in POCL_DEFAULTS.items():
        os.environ.setdefault(_name, _value)
