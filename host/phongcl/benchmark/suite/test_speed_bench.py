"""The speed targets' figures, in the same run as the rest of the suite:

- speed targets: the headline case (16 point lights, 1080p in the results preset) with the fast
  kernel, the FMA peak and the Dr.Jit and Numba peers interleaved round by round, over
  matrix.TARGET_ROUNDS_FACTOR times the suite's rounds;
- culling: ranged point lights (matrix.many_lights_case) shaded by the fast kernel with its tile
  lists, without them (every light tested per 16-pixel pack, the per-pack early exits kept) and with
  no early exit at all (-DFAST_NO_SKIP: every light at every pixel); alternating rounds, so ratios
  are medians of per-round ratios;
- goniometric: 16 goniometric (IES table) lights shaded by the fast kernel, by the readable one,
  and the same lights as point lights by the fast kernel (what the table lookup costs), in
  alternating rounds;
- devices: the headline case on every OpenCL device this process sees (`phongcl devices`; another
  runtime is added through the ICD loader, e.g. OCL_ICD_VENDORS), the fast and the readable kernel,
  all in alternating rounds with each device's FMA peak, so device-to-device ratios are per-round
  (with one device: its two kernels);
- output: the headline lights at matrix.output_sizes, the fast kernel writing a new image per call
  (what one `phongcl shade` does) and the same array given again (`shade(out=...)`, relighting),
  in alternating rounds: the difference is the OS zeroing the new image's pages on first write;
- memory: peak resident memory of shading the case at each matrix.memory_sizes size, one process
  each (phongcl.benchmark.peak_memory);
- end to end: `phongcl shade SCENE.toml -o out.exr --verbose` on the case with its G-buffer read
  from an EXR (written once by `phongcl gbuffer`), warm PoCL program cache; the split is the command's own.
Every image (the fast kernel's and the peers') is checked against the NumPy reference before
anything is timed.
"""
import json
import os
import re
import statistics
import subprocess
import sys
import time

import numpy as np
import pytest

from phongcl.benchmark.matrix import (PRESETS, TARGET_ROUNDS_FACTOR, e2e_engines, goniometric_case,
                                     many_lights_case, memory_sizes, output_sizes)
from phongcl.benchmark.workload import GBUFFER_SEED, make_gbuffer, make_scene, rows_step, scene_toml, subsample


def _assert_matches_reference(image, scene, gbuffer, step, what):
    from phongcl import reference

    want = reference.shade(scene, subsample(gbuffer, step))
    err = float(np.abs(image[::step] - want).max() / max(1.0, float(np.abs(want).max())))
    assert err < 1e-4, f"{what}: differs from the reference by {err:g}"


@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_speed_targets(benchmark, specular, rounds, device, preset):
    """The headline case (16 point lights, local viewer, matrix.peer_cases' size): the fast kernel,
    the FMA peak and the Dr.Jit and Numba peers in the same interleaved rounds, so the rate, the
    % of roof (against that round's peak) and the ratios to each peer are per-round figures whose
    medians hold even when the shared machine's speed drifts between rounds."""
    from phongcl import fast
    from phongcl.benchmark import flops
    from phongcl.benchmark.limits import FmaPeak
    from phongcl.benchmark.matrix import limit_scale, peer_cases
    from phongcl.benchmark.measure import timed_peer_run
    from phongcl.benchmark.peers import check, make_peer
    from phongcl.shading import ShadeStats

    benchmark.group = "speed targets"
    case = next(c for name, c in peer_cases(preset) if c.specular == specular)
    gbuffer = make_gbuffer(case.width, case.height, device=device)
    scene = make_scene(case, gbuffer)
    if fast.unsupported(scene, gbuffer, runtime=device) is not None:
        pytest.skip("the fast kernel does not run this case here")
    peak = FmaPeak(device, iterations=max(16, int(2048 * limit_scale(preset))))
    fpl = flops.flops_per_pixel_light(case.specular, case.viewer, case.kind, case.pow, case.shininess)
    step = rows_step(gbuffer, case.lights, budget=5e5)
    check_gb = subsample(gbuffer, step)
    peers, excluded = {}, {}
    for name in ("drjit", "numba"):
        # a peer that is missing, fails to run here (Dr.Jit without libLLVM) or disagrees with the
        # reference is left out with its reason, and the fast kernel's figures are still measured
        try:
            peer = make_peer(name)
            check(peer, scene, check_gb)                   # raises if it disagrees with the reference
            prepared = peer.prepare(scene, gbuffer)
            peer.run(prepared)                             # JIT / trace: not a round
        except Exception as exc:                           # noqa: BLE001 - any failure of a peer
            excluded[name] = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
            continue
        peers[name] = (peer, prepared)
    _assert_matches_reference(fast.shade(scene, gbuffer, device, ShadeStats()), scene, gbuffer, step,
                              "fast kernel")                # also the build: not a round
    peak.run()
    rec = {"kernel_s": [], "peak_flops": []}
    for name in peers:
        rec[f"{name}_call_s"], rec[f"{name}_kernel_s"] = [], []

    def one_round():
        rec["peak_flops"].append(peak.run().rate)
        st = ShadeStats()
        fast.shade(scene, gbuffer, device, st)
        rec["kernel_s"].append(st.kernel)
        for name, (peer, prepared) in peers.items():
            wall, kernel = timed_peer_run(peer, prepared)
            rec[f"{name}_call_s"].append(wall)
            if kernel is not None:
                rec[f"{name}_kernel_s"].append(kernel)

    benchmark.pedantic(one_round, rounds=TARGET_ROUNDS_FACTOR * rounds, iterations=1, warmup_rounds=0)
    kernel = rec["kernel_s"]
    per_round = {"rate": [case.pixel_lights / k for k in kernel],
                 "roof_share": [case.pixel_lights / k * fpl / p for k, p in zip(kernel, rec["peak_flops"])]}
    for name in peers:
        for what in ("call", "kernel"):
            times = rec[f"{name}_{what}_s"]
            if times:
                per_round[f"vs_{name}_{what}"] = [t / k for t, k in zip(times, kernel)]
    benchmark.extra_info.update(kind="targets", case=case.as_dict(), case_id=case.id, flops_per_pixel_light=fpl,
                                rounds_data=rec, per_round=per_round, peers_excluded=excluded,
                                median={k: statistics.median(v) for k, v in per_round.items()},
                                kernel_median_s=statistics.median(kernel))


def _variant_rounds(benchmark, variants: dict, shade_one, rounds: int) -> dict:
    """{variant name: [ShadeStats of each round]}: every round shades every variant once, in turn, so
    a busy spell of the shared machine hits them alike. shade_one(variant, stats) shades one."""
    from phongcl.shading import ShadeStats

    stats = {name: [] for name in variants}

    def one_round():
        for name, variant in variants.items():
            st = ShadeStats()
            shade_one(variant, st)
            stats[name].append(st)

    benchmark.pedantic(one_round, rounds=rounds, iterations=1, warmup_rounds=0)
    return stats


def _medians_against(times: dict, first: str) -> tuple[dict, dict]:
    """(median kernel time of each variant, median over rounds of its time / variant `first`'s)."""
    base = times[first]
    return ({k: statistics.median(v) for k, v in times.items()},
            {k: statistics.median(b / a for a, b in zip(base, v)) for k, v in times.items()})


CULL_VARIANTS = {"culled": {"cull": True},
                 "brute force (per-pack early exits)": {"cull": False},
                 "every light at every pixel": {"cull": False, "defines": {"FAST_NO_SKIP": None}}}


@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_culling(benchmark, specular, rounds, device, preset):
    from phongcl import fast
    from phongcl.shading import ShadeStats

    benchmark.group = "culling"
    case = many_lights_case(preset, specular)
    gbuffer = make_gbuffer(case.width, case.height, device=device)
    scene = make_scene(case, gbuffer)
    if fast.unsupported(scene, gbuffer, runtime=device) is not None:
        pytest.skip("the fast kernel does not run this case here")
    step = rows_step(gbuffer, case.lights, budget=5e5)
    for name, options in CULL_VARIANTS.items():       # also builds each variant: not a round
        _assert_matches_reference(fast.shade(scene, gbuffer, device, ShadeStats(), **options), scene, gbuffer,
                                  step, name)
    stats = _variant_rounds(benchmark, CULL_VARIANTS,
                            lambda options, st: fast.shade(scene, gbuffer, device, st, **options), rounds)
    times = {name: [st.kernel for st in runs] for name, runs in stats.items()}
    medians, speedups = _medians_against(times, "culled")
    benchmark.extra_info.update(
        kind="cull", case=case.as_dict(), case_id=case.id, kernel_s=times,
        cull_kernel_s=[st.extra.get("cull (in kernel)", 0.0) for st in stats["culled"]],
        kernel_median_s=medians["culled"], variant_kernel_median_s=medians, speedup_median=speedups)


GONIO_VARIANTS = ("fast kernel", "readable kernel", "fast kernel, the same lights as point lights")


@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_goniometric(benchmark, specular, rounds, device, preset):
    """matrix.goniometric_case: the fast kernel's even-grid table lookup against the readable
    kernel's (goniometric.h: built-in atan2, binary searches), and against point lights at the same
    places with the same attenuation (each image checked against the reference first)."""
    from dataclasses import replace

    from phongcl.shading import shade

    benchmark.group = "goniometric"
    case = goniometric_case(preset, specular)
    gbuffer = make_gbuffer(case.width, case.height, device=device)
    scene = make_scene(case, gbuffer)
    as_points = replace(scene, lights=tuple(replace(l, type="point", photometry=None,
                                                    intensity=l.intensity * l.photometry.peak)
                                            for l in scene.lights))
    variants = {GONIO_VARIANTS[0]: (scene, "fast"), GONIO_VARIANTS[1]: (scene, "simple"),
                GONIO_VARIANTS[2]: (as_points, "fast")}
    step = rows_step(gbuffer, case.lights, budget=5e5)
    for name, (sc, engine) in variants.items():          # also builds each variant: not a round
        _assert_matches_reference(shade(sc, gbuffer, device=device, engine=engine), sc, gbuffer, step, name)
    stats = _variant_rounds(benchmark, variants, lambda variant, st: shade(variant[0], gbuffer, device=device,
                                                                           engine=variant[1], stats=st), rounds)
    times = {name: [st.kernel for st in runs] for name, runs in stats.items()}
    medians, over_fast = _medians_against(times, GONIO_VARIANTS[0])
    benchmark.extra_info.update(
        kind="gonio", case=case.as_dict(), case_id=case.id, kernel_s=times, kernel_median_s=medians[GONIO_VARIANTS[0]],
        variant_kernel_median_s=medians, time_over_fast_median=over_fast)


DEVICE_ENGINES = ("fast", "simple")


@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_devices(benchmark, specular, rounds, preset, device):
    """The headline case (matrix.peer_cases' size, 16 point lights) on each device and engine; the
    order of the variants alternates round by round. Per device: both engines' kernel times, its
    FMA peak in the same rounds (so its own % of roof), and its rate over the run's device's
    (--device, "default" in the report)."""
    from dataclasses import replace

    from phongcl import fast
    from phongcl.benchmark import flops
    from phongcl.benchmark.limits import FmaPeak
    from phongcl.benchmark.matrix import limit_scale, peer_cases
    from phongcl.runtime import get_runtime, list_devices
    from phongcl.shading import ShadeStats, shade

    benchmark.group = "devices"
    infos = list_devices()                                 # with one device: its fast vs readable kernel
    case = next(c for name, c in peer_cases(preset) if c.specular == specular)
    gbuffer = make_gbuffer(case.width, case.height, device=device)      # on the run's device (not PHONGCL_DEVICE's)
    step = rows_step(gbuffer, case.lights, budget=5e5)
    fpl = flops.flops_per_pixel_light(case.specular, case.viewer, case.kind, case.pow, case.shininess)
    default = device.info.index                            # the run's --device (it had been PHONGCL_DEVICE's)
    variants, peaks = {}, {}
    for info in infos:
        rt = get_runtime(info)
        peaks[info.index] = FmaPeak(rt, iterations=max(16, int(2048 * limit_scale(preset))))
        peaks[info.index].run()                            # builds: not a round
        for engine in DEVICE_ENGINES:
            scene = make_scene(replace(case, engine=engine), gbuffer)
            if engine == "fast" and fast.unsupported(scene, gbuffer, runtime=rt) is not None:
                continue
            _assert_matches_reference(shade(scene, gbuffer, device=rt), scene, gbuffer, step,
                                      f"{engine} kernel on {info.label}")   # also the build: not a round
            variants[(info.index, engine)] = (rt, scene)
    kernel_s = {key: [] for key in variants}
    peak_flops = {index: [] for index in peaks}
    order = list(variants)

    def one_round():
        forward = len(peak_flops[default]) % 2 == 0
        for index in (peaks if forward else reversed(list(peaks))):
            peak_flops[index].append(peaks[index].run().rate)
        for key in (order if forward else order[::-1]):
            rt, scene = variants[key]
            st = ShadeStats()
            shade(scene, gbuffer, device=rt, stats=st)
            kernel_s[key].append(st.kernel)

    benchmark.pedantic(one_round, rounds=rounds, iterations=1, warmup_rounds=0)
    rows = []
    for (index, engine), times in kernel_s.items():
        base = kernel_s.get((default, engine))
        rows.append({
            "device": infos[index].label, "driver": infos[index].device.driver_version.strip(), "index": index,
            "default": index == default, "engine": engine, "kernel_s": times,
            "kernel_median_s": statistics.median(times),
            "rate_median": statistics.median(case.pixel_lights / t for t in times),
            "roof_share_median": statistics.median(case.pixel_lights / t * fpl / p
                                                   for t, p in zip(times, peak_flops[index])),
            "peak_flops_median": statistics.median(peak_flops[index]),
            "vs_default_median": statistics.median(b / t for t, b in zip(times, base)) if base else None})
    benchmark.extra_info.update(kind="devices", case=case.as_dict(), case_id=case.id, flops_per_pixel_light=fpl,
                                rows=rows)


OUTPUT_VARIANTS = ("new output", "given output")
ALL_OUTPUT_SIZES = sorted({s for p in PRESETS for s in output_sizes(p)}, key=lambda s: s[0] * s[1])


@pytest.mark.parametrize("size", ALL_OUTPUT_SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test_output(benchmark, specular, size, rounds, device, preset):
    """16 point lights (the headline case's) at `size`: phongcl.shade into a new image each call
    against into the same array each call (out=), alternating, TARGET_ROUNDS_FACTOR x the rounds."""
    from phongcl.benchmark.workload import Case
    from phongcl.shading import shade

    if size not in output_sizes(preset):
        pytest.skip(f"{size[0]}x{size[1]} is not in the {preset} preset")
    benchmark.group = "output"
    case = Case(specular=specular, width=size[0], height=size[1])
    gbuffer = make_gbuffer(case.width, case.height, device=device)
    scene = make_scene(case, gbuffer)
    given = shade(scene, gbuffer, device=device)            # builds; its pages are now faulted in
    _assert_matches_reference(given, scene, gbuffer, rows_step(gbuffer, case.lights, budget=5e5), "given output")
    outs = {OUTPUT_VARIANTS[0]: None, OUTPUT_VARIANTS[1]: given}
    stats = _variant_rounds(benchmark, outs, lambda out, st: shade(scene, gbuffer, device=device, stats=st, out=out),
                            rounds * TARGET_ROUNDS_FACTOR)
    times = {name: [st.kernel for st in runs] for name, runs in stats.items()}
    medians, over_new = _medians_against(times, OUTPUT_VARIANTS[0])
    benchmark.extra_info.update(kind="output", case=case.as_dict(), case_id=case.id, kernel_s=times,
                                variant_kernel_median_s=medians, time_over_new_median=over_new,
                                engine_used=stats[OUTPUT_VARIANTS[0]][0].engine)


ALL_MEMORY_SIZES = sorted({s for p in PRESETS for s in memory_sizes(p)}, key=lambda s: s[0] * s[1])


def _device_env(device, env=None) -> dict:
    """The environment of a case's subprocess, on the run's device (--device)."""
    env = dict(os.environ if env is None else env)
    env["PHONGCL_DEVICE"] = str(device.info.index)
    return env


@pytest.mark.parametrize("size", ALL_MEMORY_SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_peak_memory(benchmark, size, preset, device):
    if size not in memory_sizes(preset):
        pytest.skip(f"{size[0]}x{size[1]} is not in the {preset} preset")
    benchmark.group = "memory"
    case = many_lights_case(preset)
    out = {}

    def one():
        res = subprocess.run([sys.executable, "-m", "phongcl.benchmark.peak_memory", str(size[0]), str(size[1]),
                              str(case.lights)], capture_output=True, text=True, env=_device_env(device))
        assert res.returncode == 0, res.stderr
        out.update(json.loads(res.stdout.strip().splitlines()[-1]))

    benchmark.pedantic(one, rounds=1, iterations=1, warmup_rounds=0)
    benchmark.extra_info.update(kind="memory", **out)


_SPLIT = re.compile(r"^\s+(\S.*?)\s+([0-9.]+) ms$")


@pytest.mark.parametrize("engine", e2e_engines("results"))
def test_end_to_end(benchmark, engine, rounds, preset, tmp_path, device):
    if engine not in e2e_engines(preset):
        pytest.skip(f"engine {engine} end to end is not in the {preset} preset")
    benchmark.group = "end to end"
    case = many_lights_case(preset)
    gb = tmp_path / "gbuffer.exr"
    made = subprocess.run([sys.executable, "-m", "phongcl.cli", "gbuffer", "spheres", "-o", str(gb),
                           "--size", f"{case.width}x{case.height}", "--seed", str(GBUFFER_SEED)], capture_output=True,
                          text=True, env=_device_env(device))
    assert made.returncode == 0, made.stderr
    scene = tmp_path / "scene.toml"
    scene.write_text(scene_toml(case, gbuffer={"path": gb.name}))
    command = [sys.executable, "-m", "phongcl.cli", "shade", str(scene), "-o", str(tmp_path / "out.exr"),
               "--verbose", "--engine", engine]
    # warm cache, as a user's second run has: PoCL's on-disk cache on (the suite turns it off for its
    # own build timings), in a folder of this test, filled by the first, untimed run
    env = {k: v for k, v in os.environ.items() if k not in ("POCL_KERNEL_CACHE", "PYOPENCL_NO_CACHE")}
    env["POCL_CACHE_DIR"] = str(tmp_path / "pocl-cache")
    env = _device_env(device, env)
    splits = []

    def one():
        t = time.perf_counter()
        res = subprocess.run(command, capture_output=True, text=True, env=env)
        wall = time.perf_counter() - t                  # what the user waits for: interpreter start and imports too
        assert res.returncode == 0, res.stderr
        splits.append({m.group(1): float(m.group(2)) * 1e-3 for m in map(_SPLIT.match, res.stderr.splitlines()) if m})
        splits[-1]["command wall"] = wall

    one()                                                 # fills PoCL's program cache: not a round
    splits.clear()
    benchmark.pedantic(one, rounds=max(1, min(rounds, 3)), iterations=1, warmup_rounds=0)
    medians = {k: statistics.median(s[k] for s in splits if k in s) for k in splits[0]}
    benchmark.extra_info.update(kind="e2e", engine=engine, case=case.as_dict(), case_id=case.id,
                                command="phongcl shade SCENE.toml -o out.exr --verbose", splits=splits,
                                split_median_s=medians)
