"""Peak resident memory of shading one benchmark case, in a process of its own:

    python -m phongcl.benchmark.peak_memory WIDTH HEIGHT [LIGHTS]

prints one JSON line: the bytes of the G-buffer arrays ("inputs") and of the output, the resident
set before shading and its peak while shading (Linux /proc/self/status VmHWM, reset just before
shading through /proc/self/clear_refs, after the program was built on a few rows), and the kernel
seconds. The case is the suite's many-lights case (spheres, ranged point lights, default 256).
"""
from __future__ import annotations

import gc
import json
import sys
import warnings


def _status(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024           # kB -> bytes
    raise RuntimeError(f"/proc/self/status has no {field}")


def main(argv=None) -> None:
    warnings.simplefilter("ignore")
    args = sys.argv[1:] if argv is None else argv
    width, height = int(args[0]), int(args[1])
    lights = int(args[2]) if len(args) > 2 else 256
    from phongcl import fast
    from phongcl.benchmark.workload import Case, make_gbuffer, make_scene, subsample
    from phongcl.runtime import get_runtime
    from phongcl.shading import ShadeStats

    rt = get_runtime()
    gbuffer = make_gbuffer(width, height, device=rt)
    scene = make_scene(Case(width=width, height=height, lights=lights, ranged=True), gbuffer)
    fast.shade(scene, subsample(gbuffer, max(1, height // 16)), rt, ShadeStats())   # builds the program: not measured
    gc.collect()
    inputs = sum(a.nbytes for a in (gbuffer.position, gbuffer.normal, gbuffer.alpha, gbuffer.matid) if a is not None)
    before = _status("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:            # the peak restarts from the current RSS
        f.write("5")
    stats = ShadeStats()
    out = fast.shade(scene, gbuffer, rt, stats)
    print(json.dumps({"width": width, "height": height, "lights": lights, "inputs": inputs, "output": out.nbytes,
                      "rss_before": before, "peak": _status("VmHWM"), "kernel_s": stats.kernel}))


if __name__ == "__main__":
    main()
