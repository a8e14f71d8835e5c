"""Steppers: what advances a run's state between the driver's bookkeeping.

The driver (:mod:`gripwalk.engine.driver`) cuts a run into segments (from one step to the
next touch-down or lift-off, the end of a plan block or the next callback step)
and hands each to a stepper. A stepper advances the state through the segment's
steps, writes each step's state before the step, gripper positions, forces and
torques into the run's block buffers, and stops early after a step at which a
grip may break or the state diverged; the driver then does that step's
bookkeeping. Two steppers share this interface:

- :class:`gripwalk.engine.native.stepper.NativeStepper`: the engine. The compiled Euler
  step, the ground's push (``ground_under_grip`` too) and the bodies' contact with
  the rock (``body_contact``) included, with the built-in parts compiled and a part
  of one's own (a gripper law, a break rule, a controller) called from its loop
  once a step (:mod:`gripwalk.engine.native.parts`), or compiled too
  (:mod:`gripwalk.engine.compiled`);
- :class:`PythonStepper`: the reference, and the fallback where the kernel cannot
  run (another integrator of :data:`gripwalk.model.dynamics.STEPPERS`, such as
  Runge-Kutta-Munthe-Kaas 4; a joint the kernel lacks; no C++ compiler), with a
  warning that names the reason. The tests hold the engine to it to rounding
  (``tests/test_native.py``, ``tests/test_native_parts.py``), and the loop oracle
  (``tests/oracle.py``) recomputes every step of both. It is the reference, not
  tuned for speed: about 660 us a step on Comparison I with the bodies' contact
  (8 us on the kernel, some 80x; measured 2026-12-24).

A stepper may also take over parts of the driver's bookkeeping, each optional (the
driver does it where the stepper does not), each held equal to the driver's by
``tests/test_native.py`` and ``tests/test_native_targets.py``:
``joint_targets(run, k, rows)`` (a plan block's joint targets),
``writes_gaps_and_com`` (it writes each step's gripper depths and centre of mass
rows), ``keeps_record`` with ``record()`` (it logs its steps into the run's log and
keeps their statistics), ``planned_positions(times)`` (the plan's positions at the
logged times) and ``margins(...)`` (the stability margins of the logged samples).
The native stepper has them all, in compiled code.

Per step (the paper's Fig. 6): forces from the gripper model (Eq. 2, the ground's
push), torques from the controller (Eq. 5), the bodies' contact forces (with
``body_contact``), forward dynamics (Eq. 1, ABA), the integration; then the checks.
A stepper with body contact keeps each step's contact state (the stick anchors)
and writes its body rows (``run.record_bodies`` does both). A new integrator is
one function and one entry of :data:`gripwalk.model.dynamics.STEPPERS`; nothing here
changes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gripwalk import registry
from gripwalk.engine.control import PDController
from gripwalk.errors import describe_part, part_raised, wrong_output
from gripwalk.world.bodies import BodyLawOutputError
from gripwalk.world.contact import ContactModel

if TYPE_CHECKING:
    from gripwalk.engine.driver_state import Run


def overrides(part: object, base: type, name: str) -> bool:
    """Whether ``part``'s class has its own ``name`` rather than ``base``'s (a part not
    derived from ``base`` has all its methods of its own)."""
    if not isinstance(part, base):
        return True
    return getattr(type(part), name) is not getattr(base, name)


def gripper_methods(gripper: object) -> tuple[str | None, bool]:
    """The methods of a gripper model that are its own and that the loop calls at every
    step: its force method (None: the built-in Eq. (2) and ground's push; else
    "grip_force", or "forces" where ``forces`` or ``free_force`` is its own) and
    whether its ``breaks`` is its own."""
    force = None
    if overrides(gripper, ContactModel, "forces") or overrides(gripper, ContactModel, "free_force"):
        force = "forces"
    elif overrides(gripper, ContactModel, "grip_force"):
        force = "grip_force"
    return force, overrides(gripper, ContactModel, "breaks")


def forces_take_feet(gripper: object) -> bool:
    """Whether the gripper model's ``forces`` is ContactModel's, which takes the free
    grippers' stick state (``feet``); a ``forces`` of one's own is called as the
    protocol says, without it."""
    return not overrides(gripper, ContactModel, "forces")


def gripper_forces(gripper, dyn, anchor, held, terrain, feet) -> np.ndarray:
    """The gripper model's forces (n, 3) [N] at the state whose gripper positions and
    velocities ``dyn`` holds, the grippers' friction read from (and staged in)
    ``feet`` where the model's ``forces`` takes them (:func:`forces_take_feet`)."""
    if not forces_take_feet(gripper):
        return gripper.forces(dyn.positions, dyn.velocities, anchor, held, terrain)
    return gripper.forces(dyn.positions, dyn.velocities, anchor, held, terrain, feet)


def own_torques(controller: object) -> bool:
    """Whether the controller's ``torques`` is its own, not the PD law of Eq. (5)."""
    return overrides(controller, PDController, "torques")


def part_failure(kind: str, part: object, method: str, why: str, step: int, dt: float) -> str:
    """The one line of a part's failure inside the loop, as every stepper says it:
    ``gripper Cubic.grip_force raised ValueError: ... at step 12 (t = 0.00240 s)``."""
    return f"{kind} {describe_part(part, method)} {why} at step {step} (t = {step * dt:.5f} s)"


def as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A slice for contiguous indices (cheaper to apply than fancy indexing)."""
    index = np.asarray(index)
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


#: Why a segment stopped: all its steps done, a grip may break, the state diverged, a
#: part of one's own failed (the stepper's ``failure()`` says how; the step it failed
#: at is not done).
DONE, MAY_BREAK, DIVERGED, PART_FAILED = 0, 1, 2, 3


class PythonStepper:
    """Advances a run in Python with an integrator of :data:`gripwalk.model.dynamics.STEPPERS`
    (``step(model, q, v, accel, dt) -> (q, v)``), calling the run's parts: the
    gripper model's forces, the controller's torques, the bodies' contacts (with
    ``body_contact``), Eq. (1) by ABA. The logged positions, forces and torques of a
    step are those of its first stage, at the state before the step, and so are the
    body contacts' anchors it keeps."""

    name = "python"

    def __init__(self, integrator: str = "euler") -> None:
        self.integrator = integrator
        self.step = registry.lookup("integrator", integrator)
        self.error: tuple | None = None

    def start(self, run: Run) -> None:
        """Called once before the first segment: the joints' indices as slices (they
        index faster than the run's index arrays), and which parts are one's own (their
        outputs are checked at every call)."""
        self.jq, self.jv = as_slice(run.jq), as_slice(run.jv)
        force, breaks = gripper_methods(run.gripper)
        # the gripper's forces are checked where a force method is its own
        self.check_forces = force is not None
        self.own = (force or "forces", breaks, own_torques(run.controller))
        self.own_bodies = run.touch is not None and run.touch.own
        self.dt = run.dt

    def failure(self, step: int) -> tuple[str, BaseException | None]:
        """The one line of the part's failure at ``step`` (PART_FAILED), and what it
        raised."""
        kind, part, method, why, exc = self.error
        return part_failure(kind, part, method, why, step, self.dt), exc

    def advance(self, run: Run, k: int, n: int, row: int) -> tuple[int, int]:
        """Advance up to ``n`` steps from step ``k`` (row ``row`` of the block).

        The state ``run.q``, ``run.v`` is updated in place; the run's kinematics
        (``run.dynamics``' buffers) are left at the last stage evaluated (the driver
        refreshes them).

        Returns:
            (steps done, why it stopped: DONE, MAY_BREAK, DIVERGED or PART_FAILED).
        """
        dyn, gripper, controller, terrain = run.dynamics, run.gripper, run.controller, run.terrain
        model, data, dt, step = dyn.model, dyn.data, run.dt, self.step
        q, v, tau = run.q, run.v, run.tau
        held, anchor, normal, state = run.held, run.anchor, run.normal, run.state
        jq, jv = self.jq, self.jv
        out_q, out_v, out_pos, out_f, out_tau = run.block
        update, acceleration = dyn.update, dyn.acceleration
        divergence = run.divergence_sq
        touch, feet = run.touch, run.feet
        force_method, own_breaks, own_controller = self.own
        check_forces, check_torques = self.check_forces, own_controller
        own_grip = force_method == "grip_force"
        feet_argument = (feet,) if forces_take_feet(gripper) else ()
        where = [0]  # the call under way: 0 forces, 1 torques, 2 breaks, 3 bodies
        first: list = []  # the first stage's positions, forces, torques (and bodies')
        t = phi = rate = None

        def accel(q_s: np.ndarray, v_s: np.ndarray) -> np.ndarray:
            """Eq. (1) at a stage (q_s, v_s): the parts' forces and torques, then ABA."""
            update(q_s, v_s)
            where[0] = 0
            if own_grip:  # its grip_force checked, then ContactModel.forces' rest
                grip = gripper.grip_force(dyn.positions, dyn.velocities, anchor)
                self._output("gripper", gripper, "grip_force", grip, anchor.shape)
                forces = gripper.add_ground_push(
                    grip * held[:, None], dyn.positions, dyn.velocities, held, terrain, feet
                )
            else:  # (a forces of one's own as the protocol calls it: without feet)
                forces = gripper.forces(
                    dyn.positions, dyn.velocities, anchor, held, terrain, *feet_argument
                )
                if check_forces:
                    self._output("gripper", gripper, force_method, forces, anchor.shape)
            where[0] = 1
            torques = controller.torques(t, q_s[jq], v_s[jv], phi, rate, state)
            if check_torques:
                self._output("controller", controller, "torques", torques, (jv_size,))
            where[0] = 3
            extra = None if touch is None else touch.generalised(model, data, v_s)
            if not first:
                first.extend((dyn.positions.copy(), forces, torques, feet.staged))
                if touch is not None:
                    first.append(touch.stage())
            tau[jv] = torques
            return acceleration(q_s, v_s, tau, forces, extra)

        jv_size = run.jv.size
        for i in range(n):
            r = row + i
            t, phi, rate = (k + i) * dt, run.phi_des[r], run.rate_des[r]
            first.clear()
            try:
                q_next, v_next = step(model, q, v, accel, dt)
                where[0] = 2
                broken = gripper.breaks(first[1], normal, held)
                if own_breaks:
                    self._output("gripper", gripper, "breaks", broken, held.shape, finite=False)
            except _PartFailed:
                return i, PART_FAILED
            except Exception as exc:
                kind, part, method, own = (
                    ("gripper", gripper, force_method, check_forces),
                    ("controller", controller, "torques", own_controller),
                    ("gripper", gripper, "breaks", own_breaks),
                    ("body contact", touch and touch.law, "forces", self.own_bodies),
                )[where[0]]
                if not own:
                    raise
                if isinstance(exc, BodyLawOutputError):  # its output checked (bodies.py)
                    self.error = (kind, part, method, str(exc), None)
                else:
                    self.error = (kind, part, method, part_raised(exc), exc)
                return i, PART_FAILED
            out_q[r], out_v[r] = q, v
            out_pos[r], out_f[r], out_tau[r] = first[:3]
            feet.commit(first[3])
            if touch is not None:
                run.record_bodies(r, first[4])
            q[:], v[:] = q_next, v_next
            if broken.any():
                return i + 1, MAY_BREAK
            if not v.dot(v) < divergence:  # also catches NaN
                return i + 1, DIVERGED
        return n, DONE

    def _output(self, kind, part, method, value, shape, finite=True) -> None:
        """Raise _PartFailed (the failure kept) unless a part's output has ``shape``
        (and is finite, with ``finite``)."""
        if finite:
            why = wrong_output(value, shape)
        else:
            got = np.shape(value)
            why = None if got == shape else f"returned an array of shape {got}, not {shape}"
        if why is not None:
            self.error = (kind, part, method, why, None)
            raise _PartFailed


class _PartFailed(Exception):  # noqa: N818 (a signal inside the stepper, not an error)
    """A part's output was wrong (the stepper's ``error`` says how)."""
