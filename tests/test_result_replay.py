"""A result replays from any folder: it stores its scenario's files (URDF, leg
mapping, terrain) absolute, and a file that is gone stops the replay with one line
naming it (:func:`gripwalk.engine.assembly.result_scenario`)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from commandline import run_cli
from test_results import make_result

import gripwalk as gw
from gripwalk.engine.assembly import result_scenario
from gripwalk.model.robot import default_urdf_path
from gripwalk.scenario import PATH_FIELDS, Scenario, absolute_paths
from gripwalk.viz.live import load_result_robot

DATA = Path(__file__).parent / "data"
URDF = default_urdf_path()
LEGS = URDF.parent / "legs.toml"
#: One short cycle of the paper's walk (a couple of seconds on the command line).
SHORT = ["--cycles", "1", "--period", "1", "--dt", "1e-3", "--settle-time", "0"]


@pytest.fixture(scope="module")
def moved(tmp_path_factory):
    """A walk simulated in ``run/`` with relative --urdf and --legs to copies of the
    paper robot's files in ``robot/`` (the mapping under a name that is not found
    beside the URDF: only the stored path can find it), its result then moved to
    ``elsewhere/``: (root, the moved result file)."""
    root = tmp_path_factory.mktemp("replay")
    robot = root / "robot"
    robot.mkdir()
    shutil.copy(URDF, robot / URDF.name)
    shutil.copy(LEGS, robot / "mapping.toml")
    (root / "run").mkdir()
    out = run_cli(
        "simulate",
        "--urdf",
        f"../robot/{URDF.name}",
        "--legs",
        "../robot/mapping.toml",
        *SHORT,
        "-o",
        "run.npz",
        cwd=root / "run",
    )
    assert out.returncode == 0, out.stderr
    (root / "elsewhere").mkdir()
    target = root / "elsewhere" / "run.npz"
    shutil.move(root / "run" / "run.npz", target)
    return root, target


def test_a_result_stores_its_files_absolute(moved):
    root, result_file = moved
    scenario = gw.SimulationResult.load(result_file).scenario
    assert scenario["urdf"] == str(root / "robot" / URDF.name)
    assert scenario["legs"] == str(root / "robot" / "mapping.toml")
    assert scenario["terrain"] is None


def test_a_moved_result_reloads_its_robot_from_another_folder(moved, tmp_path, monkeypatch):
    root, result_file = moved
    monkeypatch.chdir(tmp_path)  # neither the run's folder nor the result's
    result = gw.SimulationResult.load(result_file)
    robot = load_result_robot(result)
    assert robot.urdf_path == root / "robot" / URDF.name
    assert robot.mapping.source == f"leg mapping {root / 'robot' / 'mapping.toml'}"
    assert [leg.gripper_frame for leg in robot.legs] == [f"gripper_{i}" for i in range(1, 5)]


def test_view_replays_a_moved_result_from_another_folder(moved, tmp_path):
    """``gripwalk view RESULT --html`` (the replay without a browser): it loads the
    result's robot and terrain and writes the page."""
    _, result_file = moved
    out = run_cli("view", str(result_file), "--html", "page.html", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "page.html").stat().st_size > 0


def test_plot_draws_a_moved_result_from_another_folder(moved, tmp_path):
    """``gripwalk plot`` reads no robot file: it draws a moved result, even with the
    robot's files gone."""
    root, result_file = moved
    hidden = tmp_path / "hidden"
    shutil.move(root / "robot", hidden)
    try:
        out = run_cli("plot", str(result_file), "-o", "run.png", cwd=tmp_path)
    finally:
        shutil.move(hidden, root / "robot")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "run.png").stat().st_size > 0


def test_a_missing_file_stops_the_replay_with_one_line(moved, tmp_path):
    root, result_file = moved
    mapping = root / "robot" / "mapping.toml"
    hidden = tmp_path / "mapping.toml"
    shutil.move(mapping, hidden)
    try:
        expected = (
            f"result file {result_file}: its leg mapping {mapping} is missing (moved or "
            "deleted since the run); put it back there, or give its new place with --legs FILE"
        )
        with pytest.raises(gw.ResultFileError) as error:
            result_scenario(gw.SimulationResult.load(result_file), result_file)
        assert str(error.value) == expected
        out = run_cli("view", str(result_file), "--html", "page.html", cwd=tmp_path)
        assert out.returncode == 2
        assert out.stderr == f"gripwalk: error: {expected}\n"
        assert not (tmp_path / "page.html").exists()
        # its new place, as the message says
        again = run_cli(
            "view", str(result_file), "--html", "page.html", "--legs", "mapping.toml", cwd=tmp_path
        )
        assert again.returncode == 0, again.stderr
    finally:
        shutil.move(hidden, mapping)


def _saved_with(tmp_path: Path, **paths) -> Path:
    """A result file whose scenario holds ``paths`` exactly as given (as a file saved
    before the paths were stored absolute did)."""
    result = make_result()
    file = result.save(tmp_path / "old.npz")
    with np.load(file) as archive:
        members = {name: archive[name] for name in archive.files}
    meta = json.loads(str(members.pop("meta")))
    meta["scenario"].update(paths)
    np.savez_compressed(file, meta=np.array(json.dumps(meta)), **members)
    return file


def test_save_makes_relative_paths_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = make_result()
    result.scenario.update(urdf="robot/a.urdf", legs="~/legs.toml", terrain=None)
    file = result.save("run.npz")
    monkeypatch.chdir("/")
    loaded = gw.SimulationResult.load(tmp_path / "run.npz")
    assert loaded.scenario["urdf"] == str(tmp_path / "robot" / "a.urdf")
    assert loaded.scenario["legs"] == os.path.expanduser("~/legs.toml")
    assert loaded.scenario["terrain"] is None
    assert file == Path("run.npz")
    assert absolute_paths({"urdf": "/x/../y.urdf", "legs": None}) == {
        "urdf": "/y.urdf",
        "legs": None,
    }
    assert set(PATH_FIELDS) == {"urdf", "legs", "terrain"}


def test_an_old_file_with_relative_paths_still_loads(tmp_path, monkeypatch):
    """A format 2 file as saved so far (paths as typed) loads, and its robot reloads
    from the folder the run was in; from elsewhere, the line says the path was
    relative."""
    shutil.copy(URDF, tmp_path / URDF.name)
    shutil.copy(LEGS, tmp_path / "mapping.toml")
    file = _saved_with(tmp_path, urdf=URDF.name, legs="mapping.toml")
    loaded = gw.SimulationResult.load(file)
    assert loaded.scenario["legs"] == "mapping.toml"
    monkeypatch.chdir(tmp_path)
    assert load_result_robot(loaded).urdf_path == tmp_path / URDF.name
    monkeypatch.chdir("/")
    with pytest.raises(
        gw.ResultFileError,
        match=r"^result: its URDF /gripwalk_quadruped\.urdf is missing \(stored as "
        r"'gripwalk_quadruped\.urdf' by an older gripwalk: taken in the working directory\); "
        r"put it back there, or give its new place with --urdf FILE$",
    ):
        result_scenario(loaded)


def test_a_version_1_file_reloads_its_robot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = gw.SimulationResult.load(DATA / "result_v1.npz")
    # (a version 1 file keeps the gains it ran with, the presets leave them to the robot;
    # it walked without a sway, at its own period)
    assert result_scenario(result) == Scenario.paper_comparison_1("linear").replace(
        kp=3.0, kd=0.02, sway=0.0, slowdown=1.0
    )
    assert load_result_robot(result).urdf_path == URDF


def test_a_moved_file_that_is_not_a_file_field_is_refused():
    with pytest.raises(
        gw.ConfigurationError, match=r"^moved files must be among urdf, legs, terrain, got seed$"
    ):
        result_scenario(make_result(), seed="x")
