"""A plain (non-editable) install carries the robot description and every sub-package."""

from __future__ import annotations

import os
import subprocess
import sys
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
