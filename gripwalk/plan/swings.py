"""Swing shapes: the path a gripper takes from one foothold to the next, by name.

The built-in swings of the paper's Sec. 3.2 (two cubics of Eq. (4) through the
intermediary point, or two straight segments) and the quintic minimum-jerk swing beyond
it, under the names a scenario's ``trajectory`` gives (:data:`SWING_PATHS`, open to
``gripwalk.register("swing", ...)``); a swing of free shape (:class:`SwingShape`, the
gait optimisation's 13 numbers); and the base path of one cycle in the same shapes.
Each is a :class:`~gripwalk.plan.trajectory.Path` of polynomial segments, so it runs in
the compiled loop as the built-ins do.

Positions are in [m], velocities in [m/s], accelerations in [m/s^2], times in [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gripwalk.errors import ConfigurationError, check_number, require
from gripwalk.plan.trajectory import (
    TRAJECTORY_SHAPES,
    Array,
    CubicSegment,
    LinearSegment,
    Path,
    PolynomialSegment,
    as_array,
    as_points,
    check_times,
)

_E_Z = np.array([0.0, 0.0, 1.0])


def _check_shape(shape: str) -> None:
    from gripwalk import registry

    registry.check("swing", shape, "trajectory")


def swing_path(
    x0: ArrayLike, xf: ArrayLike, t0: float, tf: float, step_height: float, shape: str = "spline"
) -> Path:
    """The swing of a gripper through the intermediary point (paper Fig. 5 and Fig. 8).

    The path passes ``x0`` at ``t0``, the intermediary point
    ``x_i = (x0 + xf) / 2 + step_height * e_z`` (``e_z`` the world z axis) at
    ``t_i = (t0 + tf) / 2``, and ``xf`` at ``tf``.

    ``shape="spline"``: two cubics of Eq. (4), with zero velocity at ``t0`` and
    ``tf`` and, at ``x_i``, the average travelling velocity taken as the vector
    ``(xf - x0) / (tf - t0)``; position and velocity are continuous.
    ``shape="linear"``: two constant-velocity straight segments through the same
    three points (the velocity jumps at ``t0``, ``t_i`` and ``tf``).
    ``shape="quintic"``: two quintics (:meth:`PolynomialSegment.quintic`) through the
    same points with the spline's velocities and zero acceleration at ``t0``, ``t_i``
    and ``tf``: position, velocity and acceleration continuous, the gripper lifting
    off and landing at rest in acceleration (a minimum-jerk swing through ``x_i``).
    Another name: the swing of :data:`SWING_PATHS` registered under it.

    Args:
        x0: start position, 3-vector in the world frame [m].
        xf: end position, 3-vector in the world frame [m].
        t0: start time of the swing [s].
        tf: end time of the swing [s], greater than ``t0``.
        step_height: height H of ``x_i`` above the midpoint of ``x0`` and ``xf`` [m], >= 0.
        shape: one of :data:`TRAJECTORY_SHAPES`.

    Raises:
        ConfigurationError: on an unknown shape, ``tf <= t0``, a negative step height,
            or points that are not finite 3-vectors.
    """
    _check_shape(shape)
    t0, tf = check_times(t0, tf)
    x0, xf = as_points(x0, xf, size=3)
    height = check_number("step_height", step_height, "m", minimum=0.0)
    return SWING_PATHS[shape](x0, xf, t0, tf, height)


def _apex(x0: Array, xf: Array, t0: float, tf: float, height: float):
    """The intermediary point ``x_i`` and its time ``t_i`` (Fig. 5)."""
    return 0.5 * (x0 + xf) + height * _E_Z, 0.5 * (t0 + tf)


def _smooth_swing(segment):
    """The swing of two ``segment``s (a constructor of ``(x0, x1, v0, v1, t0, t1)``)
    through the apex, at rest at both ends and at the average velocity there."""

    def swing(x0: Array, xf: Array, t0: float, tf: float, height: float) -> Path:
        xi, ti = _apex(x0, xf, t0, tf, height)
        vi, rest = (xf - x0) / (tf - t0), np.zeros(3)
        return Path([segment(x0, xi, rest, vi, t0, ti), segment(xi, xf, vi, rest, ti, tf)])

    return swing


def _linear_swing(x0: Array, xf: Array, t0: float, tf: float, height: float) -> Path:
    xi, ti = _apex(x0, xf, t0, tf, height)
    return Path([LinearSegment(t0, ti, x0, xi), LinearSegment(ti, tf, xi, xf)])


#: The swings by name (the ``trajectory`` a scenario names): ``path(x0, xf, t0, tf,
#: step_height) -> Path`` with checked 3-vectors and times; one's own are added by
#: ``gripwalk.register("swing", name, path)`` (:mod:`gripwalk.registry`). A path of
#: polynomial segments runs in the compiled loop as the built-ins do.
SWING_PATHS = {
    "spline": _smooth_swing(CubicSegment.from_boundary),
    "linear": _linear_swing,
    "quintic": _smooth_swing(PolynomialSegment.quintic),
}


def check_swing_entry(name: str, path: object, source: str = "") -> object:
    """A swing of one's own (``gripwalk.register("swing", name, path)``), evaluated once
    on a 5 cm step with H = 3 cm: it must be a function of ``(x0, xf, t0, tf,
    step_height)`` returning a :class:`Path` of 3-vectors from ``x0`` at ``t0`` to
    ``xf`` at ``tf``.

    Raises:
        ConfigurationError: the function fails that, or raises (its error named).
    """
    from gripwalk.registry import check_callable

    check_callable("swing", name, path, 5)
    x0, xf = np.array([0.1, 0.2, 0.0]), np.array([0.15, 0.2, 0.0])
    try:
        made = path(x0, xf, 1.0, 1.5, 0.03)
    except Exception as exc:  # a user's code: its error in one line
        raise ConfigurationError(
            f"swing {name!r} raised on a 5 cm step: {type(exc).__name__}: {exc}"
        ) from None
    if not isinstance(made, Path) or made.dimension != 3:
        raise ConfigurationError(
            f"swing {name!r} must return a gripwalk.plan.trajectory.Path of 3-vectors, got "
            f"{type(made).__name__}"
        )
    gaps = [
        f"{what} {value:g} s instead of {want:g} s"
        for what, value, want in (("starts at", made.t0, 1.0), ("ends at", made.tf, 1.5))
        if abs(value - want) > 1e-9
    ]
    for what, value, want in (("start", made.start, x0), ("end", made.end, xf)):
        if not np.allclose(value, want, atol=1e-9):
            gaps.append(f"its {what} is {np.round(value, 6).tolist()} instead of {want.tolist()}")
    if gaps:
        raise ConfigurationError(
            f"swing {name!r} must go from x0 at t0 to xf at tf; on a 5 cm step it "
            + "; ".join(gaps)
        )
    return path


#: How far under the line between its footholds a swing shape's path may go, in step
#: heights H (:meth:`SwingShape.lowest`; 0.02 H is 0.6 mm at the presets' 3 cm): further
#: is planned into the rock, and :func:`~gripwalk.studies.gait_optimisation.optimize_gait`
#: refuses it.
DIP_TOLERANCE = 0.02


@dataclass(frozen=True)
class SwingShape:
    """A swing's shape of one's own: two quintics through an apex (issue 33).

    In the swing's own units, the gripper is at ``x0 + u d + w H e_z`` at the fraction
    ``tau = (t - t0) / Ts`` of the swing (``d = xf - x0`` the step, ``H`` the step
    height, ``Ts = tf - t0``): ``u`` runs from 0 to 1 and ``w`` from 0 to 0 and back.
    The path takes the first ``duration`` of the swing's time (``Ts`` below is that
    share; the gripper then waits at rest over its foothold until the touch-down: a
    soft joint servo that lags its reference lands nearer the foothold), starts and
    ends at rest and passes the apex ``(u, w) = (apex_advance,
    apex_height)`` at ``tau = apex_time`` with the speed ``u' = apex_speed`` (in
    ``d / Ts``) and ``w' = 0``; each half is the quintic (the minimum-jerk polynomial)
    of its end positions, velocities and accelerations (``u''`` in ``d / Ts^2``,
    ``w''`` in ``H / Ts^2``), so that the shape's parameters are its boundary values.
    The apex is at least ``H`` above the line between the footholds while
    ``apex_height >= 1`` (the swing's clearance kept).

    The paper's spline is one point of it (:meth:`spline`: a cubic is the quintic of
    its own boundary values), the quintic shape of :func:`swing_path` another
    (:meth:`quintic`: every acceleration 0); :attr:`vector` and :meth:`from_vector`
    give the parameters as an array in :data:`SWING_PARAMETERS`' order (an
    optimiser's). Accelerations are ``(along, up)`` pairs; the apex's two (before
    and after) may differ, as the spline's do.
    """

    duration: float = 1.0
    apex_time: float = 0.5
    apex_advance: float = 0.5
    apex_height: float = 1.0
    apex_speed: float = 1.0
    lift_acceleration: tuple[float, float] = (8.0, 24.0)
    apex_acceleration_before: tuple[float, float] = (-4.0, -24.0)
    apex_acceleration_after: tuple[float, float] = (4.0, -24.0)
    land_acceleration: tuple[float, float] = (-8.0, 24.0)

    def __post_init__(self) -> None:
        for name in ("duration", "apex_time", "apex_advance", "apex_height", "apex_speed"):
            object.__setattr__(self, name, check_number(name, getattr(self, name)))
        require(0.0 < self.duration <= 1.0, f"duration must be in (0, 1], got {self.duration!r}")
        require(0.0 < self.apex_time < 1.0, f"apex_time must be in (0, 1), got {self.apex_time!r}")
        for name in _ACCELERATIONS:
            pair = as_array(name, getattr(self, name))
            require(pair.shape == (2,), f"{name} must be an (along, up) pair, got {pair.tolist()}")
            object.__setattr__(self, name, (float(pair[0]), float(pair[1])))

    @classmethod
    def spline(cls) -> SwingShape:
        """The paper's spline (:func:`swing_path` with ``shape="spline"``)."""
        return cls()

    @classmethod
    def quintic(cls) -> SwingShape:
        """The quintic shape of :func:`swing_path`: at rest in acceleration at the
        lift-off, the apex and the touch-down."""
        rest = (0.0, 0.0)
        return cls(
            lift_acceleration=rest,
            apex_acceleration_before=rest,
            apex_acceleration_after=rest,
            land_acceleration=rest,
        )

    @property
    def vector(self) -> Array:
        """The parameters as one array, in :data:`SWING_PARAMETERS`' order."""
        values = [getattr(self, name) for name in SWING_FIELDS]
        singles = values[:_SINGLES]
        return np.array(singles + [v for pair in values[_SINGLES:] for v in pair], dtype=float)

    @classmethod
    def from_vector(cls, vector: ArrayLike) -> SwingShape:
        """The shape of :attr:`vector`'s array (13 numbers)."""
        v = as_array("vector", vector).ravel()
        n = len(SWING_PARAMETERS)
        require(v.size == n, f"vector must have {n} numbers, got {v.size}")
        pairs = [tuple(v[_SINGLES + 2 * k : _SINGLES + 2 + 2 * k]) for k in range(4)]
        return cls(*v[:_SINGLES], *pairs)

    def lowest(self, samples: int = 2001) -> tuple[float, float]:
        """The path's lowest point relative to the line between its footholds: ``(height
        [in step heights H; below 0: under the line], phase [0 at lift-off, 1 at the
        swing's end])``. The shape's height above the line scales with H and its time
        with the swing's, so the pair is the shape's own (the spline's: 0 at the
        footholds). A path under the line runs into the rock it was planned over,
        unless the joints lag behind it."""
        t = np.linspace(0.0, 1.0, int(samples))
        height = self.path(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.0, 1.0, 1.0).positions(t)
        k = int(np.argmin(height[:, 2]))
        return float(height[k, 2]), float(t[k])

    def path(self, x0: ArrayLike, xf: ArrayLike, t0: float, tf: float, step_height: float) -> Path:
        """The swing from ``x0`` at ``t0`` to ``xf`` at ``tf`` [m, s] with the step
        height ``step_height`` [m] (the arguments of :func:`swing_path`)."""
        t0, tf = check_times(t0, tf)
        x0, xf = as_points(x0, xf, size=3)
        height = check_number("step_height", step_height, "m", minimum=0.0)
        d, up, ts = xf - x0, height * _E_Z, self.duration * (tf - t0)

        def point(u: float, w: float) -> Array:
            return x0 + u * d + w * up

        def acceleration(pair: tuple[float, float]) -> Array:
            return (pair[0] * d + pair[1] * up) / ts**2

        ta = t0 + self.apex_time * ts
        xa, va, rest = point(self.apex_advance, self.apex_height), self.apex_speed * d / ts, 0 * d
        lift = PolynomialSegment.quintic(
            x0,
            xa,
            rest,
            va,
            t0,
            ta,
            acceleration(self.lift_acceleration),
            acceleration(self.apex_acceleration_before),
        )
        end = t0 + ts if self.duration < 1.0 else tf
        land = PolynomialSegment.quintic(
            xa,
            xf,
            va,
            rest,
            ta,
            end,
            acceleration(self.apex_acceleration_after),
            acceleration(self.land_acceleration),
        )
        if end >= tf:
            return Path([lift, land])
        return Path([lift, land, PolynomialSegment(end, tf, xf[None, :])])  # at rest


#: :class:`SwingShape`'s fields, in order.
SWING_FIELDS: tuple[str, ...] = (
    "duration",
    "apex_time",
    "apex_advance",
    "apex_height",
    "apex_speed",
    "lift_acceleration",
    "apex_acceleration_before",
    "apex_acceleration_after",
    "land_acceleration",
)
_SINGLES = 5  # the fields of one number; the rest are (along, up) pairs
_ACCELERATIONS = SWING_FIELDS[_SINGLES:]
#: The 13 numbers of :attr:`SwingShape.vector`, by name.
SWING_PARAMETERS: tuple[str, ...] = SWING_FIELDS[:_SINGLES] + tuple(
    f"{name}_{axis}" for name in _ACCELERATIONS for axis in ("along", "up")
)


def base_path(x0: ArrayLike, xf: ArrayLike, t0: float, tf: float, shape: str = "spline") -> Path:
    """The base motion of one cycle, from ``x0`` at ``t0`` to ``xf`` at ``tf``.

    ``shape="spline"``: one cubic of Eq. (4) with zero velocity at both ends;
    ``shape="linear"``: one constant-velocity segment; ``shape="quintic"``: one
    quintic at rest in velocity and acceleration at both ends (minimum jerk);
    a swing registered by a user (:data:`SWING_PATHS`): the spline's base.

    Args:
        x0: start position [m], scalar or (D,).
        xf: end position [m], same shape as ``x0``.
        t0: start time [s].
        tf: end time [s], greater than ``t0``.
        shape: one of :data:`TRAJECTORY_SHAPES`.

    Raises:
        ConfigurationError: on an unknown shape, ``tf <= t0`` or bad positions.
    """
    _check_shape(shape)
    t0, tf = check_times(t0, tf)
    x0, xf = as_points(x0, xf)
    if shape not in TRAJECTORY_SHAPES:
        shape = "spline"
    if shape == "linear":
        return Path([LinearSegment(t0, tf, x0, xf)])
    rest = np.zeros_like(x0)
    if shape == "quintic":
        return Path([PolynomialSegment.quintic(x0, xf, rest, rest, t0, tf)])
    return Path([CubicSegment.from_boundary(x0, xf, rest, rest, t0, tf)])
