"""Inverse kinematics of the legs (paper Section 3.3).

The paper's leg has the "insect" layout: joint 1 about the vertical axis at a
base corner, joints 2 and 3 about the horizontal axis perpendicular to the leg
(positive when lifting), links along the leg. For that layout the inverse
kinematics is closed-form (:class:`AnalyticLegIK`), vectorised over many
targets so that a whole walk is solved before the simulation loop. Desired
joint velocities come from the analytic leg Jacobian, never from differences.

Any other three-joint leg of a URDF gets
:class:`~gripwalk.model.numeric_ik.NumericLegIK`: damped least
squares on Pinocchio's frame Jacobian of the leg alone (the rest of the robot
locked, the base at the identity), warm-started from the previous solution;
its kinematics and a whole trajectory's solve are vectorised in numpy (the
chain's joint placements and axes read once from the leg's Pinocchio model).
Both solvers share one interface (:data:`LegIK`): ``inverse``, ``forward``,
``jacobian``, ``joint_velocities``, ``lower``, ``upper``, ``reach``, ``lengths``.

All positions here are in the base frame unless a name says otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripwalk import moved
from gripwalk.errors import ModelError, UnreachableTargetError
from gripwalk.lazy import lazy_module
from gripwalk.model.frames import joint_axis
from gripwalk.model.numeric_ik import NumericLegIK

pin = lazy_module("pinocchio")

_AXIS_TOL = 1e-9


@dataclass(frozen=True)
class AnalyticLegIK:
    """Closed-form inverse kinematics of one insect-layout leg.

    Attributes:
        leg: leg number (1..4).
        hip_position_base: position of joint 1 in the base frame [m].
        hip_yaw: yaw of the leg frame in the base frame [rad].
        lengths: link lengths (l1, l2, l3) [m]: joint 1 to 2, 2 to 3, 3 to gripper.
        lower, upper: joint limits [rad] (3 each).
    """

    leg: int
    hip_position_base: np.ndarray
    hip_yaw: float
    lengths: tuple[float, float, float]
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_model(
        cls, model: pin.Model, leg: int, joint_ids: tuple[int, ...], gripper_frame_id: int
    ) -> AnalyticLegIK:
        """Read the leg's geometry from a Pinocchio model and check its layout.

        Raises:
            ModelError: the leg does not have the insect layout this solver assumes
                (three joints among them).
        """
        if len(joint_ids) != 3:
            raise ModelError(
                f"leg {leg} does not have the insect layout of the analytic IK: it has "
                f"{len(joint_ids)} joints, the layout 3"
            )
        j1, j2, j3 = joint_ids
        hip = model.jointPlacements[j1]
        p2 = model.jointPlacements[j2]
        p3 = model.jointPlacements[j3]
        frame = model.frames[gripper_frame_id]
        problems = []
        if frame.parentJoint != j3:
            problems.append("the gripper frame is not attached to joint 3")
        for name, placement in (("joint 2", p2), ("joint 3", p3), ("gripper", frame.placement)):
            if not np.allclose(placement.rotation, np.eye(3), atol=_AXIS_TOL) or not np.allclose(
                placement.translation[1:], 0.0, atol=_AXIS_TOL
            ):
                problems.append(f"{name} is not offset along the leg's x axis")
        if not np.allclose(hip.rotation[:, 2], (0, 0, 1), atol=_AXIS_TOL):
            problems.append("joint 1 is not placed upright")
        axes = [joint_axis(model, j) for j in joint_ids]
        expected = [(0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (0.0, -1.0, 0.0)]
        for index, (axis, want) in enumerate(zip(axes, expected, strict=True), start=1):
            if axis is None or not np.allclose(axis, want, atol=_AXIS_TOL):
                problems.append(f"joint {index} axis is {axis}, expected {want}")
        if problems:
            raise ModelError(
                f"leg {leg} does not have the insect layout of the analytic IK: "
                + "; ".join(problems)
            )
        yaw = float(np.arctan2(hip.rotation[1, 0], hip.rotation[0, 0]))
        lengths = (
            float(p2.translation[0]),
            float(p3.translation[0]),
            float(frame.placement.translation[0]),
        )
        idx = [model.joints[j].idx_q for j in joint_ids]
        return cls(
            leg=leg,
            hip_position_base=np.array(hip.translation, dtype=float),
            hip_yaw=yaw,
            lengths=lengths,
            lower=np.array(model.lowerPositionLimit[idx], dtype=float),
            upper=np.array(model.upperPositionLimit[idx], dtype=float),
        )

    @property
    def reach(self) -> tuple[float, float]:
        """Smallest and largest distance from joint 2 to the gripper [m]."""
        _, l2, l3 = self.lengths
        return abs(l2 - l3), l2 + l3

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Gripper position in the base frame [m] for joint angles (..., 3) [rad]."""
        angles = np.asarray(angles, dtype=float)
        l1, l2, l3 = self.lengths
        t1, t2, t3 = angles[..., 0], angles[..., 1], angles[..., 2]
        radial = l1 + l2 * np.cos(t2) + l3 * np.cos(t2 + t3)
        up = l2 * np.sin(t2) + l3 * np.sin(t2 + t3)
        yaw = self.hip_yaw + t1
        return self.hip_position_base + np.stack(
            (radial * np.cos(yaw), radial * np.sin(yaw), up), axis=-1
        )

    def jacobian(self, angles: np.ndarray) -> np.ndarray:
        """d(gripper position in base frame)/d(angles), shape (..., 3, 3)."""
        angles = np.asarray(angles, dtype=float)
        l1, l2, l3 = self.lengths
        t1, t2, t3 = angles[..., 0], angles[..., 1], angles[..., 2]
        radial = l1 + l2 * np.cos(t2) + l3 * np.cos(t2 + t3)
        d_radial_2 = -l2 * np.sin(t2) - l3 * np.sin(t2 + t3)
        d_radial_3 = -l3 * np.sin(t2 + t3)
        d_up_2 = l2 * np.cos(t2) + l3 * np.cos(t2 + t3)
        d_up_3 = l3 * np.cos(t2 + t3)
        c, s = np.cos(self.hip_yaw + t1), np.sin(self.hip_yaw + t1)
        jac = np.zeros(angles.shape[:-1] + (3, 3))
        jac[..., 0, 0], jac[..., 1, 0] = -radial * s, radial * c
        jac[..., 0, 1], jac[..., 1, 1], jac[..., 2, 1] = d_radial_2 * c, d_radial_2 * s, d_up_2
        jac[..., 0, 2], jac[..., 1, 2], jac[..., 2, 2] = d_radial_3 * c, d_radial_3 * s, d_up_3
        return jac

    def inverse(self, targets_base: np.ndarray, times: np.ndarray | None = None) -> np.ndarray:
        """Joint angles (..., 3) [rad] that put the gripper at ``targets_base`` (..., 3) [m].

        The knee-up branch is taken (joint 3 negative), as on the paper's robot.

        Raises:
            UnreachableTargetError: a target is out of reach; the message names the
                leg, the time (when ``times`` is given), the target and the reach.
        """
        targets = np.asarray(targets_base, dtype=float)
        rel = targets - self.hip_position_base
        l1, l2, l3 = self.lengths
        horizontal = np.hypot(rel[..., 0], rel[..., 1])
        radial = horizontal - l1
        up = rel[..., 2]
        dist_sq = radial**2 + up**2
        cos3 = (dist_sq - l2**2 - l3**2) / (2.0 * l2 * l3)
        low, high = self.reach
        bad = (np.abs(cos3) > 1.0 + 1e-12) | (horizontal < 1e-9) | ~np.isfinite(cos3)
        if np.any(bad):
            self._raise_unreachable(targets, np.sqrt(dist_sq), bad, times, low, high)
        t3 = -np.arccos(np.clip(cos3, -1.0, 1.0))
        t2 = np.arctan2(up, radial) - np.arctan2(l3 * np.sin(t3), l2 + l3 * np.cos(t3))
        t1 = _wrap(np.arctan2(rel[..., 1], rel[..., 0]) - self.hip_yaw)
        return np.stack((t1, t2, t3), axis=-1)

    def joint_velocities(self, angles: np.ndarray, velocities_base: np.ndarray) -> np.ndarray:
        """Joint velocities (..., 3) [rad/s] for gripper velocities in the base frame [m/s]."""
        return np.linalg.solve(self.jacobian(angles), np.asarray(velocities_base)[..., None])[
            ..., 0
        ]

    def _raise_unreachable(self, targets, dist, bad, times, low, high) -> None:
        i = int(np.flatnonzero(np.ravel(bad))[0])
        target = np.reshape(targets, (-1, 3))[i]
        distance = float(np.ravel(dist)[i])
        when = ""
        if times is not None:
            time = np.ravel(np.broadcast_to(np.asarray(times, dtype=float), np.shape(bad)))[i]
            when = f" at t = {float(time):.4f} s"
        raise UnreachableTargetError(
            f"leg {self.leg}{when}: target {np.round(target, 5).tolist()} m (base frame) is "
            f"out of reach: distance from joint 2 is {distance:.4f} m, the leg reaches "
            f"[{low:.4f}, {high:.4f}] m"
        )


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


#: Either solver: what a :class:`~gripwalk.model.robot.Leg` holds as ``ik``.
LegIK = AnalyticLegIK | NumericLegIK


def __getattr__(name: str) -> object:
    # the model's frame helpers, in gripwalk.model.frames since 0.2 (gripwalk.moved)
    return moved.moved_name(__name__, name)
