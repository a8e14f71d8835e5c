"""Numeric leg IK (damped least squares on Pinocchio) on Solo12 and on the paper's robot.

References are computed without ``NumericLegIK.forward``: gripper positions by
``pin.framesForwardKinematics`` on the whole robot model (base at the identity),
Jacobians by ``pin.computeFrameJacobian`` on the whole model, and the paper
robot's angles by the closed-form :class:`~gripwalk.model.kinematics.AnalyticLegIK`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import gripwalk as gw
from gripwalk.engine.simulation import make_terrain, plan_walk
from gripwalk.model.kinematics import AnalyticLegIK
from gripwalk.model.numeric_ik import NumericLegIK
from gripwalk.model.robot import load_robot
from gripwalk.scenario import Scenario

N_SAMPLES = 200
POSITION_TOL = 1e-10  # [m]; the solver stops below 1e-12 m
ANGLE_TOL = 1e-8  # [rad]
JACOBIAN_TOL = 1e-12  # [m/rad]
#: Solo12's sampled workspace [rad]: abduction, hip, knee (away from the straight knee).
SOLO12_RANGES = {
    "front": ((-0.6, 0.6), (-1.2, 1.6), (-2.6, -0.3)),
    "hind": ((-0.6, 0.6), (-1.6, 1.2), (0.3, 2.6)),
}
#: The paper's leg, knee up, within the joint limits, away from the straight-leg
#: singularity (joint 3 = 0).
PAPER_RANGES = ((-1.0, 1.0), (-0.2, 1.5), (-2.3, -0.2))


@pytest.fixture(scope="module")
def solo12():
    return load_robot(robot="solo12")


@pytest.fixture(scope="module")
def paper():
    return load_robot()


@pytest.fixture(scope="module")
def paper_numeric():
    return load_robot(ik="numeric")


def _sample(ranges, rng, n=N_SAMPLES):
    low = np.array([r[0] for r in ranges])
    high = np.array([r[1] for r in ranges])
    return rng.uniform(low, high, (n, 3))


def _pinocchio_positions(robot, leg, angles):
    """Gripper positions in the base frame by FK of the whole model (base at identity)."""
    data = robot.model.createData()
    out = []
    for a in angles:
        q = pin.neutral(robot.model)
        q[leg.q_index] = a
        pin.framesForwardKinematics(robot.model, data, q)
        out.append(data.oMf[leg.gripper_frame_id].translation.copy())
    return np.array(out)


def _solo12_ranges(leg):
    return SOLO12_RANGES["front" if leg.joint_names[0].startswith("F") else "hind"]


def test_load_robot_picks_the_solver(paper, solo12, paper_numeric):
    assert all(isinstance(leg.ik, AnalyticLegIK) for leg in paper.legs)
    assert all(isinstance(leg.ik, NumericLegIK) for leg in solo12.legs)
    assert all(isinstance(leg.ik, NumericLegIK) for leg in paper_numeric.legs)


def test_asking_solo12_for_the_analytic_ik_names_the_file(solo12):
    with pytest.raises(gw.ModelError, match=r"solo12\.urdf: leg 1 does not have the insect layout"):
        load_robot(robot="solo12", ik="analytic")


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_solo12_numeric_ik_reaches_random_targets(solo12, number):
    leg = solo12.legs[number - 1]
    rng = np.random.default_rng(100 + number)
    angles = _sample(_solo12_ranges(leg), rng)
    targets = _pinocchio_positions(solo12, leg, angles)
    solved = leg.ik.inverse(targets)  # vectorised: each sample warm-starts from the previous
    reached = _pinocchio_positions(solo12, leg, solved)
    error = np.abs(reached - targets).max()
    assert error < POSITION_TOL, f"leg {number}: worst position error {error:.3g} m"
    # one at a time, from the seed, the same points
    for k in range(0, N_SAMPLES, 40):
        single = leg.ik.inverse(targets[k])
        assert single.shape == (3,)
        np.testing.assert_allclose(leg.ik.forward(single), targets[k], atol=POSITION_TOL)


@pytest.mark.parametrize("number", [1, 4])
def test_solo12_jacobian_is_pinocchios_leg_columns(solo12, number):
    leg = solo12.legs[number - 1]
    angles = _sample(_solo12_ranges(leg), np.random.default_rng(7), 20)
    data = solo12.model.createData()
    for a, jac in zip(angles, leg.ik.jacobian(angles), strict=True):
        q = pin.neutral(solo12.model)
        q[leg.q_index] = a
        full = pin.computeFrameJacobian(
            solo12.model, data, q, leg.gripper_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        np.testing.assert_allclose(jac, full[:3, leg.v_index], atol=JACOBIAN_TOL)


def test_solo12_joint_velocities_invert_the_jacobian(solo12):
    leg = solo12.legs[2]
    rng = np.random.default_rng(5)
    angles = _sample(_solo12_ranges(leg), rng, 30)
    rates = rng.normal(size=(30, 3))
    velocities = np.einsum("nij,nj->ni", leg.ik.jacobian(angles), rates)
    np.testing.assert_allclose(leg.ik.joint_velocities(angles, velocities), rates, atol=1e-9)


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_numeric_agrees_with_analytic_on_the_paper_robot(paper, paper_numeric, number):
    analytic, numeric = paper.legs[number - 1].ik, paper_numeric.legs[number - 1].ik
    rng = np.random.default_rng(number)
    angles = _sample(PAPER_RANGES, rng)
    targets = analytic.forward(angles)
    want = analytic.inverse(targets)
    # the analytic solver's domain: it gives back the sampled angles (it does not
    # handle a gripper behind joint 1's axis, where it answers with the other branch)
    inside = np.abs(want - angles).max(axis=1) < 1e-9
    assert inside.sum() > 0.9 * N_SAMPLES
    angles, targets, want = angles[inside], targets[inside], want[inside]
    got = numeric.inverse(targets)  # vectorised over scattered targets, warm-started
    worst = np.abs(got - want).max()
    assert worst < ANGLE_TOL, f"leg {number}: numeric and analytic differ by {worst:.3g} rad"
    np.testing.assert_allclose(numeric.forward(got), targets, atol=POSITION_TOL)
    np.testing.assert_allclose(numeric.jacobian(want), analytic.jacobian(want), atol=JACOBIAN_TOL)
    velocities = rng.normal(scale=0.01, size=want.shape)
    np.testing.assert_allclose(
        numeric.joint_velocities(want, velocities),
        analytic.joint_velocities(want, velocities),
        rtol=1e-8,
        atol=1e-9,
    )
    assert numeric.lengths == pytest.approx(analytic.lengths, abs=1e-12)
    np.testing.assert_allclose(numeric.lower, analytic.lower)
    np.testing.assert_allclose(numeric.upper, analytic.upper)


def test_numeric_and_analytic_plan_the_same_walk(paper, paper_numeric):
    scenario = Scenario.paper_comparison_1("spline")
    terrain = make_terrain(scenario)
    times = np.arange(0.0, scenario.duration, 5e-3)
    want = plan_walk(scenario, paper, terrain).joint_targets(paper, times)
    got = plan_walk(scenario, paper_numeric, terrain).joint_targets(paper_numeric, times)
    np.testing.assert_allclose(got[0], want[0], atol=ANGLE_TOL, err_msg="joint angles")
    np.testing.assert_allclose(got[1], want[1], atol=1e-7, err_msg="joint rates")


def test_warm_start_is_explicit_and_calls_are_repeatable(solo12):
    leg = solo12.legs[0]
    targets = leg.ik.forward(_sample(_solo12_ranges(leg), np.random.default_rng(9), 10))
    first = leg.ik.inverse(targets)
    np.testing.assert_array_equal(leg.ik.inverse(targets), first)  # no hidden state
    warm = leg.ik.inverse(targets[1:], initial=first[0])
    np.testing.assert_allclose(leg.ik.forward(warm), targets[1:], atol=POSITION_TOL)


def test_unreachable_target_names_the_leg_and_time(solo12):
    leg = solo12.legs[1]
    far = np.array([[-0.2, 0.15, -0.25], [-0.2, 0.15, -0.6]])  # the second is 0.6 m down
    with pytest.raises(
        gw.UnreachableTargetError, match=r"leg 2 at t = 0\.5000 s: target \[-0\.2, 0\.15, -0\.6\]"
    ):
        leg.ik.inverse(far, times=np.array([0.25, 0.5]))


def test_solo12_reach_and_lengths(solo12):
    leg = solo12.legs[0]
    l1, l2, l3 = leg.ik.lengths
    assert l1 == pytest.approx(0.014, abs=1e-12)  # HAA to HFE
    assert l2 == pytest.approx(np.hypot(0.03745, 0.16), abs=1e-12)  # HFE to KFE
    assert l3 == pytest.approx(np.hypot(0.008, 0.16), abs=1e-12)  # KFE to the foot
    low, high = leg.ik.reach
    assert 0.0 < low < high <= l2 + l3 + 1e-12


# --- the vectorised solver (numpy kinematics, batched solve) ----------------------
def _sequential(robot):
    """The same robot with the sequential, Pinocchio-per-sample solver on every leg."""
    other = load_robot(robot=robot)
    for leg in other.legs:
        leg.ik.vectorised = False
    return other


@pytest.mark.parametrize("name", ["solo12", "paper_numeric", "solo8", "four_joints"])
def test_vectorised_kinematics_is_pinocchios(name, request):
    robot = request.getfixturevalue(name)  # three joints a leg, two (Solo8), four
    data = robot.model.createData()
    rng = np.random.default_rng(11)
    for leg in robot.legs:
        assert leg.ik.geometry is not None
        n = leg.ik.n_joints
        angles = rng.uniform(-np.pi, np.pi, (25, n))
        positions, jacobians = leg.ik.forward(angles), leg.ik.jacobian(angles)
        assert jacobians.shape == (25, 3, n)
        for a, position, jac in zip(angles, positions, jacobians, strict=True):
            q = pin.neutral(robot.model)
            q[leg.q_index] = a
            pin.forwardKinematics(robot.model, data, q)
            want = pin.updateFramePlacement(robot.model, data, leg.gripper_frame_id).translation
            np.testing.assert_allclose(position, want, rtol=0, atol=1e-12)
            full = pin.computeFrameJacobian(
                robot.model, data, q, leg.gripper_frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            np.testing.assert_allclose(jac, full[:3, leg.v_index], rtol=0, atol=1e-12)


def _chain_model():
    """A 3-joint chain of every supported kind: an unaligned revolute, a prismatic
    along x, an unaligned prismatic; rotated and offset placements."""
    model = pin.Model()
    rotation = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
    joints = (
        pin.JointModelRevoluteUnaligned(np.array([0.6, 0.0, 0.8])),
        pin.JointModelPX(),
        pin.JointModelPrismaticUnaligned(np.array([0.0, 0.6, -0.8])),
    )
    parent = 0
    for k, joint in enumerate(joints):
        placement = pin.SE3(rotation, np.array([0.1, -0.05 * k, 0.02]))
        parent = model.addJoint(parent, joint, placement, f"j{k + 1}")
        model.lowerPositionLimit[k], model.upperPositionLimit[k] = -1.0, 1.0
    frame = pin.Frame("tip", parent, 0, pin.SE3(rotation, np.array([0.0, 0.03, 0.2])), pin.OP_FRAME)
    return model, model.addFrame(frame)


def test_vectorised_kinematics_of_revolute_and_prismatic_joints():
    model, frame_id = _chain_model()
    ik = NumericLegIK(model, 1, (1, 2, 3), frame_id)
    assert ik.geometry is not None
    data = model.createData()
    angles = np.random.default_rng(3).uniform(-1.0, 1.0, (30, 3))
    positions, jacobians = ik.forward(angles), ik.jacobian(angles)
    for a, position, jac in zip(angles, positions, jacobians, strict=True):
        pin.forwardKinematics(model, data, a)
        want = pin.updateFramePlacement(model, data, frame_id).translation
        np.testing.assert_allclose(position, want, rtol=0, atol=1e-12)
        full = pin.computeFrameJacobian(model, data, a, frame_id, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jac, full[:3], rtol=0, atol=1e-12)
    sequential = NumericLegIK(model, 1, (1, 2, 3), frame_id, vectorised=False)
    path = np.linspace((-0.5, -0.2, 0.1), (0.6, 0.3, -0.2), 400)
    targets = sequential.forward(path)
    np.testing.assert_allclose(ik.inverse(targets), sequential.inverse(targets), atol=1e-9)


@pytest.fixture(scope="module")
def solo12_walk():
    """Solo12's whole planned walk (one cycle), in the driver's blocks, both solvers."""
    from gripwalk.engine.assembly import build_world
    from gripwalk.engine.driver_state import PLAN_BLOCK

    world = build_world(Scenario(robot="solo12", cycles=1))
    times = np.arange(round(world.plan.duration / world.scenario.dt)) * world.scenario.dt
    blocks = [times[k : k + PLAN_BLOCK] for k in range(0, times.size, PLAN_BLOCK)]
    fast = [world.plan.joint_targets(world.robot, t) for t in blocks]
    sequential = _sequential("solo12")
    slow = [world.plan.joint_targets(sequential, t) for t in blocks]
    return fast, slow


def test_batched_inverse_is_the_sequential_one_on_a_solo12_walk(solo12_walk):
    fast, slow = solo12_walk
    angles, want = np.concatenate([f[0] for f in fast]), np.concatenate([s[0] for s in slow])
    worst = np.abs(angles - want).max()
    assert worst < 1e-9, f"batched and sequential answers differ by {worst:.3g} rad"
    np.testing.assert_array_equal(np.sign(angles[:, 2::3]), np.sign(want[:, 2::3]))  # knees
    rates, want_rates = np.concatenate([f[1] for f in fast]), np.concatenate([s[1] for s in slow])
    np.testing.assert_allclose(rates, want_rates, rtol=0, atol=1e-9)


def test_batched_inverse_is_the_sequential_one_on_scattered_targets(solo12):
    # consecutive targets far apart: every stretch between anchors is solved again in order
    leg = solo12.legs[0]
    targets = leg.ik.forward(_sample(_solo12_ranges(leg), np.random.default_rng(21), 300))
    reference = _sequential("solo12").legs[0].ik
    np.testing.assert_allclose(leg.ik.inverse(targets), reference.inverse(targets), atol=1e-9)
    warm = np.array([0.1, 0.5, -1.0])
    np.testing.assert_allclose(
        leg.ik.inverse(targets, initial=warm), reference.inverse(targets, initial=warm), atol=1e-9
    )


def test_batched_unreachable_target_names_the_leg_and_time(solo12):
    leg = solo12.legs[1]
    start, end = np.array([-0.2, 0.15, -0.2]), np.array([-0.2, 0.15, -0.3])
    targets = np.linspace(start, end, 600)
    targets[437] = (-0.2, 0.15, -0.6)  # 0.6 m down: out of reach, between two anchors
    times = np.arange(600) * 1e-3
    with pytest.raises(
        gw.UnreachableTargetError, match=r"leg 2 at t = 0\.4370 s: target \[-0\.2, 0\.15, -0\.6\]"
    ):
        leg.ik.inverse(targets, times=times)


def test_solo12_run_is_unchanged_by_the_batched_solver():
    # both solvers stop within 1e-12 m of each target, so their answers differ by
    # about 1e-11 rad; the run carries that into forces as about 1e-9 relative
    # (1.2e-9 in leg 2's peak force): hence the absolute floor of 1e-9 (N, m, s)
    # on the Python stepper: the native one computes both robots' targets in compiled
    # code (the sequential solve, tests/test_native_targets.py), not by these solvers
    scenario = Scenario(robot="solo12", cycles=1, dt=5e-4)  # dt: a shorter Python run
    fast = gw.simulate(scenario, backend="python").summary()
    slow = gw.simulate(scenario, robot=_sequential("solo12"), backend="python").summary()
    assert fast.keys() == slow.keys()
    for key, value in slow.items():
        _assert_close(fast[key], value, key)


def _assert_close(got, want, where):
    if isinstance(want, dict):
        assert got.keys() == want.keys(), where
        for key in want:
            _assert_close(got[key], want[key], f"{where}.{key}")
    elif isinstance(want, list | tuple):
        assert len(got) == len(want), where
        for k, (a, b) in enumerate(zip(got, want, strict=True)):
            _assert_close(a, b, f"{where}[{k}]")
    elif isinstance(want, float):
        assert got == pytest.approx(want, rel=1e-9, abs=1e-9), where
    else:
        assert got == want, where


# --- legs of two joints (Solo8) ------------------------------------------------------


def test_solo8_inverse_reaches_its_plane_batched_as_in_order(solo8):
    leg = solo8.legs[0]
    rng = np.random.default_rng(8)
    path = np.linspace((0.6, -1.4), (1.2, -0.6), 400) + rng.normal(0.0, 1e-3, (400, 2))
    targets = leg.ik.forward(path)  # in the plane by construction
    angles = leg.ik.inverse(targets)
    np.testing.assert_allclose(_pinocchio_positions(solo8, leg, angles), targets, atol=1e-10)
    sequential = _sequential_of(solo8, leg)
    np.testing.assert_allclose(angles, sequential.inverse(targets), rtol=0, atol=1e-9)


def test_solo8_rates_are_the_inverse_s_derivative(solo8):
    # a foot path in the leg's plane: the rates equal the finite differences of the
    # angles the inverse gives along it
    leg = solo8.legs[3]
    t = np.linspace(0.0, 1.0, 2001)
    along = leg.ik.forward(leg.ik.seed)
    path = along + np.stack((0.03 * np.sin(2 * t), 0 * t, 0.02 * t**2), axis=1)
    velocity = np.stack((0.06 * np.cos(2 * t), 0 * t, 0.04 * t), axis=1)
    angles = leg.ik.inverse(path)
    rates = leg.ik.joint_velocities(angles, velocity)
    np.testing.assert_allclose(rates[1:-1], np.gradient(angles, t, axis=0)[1:-1], atol=1e-5)
    sequential = _sequential_of(solo8, leg)
    np.testing.assert_allclose(sequential.joint_velocities(angles, velocity), rates, atol=1e-10)


def test_solo8_walks_one_cycle_holding(solo8):
    result = gw.simulate(Scenario(urdf=str(solo8.urdf_path), cycles=1), robot=solo8)
    s = result.summary()
    assert not any(s["detached"]) and not any(s["missed"]) and s["goal_reached"]
    assert result.q_desired.shape[1] == 8


def _sequential_of(robot, leg):
    """A sequential (Pinocchio-per-sample) solver of ``leg``."""
    return NumericLegIK(
        robot.model,
        leg.number,
        leg.joint_ids,
        leg.gripper_frame_id,
        seed=leg.ik.seed,
        vectorised=False,
    )


# --- legs of four joints: the posture nearest the seed ----------------------------------


def four_joint_robot(folder=None):
    """A made-up quadruped of four joints a leg (abduction and three pitch joints),
    its legs found in its tree, standing along its diagonals, its legs' seeds bent."""
    import dataclasses
    import tempfile
    import warnings
    from pathlib import Path

    from test_leg_finder import quadruped_urdf

    from gripwalk.model.leg_finder import find_legs
    from gripwalk.model.legs import NominalStance

    urdf = Path(folder or tempfile.mkdtemp()) / "four.urdf"
    urdf.write_text(quadruped_urdf(joints=4, seed=4)[0])
    stance = NominalStance(base_height=0.28, gripper_distance=0.3)
    mapping = dataclasses.replace(find_legs(urdf), stance=stance, has_stance=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot(urdf, mapping)
    for leg in robot.legs:  # a bent seed: knee and ankle folded
        leg.ik.seed = np.array([0.0, 0.5, 0.6, -0.4])
    return robot


@pytest.fixture(scope="module")
def four_joints(tmp_path_factory):
    return four_joint_robot(tmp_path_factory.mktemp("four"))


def _kkt_gap(ik, angles):
    """The part of (seed - q) in the Jacobian's null space (0 at the nearest posture)."""
    jac = ik.jacobian(angles)
    pull = ik.seed - angles
    return pull - jac.T @ np.linalg.lstsq(jac.T, pull, rcond=None)[0]


def test_four_joint_inverse_is_the_posture_nearest_the_seed(four_joints):
    leg = four_joints.legs[0]
    assert leg.ik.n_joints == 4
    rng = np.random.default_rng(2)
    postures = leg.ik.seed + rng.uniform(-0.3, 0.3, (50, 4))
    targets = leg.ik.forward(postures)
    angles = leg.ik.inverse(targets)
    np.testing.assert_allclose(_pinocchio_positions(four_joints, leg, angles), targets, atol=1e-10)
    for a in angles:
        assert np.abs(_kkt_gap(leg.ik, a)).max() < 1e-8
    # nearer the seed than the postures the targets came from
    assert np.all(
        np.linalg.norm(angles - leg.ik.seed, axis=1)
        <= np.linalg.norm(postures - leg.ik.seed, axis=1) + 1e-9
    )
    sequential = _sequential_of(four_joints, leg)
    np.testing.assert_allclose(sequential.inverse(targets), angles, rtol=0, atol=1e-8)


def test_four_joint_rates_are_the_posture_s_derivative(four_joints):
    leg = four_joints.legs[2]
    t = np.linspace(0.0, 1.0, 2001)
    foot = leg.ik.forward(leg.ik.seed)
    path = foot + np.stack((0.03 * np.sin(2 * t), 0.01 * t, 0.02 * t**2), axis=1)
    velocity = np.stack((0.06 * np.cos(2 * t), 0.01 + 0 * t, 0.04 * t), axis=1)
    angles = leg.ik.inverse(path)
    rates = leg.ik.joint_velocities(angles, velocity)
    np.testing.assert_allclose(rates[1:-1], np.gradient(angles, t, axis=0)[1:-1], atol=1e-5)
    assert np.abs(rates[:, 3]).max() > 1e-2  # the fourth joint moves with the others
    np.testing.assert_allclose(
        leg.ik.jacobian(angles) @ rates[..., None], velocity[..., None], atol=1e-9
    )


def test_four_joint_quadruped_walks_one_cycle_holding(four_joints):
    scenario = Scenario(urdf=str(four_joints.urdf_path), cycles=1, terrain_roughness=0.0)
    result = gw.simulate(scenario, robot=four_joints)
    s = result.summary()
    assert not any(s["detached"]) and not any(s["missed"]) and s["goal_reached"], s
    assert result.q_desired.shape[1] == 16


def test_four_joint_inverse_leaves_a_maximum_for_the_nearest_posture(four_joints):
    # from this seed, damped least squares lands near a maximum of the distance along
    # the self-motion ([-0.139, 1.998, -2.285, 1.710], 1.977 rad from the seed); the
    # solve goes downhill from it to the nearest posture (1.878 rad from the seed)
    leg = four_joints.legs[0]
    seed = np.array([0.0, 1.0, -1.2, 0.4])
    ik = NumericLegIK(four_joints.model, 1, leg.joint_ids, leg.gripper_frame_id, seed=seed)
    target = np.array([0.26023, 0.21213, -0.24301])
    angles = ik.inverse(target)
    np.testing.assert_allclose(ik.forward(angles), target, atol=1e-11)
    assert np.abs(_kkt_gap(ik, angles)).max() < 1e-8
    assert np.linalg.norm(angles - seed) == pytest.approx(1.878, abs=2e-3)
