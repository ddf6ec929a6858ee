"""pytest hooks and fixtures of the benchmark suite (imported by the suite's conftest.py and by
bench/conftest.py): command-line options, the preset's parametrization, machine information in
pytest-benchmark's JSON, and a progress bar."""
from __future__ import annotations

import datetime
import os
import platform
import sys
from pathlib import Path

import pytest

from . import matrix

OPTIONS = (
    ("--phongcl-preset", dict(default="quick", choices=matrix.PRESETS, help="phongcl bench: which cases to run")),
    ("--phongcl-rounds", dict(type=int, default=5, help="phongcl bench: timed rounds per case (after one warm-up)")),
    ("--phongcl-device", dict(default=None, help="phongcl bench: OpenCL device index or name")),
    ("--phongcl-progress", dict(action="store_true", default=False, help="phongcl bench: a progress bar")),
)


def pytest_addoption(parser):
    group = parser.getgroup("phongcl", "phongcl benchmark suite")
    for name, kwargs in OPTIONS:
        try:
            group.addoption(name, **kwargs)
        except ValueError:       # already added (both bench/conftest.py and the suite's are loaded)
            pass


def pytest_generate_tests(metafunc):
    preset = metafunc.config.getoption("--phongcl-preset")
    if "case" in metafunc.fixturenames:
        cases = matrix.shading_cases(preset)
        metafunc.parametrize("case", cases, ids=[c.id for c in cases])
    if "pair_case" in metafunc.fixturenames:
        pairs = matrix.pair_cases(preset)
        metafunc.parametrize("pair_case", pairs, ids=[c.id.replace("blinn-", "RH-", 1) for c in pairs])
    if "peer_case" in metafunc.fixturenames:
        pairs = matrix.peer_cases(preset)
        metafunc.parametrize("peer_case", pairs, ids=[f"{p}-{c.id}" for p, c in pairs])
    if "pow_impl" in metafunc.fixturenames:
        metafunc.parametrize("pow_impl", matrix.POW_IMPLS)


@pytest.fixture(scope="session")
def preset(request) -> str:
    return request.config.getoption("--phongcl-preset")


@pytest.fixture(scope="session")
def rounds(request) -> int:
    return max(1, request.config.getoption("--phongcl-rounds"))


@pytest.fixture(scope="session")
def device(request):
    from ..runtime import get_runtime

    return get_runtime(request.config.getoption("--phongcl-device"))


def versions() -> dict:
    """Versions of everything a figure depends on (missing optional packages: None)."""
    out = {"python": platform.python_version()}
    for name, module in (("numpy", "numpy"), ("pyopencl", "pyopencl"), ("numba", "numba"), ("drjit", "drjit"),
                         ("opencv", "cv2"), ("pytest-benchmark", "pytest_benchmark")):
        try:
            mod = __import__(module)
            out[name] = getattr(mod, "__version__", None) or getattr(mod, "VERSION", None)
        except Exception:      # an optional peer that fails to import is just absent
            out[name] = None
    from importlib.metadata import version

    for dist in ("pocl-binary-distribution", "intel-opencl-rt"):     # OpenCL runtimes from PyPI
        try:
            out[dist] = version(dist)
        except Exception:
            out[dist] = None
    return out


def package_source() -> dict:
    """phongcl's version, and where this package was imported from is a git checkout, its commit
    (pytest-benchmark's commit_info is the current directory's repository, which may be another's)."""
    import subprocess

    from .. import __version__

    out = {"version": __version__, "commit": None, "dirty": None}
    here = Path(__file__).resolve().parent
    try:
        def git(*args):
            return subprocess.run(["git", "-C", str(here), *args], capture_output=True, text=True, timeout=10)

        # the package's own files tracked there: an installed copy inside some repository's .venv is not
        if git("ls-files", "--error-unmatch", "../__init__.py").returncode == 0:
            commit, status = git("rev-parse", "HEAD"), git("status", "--porcelain", "--untracked-files=no")
            if commit.returncode == 0:
                out.update(commit=commit.stdout.strip(),
                           dirty=bool(status.stdout.strip()) if status.returncode == 0 else None)
    except (OSError, ValueError, subprocess.SubprocessError):    # no git, or not a checkout: version only
        pass
    return out


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


_START: dict = {}


def _now() -> str:
    return datetime.datetime.now().astimezone().isoformat(timespec="seconds")


def pytest_sessionstart(session):
    _START.update(date=_now(), load_average=os.getloadavg() if hasattr(os, "getloadavg") else None)


def pytest_benchmark_update_machine_info(config, machine_info):
    from ..runtime import get_runtime

    rt = get_runtime(config.getoption("--phongcl-device"))
    dev = rt.device
    machine_info["phongcl"] = {
        "date": _START.get("date", _now()), "finished": _now(),
        "preset": config.getoption("--phongcl-preset"),
        "keyword": config.getoption("keyword") or None,          # -k: a run of some cases only
        "rounds": config.getoption("--phongcl-rounds"),
        "cpu": cpu_model(), "cores": os.cpu_count(),
        "load_average": _START.get("load_average"),
        "load_average_end": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "device": rt.info.label, "device_version": dev.version.strip(), "platform_version": dev.platform.version.strip(),
        "driver_version": dev.driver_version.strip(), "compute_units": dev.max_compute_units,
        "versions": versions(), "package": package_source(),
        "env": {k: os.environ[k] for k in ("POCL_KERNEL_CACHE", "PYOPENCL_NO_CACHE", "POCL_AFFINITY", "PHONGCL_DEVICE",
                                           "NUMBA_NUM_THREADS", "OCL_ICD_VENDORS") if k in os.environ},
        "argv": sys.argv,
    }


# --- progress bar ----------------------------------------------------------------------------

_BAR = {}


def pytest_collection_modifyitems(session, config, items):
    if config.getoption("--phongcl-progress") and items:
        try:
            from tqdm import tqdm
        except ImportError:
            return
        _BAR["bar"] = tqdm(total=len(items), unit="case", file=sys.stderr, dynamic_ncols=True,
                           desc="phongcl bench")


def pytest_runtest_logstart(nodeid, location):
    bar = _BAR.get("bar")
    if bar is not None:
        bar.set_postfix_str(nodeid.rsplit("::", 1)[-1][-60:], refresh=True)


def pytest_runtest_logfinish(nodeid, location):
    bar = _BAR.get("bar")
    if bar is not None:
        bar.update(1)


def pytest_report_teststatus(report, config):
    # With the bar on, passing cases print nothing (the bar shows progress); failures still do.
    if _BAR.get("bar") is not None and report.when == "call" and report.passed:
        return "passed", "", "PASSED"
    return None


def pytest_sessionfinish(session, exitstatus):
    bar = _BAR.pop("bar", None)
    if bar is not None:
        bar.close()
