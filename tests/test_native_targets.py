"""The native backend's joint targets (gripwalk/engine/native/targets.cpp, issue 20) equal
the Python reference ``WalkPlan.joint_targets`` to rounding.

For a numeric leg IK (Solo12) the compiled solve mirrors the sequential one
(``NumericLegIK(vectorised=False)``), to rounding; the vectorised numpy solver
(the default) starts most targets elsewhere and stops, like the sequential one,
within 1e-12 m of each target, so it agrees with both to about 1e-11 rad only.

Each case prints its largest errors (``pytest -s`` shows them).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.engine import native
from gripwalk.engine.assembly import scene
from gripwalk.engine.assembly_checks import REACH_ADVICE
from gripwalk.engine.driver_state import PLAN_BLOCK
from gripwalk.errors import UnreachableTargetError
from gripwalk.model.kinematics import AnalyticLegIK
from gripwalk.model.numeric_ik import NumericLegIK
from gripwalk.model.robot import load_robot
from gripwalk.plan.free_gait import FreeGaitPlan, FreeGaitPlanner
from gripwalk.plan.gait import CrawlGait
from gripwalk.studies.sparse_grasps import sparse_bump_terrain

#: Largest difference allowed [rad], [rad/s].
ANGLE_ATOL = RATE_ATOL = 1e-12
#: The vectorised numeric solver against the sequential one, which both stop within
#: 1e-12 m of each target (about 9e-12 rad seen on Solo12's walk) [rad], [rad/s].
VECTORISED_ATOL = 2e-11

PAPER_CASES = {
    "comparison I spline": gw.Scenario.paper_comparison_1("spline"),
    "comparison I linear": gw.Scenario.paper_comparison_1("linear"),
    "comparison II T=1": gw.Scenario.paper_comparison_2(period=1.0),
    "rough terrain": gw.Scenario.paper_comparison_1("spline").replace(
        terrain_roughness=0.01, seed=3
    ),
    "comparison I quintic": gw.Scenario.paper_comparison_1("quintic"),
    "comparison II T=1 quintic": gw.Scenario.paper_comparison_2(period=1.0, trajectory="quintic"),
}


def n_steps(scenario: gw.Scenario, plan) -> int:
    """The run's steps, as the driver counts them."""
    return int(np.ceil((plan.duration + scenario.settle_time) / scenario.dt - 1e-9))


def assert_block_equal(
    case: str, plan, robot, k: int, rows: int, dt: float, reference=None, atol=ANGLE_ATOL
) -> tuple[float, float]:
    """The compiled targets of steps k .. k + rows - 1 equal the plan's (its targets
    for ``reference``, another robot with the same legs, if given) within ``atol``;
    the largest errors [rad], [rad/s]."""
    compiled = native.NativePlan.of(plan, robot)
    assert compiled is not None, f"{case}: the kernel does not take the plan"
    got = compiled.joint_targets(k, rows, dt)
    assert got is not None, f"{case}: the compiled IK failed at step {k}"
    angles, rates = got
    assert angles.shape == rates.shape == (rows, robot.joint_v_index.size)
    assert angles.flags.c_contiguous and rates.flags.c_contiguous and angles.dtype == np.float64
    times = (k + np.arange(rows)) * dt
    want_angles, want_rates = plan.joint_targets(reference or robot, times)
    error_angles = float(np.abs(angles - want_angles).max())
    error_rates = float(np.abs(rates - want_rates).max())
    where = f"{case}, steps {k}..{k + rows - 1}"
    np.testing.assert_allclose(angles, want_angles, rtol=0, atol=atol, err_msg=where)
    np.testing.assert_allclose(rates, want_rates, rtol=0, atol=atol, err_msg=where)
    return error_angles, error_rates


def report(case: str, errors) -> None:
    angles, rates = np.max(np.atleast_2d(errors), axis=0)
    print(f"\n{case}: max error {angles:.2e} rad, {rates:.2e} rad/s", end="")


def assert_run_equal(case: str, scenario: gw.Scenario, robot, plan, **options) -> None:
    """Every block of the driver's run (PLAN_BLOCK steps from 0) agrees."""
    total = n_steps(scenario, plan)
    errors = [
        assert_block_equal(case, plan, robot, k, min(PLAN_BLOCK, total - k), scenario.dt, **options)
        for k in range(0, total, PLAN_BLOCK)
    ]
    report(f"{case} ({total} steps)", errors)


def test_the_kernel_is_built_from_all_its_sources(kernel):
    assert native.SOURCES == (
        native.SOURCE,
        native.TARGETS_SOURCE,
        native.MARGINS_SOURCE,
        native.PYCALL_SOURCE,
    )
    assert all(str(source) in kernel.command for source in native.SOURCES)


@pytest.mark.parametrize("case", list(PAPER_CASES))
def test_paper_robot_targets_equal_the_plan(kernel, robot, case):
    scenario = PAPER_CASES[case]
    _, _, plan = scene(scenario, robot)
    assert all(type(leg.ik) is AnalyticLegIK for leg in robot.legs)
    assert_run_equal(case, scenario, robot, plan)


def test_blocks_starting_mid_swing_and_spanning_a_touch_down(kernel, robot):
    scenario = PAPER_CASES["comparison I spline"]
    _, _, plan = scene(scenario, robot)
    dt = scenario.dt
    swing = plan.swings[1]
    mid = round(0.5 * (swing.t_start + swing.t_end) / dt)
    report("mid-swing", assert_block_equal("mid-swing", plan, robot, mid, 500, dt))
    touch_down = round(swing.t_end / dt)
    report("touch-down", assert_block_equal("touch-down", plan, robot, touch_down - 200, 400, dt))
    # one step, and the settling after the plan (every path held at its end)
    report("one step", assert_block_equal("one step", plan, robot, mid + 7, 1, dt))
    end = round(plan.duration / dt) - 5
    report("after the plan", assert_block_equal("after the plan", plan, robot, end, 50, dt))


@pytest.mark.parametrize("case", ["comparison I spline", "comparison II T=1"])
def test_the_planned_positions_equal_the_plan(kernel, robot, case):
    """The compiled base and gripper positions (the result's desired positions at the
    logged times) equal the plan's: at a run's logged times, at each swing's start and
    end and a step either side, after the plan, and in shuffled order."""
    scenario = PAPER_CASES[case]
    _, _, plan = scene(scenario, robot)
    dt = scenario.dt
    logged = np.arange(0, n_steps(scenario, plan) + 1, 25) * dt
    edges = [s.t_start + d for s in plan.swings for d in (-dt, 0.0, dt)]
    edges += [s.t_end + d for s in plan.swings for d in (-dt, 0.0, dt)]
    times = np.concatenate([logged, edges, [-1.0, plan.duration + 5.0]])
    shuffled = np.random.default_rng(0).permutation(times)
    compiled = native.NativePlan.of(plan, robot)
    for t in (times, shuffled, times[:0]):
        base, grippers = compiled.positions(t)
        assert base.shape == (t.size, 3) and grippers.shape == (t.size, 4, 3)
        np.testing.assert_allclose(base, plan.base_targets(t)[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(grippers, plan.gripper_targets(t)[0], rtol=0, atol=1e-15)
    # a swing's path is used from its start (inclusive) to its end (exclusive)
    swing = plan.swings[0]
    _, at = compiled.positions(np.array([swing.t_start - 1e-9, swing.t_end]))
    np.testing.assert_array_equal(at[:, swing.leg - 1], plan.footholds_world[:2, swing.leg - 1])


@pytest.fixture(scope="module")
def solo12():
    return load_robot(robot="solo12")


@pytest.fixture(scope="module")
def solo12_sequential():
    """Solo12 with the sequential numeric IK (Pinocchio per sample) on every leg."""
    robot = load_robot(robot="solo12")
    for leg in robot.legs:
        leg.ik.vectorised = False
    return robot


def test_solo12_targets_equal_the_plan(kernel, solo12, solo12_sequential):
    scenario = gw.Scenario(robot="solo12")
    _, _, plan = scene(scenario, solo12)
    assert all(type(leg.ik) is NumericLegIK for leg in solo12.legs)
    # the sequential solve, to rounding
    assert_run_equal("solo12 (sequential IK)", scenario, solo12, plan, reference=solo12_sequential)
    # the default (vectorised) one, to its own agreement with the sequential one
    assert_run_equal("solo12 (vectorised IK)", scenario, solo12, plan, atol=VECTORISED_ATOL)
    # a block that starts mid-swing warm-starts from the seed, as the plan does
    swing = plan.swings[2]
    mid = round(0.5 * (swing.t_start + swing.t_end) / scenario.dt)
    errors = assert_block_equal(
        "solo12 mid-swing", plan, solo12, mid, 300, scenario.dt, reference=solo12_sequential
    )
    report("solo12 mid-swing (sequential IK)", errors)


def test_targets_at_any_times_equal_the_plan(kernel, robot, solo12, solo12_sequential):
    """NativePlan.targets_at (the plan's reach check and planned pull): at irregular
    times in order (the check's samples of each swing), the plan's targets at them,
    the numeric legs warm-started along them as the plan does."""
    for name, bot, reference, atol in (
        ("paper", robot, robot, ANGLE_ATOL),
        ("solo12", solo12, solo12_sequential, ANGLE_ATOL),
    ):
        scenario = (
            gw.Scenario(robot="solo12") if name == "solo12" else PAPER_CASES["comparison I spline"]
        )
        _, _, plan = scene(scenario, bot)
        times = [np.linspace(s.t_start, s.t_end, 17) for s in plan.swings]
        times = np.unique(np.concatenate([[0.0, plan.duration], *times]))
        angles, rates = native.NativePlan.of(plan, bot).targets_at(times)
        want_angles, want_rates = plan.joint_targets(reference, times)
        np.testing.assert_allclose(angles, want_angles, rtol=0, atol=atol, err_msg=name)
        np.testing.assert_allclose(rates, want_rates, rtol=0, atol=atol, err_msg=name)


def test_solo8_targets_of_two_joints_equal_the_plan(kernel, solo8):
    scenario = gw.Scenario(urdf=str(solo8.urdf_path))
    _, _, plan = scene(scenario, solo8)
    assert all(leg.ik.n_joints == 2 for leg in solo8.legs)
    sequential = load_robot(solo8.urdf_path)
    for leg, other in zip(solo8.legs, sequential.legs, strict=True):
        other.ik.vectorised = False
        other.ik.seed = leg.ik.seed.copy()
    assert_run_equal("solo8 (sequential IK)", scenario, solo8, plan, reference=sequential)
    assert_run_equal("solo8 (vectorised IK)", scenario, solo8, plan, atol=VECTORISED_ATOL)


def test_a_leg_of_four_joints_is_solved_in_numpy(kernel, robot):
    from test_numeric_ik import four_joint_robot

    four = four_joint_robot()
    _, _, plan = scene(gw.Scenario(urdf=str(four.urdf_path), cycles=1), four)
    assert native.NativePlan.of(plan, four) is None


def test_the_compiled_ik_takes_the_solvers_constants_from_numeric_ik(
    kernel, solo12, solo12_sequential, monkeypatch
):
    """The compiled numeric IK has no constants of its own: the Python module's, when
    changed, change it alike (here: Newton steps clipped too short to converge, and no
    extrapolation of the last two answers)."""
    from gripwalk.model import numeric_ik

    scenario = gw.Scenario(robot="solo12")
    _, _, plan = scene(scenario, solo12)
    swing = plan.swings[2]
    mid, rows = round(0.5 * (swing.t_start + swing.t_end) / scenario.dt), 300
    times = (mid + np.arange(rows)) * scenario.dt
    assert native.NativePlan.of(plan, solo12).joint_targets(mid, rows, scenario.dt) is not None
    monkeypatch.setattr(numeric_ik, "_MAX_STEP", 1e-9)
    assert native.NativePlan.of(plan, solo12).joint_targets(mid, rows, scenario.dt) is None
    with pytest.raises(UnreachableTargetError):
        plan.joint_targets(solo12_sequential, times)
    monkeypatch.undo()
    monkeypatch.setattr(numeric_ik, "_EXTRAPOLATE_BELOW", 0.0)
    errors = assert_block_equal(
        "solo12, no extrapolation", plan, solo12, mid, rows, scenario.dt,
        reference=solo12_sequential,
    )  # fmt: skip
    report("solo12 mid-swing, no extrapolation (sequential IK)", errors)


def test_free_gait_targets_equal_the_plan(kernel, robot):
    terrain = sparse_bump_terrain(robot, goal=0.3, seed=0)
    plan = FreeGaitPlanner(gait=CrawlGait(cycles=6), goal=0.3).plan(robot, terrain)
    assert isinstance(plan, FreeGaitPlan)
    scenario = gw.Scenario.paper_comparison_1().replace(cycles=6)
    assert_run_equal("free gait", scenario, robot, plan)


class _FixedPlanner:
    """A gait planner that returns a given plan."""

    def __init__(self, plan) -> None:
        self._plan = plan

    def plan(self, robot, terrain):
        return self._plan


def _unreachable(scenario, robot):
    """The scenario's plan with leg 1's first foothold 0.5 m further out."""
    _, terrain, plan = scene(scenario, robot)
    footholds = plan.footholds_world.copy()
    footholds[1, 0, 0] += 0.5
    return terrain, dataclasses.replace(plan, footholds_world=footholds)


@pytest.mark.parametrize("which", ["paper", "solo12"])
def test_unreachable_target_raises_the_python_error(kernel, robot, solo12, which):
    scenario = PAPER_CASES["comparison I spline"]
    if which == "solo12":
        scenario, robot = gw.Scenario(robot="solo12"), solo12
    terrain, plan = _unreachable(scenario, robot)
    swing = next(s for s in plan.swings if s.leg == 1)
    k = round(swing.t_end / scenario.dt) + 10  # leg 1 stands on its moved foothold
    compiled = native.NativePlan.of(plan, robot)
    assert compiled.joint_targets(k, 100, scenario.dt) is None
    assert not compiled.reaches((k + np.arange(100)) * scenario.dt)
    with pytest.raises(UnreachableTargetError) as python:
        plan.joint_targets(robot, (k + np.arange(100)) * scenario.dt)
    assert str(python.value).startswith("leg 1 at t = ")
    with pytest.raises(UnreachableTargetError) as run:
        gw.simulate(
            scenario, robot=robot, terrain=terrain, backend="native", planner=_FixedPlanner(plan)
        )
    # refused before the run (the world's check of the plan's reach), with what to set
    said = str(run.value)
    assert said.startswith("leg 1 at t = ") and "out of reach" in said, said
    assert said.endswith(f"; {REACH_ADVICE}"), said


class _UsersIK(AnalyticLegIK):
    """A user's leg IK (here the analytic one under another type)."""


def test_an_unsupported_leg_ik_or_plan_falls_back_to_python(kernel, robot):
    scenario = PAPER_CASES["comparison I spline"].replace(cycles=1)
    legs = tuple(
        dataclasses.replace(leg, ik=_UsersIK(**dataclasses.asdict(leg.ik))) for leg in robot.legs
    )
    users = dataclasses.replace(robot, legs=legs)
    _, _, plan = scene(scenario, users)
    assert native.NativePlan.of(plan, users) is None
    assert native.NativePlan.of(object(), robot) is None
    nat = gw.simulate(scenario, robot=users, backend="native")
    python = gw.simulate(scenario, robot=users, backend="python")
    assert nat.backend == "native"
    np.testing.assert_array_equal(nat.q_desired, python.q_desired)


def test_a_path_of_any_degree_is_followed_by_the_kernel(kernel, robot):
    """A planner's own swing shape: each swing path replaced by one septic (degree 7)
    through the same ends with a bump, the base by a quintic; the kernel takes the
    plan and gives the reference's targets."""
    from gripwalk.plan.trajectory import Path, PolynomialSegment

    scenario = gw.Scenario.paper_comparison_2(period=2.0, cycles=1)
    _, _, plan = scene(scenario, robot)

    def septic(path):
        x0, xf, t0, tf = path.start, path.end, path.t0, path.tf
        h = tf - t0
        quintic = PolynomialSegment.quintic(x0, xf, 0.0 * x0, 0.0 * x0, t0, tf).coefficients
        # + c s^3 (1 - s)^3 in z with s = (t - t0) / h: zero with its first two rates at the ends
        bump = np.zeros((8, 3))
        bump[3:7, 2] = 0.02 * np.array([1.0, -3.0, 3.0, -1.0]) / h ** np.arange(3, 7)
        return Path([PolynomialSegment(t0, tf, np.pad(quintic, ((0, 2), (0, 0))) + bump)])

    swings = tuple(dataclasses.replace(s, path=septic(s.path)) for s in plan.swings)
    base = plan.base
    own = dataclasses.replace(
        plan,
        swings=swings,
        base=Path(
            [
                PolynomialSegment.quintic(
                    base.start, base.end, 0 * base.start, 0 * base.start, base.t0, base.tf
                )
            ]
        ),
    )
    assert own.swings[0].path.degree == 7 and own.base.degree == 5
    assert_run_equal("degree 7 swings", scenario, robot, own)
