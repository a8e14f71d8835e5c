"""The compiled Euler step as a stepper of the one loop (``backend="native"``).

The kernel runs a segment of steps of the built-in parts (Eq. (2) and the ground's
push of :class:`~gripwalk.contact.ContactModel`, the PD law of
:class:`~gripwalk.control.PDController`, ABA, semi-implicit Euler) and stops early
after a step at which a held gripper's ``|F|`` is above the holding force or the
state diverged; the driver (:mod:`gripwalk.driver`) does the rest, as for every
stepper. ``tests/test_native.py`` holds it equal to the Python stepper
(:class:`gripwalk.steppers.PythonStepper`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gripwalk.native import NativeModel

if TYPE_CHECKING:
    from gripwalk.driver import Run


class NativeStepper:
    """Advances a run in the native kernel ``kernel`` (a :class:`NativeModel` of the
    run's model, with its joint damping and armature)."""

    name = "native"

    def __init__(self, kernel: NativeModel) -> None:
        self.kernel = kernel

    def start(self, run: Run) -> None:
        gripper, pd = run.gripper, run.controller
        limit = 0.0 if pd.torque_limit is None else float(pd.torque_limit)
        self.gains = (
            float(gripper.stiffness),
            float(gripper.damping),
            float(pd.kp),
            float(pd.kd),
            limit,
            run.dt,
            float(gripper.safe_radius()) ** 2,  # above it the driver asks gripper.breaks
            run.divergence_sq,
        )
        self.ground = bool(gripper.ground_contact)
        if self.ground:
            self.kernel.set_ground(run.terrain, *gripper.ground_gains())

    def advance(self, run: Run, k: int, n: int, row: int) -> tuple[int, int]:
        """Advance up to ``n`` steps from step ``k``, as the Python stepper does."""
        return self.kernel.run(
            n,
            run.q,
            run.v,
            run.phi_des[row:],
            run.rate_des[row:],
            run.jq,
            run.jv,
            run.anchor,
            run.held,
            self.gains,
            tuple(a[row:] for a in run.block),
            self.ground,
        )
