"""The report of a benchmark run: a Markdown summary and PNG plots, from pytest-benchmark's JSON.

Every figure comes from the run's own records (`extra_info` of each benchmark, see measure.py):
kernel medians, end-to-end medians, limits. Nothing here re-measures, except the two
illustrations that are pictures of the model, not timings (cos^ns curves, the highlight).
"""
from __future__ import annotations

import json
import math
import statistics
from collections import defaultdict
from itertools import product
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import flops as flops_mod
from .matrix import POW_IMPLS, TARGET_ROUNDS_FACTOR
from .workload import LIGHT_KINDS, Case

SAME = 0.05   # R/H within 5% of 1: "no measurable difference" (run-to-run noise on a shared CPU)


@dataclass
class Run:
    machine: dict
    records: list                     # extra_info dicts, with "name" added
    commit: dict = field(default_factory=dict)
    datetime: str = ""

    @property
    def info(self) -> dict:
        return self.machine.get("phongcl", {})

    def of(self, kind: str, **match) -> list:
        return [r for r in self.records if r.get("kind") == kind and all(r.get(k) == v for k, v in match.items())]

    def limit(self, name: str) -> float:
        for r in self.of("limit", limit=name):
            return float(r["rate_median"])
        return float("nan")

    def shading(self) -> dict:
        """case_id -> record, OpenCL shading cases."""
        return {r["case_id"]: r for r in self.of("shading")}


def load(path: str | Path) -> Run:
    """A pytest-benchmark JSON file (--benchmark-json) as a Run; ValueError if it is not one."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or not isinstance(data.get("benchmarks"), list) or \
            not all(isinstance(b, dict) for b in data["benchmarks"]):
        raise ValueError("expected an object with a list 'benchmarks' of objects (pytest-benchmark's --benchmark-json)")
    records = []
    for bench in data.get("benchmarks", []):
        rec = dict(bench.get("extra_info") or {})
        rec["name"] = bench.get("name")
        rec["fullname"] = bench.get("fullname")
        stats = bench.get("stats") or {}
        rec["wall_median_s"] = stats.get("median")
        records.append(rec)
    return Run(machine=data.get("machine_info", {}), records=records, commit=data.get("commit_info", {}),
               datetime=data.get("datetime", ""))


def _case(rec) -> Case:
    return Case.from_dict(rec["case"])


def _fmt_ms(s) -> str:
    """Milliseconds with two decimals, or three significant digits below 0.1 ms (the tiny preset's
    cases take microseconds, which two decimals showed as 0.00)."""
    if s is None or not math.isfinite(s):
        return "n/a"
    ms = s * 1e3
    return f"{ms:.2f}" if abs(ms) >= 0.1 or ms == 0 else f"{ms:.3g}"


def _fmt_rate(x, unit: str, decimals: int) -> str:
    """x per second in units of 1e9 (GFLOP/s, GB/s), or "not measured" (a -k run without the limits)."""
    return "not measured" if x is None or not math.isfinite(x) else f"{x / 1e9:.{decimals}f} {unit}"


def _fmt_g(x, digits=3) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x / 1e9:.{digits}g}"


def _table(header: list, rows: list) -> str:
    if not rows:                     # a run without these cases (-k): say so, not a header with no rows
        return "(not measured)"
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


# --- analysis --------------------------------------------------------------------------------

def rh_pairs(run: Run) -> list[tuple[Case, dict, dict]]:
    """(blinn case, R record, H record) for every case measured with both models."""
    cases = run.shading()
    out = []
    for rec in cases.values():
        case = _case(rec)
        if case.specular != "blinn":
            continue
        other = cases.get(replace(case, specular="phong").id)
        if other is not None:
            out.append((case, other, rec))
    return out


def ratio(r_rec, h_rec) -> float:
    return r_rec["kernel_median_s"] / h_rec["kernel_median_s"]


def verdict(ratios: list[float], spreads: list | None = None) -> str:
    """The answer from the cases' R/H medians: beyond +-SAME of 1 at their median, and, where the
    rounds' quartiles are known (spreads: (q1, q3) per case), with at least half of the cases'
    quartile ranges wholly on that side of 1 (a median past the line with quartiles across 1 in
    most cases is no clear answer)."""
    if not ratios:
        return "not measured"
    mid = statistics.median(ratios)
    known = [(q1, q3) for q1, q3 in (spreads or []) if q1 is not None and q3 is not None]
    if mid > 1 + SAME or mid < 1 - SAME:
        clear = sum(1 for q1, q3 in known if (q1 > 1 if mid > 1 else q3 < 1))
        if known and 2 * clear < len(known):
            return (f"no clear difference (R/H = {mid:.3g}, but the rounds' quartiles reach 1 in "
                    f"{len(known) - clear} of {len(known)} cases)")
    if mid > 1 + SAME:
        return f"yes: H is cheaper, R costs {mid:.3g}x H"
    if mid < 1 - SAME:
        return f"no: R is cheaper, R costs {mid:.3g}x H (H costs {1 / mid:.3g}x R)"
    return f"no measurable difference (R/H = {mid:.3g}, within {SAME:.0%})"


ENGINE_ORDER = ("fast", "simple")


def engine_of(rec) -> str:
    """The kernel a record ran: "fast" (phongcl.fast) or "simple" (the readable shade.cl)."""
    return rec.get("engine_used") or "simple"


def answers(run: Run) -> list[tuple[str, str, str, str, list]]:
    """(engine, kind, viewer, verdict, [(lights, size, R/H, q1, q3)]).

    From the R/H pairs (Phong and Blinn in alternating rounds, the per-round ratio's median and
    quartiles) where the run has them; otherwise from the separate cases of the main sweep (default
    pow, mixed ns, unbounded ranges) over those with at least 4 lights (1-light cases are
    launch-overhead bound), with no quartiles."""
    by = defaultdict(list)
    paired = run.of("rh_pair")
    if paired:
        for rec in paired:
            case = _case(rec)
            by[(engine_of(rec), case.kind, case.viewer)].append(
                (case.lights, f"{case.width}x{case.height}", rec["ratio_median"], rec["ratio_q1"], rec["ratio_q3"]))
    else:
        for case, r, h in rh_pairs(run):
            if case.pow == "exp2" and case.shininess is None and not case.ranged:
                by[(engine_of(h), case.kind, case.viewer)].append(
                    (case.lights, f"{case.width}x{case.height}", ratio(r, h), None, None))
    out = []
    for engine in ENGINE_ORDER:
        for kind in LIGHT_KINDS:
            for viewer in ("local", "infinite"):
                rows = sorted(by.get((engine, kind, viewer), []), key=lambda row: (row[0], row[1]))
                if not rows:
                    continue
                chosen = [row for row in rows if paired or row[0] >= 4] or rows
                out.append((engine, kind, viewer, verdict([row[2] for row in chosen],
                                                          [(row[3], row[4]) for row in chosen]), rows))
    return out


def _ratio_text(row) -> str:
    n, size, x, q1, q3 = row
    spread = f" [{q1:.2f}-{q3:.2f}]" if q1 is not None else ""
    return f"{n} @ {size}: {x:.2f}{spread}"


def pairs_md(run: Run) -> str:
    rows = []
    for rec in sorted(run.of("rh_pair"), key=lambda r: (engine_of(r), r["case"]["width"] * r["case"]["height"],
                                                         r["case"]["lights"], LIGHT_KINDS.index(r["case"]["kind"]),
                                                         r["case"]["viewer"])):
        c = _case(rec)
        fr = flops_mod.flops_per_pixel_light("phong", c.viewer, c.kind, c.pow, c.shininess)
        fh = flops_mod.flops_per_pixel_light("blinn", c.viewer, c.kind, c.pow, c.shininess)
        rows.append((engine_of(rec), c.kind, c.viewer, c.lights, f"{c.width}x{c.height}",
                     _fmt_ms(rec["kernel_phong_median_s"]),
                     _fmt_ms(rec["kernel_blinn_median_s"]), f"{rec['ratio_median']:.2f}",
                     f"{rec['ratio_q1']:.2f}-{rec['ratio_q3']:.2f}", rec["rounds"], f"{fr}/{fh} = {fr / fh:.2f}"))
    return _table(["kernel", "lights", "viewer", "n", "size", "R kernel ms", "H kernel ms", "R/H per round, median",
                   "quartiles", "rounds", "FLOPs R/H"], rows) if rows else "(no R/H pairs in this run)"


# --- Markdown --------------------------------------------------------------------------------

def _loads(values) -> str:
    return "n/a" if not values else " ".join(f"{v:.2f}" for v in values)


def environment_md(run: Run) -> str:
    info = run.info
    v = info.get("versions", {})
    lines = [
        f"- date: {info.get('date', run.datetime)} to {info.get('finished', '?')}; preset `{info.get('preset')}`, "
        f"{info.get('rounds')} timed rounds per case after one warm-up (medians); the speed targets, colour "
        f"and OpenCV cases {TARGET_ROUNDS_FACTOR}x as many"
        + (f"; only the cases of `-k {info['keyword']}` (the other sections say 'not measured')"
           if info.get("keyword") else ""),
        f"- CPU: {info.get('cpu')}, {info.get('cores')} cores; load average at start {_loads(info.get('load_average'))}, "
        f"at the end {_loads(info.get('load_average_end'))} (the run itself keeps the cores busy)",
        f"- OpenCL device: {info.get('device')} ({info.get('device_version')}); platform {info.get('platform_version')}; "
        f"driver {info.get('driver_version', '?')}",
        f"- pocl-binary-distribution {v.get('pocl-binary-distribution')}, pyopencl {v.get('pyopencl')}, "
        f"numpy {v.get('numpy')}, numba {v.get('numba')}, drjit {v.get('drjit')}, opencv {v.get('opencv')}, "
        f"python {v.get('python')}, pytest-benchmark {v.get('pytest-benchmark')}" +
        (f", intel-opencl-rt {v['intel-opencl-rt']}" if v.get("intel-opencl-rt") else ""),
        f"- environment: {info.get('env') or {}}",
    ]
    others = {(row["index"], row["device"], row["driver"]) for rec in run.of("devices") for row in rec["rows"]
              if not row["default"]}
    if others:
        lines.insert(3, "- other OpenCL devices (the devices case only): " +
                     "; ".join(f"{i}: {label}, driver {driver}" for i, label, driver in sorted(others)))
    package = info.get("package")
    if package:
        where = (f"checkout {package['commit'][:12]}{' with uncommitted changes' if package.get('dirty') else ''}"
                 if package.get("commit") else "installed, not a git checkout")
        lines.append(f"- phongcl {package.get('version')} ({where})")
    elif run.commit:                  # a run from before the package's own commit was recorded
        lines.append(f"- commit (of the directory the run started in): {run.commit.get('id', '')[:12]} "
                     f"(dirty: {run.commit.get('dirty')})")
    return "\n".join(lines)


def build_md(run: Run) -> str:
    seen = {}
    for rec in run.of("shading"):
        for opts in rec.get("build_options") or []:
            seen.setdefault(opts, rec.get("build_s"))
    if not seen:
        return "(no builds recorded)"
    rows = [(f"`{o or '(none)'}`", _fmt_ms(s)) for o, s in sorted(seen.items())]
    return _table(["program: build options", "build ms (first in process)"], rows)


def limits_md(run: Run) -> str:
    fma = run.of("limit", limit="fma_flops")
    copy = run.of("limit", limit="copy_bytes")
    rows = []
    if fma:
        f = fma[0]
        rows.append(("FP32 FMA, float16 chains of x*a+b", f"{f['rate_median'] / 1e9:.1f} GFLOP/s",
                     f"{f['rate_max'] / 1e9:.1f} GFLOP/s"))
    if copy:
        c = copy[0]
        rows.append(("copy, float4 kernel (read + write)", f"{c['rate_median'] / 1e9:.2f} GB/s",
                     f"{c['rate_max'] / 1e9:.2f} GB/s"))
        e = c.get("enqueue_copy") or {}
        if e:
            rows.append(("copy, clEnqueueCopyBuffer", f"{e['rate_median'] / 1e9:.2f} GB/s", f"{e['rate_max'] / 1e9:.2f} GB/s"))
    for c in run.of("limit", limit="copy_bytes_colour"):
        rows.append((f"copy, float4 kernel, {c['nbytes'] / 2 ** 20:.1f} MiB (a colour case's bytes)",
                     f"{c['rate_median'] / 1e9:.2f} GB/s", f"{c['rate_max'] / 1e9:.2f} GB/s"))
    return _table(["limit", "median", "best"], rows) if rows else "(limits not measured)"


def rh_md(run: Run) -> str:
    rows = []
    peak = run.limit("fma_flops")
    for case, r, h in sorted(rh_pairs(run), key=lambda t: (engine_of(t[2]), t[0].pow, t[0].shininess or 0,
                                                            t[0].width * t[0].height, LIGHT_KINDS.index(t[0].kind),
                                                            t[0].viewer, t[0].lights)):
        if case.pow != "exp2" or case.shininess is not None:
            continue
        pct = lambda rec: f"{100 * rec['gflops'] * 1e9 / peak:.1f}" if math.isfinite(peak) else "n/a"  # noqa: E731
        rows.append((engine_of(h), case.kind + (" (ranged)" if case.ranged else ""), case.viewer, case.lights,
                     f"{case.width}x{case.height}", _fmt_ms(r["kernel_median_s"]), _fmt_ms(h["kernel_median_s"]),
                     f"{ratio(r, h):.2f}", _fmt_ms(r["e2e_median_s"]), _fmt_ms(h["e2e_median_s"]),
                     _fmt_g(h["pixel_lights_per_s"]), pct(r), pct(h)))
    return _table(["kernel", "lights", "viewer", "n", "size", "R kernel ms", "H kernel ms", "R/H", "R e2e ms", "H e2e ms",
                   "H G pl/s", "R % peak", "H % peak"], rows)


def pow_md(run: Run) -> str:
    micro = {r["impl"]: r for r in run.of("pow")}
    shading = defaultdict(dict)
    for rec in run.of("shading"):
        case = _case(rec)
        if case.shininess == 32.0 and case.kind == "point" and case.lights == 16 and engine_of(rec) == "simple":
            shading[case.pow][case.specular] = rec
    if not micro and not shading:                 # a -k run without these cases
        return "(not measured)"
    rows = []
    for impl in POW_IMPLS:
        m = micro.get(impl, {})
        s = shading.get(impl, {})
        errs = m.get("max_abs_error", {})
        err_txt = ", ".join(f"{errs[k]:.1e}" for k in sorted(errs, key=float)) if errs else "n/a"
        img = [s[x].get("max_error_relative") for x in ("phong", "blinn") if x in s and "max_error_relative" in s[x]]
        rows.append((impl, f"{m['ns_per_pow']:.2f}" if m else "n/a", err_txt,
                     _fmt_ms(s["phong"]["kernel_median_s"]) if "phong" in s else "n/a",
                     _fmt_ms(s["blinn"]["kernel_median_s"]) if "blinn" in s else "n/a",
                     f"{max(img):.1e}" if img else "n/a"))
    size = next((f"{_case(r).width}x{_case(r).height}, " for d in shading.values() for r in d.values()), "")
    return ("Speed alone: kernels/bench_pow.cl, x^32 of 16 bases per work-item; in the shading kernel: the "
            "readable kernel (engine simple), the one that has every implementation.\n\n" +
            _table(["pow", "ns per x^n (alone)", "max abs error of x^n, ns = 8, 32, 128, 256",
                    f"R kernel ms ({size}16 point, ns 32)", "H kernel ms", "image max error / image max"], rows))


def shininess_md(run: Run) -> str:
    cells = defaultdict(dict)
    for rec in run.of("shading"):
        case = _case(rec)
        if case.shininess is not None and case.pow in ("exp2", "squaring") and case.kind == "point":
            cells[(engine_of(rec), case.pow, case.shininess, f"{case.width}x{case.height}")][case.specular] = \
                rec["kernel_median_s"]
    rows = [(engine, impl, f"{ns:g}", size, _fmt_ms(d.get("phong")), _fmt_ms(d.get("blinn")),
             f"{d['phong'] / d['blinn']:.2f}" if "phong" in d and "blinn" in d else "n/a")
            for (engine, impl, ns, size), d in sorted(cells.items())]
    return _table(["kernel", "pow", "ns", "size", "R kernel ms", "H kernel ms", "R/H"], rows)


def resolution_md(run: Run) -> str:
    cells = defaultdict(dict)
    for rec in run.of("shading"):
        case = _case(rec)
        if case.kind == "point" and case.lights == 16 and case.viewer == "local" and case.pow == "exp2" \
                and case.shininess is None and not case.ranged and case.engine == "auto":
            cells[(case.width, case.height)][case.specular] = rec
    rows = [(f"{w}x{h}", _fmt_g(d["phong"]["pixel_lights_per_s"]) if "phong" in d else "n/a",
             _fmt_g(d["blinn"]["pixel_lights_per_s"]) if "blinn" in d else "n/a")
            for (w, h), d in sorted(cells.items(), key=lambda kv: kv[0][0] * kv[0][1])]
    return _table(["size", "R G pixel-lights/s", "H G pixel-lights/s"], rows)


def ranged_md(run: Run) -> str:
    cases = run.shading()
    rows = []
    for rec in cases.values():
        case = _case(rec)
        if case.ranged:
            full = cases.get(replace(case, ranged=False).id)
            rows.append((case.specular, case.lights, f"{case.width}x{case.height}", _fmt_ms(rec["kernel_median_s"]),
                         _fmt_ms(full["kernel_median_s"]) if full else "n/a",
                         f"{full['kernel_median_s'] / rec['kernel_median_s']:.2f}" if full else "n/a"))
    return _table(["model", "point lights", "size", "range 5 kernel ms", "unbounded kernel ms", "speed-up"],
                  sorted(rows))


def peers_md(run: Run) -> str:
    cases = run.shading()
    rows = []
    numpy_tp = {}
    for rec in run.of("peer", impl="numpy"):
        numpy_tp[_case(rec).specular] = rec["pixel_lights_per_s"]
    for rec in sorted(run.of("peer"), key=lambda r: (r["impl"], r["case"]["specular"])):
        case = _case(rec)
        base = numpy_tp.get(case.specular)
        rows.append((rec["impl"], case.specular, f"{case.width}x{case.height}", _fmt_ms(rec["time_median_s"]),
                     _fmt_g(rec["pixel_lights_per_s"]), f"{rec['pixel_lights_per_s'] / base:.1f}x" if base else "n/a",
                     f"{rec['max_error_relative']:.1e}", _fmt_ms(rec.get("first_call_s"))))
        if "kernel_median_s" in rec:       # the peer's own kernel (Dr.Jit's kernel history), same rounds
            rate = rec["kernel_pixel_lights_per_s"]
            rows.append((f"{rec['impl']} (its kernel)", case.specular, f"{case.width}x{case.height}",
                         _fmt_ms(rec["kernel_median_s"]), _fmt_g(rate), f"{rate / base:.1f}x" if base else "n/a", "-", "-"))
        ocl = cases.get(case.id)
        if ocl is not None and not any(r[0] == "phongcl (kernel)" and r[1] == case.specular for r in rows):
            rows.append(("phongcl (kernel)", case.specular, f"{case.width}x{case.height}", _fmt_ms(ocl["kernel_median_s"]),
                         _fmt_g(ocl["pixel_lights_per_s"]),
                         f"{ocl['pixel_lights_per_s'] / base:.1f}x" if base else "n/a",
                         f"{ocl['max_error_relative']:.1e}" if "max_error_relative" in ocl else "-",
                         _fmt_ms(ocl.get("first_call_s"))))
            e2e = ocl["e2e_median_s"]
            rows.append(("phongcl (end to end)", case.specular, f"{case.width}x{case.height}", _fmt_ms(e2e),
                         _fmt_g(case.pixel_lights / e2e), f"{case.pixel_lights / e2e / base:.1f}x" if base else "n/a",
                         "-", "-"))
    table = _table(["implementation", "model", "size", "median ms", "G pixel-lights/s", "vs NumPy",
                    "max error / image max", "first call ms"], rows)
    from .peers import PEERS                     # what each peer is (settings, precision), under its rows
    seen = sorted({rec["impl"] for rec in run.of("peer")} & set(PEERS))
    return table + ("\n" if seen else "") + "".join(f"\n- {name}: {PEERS[name].description}" for name in seen) + (
        "\n- first call: Numba's JIT is compiled before timing (and cached on disk: cache=True), phongcl's "
        "first call includes its build" if seen else "")


QUIET_PEAK = 0.95   # a round is quiet when its FMA peak is within 5% of the run's best (targets_md)


def targets_md(run: Run) -> str:
    """The speed targets' figures for the headline case, from the interleaved test (kernel, FMA
    peak, Dr.Jit and Numba in the same rounds): medians of per-round figures, quartiles in brackets.
    A round whose FMA peak caught a busy moment overstates its share of the roof, so the median rate
    is also given against the best round's peak (the machine's quiet capability; biased low, since
    the median kernel round is compared with the best peak round), and the share in the quiet rounds
    alone: those whose peak is within QUIET_PEAK of the best, where neither figure caught a busy spell.
    '10x Dr.Jit's kernel' is the share of the roof that 10 times that peer's kernel rate would need."""
    rows = []
    for rec in sorted(run.of("targets"), key=lambda r: r["case"]["specular"]):
        case = _case(rec)
        pr = rec["per_round"]

        def cell(key, fmt):
            if key not in pr:
                return "-"
            q = np.percentile(pr[key], [25, 75])
            return f"{fmt(statistics.median(pr[key]))} [{fmt(q[0])}-{fmt(q[1])}]"
        x = lambda v: f"{v:.1f}x"  # noqa: E731
        peaks = rec["rounds_data"]["peak_flops"]
        best_roof = max(peaks) / rec["flops_per_pixel_light"]
        of_best = f"{100 * statistics.median(pr['rate']) / best_roof:.0f}%"
        quiet = [share for share, peak in zip(pr["roof_share"], peaks) if peak >= QUIET_PEAK * max(peaks)]
        in_quiet = f"{100 * statistics.median(quiet):.0f}% ({len(quiet)} of {len(peaks)} rounds)"
        own = flops_mod.FAST_POINT_FLOPS.get(case.specular) if case.kind == "point" and case.pow == "exp2" else None
        by_own = "-" if own is None else f"{100 * statistics.median(pr['roof_share']) * own / rec['flops_per_pixel_light']:.0f}%"
        need = ("-" if "vs_drjit_kernel" not in pr else
                f"{100 * statistics.median(10 * r / v for r, v in zip(pr['roof_share'], pr['vs_drjit_kernel'])):.0f}%")
        rows.append((case.specular, f"{case.lights} {case.kind} @ {case.width}x{case.height}",
                     cell("rate", lambda v: f"{v / 1e9:.2f}"), cell("roof_share", lambda v: f"{100 * v:.0f}%"), of_best,
                     in_quiet, by_own, cell("vs_drjit_call", x), cell("vs_drjit_kernel", x), cell("vs_numba_call", x),
                     need))
    excluded = sorted({(name, why) for rec in run.of("targets") for name, why in (rec.get("peers_excluded") or {}).items()})
    table = _table(["model", "case", "fast kernel G pixel-lights/s", "% of the round's compute roof",
                    "% of the best round's roof (quietest peak)",
                    f"% of the round's roof in quiet rounds (peak >= {100 * QUIET_PEAK:.0f}% of the best)",
                    "% of the round's roof by the fast kernel's own FLOPs (flops.FAST_POINT_FLOPS)", "vs Dr.Jit's call", "vs Dr.Jit's own kernel", "vs Numba", "10x Dr.Jit's kernel needs, % of roof"],
                   rows)
    return table + "".join(f"\n\n{name} left out: {why}" for name, why in excluded)


def devices_md(run: Run) -> str:
    """The headline case on every device the run saw, both engines, alternating rounds: medians of
    per-round figures; "vs default" is the default device's kernel time over this one's, same engine."""
    rows = []
    for rec in sorted(run.of("devices"), key=lambda r: r["case"]["specular"]):
        case = _case(rec)
        for row in rec["rows"]:
            vs = row["vs_default_median"]
            rows.append((case.specular, f"{case.lights} {case.kind} @ {case.width}x{case.height}",
                         f"{row['index']}: {row['device']}" + (" (this run's device)" if row["default"] else ""),
                         row["driver"], row["engine"], _fmt_ms(row["kernel_median_s"]),
                         f"{row['rate_median'] / 1e9:.2f}", f"{row['peak_flops_median'] / 1e9:.0f}",
                         f"{100 * row['roof_share_median']:.0f}%", "-" if vs is None else f"{vs:.2f}x"))
    return _table(["model", "case", "device", "driver", "engine", "kernel ms", "G pixel-lights/s",
                   "device's FMA peak GFLOP/s (same rounds)", "% of its roof", "speed vs default device"],
                  rows)


def cull_md(run: Run) -> str:
    """Culling: the fast kernel with tile lists against itself without them, same rounds."""
    rows = []
    for rec in sorted(run.of("cull"), key=lambda r: r["case"]["specular"]):
        case = _case(rec)
        cull = statistics.median(rec["cull_kernel_s"]) if rec.get("cull_kernel_s") else float("nan")
        for name, med in rec["variant_kernel_median_s"].items():
            rows.append((case.specular, f"{case.lights} @ {case.width}x{case.height}", name, _fmt_ms(med),
                         _fmt_ms(cull) if name == "culled" else "",
                         "1" if name == "culled" else f"{rec['speedup_median'][name]:.1f}x"))
    return _table(["model", "ranged point lights", "variant", "kernel ms (median)",
                   "of which culling (pack_bounds, cull_tiles) ms", "culled is faster by (median of per-round ratios)"],
                  rows)


def _variants_md(recs, ratio_key: str, label, header: list, rate_decimals: int) -> str:
    """One row per variant of each record of an alternating-rounds case (variant_kernel_median_s,
    and the median per-round time ratio under ratio_key); label(case) names the case's column."""
    rows = []
    for rec in recs:
        case = _case(rec)
        for name, med in rec["variant_kernel_median_s"].items():
            rows.append((case.specular, label(case), name, _fmt_ms(med),
                         f"{case.pixel_lights / med / 1e9:.{rate_decimals}f}", f"{rec[ratio_key][name]:.2f}"))
    return _table(header, rows)


def gonio_md(run: Run) -> str:
    """Goniometric lights: both kernels and the same lights as point lights, same rounds."""
    return _variants_md(sorted(run.of("gonio"), key=lambda r: r["case"]["specular"]), "time_over_fast_median",
                        lambda c: f"{c.lights} @ {c.width}x{c.height}",
                        ["model", "goniometric lights", "variant", "kernel ms (median)", "G pixel-lights/s",
                         "time / the fast kernel's (median of per-round ratios)"], 3)


def output_md(run: Run) -> str:
    """A new image per call against the same array given again (out=), same rounds."""
    recs = sorted(run.of("output"), key=lambda r: (r["case"]["width"] * r["case"]["height"], r["case"]["specular"]))
    return _variants_md(recs, "time_over_new_median", lambda c: f"{c.width}x{c.height}",
                        ["model", "size (16 point lights)", "image written into", "kernel ms (median)",
                         "G pixel-lights/s", "time / a new output's (median of per-round ratios)"], 2)


def memory_md(run: Run) -> str:
    rows = []
    mib = lambda b: f"{b / 2 ** 20:.0f}"  # noqa: E731
    for rec in sorted(run.of("memory"), key=lambda r: r["width"] * r["height"]):
        rows.append((f"{rec['width']}x{rec['height']}", rec["lights"], mib(rec["inputs"]), mib(rec["output"]),
                     mib(rec["rss_before"]), mib(rec["peak"]), mib(rec["peak"] - rec["rss_before"] - rec["output"]),
                     f"{rec['kernel_s']:.2f}"))
    return _table(["image", "ranged point lights", "G-buffer arrays MiB", "output MiB", "RSS before shading MiB",
                   "peak RSS while shading MiB", "peak - before - output MiB", "kernel s"], rows)


def e2e_md(run: Run) -> str:
    recs = run.of("e2e")
    if not recs:
        return "(not measured)"
    names = []
    for rec in recs:
        names += [k for k in rec["split_median_s"] if k not in names]
    rows = []
    for rec in recs:
        case = _case(rec)
        total = rec["split_median_s"].get("command wall", rec["split_median_s"].get("total", float("nan")))
        rows.append((rec["engine"], f"{case.lights} @ {case.width}x{case.height}") +
                    tuple(f"{1e3 * rec['split_median_s'][k]:.1f}" if k in rec["split_median_s"] else "-" for k in names) +
                    (f"{100 * rec['split_median_s'].get('kernel', float('nan')) / total:.0f}%",))
    return _table(["engine", "ranged point lights"] + [f"{k} ms" for k in names] +
                  ["kernel share of the command's wall time"], rows)


def colour_md(run: Run) -> str:
    """Colour cases: kernel (event) time for phongcl, wall time of the call for OpenCV and NumPy; for
    phongcl also the call's wall time (enqueue to done, the like-for-like figure against OpenCV's),
    its share of a copy of the same bytes measured in the same rounds (median of per-round shares),
    and its share of the run's copy-bandwidth limit (the 128 MiB copy of test_limits)."""
    copy = run.limit("copy_bytes")
    recs = run.of("colour")
    opencv = {r["pair"]: r["time_median_s"] for r in recs if r["impl"] == "opencv"}
    rows = []
    for rec in recs:
        cv = opencv.get(rec["pair"])
        call = rec.get("call_median_s", rec["time_median_s"])
        rows.append((rec["impl"], rec["pair"], f"{rec['pixels']}", _fmt_ms(rec["time_median_s"]),
                     _fmt_ms(rec["call_median_s"]) if "call_median_s" in rec else "-",
                     f"{rec['bytes_per_s'] / 1e9:.2f}",
                     f"{100 * rec['copy_share_median']:.0f}%" if "copy_share_median" in rec else "-",
                     f"{100 * rec['bytes_per_s'] / copy:.0f}%" if math.isfinite(copy) else "n/a",
                     f"{cv / rec['time_median_s']:.2f}x / {cv / call:.2f}x" if cv else "-",
                     f"{rec['max_error']:.1e}"))
    return _table(["implementation", "conversion", "pixels", "median ms", "call ms (enqueue to done)",
                   "GB/s (read + write)", "% of a copy of the same bytes (same rounds)",
                   "% of the run's copy bandwidth (128 MiB)",
                   "speed vs OpenCV (kernel / call)",
                   "max error vs reference"], rows) if rows else \
        "(not measured: phongcl.colour missing, or skipped)"


def colour_opencv_md(run: Run) -> str:
    """phongcl's fast colour kernel against OpenCV's cvtColor in alternating rounds (one test)."""
    rows = []
    for rec in run.of("colour_vs_opencv"):
        med = rec["impl_time_median_s"]
        for k, ratio in rec["speed_ratio_median"].items():
            q = np.percentile(rec["speed_ratio_rounds"][k], [25, 75])
            rows.append((rec["pair"], k, _fmt_ms(med[k]), _fmt_ms(med["opencv"]),
                         f"{ratio:.2f}x [{q[0]:.2f}-{q[1]:.2f}]"))
    return _table(["conversion", "phongcl (time, memory)", "phongcl ms", "OpenCV cvtColor ms",
                   "phongcl speed / OpenCV's (median of per-round ratios) [quartiles]"], rows) \
        if rows else "(not measured: OpenCV missing, or skipped)"


ROOFLINE_NOTE = ("A rate counts every pixel-light of the image, W x H x lights per kernel second (the "
                 "issue's definition), background pixels and lights that reach no pixel included, which the "
                 "kernels skip: so % of roof compares rates, not how busy the FMA units are, and can pass 100% "
                 "where few pixel-lights are lit (Warn, spot). On the headline G-buffer 34% of the pixels are "
                 "background and 58% of the counted point-light pixel-lights are lit. The FLOPs are the model's "
                 "(the readable kernel's equations); the fast kernel's own arithmetic per point light, counted "
                 "by the same rules, is the same for Blinn (59) and less for Phong (47 against 50: R_V is formed "
                 "once per pixel), so by that count Phong's share is 47/50 of the model-count one "
                 "(flops.FAST_POINT_FLOPS). rsqrt and reciprocals count 1 each, as the library calls would; "
                 "the fast kernel's estimate-and-Newton versions execute more.")


def _roofline_key(case: Case) -> tuple:
    """A roofline row: the variant, and for repeated squaring the shininess too (its FLOPs are one
    product per squaring and set bit: x^8 and x^256 are different counts)."""
    if case.pow == "squaring":
        ns = "mixed" if case.shininess is None else f"{case.shininess:g}"
    else:
        ns = "any"
    return case.specular, case.viewer, case.kind, case.pow, ns


def _ns_order(ns: str) -> float:
    try:
        return float(ns)
    except ValueError:
        return math.inf


def roofline_md(run: Run) -> str:
    peak, bw = run.limit("fma_flops"), run.limit("copy_bytes")
    if not (math.isfinite(peak) and math.isfinite(bw)):
        return "(limits not measured)"
    variants = {}
    best = defaultdict(float)
    for rec in run.of("shading"):
        case = _case(rec)
        key = _roofline_key(case)
        variants.setdefault(key, rec["flops_per_pixel_light"])
        if not case.ranged:      # culled lights are not computed: the count of pixel-lights overstates work
            best[key] = max(best[key], rec["gflops"] * 1e9)
    rows = [key + (fpl, f"{peak / fpl / 1e9:.2f}", f"{100 * best[key] / peak:.1f}%" if key in best else "n/a")
            for key, fpl in sorted(variants.items(), key=lambda kv: kv[0][:4] + (_ns_order(kv[0][4]),))]
    return _table(["model", "viewer", "lights", "pow", "ns", "FLOPs per pixel-light", "compute roof G pixel-lights/s",
                   "best case of the run, % of roof"], rows)


def summary_md(run: Run, plots: list[str], compare: "Run | None" = None, compare_path=None) -> str:
    parts = ["# phongcl bench report", "", environment_md(run), "",
             "## Is H (Blinn) cheaper than R (Phong)?", "",
             "R/H = Phong's kernel time over Blinn's (> 1: H is cheaper). From the R/H pairs (both models "
             "in alternating rounds of one test, so background load hits both alike: median of the per-round "
             "ratios, quartiles in brackets) where the run has them, else from separate cases with >= 4 lights. "
             f"The verdict is the median over the listed cases; within {SAME:.0%} of 1 counts as no difference.", ""]
    parts.append(_table(["kernel", "light kind", "viewer", "answer", "R/H by (lights @ size) [quartiles]"],
                        [(e, k, v, a, ", ".join(_ratio_text(row) for row in rows))
                         for e, k, v, a, rows in answers(run)]))
    parts += ["", "### R/H pairs (Phong and Blinn in alternating rounds of one test)", "", pairs_md(run), "",
              "## Kernel and end-to-end times (separate cases)", "", rh_md(run), "",
              "## Device limits (measured in this run)", "", limits_md(run), "",
              "## Compute roofline per variant (hand-counted FLOPs, see phongcl/benchmark/flops.py)", "",
              ROOFLINE_NOTE, "", roofline_md(run), "", "## pow implementations", "", pow_md(run), "",
              "## Shininess", "", shininess_md(run), "", "## Resolution (16 point lights, local viewer)", "",
              resolution_md(run), "", "## Finite light ranges", "", ranged_md(run), "",
              "## Peers (same G-buffer and lights; checked against the reference before timing)", "",
              peers_md(run), "", "## Speed targets (headline case; kernel, FMA peak and peers in the same rounds)", "", targets_md(run), "",
              "## Devices (headline case on every OpenCL device of the run, alternating rounds)", "", devices_md(run), "",
              "## Many lights: tiled culling (fast kernel)", "", cull_md(run), "",
              "## Goniometric (IES) lights (alternating rounds)", "", gonio_md(run), "",
              "## Output: a new image per call, or the same array given again (`out=`, alternating rounds)", "",
              output_md(run), "",
              "## Peak memory (one process per size)", "", memory_md(run), "",
              "## End to end: `phongcl shade` to EXR, warm program cache (the command's --verbose split)", "",
              e2e_md(run), "",
              "## Colour conversion", "", colour_md(run), "",
              "### Against OpenCV, alternating rounds (kernel = event time; call = enqueue to done, like "
              "OpenCV's wall time; call colour.convert(out=) = the library call on NumPy arrays, as "
              "cvtColor(image, code, dst=))", "", colour_opencv_md(run), "", "## Builds", "", build_md(run)]
    if compare is not None:
        parts += ["", "## Change against the compared run", "", compare_md(run, compare, compare_path)]
    if plots:
        parts += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    return "\n".join(parts) + "\n"


# --- compare ---------------------------------------------------------------------------------

def _median(values):
    values = [v for v in values or () if _num(v)]
    return statistics.median(values) if values else None


def compared_figures(rec) -> list[tuple[str, float | None, str, bool]]:
    """What --compare sets beside the other run's for a record: (figure, value, unit, higher is
    better) for each figure that stands for its kind. Each a case measures itself, never a wall time
    that mixes several things: a pair's rounds time both models, the devices case every device, the
    peak-memory case a whole process, and those are not what a reader compares."""
    kind = rec.get("kind")
    ms, mib = "ms", "MiB"          # the values themselves in seconds and bytes
    ratios = lambda prefix, d: [(f"{prefix} {k}", v, "x", True) for k, v in (d or {}).items() if k != "rate"]  # noqa: E731
    if kind == "shading":
        return [("kernel", rec.get("kernel_median_s"), ms, False)]
    if kind == "targets":           # the targets' own figures: the share of the roof and the peers' ratios
        return [("kernel", rec.get("kernel_median_s"), ms, False)] + ratios("median", rec.get("median"))
    if kind == "rh_pair":
        return [("R kernel", rec.get("kernel_phong_median_s"), ms, False),
                ("H kernel", rec.get("kernel_blinn_median_s"), ms, False)]
    if kind in ("cull", "gonio", "output"):
        return [(variant if "kernel" in variant else f"{variant} kernel", t, ms, False)
                for variant, t in (rec.get("variant_kernel_median_s") or {}).items()] + \
            ratios("culled's speed-up over", {k: v for k, v in (rec.get("speedup_median") or {}).items()
                                               if k != "culled"})
    if kind == "devices":
        return [(f"{row.get('device')} ({row.get('engine')}) kernel", row.get("kernel_median_s"), ms, False)
                for row in rec.get("rows") or ()]
    if kind == "memory":
        try:
            above = rec["peak"] - rec["rss_before"] - rec["output"]
        except (KeyError, TypeError):
            above = None
        return [("peak - before - output", above, mib, False)]
    if kind == "e2e":
        split = rec.get("split_median_s") or {}
        return [("command wall", split.get("command wall", split.get("total")), ms, False),
                ("kernel", split.get("kernel"), ms, False)]
    if kind == "colour":
        return [("kernel" if "call_median_s" in rec else "call", rec.get("time_median_s"), ms, False)] + \
            ([("call", rec["call_median_s"], ms, False)] if "call_median_s" in rec else [])
    if kind == "colour_vs_opencv":
        return [(f"{impl}", _median(times), ms, False) for impl, times in (rec.get("impl_time_s") or {}).items()] + \
            ratios("speed over OpenCV,", rec.get("speed_ratio_median"))
    if kind == "limit":
        return [(f"{rec.get('limit', 'limit')} (median rate)", rec.get("rate_median"), rec.get("unit") or "/s", True)]
    if kind == "pow":
        return [("ns per x^n", rec.get("ns_per_pow"), "ns", False)]
    if kind == "peer":
        return [("call", rec.get("time_median_s"), ms, False)]
    return [("median", rec.get("time_median_s", rec.get("wall_median_s")), ms, False)]


def _same_case_key(rec, preset) -> tuple:
    """What must agree for two runs' records to be the same case: the test name and its Case
    (sizes, lights, model...: presets reuse test names for other sizes); a record without a Case
    (limits, pow, colour), whose amount of work the preset sets, also the preset (a tiny run against
    a results run had read as 290x faster)."""
    case = rec.get("case")
    return rec["name"], json.dumps(case, sort_keys=True, default=str) if case is not None else f"preset {preset}"


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


def compare_rows(new: Run, old: Run) -> list[tuple[str, str, str, float, float, float]]:
    """(case, figure, unit, old value, new value, change) for every figure both runs have of a case
    (compared_figures); change > 1 is better now: old/new for times and memory, new/old for rates."""
    old_by = {_same_case_key(r, old.info.get("preset")): r for r in old.records}
    rows = []
    for rec in new.records:
        prev = old_by.get(_same_case_key(rec, new.info.get("preset")))
        if prev is None:
            continue
        before = {figure: (value, unit, higher) for figure, value, unit, higher in compared_figures(prev)}
        for figure, b, unit, higher in compared_figures(rec):
            a = before.get(figure, (None,))[0]
            if _num(a) and _num(b):
                rows.append((rec["name"], figure, unit, a, b, b / a if higher else a / b))
    return rows


def _fmt_value(x: float, unit: str) -> str:
    """A compared figure in its unit: seconds as ms, bytes as MiB, a rate per second in G."""
    if unit == "ms":
        return _fmt_ms(x)
    if unit == "MiB":
        return f"{x / 2 ** 20:.1f}"
    if unit.endswith("/s"):
        return _fmt_g(x)                      # in units of 1e9
    return f"{x:.3g}"


def _unit_label(unit: str) -> str:
    return f"G{unit}" if unit.endswith("/s") else unit


def compare_warnings(new: Run, old: Run) -> list[str]:
    """What differs between two runs that makes their times not like for like: the device, its
    driver, the preset, the measured FMA peak and copy bandwidth (a busier or quieter machine)."""
    out = []
    if not old.info:
        out.append("the compared file is not a phongcl bench run (no phongcl machine_info): its cases "
                   "may mean something else")
    for key, what in (("device", "device"), ("driver_version", "driver"), ("preset", "preset")):
        a, b = old.info.get(key), new.info.get(key)
        if a is not None and b is not None and a != b:
            out.append(f"the {what} differs: {a} then, {b} now")
    for key, what, unit, scale in (("fma_flops", "FMA peak", "GFLOP/s", 1e9), ("copy_bytes", "copy bandwidth", "GB/s", 1e9)):
        a, b = old.limit(key), new.limit(key)
        if math.isfinite(a) and math.isfinite(b) and a > 0 and abs(b / a - 1) > 0.1:
            out.append(f"the measured {what} differs: {a / scale:.0f} then, {b / scale:.0f} {unit} now "
                       f"({b / a:.2f}x): the machine was busier or quieter")
    return out


def compared_run_md(old: Run, path=None, new: "Run | None" = None) -> str:
    """Which run the comparison is against: its file, date, preset, device and commit, and what makes
    the two runs differ (compare_warnings)."""
    package = old.info.get("package") or {}
    commit = package.get("commit") or (old.commit or {}).get("id", "?")
    text = (f"Against {path or 'the compared run'}: {old.info.get('date', old.datetime) or '?'}, preset "
            f"`{old.info.get('preset', '?')}`, {old.info.get('device', '?')}, commit {str(commit)[:12]}. "
            "Each case's own figures: kernel medians where a case times kernels (each model of an R/H pair, "
            "each variant, each device), call times where it times calls, the peak memory above the input and "
            "output, the measured limits' rates; change is old/new for times and memory, new/old for rates.")
    warnings = compare_warnings(new, old) if new is not None else []
    return text + "".join(f"\n\n**Note:** {w}." for w in warnings)


def compare_md(new: Run, old: Run, path=None) -> str:
    rows = compare_rows(new, old)
    head = compared_run_md(old, path, new) + "\n\n"
    if not rows:
        return head + (f"(no case in common: presets `{old.info.get('preset', '?')}` then, "
                       f"`{new.info.get('preset', '?')}` now)")
    return head + _table(["case", "figure", "unit", "old", "new", "change (> 1: better now)"],
                         [(n, f, _unit_label(u), _fmt_value(a, u), _fmt_value(b, u), f"{x:.2f}")
                          for n, f, u, a, b, x in rows])


# --- terminal --------------------------------------------------------------------------------

def terminal_summary(run: Run, compare: "Run | None" = None) -> str:
    lines = [f"device: {run.info.get('device')} | {run.info.get('platform_version')}",
             f"FMA peak {_fmt_rate(run.limit('fma_flops'), 'GFLOP/s', 1)}, copy {_fmt_rate(run.limit('copy_bytes'), 'GB/s', 2)}",
             "", "Is H cheaper than R?  (R/H: Phong's kernel time over Blinn's)"]
    for engine, kind, viewer, answer, rows in answers(run):
        lines.append(f"  {engine:6s} {kind:11s} {viewer:8s} {answer}   ({'; '.join(_ratio_text(r) for r in rows)})")
    peers = run.of("peer")
    if peers:
        lines += ["", "Throughput, G pixel-lights/s (headline case):"]
        for rec in sorted(peers, key=lambda r: (r["impl"], r["case"]["specular"])):
            kernel = (f"  (its kernel {rec['kernel_pixel_lights_per_s'] / 1e9:.4f})"
                      if "kernel_pixel_lights_per_s" in rec else "")
            lines.append(f"  {rec['impl']:8s} {rec['case']['specular']:6s} {rec['pixel_lights_per_s'] / 1e9:8.4f}{kernel}")
        for rec in run.of("shading"):
            if any(p["case_id"] == rec["case_id"] for p in peers):
                lines.append(f"  {'phongcl':8s} {rec['case']['specular']:6s} {rec['pixel_lights_per_s'] / 1e9:8.4f}"
                             f"  (kernel; end to end {rec['pixel_lights'] / rec['e2e_median_s'] / 1e9:.4f})")
    if compare is not None:
        rows = compare_rows(run, compare)
        lines += [f"note: {w}" for w in compare_warnings(run, compare)]
        if not rows:
            lines.append("no case in common with the compared run")
        if rows:
            lines += ["", f"Change against the compared run ({len(rows)} figures of "
                      f"{len({r[0] for r in rows})} cases in common; > 1: better now): "
                      f"median {statistics.median(r[5] for r in rows):.2f}x"]
            for name, figure, unit, a, b, x in rows:
                label = f"{name} {figure}"
                lines.append(f"  {label[:120]:120s} {_fmt_value(a, unit):>9s} -> {_fmt_value(b, unit):>9s} "
                             f"{_unit_label(unit):8s} {x:5.2f}x")
    return "\n".join(lines)


# --- plots -----------------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_time_vs_lights(run: Run, path: Path) -> bool:
    plt = _plt()
    pts = defaultdict(list)
    sizes = defaultdict(set)
    for rec in run.of("shading"):
        c = _case(rec)
        if c.pow == "exp2" and c.shininess is None and not c.ranged:
            sizes[(c.width, c.height)].add(c.lights)
    if not sizes:
        return False
    size = max(sizes, key=lambda s: (len(sizes[s]), -s[0] * s[1]))
    for rec in run.of("shading"):
        c = _case(rec)
        if (c.width, c.height) == size and c.pow == "exp2" and c.shininess is None and not c.ranged:
            pts[(c.kind, c.viewer, c.specular, engine_of(rec))].append((c.lights, rec["kernel_median_s"] * 1e3))
    fig, axes = plt.subplots(2, 4, figsize=(16, 7), sharex=True, sharey=True, squeeze=False)
    for j, kind in enumerate(LIGHT_KINDS):
        for i, viewer in enumerate(("local", "infinite")):
            ax = axes[i][j]
            for engine in ENGINE_ORDER:
                for spec, style in (("phong", "o-"), ("blinn", "s--")):
                    data = sorted(pts.get((kind, viewer, spec, engine), []))
                    if data:
                        ax.plot(*zip(*data), style, alpha=1.0 if engine == "fast" else 0.6,
                                label=f"{'R' if spec == 'phong' else 'H'} ({spec}), {engine} kernel")
            ax.set_xscale("log", base=2)
            ax.set_yscale("log")
            ax.set_title(f"{kind}, {viewer} viewer")
            ax.grid(True, which="both", alpha=0.3)
            if i == 1:
                ax.set_xlabel("lights")
            if j == 0:
                ax.set_ylabel("kernel ms (median)")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
    fig.suptitle(f"Kernel time vs lights, {size[0]}x{size[1]} spheres G-buffer")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


# one colour per light kind in every plot
KIND_COLOURS = dict(zip(LIGHT_KINDS, ("tab:orange", "tab:blue", "tab:green", "tab:red")))


def plot_rh_ratio(run: Run, path: Path) -> bool:
    plt = _plt()
    pairs = [(replace(c, engine=engine_of(h)), ratio(r, h)) for c, r, h in rh_pairs(run)
             if c.pow == "exp2" and c.shininess is None and not c.ranged]
    if not pairs:
        return False
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, viewer in zip(axes, ("local", "infinite")):
        for kind, engine in product(LIGHT_KINDS, ENGINE_ORDER):
            for size in sorted({(c.width, c.height) for c, _ in pairs}):
                data = sorted((c.lights, x) for c, x in pairs if c.kind == kind and c.viewer == viewer
                              and (c.width, c.height) == size and c.engine == engine)
                label = f"{kind}, {engine}, {size[0]}x{size[1]}"
                if len(data) > 1:
                    ax.plot(*zip(*data), "o-" if engine == "fast" else "s--", color=KIND_COLOURS[kind], label=label)
                elif data:
                    ax.plot(*zip(*data), "x", color=KIND_COLOURS[kind], label=label)
        paired = [r for r in run.of("rh_pair") if r["case"]["viewer"] == viewer]
        for k, rec in enumerate(paired):
            c = _case(rec)
            m = rec["ratio_median"]
            shift = 1.0 + 0.04 * (LIGHT_KINDS.index(c.kind) - 1.5)        # spread markers of one light count
            ax.errorbar([c.lights * shift], [m], yerr=[[m - rec["ratio_q1"]], [rec["ratio_q3"] - m]], fmt="*",
                        ms=11, color="k" if engine_of(rec) == "fast" else "grey", capsize=3,
                        label="R/H pairs: median, quartiles (black fast, grey simple)" if k == 0 else None)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhspan(1 - SAME, 1 + SAME, color="grey", alpha=0.15)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("lights")
        ax.set_title(f"{viewer} viewer")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("R / H kernel time (> 1: H cheaper)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def plot_resolution(run: Run, path: Path) -> bool:
    plt = _plt()
    pts = defaultdict(list)
    for rec in run.of("shading"):
        c = _case(rec)
        if c.kind == "point" and c.lights == 16 and c.viewer == "local" and c.pow == "exp2" and c.shininess is None \
                and not c.ranged and c.engine == "auto":
            pts[c.specular].append((c.pixels / 1e6, rec["pixel_lights_per_s"] / 1e9, c.pixels / rec["e2e_median_s"]
                                    * c.lights / 1e9))
    if not any(len(v) > 1 for v in pts.values()):
        return False
    fig, ax = plt.subplots(figsize=(7, 4.5))
    sizes = {}
    for rec in run.of("shading"):
        c = _case(rec)
        sizes[c.pixels / 1e6] = f"{c.width}x{c.height}"
    for spec, data in pts.items():
        data.sort()
        x, k, e = zip(*data)
        ax.plot(x, k, "o-", label=f"{spec} kernel")
        ax.plot(x, e, "x:", label=f"{spec} end to end")
    ax.set_xscale("log")
    # the measured sizes as the ticks (log minor tick labels had overlapped: "3x10^-1 4x10^-1 ...")
    shown = sorted({mp for data in pts.values() for mp, *_ in data})
    ax.xaxis.set_minor_formatter(plt.NullFormatter())
    ax.set_xticks(shown, [f"{sizes.get(mp, '')}\n{mp:.2f} MP" for mp in shown])
    ax.set_xlabel("image size (megapixels)")
    ax.set_ylabel("G pixel-lights / s")
    ax.set_title("Throughput vs resolution (16 point lights, local viewer)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def plot_roofline(run: Run, path: Path) -> bool:
    plt = _plt()
    peak, bw = run.limit("fma_flops"), run.limit("copy_bytes")
    recs = [r for r in run.of("shading") if not _case(r).ranged]     # culling skips counted work
    if not (math.isfinite(peak) and math.isfinite(bw)) or not recs:
        return False
    fig, ax = plt.subplots(figsize=(8, 5.5))
    xs = np.logspace(-2, 4, 200)
    ax.plot(xs, np.minimum(peak, bw * xs) / 1e9, "k-", lw=1.5, label=f"roof: {peak / 1e9:.0f} GFLOP/s, {bw / 1e9:.1f} GB/s")
    for rec in recs:
        c = _case(rec)
        x = flops_mod.arithmetic_intensity(rec["flops_per_pixel_light"], c.lights)
        ax.scatter(x, rec["gflops"], s=18 if engine_of(rec) == "fast" else 10, c=KIND_COLOURS[c.kind],
                   marker="o" if c.specular == "phong" else "^", alpha=0.8 if engine_of(rec) == "fast" else 0.4)
    for kind, col in KIND_COLOURS.items():
        ax.scatter([], [], c=col, label=kind)
    ax.scatter([], [], c="grey", marker="o", label="R (phong)")
    ax.scatter([], [], c="grey", marker="^", label="H (blinn)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("arithmetic intensity, FLOP / byte (hand-counted FLOPs)")
    ax.set_ylabel("GFLOP/s (kernel median)")
    ax.set_title("Roofline: every shading case of the run (large: fast kernel, small: simple)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def plot_cos_curves(path: Path) -> bool:
    """cos^ns of the angle between V and R, ns = 1..256: the textbook figure."""
    plt = _plt()
    angle = np.linspace(0.0, 90.0, 721)
    cosine = np.cos(np.radians(angle))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for ns in (1, 2, 4, 8, 16, 32, 64, 128, 256):
        ax.plot(angle, cosine ** ns, label=f"ns = {ns}")
    ax.set_xlabel("angle between V and R, degrees")
    ax.set_ylabel("cos^ns")
    ax.set_title("Phong's specular lobe cos^ns\n(Blinn's (N.H)^ns: the angle to N is about half)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def highlight_images(ns: float = 32.0, size=(320, 240), device=None) -> dict:
    """The same highlight under Phong ns, Blinn 4 ns and Blinn ns (one point light on a sphere)."""
    from ..gbuffer import procedural
    from ..scene import parse_scene
    from ..shading import shade

    doc = {"camera": {"position": [0.0, 0.4, 0.0], "look_at": [0.0, 0.0, -6.0], "fov_y": 24.0},
           "gbuffer": {"procedural": "studio", "width": size[0], "height": size[1]},
           "shading": {"ambient": [0.03, 0.03, 0.03]},
           "lights": [{"type": "point", "position": [2.5, 2.5, -2.5], "intensity": 12.0,
                       "attenuation": [1.0, 0.0, 0.3]}]}
    base = parse_scene(doc, source="<highlight>")
    gb = procedural("studio", size[0], size[1], base.camera, device=device)
    out = {}
    for label, spec, n in ((f"Phong ns={ns:g}", "phong", ns), (f"Blinn ns={4 * ns:g} (4 ns)", "blinn", 4 * ns),
                           (f"Blinn ns={ns:g}", "blinn", ns)):
        scene = replace(base.with_overrides(specular=spec),
                        materials=tuple(replace(m, shininess=float(n)) for m in gb.materials))
        out[label] = shade(scene, gb, device=device)
    return out


def plot_highlight(path: Path, device=None) -> bool:
    plt = _plt()
    images = highlight_images(device=device)
    fig, axes = plt.subplots(1, len(images), figsize=(5 * len(images), 4))
    for ax, (label, rgba) in zip(axes, images.items()):
        shown = np.clip(rgba[..., :3], 0.0, 1.0) ** (1 / 2.2)
        ax.imshow(shown)
        ax.set_title(label)
        ax.axis("off")
    fig.suptitle("The same highlight: Phong ns against Blinn 4 ns (the usual equivalence) and Blinn ns")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


#: what write_report writes into a report folder (a new run removes an earlier run's first)
REPORT_FILES = ("summary.md", "time_vs_lights.png", "rh_ratio.png", "throughput_vs_resolution.png", "roofline.png",
                "cos_ns.png", "highlight_phong_vs_blinn.png")


def write_report(json_path: str | Path, out_dir: str | Path, *, compare_path: str | Path | None = None,
                 device=None) -> Path:
    """Write DIR/summary.md and DIR/*.png for a run; returns the summary's path."""
    run = load(json_path)
    old = load(compare_path) if compare_path else None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plots = []
    try:
        _plt()
    except ImportError:              # matplotlib is a `bench` extra: the tables still get written
        plots_wanted = ()
    else:
        plots_wanted = None
    for name, fn in (("time_vs_lights.png", lambda p: plot_time_vs_lights(run, p)),
                     ("rh_ratio.png", lambda p: plot_rh_ratio(run, p)),
                     ("throughput_vs_resolution.png", lambda p: plot_resolution(run, p)),
                     ("roofline.png", lambda p: plot_roofline(run, p)),
                     ("cos_ns.png", plot_cos_curves),
                     ("highlight_phong_vs_blinn.png", lambda p: plot_highlight(p, device=device))):
        assert name in REPORT_FILES
        if plots_wanted is not None:
            break
        tmp = out / (name + ".tmp.png")
        if fn(tmp):
            tmp.replace(out / name)
            plots.append(name)
        elif (out / name).exists():
            (out / name).unlink()    # an earlier run's plot of what this run did not measure: not this run's
    summary = out / "summary.md"
    tmp = out / "summary.md.tmp"
    tmp.write_text(summary_md(run, plots, old, compare_path))
    tmp.replace(summary)
    return summary
