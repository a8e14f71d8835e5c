"""Numeric inverse kinematics of any leg of two, three or four joints (damped least squares).

Any leg that is not the paper's "insect" layout (:class:`~gripwalk.model.kinematics.
AnalyticLegIK`, closed form) gets :class:`NumericLegIK`: damped least squares on
Pinocchio's frame Jacobian of the leg alone (the rest of the robot locked, the base at
the identity), warm-started from the previous solution; its kinematics and a whole
trajectory's solve are vectorised in numpy (:class:`~gripwalk.model.chain.ChainGeometry`,
the chain's joint placements and axes read once from the leg's Pinocchio model).
Both solvers share one interface (:data:`~gripwalk.model.kinematics.LegIK`).

A leg of two joints (hip and knee flexion about parallel axes, as Solo8's) reaches
only the points of its plane: a target is reached when it lies in that plane (to
the tolerance), and the plan puts its feet there (the stance's feet in the legs'
planes, the crawl's base and strides along the base's x axis, the swings in the
vertical plane of their start and end); elsewhere the solve says how far out of
the plane the target is. Its step and rates are the least-squares ones of the two
columns (``(J^T J + d I)^-1 J^T e``: the same step as three joints' ``J^T (J J^T +
d I)^-1 e``, on a 2 x 2 system that stays regular in the plane).

A leg of four joints takes the posture nearest its seed among those that reach the
target (:mod:`gripwalk.model.redundancy`: its step, its stopping rule and its rates).

All positions here are in the base frame unless a name says otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripwalk.errors import ModelError, UnreachableTargetError
from gripwalk.lazy import lazy_module
from gripwalk.model import redundancy
from gripwalk.model.chain import ChainGeometry, solve2, solve3
from gripwalk.model.frames import joint_axis, unique_frame_names
from gripwalk.model.legs import hip_flexion

pin = lazy_module("pinocchio")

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


@dataclass(frozen=True)
class _LegChain:
    """The leg alone as a Pinocchio model of its joints, its frame and its q order."""

    model: pin.Model
    data: pin.Data
    frame_id: int
    joint_ids: tuple[int, ...]  # the leg's joints, body outwards, in the reduced model
    q_order: np.ndarray  # their q indices
    v_order: np.ndarray  # their v indices


class NumericLegIK:
    """Numeric inverse kinematics of any leg of two to four joints (damped least squares).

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
    (:class:`ChainGeometry`) and ``inverse`` gives the sequential answers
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
        joint_ids: the leg's joint ids (two, three or four), from the body outwards.
        gripper_frame_id: the gripper frame's id in ``model``.
        seed: initial guess [rad] (one a joint), which picks the branch (knee up or down);
            the middle of the joint limits (clipped to [-pi, pi]) if None.
        tolerance: position residual at which a solve stops [m].
        max_iterations: iterations per target before it counts as unreachable.
        vectorised: numpy kinematics and the batched solve (True), or Pinocchio
            per sample and the sequential solve (False: the reference).

    Attributes:
        lower, upper: joint limits [rad] (one a joint each).
        seed: the initial guess [rad].
        vectorised: as the argument; True has no effect when the chain is not
            one of revolute and prismatic joints (``geometry`` is None).
        geometry: the chain's numpy kinematics, or None.
    """

    def __init__(
        self,
        model: pin.Model,
        leg: int,
        joint_ids: tuple[int, ...],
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
        self.n_joints = len(ids)
        self.seed = np.asarray(seed, dtype=float).reshape(self.n_joints).copy()
        self._q = np.zeros(reduced.nq)
        self._revolute = np.array([joint_axis(model, j) is not None for j in ids], dtype=float)
        self._last = None  # the last batched inverse's (answers, Jacobians)
        self.geometry = ChainGeometry.from_model(
            reduced, self._chain.joint_ids, self._chain.frame_id
        )
        self.lengths = self._segment_lengths()
        self._reach = self._knee_reach()
        self._plane = self._find_plane()

    # --- kinematics -------------------------------------------------------------
    @property
    def reach(self) -> tuple[float, float]:
        """Smallest and largest distance from the hip's flexion joint (joint 1 of two,
        else joint 2) to the gripper over the ranges of the joints after it [m]."""
        return self._reach

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Gripper position in the base frame [m] (..., 3) for joint angles (..., n) [rad]."""
        angles = np.asarray(angles, dtype=float)
        shape = angles.shape[:-1] + (3,)
        if self._fast:
            return self.geometry.forward(angles.reshape(-1, self.n_joints)).reshape(shape)
        flat = angles.reshape(-1, self.n_joints)
        out = np.empty((flat.shape[0], 3))
        chain = self._chain
        for i, a in enumerate(flat):
            self._set(a)
            pin.forwardKinematics(chain.model, chain.data, self._q)
            out[i] = pin.updateFramePlacement(chain.model, chain.data, chain.frame_id).translation
        return out.reshape(shape)

    def jacobian(self, angles: np.ndarray) -> np.ndarray:
        """d(gripper position in base frame)/d(angles), shape (..., 3, n).

        Pinocchio's frame Jacobian in LOCAL_WORLD_ALIGNED (base at the identity,
        so world-aligned is base-aligned), linear rows, the leg's columns.
        """
        angles = np.asarray(angles, dtype=float)
        n = self.n_joints
        if self._fast:
            jac = self.geometry.jacobian(angles.reshape(-1, n))
            return jac.reshape(angles.shape[:-1] + (3, n))
        flat = angles.reshape(-1, n)
        out = np.empty((flat.shape[0], 3, n))
        for i, a in enumerate(flat):
            out[i] = self._position_and_jacobian(a)[1]
        return out.reshape(angles.shape[:-1] + (3, n))

    def joint_velocities(self, angles: np.ndarray, velocities_base: np.ndarray) -> np.ndarray:
        """Joint velocities (..., n) [rad/s] for gripper velocities (..., 3) in the base
        frame [m/s] (two joints: the least-squares rates, exact for a velocity in the
        leg's plane; four: the derivative of the posture nearest the seed, module doc)."""
        n = self.n_joints
        angles = np.asarray(angles, dtype=float)
        velocities = np.asarray(velocities_base, dtype=float)
        lead = np.broadcast_shapes(angles.shape[:-1], velocities.shape[:-1])
        if n > 3:
            q = np.broadcast_to(angles, lead + (n,)).reshape(-1, n)
            v = np.broadcast_to(velocities, lead + (3,)).reshape(-1, 3)
            return redundancy.rates(self, q, v).reshape(lead + (n,))
        if self._fast:
            q = np.broadcast_to(angles, lead + (n,)).reshape(-1, n)
            rhs = np.broadcast_to(velocities, lead + (3,)).reshape(-1, 3).T
            last = self._last
            if last is not None and last[0].shape == q.shape and np.array_equal(last[0], q):
                jac = last[1]  # the last inverse's answers: its Jacobians are at hand
            else:
                jac = self.geometry.kinematics_t(np.ascontiguousarray(q.T))[1]
            if n == 3:
                return solve3(jac, rhs).T.reshape(lead + (n,))
            return solve2(_normal(jac), _project(jac, rhs)).T.reshape(lead + (n,))
        jac = self.jacobian(angles)
        if n == 3:
            return np.linalg.solve(jac, velocities[..., None])[..., 0]
        jt = np.swapaxes(jac, -1, -2)
        return np.linalg.solve(jt @ jac, jt @ velocities[..., None])[..., 0]

    def inverse(
        self,
        targets_base: np.ndarray,
        times: np.ndarray | None = None,
        initial: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint angles (..., n) [rad] that put the gripper at ``targets_base`` (..., 3) [m].

        Args:
            targets_base: gripper positions in the base frame [m].
            times: the targets' times [s], for error messages only.
            initial: warm start of the first target [rad] (n,); the seed if None.

        Raises:
            UnreachableTargetError: a target is not reached to ``tolerance``
                (out of reach, or at a singularity); the message names the leg, the time
                (when ``times`` is given), the target and the residual.
        """
        targets = np.asarray(targets_base, dtype=float)
        flat = targets.reshape(-1, 3)
        n = self.n_joints
        guess = self.seed if initial is None else np.asarray(initial, dtype=float).reshape(n)
        if self._fast and flat.shape[0] >= _MIN_BATCH:
            out = self._inverse_batched(flat, guess, times)
        else:
            out = np.empty((flat.shape[0], n))
            self._inverse_in_order(flat, guess, times, out, 0, flat.shape[0])
        return out.reshape(targets.shape[:-1] + (n,))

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
        out = np.empty((n, self.n_joints))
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
        jac = np.empty((3, self.n_joints, n))
        jac[:, :, inner] = jac_inner
        rest = np.flatnonzero(~exact)
        jac[:, :, rest] = self.geometry.kinematics_t(np.ascontiguousarray(out[rest].T))[1]
        self._last = (out.copy(), jac)
        return out

    def _solve_batch(self, targets: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Damped least squares on all targets at once, as :meth:`_solve` does on one.

        Returns the angles (the turn of each revolute joint nearest ``start``),
        whether each converged within ``max_iterations``, and the Jacobians
        (3, n, N) at the converged ones.
        """
        angles = np.array(start, dtype=float).T  # (n, N): samples last
        jac_out = np.empty((3, self.n_joints, angles.shape[1]))
        ok = np.zeros(angles.shape[1], dtype=bool)
        active = np.arange(angles.shape[1])
        q, goal = angles, np.ascontiguousarray(targets.T)
        redundant = self.n_joints > 3
        for _ in range(self.max_iterations):
            position, jac = self.geometry.kinematics_t(q)
            error = goal - position
            residual_sq = (error * error).sum(axis=0)
            damping = residual_sq + _DAMPING_FLOOR
            done = residual_sq < self.tolerance**2
            if redundant:  # four joints: the posture nearest the seed (module doc)
                dls = _least_squares_step(jac, error, damping).T
                newton, gap = redundancy.step(self, q.T, np.moveaxis(jac, -1, 0), error.T, dls)
                newton = newton.T
                done &= np.abs(gap).max(axis=1) < redundancy.NULL_TOLERANCE
            if np.any(done):
                angles[:, active[done]] = q[:, done]
                jac_out[:, :, active[done]] = jac[..., done]
                ok[active[done]] = True
                keep = ~done
                active, q, goal = active[keep], q[:, keep], goal[:, keep]
                error, jac, residual_sq = error[:, keep], jac[..., keep], residual_sq[keep]
                damping = damping[keep]
                if redundant:
                    newton = newton[:, keep]
            if active.size == 0:
                break
            if redundant:
                step = newton
            elif self.n_joints == 3:
                step = _least_squares_step(jac, error, damping)
            else:  # two joints: (J^T J + d I)^-1 J^T e (module doc)
                system = _normal(jac)
                for i in range(self.n_joints):
                    system[i, i] += damping
                step = solve2(system, _project(jac, error))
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
            damping = residual**2 + _DAMPING_FLOOR
            newton = None
            if self.n_joints > 3:  # four joints: the posture nearest the seed (module doc)
                dls = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(3), error)
                newton, gap = redundancy.step(self, angles[None], jac[None], error[None], dls[None])
                newton = newton[0]
            settled = newton is None or float(np.max(np.abs(gap))) < redundancy.NULL_TOLERANCE
            if residual < self.tolerance and settled and (iteration > 0 or not step_first):
                # a revolute joint's angle is defined modulo 2 pi: the turn nearest the guess
                turns = np.round((angles - guess) / (2.0 * np.pi)) * self._revolute
                return angles - 2.0 * np.pi * turns, residual, True
            if newton is not None:
                step = newton
            elif self.n_joints == 3:
                step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(3), error)
            else:  # two joints (module doc)
                step = np.linalg.solve(jac.T @ jac + damping * np.eye(self.n_joints), jac.T @ error)
            norm = float(np.max(np.abs(step)))
            if norm > _MAX_STEP:
                step *= _MAX_STEP / norm
            angles = angles + step
        return angles, residual, False

    def _segment_lengths(self) -> tuple[float, ...]:
        """Distances between consecutive joints and from the last to the gripper [m]
        (angle-independent): joint 1 to 2, 2 to 3, 3 to the gripper for three joints."""
        chain = self._chain
        self._set(self.seed)
        pin.forwardKinematics(chain.model, chain.data, self._q)
        tip = pin.updateFramePlacement(chain.model, chain.data, chain.frame_id).translation
        points = [chain.data.oMi[j].translation.copy() for j in chain.joint_ids] + [tip.copy()]
        return tuple(
            float(np.linalg.norm(q - p)) for p, q in zip(points[:-1], points[1:], strict=True)
        )

    def _knee_reach(self) -> tuple[float, float]:
        """:attr:`reach`: the joints after the hip flexion (the first of two joints, else
        the second) over their ranges, the others at the seed."""
        chain = self._chain
        hip = hip_flexion(self.n_joints)
        ranges = [
            np.linspace(np.clip(lo, -np.pi, np.pi), np.clip(hi, -np.pi, np.pi), count)
            for lo, hi, count in zip(
                self.lower[hip + 1 :],
                self.upper[hip + 1 :],
                (721,) if self.n_joints < 4 else (91, 91),
                strict=True,
            )
        ]
        angles = self.seed.copy()
        distances = []
        for values in np.stack(np.meshgrid(*ranges, indexing="ij"), axis=-1).reshape(
            -1, len(ranges)
        ):
            angles[hip + 1 :] = values
            self._set(angles)
            pin.forwardKinematics(chain.model, chain.data, self._q)
            tip = pin.updateFramePlacement(chain.model, chain.data, chain.frame_id).translation
            origin = chain.data.oMi[chain.joint_ids[hip]].translation
            distances.append(float(np.linalg.norm(tip - origin)))
        return min(distances), max(distances)

    def plane(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The plane a leg of two revolute joints about parallel axes reaches: a point
        of it and its unit normal (the joints' axis), base frame; None for any other
        leg (the same plane at every posture: found once)."""
        return self._plane

    def _find_plane(self) -> tuple[np.ndarray, np.ndarray] | None:
        if self.n_joints != 2 or not np.all(self._revolute):
            return None
        chain = self._chain
        self._set(self.seed)
        pin.forwardKinematics(chain.model, chain.data, self._q)
        axes = [
            chain.data.oMi[j].rotation @ np.array(joint_axis(chain.model, j))
            for j in chain.joint_ids
        ]
        if np.linalg.norm(np.cross(axes[0], axes[1])) > 1e-9:
            return None
        foot = pin.updateFramePlacement(chain.model, chain.data, chain.frame_id).translation
        return foot.copy(), axes[0] / np.linalg.norm(axes[0])

    def out_of_plane(self, target: np.ndarray) -> float | None:
        """How far ``target`` (base frame) [m] lies from the leg's :meth:`plane`, or None
        for a leg without one."""
        plane = self.plane()
        if plane is None:
            return None
        return float(abs((np.asarray(target, dtype=float) - plane[0]) @ plane[1]))

    def _raise_unreachable(self, target, residual, index, times) -> None:
        when = ""
        if times is not None:
            when = f" at t = {float(np.ravel(times)[index]):.4f} s"
        low, high = self.reach
        off = self.out_of_plane(target)
        plane = ""
        if off is not None and off > 10.0 * self.tolerance:
            plane = (
                f"; the leg's two joints reach only their plane, and the target is "
                f"{off:.3g} m out of it: walk along the legs' planes (the gait's "
                f"direction), without a sway (--sway 0)"
            )
        if self.n_joints > 3 and residual < self.tolerance:
            error = UnreachableTargetError(
                f"leg {self.leg}{when}: target {np.round(target, 5).tolist()} m (base frame) "
                f"is reached, but the posture nearest the leg's seed "
                f"{np.round(self.seed, 3).tolist()} rad does not settle there within "
                f"{self.max_iterations} iterations along the leg's self-motion; give the leg "
                f"a seed nearer its walking posture (its leg file's 'seed')"
            )
            error.advised = True
            raise error
        hip = hip_flexion(self.n_joints) + 1  # (1-based in the message)
        error = UnreachableTargetError(
            f"leg {self.leg}{when}: target {np.round(target, 5).tolist()} m (base frame) is "
            f"out of reach: the numeric IK stops {residual:.3g} m away after "
            f"{self.max_iterations} iterations (the distance from "
            f"joint {hip} reaches [{low:.4f}, {high:.4f}] m){plane}"
        )
        error.advised = bool(plane)
        raise error


def _least_squares_step(jac: np.ndarray, error: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """The damped least-squares step ``J^T (J J^T + d I)^-1 e`` (n, N) of three or more
    joints: Jacobians (3, n, N), errors (3, N), dampings (N,)."""
    system = (jac[:, None] * jac[None, :]).sum(axis=2)  # J J^T
    for i in range(3):
        system[i, i] += damping
    return (jac * solve3(system, error)[:, None]).sum(axis=0)  # J^T y


def _normal(jac: np.ndarray) -> np.ndarray:
    """``J^T J`` (n, n, N) of Jacobians (3, n, N)."""
    return (jac[:, :, None] * jac[:, None, :]).sum(axis=0)


def _project(jac: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``J^T x`` (n, N) of Jacobians (3, n, N) and vectors (3, N)."""
    return (jac * vectors[:, None]).sum(axis=0)
