"""A leg chain's kinematics in numpy (any number of joints), over many samples at
once: the numeric leg IK's fast path (:class:`~gripwalk.model.numeric_ik.NumericLegIK`),
read once from the leg's Pinocchio model and held equal to Pinocchio's forward kinematics and frame
Jacobian by the tests."""

from __future__ import annotations

import numpy as np

from gripwalk.lazy import lazy_module
from gripwalk.model.frames import joint_motion

pin = lazy_module("pinocchio")


class ChainGeometry:
    """Forward kinematics and Jacobian of an n-joint chain in numpy, over many samples.

    Read once from the leg's reduced Pinocchio model: each joint's fixed placement
    in its parent joint's frame (``R_k``, ``p_k``), its axis ``a_k`` (unit, in its
    own frame) and kind (revolute or prismatic), and the gripper's position in
    the last joint's frame. A point ``x`` of joint k's frame is ``p_k + R_k Rot(a_k, q) x``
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
        cls, model: pin.Model, joint_ids: tuple[int, ...], frame_id: int
    ) -> ChainGeometry | None:
        """The geometry of ``model``'s chain, or None when it is not one of
        revolute and prismatic joints from the root to ``frame_id``."""
        parents = (0,) + tuple(joint_ids[:-1])
        if any(model.parents[j] != p for j, p in zip(joint_ids, parents, strict=True)):
            return None
        if model.frames[frame_id].parentJoint != joint_ids[-1]:
            return None
        motions = [joint_motion(model, j) for j in joint_ids]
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

    @property
    def n_joints(self) -> int:
        """The chain's joints."""
        return len(self.revolute)

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Gripper positions (N, 3) in the base frame [m] for angles (N, n) [rad]."""
        return self.kinematics_t(np.ascontiguousarray(np.asarray(angles, dtype=float).T))[0].T

    def jacobian(self, angles: np.ndarray) -> np.ndarray:
        """The Jacobians (N, 3, n) for angles (N, n) [rad]."""
        jac = self.kinematics_t(np.ascontiguousarray(np.asarray(angles, dtype=float).T))[1]
        return np.ascontiguousarray(jac.transpose(2, 0, 1))

    def kinematics_t(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gripper positions (3, N) [m] and Jacobians (3, n, N) (row, column, sample)
        for angles (n, N) [rad]: samples last, so that every operation runs on rows.

        Each Jacobian column is formed in its joint's parent frame, where the axis
        is constant, and carried down with the tip (a rotation keeps cross products).
        """
        n_joints, n = self.n_joints, q.shape[1]
        c, s = np.cos(q), np.sin(q)
        last = n_joints - 1
        x = self._move(last, np.broadcast_to(self.tip[:, None, None], (3, 1, n)), c, s, q)[:, 0]
        for k in range(last - 1, -1, -1):
            # frame k + 1 (joint k + 2's parent): [tip, columns k + 2, ..., n]
            column = self._column(k + 1, x[:, 0] if x.ndim == 3 else x)
            joined = np.empty((3, n_joints - k, n))
            joined[:, 0] = x[:, 0] if x.ndim == 3 else x
            joined[:, 1] = column
            if x.ndim == 3:
                joined[:, 2:] = x[:, 1:]
            x = self._move(k, joined, c, s, q)
        tip = x[:, 0]  # two joints at least: x holds the tip and the columns 2 ... n
        jac = np.empty((3, n_joints, n))
        jac[:, 0] = self._column(0, tip)
        jac[:, 1:] = x[:, 1:]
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


def solve3(matrices: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x (3, N) with ``matrices[:, :, n] @ x[:, n] = rhs[:, n]``, matrices (3, 3, N): Cramer's
    rule on rows (``np.linalg.solve`` on (N, 3, 3) costs several times more)."""
    a0, a1, a2 = matrices[:, 0], matrices[:, 1], matrices[:, 2]
    # the inverse's rows are the cross products of the columns, over the determinant
    c0, c1, c2 = _cross(a1, a2), _cross(a2, a0), _cross(a0, a1)
    det = (a0 * c0).sum(axis=0)
    return np.stack(((c0 * rhs).sum(axis=0), (c1 * rhs).sum(axis=0), (c2 * rhs).sum(axis=0))) / det


def solve2(matrices: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x (2, N) with ``matrices[:, :, n] @ x[:, n] = rhs[:, n]``, matrices (2, 2, N):
    Cramer's rule on rows, as :func:`solve3`."""
    a, b, c, d = matrices[0, 0], matrices[0, 1], matrices[1, 0], matrices[1, 1]
    det = a * d - b * c
    return np.stack((d * rhs[0] - b * rhs[1], a * rhs[1] - c * rhs[0])) / det
