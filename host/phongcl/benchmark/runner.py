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


def run_bench(*, preset: str = "quick", rounds: int = 5, json_path: str | None = None, compare: str | None = None,
              report_dir: str | None = "phongcl-bench-report", device=None, keyword: str | None = None,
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
        except (ValueError, KeyError) as exc:
            raise BenchError(f"{compare}: not a pytest-benchmark JSON file: {exc}") from None
    if not warm_cache:
        os.environ.setdefault("POCL_KERNEL_CACHE", "0")
        os.environ.setdefault("PYOPENCL_NO_CACHE", "1")

    out_dir = Path(report_dir) if report_dir else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    raw = out_dir / "benchmark.json" if out_dir is not None else (Path(json_path) if json_path else None)
    if raw is not None and raw.exists():
        raw.unlink()             # never report a previous run's file as this one's
    status = pytest.main(pytest_args(preset=preset, rounds=rounds, json_path=raw, device=device, keyword=keyword,
                                     progress=progress, disable=disable, verbose=verbose))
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
