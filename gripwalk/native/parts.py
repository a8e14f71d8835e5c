"""Parts of one's own inside the compiled loop (``backend="native"``).

A gripper law or a controller of one's own runs in the native kernel's loop: the
kernel calls it once per step through a C function pointer, with the step's inputs
in arrays that stay the same for the whole run, and does everything else of the
step (the kinematics, the ground's push, the bodies' contact, ABA, the integration,
the record) in compiled code. The methods called, each only where the part's class
overrides the built-in one:

- a gripper model (a :class:`~gripwalk.contact.ContactModel` subclass):
  ``grip_force`` (Eq. (2)'s place: the kernel masks it by ``held`` and adds the
  ground's push, as ``ContactModel.forces`` does), or ``forces`` whole (when
  ``forces`` or ``free_force`` is its own), and ``breaks`` (at every step, as the
  Python stepper calls it); ``anchor_point``, ``describe_break`` and the rest run
  at the driver's events, as on every stepper;
- a controller: ``torques``.

A part's method is called as on the Python stepper
(:class:`gripwalk.steppers.PythonStepper`), with the same arguments in the same order
at the same steps, so that a stateful part (a filter, a feedforward of the previous
step) sees the same calls; ``tests/test_native_parts.py`` holds each run equal to the
Python stepper's. The arrays a part receives are the engine's: copy what it keeps
beyond the call.

A part may also be compiled (:mod:`gripwalk.compiled`): its method then carries a C
function of the same signature, which the kernel calls with no Python at all.

A part that raises, returns an array of the wrong shape or a non-finite value stops
the run with a :class:`~gripwalk.errors.PartError` naming the part, the method, the
step and the time; its ``result`` holds the run up to the step before.
"""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING

import numpy as np

from gripwalk.contact import ContactModel
from gripwalk.errors import describe_part, part_raised
from gripwalk.steppers import (
    as_slice,
    forces_take_feet,
    gripper_methods,
    overrides,
    own_torques,
    part_failure,
)

if TYPE_CHECKING:
    from gripwalk.driver import Run

_c = ctypes
_P = _c.c_void_p
ndarray = np.ndarray
#: The C signatures of the kernel's part functions (step.cpp's ``Parts``): each takes
#: a context pointer, the step's number and time [s], a count, its inputs and its
#: output, and returns 0 (non-zero stops the run).
GRIP_FUNCTION = _c.CFUNCTYPE(_c.c_int, _P, _c.c_longlong, _c.c_double, _c.c_int, _P, _P, _P, _P, _P)
BREAKS_FUNCTION = _c.CFUNCTYPE(_c.c_int, _P, _c.c_longlong, _c.c_double, _c.c_int, _P, _P, _P, _P)
TORQUES_FUNCTION = _c.CFUNCTYPE(
    _c.c_int, _P, _c.c_longlong, _c.c_double, _c.c_int, _P, _P, _P, _P, _P, _P
)
#: A Python part's trampoline: called with the step's number alone (its arrays are
#: this module's, fixed for the run; each argument ctypes converts would cost a
#: Python object a call).
STEP_FUNCTION = _c.CFUNCTYPE(_c.c_int, _c.c_longlong)

#: grip_kind of the kernel: the built-in Eq. (2), the part's grip_force, its forces.
BUILT_IN, GRIP_FORCE, FORCES = 0, 1, 2


def keeps_builtin_record(gripper: object) -> bool:
    """Whether the kernel's record (the built-in grip rules of ``grip_use``) is the
    gripper model's: else the driver keeps the record with the model's own methods."""
    if not isinstance(gripper, ContactModel):
        return False
    return not any(overrides(gripper, ContactModel, name) for name in ("grip_use", "use_direction"))


class PartCalls:
    """The calls of one run's parts of one's own from the kernel: their input and
    output arrays, their trampolines (a Python method) or C functions (a compiled one),
    and, after a failure, what failed.

    Args:
        run: the run (its gripper, controller, state arrays).
        kernel: its :class:`~gripwalk.native.NativeModel`.
    """

    def __init__(self, run: Run, kernel) -> None:
        self.run = run
        self.kernel = kernel
        self.error: tuple | None = None  # (why, what it raised) of a Python part's failure
        nf, n_act = kernel.n_frames, run.jv.size
        gripper, controller = run.gripper, run.controller
        force, breaks = gripper_methods(gripper)
        torques = own_torques(controller)
        self.force, self.breaks, self.torques = force, breaks, torques
        self.names = []  # "gripper FrictionGripper.grip_force", ...
        # the arrays the kernel writes a part's inputs to and reads its output from
        self.positions = np.zeros((nf, 3))
        self.velocities = np.zeros((nf, 3))
        self.forces = np.zeros((nf, 3))
        self.total = np.zeros((nf, 3))
        self.broken = np.zeros(nf, dtype=np.uint8)
        self.angles = np.zeros(n_act)
        self.rates = np.zeros(n_act)
        self.out_torques = np.zeros(n_act)
        # the step's joint targets, which the kernel copies here for a Python controller
        self.angles_desired = np.zeros(n_act)
        self.rates_desired = np.zeros(n_act)
        self._keep: list = []  # the ctypes functions and contexts, alive for the run
        self.light = 0  # the kernel's bits of the functions that are STEP_FUNCTIONs
        grip = breaks_fn = torques_fn = None
        grip_ctx = breaks_ctx = torques_ctx = None
        if force is not None:
            self.names.append(f"gripper {describe_part(gripper, force)}")
            grip, grip_ctx = self._function(gripper, force, 1, self._grip_trampoline)
        if breaks:
            self.names.append(f"gripper {describe_part(gripper, 'breaks')}")
            breaks_fn, breaks_ctx = self._function(gripper, "breaks", 2, self._breaks_trampoline)
        if torques:
            self.names.append(f"controller {describe_part(controller, 'torques')}")
            torques_fn, torques_ctx = self._function(
                controller, "torques", 4, self._torques_trampoline
            )
        kind = {None: BUILT_IN, "grip_force": GRIP_FORCE, "forces": FORCES}[force]
        kernel.set_parts(
            kind,
            (grip, grip_ctx),
            (breaks_fn, breaks_ctx),
            (torques_fn, torques_ctx),
            self.positions,
            self.velocities,
            self.forces,
            self.total,
            run.normal,
            self.broken,
            self.angles,
            self.rates,
            self.out_torques,
            self.light,
            (self.angles_desired, self.rates_desired),
        )

    @property
    def any(self) -> bool:
        """Whether any part of one's own is called from the loop."""
        return bool(self.names)

    def _function(self, part, method: str, bit: int, trampoline):
        """The C function (its address) and context of ``part.method``: its compiled
        one where it has one (:mod:`gripwalk.compiled`; of the signature of
        GRIP_FUNCTION, BREAKS_FUNCTION or TORQUES_FUNCTION), else a trampoline into
        Python (a STEP_FUNCTION, its ``bit`` set in :attr:`light`)."""
        compiled = getattr(type(part), method, None)
        native = getattr(compiled, "native", None)
        if native is not None:
            address, context = native(part)
            self._keep.append(context)
            return address, context.ctypes.data if context is not None else None
        function = STEP_FUNCTION(trampoline(part, method))
        self._keep.append(function)
        self.light |= bit
        return _c.cast(function, _P).value, None

    # --- the trampolines: the Python stepper's calls, from the kernel -------------------
    def _fail(self, why: str, exc: BaseException | None = None) -> int:
        self.error = (why, exc)
        return 1

    def _grip_trampoline(self, gripper, method: str):
        run, positions, velocities, out = self.run, self.positions, self.velocities, self.forces
        anchor, held, terrain = run.anchor, run.held, run.terrain
        shape = out.shape
        if method == "forces":
            call = gripper.forces
            # ContactModel's forces on a free_force of one's own: the free grippers'
            # friction state, kept after the call (a part that fails later in the step
            # ends the run, so the state of that step does not matter)
            feet = run.feet if forces_take_feet(gripper) else None
            extra = () if feet is None else (feet,)

            def grip(_step) -> int:
                try:
                    f = call(positions, velocities, anchor, held, terrain, *extra)
                    if (type(f) is not ndarray or f.shape != shape) and np.shape(f) != shape:
                        return self._fail(_shape(f, shape))
                    out[...] = f
                    if feet is not None:
                        feet.commit(feet.staged)
                except BaseException as exc:  # noqa: BLE001 (kept: the run stops and says it)
                    return self._fail(part_raised(exc), exc)
                return 0
        else:
            call = gripper.grip_force

            def grip(_step) -> int:
                try:
                    f = call(positions, velocities, anchor)
                    if (type(f) is not ndarray or f.shape != shape) and np.shape(f) != shape:
                        return self._fail(_shape(f, shape))
                    out[...] = f
                except BaseException as exc:  # noqa: BLE001
                    return self._fail(part_raised(exc), exc)
                return 0

        return grip

    def _breaks_trampoline(self, gripper, method: str):
        run, total, out = self.run, self.total, self.broken
        normal, held, call = run.normal, run.held, gripper.breaks
        shape = out.shape

        def breaks(_step) -> int:
            try:
                # the Python stepper passes the step's forces as a new array
                broken = call(total.copy(), normal, held)
                if np.shape(broken) != shape:
                    return self._fail(_shape(broken, shape))
                out[...] = broken
            except BaseException as exc:  # noqa: BLE001
                return self._fail(part_raised(exc), exc)
            return 0

        return breaks

    def _torques_trampoline(self, controller, method: str):
        run, out, call = self.run, self.out_torques, controller.torques
        jq, jv = as_slice(run.jq), as_slice(run.jv)
        shape, dt = out.shape, run.dt
        # the state's joint parts as the Python stepper passes them: views of the run's
        # state, which the kernel updates in place (indexed anew if not a slice)
        q, v = run.q, run.v
        live = isinstance(jq, slice) and isinstance(jv, slice)
        angles, rates = (q[jq], v[jv]) if live else (None, None)

        angles_desired, rates_desired = self.angles_desired, self.rates_desired

        def torques(step) -> int:
            try:
                tau = call(
                    step * dt,
                    angles if live else q[jq],
                    rates if live else v[jv],
                    angles_desired,
                    rates_desired,
                    run.state,
                )
                if (type(tau) is not ndarray or tau.shape != shape) and np.shape(tau) != shape:
                    return self._fail(_shape(tau, shape))
                out[...] = tau
            except BaseException as exc:  # noqa: BLE001
                return self._fail(part_raised(exc), exc)
            return 0

        return torques

    def failure(self, step: int) -> tuple[str, BaseException | None]:
        """The one line of a part's failure at ``step`` (the kernel's stop 4), and what
        it raised."""
        which, code, index = self.kernel.part_failure()
        run = self.run
        part, kind = (run.controller, "controller") if which == 3 else (run.gripper, "gripper")
        method = {1: self.force, 2: "breaks", 3: "torques"}[which]
        exc = None
        if self.error is not None:
            why, exc = self.error
        elif code == -1:  # the kernel checked the output
            why = f"returned a non-finite value (output {index})"
        else:  # a compiled part's own code
            why = f"returned the error code {code}"
        return part_failure(kind, part, method, why, step, run.dt), exc


def _shape(value, shape: tuple[int, ...]) -> str:
    return f"returned an array of shape {np.shape(value)}, not {shape}"
