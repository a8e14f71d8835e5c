"""Compiled parts of one's own: a gripper law or a controller whose per-step method is
compiled with `numba <https://numba.pydata.org>`_ (the optional extra
``pip install 'gripwalk[compiled]'``) and called by the native kernel with no Python
at all, at the built-in parts' speed.

The method is written once, as a plain function of numbers and arrays, and decorated
in the part's class::

    @dataclass(frozen=True)
    class StiffeningSpring(ContactModel):
        cubic: float = 3.0e6  # [N/m^3]

        @compiled_grip_force(params=("stiffness", "damping", "cubic"))
        def grip_force(params, positions, velocities, anchors, out):
            k, d, k3 = params[0], params[1], params[2]
            for i in range(positions.shape[0]):
                for a in range(3):
                    x = positions[i, a] - anchors[i, a]
                    out[i, a] = -k * x - k3 * x * x * x - d * velocities[i, a]

``params`` is a float64 array of the part's attributes named in ``params=`` (read
once per run), and the function writes its result into ``out``. The part's method
then works as any other (``gripper.grip_force(p, v, x_c)`` returns the forces): the
Python stepper and a direct call run the function as a numba ``njit`` function, the
native kernel as a numba ``cfunc`` of its C signature (:mod:`gripwalk.engine.native.parts`),
so the formula the tests check is the formula that runs.

Why numba rather than a C++ source compiled with the kernel: a researcher writes
Python, the same function serves the reference and the kernel, and numba's ``cfunc``
gives a C function pointer with no Python at call time, in the same process, with no
compiler to set up. A compiled function must not raise (numba's ``cfunc`` cannot pass
an exception on); a non-finite output still stops the run with a
:class:`~gripwalk.errors.PartError`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

import numpy as np

from gripwalk.errors import ConfigurationError, GripwalkError
from gripwalk.model.robot import N_LEGS

#: The methods that can be compiled, and the arguments of their function after
#: ``params``.
SIGNATURES = {
    "grip_force": "positions (n, 3), velocities (n, 3), anchors (n, 3), out (n, 3)",
    "torques": "t, angles, rates, angles_desired, rates_desired (n,), states (4,) int8, out (n,)",
}


def _numba():
    try:
        import numba
    except ImportError as exc:
        raise GripwalkError(
            "a compiled part needs numba: pip install 'gripwalk[compiled]' (or numba)"
        ) from exc
    return numba


class CompiledMethod:
    """A part's method compiled by numba (made by :func:`compiled_grip_force` or
    :func:`compiled_torques`): on an instance, the method itself; to the native
    kernel, a C function (:meth:`native`)."""

    def __init__(self, function: Callable, method: str, params: Sequence[str]) -> None:
        if method not in SIGNATURES:
            raise ConfigurationError(
                f"a compiled method must be one of {', '.join(SIGNATURES)}, got {method!r}"
            )
        params = tuple(params)
        if not all(isinstance(name, str) and name.isidentifier() for name in params):
            raise ConfigurationError(f"params must name the part's attributes, got {params!r}")
        self.function, self.method, self.params = function, method, params
        self.__doc__ = function.__doc__
        self._lock = threading.RLock()
        self._jit = self._cfunc = None

    def __set_name__(self, owner: type, name: str) -> None:
        if name != self.method:
            raise ConfigurationError(
                f"{owner.__name__}.{name}: a compiled {self.method} must be the part's "
                f"{self.method} method"
            )

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        if self.method == "grip_force":

            def grip_force(position_world, velocity_world, anchor_world):
                out = np.empty(np.shape(position_world))
                self.jit()(
                    self.values(instance),
                    np.ascontiguousarray(position_world, dtype=np.float64),
                    np.ascontiguousarray(velocity_world, dtype=np.float64),
                    np.ascontiguousarray(anchor_world, dtype=np.float64),
                    out,
                )
                return out

            return grip_force

        def torques(t, angles, rates, angles_desired, rates_desired, gripper_state):
            out = np.empty(np.shape(angles))
            self.jit()(
                self.values(instance),
                float(t),
                *(np.ascontiguousarray(a, dtype=np.float64) for a in (angles, rates)),
                *(
                    np.ascontiguousarray(a, dtype=np.float64)
                    for a in (angles_desired, rates_desired)
                ),
                np.asarray(gripper_state, dtype=np.int8),
                out,
            )
            return out

        return torques

    def values(self, part) -> np.ndarray:
        """The function's ``params``: the part's attributes, float64."""
        try:
            return np.array([float(getattr(part, name)) for name in self.params])
        except (AttributeError, TypeError, ValueError) as exc:
            raise ConfigurationError(
                f"{type(part).__name__}: the params {self.params!r} of its compiled "
                f"{self.method} must be numbers among its attributes ({exc})"
            ) from exc

    def jit(self):
        """The function as a numba njit function (compiled on first use)."""
        with self._lock:
            if self._jit is None:
                self._jit = _numba().njit(cache=False)(self.function)
            return self._jit

    def native(self, part) -> tuple[int, np.ndarray]:
        """The kernel's C function of this method (a numba cfunc of the signature of
        :data:`gripwalk.engine.native.parts.GRIP_FUNCTION` or ``TORQUES_FUNCTION``, compiled
        on first use) and its context: ``part``'s params, which the caller keeps
        alive for the run."""
        values = self.values(part)
        with self._lock:
            if self._cfunc is None:
                self._cfunc = self._make_cfunc()
        return self._cfunc.address, values

    def _make_cfunc(self):
        numba = _numba()
        from numba import carray, types

        law = self.jit()
        n_params = len(self.params)
        f64 = types.CPointer(types.float64)
        if self.method == "grip_force":
            signature = types.intc(
                f64, types.int64, types.float64, types.intc, f64, f64, f64, f64, f64
            )

            def grip(ctx, step, t, n, positions, velocities, anchors, held, out):
                law(
                    carray(ctx, n_params),
                    carray(positions, (n, 3)),
                    carray(velocities, (n, 3)),
                    carray(anchors, (n, 3)),
                    carray(out, (n, 3)),
                )
                return 0

            return numba.cfunc(signature)(grip)
        states_type = types.CPointer(types.int8)
        signature = types.intc(
            f64, types.int64, types.float64, types.intc, f64, f64, f64, f64, states_type, f64
        )

        def torques(ctx, step, t, n, angles, rates, angles_desired, rates_desired, states, out):
            law(
                carray(ctx, n_params),
                t,
                carray(angles, n),
                carray(rates, n),
                carray(angles_desired, n),
                carray(rates_desired, n),
                carray(states, N_LEGS),
                carray(out, n),
            )
            return 0

        return numba.cfunc(signature)(torques)


def compiled_grip_force(params: Sequence[str] = ()) -> Callable[[Callable], CompiledMethod]:
    """Decorate a gripper model's ``grip_force`` written as
    ``function(params, positions, velocities, anchors, out)`` (Eq. (2)'s place: the
    force [N] on each held gripper, world frame; module doc) to run compiled.

    Args:
        params: the part's attributes the function reads, in order, as ``params[i]``.
    """
    return lambda function: CompiledMethod(function, "grip_force", params)


def compiled_torques(params: Sequence[str] = ()) -> Callable[[Callable], CompiledMethod]:
    """Decorate a controller's ``torques`` written as ``function(params, t, angles,
    rates, angles_desired, rates_desired, states, out)`` (the joints' torques [N m]
    into ``out``; ``states`` the grippers' states as int8) to run compiled.

    Args:
        params: the part's attributes the function reads, in order, as ``params[i]``.
    """
    return lambda function: CompiledMethod(function, "torques", params)
