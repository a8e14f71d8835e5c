"""End to end: the paper's Comparison I on its fractal terrain, stop conditions, integrators.

Each scenario is simulated once per module (fixtures); a full Comparison I run
is 8.25 s of simulated time at dt = 2e-4 s.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import gripwalk as gw
from gripwalk.analysis.results import ARRAY_FIELDS, SimulationResult
from gripwalk.engine.assembly import make_controller
from gripwalk.engine.simulation import make_gait, make_terrain, simulate
from gripwalk.scenario import Scenario
from gripwalk.scenario_checks import MAX_TIME_STEP
from gripwalk.world.contact import GripperState

# max |base_position - base_position_desired| over a Comparison I run, as a 3-D
# distance: measured 0.97 mm (spline) and 0.90 mm (linear); 3 mm leaves a margin.
BASE_TRACKING_TOL = 3e-3  # [m]

# A short walk (1 cycle, T = 1 s, 1.25 s simulated) on the same terrain: grippers 1
# and 3 break at their first touch-downs (9.2 and 8.2 N). At T = 2 s (2.25 s) its peak
# force is 2.1 N, no gripper detaches and both integrators follow the same contact
# history; measured euler vs rk4 there (dt = 2e-4 s): base position 7.4e-6 m, joint
# angles 5.8e-4 rad, per-gripper max force 4.4e-3 N.
SHORT = Scenario.paper_comparison_1("spline").replace(name="short", period=1.0, cycles=1)
RK4_BASE_TOL = 1e-4  # [m]
RK4_JOINT_TOL = 5e-3  # [rad]
RK4_MAX_FORCE_TOL = 2e-2  # [N]


@pytest.fixture(scope="module")
def comparison_1_both():
    """Both Comparison I runs, simulated once for the module."""
    return {shape: simulate(Scenario.paper_comparison_1(shape)) for shape in ("spline", "linear")}


@pytest.fixture(params=["spline", "linear"])
def comparison_1(request, comparison_1_both):
    return Scenario.paper_comparison_1(request.param), comparison_1_both[request.param]


@pytest.fixture(scope="module")
def short_euler():
    return simulate(SHORT)


def test_comparison_1_reaches_the_goal_attached(comparison_1):
    scenario, result = comparison_1
    summary = result.summary()
    assert summary["goal_reached"] is True
    assert summary["floating"] is False
    assert summary["detached"] == [False] * 4
    assert result.events_of("detach") == []
    assert result.events_of("floating") == []
    assert len(result.events_of("goal")) == 1
    assert summary["distance"] >= 0.10 - scenario.goal_tolerance
    assert summary["distance"] == pytest.approx(0.10, abs=scenario.goal_tolerance)
    assert np.all(result.gripper_state[-1] == GripperState.ATTACHED)
    assert summary["simulated_time"] == pytest.approx(scenario.duration + scenario.settle_time)
    assert np.isfinite(result.q).all() and np.isfinite(result.gripper_force).all()


def test_comparison_1_base_follows_its_plan(comparison_1):
    scenario, result = comparison_1
    error = np.linalg.norm(result.base_position - result.base_position_desired, axis=1)
    worst = int(np.argmax(error))
    assert error[worst] < BASE_TRACKING_TOL, (
        f"{scenario.trajectory}: base {error[worst] * 1e3:.2f} mm off its plan at "
        f"t = {result.time[worst]:.3f} s"
    )
    # the base stays level (the plan's assumption): measured 0.28 deg (spline), 0.47 (linear)
    tilt = 2 * np.arcsin(np.linalg.norm(result.base_orientation[:, :2], axis=1))
    assert np.degrees(tilt).max() < 1.5


def test_comparison_1_logs_are_consistent(comparison_1):
    _, result = comparison_1
    n = result.time.size
    assert result.q.shape == (n, 19) and result.v.shape == (n, 18)
    assert result.gripper_force.shape == (n, 4, 3)
    assert result.gripper_force_norm.shape == (n, 4)
    assert np.all(np.diff(result.time) > 0)
    # logged forces never exceed the per-step maximum of the summary
    assert np.all(result.gripper_force_norm.max(axis=0) <= result.stats["max_force"] + 1e-12)
    # a swinging gripper feels no force above the ground, and only the ground's
    # upward push below it (contact.ground_force)
    swinging = result.gripper_state == GripperState.SWING
    position = result.gripper_position[swinging]
    force = result.gripper_force[swinging]
    terrain = make_terrain(Scenario.from_dict(result.scenario))
    under = position[:, 2] < terrain.height(position[:, 0], position[:, 1])
    assert np.all(force[~under] == 0.0)
    assert under.any() and np.all(force[under][:, 2] >= 0.0)
    normal = terrain.normal(position[under, 0], position[under, 1])
    tangential = force[under] - np.einsum("ij,ij->i", force[under], normal)[:, None] * normal
    assert np.abs(tangential).max() < 1e-12  # frictionless: along the normal only


def test_spline_lowers_the_forces_on_gripper_2(comparison_1_both):
    """Paper Sec. 5.2: mean 0.084 -> 0.028 N, max 1.25 -> 0.48 N on gripper 2.

    Measured here (calibrated model, grippers grasping their footholds): mean
    0.0648 -> 0.0345 N, max 1.135 -> 0.404 N (robot_description/README.md).
    """
    spline = comparison_1_both["spline"].summary()
    linear = comparison_1_both["linear"].summary()
    assert spline["mean_force"][1] < 0.6 * linear["mean_force"][1]  # paper: 0.336
    assert spline["max_force"][1] < 0.6 * linear["max_force"][1]  # paper: 0.384


def test_summary_keys_and_types(comparison_1):
    summary = comparison_1[1].summary()
    for key in ("mean_force", "max_force"):
        assert len(summary[key]) == 4 and all(type(x) is float for x in summary[key]), key
    assert len(summary["detached"]) == 4
    assert all(type(x) is bool for x in summary["detached"])
    assert len(summary["detach_time"]) == 4
    assert all(x is None or type(x) is float for x in summary["detach_time"])
    assert type(summary["goal_reached"]) is bool
    assert type(summary["floating"]) is bool
    assert type(summary["distance"]) is float


def test_every_planned_swing_has_a_liftoff_and_a_touchdown(comparison_1):
    scenario, result = comparison_1
    swings = make_gait(scenario).swing_intervals()
    assert len(swings) == 4 * scenario.cycles
    liftoffs = [(e.gripper, e.time) for e in result.events_of("liftoff")]
    touchdowns = [(e.gripper, e.time) for e in result.events_of("touchdown")]
    assert len(liftoffs) == len(touchdowns) == len(swings)
    half_step = scenario.dt / 2
    for (leg, cycle, t_start, t_end), lift, touch in zip(swings, liftoffs, touchdowns, strict=True):
        assert lift[0] == touch[0] == leg, f"leg {leg}, cycle {cycle}"
        assert abs(lift[1] - t_start) < half_step, f"leg {leg}, cycle {cycle}"
        assert abs(touch[1] - t_end) < half_step, f"leg {leg}, cycle {cycle}"
    # and the logged states follow: each gripper swings exactly in its planned intervals
    for leg, _, t_start, t_end in swings:
        inside = (result.time > t_start + half_step) & (result.time < t_end - half_step)
        assert np.all(result.gripper_state[inside, leg - 1] == GripperState.SWING)
        others = [k for k in range(4) if k != leg - 1]
        assert np.all(result.gripper_state[np.ix_(inside, others)] == GripperState.ATTACHED)


def test_the_goal_is_the_first_state_past_it_wherever_a_segment_ends(robot):
    """The goal event is at the first logged state whose base is goal - tolerance
    ahead of its start (every step logged), also when that state is the one after a
    segment's last step (a callback every k - 1 steps ends a segment there)."""
    scenario = Scenario.paper_comparison_1("spline").replace(cycles=1, log_interval=0.0)
    dt, reach = scenario.dt, scenario.goal - scenario.goal_tolerance
    plain = simulate(scenario, robot)
    k = int(np.flatnonzero(plain.q[:, 0] >= plain.q[0, 0] + reach)[0])
    assert plain.time[k] == pytest.approx(k * dt) and 1 < k < plain.summary()["steps"]
    calls = []
    cut = simulate(
        scenario, robot, callback=lambda t, q, f: calls.append(t), callback_interval=(k - 1) * dt
    )
    assert calls[:2] == [0.0, (k - 1) * dt]  # a segment ends after step k - 1
    for result in (plain, cut):
        (goal,) = result.events_of("goal")
        assert round(goal.time / dt) == k


def test_absurdly_low_holding_force_detaches_and_floats():
    scenario = Scenario.paper_comparison_1("spline").replace(
        holding_force=1e-3, stop_on_floating=True
    )
    result = simulate(scenario)
    summary = result.summary()
    assert summary["floating"] is True
    assert summary["goal_reached"] is False
    assert result.events[-1].kind == "floating"
    assert summary["simulated_time"] < 0.1 < scenario.duration  # stopped at once
    # gripper 1 swings from t = 0; every gripper that held detached
    assert summary["detached"] == [False, True, True, True]
    assert all(e.force > scenario.holding_force for e in result.events_of("detach"))
    assert summary["floating_time"] == max(t for t in summary["detach_time"] if t is not None)
    assert not np.any(result.gripper_state[-1] == GripperState.ATTACHED)


def test_without_stop_no_gripper_holds_at_the_end():
    """Grippers 2-4 break loose at once; the swinging gripper 1 comes down at t = 0.25 s
    on a robot that has drifted off: it finds nothing to grasp (a miss) or breaks loose."""
    result = simulate(SHORT.replace(holding_force=1e-3))
    summary = result.summary()
    assert summary["detached"][1:] == [True, True, True]
    assert summary["detached"][0] or summary["missed"][0]
    assert summary["floating"] is True and summary["goal_reached"] is False
    assert len(result.events_of("floating")) == 1
    assert np.all(result.gripper_state[-1] == GripperState.DETACHED)


def test_simulate_is_deterministic(short_euler):
    again = simulate(SHORT)
    for name in ARRAY_FIELDS:
        first, second = getattr(short_euler, name), getattr(again, name)
        assert first.dtype == second.dtype and first.shape == second.shape, name
        assert first.tobytes() == second.tobytes(), f"{name} differs between two runs"
    assert again.events == short_euler.events
    assert again.summary() == short_euler.summary()


def test_rk4_agrees_with_euler():
    # T = 2 s: a walk that holds (at T = 1 s a gripper may detach, and the two runs part ways)
    short_euler = simulate(SHORT.replace(period=2.0))
    rk4 = simulate(SHORT.replace(period=2.0, integrator="rk4"))
    assert rk4.time.shape == short_euler.time.shape
    np.testing.assert_array_equal(rk4.time, short_euler.time)
    assert rk4.summary()["detached"] == short_euler.summary()["detached"] == [False] * 4
    base = np.abs(rk4.base_position - short_euler.base_position).max()
    joints = np.abs(rk4.joint_angles - short_euler.joint_angles).max()
    forces = np.abs(np.subtract(rk4.summary()["max_force"], short_euler.summary()["max_force"]))
    assert base < RK4_BASE_TOL, f"base differs by {base:.2e} m"
    assert joints < RK4_JOINT_TOL, f"joints differ by {joints:.2e} rad"
    assert forces.max() < RK4_MAX_FORCE_TOL, f"max forces differ by {forces.max():.2e} N"
    assert base > 0.0, "the two integrators are not the same code path"


@pytest.mark.parametrize(
    ("kp", "dt"), [(1e4, MAX_TIME_STEP), (3e4, MAX_TIME_STEP), (3e4, MAX_TIME_STEP / 2)]
)
def test_divergence_raises_with_a_savable_result(tmp_path, kp, dt):
    with pytest.raises(
        gw.SimulationDivergedError,
        match=rf"^simulation diverged at t = \d+\.\d+ s .*smaller time step than dt = {dt:g} s",
    ) as caught:
        simulate(SHORT.replace(kp=kp, dt=dt))
    result = caught.value.result
    assert isinstance(result, SimulationResult)
    assert result.time.size >= 1
    assert result.time[-1] < SHORT.duration
    path = result.save(tmp_path / "diverged.npz")
    loaded = SimulationResult.load(path)
    np.testing.assert_array_equal(loaded.q, result.q)
    assert loaded.summary() == result.summary()


@pytest.mark.parametrize("joints", ["servo", "ideal"])
def test_paper_gains_are_stable_at_the_largest_time_step(joints):
    """The bound on dt is not itself what makes a run diverge (kp = 3), with the
    calibrated servo joints or ideal ones (T = 2 s: a walk that holds)."""
    ideal = {"joint_damping": 0.0, "armature": 0.0} if joints == "ideal" else {}
    scenario = SHORT.replace(period=2.0, cycles=1, settle_time=0.0, **ideal)
    result = simulate(scenario.replace(dt=MAX_TIME_STEP))
    assert np.isfinite(result.q).all()
    assert result.summary()["floating"] is False
    fine = simulate(scenario.replace(dt=MAX_TIME_STEP / 10)).summary()
    assert max(result.summary()["max_force"]) == pytest.approx(max(fine["max_force"]), rel=0.3)


def test_a_touchdown_far_from_its_foothold_grasps_nothing():
    """grasp_tolerance: with a tolerance below the tracking error every touch-down misses."""
    result = simulate(SHORT.replace(grasp_tolerance=1e-7))
    misses = result.events_of("miss")
    assert [e.gripper for e in misses] == [1, 3, 4, 2]  # the swing order 1-3-4-2
    assert all("grasp_tolerance 1e-07 m: nothing to grasp" in e.detail for e in misses)
    assert result.summary()["missed"] == [True] * 4
    assert result.summary()["floating"] is True  # the last gripper that held lifts off
    assert not result.events_of("touchdown")


def test_grasp_tolerance_must_be_positive():
    with pytest.raises(
        gw.ConfigurationError,
        match=r"grasp_tolerance must be a finite number "
        r"> 0 \[m\], got 0\.0",
    ):
        SHORT.replace(grasp_tolerance=0.0)


# --- the ground contact --------------------------------------------------------------------

#: Every grip lets go at the first step (a holding force of 1 uN) under lunar gravity on
#: flat ground: the robot falls onto its grippers and stands there.
FALLING = Scenario.paper_comparison_2(period=2.0).replace(
    terrain_roughness=0.0,
    gravity="moon",
    holding_force=1e-6,
    cycles=1,
    dt=1e-4,
    log_interval=0.0,
    settle_time=1.0,
)


@pytest.fixture(scope="module")
def fallen():
    return simulate(FALLING)


def test_a_robot_that_lets_go_stands_on_the_ground_instead_of_falling_through(fallen):
    assert fallen.summary()["floating"] and all(fallen.summary()["detached"][1:])
    # measured: 2.4 mm at the deepest, the base ends 2 mm lower than it started
    assert fallen.gripper_position[:, :, 2].min() > -0.005
    assert fallen.q[-1, 2] > 0.07
    through = simulate(FALLING.replace(ground_contact=False, body_contact=False, settle_time=0.0))
    assert through.gripper_position[-1, :, 2].max() < -1.0  # in free fall through the rock


def test_ground_forces_balance_the_momentum_of_a_falling_robot(fallen):
    """Newton: P(t) - P(0) = integral of (sum of gripper forces + M g) dt, with P from
    Pinocchio's centroidal momentum (independent of the loop's forces)."""
    robot = gw.load_robot()
    model, data = robot.model, robot.model.createData()
    momentum = np.array(
        [
            pin.computeCentroidalMomentum(model, data, q, v).linear.copy()
            for q, v in zip(fallen.q, fallen.v, strict=True)
        ]
    )
    weight = robot.mass * np.asarray(fallen.scenario["gravity"])
    impulse = np.cumsum((fallen.gripper_force.sum(axis=1) + weight) * FALLING.dt, axis=0)
    error = np.abs(momentum[1:] - momentum[0] - impulse[:-1]).max()
    # measured 1.5e-5 N s (first order in dt) against a total impulse of 0.1 N s
    assert error < 1e-3 * np.abs(impulse).max()
    # at rest at the end, the ground carries the weight
    settled = fallen.time > fallen.time[-1] - 0.3
    lift = fallen.gripper_force[settled].sum(axis=1)[:, 2].mean()
    assert lift == pytest.approx(-weight[2], rel=0.02)


def test_a_ground_softer_than_rock_is_announced(robot):
    """The paper's ground (K_s = 1000 N/m) under Earth gravity lets a gripper sink m g / 4
    / K_s, about 4 mm: a one-line warning names the physical ground; the presets' ground
    (50 kN/m, pushing held grippers too) keeps it below 0.1 mm, silently."""
    import warnings

    from gripwalk.engine.assembly import build_world
    from gripwalk.engine.assembly_checks import SINK_LIMIT, stance_sink
    from gripwalk.errors import GripwalkWarning

    earth = Scenario.paper_comparison_1(gravity="earth", cycles=1, kp=10.0, sway=0.0)
    with pytest.warns(
        GripwalkWarning, match=r"a free gripper sinks about 3\.\d mm .*--gripper spine"
    ):
        world = build_world(earth, robot)
    share = robot.mass * 9.80665 / 4
    assert stance_sink(world) == pytest.approx((share / 1000.0, share / 1000.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spine = build_world(earth.with_gripper("spine"), robot)
        build_world(earth.replace(gravity="moon"), robot)  # 0.6 mm: silent
    assert stance_sink(spine) == pytest.approx((share / 5e4, share / 5.1e4))
    assert max(stance_sink(spine)) < 0.1 * SINK_LIMIT


def test_a_stance_the_pd_gains_cannot_hold_is_announced(robot):
    """Under Earth gravity the paper's kp = 3 N m/rad holds the paper robot's stance only
    by sagging about 0.1 rad: a one-line warning says so, with the gain that would do.
    The sag is the weight's joint torque over kp: linear in g, inverse in kp."""
    import warnings

    from gripwalk.engine.assembly import build_world
    from gripwalk.engine.assembly_checks import SAG_LIMIT, stance_sag
    from gripwalk.errors import GripwalkWarning

    earth = Scenario.paper_comparison_1(gravity="earth", cycles=1, sway=0.0).with_gripper("spine")
    with pytest.warns(GripwalkWarning, match=r"sagging 0\.09\d rad at leg\d_joint2 .*raise kp"):
        world = build_world(earth, robot)
    sag, _, torque = stance_sag(world)
    assert sag == pytest.approx(abs(torque) / make_controller(earth).kp) and sag > SAG_LIMIT
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the Moon, a stiffer PD, the paper's gravity: silent
        moon = build_world(earth.replace(gravity="moon"), robot)
        stiff = build_world(earth.replace(kp=6.0), robot) if sag / 2 <= SAG_LIMIT else None
        build_world(earth.replace(gravity="paper"), robot)
    assert stance_sag(moon)[0] == pytest.approx(sag * 1.62 / 9.80665, rel=1e-6)
    if stiff is not None:
        assert stance_sag(stiff)[0] == pytest.approx(sag / 2, rel=1e-9)
