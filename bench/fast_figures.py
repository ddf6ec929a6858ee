"""Figures of the fast path (phongcl.fast) for bench/RESULTS.md, measured side by side in one run.

    python bench/fast_figures.py [--rounds 5] [--part all|rate|cull|memory|e2e]

rate:   1920x1080 spheres, 16 point lights (phongcl.benchmark.workload), Blinn and Phong: the fast
        kernel (and the same with -DFAST_POW_EXP2_ONLY), the readable kernel, Dr.Jit, Numba and the
        FMA peak, rounds interleaved; ratios are medians of per-round ratios.
cull:   256 point lights with finite ranges: culled, brute force (same kernel, every light tested
        per 16-pixel pack) and brute force with no early exits (every light at every pixel).
memory: peak resident memory of shading 1080p, 4K, 8K with 256 ranged lights (one process each),
        beside the bytes of the G-buffer arrays and of the output.
e2e:    `phongcl shade SCENE -o out.exr --verbose` split, warm cache.
Timings are noisy on a shared machine: compare within one run, as ratios.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

warnings.simplefilter("ignore")


def _case_scene(lights: int, specular: str, ranged: bool, w: int = 1920, h: int = 1080):
    from phongcl.benchmark.workload import Case, make_gbuffer, make_scene
    gb = make_gbuffer(w, h)
    case = Case(specular=specular, width=w, height=h, lights=lights, ranged=ranged)
    return case, make_scene(case, gb), gb


def part_rate(rounds: int) -> None:
    """Every variant and the FMA peak in the same interleaved rounds: ratios and % of roof hold even
    when the shared machine's load drifts between rounds."""
    from phongcl import fast
    from phongcl.benchmark import flops
    from phongcl.benchmark.limits import FmaPeak
    from phongcl.benchmark.peers import PeerUnavailable, make_peer
    from phongcl.runtime import get_runtime
    from phongcl.shading import ShadeStats, shade

    rt = get_runtime()
    fma = FmaPeak(rt)
    fma.run()
    print("| variant | kernel min ms | median ms | G pixel-lights/s (median) | % of roofline (per round) | "
          "vs exp2-only fast | vs Dr.Jit | vs Numba |")
    print("|---|---|---|---|---|---|---|---|")
    peaks = []
    for specular in ("blinn", "phong"):
        case, scene, gb = _case_scene(16, specular, False)
        fpl = flops.flops_per_pixel_light(specular, "local", "point")
        runs = {"fast": lambda st: fast.shade(scene, gb, rt, st),
                "fast, exp2 pow only": lambda st: fast.shade(scene, gb, rt, st, defines={"FAST_POW_EXP2_ONLY": None}),
                "readable": lambda st: shade(scene, gb, device=rt, stats=st, engine="simple")}
        for name in ("drjit", "numba"):
            try:
                peer = make_peer(name)
                prepared = peer.prepare(scene, gb)
                peer.run(prepared)
            except PeerUnavailable:
                continue

            def peer_run(st, peer=peer, prepared=prepared):
                t = time.perf_counter()
                peer.run(prepared)
                st.kernel += time.perf_counter() - t
            runs[name] = peer_run
        times = {k: [] for k in runs}
        peak = []
        for k, f in runs.items():
            f(ShadeStats())                                 # builds, JIT: not a round
        for _ in range(rounds):
            peak.append(fma.run().rate)
            for k, f in runs.items():
                st = ShadeStats()
                f(st)
                times[k].append(st.kernel)
        peaks += peak

        def ratio(a, b):
            return statistics.median(x / y for x, y in zip(times[a], times[b])) if a in times and b in times else float("nan")
        for k, v in times.items():
            med = statistics.median(v)
            roof = statistics.median(case.pixel_lights / t * fpl / p for t, p in zip(v, peak))
            print(f"| {specular} {k} | {min(v) * 1e3:.2f} | {med * 1e3:.2f} | {case.pixel_lights / med / 1e9:.2f} | "
                  f"{100 * roof:.0f}% | {ratio('fast, exp2 pow only', k):.2f}x | {ratio('drjit', k):.1f}x | "
                  f"{ratio('numba', k):.1f}x |")
    print(f"FMA peak in these rounds: median {statistics.median(peaks) / 1e9:.0f} GFLOP/s "
          f"(min {min(peaks) / 1e9:.0f}, max {max(peaks) / 1e9:.0f}); {flops.flops_per_pixel_light('blinn', 'local', 'point')}"
          f" / {flops.flops_per_pixel_light('phong', 'local', 'point')} FLOPs per pixel-light (Blinn / Phong)")


def part_cull(rounds: int) -> None:
    from phongcl import fast
    from phongcl.runtime import get_runtime
    from phongcl.shading import ShadeStats

    rt = get_runtime()
    print("| 256 ranged lights, 1080p | kernel min ms | median ms | cull kernel ms | culled is faster by |")
    print("|---|---|---|---|---|")
    for specular in ("blinn", "phong"):
        case, scene, gb = _case_scene(256, specular, True)
        runs = {"culled": {"cull": True}, "brute force (per-pack early exits)": {"cull": False},
                "brute force, every light at every pixel": {"cull": False, "defines": {"FAST_NO_SKIP": None}}}
        times = {k: [] for k in runs}
        cull_s = []
        for k, kw in runs.items():
            fast.shade(scene, gb, rt, ShadeStats(), **kw)
        for _ in range(rounds):
            for k, kw in runs.items():
                st = ShadeStats()
                fast.shade(scene, gb, rt, st, **kw)
                times[k].append(st.kernel)
                if k == "culled":
                    cull_s.append(st.extra.get("cull (in kernel)", 0.0))
        c = min(times["culled"])
        for k, v in times.items():
            extra = f"{min(cull_s) * 1e3:.2f}" if k == "culled" else ""
            print(f"| {specular} {k} | {min(v) * 1e3:.2f} | {statistics.median(v) * 1e3:.2f} | {extra} | "
                  f"{min(v) / c:.1f}x |")


MEMORY_CHILD = """
import json, sys, warnings; warnings.simplefilter("ignore")
w, h = int(sys.argv[1]), int(sys.argv[2])
from phongcl import fast
from phongcl.benchmark.workload import Case, make_gbuffer, make_scene
from phongcl.runtime import get_runtime
from phongcl.shading import ShadeStats
def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"): return int(line.split()[1]) * 1024
def rss():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"): return int(line.split()[1]) * 1024
rt = get_runtime()
gb = make_gbuffer(w, h, device=rt)
scene = make_scene(Case(width=w, height=h, lights=256, ranged=True), gb)
import gc; gc.collect()
inputs = sum(a.nbytes for a in (gb.position, gb.normal, gb.alpha, gb.matid))
before = rss()
open("/proc/self/clear_refs", "w").write("5")        # reset the peak to the current RSS
st = ShadeStats()
out = fast.shade(scene, gb, rt, st)
print(json.dumps({"inputs": inputs, "output": out.nbytes, "rss_before": before, "peak": hwm(),
                  "kernel": st.kernel}))
"""


def part_memory() -> None:
    print("| image | G-buffer arrays | output | RSS before shading | peak RSS while shading | "
          "peak - before - output | kernel s |")
    print("|---|---|---|---|---|---|---|")
    for w, h in ((1920, 1080), (3840, 2160), (7680, 4320)):
        res = subprocess.run([sys.executable, "-c", MEMORY_CHILD, str(w), str(h)], capture_output=True, text=True)
        if res.returncode:
            print(f"| {w}x{h} | failed: {res.stderr.strip().splitlines()[-1]} |")
            continue
        r = json.loads(res.stdout.strip().splitlines()[-1])
        mib = lambda b: f"{b / 2**20:.0f} MiB"  # noqa: E731
        print(f"| {w}x{h} | {mib(r['inputs'])} | {mib(r['output'])} | {mib(r['rss_before'])} | {mib(r['peak'])} | "
              f"{mib(r['peak'] - r['rss_before'] - r['output'])} | {r['kernel']:.2f} |")


def _toml(doc: dict) -> str:
    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)
    lines = [f"format = {value(doc['format'])}"]
    for table in ("camera", "gbuffer", "shading"):
        lines.append(f"[{table}]")
        lines += [f"{k} = {value(v)}" for k, v in doc[table].items()]
    for light in doc["lights"]:
        lines.append("[[lights]]")
        lines += [f"{k} = {value(v)}" for k, v in light.items()]
    return "\n".join(lines) + "\n"


def part_e2e_run() -> None:
    from phongcl.benchmark.workload import Case, scene_dict
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "ranged256.toml"
        scene.write_text(_toml(scene_dict(Case(width=1920, height=1080, lights=256, ranged=True))))
        for engine in ("fast", "simple"):
            for attempt in range(2):                       # the second run has warm program caches
                res = subprocess.run([sys.executable, "-m", "phongcl.cli", "shade", str(scene), "-o",
                                      str(Path(tmp) / "out.exr"), "--verbose", "--engine", engine],
                                     capture_output=True, text=True)
            print(f"engine {engine} (warm):")
            print("\n".join("    " + l for l in res.stderr.strip().splitlines() if "ms" in l))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--part", default="all", choices=("all", "rate", "cull", "memory", "e2e"))
    args = p.parse_args()
    import pyopencl as cl

    from phongcl.runtime import get_runtime
    rt = get_runtime()
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {rt.info.label}, {rt.info.version}, {os.cpu_count()} cores, "
          f"pyopencl {cl.VERSION_TEXT}")
    if args.part in ("all", "rate"):
        part_rate(args.rounds)
    if args.part in ("all", "cull"):
        part_cull(args.rounds)
    if args.part in ("all", "memory"):
        part_memory()
    if args.part in ("all", "e2e"):
        part_e2e_run()


if __name__ == "__main__":
    main()
