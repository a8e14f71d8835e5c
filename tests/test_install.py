"""A plain (non-editable) install carries the robot description and every sub-package,
and runs the native backend with no further command (the kernel compiles on first use)."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

CHECK = """
import pathlib, sys
import gripwalk, yourdfpy
from gripwalk.robot import default_urdf_path, load_robot
from gripwalk.cli import build_parser
target = pathlib.Path(sys.argv[1]).resolve()
assert pathlib.Path(gripwalk.__file__).resolve().is_relative_to(target), gripwalk.__file__
urdf = default_urdf_path()
assert urdf.resolve().is_relative_to(target), urdf
robot = load_robot()
assert robot.model.nq == 19 and abs(robot.mass - 1.6) < 1e-9
assert len(yourdfpy.URDF.load(str(urdf)).robot.links) == 17
commands = build_parser()._subparsers._group_actions[0].choices
print(sorted(commands))
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "-q",
            "-w",
            str(out),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    (path,) = out.glob("gripwalk-*.whl")
    return path


def test_wheel_holds_the_description_and_all_packages(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in ("gripwalk_quadruped.urdf", "legs.toml", "README.md", "generate.py"):
        assert f"gripwalk/robot_description/{name}" in names
    for package in ("commands", "studies", "viz"):
        assert f"gripwalk/{package}/__init__.py" in names
    # the calibration is a script of the source tree, not part of the package
    assert not any(name.endswith("calibrate.py") for name in names)


def test_installed_wheel_loads_the_robot_outside_the_source_tree(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run(
        [sys.executable, "-c", CHECK, str(target)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    for command in ("simulate", "reproduce", "view", "sweep", "safe-speed", "info"):
        assert f"'{command}'" in out.stdout


SHORT_RUN = """
import gripwalk
from gripwalk.scenario import Scenario
result = gripwalk.simulate(
    Scenario.paper_comparison_1().replace(cycles=1, dt=1e-3, settle_time=0.0)
)
print("backend", result.backend, gripwalk.__file__)
"""


def _fresh_venv(root: Path) -> Path:
    """A new venv that sees this environment's packages but not its gripwalk (a
    ``.pth`` line adding a site folder of links to every other entry of its
    site-packages, so nothing is downloaded): the python of the venv."""
    subprocess.run([sys.executable, "-m", "venv", str(root / "venv")], check=True)
    python = root / "venv" / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    deps = root / "deps"
    deps.mkdir()
    here = Path(sysconfig.get_paths()["purelib"])
    for entry in here.iterdir():
        name = entry.name.lower()
        if name.startswith(("gripwalk", "__editable__")) or "gripwalk" in name:
            continue
        (deps / entry.name).symlink_to(entry)
    # a site folder: its own .pth files (cmeel's, which puts pinocchio on the path) count
    (site / "zz_test_deps.pth").write_text(f"import site; site.addsitedir({str(deps)!r})\n")
    return python


def test_installed_wheel_runs_native_out_of_the_box(wheel, tmp_path, kernel):
    """``pip install`` of the wheel in a fresh venv, an empty kernel cache: the first
    run compiles the kernel (saying so in one line) and runs native, the next one
    loads it without a word; ``gripwalk info`` names the backend."""
    python = _fresh_venv(tmp_path)
    # nothing of the source tree on the path (its gripwalk.egg-info would count as installed)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "CXX")}
    env["GRIPWALK_NATIVE_CACHE"] = str(tmp_path / "cache")
    env.pop("GRIPWALK_NATIVE_BUILD", None)
    subprocess.run(
        [str(python), "-m", "pip", "install", "--no-deps", "-q", str(wheel)],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    runs = [
        subprocess.run(
            [str(python), "-c", SHORT_RUN],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        for _ in range(2)
    ]
    for out in runs:
        assert out.returncode == 0, out.stderr
        assert "backend native" in out.stdout, (out.stdout, out.stderr)
        assert str(tmp_path / "venv") in out.stdout  # the installed copy ran
    said = [line for line in runs[0].stderr.splitlines() if "compiling the native kernel" in line]
    assert len(said) == 1, runs[0].stderr
    assert str(tmp_path / "cache") in said[0]
    assert "compiling" not in runs[1].stderr and "Python loop" not in runs[1].stderr
    assert len(list((tmp_path / "cache").glob("native-*.so"))) == 1
    info = subprocess.run(
        [str(python.parent / "gripwalk"), "info"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert info.returncode == 0, info.stderr
    assert "backend      native" in info.stdout, info.stdout
