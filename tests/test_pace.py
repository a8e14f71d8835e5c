"""The crawl's period from the robot (gripwalk.plan.pace): the planned pull against
Pinocchio's centroidal momentum, its scaling with the period, the rule, and ANYmal C
slowed to hold under the paper's microgravity while the paper robot keeps its periods."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.engine.assembly import build_world
from gripwalk.errors import GripwalkWarning
from gripwalk.plan import pace

erd = pytest.importorskip("example_robot_data")
pin = pytest.importorskip("pinocchio")


def anymal_c_urdf() -> str:
    sub = "anymal_c_simple_description/urdf/anymal.urdf"
    return str((Path(erd.getModelPath(sub)) / sub).resolve())


@pytest.fixture(scope="module")
def anymal_c():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return gw.load_robot(anymal_c_urdf())


def _world(robot, **changes):
    scenario = gw.Scenario.paper_comparison_1().replace(urdf=anymal_c_urdf(), **changes)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GripwalkWarning)
        world = build_world(scenario, robot=robot)
    return world, [str(w.message) for w in caught]


def test_the_planned_pull_is_the_centroidal_momentums_rate(anymal_c):
    """m |c''| by central differences of the CoM against Pinocchio's rate of the
    centroidal momentum (dh/dt = m c''), from the plan's base velocity and acceleration
    and joint rates (their accelerations by differences of the rates)."""
    world, _ = _world(anymal_c, slowdown=1.0)
    plan, robot = world.plan, world.robot
    expected = pace.planned_pull(plan, robot)
    times = np.linspace(0.0, plan.duration, pace.PULL_SAMPLES * plan.gait.cycles + 1)
    base, base_v, base_a = plan.base.evaluate(times)
    _, rates = plan.joint_targets(robot, times)
    rates_dot = np.gradient(rates, times, axis=0)
    angles, _ = plan.joint_targets(robot, times)
    model, data = robot.model, robot.model.createData()
    q_cols = np.concatenate([np.asarray(leg.q_index) for leg in robot.legs])
    v_cols = np.concatenate([np.asarray(leg.v_index) for leg in robot.legs])
    pulls = []
    for i in range(1, times.size - 1):
        q, v, a = pin.neutral(model), np.zeros(model.nv), np.zeros(model.nv)
        q[:3], v[:3], a[:3] = base[i], base_v[i], base_a[i]  # a level base: world = local
        q[q_cols], v[v_cols], a[v_cols] = angles[i], rates[i], rates_dot[i]
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
        pulls.append(np.linalg.norm(data.dhg.linear))
    assert max(pulls) == pytest.approx(expected, rel=0.02)
    assert expected == pytest.approx(3.42, abs=0.05)  # 58 % of the paper's 5.9 N


def test_the_pull_goes_as_one_over_the_period_squared(anymal_c):
    slow, _ = _world(anymal_c, period=8.0, slowdown=1.0)
    fast, _ = _world(anymal_c, period=4.0, slowdown=1.0)
    ratio = pace.planned_pull(fast.plan, anymal_c) / pace.planned_pull(slow.plan, anymal_c)
    assert ratio == pytest.approx(4.0, rel=1e-6)


def test_the_rule_lengthens_the_period_to_the_share_and_never_shortens_it():
    assert pace.slowdown(4.0 * pace.PULL_SHARE * 5.9, 5.9) == pytest.approx(2.0)
    assert pace.slowdown(0.5 * pace.PULL_SHARE * 5.9, 5.9) == 1.0


def test_anymal_c_is_slowed_to_what_its_grippers_hold_and_walks(anymal_c):
    world, messages = _world(anymal_c)
    period = world.scenario.period
    assert period > 4.0 and world.scenario.slowdown == 1.0
    assert "period" in world.derived
    # (the period rounded up to the millisecond: the share, or a hair below it)
    pull = pace.planned_pull(world.plan, anymal_c)
    assert pace.PULL_SHARE * 5.9 * (1 - 1e-3) < pull <= pace.PULL_SHARE * 5.9
    assert period == round(period, 3)
    (line,) = [m for m in messages if "pulls up to" in m]
    assert f"walks at T = {period:.3g} s" in line and "--slowdown 1 keeps T = 4 s" in line
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = gw.simulate(world.scenario, robot=anymal_c)
    s = result.summary()
    assert not any(s["detached"]) and not any(s["missed"]) and s["goal_reached"]
    assert result.scenario["period"] == period  # the replay walks the same period
    # kept as it is where the scenario says so
    kept, messages = _world(anymal_c, slowdown=1.0)
    assert kept.scenario.period == 4.0 and not [m for m in messages if "pulls up to" in m]


def test_the_paper_robot_keeps_the_papers_periods_and_a_slowdown_of_ones_own_applies():
    for scenario in (gw.Scenario.paper_comparison_1(), gw.Scenario.paper_comparison_2(1.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("error", GripwalkWarning)
            world = build_world(scenario)
        assert world.scenario.period == scenario.period and world.scenario.slowdown == 1.0
    world = build_world(gw.Scenario.paper_comparison_2(1.0).replace(slowdown=1.5))
    assert world.scenario.period == pytest.approx(1.5) and world.plan.gait.period == 1.5


def test_a_slowdown_below_one_is_refused():
    with pytest.raises(gw.ConfigurationError, match="slowdown"):
        gw.Scenario(slowdown=0.5)


def test_info_prints_the_period_and_where_it_came_from(capsys):
    from gripwalk.cli import main

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["info", "--urdf", anymal_c_urdf()]) == 0
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("period")]
    assert "for the default walk, from the rule of gripwalk.plan.pace" in line
    assert "at T = 4 s would pull 3.42 N, 58% of a grip's pull-off" in line


@pytest.mark.parametrize("trajectory", ["linear", "spline"])
def test_the_pull_does_not_depend_on_the_sampling(anymal_c, monkeypatch, trajectory):
    """A linear swing's corners (its velocity jumps) are not differenced across: the
    pull at 256 and at 1024 samples a cycle agree within 5 %, and the linear walk's is
    of the spline's order (it was 22.8 N at 256 and 91 N at 1024 samples)."""
    world, _ = _world(anymal_c, slowdown=1.0, trajectory=trajectory)
    coarse = pace.planned_pull(world.plan, anymal_c)
    monkeypatch.setattr(pace, "PULL_SAMPLES", 1024)
    fine = pace.planned_pull(world.plan, anymal_c)
    assert fine == pytest.approx(coarse, rel=0.05)
    assert coarse < 3.0 * 3.42


def test_a_planner_of_ones_own_is_slowed_by_its_own_gait_or_refused():
    from gripwalk.engine.assembly import make_planner

    scenario = gw.Scenario.paper_comparison_1()
    own = make_planner(scenario.replace(period=3.0))  # its gait's period, not the scenario's
    world = build_world(scenario.replace(slowdown=2.0), planner=own)
    assert world.plan.gait.period == 6.0 and world.scenario.period == 6.0

    class Planner:  # a plan of one's own, with no crawl gait to lengthen
        def plan(self, robot, terrain):
            return own.plan(robot, terrain)

    with pytest.raises(gw.ConfigurationError, match=r"slowdown = 2 lengthens .* Planner has no"):
        build_world(scenario.replace(slowdown=2.0), planner=Planner())
    assert build_world(scenario.replace(slowdown=1.0), planner=Planner()).scenario.period == 4.0


def test_a_period_chosen_by_a_study_is_walked_as_it_is():
    """Scenario.at_period (the studies', the gait files') and a sweep over the period
    pin slowdown = 1; a sweep keeps a base's own slowdown, and one over other fields
    leaves it to the rule."""
    from gripwalk.studies.sweep_grid import grid_scenarios

    pinned = gw.Scenario().at_period(2.5, seed=3)
    assert (pinned.period, pinned.slowdown, pinned.seed) == (2.5, 1.0, 3)
    swept = grid_scenarios(gw.Scenario(), {"period": [1.0, 2.0]})
    assert [(s.period, s.slowdown) for s in swept] == [(1.0, 1.0), (2.0, 1.0)]
    own = grid_scenarios(gw.Scenario(slowdown=1.5), {"period": [1.0]})
    assert own[0].slowdown == 1.5
    assert grid_scenarios(gw.Scenario(), {"seed": [0, 1]})[0].slowdown is None
