"""`phongcl bench`: run the pytest-benchmark suite shipped in phongcl.benchmark.suite, then write
the report (Markdown + PNG) and print a summary table.

The suite is package data of the installed phongcl, so this works from a non-editable install.
pytest runs in this process with its own rootdir (the suite's folder), no ini file of the current
directory and no cache folder, so it neither reads nor writes anything outside the report folder.

Program builds: unless warm_cache, PoCL's and pyopencl's on-disk kernel caches are switched off
(POCL_KERNEL_CACHE=0, PYOPENCL_NO_CACHE=1) so the recorded build times are real compilations.
"""
from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from . import matrix


class BenchError(ValueError):
    """Bad `phongcl bench` input (a missing --compare file, an unknown preset)."""


def suite_dir() -> Path:
    return Path(__file__).resolve().parent / "suite"


def pytest_args(*, preset: str, rounds: int, json_path: Path | None, device=None, keyword: str | None = None,
                progress: bool = True, disable: bool = False, verbose: bool = False) -> list[str]:
    suite = suite_dir()
    args = [str(suite), "-c", os.devnull, "--rootdir", str(suite), "-p", "no:cacheprovider",
            "--phongcl-preset", preset, "--phongcl-rounds", str(rounds),
            "--benchmark-columns", "median,iqr,rounds", "--benchmark-sort", "name",
            "-W", "ignore::pytest.PytestUnraisableExceptionWarning"]
    args.append("-v" if verbose else "-q")
    args.append("-rs")                   # skipped cases with their reasons (a missing peer: how to install it)
    if json_path is not None and not disable:
        args += ["--benchmark-json", str(json_path)]
    if device is not None:
        args += ["--phongcl-device", str(device)]
    if keyword:
        args += ["-k", keyword]
    if progress and not verbose:
        args.append("--phongcl-progress")
    if disable:
        args.append("--benchmark-disable")
    return args


def _run_pytest(pytest, args: list[str]) -> int:
    """pytest.main, with Ctrl-C and SIGTERM as the CLI has them: pytest turns a KeyboardInterrupt into
    its INTERRUPTED status and would take SIGTERM's SystemExit for one failing test, so during the
    run SIGTERM interrupts like Ctrl-C, and an interrupted run is raised again afterwards (exit
    130, or 143 for SIGTERM) instead of going on to a report."""
    import signal
    import threading

    terminated = []

    def on_sigterm(signum, frame):
        terminated.append(signum)
        raise KeyboardInterrupt

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, on_sigterm) if main_thread else None
    try:
        status = pytest.main(args)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    if status == pytest.ExitCode.INTERRUPTED:
        if terminated:
            print("phongcl: terminated", file=sys.stderr)
            raise SystemExit(128 + terminated[0])
        raise KeyboardInterrupt
    return status


DEFAULT_ROUNDS = 5                       # timed rounds per case after one warm-up
DEFAULT_REPORT = "phongcl-bench-report"  # the report folder, relative to the working directory


def run_bench(*, preset: str = "quick", rounds: int = DEFAULT_ROUNDS, json_path: str | None = None,
              compare: str | None = None, report_dir: str | None = DEFAULT_REPORT, device=None, keyword: str | None = None,
              progress: bool = True, disable: bool = False, warm_cache: bool = False, verbose: bool = False) -> int:
    """Run a preset; returns pytest's exit status (0: every case ran and every check passed)."""
    try:
        import pytest
        import pytest_benchmark  # noqa: F401  (the suite's `benchmark` fixture)
    except ImportError as exc:
        raise BenchError(f"phongcl bench needs pytest and pytest-benchmark ({exc.name} is missing): "
                         "pip install 'phongcl[bench]'") from None

    from . import report

    if preset not in matrix.PRESETS:
        raise BenchError(f"--preset: expected one of {', '.join(matrix.PRESETS)}, got {preset!r}")
    if rounds < 1:
        raise BenchError(f"--rounds: expected a positive number of rounds, got {rounds}")
    old = None
    if compare:
        path = Path(compare)
        if not path.is_file():
            raise BenchError(f"{compare}: --compare file not found (expected a JSON file from 'phongcl bench --json')")
        try:
            old = report.load(path)
        except (ValueError, KeyError, AttributeError, TypeError) as exc:
            raise BenchError(f"{compare}: --compare: not a pytest-benchmark JSON file: {exc}") from None
    if disable and json_path:
        raise BenchError("--json with --benchmark-disable: a run without timings writes no JSON")
    if not warm_cache:
        # before PoCL starts (select_device below: it reads POCL_KERNEL_CACHE once, at its start) and
        # into pyopencl's own flag, which it read at import (the CLI imported it): set only later, both
        # had been ignored, and the builds the report calls compilations were cache hits (35 ms
        # against 304 for shade_fast.cl)
        os.environ.setdefault("POCL_KERNEL_CACHE", "0")
        os.environ.setdefault("PYOPENCL_NO_CACHE", "1")
        import pyopencl
        pyopencl._PYOPENCL_NO_CACHE = os.environ["PYOPENCL_NO_CACHE"].lower() in ("1", "true", "yes", "on")
    from ..runtime import select_device

    select_device(device)        # a bad --device / PHONGCL_DEVICE: one DeviceError now, not one per case

    out_dir = Path(report_dir) if report_dir else None
    if out_dir is not None:
        if out_dir.exists() and not out_dir.is_dir():
            raise BenchError(f"{out_dir}: --report: expected a folder, found a file")
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BenchError(f"{out_dir}: --report: cannot create the folder: {exc.strerror or exc}") from None
        if not os.access(out_dir, os.W_OK):
            raise BenchError(f"{out_dir}: --report: the folder is not writable")
    if json_path:
        target = Path(json_path)
        if target.is_dir():
            raise BenchError(f"{target}: --json: expected a file name, found a folder")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BenchError(f"{target}: --json: cannot create its folder: {exc.strerror or exc}") from None
    raw = out_dir / "benchmark.json" if out_dir is not None else (Path(json_path) if json_path else None)
    if compare:                  # this run's files replace what they name: never a file being compared against
        for what, written in (("--report's benchmark.json", raw), ("--json", Path(json_path) if json_path else None)):
            if written is not None and written.resolve() == Path(compare).resolve():
                raise BenchError(f"{compare}: --compare names the file this run writes ({what}): copy it "
                                 "elsewhere first, or write this run somewhere else")
    if raw is not None and raw.exists() and not disable:
        raw.unlink()             # never report a previous run's file as this one's (a disabled run writes none)
    if out_dir is not None and not disable:       # nor its summary and plots beside this run's results
        for name in report.REPORT_FILES:
            (out_dir / name).unlink(missing_ok=True)
    # pytest-benchmark writes its JSON at the session's end even when interrupted: into .partial, and
    # renamed only for a run that finished (an interrupted one had left a JSON of some cases as the run's)
    partial = raw.with_name(raw.name + ".partial") if raw is not None else None
    if partial is not None:
        partial.unlink(missing_ok=True)
    status = _run_pytest(pytest, pytest_args(preset=preset, rounds=rounds, json_path=partial, device=device,
                                             keyword=keyword, progress=progress, disable=disable, verbose=verbose))
    if partial is not None and partial.is_file():
        partial.replace(raw)
    if status == pytest.ExitCode.NO_TESTS_COLLECTED:
        raise BenchError(f"-k {keyword!r}: no benchmark case of preset {preset!r} matches" if keyword
                         else f"preset {preset!r}: no benchmark case to run")
    if status == pytest.ExitCode.USAGE_ERROR:
        raise BenchError(f"-k {keyword!r}: not a valid pytest -k expression (names, and, or, not, parentheses)"
                         if keyword else "pytest refused its arguments (see above)")
    if disable or raw is None or not raw.is_file():
        return int(status)
    if json_path and Path(json_path).resolve() != raw.resolve():
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(raw, json_path)
    run = report.load(raw)
    print()
    print(report.terminal_summary(run, old))
    if out_dir is not None:
        summary = report.write_report(raw, out_dir, compare_path=compare, device=device)
        print(f"\nreport: {summary} (plots beside it); raw results: {raw}", file=sys.stderr)
    return int(status)
