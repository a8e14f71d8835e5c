"""Parts of one's own inside the compiled loop (``backend="native"``).

A gripper law or a controller of one's own runs in the native kernel's loop: the
kernel calls it once per step through a C function pointer, with the step's inputs
in arrays that stay the same for the whole run, and does everything else of the
step (the kinematics, the ground's push, the bodies' contact, ABA, the integration,
the record) in compiled code. A method written in Python is called by pycall.cpp
through CPython's C API (the GIL taken for the call, its result copied straight
from the array it returns), with no Python of gripwalk's own between the two. The
methods called, each only where the part's class overrides the built-in one:

- a gripper model (a :class:`~gripwalk.world.contact.ContactModel` subclass):
  ``grip_force`` (Eq. (2)'s place: the kernel masks it by ``held`` and adds the
  ground's push, as ``ContactModel.forces`` does), or ``forces`` whole (when
  ``forces`` or ``free_force`` is its own), and ``breaks`` (at every step, as the
  Python stepper calls it); ``anchor_point``, ``describe_break`` and the rest run
  at the driver's events, as on every stepper;
- a controller: ``torques``;
- a body-contact law (a :class:`~gripwalk.world.bodies.BodyContact` subclass or any object
  with its ``forces``): ``forces``, at every step with spheres in the rock, with
  those spheres' rows (as :class:`~gripwalk.world.bodies.BodyTouch` calls it).

A part's method is called as on the Python stepper
(:class:`gripwalk.engine.steppers.PythonStepper`), with the same arguments in the same order
at the same steps, so that a stateful part (a filter, a feedforward of the previous
step) sees the same calls; ``tests/test_native_parts.py`` holds each run equal to the
Python stepper's. The arrays a part receives are the engine's: copy what it keeps
beyond the call.

A part may also be compiled (:mod:`gripwalk.engine.compiled`): its method then carries a C
function of the same signature, which the kernel calls with no Python at all.

A part that raises, returns an array of the wrong shape or a non-finite value stops
the run with a :class:`~gripwalk.errors.PartError` naming the part, the method, the
step and the time; its ``result`` holds the run up to the step before.
"""

from __future__ import annotations

import ctypes
import threading
import weakref
from typing import TYPE_CHECKING

import numpy as np

from gripwalk.engine.steppers import (
    as_slice,
    forces_take_feet,
    gripper_methods,
    overrides,
    own_torques,
    part_failure,
)
from gripwalk.errors import describe_part, part_raised, wrong_output
from gripwalk.world.bodies import own_body_law, wrong_body_forces
from gripwalk.world.contact import ContactModel

if TYPE_CHECKING:
    from gripwalk.engine.driver_state import Run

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
BODIES_FUNCTION = _c.CFUNCTYPE(
    _c.c_int, _P, _c.c_longlong, _c.c_double, _c.c_int, _P, _P, _P, _P, _P, _P, _P, _P
)
#: A Python method's C function in pycall.cpp, by the kernel's part (same signatures).
_PY_FUNCTIONS = {
    "grip": "gw_py_grip",
    "breaks": "gw_py_breaks",
    "torques": "gw_py_torques",
    "bodies": "gw_py_bodies",
}

#: grip_kind of the kernel: the built-in Eq. (2), the part's grip_force, its forces.
BUILT_IN, GRIP_FORCE, FORCES = 0, 1, 2


def python_parts_available(lib) -> bool:
    """Whether the kernel ``lib`` calls Python parts from its loop (it was built with
    Python's headers: pycall.cpp)."""
    return bool(lib.gw_py_available())


def python_methods(gripper: object, controller: object, body_contact: object = None) -> list[str]:
    """The methods of the run's parts that are their own and written in Python (not
    compiled: :mod:`gripwalk.engine.compiled`), which the kernel calls through pycall.cpp."""
    force, breaks = gripper_methods(gripper)
    named = [(gripper, force), (gripper, "breaks" if breaks else None)]
    named.append((controller, "torques" if own_torques(controller) else None))
    own_law = body_contact is not None and own_body_law(body_contact)
    named.append((body_contact, "forces" if own_law else None))
    return [
        describe_part(part, method)
        for part, method in named
        if method is not None and getattr(getattr(type(part), method, None), "native", None) is None
    ]


def keeps_builtin_record(gripper: object) -> bool:
    """Whether the kernel's record (the built-in grip rules of ``grip_use``) is the
    gripper model's: else the driver keeps the record with the model's own methods."""
    if not isinstance(gripper, ContactModel):
        return False
    return not any(overrides(gripper, ContactModel, name) for name in ("grip_use", "use_direction"))


class PartCalls:
    """The calls of one run's parts of one's own from the kernel: their input and
    output arrays, their C functions (pycall.cpp's for a Python method, its own for a
    compiled one),
    and, after a failure, what failed.

    Args:
        run: the run (its gripper, controller, state arrays).
        kernel: its :class:`~gripwalk.engine.native.model.NativeModel`.
    """

    def __init__(self, run: Run, kernel) -> None:
        self.run = run
        self.kernel = kernel
        # a Python part's failures (pycall.cpp appends what it raised, the converter why
        # its result would not do)
        self.errors: list = []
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
        self._keep: list = []  # compiled parts' contexts, alive for the run
        # the Python methods' contexts (name, context), whose calls pycall.cpp times
        self._timed: list[tuple[str, int]] = []
        grip = breaks_fn = torques_fn = None
        grip_ctx = breaks_ctx = torques_ctx = None
        if force is not None:
            grip, grip_ctx = self._function(
                f"gripper {describe_part(gripper, force)}", gripper, force, "grip", self._grip_call
            )
        if breaks:
            breaks_fn, breaks_ctx = self._function(
                f"gripper {describe_part(gripper, 'breaks')}",
                gripper,
                "breaks",
                "breaks",
                self._breaks_call,
            )
        if torques:
            torques_fn, torques_ctx = self._function(
                f"controller {describe_part(controller, 'torques')}",
                controller,
                "torques",
                "torques",
                self._torques_call,
            )
        touch = run.touch
        self.law = touch.law if touch is not None and touch.own else None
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
        )
        if self.law is not None:  # the touching spheres' rows: at most every sphere
            rows = len(touch.spheres)
            self.body = {
                name: np.zeros((rows, 3))
                for name in ("points", "velocities", "normals", "anchors", "forces", "new_anchors")
            }
            self.body["depth"] = np.zeros(rows)
            self.body["sticking"] = np.zeros(rows, dtype=np.bool_)
            law = self._function(
                f"body contact {describe_part(self.law, 'forces')}",
                self.law,
                "forces",
                "bodies",
                self._bodies_call,
            )
            kernel.set_body_law(law, self.body)
        # Python methods: a run on the main thread holds the GIL (pycall.cpp lets other
        # threads have it every 5 ms); on other threads (simulate_many's, a sweep's)
        # each call takes it, so that the threads overlap the compiled steps
        if self._timed and threading.current_thread() is threading.main_thread():
            kernel.hold_gil()

    @property
    def any(self) -> bool:
        """Whether any part of one's own is called from the loop."""
        return bool(self.names)

    def times(self) -> dict[str, dict[str, float]]:
        """Each Python method's calls so far and the seconds on the clock spent inside
        it (pycall.cpp times the method's call alone: not the GIL, the arguments or the
        copy of its result, which are the engine's), by name ("gripper
        StiffeningSpring.grip_force"); compiled parts are not timed."""
        out = {}
        lib = self.kernel._lib
        got = np.zeros(2)
        for name, context in self._timed:
            lib.gw_py_part_time(context, got.ctypes.data)
            out[name] = {"calls": int(got[0]), "seconds": float(got[1])}
        return out

    def _function(self, name: str, part, method: str, slot: str, call):
        """The C function (its address) and context of ``part.method`` at the kernel's
        ``slot`` ("grip", "breaks", "torques"): its compiled one where it has one
        (:mod:`gripwalk.engine.compiled`; of the signature of GRIP_FUNCTION, BREAKS_FUNCTION
        or TORQUES_FUNCTION), else pycall.cpp's call of the Python method, with what
        ``call(part, method)`` says: the arguments (None where made anew or the time),
        their makers (None, or a function making that argument for each call), the
        time's slot (or -1), the output array, what to call after it is written (or
        None) and, for a controller, the arrays of the step's targets. ``name`` (the
        part's kind and its method) goes to :attr:`names`."""
        self.names.append(name)
        compiled = getattr(type(part), method, None)
        native = getattr(compiled, "native", None)
        if native is not None:
            address, context = native(part)
            self._keep.append(context)
            return address, context.ctypes.data if context is not None else None
        function, context = self._python_call(getattr(part, method), slot, *call(part, method))
        self._timed.append((name, context))
        return function, context

    def _python_call(self, method, slot, args, makers, time_slot, out, after, targets, second=None):
        lib = self.kernel._lib
        errors = self.errors
        convert = _converter(out, errors) if second is None else _pair(out, second, errors)
        context = lib.gw_py_part(
            method,
            tuple(args),
            tuple(makers),
            time_slot,
            out.ctypes.data,
            out.ndim,
            out.shape[0],
            out.shape[1] if out.ndim == 2 else 1,
            int(out.dtype == np.uint8),
            convert,
            after,
            self.errors,
            *(None if t is None else t.ctypes.data for t in targets),
            None if second is None else second.ctypes.data,
        )
        if not context:
            raise RuntimeError(f"pycall.cpp refused the part {method!r}")  # a bug of ours
        weakref.finalize(self, lib.gw_py_part_free, context)
        return _c.cast(getattr(lib, _PY_FUNCTIONS[slot]), _P).value, context

    # --- a Python part's calls: the Python stepper's, from the kernel ---------------
    def _grip_call(self, gripper, method: str) -> tuple:
        run = self.run
        args = [self.positions, self.velocities, run.anchor]
        after = None
        if method == "forces":
            args += [run.held, run.terrain]
            # ContactModel's forces on a free_force of one's own: the free grippers'
            # friction state, kept after the call (a part that fails later in the step
            # ends the run, so the state of that step does not matter)
            feet = run.feet if forces_take_feet(gripper) else None
            if feet is not None:
                args.append(feet)

                def after() -> None:
                    feet.commit(feet.staged)

        return args, [None] * len(args), -1, self.forces, after, (None, None)

    def _breaks_call(self, _gripper, _method) -> tuple:
        run = self.run
        # the Python stepper passes the step's forces as a new array
        makers = [self.total.copy, None, None]
        return [None, run.normal, run.held], makers, -1, self.broken, None, (None, None)

    def _torques_call(self, _controller, _method) -> tuple:
        run = self.run
        jq, jv = as_slice(run.jq), as_slice(run.jv)
        # the state's joint parts as the Python stepper passes them: views of the run's
        # state, which the kernel updates in place (indexed anew if not a slice)
        q, v = run.q, run.v
        if isinstance(jq, slice) and isinstance(jv, slice):
            angles, rates, makers = q[jq], v[jv], [None, None]
        else:
            angles, rates = None, None
            makers = [lambda: q[jq], lambda: v[jv]]
        args = [None, angles, rates, self.angles_desired, self.rates_desired, run.state]
        targets = (self.angles_desired, self.rates_desired)
        return args, [None, *makers, None, None, None], 0, self.out_torques, None, targets

    def _bodies_call(self, _law, _method) -> tuple:
        # the law's arguments: the first rows of each (pycall.cpp slices them by the
        # number of spheres in the rock), as BodyTouch passes them
        b = self.body
        args = [b[name] for name in ("points", "velocities", "depth", "normals", "anchors")]
        args.append(b["sticking"])
        return args, [None] * 6, -1, b["forces"], None, (None, None), b["new_anchors"]

    def failure(self, step: int) -> tuple[str, BaseException | None]:
        """The one line of a part's failure at ``step`` (the kernel's stop 4), and what
        it raised."""
        which, code, index = self.kernel.part_failure()
        run = self.run
        part, kind = {3: (run.controller, "controller"), 4: (self.law, "body contact")}.get(
            which, (run.gripper, "gripper")
        )
        method = {1: self.force, 2: "breaks", 3: "torques", 4: "forces"}[which]
        exc = None
        if self.errors:  # a Python part's: what it raised, or why its result would not do
            said = self.errors[0]
            raised = isinstance(said, BaseException)
            why, exc = (part_raised(said), said) if raised else (said, None)
        elif code == -1:  # the kernel checked the output
            why = f"returned a non-finite value (output {index})"
        else:  # a compiled part's own code
            why = f"returned the error code {code}"
        return part_failure(kind, part, method, why, step, run.dt), exc


def _converter(out: np.ndarray, errors: list):
    """What pycall.cpp calls with a Python part's result that is not an array of
    ``out``'s type and shape, C-contiguous (which it copies itself): the Python
    stepper's casting into ``out`` where the result has ``out``'s shape and is finite
    (0), else why not appended to ``errors`` (1)."""
    shape = out.shape

    def convert(result, _rows) -> int:
        why = wrong_output(result, shape) if out.dtype == np.float64 else None
        if why is None and np.shape(result) != shape:
            why = f"returned an array of shape {np.shape(result)}, not {shape}"
        if why is not None:
            errors.append(why)
            return 1
        out[...] = result
        return 0

    return convert


def _pair(forces: np.ndarray, anchors: np.ndarray, errors: list):
    """:func:`_converter` of a body law's result: a pair of (rows, 3) arrays, to the
    first rows of ``forces`` and ``anchors``."""

    def convert(result, rows) -> int:
        why = wrong_body_forces(result, rows)
        if why is not None:
            errors.append(why)
            return 1
        forces[:rows], anchors[:rows] = result
        return 0

    return convert
