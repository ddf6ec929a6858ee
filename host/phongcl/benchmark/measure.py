"""Timing one case under pytest-benchmark, and what gets recorded beside the timings.

pytest-benchmark times the whole call (end to end: pack, upload, kernel, download for OpenCL; the
peer's shading for a peer). Inside each round the OpenCL kernel's own time is read from its
profiling event (ShadeStats.kernel), so kernel and end-to-end times come from the same rounds.
Everything is stored in `benchmark.extra_info`, which pytest-benchmark writes into its JSON; the
report reads nothing else.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from .. import reference
from ..runtime import get_runtime
from ..shading import ShadeStats, shade
from . import flops as flops_mod
from .peers import check as check_peer
from .peers import make_peer, max_error
from .workload import Case, make_gbuffer, make_scene, rows_step, subsample

# Build seconds of each shading variant, kept from its first (cold) build in this process.
_BUILDS: dict[tuple, tuple[float, list]] = {}


def _median(values) -> float:
    return float(statistics.median(values)) if values else float("nan")


def engine_used(scene, gbuffer, rt) -> str:
    """Which kernel shading.shade runs for a scene: "fast" (kernels/shade_fast.cl) or "simple"."""
    if scene.shading.engine == "simple":
        return "simple"
    try:
        from .. import fast
    except ImportError:          # a phongcl without the fast path
        return "simple"
    return "fast" if fast.unsupported(scene, gbuffer, runtime=rt) is None else "simple"


def opencl_case(benchmark, case: Case, rounds: int, *, device=None, check: bool = False) -> dict:
    """Benchmark phongcl.shade on a case; returns the extra_info it recorded."""
    rt = get_runtime(device)
    gbuffer = make_gbuffer(case.width, case.height, device=rt)
    scene = make_scene(case, gbuffer)
    variant = (case.specular, case.viewer, case.pow)

    n_before = len(rt.builds)
    warm = ShadeStats()
    t0 = time.perf_counter()
    shade(scene, gbuffer, device=rt, stats=warm)              # builds the program; not a round
    first_call = time.perf_counter() - t0
    new_builds = rt.builds[n_before:]
    if new_builds:
        _BUILDS[variant] = (sum(b.seconds for b in new_builds), [f"{b.source}: {' '.join(b.options)}" for b in new_builds])
    build_seconds, build_options = _BUILDS.get(variant, (float("nan"), []))

    rounds_stats: list[ShadeStats] = []
    walls: list[float] = []

    def one_round():
        st = ShadeStats()
        t = time.perf_counter()
        shade(scene, gbuffer, device=rt, stats=st)
        walls.append(time.perf_counter() - t)
        rounds_stats.append(st)

    benchmark.pedantic(one_round, rounds=rounds, iterations=1, warmup_rounds=0)

    kernel = [s.kernel for s in rounds_stats]
    fpl = flops_mod.flops_per_pixel_light(case.specular, case.viewer, case.kind, case.pow, case.shininess)
    k_med = _median(kernel)
    info = {
        "kind": "shading", "impl": "opencl", "case": case.as_dict(), "case_id": case.id,
        "device": rt.info.label, "rounds": len(kernel), "engine_used": engine_used(scene, gbuffer, rt),
        "kernel_s": kernel, "kernel_median_s": k_med,
        "e2e_s": walls, "e2e_median_s": _median(walls),
        "upload_median_s": _median([s.upload for s in rounds_stats]),
        "download_median_s": _median([s.download for s in rounds_stats]),
        "build_s": build_seconds, "build_options": build_options, "first_call_s": first_call,
        "pixel_lights": case.pixel_lights, "flops_per_pixel_light": fpl,
        "pixel_lights_per_s": case.pixel_lights / k_med if k_med > 0 else float("nan"),
        "gflops": case.pixel_lights * fpl / k_med / 1e9 if k_med > 0 else float("nan"),
    }
    if check:
        sub = subsample(gbuffer, rows_step(gbuffer, case.lights))
        got = shade(scene, sub, device=rt)
        absolute, relative = max_error(got, reference.shade(scene, sub))
        info["max_error"] = absolute
        info["max_error_relative"] = relative
    benchmark.extra_info.update(info)
    return info


def paired_case(benchmark, case: Case, rounds: int, *, device=None) -> dict:
    """R and H on the same case in alternating rounds (R H, H R, R H, ...), so that a change in the
    machine's background load hits both alike: the answer to "is H cheaper than R?" comes from
    these per-round ratios. pytest-benchmark times each pair of calls end to end."""
    rt = get_runtime(device)
    gbuffer = make_gbuffer(case.width, case.height, device=rt)
    scenes = {spec: make_scene(replace(case, specular=spec), gbuffer) for spec in ("phong", "blinn")}
    for scene in scenes.values():
        shade(scene, gbuffer, device=rt)                     # builds; not a round
    kernel = {"phong": [], "blinn": []}
    order = [("phong", "blinn"), ("blinn", "phong")]

    def one_round():
        for spec in order[len(kernel["phong"]) % 2]:
            st = ShadeStats()
            shade(scenes[spec], gbuffer, device=rt, stats=st)
            kernel[spec].append(st.kernel)

    benchmark.pedantic(one_round, rounds=rounds, iterations=1, warmup_rounds=0)
    per_round = [r / h for r, h in zip(kernel["phong"], kernel["blinn"])]
    quartiles = np.percentile(per_round, [25, 75]) if per_round else [float("nan")] * 2
    info = {
        "kind": "rh_pair", "impl": "opencl", "case": replace(case, specular="blinn").as_dict(),
        "case_id": replace(case, specular="blinn").id, "rounds": len(per_round),
        "engine_used": engine_used(scenes["blinn"], gbuffer, rt),
        "kernel_phong_s": kernel["phong"], "kernel_blinn_s": kernel["blinn"],
        "kernel_phong_median_s": _median(kernel["phong"]), "kernel_blinn_median_s": _median(kernel["blinn"]),
        "ratio_rounds": per_round, "ratio_median": _median(per_round),
        "ratio_q1": float(quartiles[0]), "ratio_q3": float(quartiles[1]),
    }
    benchmark.extra_info.update(info)
    return info


def timed_peer_run(peer, prepared) -> tuple[float, float | None]:
    """One call of a peer: its wall seconds, and its own kernel seconds where it reports them
    (Dr.Jit's kernel history, `last_kernel_s`), else None."""
    t = time.perf_counter()
    peer.run(prepared)
    return time.perf_counter() - t, getattr(peer, "last_kernel_s", None)


def peer_case(benchmark, peer_name: str, case: Case, rounds: int, *, device=None) -> dict:
    """Benchmark a peer on a case after checking it against the reference (raises if it disagrees)."""
    peer = make_peer(peer_name)                              # PeerUnavailable: the caller skips
    gbuffer = make_gbuffer(case.width, case.height, device=device)
    scene = make_scene(case, gbuffer)
    check_gb = subsample(gbuffer, rows_step(gbuffer, case.lights, budget=5e5))
    absolute, relative = check_peer(peer, scene, check_gb)

    prepared = peer.prepare(scene, gbuffer)
    t0 = time.perf_counter()
    peer.run(prepared)                                       # JIT compile / trace: not a round
    first_call = time.perf_counter() - t0
    walls: list[float] = []
    kernels: list[float] = []          # a peer's own kernel time where it reports one (Dr.Jit)

    def one_round():
        wall, kernel = timed_peer_run(peer, prepared)
        walls.append(wall)
        if kernel is not None:
            kernels.append(kernel)

    benchmark.pedantic(one_round, rounds=rounds, iterations=1, warmup_rounds=0)
    med = _median(walls)
    info = {
        "kind": "peer", "impl": peer_name, "description": peer.description, "case": case.as_dict(),
        "case_id": case.id, "rounds": len(walls), "time_s": walls, "time_median_s": med,
        "first_call_s": first_call, "max_error": absolute, "max_error_relative": relative,
        "pixel_lights": case.pixel_lights, "pixel_lights_per_s": case.pixel_lights / med if med > 0 else float("nan"),
    }
    if kernels:
        k_med = _median(kernels)
        info.update(kernel_s=kernels, kernel_median_s=k_med, kernel_pixel_lights_per_s=case.pixel_lights / k_med)
    benchmark.extra_info.update(info)
    return info


def event_rounds(benchmark, run, rounds: int) -> list:
    """Run `run()` (returning a limits.Measurement) for `rounds` timed rounds after one warm-up."""
    run()
    results = []
    benchmark.pedantic(lambda: results.append(run()), rounds=rounds, iterations=1, warmup_rounds=0)
    return results


def rate_summary(results) -> dict:
    rates = [m.rate for m in results]
    return {"rates": rates, "rate_median": _median(rates), "rate_max": float(np.max(rates)) if rates else float("nan"),
            "seconds_median": _median([m.seconds for m in results]), "work": results[0].work if results else 0.0}
