"""The benchmark code runs, and its peers and workloads agree with the reference. No timing is
asserted anywhere (benchmarks measure; tests assert behaviour)."""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import phongcl
from phongcl import reference, shade
from phongcl.benchmark import flops, limits, matrix, peers, report
from phongcl.benchmark.workload import LIGHT_KINDS, Case, make_gbuffer, make_scene, subsample

W, H = 48, 32


@pytest.fixture(scope="module")
def gbuffer():
    return make_gbuffer(W, H)


def test_workload_is_deterministic_and_prefix_stable():
    a = make_scene(Case(kind="spot", lights=16))
    b = make_scene(Case(kind="spot", lights=16))
    c = make_scene(Case(kind="spot", lights=4))
    assert a.lights == b.lights
    # light k sits in the same place whatever the count (only the intensity share changes)
    assert [(l.position, l.direction) for l in a.lights[:4]] == [(l.position, l.direction) for l in c.lights]
    ranged = make_scene(Case(kind="point", lights=3, ranged=True))
    assert all(l.range < 1e29 for l in ranged.lights)


def test_fixed_shininess_replaces_every_material(gbuffer):
    scene = make_scene(Case(shininess=128.0, width=W, height=H), gbuffer)
    assert {m.shininess for m in scene.materials} == {128.0}
    assert len(scene.materials) == len(gbuffer.materials)


@pytest.mark.parametrize("kind", LIGHT_KINDS + ("goniometric",))
def test_workload_lights_light_the_spheres(gbuffer, kind):
    """Every kind's lights reach some pixels, so the benchmark times real shading work."""
    scene = make_scene(Case(kind=kind, lights=4, width=W, height=H), gbuffer)
    ref = reference.shade(scene, gbuffer)
    ambient_only = reference.shade(replace(scene, lights=()), gbuffer)
    assert np.max(ref[..., :3] - ambient_only[..., :3]) > 0.05


@pytest.mark.parametrize("name", ["numba", "drjit"])
@pytest.mark.parametrize("kind", LIGHT_KINDS)
@pytest.mark.parametrize("specular,viewer", [("phong", "local"), ("blinn", "local"), ("phong", "infinite"),
                                             ("blinn", "infinite")])
def test_peer_agrees_with_reference(gbuffer, name, kind, specular, viewer):
    try:
        peer = peers.make_peer(name)
    except peers.PeerUnavailable as exc:
        pytest.skip(str(exc))
    scene = make_scene(Case(specular=specular, viewer=viewer, kind=kind, lights=3, width=W, height=H), gbuffer)
    ref = reference.shade(scene, gbuffer)
    got = peer.run(peer.prepare(scene, gbuffer))
    assert got.shape == ref.shape
    np.testing.assert_array_equal(got[..., 3], ref[..., 3])
    np.testing.assert_allclose(got[..., :3], ref[..., :3], atol=2e-4 * max(1.0, float(ref[..., :3].max())))


def test_peer_check_rejects_a_wrong_peer(gbuffer):
    """The check before timing can fail: a peer that drops the specular term is caught."""
    class NoSpecular(peers.NumpyPeer):
        name = "broken"

        def run(self, prepared):
            scene, gb = prepared
            dull = replace(scene, materials=tuple(replace(m, ks=(0.0, 0.0, 0.0)) for m in gb.materials))
            return reference.shade(dull, gb)

    scene = make_scene(Case(lights=4, width=W, height=H), gbuffer)
    with pytest.raises(AssertionError, match="exceeds"):
        peers.check(NoSpecular(), scene, gbuffer)


def test_subsample_keeps_rows_and_shading(gbuffer):
    sub = subsample(gbuffer, 4)
    assert sub.shape == (len(range(0, H, 4)), W)
    scene = make_scene(Case(lights=2, width=W, height=H), gbuffer)
    np.testing.assert_allclose(shade(scene, sub), shade(scene, gbuffer)[::4], atol=1e-6)
    np.testing.assert_allclose(shade(scene, sub), reference.shade(scene, sub), atol=1e-4, rtol=1e-4)


@pytest.mark.parametrize("impl", matrix.POW_IMPLS)
def test_pow_kernel_accuracy(impl):
    """Each pow of pow.h against float64 x^n: exact-function variants within float32 rounding
    amplified by n; Schlick's approximation is not x^n, but is exact at x = 0 and 1."""
    kernel = limits.PowKernel(impl, samples=4096, speed_items=4096)
    for ns in (8.0, 256.0):
        values = kernel.values(ns)
        exact = np.power(kernel.x.astype(np.float64), ns)
        assert values[0] == 0.0 and values[1] == pytest.approx(1.0, abs=1e-6)
        if impl != "schlick":
            np.testing.assert_allclose(values, exact, atol=1e-5, rtol=ns * 2e-7)
    assert kernel.run_speed(32.0).seconds > 0


def test_squaring_handles_non_integer_shininess(gbuffer):
    scene = make_scene(Case(pow="squaring", shininess=12.5, width=W, height=H), gbuffer)
    np.testing.assert_allclose(shade(scene, gbuffer), reference.shade(scene, gbuffer), atol=1e-4)


def test_limit_kernels_do_their_work():
    copy = limits.CopyBandwidth(nbytes=1 << 16)
    copy.run_kernel()
    assert copy.check()
    peak = limits.FmaPeak(work_items=64, iterations=8)
    assert peak.flops == 2 * 16 * limits.FMA_CHAINS * 8 * 64
    assert peak.run().seconds > 0


def test_flop_counts_follow_the_model():
    f = flops.flops_per_pixel_light
    assert f("blinn", "local", "point") == 59
    assert f("phong", "local", "point") == 50
    # H with a directional light and an infinite viewer is a constant: no normalize per pixel.
    assert f("blinn", "infinite", "directional") < f("blinn", "local", "directional")
    assert f("blinn", "local", "warn") > f("blinn", "local", "spot") > f("blinn", "local", "point")
    assert flops.pow_flops("squaring", 256.0) == 8 and flops.pow_flops("squaring", 255.0) == 14
    assert flops.pow_flops("squaring", 12.5) == 3


def test_presets_cover_the_axes():
    quick = matrix.shading_cases("quick")
    assert {c.kind for c in quick} == set(LIGHT_KINDS)
    assert {c.pow for c in quick} == set(matrix.POW_IMPLS)
    full = matrix.shading_cases("full")
    assert {(c.width, c.height) for c in full} == set(matrix.RESOLUTIONS)
    assert {c.lights for c in full} >= set(matrix.LIGHT_COUNTS)
    assert {c.shininess for c in full} >= set(matrix.SHININESS)
    assert len({c.id for c in full}) == len(full)


def test_bench_builds_are_compilations_not_cache_hits(tmp_path):
    """Without --warm-cache no kernel binary lands in PoCL's cache: the variables are set before PoCL
    starts (they had been set after, so the report's build times were cache hits, 35 ms for 300)."""
    import os
    cache = tmp_path / "pocl-cache"
    env = {k: v for k, v in os.environ.items() if k not in ("POCL_KERNEL_CACHE", "PYOPENCL_NO_CACHE")}
    env["POCL_CACHE_DIR"] = str(cache)
    cmd = [sys.executable, "-m", "phongcl.cli", "bench", "--preset", "tiny", "--rounds", "1", "--no-progress",
           "-k", "test_shading and phong-local-point1-", "--report", str(tmp_path / "report")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert not list(cache.rglob("*.so")) if cache.exists() else True


def test_bench_command_tiny_run_writes_report(tmp_path):
    """`phongcl bench` end to end on the tiny preset: JSON, summary and plots written, a compare
    against itself reads back. One timed round: the figures themselves are not looked at."""
    json_path = tmp_path / "run.json"
    cmd = [sys.executable, "-m", "phongcl.cli", "bench", "--preset", "tiny", "--rounds", "1", "--warm-cache",
           "--no-progress", "--report", str(tmp_path / "report"), "--json", str(json_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    data = json.loads(json_path.read_text())
    kinds = {b["extra_info"].get("kind") for b in data["benchmarks"]}
    assert {"shading", "rh_pair", "peer", "limit", "pow", "targets", "cull", "gonio", "memory", "e2e", "colour",
            "devices", "output"} <= kinds
    by_kind = {}
    for b in data["benchmarks"]:
        by_kind.setdefault(b["extra_info"].get("kind"), []).append(b["extra_info"])
    memory = by_kind["memory"][0]
    assert memory["peak"] >= memory["rss_before"] > 0 and memory["output"] == memory["width"] * memory["height"] * 16
    e2e = by_kind["e2e"][0]["split_median_s"]
    assert {"read", "kernel", "write", "total"} <= set(e2e) and e2e["total"] >= e2e["kernel"]
    cull = by_kind["cull"][0]
    assert set(cull["variant_kernel_median_s"]) == {"culled", "brute force (per-pack early exits)",
                                                    "every light at every pixel"}
    gonio = by_kind["gonio"][0]
    assert set(gonio["variant_kernel_median_s"]) == {"fast kernel", "readable kernel",
                                                     "fast kernel, the same lights as point lights"}
    output = by_kind["output"][0]
    assert set(output["variant_kernel_median_s"]) == {"new output", "given output"}
    assert output["time_over_new_median"]["new output"] == 1.0
    devices = {(row["index"], row["engine"]) for rec in by_kind["devices"] for row in rec["rows"]}
    default = [row for rec in by_kind["devices"] for row in rec["rows"] if row["default"]]
    assert {engine for _, engine in devices} == {"fast", "simple"} and default
    assert all(row["vs_default_median"] == 1.0 for row in default)     # the default against itself
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert "Is H (Blinn) cheaper than R (Phong)?" in summary
    assert f"- phongcl {phongcl.__version__} (" in summary and "driver " in summary   # not the cwd's commit
    assert "- numba: Numba @njit(parallel=True, fastmath=True), float32" in summary or "numba" not in summary
    assert "- numpy: phongcl.reference (NumPy, float64)" in summary and "(this run's device)" in summary
    for section in ("## Speed targets", "## Devices", "## Many lights: tiled culling", "## Goniometric (IES) lights",
                    "## Output: a new image", "## Peak memory", "## End to end"):
        assert section in summary and "(not measured)" not in summary.split(section, 1)[1].split("\n## ", 1)[0]
    for png in ("time_vs_lights.png", "rh_ratio.png", "roofline.png", "cos_ns.png", "highlight_phong_vs_blinn.png"):
        assert (tmp_path / "report" / png).stat().st_size > 1000
    run = report.load(json_path)
    assert report.compare_rows(run, run) and all(abs(x - 1.0) < 1e-12 for *_, x in report.compare_rows(run, run))


def test_scene_toml_is_the_scene_dict():
    """workload.scene_toml (the scene file the end-to-end case runs) parses back to scene_dict."""
    import tomllib

    from phongcl.benchmark.workload import scene_dict, scene_toml

    case = Case(kind="warn", lights=3, width=W, height=H, ranged=True)
    assert tomllib.loads(scene_toml(case)) == scene_dict(case)
    on_file = tomllib.loads(scene_toml(case, gbuffer={"path": "gb.exr"}))
    assert on_file["gbuffer"] == {"path": "gb.exr"} and on_file["lights"] == scene_dict(case)["lights"]


def test_bench_command_benchmark_disable(tmp_path):
    cmd = [sys.executable, "-m", "phongcl.cli", "bench", "--preset", "tiny", "--benchmark-disable", "--warm-cache",
           "--no-progress", "-k", "point4 or peer or fma", "--report", str(tmp_path / "r")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]


def test_bench_command_missing_compare_file(tmp_path):
    cmd = [sys.executable, "-m", "phongcl.cli", "bench", "--compare", str(tmp_path / "nope.json")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 2
    assert "nope.json" in done.stderr and "--compare" in done.stderr


def test_lobe_fractions_blinn_base_is_positive_on_the_lit_side():
    """N.H > 0 wherever N.L > 0 and N.V > 0 (H lies between L and V); V.R > 0 fails on part of the
    lit side, which is where the kernels skip x^ns for Phong."""
    from phongcl.benchmark.workload import lobe_fractions

    f = lobe_fractions(Case(kind="directional", viewer="infinite", lights=4, width=W, height=H), step=1)
    assert f["lit"] > 0
    assert f["blinn_positive"] > 0.99
    assert f["phong_positive"] < f["blinn_positive"]


def test_targets_table_quiet_rounds_are_those_near_the_best_peak():
    """report.targets_md's quiet-round share: the median of the per-round roof shares over the rounds
    whose FMA peak is within 5% of the best (here rounds 0, 2 and 3: 400, 390 and 381 of 400), not
    over every round and not against the best peak."""
    case = Case(specular="blinn", width=16, height=16, lights=4)
    peaks = [400e9, 200e9, 390e9, 381e9, 379e9]
    shares = [0.50, 0.90, 0.56, 0.52, 0.95]
    rates = [s * p / 56.0 for s, p in zip(shares, peaks)]
    rec = {"kind": "targets", "case": case.as_dict(), "flops_per_pixel_light": 56.0,
           "rounds_data": {"peak_flops": peaks, "kernel_s": [case.pixel_lights / r for r in rates]},
           "per_round": {"rate": rates, "roof_share": shares}}
    table = report.targets_md(report.Run(machine={}, records=[rec], commit={}, datetime=""))
    row = table.splitlines()[2].split(" | ")
    assert row[5] == "52% (3 of 5 rounds)"                   # median of 0.50, 0.56, 0.52
    assert row[3].startswith("56% ")                          # every round's median share
    assert row[4] == f"{100 * sorted(rates)[2] * 56.0 / 400e9:.0f}%"   # median rate over the best peak
    assert row[6] == f"{56 * 59 / 56.0:.0f}%"                  # by the fast kernel's own 59 FLOPs (Blinn)
    # a peer that failed here is named with its reason (it had failed the whole case)
    rec["peers_excluded"] = {"drjit": "LLVM backend is inactive"}
    table = report.targets_md(report.Run(machine={}, records=[rec], commit={}, datetime=""))
    assert table.endswith("drjit left out: LLVM backend is inactive") and row[5] in table


def test_report_milliseconds_keep_small_cases_readable():
    """Two decimals of ms, three significant digits below 0.1 ms (no 0.00 cells for microsecond cases)."""
    from phongcl.benchmark.report import _fmt_ms

    assert [_fmt_ms(s) for s in (0.0123, 1.0e-4, 1.2e-5, 4.6e-6, 0.0)] == ["12.30", "0.10", "0.012", "0.0046", "0.00"]
    assert _fmt_ms(float("nan")) == _fmt_ms(None) == "n/a"


def test_compare_matches_caseless_records_only_within_a_preset(tmp_path):
    """Limits, pow and colour records carry no Case; their work is the preset's, so a tiny run
    against a results run must not pair them (it had printed a 290x speed-up); a file without a
    'benchmarks' list is refused."""
    from phongcl.benchmark import report

    def run(preset, seconds):
        return report.Run(machine={"phongcl": {"preset": preset, "device": "dev", "date": "d"}},
                          records=[{"name": "test_limits[fma]", "kind": "limit", "limit": "fma_flops", "unit": "FLOP/s",
                                    "rate_median": 1 / seconds},
                                   {"name": "test_shading[x]", "kind": "shading", "case": {"width": 8},
                                    "kernel_median_s": seconds}],
                          commit={"id": "abc"})
    rows = report.compare_rows(run("tiny", 0.001), run("results", 0.29))
    assert [r[0] for r in rows] == ["test_shading[x]"]
    assert len(report.compare_rows(run("tiny", 0.001), run("tiny", 0.002))) == 2
    assert "preset `results`, dev, commit abc" in report.compare_md(run("tiny", 1.0), run("results", 1.0), "old.json")
    text = report.compare_md(run("tiny", 1.0), run("results", 1.0), "old.json")
    assert "**Note:** the preset differs: results then, tiny now" in text
    other = run("tiny", 1.0)
    other.info["device"] = "another"
    assert report.compare_warnings(other, run("tiny", 1.0)) == ["the device differs: dev then, another now"]
    foreign = report.Run(machine={}, records=[], commit={}, datetime="")
    assert "not a phongcl bench run" in report.compare_warnings(other, foreign)[0]
    (tmp_path / "other.json").write_text('{"foo": 1}')
    with pytest.raises(ValueError, match="list 'benchmarks'"):
        report.load(tmp_path / "other.json")


def test_compare_sets_each_kind_s_own_figures_side_by_side():
    """--compare compares what each case measures, not its pytest wall time: an R/H pair's two kernels
    (its rounds time both models), each device's kernel, the peak memory above the input and output
    (not the process's time), the limits' rates (higher is better: new/old), the culling speed-up."""
    from phongcl.benchmark import report

    def run(scale, peak, rate):
        return report.Run(machine={"phongcl": {"preset": "p"}}, commit={}, records=[
            {"name": "pair", "kind": "rh_pair", "case": {"w": 1}, "wall_median_s": 9.0,
             "kernel_phong_median_s": 0.010 * scale, "kernel_blinn_median_s": 0.020 * scale},
            {"name": "devices", "kind": "devices", "case": {"w": 1}, "wall_median_s": 9.0,
             "rows": [{"device": "A", "engine": "fast", "kernel_median_s": 0.004 * scale},
                      {"device": "B", "engine": "fast", "kernel_median_s": 0.008}]},
            {"name": "memory", "kind": "memory", "wall_median_s": 9.0, "peak": peak, "rss_before": 100 * 2 ** 20,
             "output": 10 * 2 ** 20, "inputs": 20 * 2 ** 20},
            {"name": "fma", "kind": "limit", "limit": "fma_flops", "unit": "FLOP/s", "rate_median": rate,
             "seconds_median": 1 / rate},
            {"name": "cull", "kind": "cull", "case": {"w": 1}, "variant_kernel_median_s": {"culled": 0.01 * scale},
             "speedup_median": {"culled": 1.0, "every light at every pixel": 6.0 / scale}}])

    rows = {(name, figure): (a, b, change) for name, figure, unit, a, b, change in
            report.compare_rows(run(0.5, 150 * 2 ** 20, 400e9), run(1.0, 130 * 2 ** 20, 200e9))}
    assert rows[("pair", "R kernel")] == (0.010, 0.005, 2.0) and rows[("pair", "H kernel")] == (0.020, 0.010, 2.0)
    assert rows[("devices", "A (fast) kernel")][2] == 2.0 and rows[("devices", "B (fast) kernel")][2] == 1.0
    assert rows[("memory", "peak - before - output")] == (20 * 2 ** 20, 40 * 2 ** 20, 0.5)
    assert rows[("fma", "fma_flops (median rate)")] == (200e9, 400e9, 2.0)
    assert rows[("cull", "culled kernel")][2] == 2.0
    assert rows[("cull", "culled's speed-up over every light at every pixel")] == (6.0, 12.0, 2.0)
    assert not any(figure in ("median", "wall") for _, figure in rows)
    text = report.compare_md(run(0.5, 150 * 2 ** 20, 400e9), run(1.0, 130 * 2 ** 20, 200e9))
    assert "| memory | peak - before - output | MiB | 20.0 | 40.0 | 0.50 |" in text
    assert "| fma | fma_flops (median rate) | GFLOP/s | 200 | 400 | 2.00 |" in text
    assert "| pair | R kernel | ms | 10.00 | 5.00 | 2.00 |" in text


def test_roofline_rows_of_repeated_squaring_are_per_shininess():
    """Repeated squaring's FLOPs depend on the exponent (x^8: 3 products, x^256: 8): each shininess is
    its own roofline row with its own count and best case (one row had taken the first case's count
    and every case's best)."""
    from phongcl.benchmark import flops, report

    def rec(ns, pw, gflops):
        case = Case(specular="phong", kind="point", lights=16, width=16, height=16, shininess=ns, pow=pw)
        return {"kind": "shading", "case": case.as_dict(), "gflops": gflops,
                "flops_per_pixel_light": flops.flops_per_pixel_light("phong", "local", "point", pw, ns)}

    limits = [{"kind": "limit", "limit": "fma_flops", "rate_median": 100e9},
              {"kind": "limit", "limit": "copy_bytes", "rate_median": 10e9}]
    run = report.Run(machine={}, commit={}, records=limits + [rec(8.0, "squaring", 50), rec(256.0, "squaring", 10),
                                                              rec(8.0, "exp2", 30), rec(256.0, "exp2", 20)])
    rows = [line.split(" | ") for line in report.roofline_md(run).splitlines()[2:]]
    assert [(r[3], r[4], r[5], r[7]) for r in rows] == [("exp2", "any", "50", "30.0% |"),
                                                        ("squaring", "8", "50", "50.0% |"),
                                                        ("squaring", "256", "55", "10.0% |")]


def test_pow_table_of_a_run_without_its_cases():
    """A -k run without the pow cases says so, not a table of n/a under a '?' size."""
    from phongcl.benchmark import report

    assert report.pow_md(report.Run(machine={}, commit={}, records=[])) == "(not measured)"


def test_verdicts_need_the_rounds_quartiles_on_one_side():
    """A median past +-5% whose rounds' quartiles cross 1 in most cases is no clear answer (the verdict
    had looked at the medians only)."""
    from phongcl.benchmark.report import verdict
    assert verdict([0.89, 0.99], [(0.87, 0.90), (0.90, 1.05)]).startswith("no: R is cheaper")   # half clear
    assert verdict([0.89, 0.93, 1.01], [(0.80, 1.02), (0.84, 1.08), (0.9, 1.1)]).startswith("no clear difference")
    assert verdict([1.2, 1.3], [(1.1, 1.3), (1.2, 1.4)]).startswith("yes: H is cheaper")
    assert verdict([1.2, 1.3]).startswith("yes")                     # separate cases: no quartiles
    assert verdict([1.01]).startswith("no measurable difference")


def test_an_interrupted_bench_run_leaves_no_results_that_look_whole(tmp_path, monkeypatch):
    """pytest-benchmark writes its JSON at the end of an interrupted session too: it goes to
    benchmark.json.partial, and the report folder keeps no earlier run's summary or plots beside it
    (an interrupted run had left a JSON of 30 of 119 cases as benchmark.json next to the previous
    run's summary, and --compare took it)."""
    from phongcl.benchmark import runner

    report_dir = tmp_path / "report"
    report_dir.mkdir()
    for name in ("benchmark.json", "summary.md", "roofline.png"):
        (report_dir / name).write_text("an earlier run's")

    def interrupted(pytest, args):
        json_file = Path(args[args.index("--benchmark-json") + 1])
        json_file.write_text('{"benchmarks": []}')
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "_run_pytest", interrupted)
    with pytest.raises(KeyboardInterrupt):
        runner.run_bench(preset="tiny", rounds=1, report_dir=str(report_dir), progress=False)
    assert sorted(p.name for p in report_dir.iterdir()) == ["benchmark.json.partial"]
