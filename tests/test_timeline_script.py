"""The timeline script's constrained optimisation (scripts/timeline.py --optimise).

The simulations are tested elsewhere; here the bounds it searches, its penalty, its
trade-off table and its search loop (driven by a stand-in evaluation) are checked.
"""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
OUTCOMES = {
    "spline_lowers_mean": True,
    "spline_lowers_max": True,
    "both_reach_goal": True,
    "slow_holds": True,
    "fast_floats": True,
}


@pytest.fixture(scope="module")
def timeline():
    sys.path.insert(0, str(ROOT / "scripts"))
    spec = importlib.util.spec_from_file_location("timeline", ROOT / "scripts" / "timeline.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _entry(band_use, on_time=True, first_cycle=5.0, missed=0, margin_ok=True):
    outcomes = dict(OUTCOMES)
    for name in list(outcomes)[:missed]:
        outcomes[name] = False
    return {
        "feasible": True,
        "band_use": band_use,
        "on_time": on_time,
        "peak_time": 1.5 if on_time else 0.5,
        "first_cycle": first_cycle,
        "outcomes": outcomes,
        "margin_ok": margin_ok,
    }


def test_the_bounds_are_calibrate_s_and_widen_keeps_the_physical_floors(timeline):
    bounds = timeline.widened(1.0)
    assert bounds == timeline.ALL_BOUNDS
    assert set(bounds) == set(timeline.calibrate.NAMES) | set(timeline.calibrate.SERVO_BOUNDS)
    wide = timeline.widened(2.0)
    assert wide["gripper_mass"][0] == 0.001  # 5 g -> the 1 g floor
    assert wide["link2_com"] == pytest.approx((0.1, 0.9))
    assert wide["link3_com"] == pytest.approx((0.15, 0.95))
    assert wide["joint_damping"] == pytest.approx((0.0, 0.075))
    assert wide["armature"] == pytest.approx((0.0, 7.5e-3))


def test_unit_cube_round_trip(timeline):
    names = tuple(timeline.ALL_BOUNDS)
    unit = np.linspace(0.0, 1.0, len(names))
    values = timeline.calibrate.values_of(unit, names, timeline.ALL_BOUNDS)
    assert values["gripper_mass"] == timeline.ALL_BOUNDS["gripper_mass"][0]
    assert values["armature"] == timeline.ALL_BOUNDS["armature"][1]
    assert timeline.unit_of(values, names, timeline.ALL_BOUNDS) == pytest.approx(unit)


def test_the_penalty_of_the_timeline_the_outcomes_and_the_margin(timeline):
    objective = timeline.constrained_objective
    assert objective(_entry(0.8)) == pytest.approx(0.8)
    assert objective(_entry(12.0)) == pytest.approx(10.0)  # band use capped
    assert objective(_entry(0.8, missed=2, margin_ok=False)) == pytest.approx(3.8)
    # off the timeline: 1, plus the first cycle's excess over 5.9 N relative to 5.9 N
    assert objective(_entry(0.8, on_time=False, first_cycle=5.0)) == pytest.approx(1.8)
    assert objective(_entry(0.8, on_time=False, first_cycle=8.85)) == pytest.approx(2.3)
    assert objective({"feasible": False}) == 100.0
    # an epsilon constraint on the first cycle's force instead of the timeline
    assert objective(_entry(0.8, on_time=False, first_cycle=6.9), limit=7.0) == pytest.approx(0.8)
    assert objective(_entry(0.8, on_time=True, first_cycle=7.59), limit=7.0) == pytest.approx(1.9)


def test_the_trade_off_is_the_least_band_use_under_each_first_cycle_limit(timeline):
    history = [
        _entry(0.9, on_time=False, first_cycle=9.2),
        _entry(1.1, on_time=False, first_cycle=7.2),
        _entry(1.2, on_time=True, first_cycle=4.3),
        _entry(0.5, on_time=True, first_cycle=4.0, missed=1),  # misses an outcome
    ]
    rows = timeline.tradeoff(history, limits=(5.9, 8.0, math.inf))
    assert [r["count"] for r in rows] == [1, 2, 3, 1]
    assert [r["best"]["band_use"] for r in rows] == [1.2, 1.1, 0.9, 1.2]
    assert rows[-1]["limit"] == "on time"


def test_optimise_runs_the_evolution_the_restarts_and_the_recheck(timeline, monkeypatch, tmp_path):
    """A stand-in evaluation: band use grows with the distance to a point, on the timeline
    for light grippers only; the search finds the point and rechecks it on four seeds."""
    target = {"gripper_mass": 0.02, "link2_com": 0.5}

    def fake(job):
        values, dt, seed, folder, name, *_ = job
        d = sum(((values[k] - v) / v) ** 2 for k, v in target.items())
        entry = _entry(0.5 + d, on_time=values["gripper_mass"] < 0.05, first_cycle=5.0)
        entry.update(values=values, dt=dt, seed=seed, numbers={}, detach_time=None)
        entry["objective"] = timeline.constrained_objective(entry)
        return entry

    monkeypatch.setattr(timeline, "evaluate", fake)
    out = tmp_path / "optimise.json"
    argv = ["--optimise", "--generations", "3", "--popsize", "2", "--restarts", "1"]
    argv += ["--polish", "40", "--recheck", "1", "--workers", "1", "--out", str(out)]
    assert timeline.main(argv) == 0
    data = json.loads(out.read_text())
    stages = {e["stage"] for e in data["history"]}
    assert stages == {"de", "nelder-mead 0"}
    assert data["tradeoff"][-1]["best"]["band_use"] < 0.6
    (checked,) = data["recheck"]
    assert [r["seed"] for r in checked["runs"]] == [0, 1, 2, 3]
    assert all(r["dt"] is None for r in checked["runs"])  # the presets' time step


def test_the_trade_off_of_several_files(timeline, tmp_path, capsys):
    numbers = dict.fromkeys(timeline.calibrate.TARGETS, 1.0)
    first = [{**_entry(0.9, on_time=False, first_cycle=9.2), "numbers": numbers}]
    second = [{**_entry(1.2, first_cycle=4.3), "numbers": numbers}]
    files = []
    for i, history in enumerate((first, second)):
        files.append(tmp_path / f"run{i}.json")
        files[-1].write_text(json.dumps({"history": history}))
    assert timeline.main(["--tradeoff", *map(str, files)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "2 evaluations from 2 files"
    assert lines[2].startswith(
        "    <= 5.9 N:     1 candidates, least band use 1.200 (peak at 1.500 s"
    )
    assert lines[-2].startswith(
        "    <= inf N:     2 candidates, least band use 0.900 (peak at 0.500"
    )
    assert lines[-1].startswith("     on time:     1 candidates, least band use 1.200")
