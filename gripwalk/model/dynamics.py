"""Free-floating dynamics (paper Eq. (1)) on Pinocchio, and the integrators.

Eq. (1), ``H(q) a + c(q, v) = tau + J^T F_e``, is solved for ``a`` with
Pinocchio's ABA; the gripper forces ``F_e`` (world frame, applied at the gripper
points) enter through the grippers' frame Jacobians as ``J^T F_e`` (tested
against CRBA and the nonlinear effects, and against Newton's law for the whole
robot). The base is a free flyer: ``F_b = 0`` in the paper's notation.

Integrators (``dt`` a parameter): semi-implicit (symplectic) Euler, the default,
as in Pinocchio's ``simulation-pendulum`` example, and a Runge-Kutta 4 for the
Lie group of the configuration (Runge-Kutta-Munthe-Kaas, with the free flyer's
``dexp^-1`` series to second order, so the scheme stays fourth order).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gripwalk.errors import ConfigurationError
from gripwalk.lazy import lazy_module

pin = lazy_module("pinocchio")

#: Named gravity vectors [m/s^2], world frame (z up), with their sources.
GRAVITY_PRESETS: dict[str, tuple[float, float, float]] = {
    # The paper, Section 5.1: Earth's gravity divided by ten thousand.
    "paper": (0.0, 0.0, -9.81e-4),
    # Standard gravity, 9.80665 m/s^2 (CGPM 1901).
    "earth": (0.0, 0.0, -9.80665),
    # NASA Moon fact sheet: 1.62 m/s^2.
    "moon": (0.0, 0.0, -1.62),
    # NASA Mars fact sheet: 3.71 m/s^2.
    "mars": (0.0, 0.0, -3.71),
    # Ceres, Dawn mission (NASA fact sheet): about 0.28 m/s^2.
    "ceres": (0.0, 0.0, -0.28),
    # Ryugu, Watanabe et al., Science 2019 (the paper's ref. 4): about 1.1e-4 m/s^2
    # at the equator, the order of 1/80,000 of Earth's.
    "ryugu": (0.0, 0.0, -1.1e-4),
    "zero": (0.0, 0.0, 0.0),
}

GRAVITY_SOURCES: dict[str, str] = {
    "paper": "Ribeiro et al., Section 5.1: Earth's gravity / 10,000",
    "earth": "standard gravity, CGPM 1901",
    "moon": "NASA Moon fact sheet",
    "mars": "NASA Mars fact sheet",
    "ceres": "NASA fact sheet (Dawn)",
    "ryugu": "Watanabe et al., Science 2019",
    "zero": "no gravity",
}


def gravity_vector(gravity: str | tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """A gravity vector [m/s^2] from a preset name or three numbers."""
    if isinstance(gravity, str):
        if gravity not in GRAVITY_PRESETS:
            raise ConfigurationError(
                f"gravity must be one of {', '.join(map(repr, GRAVITY_PRESETS))} or three "
                f"numbers [m/s^2], got {gravity!r}"
            )
        return np.array(GRAVITY_PRESETS[gravity], dtype=float)
    try:
        vector = np.asarray(gravity, dtype=float)
    except (TypeError, ValueError, OverflowError):
        vector = np.array([np.nan])
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        raise ConfigurationError(
            f"gravity must be a preset name or three finite numbers [m/s^2], got {gravity!r}"
        )
    return vector


class FloatingDynamics:
    """Forward dynamics of a free-floating robot with point forces at its grippers.

    Holds its own copy of the model (with the requested gravity, joint damping and
    armature) and a data.

    The joints' passive dynamics are the model's: ``model.damping`` (viscous
    friction, a generalised force ``-damping * v``; Pinocchio reads it from the
    URDF's ``<dynamics damping="...">``) and ``model.armature`` (rotor inertia added
    to the diagonal of the mass matrix, which Pinocchio's ABA and CRBA include).
    ``joint_damping`` and ``armature`` replace them on the joints ``joints``.

    Args:
        model: a Pinocchio model with a free-flyer root.
        gripper_frame_ids: frames at which the contact forces act.
        gravity: gravity vector [m/s^2] or preset name.
        joint_damping: viscous damping of each joint in ``joints`` [N m s/rad], or
            None for the model's.
        armature: rotor inertia of each joint in ``joints`` [kg m^2], or None for
            the model's.
        joints: velocity indices of the joints that ``joint_damping`` and
            ``armature`` set (default: every joint after the free flyer).
    """

    def __init__(
        self,
        model: pin.Model,
        gripper_frame_ids: list[int],
        gravity="paper",
        joint_damping: float | None = None,
        armature: float | None = None,
        joints=None,
    ) -> None:
        self.model = pin.Model(model)
        self.model.gravity = pin.Motion(np.concatenate((gravity_vector(gravity), np.zeros(3))))
        index = np.arange(6, self.model.nv) if joints is None else np.asarray(joints, dtype=int)
        if joint_damping is not None:
            damping = self.model.damping.copy()
            damping[index] = float(joint_damping)
            self.model.damping = damping
        if armature is not None:
            rotor = self.model.armature.copy()
            rotor[index] = float(armature)
            self.model.armature = rotor
        #: The joints' viscous damping (nv,) [N m s/rad] (zero on the free flyer), and
        #: whether any is non-zero (the loop skips the term otherwise).
        self.damping = np.array(self.model.damping, dtype=float)
        self.damping[:6] = 0.0
        self.damped = bool(np.any(self.damping != 0.0))
        self.data = self.model.createData()
        self.frame_ids = list(gripper_frame_ids)
        n, nv = len(self.frame_ids), self.model.nv
        #: Buffers filled by :meth:`update`: gripper positions (n, 3) [m], linear
        #: velocities (n, 3) [m/s] and the stacked linear frame Jacobians (3 n, nv).
        self.positions = np.zeros((n, 3))
        self.velocities = np.zeros((n, 3))
        self.jacobian = np.zeros((3 * n, nv))
        self._rows = [
            (f, self.jacobian[3 * k : 3 * k + 3], self.positions[k])
            for k, f in enumerate(self.frame_ids)
        ]
        self._velocities_flat = self.velocities.reshape(-1)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Kinematics at (q, v) into :attr:`positions`, :attr:`velocities`, :attr:`jacobian`.

        One pass: the joint Jacobians (which place the joints too), then each
        gripper's frame placement and the linear rows of its LOCAL_WORLD_ALIGNED
        Jacobian; the velocities are ``J v``. The buffers are overwritten by the next call.
        """
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        jacobian, placement = pin.getFrameJacobian, pin.updateFramePlacement
        lwa = pin.LOCAL_WORLD_ALIGNED
        for frame_id, rows, position in self._rows:
            rows[:] = jacobian(model, data, frame_id, lwa)[:3]
            position[:] = placement(model, data, frame_id).translation
        np.dot(self.jacobian, v, out=self._velocities_flat)

    def gripper_kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gripper positions [m] and linear velocities [m/s] in the world frame, (4, 3) each.

        Copies of what :meth:`update` computes; :meth:`acceleration` relies on it.
        """
        self.update(q, v)
        return self.positions.copy(), self.velocities.copy()

    def acceleration(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        forces_world: np.ndarray,
        extra: np.ndarray | None = None,
    ) -> np.ndarray:
        """Generalised acceleration a (nv,) from Eq. (1) by ABA.

        The gripper forces enter as ``J^T F`` with ``J`` the linear rows of the
        grippers' frame Jacobians (LOCAL_WORLD_ALIGNED), as computed by the last
        :meth:`update` (or :meth:`gripper_kinematics`), which must have been at ``q``.

        Args:
            q, v: configuration and velocity.
            tau: generalised joint forces (nv,), zero on the free flyer (the
                actuators'; the joints' damping is added here).
            forces_world: forces on the grippers (4, 3) [N], world frame.
            extra: a further generalised force (nv,) (the bodies' contacts), or None.
        """
        generalised = tau + self.jacobian.T @ np.ravel(forces_world)
        if extra is not None:
            generalised = generalised + extra
        if self.damped:
            generalised = generalised - self.damping * v
        return pin.aba(self.model, self.data, q, v, generalised)


StateDerivative = Callable[[np.ndarray, np.ndarray], np.ndarray]


def euler_step(
    model: pin.Model, q: np.ndarray, v: np.ndarray, accel: StateDerivative, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Semi-implicit Euler: v += a dt; q = integrate(q, v dt)."""
    v_next = v + accel(q, v) * dt
    return pin.integrate(model, q, v_next * dt), v_next


def _dexpinv(model: pin.Model, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The increment's rate u' for the group step q(t) = q0 exp(u(t)), to second order.

    Pinocchio composes on the right (``integrate(q, u) = q exp(u)``) and ``v`` is
    the body velocity, ``q' = q v``. Since ``d/dt exp(u) = exp(u) dexp_{-u}(u')``,
    the increment obeys ``u' = dexp_{-u}^{-1}(v) = v + 1/2 [u, v] + 1/12 [u, [u, v]]
    + O(u^4)`` (the series of ``dexp_u^{-1}`` evaluated at ``-u``). The truncation
    after the double bracket keeps RKMK fourth order; the opposite sign of the
    first bracket (the series for left composition, ``exp(u) q0``) drops it to
    second order (tested).

    Only the free flyer (the first six velocity entries, an SE(3) twist whose
    bracket is Pinocchio's ``Motion.cross``) does not commute; the joints are
    Euclidean.
    """
    if model.joints[1].shortname() != "JointModelFreeFlyer":
        return w
    mu = pin.Motion(u[:6])
    mw = pin.Motion(w[:6])
    first = mu.cross(mw)
    second = mu.cross(first)
    out = w.copy()
    out[:6] = w[:6] + 0.5 * first.vector + (1.0 / 12.0) * second.vector
    return out


def rk4_step(
    model: pin.Model, q: np.ndarray, v: np.ndarray, accel: StateDerivative, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Runge-Kutta-Munthe-Kaas 4 on the configuration's Lie group.

    The state is (q, v) with ``qdot = q * v`` (body velocity) and ``vdot = a(q, v)``.
    """
    a1 = accel(q, v)
    k1q, k1v = v, a1
    u2 = 0.5 * dt * k1q
    v2 = v + 0.5 * dt * k1v
    a2 = accel(pin.integrate(model, q, u2), v2)
    k2q, k2v = _dexpinv(model, u2, v2), a2
    u3 = 0.5 * dt * k2q
    v3 = v + 0.5 * dt * k2v
    a3 = accel(pin.integrate(model, q, u3), v3)
    k3q, k3v = _dexpinv(model, u3, v3), a3
    u4 = dt * k3q
    v4 = v + dt * k3v
    a4 = accel(pin.integrate(model, q, u4), v4)
    k4q, k4v = _dexpinv(model, u4, v4), a4
    u = dt / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    v_next = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return pin.integrate(model, q, u), v_next


#: The integrators by name: ``step(model, q, v, accel, dt) -> (q_next, v_next)`` with
#: ``accel(q, v) -> a``; a built-in one is a function here and an entry in this table,
#: one of one's own is added by ``gripwalk.register("integrator", name, step)``
#: (:mod:`gripwalk.registry`) and runs on the Python stepper.
STEPPERS = {"euler": euler_step, "rk4": rk4_step}
