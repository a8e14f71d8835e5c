"""The benchmarks run (a tiny version of each) and report positive, finite costs.

Benchmarks measure; these tests only check that they run and return sane
numbers. No assertion depends on how fast the machine is.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

from bench_parts import aba_costs, parts_costs, print_aba, print_parts  # noqa: E402
from bench_scaling import cycles_scaling, memory_peak  # noqa: E402
from bench_step import floor_cost, gripwalk_cost  # noqa: E402

from gripwalk.engine.assembly import make_controller  # noqa: E402
from gripwalk.scenario import Scenario  # noqa: E402

#: About 500 steps: one 1 s cycle at the largest time step, no settling.
TINY = Scenario.paper_comparison_1().replace(period=1.0, cycles=1, dt=2e-3, settle_time=0.0)


def _positive_finite(value: float, what: str) -> None:
    assert math.isfinite(value) and value > 0, f"{what}: {value!r} is not a positive finite cost"


def test_gripwalk_cost_is_positive_and_finite():
    out = gripwalk_cost(TINY, repeats=2)
    assert out["steps"] == 500
    assert len(out["runs"]) == 2
    assert out["finite"]
    for key in ("us_per_step", "wall_us_per_step", "wall_s", "setup_s"):
        _positive_finite(out[key], key)


def test_floor_cost_is_positive_and_finite():
    out = floor_cost(n_steps=300, repeats=2, scenario=TINY)
    assert out["steps"] == 300
    assert out["finite"]
    _positive_finite(out["us_per_step"], "floor us_per_step")


def test_mujoco_cost_is_positive_and_finite():
    pytest.importorskip("mujoco")
    from bench_mujoco import mujoco_cost

    out = mujoco_cost(TINY, n_steps=300, repeats=2)
    assert out["steps"] == 300
    assert out["finite"], "the MuJoCo model's state became non-finite"
    assert (out["nbody"], out["ntendon"], out["nu"]) == (18, 4, 12)
    _positive_finite(out["us_per_step"], "mujoco us_per_step")
    _positive_finite(out["bulk_us"], "mujoco bulk_us")


def test_mujoco_model_matches_the_urdf():
    pytest.importorskip("mujoco")
    import mujoco
    import numpy as np
    from bench_mujoco import build_model

    from gripwalk.model.robot import load_robot

    robot = load_robot()
    q0 = robot.stance().q
    model, data, joints = build_model(TINY, robot, q0)
    assert model.opt.timestep == TINY.dt
    np.testing.assert_allclose(model.opt.gravity, TINY.gravity)
    assert sum(model.body_mass) == pytest.approx(robot.mass, rel=1e-9)
    # the gripper sites start on their anchors: zero spring length, same positions
    np.testing.assert_allclose(data.ten_length, 0.0, atol=1e-12)
    sites = [data.site(f"gripper_{i}_site").xpos for i in range(1, 5)]
    np.testing.assert_allclose(sites, robot.gripper_positions(q0), atol=1e-9)
    assert joints == [name for leg in robot.legs for name in leg.joint_names]
    assert model.actuator_gainprm[0, 0] == make_controller(TINY).kp
    mujoco.mj_step(model, data)
    assert np.isfinite(data.qacc).all()


def test_cycles_scaling_reports_each_point():
    out = cycles_scaling(cycles=(1, 2), repeats=1, base=TINY)
    assert set(out["by_cycles"]) == {1, 2}
    for n, result in out["by_cycles"].items():
        _positive_finite(result["us_per_step"], f"{n} cycles")
    assert out["spread"] >= 0.0 and out["whole_run_spread"] >= 0.0
    assert len(out["added_us_per_step"]) == 1


def test_cycles_scaling_separates_the_fixed_cost_from_the_cost_per_step(monkeypatch):
    """A run of n steps costing a + b n: the cost per added step is b at every length
    (spread 0) and the fixed cost a, though the whole runs' cost per step falls with
    n; a cost per step that grows with the run's length shows in the spread."""
    import bench_scaling

    def fake(cost):
        def interleaved(cases, repeats, robot, terrains):
            return {
                n: {"us_per_step": cost(10_000 * n) / (10_000 * n), "steps": 10_000 * n}
                for n in cases
            }

        return interleaved

    monkeypatch.setattr(bench_scaling, "_interleaved", fake(lambda n: 10_000.0 + 4.0 * n))
    out = cycles_scaling(cycles=(1, 2, 4), repeats=1, base=TINY)
    assert out["added_us_per_step"] == pytest.approx([4.0, 4.0])
    assert out["fixed_ms"] == pytest.approx(10.0) and out["spread"] == pytest.approx(0.0)
    assert out["whole_run_spread"] == pytest.approx(5.0 / 4.25 - 1.0)  # 5, 4.5, 4.25 us
    monkeypatch.setattr(bench_scaling, "_interleaved", fake(lambda n: 4.0 * n + 1e-4 * n**2))
    assert cycles_scaling(cycles=(1, 2, 4), repeats=1, base=TINY)["spread"] > 0.1


def test_memory_peak_of_a_short_run():
    out = memory_peak(seconds=2.0, dt=2e-3, timeout=300)
    assert out["steps"] > 0
    _positive_finite(out["peak_mb"], "peak_mb")
    assert out["peak_mb"] >= out["baseline_mb"] > 0


def test_the_targets_table_says_met_and_not_met(capsys):
    """`make bench`'s table of issue 20's targets: each goal against its target, from
    the numbers of the run (here made up, one on each side of every target)."""
    import run

    out = {
        "threads": {"speedup": 1.85, "target": 1.8, "meets_target": True},
        "memory": {"peak_mb": 310.0},
        "agreement": {"comparison_1": 3e-13, "comparison_2": 2e-12},
        "cycles": {"spread": 0.05},
        "terrain": {"spread": 0.12},
    }
    ratios = {
        "gripwalk native/MuJoCo": 0.79,
        "gripwalk native/MuJoCo, Comparison II": 1.1,
        "Solo12 / paper robot per step": 1.4,
    }
    rows = {row["goal"]: row["met"] for row in run._targets_table(out, ratios)}
    assert rows == {
        "1. native / MuJoCo mj_step loop, Comparison I": True,
        "1. native / MuJoCo mj_step loop, Comparison II": False,
        "2. Solo12 / paper robot, per step": True,
        "3. simulate_many(workers=2) / serial, 32 runs": True,
        "5. peak memory, 60 s walk at dt = 1e-4 s": False,
        "5. native vs python gripper forces, both comparisons": False,
        "5. cost per added step across cycles": True,
        "5. cost per step across terrain resolutions": False,
    }
    printed = capsys.readouterr().out
    assert printed.count("NOT MET") == 4 and printed.count("MET") == 8


def test_round_robin_interleaves_the_cases_and_merges_their_repetitions():
    import run

    calls = []

    def case(name, cost):
        def f(repeats, first):
            calls.append((name, repeats, first))
            cost["i"] += 1
            us = cost["base"] + cost["i"]
            return {"us_per_step": us, "runs": [us], "wall_us_per_step": 2 * us, "finite": True}

        return f

    a, b = {"base": 10.0, "i": 0}, {"base": 20.0, "i": 0}
    out = run.round_robin({"a": case("a", a), "b": case("b", b)}, 3)
    assert calls == [("a", 1, True), ("b", 1, True)] + [("a", 1, False), ("b", 1, False)] * 2
    assert out["a"]["runs"] == [11.0, 12.0, 13.0] and out["a"]["us_per_step"] == 12.0
    assert out["b"]["us_per_step"] == 22.0 and out["b"]["wall_us_per_step"] == 44.0
    assert out["a"]["finite"]


def test_the_parts_rows_run_each_part_in_the_kernel(kernel, capsys):
    pytest.importorskip("numba")
    out = parts_costs(repeats=1, scenario=TINY)
    rows = {row["case"]: row for row in out["rows"]}
    assert len(rows) == 7 and {row["backend"] for row in rows.values()} == {"native"}
    for name, row in rows.items():
        _positive_finite(row["us_per_step"], name)
        assert row["steps"] == 500
    for name in ("copy of Eq. (2)", "stiffening spring", "wrapped PD + damping"):
        _positive_finite(rows[name]["own_us"], name)
        _positive_finite(rows[name]["own_in_run_us"], name)
        assert math.isfinite(rows[name]["engine_us"])
    assert rows["built-in"]["ratio"] == 1.0 and rows["built-in"]["met"] is None
    print_parts(out)
    assert "MET" in capsys.readouterr().out


def test_the_aba_rows_time_both_abas_of_the_kernel_and_they_agree(kernel, capsys):
    rows = aba_costs(("paper",))
    assert [row["robot"] for row in rows] == ["paper"] and rows[0]["nv"] == 18
    _positive_finite(rows[0]["own_us"], "own ABA")
    _positive_finite(rows[0]["pinocchio_us"], "pinocchio::aba")
    # the two algorithms' accelerations at a state far from the origin, with forces
    assert rows[0]["gap"] < 1e-9
    print_aba(rows)
    assert "pinocchio::aba" in capsys.readouterr().out
