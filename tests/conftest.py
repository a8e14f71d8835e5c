"""Shared fixtures: the paper's robot (``robot``) and the native kernel (``kernel``).

The native kernel is built once per test session. Where it does not build or
load, the tests that need it are skipped with a line in the run's summary saying
which did not run and why; under ``CI=true`` they fail instead.
"""

from __future__ import annotations

import os

import pytest

from gripwalk.engine import native
from gripwalk.model.robot import load_robot

#: The start of the skip reason of every test that needs the native kernel.
NATIVE_SKIP = "the native kernel does not build or load here"

_native_skipped: list[str] = []


def in_ci() -> bool:
    """Whether the tests run under CI (``CI`` set to 1, true or yes)."""
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


@pytest.fixture(scope="session")
def kernel():
    """The native kernel's build info (built into the cache on first use)."""
    try:
        info = native.build()
    except native.NativeError as exc:
        if in_ci():
            pytest.fail(f"CI=true: the native kernel must build: {exc}")
        pytest.skip(f"{NATIVE_SKIP}: {exc}")
    assert native.available()
    return info


@pytest.fixture(scope="session")
def robot():
    """The paper's quadruped, loaded once for the session (tests must not change it;
    tests/test_solo12.py overrides it with Solo12)."""
    return load_robot()


def pytest_runtest_logreport(report) -> None:
    if report.skipped and NATIVE_SKIP in str(report.longrepr):
        _native_skipped.append(report.nodeid)


def pytest_terminal_summary(terminalreporter) -> None:
    if not _native_skipped:
        return
    terminalreporter.section("native kernel NOT tested", sep="!", red=True, bold=True)
    terminalreporter.line(
        f"{len(_native_skipped)} tests did not run because {NATIVE_SKIP} "
        "(`python -m gripwalk.engine.native build` says why; a C++ compiler is needed):"
    )
    for nodeid in _native_skipped:
        terminalreporter.line(f"  {nodeid}")


@pytest.fixture(scope="session")
def solo8():
    """example-robot-data's Solo8 (two joints a leg: hip and knee flexion, its feet in
    the legs' planes), from its URDF alone."""
    import warnings
    from pathlib import Path

    erd = pytest.importorskip("example_robot_data")
    sub = "solo_description/robots/solo.urdf"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_robot((Path(erd.getModelPath(sub)) / sub).resolve())
