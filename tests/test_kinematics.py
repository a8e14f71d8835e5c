"""Analytic leg inverse kinematics (paper Section 3.3) against Pinocchio's kinematics.

Every reference is computed without ``AnalyticLegIK.forward``: gripper positions
by ``pin.framesForwardKinematics`` on the robot model, Jacobians by
``pin.computeFrameJacobian``, joint rates by finite differences of ``inverse``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import gripwalk as gw
from gripwalk.model.kinematics import AnalyticLegIK
from gripwalk.model.robot import default_urdf_path, load_robot

N_SAMPLES = 300
JOINT3_RANGE = np.radians((-135.0, -5.0))  # [rad], away from the straight-leg singularity
POSITION_TOL = 1e-10  # [m]
ANGLE_TOL = 1e-9  # [rad]
JACOBIAN_TOL = 1e-10  # [m/rad]


def sample_angles(leg, rng: np.random.Generator, n: int = N_SAMPLES) -> np.ndarray:
    """Joint angles (n, 3) uniform within the leg's limits, joint 3 in [-135, -5] deg."""
    lower, upper = leg.ik.lower.copy(), leg.ik.upper.copy()
    lower[2], upper[2] = JOINT3_RANGE
    return rng.uniform(lower, upper, size=(n, 3))


def random_base_pose(rng: np.random.Generator) -> np.ndarray:
    """Free-flyer part of q (7,): a position near the origin and a random attitude."""
    quaternion = rng.normal(size=4)
    return np.concatenate((rng.uniform(-0.5, 0.5, 3), quaternion / np.linalg.norm(quaternion)))


def pinocchio_gripper(robot, leg, base: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """World gripper position [m] by Pinocchio FK, the other legs at their neutral angles."""
    q = pin.neutral(robot.model)
    q[:7] = base
    q[leg.q_index] = angles
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[leg.gripper_frame_id].translation.copy()


def base_transform(base: np.ndarray) -> pin.SE3:
    """The base-to-world transform of a free-flyer configuration (7,)."""
    return pin.XYZQUATToSE3(base)


IDENTITY_BASE = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize("leg_number", [1, 2, 3, 4])
@pytest.mark.parametrize("pose", ["identity", "random"])
def test_ik_then_pinocchio_fk_returns_the_target(robot, leg_number, pose):
    leg = robot.legs[leg_number - 1]
    rng = np.random.default_rng(100 + leg_number)
    angles = sample_angles(leg, rng)
    for i, original in enumerate(angles):
        base = IDENTITY_BASE if pose == "identity" else random_base_pose(rng)
        transform_base_to_world = base_transform(base)
        target_world = pinocchio_gripper(robot, leg, base, original)
        target_base = transform_base_to_world.actInv(target_world)
        solved = leg.ik.inverse(target_base)
        reached_world = pinocchio_gripper(robot, leg, base, solved)
        error = np.linalg.norm(reached_world - target_world)
        assert error < POSITION_TOL, (
            f"leg {leg_number}, {pose} base, sample {i}: angles {original.tolist()} -> "
            f"IK {solved.tolist()}, position error {error:.3e} m"
        )


@pytest.mark.parametrize("leg_number", [1, 2, 3, 4])
def test_ik_recovers_the_knee_up_angles(robot, leg_number):
    """Joint 3 negative (knee up) and the gripper ahead of joint 1: a unique solution."""
    leg = robot.legs[leg_number - 1]
    rng = np.random.default_rng(200 + leg_number)
    angles = sample_angles(leg, rng, 2 * N_SAMPLES)
    l1, l2, l3 = leg.ik.lengths
    ahead = l1 + l2 * np.cos(angles[:, 1]) + l3 * np.cos(angles[:, 1] + angles[:, 2])
    angles = angles[ahead > 1e-3]  # behind joint 1, the IK takes the other yaw branch
    assert len(angles) > N_SAMPLES // 2
    targets_base = np.array([pinocchio_gripper(robot, leg, IDENTITY_BASE, a) for a in angles])
    solved = leg.ik.inverse(targets_base)  # vectorised over all samples at once
    assert solved.shape == angles.shape
    assert np.all(solved[:, 2] < 0.0)
    worst = int(np.argmax(np.abs(solved - angles).max(axis=1)))
    np.testing.assert_allclose(
        solved,
        angles,
        rtol=0,
        atol=ANGLE_TOL,
        err_msg=f"leg {leg_number}: worst sample {angles[worst].tolist()}",
    )


@pytest.mark.parametrize("leg_number", [1, 2, 3, 4])
def test_analytic_forward_matches_pinocchio(robot, leg_number):
    leg = robot.legs[leg_number - 1]
    angles = sample_angles(leg, np.random.default_rng(300 + leg_number), 50)
    expected = np.array([pinocchio_gripper(robot, leg, IDENTITY_BASE, a) for a in angles])
    np.testing.assert_allclose(leg.ik.forward(angles), expected, rtol=0, atol=POSITION_TOL)


@pytest.mark.parametrize("leg_number", [1, 2, 3, 4])
def test_jacobian_matches_pinocchio_frame_jacobian(robot, leg_number):
    leg = robot.legs[leg_number - 1]
    model = robot.model
    data = model.createData()
    angles = sample_angles(leg, np.random.default_rng(400 + leg_number), 50)
    analytic = leg.ik.jacobian(angles)
    assert analytic.shape == (len(angles), 3, 3)
    for i, a in enumerate(angles):
        q = pin.neutral(model)  # base at identity: base frame = world frame
        q[leg.q_index] = a
        frame_jacobian = pin.computeFrameJacobian(
            model, data, q, leg.gripper_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        expected = frame_jacobian[:3, leg.v_index]
        np.testing.assert_allclose(
            analytic[i],
            expected,
            rtol=0,
            atol=JACOBIAN_TOL,
            err_msg=f"leg {leg_number}, angles {a.tolist()}",
        )


@pytest.mark.parametrize("leg_number", [1, 2, 3, 4])
def test_joint_velocities_match_finite_differences_of_inverse(robot, leg_number):
    leg = robot.legs[leg_number - 1]
    rng = np.random.default_rng(500 + leg_number)
    angles = sample_angles(leg, rng, 40)
    positions = leg.ik.forward(angles)
    velocities_base = rng.normal(scale=0.05, size=positions.shape)  # [m/s]
    h = 1e-6  # [s]
    forward = leg.ik.inverse(positions + h * velocities_base)
    backward = leg.ik.inverse(positions - h * velocities_base)
    finite_difference = (forward - backward) / (2 * h)
    rates = leg.ik.joint_velocities(leg.ik.inverse(positions), velocities_base)
    assert rates.shape == angles.shape
    np.testing.assert_allclose(rates, finite_difference, rtol=1e-5, atol=1e-7)


def test_unreachable_target_names_leg_time_target_and_reach(robot):
    leg = robot.legs[2]
    low, high = leg.ik.reach
    assert (low, high) == pytest.approx((0.126 - 0.0572, 0.126 + 0.0572), abs=1e-12)
    reachable = leg.ik.forward(np.array([0.1, 0.3, -1.2]))
    far = leg.ik.hip_position_base + np.array([0.0, 0.0, -0.5])  # 0.5 m below joint 1
    targets = np.array([reachable, reachable, far, reachable])
    times = np.array([0.0, 0.25, 1.25, 1.5])
    with pytest.raises(
        gw.UnreachableTargetError,
        match=(
            r"leg 3 at t = 1\.2500 s: target \[-0\.054, -0\.054, -0\.5\] m \(base frame\) is "
            r"out of reach: .* the leg reaches \[0\.0688, 0\.1832\] m"
        ),
    ):
        leg.ik.inverse(targets, times=times)


def test_unreachable_target_without_times(robot):
    leg = robot.legs[0]
    with pytest.raises(gw.UnreachableTargetError, match=r"^leg 1: target \[.*\] m .*reaches"):
        leg.ik.inverse(leg.ik.hip_position_base + np.array([0.5, 0.5, 0.0]))
    with pytest.raises(gw.UnreachableTargetError, match=r"leg 1: target"):
        leg.ik.inverse(leg.ik.hip_position_base + np.array([0.0, 0.0, 0.1]))  # above joint 1


def test_unreachable_single_target_names_the_time(robot):
    leg = robot.legs[0]
    with pytest.raises(gw.UnreachableTargetError, match=r"at t = 0\.5000 s"):
        leg.ik.inverse(leg.ik.hip_position_base + np.array([0.5, 0.5, 0.0]), times=0.5)


def test_unreachable_target_in_a_2d_batch(robot):
    leg = robot.legs[0]
    targets = np.tile(leg.ik.forward(np.array([0.0, 0.3, -1.2])), (2, 2, 1))
    targets[1, 0] = [1.0, 1.0, 1.0]
    with pytest.raises(gw.UnreachableTargetError, match=r"target \[1\.0, 1\.0, 1\.0\] m"):
        leg.ik.inverse(targets, times=np.zeros((2, 2)))


def _leg_ids(model: pin.Model, number: int) -> tuple[tuple[int, int, int], int]:
    joints = tuple(int(model.getJointId(f"leg{number}_joint{k}")) for k in (1, 2, 3))
    return joints, int(model.getFrameId(f"gripper_{number}"))


def test_from_model_reads_the_paper_leg(robot):
    joints, frame = _leg_ids(robot.model, 1)
    ik = AnalyticLegIK.from_model(robot.model, 1, joints, frame)
    assert ik.lengths == pytest.approx((0.0296, 0.0572, 0.1260), abs=1e-12)  # Table 1
    assert ik.hip_yaw == pytest.approx(np.pi / 4, abs=1e-9)
    np.testing.assert_allclose(ik.hip_position_base, [0.054, 0.054, 0.0], atol=1e-12)


def test_from_model_rejects_a_joint_offset_off_the_leg_axis(robot):
    model = pin.Model(robot.model)
    joints, frame = _leg_ids(model, 2)
    placement = model.jointPlacements[joints[2]]
    model.jointPlacements[joints[2]] = pin.SE3(
        placement.rotation, placement.translation + np.array([0.0, 0.01, 0.0])
    )
    with pytest.raises(gw.ModelError, match=r"leg 2 .*insect layout.*joint 3 is not offset"):
        AnalyticLegIK.from_model(model, 2, joints, frame)


def test_from_model_rejects_a_gripper_on_another_joint(robot):
    joints, frame = _leg_ids(robot.model, 4)
    with pytest.raises(gw.ModelError, match=r"leg 4 .*gripper frame is not attached to joint 3"):
        AnalyticLegIK.from_model(robot.model, 4, (joints[0], joints[1], joints[1]), frame)


def test_from_model_rejects_a_urdf_leg_with_another_joint_axis(tmp_path):
    text = default_urdf_path().read_text(encoding="utf-8")
    start = text.index('<joint name="leg1_joint2"')
    end = text.index("</joint>", start)
    block = text[start:end]
    assert '<axis xyz="0 -1 0"/>' in block
    changed = (
        text[:start] + block.replace('<axis xyz="0 -1 0"/>', '<axis xyz="1 0 0"/>') + text[end:]
    )
    urdf = tmp_path / "other_leg.urdf"
    urdf.write_text(changed, encoding="utf-8")
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    joints, frame = _leg_ids(model, 1)
    with pytest.raises(gw.ModelError, match=r"^leg 1 .*insect layout.*joint 2 axis is"):
        AnalyticLegIK.from_model(model, 1, joints, frame)
    joints, frame = _leg_ids(model, 2)  # the other legs are unchanged
    assert AnalyticLegIK.from_model(model, 2, joints, frame).leg == 2
    with pytest.raises(gw.ModelError, match=r"other_leg\.urdf: leg 1 .*insect layout"):
        load_robot(urdf, ik="analytic")
