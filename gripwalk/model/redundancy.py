"""The posture of a leg of four joints: the one nearest its seed (its redundancy).

A leg of four joints reaches a point in many postures: it takes the one nearest its
seed (the standing posture), ``min |q - seed|`` among the angles that put the foot on
the target. Its conditions, ``q - seed = J^T nu`` and ``f(q) = target``, are solved by
Newton's method once the foot is within :data:`NEWTON_BELOW` of the target (before,
damped least squares to the target alone; :func:`step`: the Hessian ``H = d(J^T
nu)/dq`` by central differences of the Jacobian, ``W = I - H``, and, where W curves
too little along the leg's self-motion (a flat stretch or a maximum of the distance),
a bounded step along the self-motion, downhill, with the step to the target); a solve
stops when the residual is below the tolerance and the null-space pull to the seed
below :data:`NULL_TOLERANCE` in every joint. The rates are that posture's derivative
along the foot's velocity (the same conditions differentiated), so the fourth joint
moves with the others.

The functions take the leg's :class:`~gripwalk.model.numeric_ik.NumericLegIK` (its
seed, its Jacobian) and arrays over N samples, samples first.
"""

from __future__ import annotations

import numpy as np

#: A four-joint leg's solve stops when its null-space pull to the seed is below this
#: in every joint [rad] (as well as the residual below the tolerance).
NULL_TOLERANCE = 1e-10
#: The step [rad] of the central differences of a four-joint leg's Jacobian (its rates).
HESSIAN_STEP = 1e-5
#: Where ``W = I - H`` curves less than this along the self-motion (unit), the distance
#: to the seed is flat or curves down (Newton would head for a maximum or leap): the
#: step goes :data:`NEWTON_STEP` along the self-motion, downhill, instead.
MIN_CURVATURE = 1e-3
#: A four-joint leg's Newton step on its conditions starts this near its target [m]
#: (farther, the step to the target alone).
NEWTON_BELOW = 1e-3
#: and takes at most this in any joint [rad] (a step across the self-motion's curve
#: that would leave the target: a leg near its limits).
NEWTON_STEP = 0.1
#: The Newton matrix's damping floor [m^2] (a straight leg's Jacobian loses a rank): far
#: below the tolerance's square, so that it leaves the foot on its target.
KKT_FLOOR = 1e-24


def hessian(ik, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """``d(J^T nu)/dq`` (N, n, n) at angles q (N, n) for fixed multipliers nu (N, 3):
    central differences of the Jacobian (the vectorised one where there is one)."""
    n = ik.n_joints
    out = np.empty((q.shape[0], n, n))
    for k in range(n):
        shift = np.zeros(n)
        shift[k] = HESSIAN_STEP
        up = np.swapaxes(ik.jacobian(q + shift), -1, -2) @ nu[..., None]
        down = np.swapaxes(ik.jacobian(q - shift), -1, -2) @ nu[..., None]
        out[:, :, k] = (up - down)[..., 0] / (2.0 * HESSIAN_STEP)
    return out


def metric(ik, q: np.ndarray, jac: np.ndarray):
    """``W = I - H`` (N, n, n) of a four-joint leg at angles q (N, n) with their
    Jacobians (N, 3, n), the multipliers of ``q - seed = J^T nu`` by least squares
    (a pseudo-inverse: a straight leg's Jacobian loses a rank); the leg's
    self-motion z (N, n) (``J z = 0``, unit) and W's curvature along it (N,)."""
    n = ik.n_joints
    nu = (np.linalg.pinv(np.swapaxes(jac, -1, -2)) @ (q - ik.seed)[..., None])[..., 0]
    w = np.eye(n) - hessian(ik, q, nu)
    w = 0.5 * (w + np.swapaxes(w, -1, -2))
    self_motion = np.linalg.svd(jac)[2][:, -1, :]
    curvature = np.einsum("ni,nij,nj->n", self_motion, w, self_motion)
    return w, self_motion, curvature


def newton_matrix(ik, q: np.ndarray, jac: np.ndarray, damping):
    """The optimality conditions' Newton matrix ``[[W, -J^T], [J, d I]]`` (N, n + 3,
    n + 3) (``W dq - J^T nu = seed - q``, ``J dq + d nu = e``), with the
    self-motion and the curvature along it of :func:`metric`."""
    n = ik.n_joints
    w, self_motion, curvature = metric(ik, q, jac)
    system = np.zeros((q.shape[0], n + 3, n + 3))
    system[:, :n, :n] = w
    system[:, :n, n:] = -np.swapaxes(jac, -1, -2)
    system[:, n:, :n] = jac
    system[:, n:, n:] = (np.asarray(damping) + KKT_FLOOR)[:, None, None] * np.eye(3)
    return system, self_motion, curvature


def step(ik, q, jac, error, dls) -> tuple[np.ndarray, np.ndarray]:
    """A four-joint leg's step (N, n) to the posture nearest the seed, and the
    null-space pull to the seed (N, n) that says how far it is (module doc): angles
    q (N, n), Jacobians (N, 3, n), position errors (N, 3), the solver's damped
    least-squares step to the target (N, n). Farther than :data:`NEWTON_BELOW` from the
    target, that step (no pull); nearer, Newton's on the conditions, damped by
    the residual's square alone (a floor would leave the foot ``floor * nu`` off its
    target: the pull's multiplier ``nu`` does not vanish), at most
    :data:`NEWTON_STEP`; where the distance to the seed is flat or curves down
    along the self-motion (a maximum), the step to the target and
    :data:`NEWTON_STEP` along the self-motion, downhill."""
    pull = ik.seed - q
    gap = np.full(q.shape, np.inf)
    residual_sq = (error * error).sum(axis=-1)
    step = np.array(dls, dtype=float)
    near = residual_sq < NEWTON_BELOW**2
    if np.any(near):
        kkt, self_motion, curvature = newton_matrix(ik, q[near], jac[near], residual_sq[near])
        rhs = np.concatenate((pull[near], error[near]), axis=-1)[..., None]
        newton = np.linalg.solve(kkt, rhs)[:, : ik.n_joints, 0]
        size = np.abs(newton).max(axis=-1, keepdims=True)
        newton *= np.minimum(1.0, NEWTON_STEP / np.maximum(size, 1e-300))
        along = (self_motion * pull[near]).sum(axis=-1)  # the pull along z
        weak = curvature < MIN_CURVATURE
        downhill = np.where(along[weak] < 0.0, -1.0, 1.0)[:, None] * self_motion[weak]
        newton[weak] = step[near][weak] + NEWTON_STEP * downhill
        step[near] = newton
        gap[near] = self_motion * along[:, None]
    return step, gap


def rates(ik, q: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """The rates (N, n) of a four-joint leg's posture nearest the seed at angles q
    (N, n) for foot velocities (N, 3): the derivative of its conditions,
    ``W dq - J^T dnu = 0``, ``J dq = v`` (module doc)."""
    n = ik.n_joints
    system = newton_matrix(ik, q, ik.jacobian(q), np.zeros(q.shape[0]))[0]
    rhs = np.concatenate((np.zeros_like(q), velocities), axis=-1)[..., None]
    return np.linalg.solve(system, rhs)[:, :n, 0]
