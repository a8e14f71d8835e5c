"""Inverse kinematics of the legs (paper Section 3.3).

The paper's leg has the "insect" layout: joint 1 about the vertical axis at a
base corner, joints 2 and 3 about the horizontal axis perpendicular to the leg
(positive when lifting), links along the leg. For that layout the inverse
kinematics is closed-form (:class:`AnalyticLegIK`), vectorised over many
targets so that a whole walk is solved before the simulation loop. Desired
joint velocities come from the analytic leg Jacobian, never from differences.

Any other three-joint leg of a URDF gets :class:`NumericLegIK`: damped least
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

from gripwalk.errors import ModelError, UnreachableTargetError
from gripwalk.lazy import lazy_module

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
        cls, model: pin.Model, leg: int, joint_ids: tuple[int, int, int], gripper_frame_id: int
    ) -> AnalyticLegIK:
        """Read the leg's geometry from a Pinocchio model and check its layout.

        Raises:
            ModelError: the leg does not have the insect layout this solver assumes.
        """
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
        axes = [_joint_axis(model, j) for j in joint_ids]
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


@dataclass(frozen=True)
class _LegChain:
    """The leg alone as a 3-dof Pinocchio model, its frame and its q order."""

    model: pin.Model
    data: pin.Data
    frame_id: int
    joint_ids: tuple[int, int, int]  # leg joints 1, 2, 3 in the reduced model
    q_order: np.ndarray  # their q indices
    v_order: np.ndarray  # their v indices


class NumericLegIK:
    """Numeric inverse kinematics of any three-joint leg (damped least squares).

    The leg is cut out of the robot's model (every other joint, the free flyer
    included, locked at its neutral value, so the base sits at the identity and
    positions are in the base frame). Each target is solved by damped least
    squares (Levenberg-Marquardt with a damping that vanishes with the
    residual, so the last iterations are Gauss-Newton) until the position
    residual is below ``tolerance``. Like the analytic solver it does not
    enforce the joint limits (the plan may graze them), but a warm-started
    answer more than 0.05 rad beyond them is solved again from the seed. A
    vectorised call solves the targets in order, each warm-started from the
    previous solution (the first from ``initial``, else the seed), so a
    trajectory stays on the seed's branch (knee up or down); the result depends
    only on the arguments. Not thread-safe: each instance owns one Pinocchio data.

    Vectorised (the default, when the leg's joints are revolute or prismatic
    and form one chain), the kinematics is numpy over all samples
    (:class:`_ChainGeometry`) and ``inverse`` gives the sequential answers
    (within ``tolerance``) without solving each target in turn: every
    ``_ANCHOR_STRIDE``-th target is solved in order as above, each from the
    previous one; the targets between two of them start from the interpolation
    of their solutions and are iterated together; a stretch between two such
    targets where one does not converge, leaves the limits by more than the
    slack or jumps more than ``_JUMP`` from its neighbour (another branch) is
    solved again in order, as the sequential solver does.

    Args:
        model: the robot's Pinocchio model.
        leg: leg number (1..4), for messages.
        joint_ids: the leg's three joint ids, from the body outwards.
        gripper_frame_id: the gripper frame's id in ``model``.
        seed: initial guess [rad] (3,), which picks the branch (knee up or down);
            the middle of the joint limits (clipped to [-pi, pi]) if None.
        tolerance: position residual at which a solve stops [m].
        max_iterations: iterations per target before it counts as unreachable.
        vectorised: numpy kinematics and the batched solve (True), or Pinocchio
            per sample and the sequential solve (False: the reference).

    Attributes:
        lower, upper: joint limits [rad] (3 each).
        seed: the initial guess [rad].
        vectorised: as the argument; True has no effect when the chain is not
            one of revolute and prismatic joints (``geometry`` is None).
        geometry: the chain's numpy kinematics, or None.
    """

    def __init__(
        self,
        model: pin.Model,
        leg: int,
        joint_ids: tuple[int, int, int],
        gripper_frame_id: int,
        seed: np.ndarray | None = None,
        tolerance: float = 1e-12,
        max_iterations: int = 200,
        vectorised: bool = True,
    ) -> None:
        self.leg = int(leg)
        self.vectorised = bool(vectorised)
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        ids = [int(j) for j in joint_ids]
        idx = [model.joints[j].idx_q for j in ids]
        self.lower = np.array(model.lowerPositionLimit[idx], dtype=float)
        self.upper = np.array(model.upperPositionLimit[idx], dtype=float)
        keep = set(ids)
        lock = [j for j in range(1, model.njoints) if j not in keep]
        unique = unique_frame_names(model)
        reduced = pin.buildReducedModel(unique, lock, pin.neutral(model))
        frame = unique.frames[gripper_frame_id]
        if not reduced.existFrame(frame.name):
            raise ModelError(f"leg {leg}: gripper frame {frame.name} lost in the leg's model")
        names = [model.names[j] for j in ids]
        reduced_ids = [reduced.getJointId(name) for name in names]
        self._chain = _LegChain(
            model=reduced,
            data=reduced.createData(),
            frame_id=int(reduced.getFrameId(frame.name)),
            joint_ids=tuple(int(j) for j in reduced_ids),
            q_order=np.array([reduced.joints[j].idx_q for j in reduced_ids]),
            v_order=np.array([reduced.joints[j].idx_v for j in reduced_ids]),
        )
        if seed is None:
            seed = 0.5 * (np.clip(self.lower, -np.pi, np.pi) + np.clip(self.upper, -np.pi, np.pi))
        self.seed = np.asarray(seed, dtype=float).reshape(3).copy()
        self._q = np.zeros(reduced.nq)
        self._revolute = np.array([_joint_axis(model, j) is not None for j in ids], dtype=float)
        self._last = None  # the last batched inverse's (answers, Jacobians)
        self.geometry = _ChainGeometry.from_model(
            reduced, self._chain.joint_ids, self._chain.frame_id
        )
        self.lengths = self._segment_lengths()
        self._reach = self._joint3_reach()

    # --- kinematics -------------------------------------------------------------
    @property
    def reach(self) -> tuple[float, float]:
        """Smallest and largest distance from joint 2 to the gripper over joint 3's range [m]."""
        return self._reach

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Gripper position in the base frame [m] for joint angles (..., 3) [rad]."""
        angles = np.asarray(angles, dtype=float)
        if self._fast:
            return self.geometry.forward(angles.reshape(-1, 3)).reshape(angles.shape)
        flat = angles.reshape(-1, 3)
        out = np.empty_like(flat)
        chain = self._chain
        for i, a in enumerate(flat):
            self._set(a)
            pin.forwardKinematics(chain.model, chain.data, self._q)
            out[i] = pin.updateFramePlacement(chain.model, chain.data, chain.frame_id).translation
        return out.reshape(angles.shape)

    def jacobian(self, angles: np.ndarray) -> np.ndarray:
        """d(gripper position in base frame)/d(angles), shape (..., 3, 3).

        Pinocchio's frame Jacobian in LOCAL_WORLD_ALIGNED (base at the identity,
        so world-aligned is base-aligned), linear rows, the leg's columns.
        """
        angles = np.asarray(angles, dtype=float)
        if self._fast:
            jac = self.geometry.jacobian(angles.reshape(-1, 3))
            return jac.reshape(angles.shape[:-1] + (3, 3))
        flat = angles.reshape(-1, 3)
        out = np.empty((flat.shape[0], 3, 3))
        for i, a in enumerate(flat):
            out[i] = self._position_and_jacobian(a)[1]
        return out.reshape(angles.shape[:-1] + (3, 3))

    def joint_velocities(self, angles: np.ndarray, velocities_base: np.ndarray) -> np.ndarray:
        """Joint velocities (..., 3) [rad/s] for gripper velocities in the base frame [m/s]."""
        if self._fast:
            angles = np.asarray(angles, dtype=float)
            velocities = np.asarray(velocities_base, dtype=float)
            shape = np.broadcast_shapes(angles.shape, velocities.shape)
            q = np.broadcast_to(angles, shape).reshape(-1, 3)
            rhs = np.broadcast_to(velocities, shape).reshape(-1, 3).T
            last = self._last
            if last is not None and last[0].shape == q.shape and np.array_equal(last[0], q):
                jac = last[1]  # the last inverse's answers: its Jacobians are at hand
            else:
                jac = self.geometry.kinematics_t(np.ascontiguousarray(q.T))[1]
            return _solve3(jac, rhs).T.reshape(shape)
        return np.linalg.solve(self.jacobian(angles), np.asarray(velocities_base)[..., None])[
            ..., 0
        ]

    def inverse(
        self,
        targets_base: np.ndarray,
        times: np.ndarray | None = None,
        initial: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint angles (..., 3) [rad] that put the gripper at ``targets_base`` (..., 3) [m].

        Args:
            targets_base: gripper positions in the base frame [m].
            times: the targets' times [s], for error messages only.
            initial: warm start of the first target [rad] (3,); the seed if None.

        Raises:
            UnreachableTargetError: a target is not reached to ``tolerance``
                (out of reach, or at a singularity); the message names the leg, the time
                (when ``times`` is given), the target and the residual.
        """
        targets = np.asarray(targets_base, dtype=float)
        flat = targets.reshape(-1, 3)
        guess = self.seed if initial is None else np.asarray(initial, dtype=float).reshape(3)
        if self._fast and flat.shape[0] >= _MIN_BATCH:
            out = self._inverse_batched(flat, guess, times)
        else:
            out = np.empty_like(flat)
            self._inverse_in_order(flat, guess, times, out, 0, flat.shape[0])
        return out.reshape(targets.shape)

    # --- internals --------------------------------------------------------------
    @property
    def _fast(self) -> bool:
        return self.vectorised and self.geometry is not None

    def _solve_warm(
        self, target: np.ndarray, guess: np.ndarray, from_seed: bool, step_first: bool = False
    ) -> tuple[np.ndarray, float, bool]:
        """One target from ``guess``, again from the seed when that fails or leaves the
        limits (``step_first``: :meth:`_solve`'s, for the guess)."""
        angles, residual, ok = self._solve(target, guess, step_first)
        if (not ok or self._violation(angles) > _LIMIT_SLACK) and not from_seed:
            # lost from the warm start, or wandered onto a branch beyond the
            # limits: start again from the seed, keep the better answer
            retry = self._solve(target, self.seed)
            if retry[2] and (not ok or self._violation(retry[0]) < self._violation(angles)):
                angles, residual, ok = retry
        return angles, residual, ok

    def _inverse_in_order(self, flat, guess, times, out, start, stop) -> None:
        """The sequential solve of targets ``start:stop`` into ``out``, the first from
        ``guess``, the second from the first's answer, each later one from the last two
        answers extrapolated (``2 a[i-1] - a[i-2]``: along a finely sampled path that
        start is a step's square closer than the last answer, one Newton iteration
        fewer) when they differ by less than ``_EXTRAPOLATE_BELOW`` in every joint, else
        from the last answer."""
        from_seed = guess is self.seed
        previous = None
        for i in range(start, stop):
            # along a finely sampled path only (scattered targets start from the last
            # answer, as a path's first two do)
            smooth = previous is not None and np.max(np.abs(guess - previous)) < _EXTRAPOLATE_BELOW
            start_at = 2.0 * guess - previous if smooth else guess
            angles, residual, ok = self._solve_warm(flat[i], start_at, from_seed, step_first=smooth)
            if not ok:
                self._raise_unreachable(flat[i], residual, i, times)
            out[i] = angles
            previous = None if i == start else guess
            guess, from_seed = angles, False

    def _inverse_batched(self, flat, guess, times) -> np.ndarray:
        """The sequential solver's answers: anchors in order, the rest together (class doc)."""
        n = flat.shape[0]
        anchors = np.unique(np.r_[np.arange(0, n, _ANCHOR_STRIDE), n - 1])
        out = np.empty_like(flat)
        solved = np.ones(anchors.size, dtype=bool)
        from_seed = guess is self.seed
        previous = None
        for k, i in enumerate(anchors):
            # from the previous anchor's answer, extrapolated along the last two
            start = guess if previous is None else 2.0 * guess - previous
            angles, residual, ok = self._solve_warm(flat[i], start, from_seed)
            if not ok and k == 0:  # the sequential solver's first target exactly
                self._raise_unreachable(flat[i], residual, i, times)
            solved[k] = ok
            if ok:
                out[i] = angles
                previous = None if from_seed or k == 0 else guess
                guess, from_seed = angles, False
            else:
                out[i] = guess  # solved again in order below, which raises
        # target i > 0 belongs to the stretch (anchors[k], anchors[k + 1]]
        owner = np.searchsorted(anchors, np.arange(1, n), side="left") - 1
        inner = np.ones(n, dtype=bool)
        inner[anchors] = False
        k_in = owner[inner[1:]]
        lo, hi = anchors[k_in], anchors[k_in + 1]
        weight = ((np.flatnonzero(inner) - lo) / (hi - lo))[:, None]
        start = out[lo] + weight * (out[hi] - out[lo])
        angles, ok, jac_inner = self._solve_batch(flat[inner], start)
        out[inner] = angles
        good = np.ones(n, dtype=bool)
        good[inner] = ok
        good[anchors] = solved
        good &= np.maximum(self.lower - out, out - self.upper).max(axis=1) <= _LIMIT_SLACK
        good[1:] &= np.abs(np.diff(out, axis=0)).max(axis=1) <= _JUMP
        redo = np.zeros(anchors.size - 1, dtype=bool)
        redo[owner[~good[1:]]] = True
        moved = False
        exact = inner & good  # the batch's Jacobians hold there
        for k in range(anchors.size - 1):
            if not (redo[k] or moved):
                continue
            a, b = anchors[k], anchors[k + 1]
            old = out[b].copy()
            self._inverse_in_order(flat, out[a], times, out, a + 1, b + 1)
            exact[a + 1 : b + 1] = False
            moved = not solved[k + 1] or bool(np.abs(out[b] - old).max() > _ANCHOR_AGREEMENT)
        # keep the Jacobians at the answers for joint_velocities (the rates' solve)
        jac = np.empty((3, 3, n))
        jac[:, :, inner] = jac_inner
        rest = np.flatnonzero(~exact)
        jac[:, :, rest] = self.geometry.kinematics_t(np.ascontiguousarray(out[rest].T))[1]
        self._last = (out.copy(), jac)
        return out

    def _solve_batch(self, targets: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Damped least squares on all targets at once, as :meth:`_solve` does on one.

        Returns the angles (the turn of each revolute joint nearest ``start``),
        whether each converged within ``max_iterations``, and the Jacobians
        (3, 3, N) at the converged ones.
        """
        angles = np.array(start, dtype=float).T  # (3, N): samples last
        jac_out = np.empty((3, 3, angles.shape[1]))
        ok = np.zeros(angles.shape[1], dtype=bool)
        active = np.arange(angles.shape[1])
        q, goal = angles, np.ascontiguousarray(targets.T)
        for _ in range(self.max_iterations):
            position, jac = self.geometry.kinematics_t(q)
            error = goal - position
            residual_sq = (error * error).sum(axis=0)
            done = residual_sq < self.tolerance**2
            if np.any(done):
                angles[:, active[done]] = q[:, done]
                jac_out[:, :, active[done]] = jac[..., done]
                ok[active[done]] = True
                keep = ~done
                active, q, goal = active[keep], q[:, keep], goal[:, keep]
                error, jac, residual_sq = error[:, keep], jac[..., keep], residual_sq[keep]
            if active.size == 0:
                break
            system = (jac[:, None] * jac[None, :]).sum(axis=2)  # J J^T
            damping = residual_sq + _DAMPING_FLOOR
            for i in range(3):
                system[i, i] += damping
            step = (jac * _solve3(system, error)[:, None]).sum(axis=0)  # J^T y
            norm = np.abs(step).max(axis=0)
            big = norm > _MAX_STEP
            if np.any(big):
                step[:, big] *= _MAX_STEP / norm[big]
            q = q + step
        angles[:, active] = q
        angles = angles.T
        turns = np.round((angles - start) / (2.0 * np.pi)) * self._revolute
        return angles - 2.0 * np.pi * turns, ok, jac_out

    def _set(self, angles: np.ndarray) -> None:
        self._q[self._chain.q_order] = angles

    def _position_and_jacobian(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        chain = self._chain
        self._set(angles)
        jac = pin.computeFrameJacobian(
            chain.model, chain.data, self._q, chain.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        position = chain.data.oMf[chain.frame_id].translation.copy()
        return position, jac[:3][:, chain.v_order]

    def _violation(self, angles: np.ndarray) -> float:
        """How far [rad] the angles lie outside the joint limits (0 inside)."""
        return float(np.max(np.maximum(self.lower - angles, angles - self.upper).clip(min=0.0)))

    def _solve(
        self, target: np.ndarray, guess: np.ndarray, step_first: bool = False
    ) -> tuple[np.ndarray, float, bool]:
        """Damped Newton from ``guess`` until the residual is below the tolerance.
        ``step_first``: at least one step, even from a guess within the tolerance (an
        extrapolated guess is not an answer: the step takes it to the answer to
        rounding, so that the extrapolations do not drift within the tolerance)."""
        angles = np.array(guess, dtype=float)
        residual = np.inf
        for iteration in range(self.max_iterations):
            position, jac = self._position_and_jacobian(angles)
            error = target - position
            residual = float(np.sqrt(error @ error))
            if residual < self.tolerance and (iteration > 0 or not step_first):
                # a revolute joint's angle is defined modulo 2 pi: the turn nearest the guess
                turns = np.round((angles - guess) / (2.0 * np.pi)) * self._revolute
                return angles - 2.0 * np.pi * turns, residual, True
            damping = residual**2 + _DAMPING_FLOOR
            step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(3), error)
            norm = float(np.max(np.abs(step)))
            if norm > _MAX_STEP:
                step *= _MAX_STEP / norm
            angles = angles + step
        return angles, residual, False

    def _segment_lengths(self) -> tuple[float, float, float]:
        """Distances joint 1 to 2, 2 to 3, 3 to the gripper [m] (angle-independent)."""
        chain = self._chain
        self._set(self.seed)
        pin.forwardKinematics(chain.model, chain.data, self._q)
        tip = pin.updateFramePlacement(chain.model, chain.data, chain.frame_id).translation
        points = [chain.data.oMi[j].translation.copy() for j in chain.joint_ids] + [tip.copy()]
        a, b, c = (
            float(np.linalg.norm(q - p)) for p, q in zip(points[:-1], points[1:], strict=True)
        )
        return a, b, c

    def _joint3_reach(self) -> tuple[float, float]:
        chain = self._chain
        lo, hi = np.clip(self.lower[2], -np.pi, np.pi), np.clip(self.upper[2], -np.pi, np.pi)
        distances = []
        for t3 in np.linspace(lo, hi, 721):
            self._set(np.array([self.seed[0], self.seed[1], t3]))
            pin.forwardKinematics(chain.model, chain.data, self._q)
            tip = pin.updateFramePlacement(chain.model, chain.data, chain.frame_id).translation
            distances.append(
                float(np.linalg.norm(tip - chain.data.oMi[chain.joint_ids[1]].translation))
            )
        return min(distances), max(distances)

    def _raise_unreachable(self, target, residual, index, times) -> None:
        when = ""
        if times is not None:
            when = f" at t = {float(np.ravel(times)[index]):.4f} s"
        low, high = self.reach
        raise UnreachableTargetError(
            f"leg {self.leg}{when}: target {np.round(target, 5).tolist()} m (base frame) is "
            f"out of reach: the numeric IK stops {residual:.3g} m away after "
            f"{self.max_iterations} iterations (the distance from "
            f"joint 2 reaches [{low:.4f}, {high:.4f}] m)"
        )


class _ChainGeometry:
    """Forward kinematics and Jacobian of a 3-joint chain in numpy, over many samples.

    Read once from the leg's reduced Pinocchio model: each joint's fixed placement
    in its parent joint's frame (``R_k``, ``p_k``), its axis ``a_k`` (unit, in its
    own frame) and kind (revolute or prismatic), and the gripper's position in
    joint 3's frame. A point ``x`` of joint k's frame is ``p_k + R_k Rot(a_k, q) x``
    (revolute, Rodrigues' formula) or ``p_k + R_k (x + q a_k)`` (prismatic) in its
    parent's; the base is joint 1's parent. The Jacobian columns are
    ``w_k x (tip - o_k)`` (revolute) and ``w_k`` (prismatic), with ``o_k`` and ``w_k``
    joint k's origin and axis in the base frame: Pinocchio's LOCAL_WORLD_ALIGNED
    frame Jacobian, linear rows.
    """

    def __init__(self, rotations, translations, axes, revolute, tip) -> None:
        self.translations = [np.asarray(p, dtype=float) for p in translations]
        self.revolute = tuple(bool(r) for r in revolute)
        self.tip = np.asarray(tip, dtype=float)
        self.axes_parent = []  # R_k a_k: joint k's axis in its parent's frame
        self.maps = []  # x -> [R_k x; R_k (a_k x x); R_k a_k (a_k . x)], as one (9, 3) product
        for rotation, axis, rev in zip(rotations, axes, self.revolute, strict=True):
            rotation = np.asarray(rotation, dtype=float)
            axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
            cross = np.array(
                [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
            )
            self.axes_parent.append(rotation @ axis)
            if rev:
                parts = (rotation, rotation @ cross, rotation @ np.outer(axis, axis))
                self.maps.append(np.vstack(parts))
            else:
                self.maps.append(rotation.copy())

    @classmethod
    def from_model(
        cls, model: pin.Model, joint_ids: tuple[int, int, int], frame_id: int
    ) -> _ChainGeometry | None:
        """The geometry of ``model``'s chain, or None when it is not one of
        revolute and prismatic joints from the root to ``frame_id``."""
        parents = (0,) + tuple(joint_ids[:2])
        if any(model.parents[j] != p for j, p in zip(joint_ids, parents, strict=True)):
            return None
        if model.frames[frame_id].parentJoint != joint_ids[2]:
            return None
        motions = [_joint_motion(model, j) for j in joint_ids]
        if any(m is None for m in motions):
            return None
        placements = [model.jointPlacements[j] for j in joint_ids]
        return cls(
            rotations=[m.rotation.copy() for m in placements],
            translations=[m.translation.copy() for m in placements],
            axes=[m[0] for m in motions],
            revolute=[m[1] for m in motions],
            tip=model.frames[frame_id].placement.translation.copy(),
        )

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Gripper positions (N, 3) in the base frame [m] for angles (N, 3) [rad]."""
        return self.kinematics_t(np.ascontiguousarray(np.asarray(angles, dtype=float).T))[0].T

    def jacobian(self, angles: np.ndarray) -> np.ndarray:
        """The Jacobians (N, 3, 3) for angles (N, 3) [rad]."""
        jac = self.kinematics_t(np.ascontiguousarray(np.asarray(angles, dtype=float).T))[1]
        return np.ascontiguousarray(jac.transpose(2, 0, 1))

    def kinematics_t(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gripper positions (3, N) [m] and Jacobians (3, 3, N) (row, column, sample)
        for angles (3, N) [rad]: samples last, so that every operation runs on rows.

        Each Jacobian column is formed in its joint's parent frame, where the axis
        is constant, and carried down with the tip (a rotation keeps cross products).
        """
        n = q.shape[1]
        c, s = np.cos(q), np.sin(q)
        x = self._move(2, np.broadcast_to(self.tip[:, None, None], (3, 1, n)), c, s, q)[:, 0]
        for k in (1, 0):
            # frame k + 1 (joint k + 2's parent): [tip, columns k + 2, ..., 3]
            column = self._column(k + 1, x[:, 0] if x.ndim == 3 else x)
            joined = np.empty((3, 3 - k, n))
            joined[:, 0] = x[:, 0] if x.ndim == 3 else x
            joined[:, 1] = column
            if x.ndim == 3:
                joined[:, 2:] = x[:, 1:]
            x = self._move(k, joined, c, s, q)
        tip = x[:, 0]
        jac = np.empty((3, 3, n))
        jac[:, 0] = self._column(0, tip)
        jac[:, 1] = x[:, 1]
        jac[:, 2] = x[:, 2]
        return tip, jac

    def _column(self, k: int, tip: np.ndarray) -> np.ndarray:
        """Joint k's Jacobian column (3, N) in its parent's frame, the tip (3, N) there."""
        axis = self.axes_parent[k]
        if not self.revolute[k]:
            return np.broadcast_to(axis[:, None], tip.shape)
        r = tip - self.translations[k][:, None]
        return np.stack(
            (
                axis[1] * r[2] - axis[2] * r[1],
                axis[2] * r[0] - axis[0] * r[2],
                axis[0] * r[1] - axis[1] * r[0],
            )
        )

    def _move(self, k, x, c, s, q, points=slice(0, 1)) -> np.ndarray:
        """Vectors x (3, m, N) of joint k's frame in its parent's; ``points`` (the
        slots that are points, the others directions: the tip alone) get the
        translations."""
        m, n = x.shape[1], x.shape[2]
        flat = (self.maps[k] @ x.reshape(3, -1)).reshape(-1, 3, m, n)
        if self.revolute[k]:
            out = flat[0] * c[k] + flat[1] * s[k] + flat[2] * (1.0 - c[k])
        else:
            out = flat[0]
            out[:, points] += self.axes_parent[k][:, None, None] * q[k]
        out[:, points] += self.translations[k][:, None, None]
        return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of the columns of a and b (3, N)."""
    return np.stack(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def _solve3(matrices: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x (3, N) with ``matrices[:, :, n] @ x[:, n] = rhs[:, n]``, matrices (3, 3, N): Cramer's
    rule on rows (``np.linalg.solve`` on (N, 3, 3) costs several times more)."""
    a0, a1, a2 = matrices[:, 0], matrices[:, 1], matrices[:, 2]
    # the inverse's rows are the cross products of the columns, over the determinant
    c0, c1, c2 = _cross(a1, a2), _cross(a2, a0), _cross(a0, a1)
    det = (a0 * c0).sum(axis=0)
    return np.stack(((c0 * rhs).sum(axis=0), (c1 * rhs).sum(axis=0), (c2 * rhs).sum(axis=0))) / det


#: Either solver: what a :class:`~gripwalk.model.robot.Leg` holds as ``ik``.
LegIK = AnalyticLegIK | NumericLegIK

#: Levenberg-Marquardt damping floor [m^2] and largest step per iteration [rad].
_DAMPING_FLOOR = 1e-10
#: The sequential solve extrapolates the last two answers into the next start only
#: while they differ by less than this in every joint [rad] (a walk's targets a step
#: apart move its joints by about 1e-4 rad; scattered targets start from the last).
_EXTRAPOLATE_BELOW = 1e-2
_MAX_STEP = 0.5
#: A warm-started solution this far beyond the joint limits [rad] is solved again
#: from the seed (the plan may graze the limits, as the analytic solver allows).
_LIMIT_SLACK = 0.05
#: The vectorised solve: every this many targets one is solved in order (an
#: anchor); fewer targets than _MIN_BATCH are all solved in order; consecutive
#: answers further apart than _JUMP [rad] (in any joint) may be on another branch
#: than the sequential solver's, and are solved again in order; an anchor moved by
#: more than _ANCHOR_AGREEMENT [rad] when solved again in order spoils the next stretch.
_ANCHOR_STRIDE = 256
_MIN_BATCH = 16
_JUMP = 0.1
_ANCHOR_AGREEMENT = 1e-9


def frame_id(model: pin.Model, name: str) -> int:
    """The id of the frame called ``name``: the one frame of that name, or, where a
    joint or another frame shares it (ANYmal C names links after their joints), the
    link's (BODY) frame; else the first of them.

    Raises:
        ModelError: no frame has that name.
    """
    ids = [i for i, frame in enumerate(model.frames) if frame.name == name]
    if not ids:
        raise ModelError(f"no frame {name!r} in the model {model.name!r}")
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or ids)[0]


def unique_frame_names(model: pin.Model) -> pin.Model:
    """``model`` itself when its frames' names are unique, else a copy whose frames
    sharing a name are renamed ``NAME@TYPE`` (``LF_HAA@body``; joint frames keep
    theirs), the same frames at the same indices: Pinocchio's ``buildReducedModel``
    looks frames up by name and refuses a name several frames share."""
    names = [frame.name for frame in model.frames]
    shared = {name for name in names if names.count(name) > 1}
    if not shared:
        return model
    out = pin.Model(model)
    taken = set(names)
    for i, frame in enumerate(model.frames):
        if frame.name not in shared or frame.type == pin.FrameType.JOINT:
            continue
        new = f"{frame.name}@{str(frame.type).rsplit('.', 1)[-1].lower()}"
        while new in taken:
            new += "'"
        taken.add(new)
        renamed = pin.Frame(frame)
        renamed.name = new
        out.frames[i] = renamed
    return out


def _joint_axis(model: pin.Model, joint_id: int) -> tuple[float, float, float] | None:
    joint = model.joints[joint_id]
    name = joint.shortname()
    simple = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
    if name in simple:
        return tuple(float(a) for a in simple[name])
    if name == "JointModelRevoluteUnaligned":
        return tuple(float(a) for a in joint.extract().axis)
    return None


def _joint_motion(model: pin.Model, joint_id: int) -> tuple[np.ndarray, bool] | None:
    """A joint's axis (its own frame) and whether it is revolute (else prismatic);
    None for any other joint (unbounded revolute, spherical, ...)."""
    axis = _joint_axis(model, joint_id)
    if axis is not None:
        return np.array(axis), True
    joint = model.joints[joint_id]
    name = joint.shortname()
    simple = {"JointModelPX": (1, 0, 0), "JointModelPY": (0, 1, 0), "JointModelPZ": (0, 0, 1)}
    if name in simple:
        return np.array(simple[name], dtype=float), False
    if name == "JointModelPrismaticUnaligned":
        return np.array(joint.extract().axis, dtype=float), False
    return None


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi
