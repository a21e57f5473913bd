"""Shared fixtures of the speclink module's tests (run by CTest, which sets the environment:
PYTHONPATH to the built package, SPECLINK_DATA_DIR, SPECLINK_SOURCE_DIR and SPECLINK_CLI)."""

import os
import pathlib
import re
import shutil
import subprocess
import tempfile

import numpy as np
import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("SPECLINK_SOURCE_DIR", pathlib.Path(__file__).parents[2]))
DATA_DIR = pathlib.Path(os.environ.get("SPECLINK_DATA_DIR", SOURCE_DIR / "data"))
CLI = os.environ.get("SPECLINK_CLI", str(SOURCE_DIR / "build" / "bin" / "speclink"))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Records each phase's outcome on the test, for the scratch fixture."""
    report = (yield).get_result()
    setattr(item, "failed_" + report.when, report.failed)


@pytest.fixture
def scratch(request):
    """A folder of the test's own (unique per test and run), as tests/test_paths.h makes them:
    removed when the test passes, kept and named when it fails."""
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", request.node.name)[:60]
    path = pathlib.Path(tempfile.mkdtemp(prefix=f"speclink-py-{name}-"))
    yield path
    if getattr(request.node, "failed_call", False):
        print(f"scratch folder kept: {path}")
    else:
        shutil.rmtree(path, ignore_errors=True)


@pytest.fixture
def data_dir():
    return DATA_DIR


def run_cli(*args, check=True):
    """Runs the speclink CLI; returns the CompletedProcess (text)."""
    result = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"speclink {' '.join(map(str, args))} failed:\n{result.stderr}")
    return result


def fibonacci_sphere(n, radius=1.0, centre=(0.0, 0.0, 0.0)):
    """n points spread evenly over a sphere (float64 (n, 3))."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = i * np.pi * (3.0 - np.sqrt(5.0))
    p = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return radius * p + np.asarray(centre, dtype=np.float64)
