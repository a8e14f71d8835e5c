"""Parts of one's own as ``docs/guide/own-part.md`` writes them: examples to start
from, and the cases that the engine's tests (``tests/test_native_parts.py``,
``tests/test_compiled.py``) and ``make bench`` run.

Each is a plain part written against the documented protocols, nothing the kernel
knows by name: the native backend calls their methods from its loop
(:mod:`gripwalk.engine.native.parts`), or, for the compiled ones, their numba-compiled C
functions (:mod:`gripwalk.engine.compiled`).
"""

from __future__ import annotations

from dataclasses import dataclass

from gripwalk.engine.compiled import compiled_grip_force, compiled_torques
from gripwalk.engine.control import PDController
from gripwalk.errors import ConfigurationError
from gripwalk.world.contact import ContactModel


@dataclass(frozen=True)
class CopyOfEq2(ContactModel):
    """Eq. (2) written out again, as a user would: the built-in law's forces to
    rounding (the engine's cost of a gripper law in Python)."""

    def grip_force(self, position_world, velocity_world, anchor_world):
        """Eq. (2): ``-K (x - x_c) - D v`` [N] per gripper."""
        return -self.stiffness * (position_world - anchor_world) - self.damping * velocity_world


@dataclass(frozen=True)
class StiffeningSpring(ContactModel):
    """Eq. (2) plus a cubic stiffening term ``-cubic (x - x_c)^3`` per axis.

    Attributes:
        cubic: the cubic stiffness [N/m^3].
    """

    cubic: float = 3.0e6

    def grip_force(self, position_world, velocity_world, anchor_world):
        """``-K d - cubic d^3 - D v`` [N] per gripper, ``d = x - x_c`` per axis."""
        d = position_world - anchor_world
        return -self.stiffness * d - self.cubic * d**3 - self.damping * velocity_world


@dataclass(frozen=True)
class CompiledStiffening(ContactModel):
    """:class:`StiffeningSpring` with its ``grip_force`` compiled by numba (the
    ``compiled`` extra): the kernel calls it with no Python."""

    cubic: float = 3.0e6

    @compiled_grip_force(params=("stiffness", "damping", "cubic"))
    def grip_force(params, positions, velocities, anchors, out):  # noqa: N805
        k, d, k3 = params[0], params[1], params[2]
        for i in range(positions.shape[0]):
            for a in range(3):
                x = positions[i, a] - anchors[i, a]
                out[i, a] = -k * x - k3 * (x * x * x) - d * velocities[i, a]


class DampedPD:
    """A controller wrapping the PD law of Eq. (5), plus a damping term ``-c rates``.

    Args:
        pd: the wrapped law.
        c: the damping [N m s/rad].
    """

    def __init__(self, pd: PDController, c: float) -> None:
        self.pd, self.c = pd, c

    def torques(self, t, angles, rates, angles_desired, rates_desired, gripper_state):
        """The wrapped law's torques less ``c`` times the rates [N m]."""
        tau = self.pd.torques(t, angles, rates, angles_desired, rates_desired, gripper_state)
        return tau - self.c * rates


@dataclass(frozen=True)
class CompiledDampedPD:
    """:class:`DampedPD` compiled: ``kp (q_d - q) + kd (v_d - v) - c v``.

    Attributes:
        kp: proportional gain [N m/rad].
        kd: derivative gain [N m s/rad].
        c: the added damping [N m s/rad].
    """

    kp: float
    kd: float
    c: float

    @classmethod
    def wrapping(cls, pd: PDController, c: float) -> CompiledDampedPD:
        """The compiled law with ``pd``'s gains and the damping ``c``.

        Raises:
            ConfigurationError: ``pd`` clips its torques (this law does not).
        """
        if pd.torque_limit is not None:
            raise ConfigurationError(
                f"CompiledDampedPD has no torque limit, got a PDController with "
                f"torque_limit={pd.torque_limit} N m"
            )
        return cls(pd.kp, pd.kd, float(c))

    @compiled_torques(params=("kp", "kd", "c"))
    def torques(params, t, angles, rates, angles_desired, rates_desired, states, out):  # noqa: N805
        kp, kd, c = params[0], params[1], params[2]
        for j in range(angles.shape[0]):
            out[j] = (
                kp * (angles_desired[j] - angles[j])
                + kd * (rates_desired[j] - rates[j])
                - c * rates[j]
            )
