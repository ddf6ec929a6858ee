"""Shared fixtures. Device choice follows pyopencl's PYOPENCL_TEST idea: PHONGCL_TEST names the
devices to run on (comma-separated indices or name substrings, or "all"); default: the default device."""
import os

import numpy as np
import pytest

from phongcl.runtime import get_runtime, list_devices, select_device


def _test_devices():
    spec = os.environ.get("PHONGCL_TEST")
    if not spec:
        return [select_device()]
    if spec.strip().lower() == "all":
        return list_devices()
    return [select_device(part) for part in spec.split(",") if part.strip()]


def pytest_generate_tests(metafunc):
    if "device" in metafunc.fixturenames:
        devices = _test_devices()
        metafunc.parametrize("device", [get_runtime(d) for d in devices],
                             ids=[f"dev{d.index}" for d in devices], scope="session")


@pytest.fixture(autouse=True)
def _cli_follows_test_device(request, monkeypatch):
    """A test run on a device (the `device` parameter) makes the command line pick it too: tests that
    call phongcl.cli next to library calls on `device` compare one device with itself."""
    callspec = getattr(request.node, "callspec", None)
    runtime = callspec.params.get("device") if callspec is not None else None
    if runtime is not None:
        monkeypatch.setenv("PHONGCL_DEVICE", str(runtime.info.index))


def assert_close(actual, expected, atol=1e-4, rtol_above_one=1e-4):
    """|a - e| <= atol where |e| <= 1, relative error <= rtol_above_one where |e| > 1."""
    actual = np.asarray(actual, np.float64)
    expected = np.asarray(expected, np.float64)
    assert actual.shape == expected.shape
    err = np.abs(actual - expected)
    bound = np.where(np.abs(expected) > 1.0, rtol_above_one * np.abs(expected), atol)
    worst = np.argmax(err - bound)
    assert np.all(err <= bound), (f"max error {err.max():.3g} exceeds bound at flat index {worst}: "
                                  f"actual {actual.flat[worst]!r}, expected {expected.flat[worst]!r}")


@pytest.fixture
def close():
    return assert_close
