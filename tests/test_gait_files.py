"""Swing shapes of one's own in a walk, and gait files (issue 33)."""

from __future__ import annotations

import numpy as np
import pytest
from commandline import run_cli

import gripwalk as gw
from gripwalk.errors import ConfigurationError
from gripwalk.plan.gait_files import Gait, apply_gait, load_gait, save_gait
from gripwalk.plan.swings import SwingShape

#: Comparison II at T = 2 s, one cycle, no settling.
SHORT = gw.Scenario.paper_comparison_2(period=2.0, cycles=1).replace(settle_time=0.0)
SHAPE = SwingShape(apex_time=0.45, apex_height=1.3, apex_speed=0.8, land_acceleration=(0.0, 0.0))


def test_the_spline_as_a_swing_shape_walks_the_spline(kernel):
    spline = gw.simulate(SHORT)
    shaped = gw.simulate(SHORT.replace(swing_shape=SwingShape.spline().vector))
    assert shaped.backend == "native"
    assert np.abs(shaped.gripper_force - spline.gripper_force).max() < 1e-12
    assert shaped.events == spline.events
    other = gw.simulate(SHORT.replace(swing_shape=SHAPE.vector))
    assert np.abs(other.gripper_force - spline.gripper_force).max() > 1e-3  # it walks its own


def test_a_swing_shape_runs_the_same_on_both_steppers(kernel, robot):
    scenario = SHORT.replace(swing_shape=SHAPE.vector)
    native = gw.simulate(scenario, robot=robot, backend="native")
    python = gw.simulate(scenario, robot=robot, backend="python")
    assert np.abs(native.gripper_force - python.gripper_force).max() < 1e-12


def test_a_gait_file_round_trips_and_replays_bit_for_bit(tmp_path, kernel):
    found = {"objective": "max_grip_use", "seeds": [0, 1], "value": 0.5, "versions": {"a": "1"}}
    path = save_gait(tmp_path / "gait.toml", Gait(SHAPE, 1.5, "paper", found))
    gait = load_gait(path)
    assert gait == Gait(SHAPE, 1.5, "paper", found)
    scenario = apply_gait(SHORT, gait)
    assert scenario.period == 1.5 and SwingShape.from_vector(scenario.swing_shape) == SHAPE
    run = gw.simulate(scenario)
    replayed = gw.simulate(gw.Scenario.from_dict(run.scenario))
    np.testing.assert_array_equal(run.gripper_force, replayed.gripper_force)
    saved = gw.SimulationResult.load(run.save(tmp_path / "run.npz"))
    assert tuple(saved.scenario["swing_shape"]) == scenario.swing_shape


def test_the_command_line_walks_a_gait_file(tmp_path, kernel):
    path = save_gait(tmp_path / "gait.toml", Gait(SHAPE, 2.0, "paper"))
    args = ["--preset", "comparison-2-T2", "--cycles", "1", "--settle-time", "0"]
    out = tmp_path / "run.npz"
    done = run_cli("simulate", *args, "--gait", str(path), "-o", str(out))
    assert done.returncode == 0, done.stderr
    result = gw.SimulationResult.load(out)
    assert tuple(result.scenario["swing_shape"]) == tuple(SHAPE.vector)
    want = gw.simulate(SHORT.replace(swing_shape=SHAPE.vector))
    np.testing.assert_array_equal(result.gripper_force, want.gripper_force)


#: A whole [swing] table (the spline's), for the bad files below.
SWING = "".join(
    f"{name} = {list(value) if isinstance(value, tuple) else value}\n"
    for name, value in vars(SwingShape.spline()).items()
)
HEAD = "format = 1\nrobot = 'paper'\nperiod = 1.0\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("format = 2\nrobot = 'paper'\nperiod = 1.0\n[swing]\n" + SWING, "format 2 is of a newer"),
        (HEAD, r"no \[swing\] table"),
        (HEAD.replace("1.0", "0") + "[swing]\n" + SWING, "period must be a number > 0"),
        (HEAD + "[swing]\n" + SWING + "apex = 1\n", "unknown swing parameter 'apex'"),
        (HEAD + "[swing]\napex_time = 0.5\n", r"\[swing\] lacks duration, apex_advance"),
        (
            HEAD + "[swing]\n" + SWING.replace("apex_time = 0.5", "apex_time = 2"),
            r"apex_time must be in \(0, 1\)",
        ),
        (HEAD + "found = 3\n[swing]\n" + SWING, "found must be a table, got 3"),
        ("format = [", "not TOML"),
    ],
)
def test_a_bad_gait_file_is_named_in_one_line(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigurationError, match=message) as caught:
        load_gait(path)
    assert str(caught.value).startswith(f"gait file {path}") and "\n" not in str(caught.value)


def test_a_gait_and_a_swing_shape_together_are_refused(tmp_path):
    path = save_gait(tmp_path / "gait.toml", Gait(SHAPE, 2.0, "paper"))
    shape = ",".join(str(x) for x in SHAPE.vector)
    done = run_cli("simulate", "--gait", str(path), "--swing-shape", shape)
    assert done.returncode == 2 and "--gait and --swing-shape both give" in done.stderr


def test_a_gait_of_another_robot_is_refused(tmp_path):
    gait = Gait(SHAPE, 1.0, "solo12")
    with pytest.raises(ConfigurationError, match="made for the robot 'solo12', not .* 'paper'"):
        apply_gait(SHORT, gait)
