"""A plain (non-editable) install carries the robot description and every sub-package,
and runs the native backend with no further command (the kernel compiles on first use)."""

from __future__ import annotations

import os
import shutil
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
from gripwalk.model.robot import default_urdf_path, load_robot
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
    """``pip install`` of the wheel in a fresh venv, a kernel cache of its own: the
    installed copy asks for the kernel this source tree builds (its sources are the
    tree's, byte for byte: the cache key hashes every source and header), loads it and
    runs native without a word; ``gripwalk info`` names the backend. (The cache is
    given the session's kernel under that name rather than compiling it a second time:
    the compile itself is the session's, and its one line is checked in
    ``test_the_first_use_compiles_once_saying_so_in_one_line``.)"""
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
    asked = subprocess.run(
        [str(python), "-c", "from gripwalk.engine import native; print(native.library_path())"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert Path(asked).parent == tmp_path / "cache"
    assert Path(asked).name == kernel.path.name  # the same sources, Pinocchio, compiler
    (tmp_path / "cache").mkdir()
    shutil.copy2(kernel.path, asked)
    out = subprocess.run(
        [str(python), "-c", SHORT_RUN], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert "backend native" in out.stdout, (out.stdout, out.stderr)
    assert str(tmp_path / "venv") in out.stdout  # the installed copy ran
    assert "compiling" not in out.stderr and "Python loop" not in out.stderr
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


def test_the_first_use_compiles_once_saying_so_in_one_line(kernel, tmp_path, monkeypatch, capsys):
    """An empty cache: the first ``ensure`` compiles (here: the build copies the
    session's kernel, which the session compiled with the same command) under the
    cache's file lock, saying so in one line naming the folder; the next loads it
    without a word."""
    from gripwalk.engine import native
    from gripwalk.engine.native import library

    monkeypatch.setenv("GRIPWALK_NATIVE_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("GRIPWALK_NATIVE_BUILD", raising=False)
    built = []

    def build(force=False, verbose=False):
        path = native.library_path()
        assert (path.parent / f".{path.name}.lock").is_file()  # under the lock
        shutil.copy2(kernel.path, path)
        built.append(path)

    monkeypatch.setattr(library, "build", build)  # ensure's build
    native.ensure()
    said = capsys.readouterr().err.splitlines()
    assert built == [tmp_path / "cache" / kernel.path.name]
    assert len(said) == 1 and "compiling the native kernel once" in said[0], said
    assert str(tmp_path / "cache") in said[0]
    native.ensure()
    assert capsys.readouterr().err == "" and len(built) == 1
