"""Trajectories of the paper's Sec. 3.2: cubic splines (Eq. (3)-(4)) and linear paths,
and quintic (minimum-jerk) swings beyond the paper.

A :class:`Path` is piecewise in time: contiguous segments, each a polynomial in
``t - t0`` (Eq. (3) is degree 3); a :class:`CubicSegment` holds the coefficients of
Eq. (4), a :class:`LinearSegment` moves at constant velocity, a
:class:`PolynomialSegment` has any degree (a :meth:`PolynomialSegment.quintic` meets
a position, velocity and acceleration at each end). The native kernel follows paths
of any degree (``gripwalk/engine/native/targets.cpp``).
Paths are evaluated for a whole array of times at once: every trajectory is
planned for all time steps before the simulation loop.

Positions are in [m], velocities in [m/s], accelerations in [m/s^2], times in [s].
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gripwalk.errors import ConfigurationError, check_number, require

TRAJECTORY_SHAPES: tuple[str, ...] = ("spline", "linear", "quintic")
"""Trajectory shapes: the paper's smooth cubic splines, straight lines at constant
velocity, or quintics that also start and end at rest in acceleration (a minimum-jerk
swing: the gripper lands with no acceleration, where the spline's jumps)."""

_E_Z = np.array([0.0, 0.0, 1.0])
#: The highest degree of a segment's polynomial (the kernel's paths take the same).
MAX_DEGREE = 15
_TIME_TOLERANCE = 1e-9  # relative; segments closer than this in time are contiguous

Array = NDArray[np.float64]
Evaluation = tuple[Array, Array, Array]


def _check_times(t0: float, tf: float) -> tuple[float, float]:
    t0, tf = check_number("t0", t0, "s"), check_number("tf", tf, "s")
    if not tf > t0:  # (the messages here are built only when they are raised)
        raise ConfigurationError(f"tf must be greater than t0, got t0={t0}, tf={tf}")
    return t0, tf


def _as_array(name: str, value: ArrayLike) -> Array:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be real numbers, got {value!r}") from None
    if not np.isfinite(array).all():
        raise ConfigurationError(f"{name} must be finite, got {array.tolist()}")
    return array


def _as_points(x0: ArrayLike, xf: ArrayLike, size: int | None = None) -> tuple[Array, Array]:
    """Validate two positions: 1-D (scalars become (1,)), equal shapes, ``size`` long if given."""
    points = tuple(np.atleast_1d(_as_array(n, x)) for n, x in (("x0", x0), ("xf", xf)))
    for name, point in zip(("x0", "xf"), points, strict=True):
        ok = point.shape == (size,) if size else point.ndim == 1
        if not ok:
            wanted = f"a {size}-vector" if size else "a scalar or a 1-D vector"
            raise ConfigurationError(f"{name} must be {wanted}, got shape {point.shape}")
    x0, xf = points
    if x0.shape != xf.shape:
        raise ConfigurationError(f"x0 and xf must have one shape, got {x0.shape}, {xf.shape}")
    return x0, xf


def _check_shape(shape: str) -> None:
    from gripwalk import registry

    registry.check("swing", shape, "trajectory")


def _contiguous(tf: float, t0: float) -> bool:
    return abs(t0 - tf) <= _TIME_TOLERANCE * max(1.0, abs(tf), abs(t0))


def _read_only(array: ArrayLike) -> Array:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


def _evaluate_polynomial(coefficients: Array, dt: Array) -> Evaluation:
    """Eq. (3) and its derivatives; ``coefficients[..., k, :]`` multiplies ``dt**k``.

    Degree 3 (4 rows) as Eq. (3) is written; any other degree by Horner's rule, the
    derivatives too (``targets.cpp``'s ``evaluate`` mirrors both, operation by
    operation)."""
    h = dt[..., None]
    rows = coefficients.shape[-2]
    if rows == 4:
        a0, a1, a2, a3 = (coefficients[..., k, :] for k in range(4))
        position = a0 + h * (a1 + h * (a2 + h * a3))
        velocity = a1 + h * (2.0 * a2 + 3.0 * h * a3)
        acceleration = 2.0 * a2 + 6.0 * h * a3
        return position, velocity, acceleration
    a = [coefficients[..., k, :] for k in range(rows)]
    degree = rows - 1
    position = a[degree]
    for k in range(degree - 1, -1, -1):
        position = a[k] + h * position
    velocity = degree * a[degree] if degree >= 1 else 0.0 * a[0]
    for k in range(degree - 1, 0, -1):
        velocity = k * a[k] + h * velocity
    acceleration = degree * (degree - 1) * a[degree] if degree >= 2 else 0.0 * a[0]
    for k in range(degree - 1, 1, -1):
        acceleration = (k * (k - 1)) * a[k] + h * acceleration
    shape = np.broadcast_shapes(np.shape(h), np.shape(a[0]))
    return tuple(np.broadcast_to(x, shape).copy() for x in (position, velocity, acceleration))


def cubic_coefficients(
    x0: ArrayLike, xf: ArrayLike, v0: ArrayLike, vf: ArrayLike, t0: float, tf: float
) -> tuple[Array, Array, Array, Array]:
    """Coefficients ``(a0, a1, a2, a3)`` of the cubic of Eq. (3), by Eq. (4).

    Positions and velocities broadcast against each other (scalars, 3-vectors, ...).

    Args:
        x0: position at ``t0`` [m].
        xf: position at ``tf`` [m].
        v0: velocity at ``t0`` [m/s].
        vf: velocity at ``tf`` [m/s].
        t0: initial time [s].
        tf: final time [s], greater than ``t0``.

    Returns:
        Four arrays of the broadcast shape, in [m], [m/s], [m/s^2], [m/s^3].

    Raises:
        ConfigurationError: if ``tf <= t0``, or an input is not finite or does not broadcast.
    """
    t0, tf = _check_times(t0, tf)
    arrays = [_as_array(n, x) for n, x in (("x0", x0), ("xf", xf), ("v0", v0), ("vf", vf))]
    try:
        x0, xf, v0, vf = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(str(array.shape) for array in arrays)
        raise ConfigurationError(f"x0, xf, v0, vf must broadcast together, got {shapes}") from None
    h = tf - t0
    a2 = (-3.0 * (x0 - xf) - h * (2.0 * v0 + vf)) / h**2
    a3 = (2.0 * (x0 - xf) + h * (v0 + vf)) / h**3
    return np.array(x0), np.array(v0), a2, a3


def quintic_coefficients(
    x0: ArrayLike,
    xf: ArrayLike,
    v0: ArrayLike,
    vf: ArrayLike,
    acc0: ArrayLike,
    accf: ArrayLike,
    t0: float,
    tf: float,
) -> tuple[Array, ...]:
    """Coefficients ``(a0, ..., a5)`` of the quintic in ``t - t0`` with position,
    velocity and acceleration given at both ends (the minimum-jerk polynomial between
    them: the Euler-Lagrange equation of the integrated squared jerk is
    ``x^(6) = 0``).

    Args:
        x0, xf: positions at ``t0`` and ``tf`` [m].
        v0, vf: velocities [m/s].
        acc0, accf: accelerations [m/s^2].
        t0: initial time [s].
        tf: final time [s], greater than ``t0``.

    Returns:
        Six arrays of the broadcast shape, in [m], [m/s], ..., [m/s^5].

    Raises:
        ConfigurationError: if ``tf <= t0``, or an input is not finite or does not broadcast.
    """
    t0, tf = _check_times(t0, tf)
    names = ("x0", "xf", "v0", "vf", "acc0", "accf")
    arrays = [_as_array(n, x) for n, x in zip(names, (x0, xf, v0, vf, acc0, accf), strict=True)]
    try:
        x0, xf, v0, vf, acc0, accf = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(str(array.shape) for array in arrays)
        raise ConfigurationError(
            f"{', '.join(names)} must broadcast together, got {shapes}"
        ) from None
    h = tf - t0
    d = xf - x0 - v0 * h - 0.5 * acc0 * h**2  # what the cubic and higher terms must add
    e = vf - v0 - acc0 * h
    f = accf - acc0
    a3 = (10.0 * d - 4.0 * e * h + 0.5 * f * h**2) / h**3
    a4 = (-15.0 * d + 7.0 * e * h - f * h**2) / h**4
    a5 = (6.0 * d - 3.0 * e * h + 0.5 * f * h**2) / h**5
    return np.array(x0), np.array(v0), 0.5 * acc0, a3, a4, a5


def _set_polynomial(segment, fewest: int, most: int, allowed: str) -> None:
    """Check and freeze a polynomial segment's times and coefficients: a (rows, D)
    array with ``fewest <= rows <= most`` (a 1-D array is D = 1), read-only."""
    t0, tf = _check_times(segment.t0, segment.tf)
    a = _as_array("coefficients", segment.coefficients)
    a = a.reshape(-1, 1) if a.ndim == 1 and fewest <= a.shape[0] <= most else a
    if not (a.ndim == 2 and fewest <= a.shape[0] <= most and a.shape[1] >= 1):
        raise ConfigurationError(f"coefficients must have shape {allowed}, got shape {a.shape}")
    object.__setattr__(segment, "t0", t0)
    object.__setattr__(segment, "tf", tf)
    object.__setattr__(segment, "coefficients", _read_only(a))


class Segment(ABC):
    """A piece of a path on ``[t0, tf]`` [s]: a polynomial in ``t - t0``.

    Subclasses provide ``t0``, ``tf`` and :meth:`polynomial`. :meth:`evaluate`
    extrapolates outside ``[t0, tf]``; a :class:`Path` holds its ends instead.
    """

    t0: float
    tf: float

    @abstractmethod
    def polynomial(self) -> Array:
        """The (K + 1, D) coefficients of the degree-K polynomial (Eq. (3): K = 3, the
        paper's segments give 4 rows): row k multiplies ``(t - t0)**k``."""

    @property
    def dimension(self) -> int:
        """Number D of coordinates."""
        return int(self.polynomial().shape[1])

    @property
    def start(self) -> Array:
        """Position at ``t0``, shape (D,) [m]."""
        return self.polynomial()[0].copy()

    @property
    def end(self) -> Array:
        """Position at ``tf``, shape (D,) [m]."""
        return self.evaluate(self.tf)[0]

    def evaluate(self, t: ArrayLike) -> Evaluation:
        """Position [m], velocity [m/s], acceleration [m/s^2] at times ``t`` [s] of shape S.

        Returns three arrays of shape S + (D,), e.g. (N, D) for t of shape (N,).
        """
        return _evaluate_polynomial(self.polynomial(), np.asarray(t, dtype=float) - self.t0)


@dataclass(frozen=True, eq=False)
class CubicSegment(Segment):
    """The cubic of Eq. (3) on ``[t0, tf]``.

    Attributes:
        t0: initial time [s].
        tf: final time [s], greater than ``t0``.
        coefficients: (4, D) array, row k is ``a_k`` of Eq. (3); a (4,) array means D = 1.
    """

    t0: float
    tf: float
    coefficients: Array

    def __post_init__(self) -> None:
        _set_polynomial(self, 4, 4, "(4, D) with D >= 1")

    @classmethod
    def from_boundary(
        cls, x0: ArrayLike, xf: ArrayLike, v0: ArrayLike, vf: ArrayLike, t0: float, tf: float
    ) -> CubicSegment:
        """The cubic from ``x0`` [m], ``v0`` [m/s] at ``t0`` [s] to ``xf``, ``vf`` at ``tf``.

        Arguments as in :func:`cubic_coefficients`; they must broadcast to a vector.
        """
        a = cubic_coefficients(x0, xf, v0, vf, t0, tf)
        if a[0].ndim > 1:
            raise ConfigurationError(f"x0, xf, v0, vf must broadcast to a vector, got {a[0].shape}")
        return cls(t0, tf, np.stack([np.atleast_1d(ak) for ak in a]))

    def polynomial(self) -> Array:
        """The (4, D) coefficients of Eq. (3)."""
        return self.coefficients


@dataclass(frozen=True, eq=False)
class PolynomialSegment(Segment):
    """A polynomial of any degree K on ``[t0, tf]``: a planner's own swing shape, or the
    quintic of :meth:`quintic`.

    Attributes:
        t0: initial time [s].
        tf: final time [s], greater than ``t0``.
        coefficients: (K + 1, D) array, row k multiplies ``(t - t0)**k``; a (K + 1,)
            array means D = 1.
    """

    t0: float
    tf: float
    coefficients: Array

    def __post_init__(self) -> None:
        _set_polynomial(
            self, 1, MAX_DEGREE + 1, f"(K + 1, D) with 0 <= K <= {MAX_DEGREE} and D >= 1"
        )

    @classmethod
    def quintic(
        cls,
        x0: ArrayLike,
        xf: ArrayLike,
        v0: ArrayLike,
        vf: ArrayLike,
        t0: float,
        tf: float,
        acc0: ArrayLike = 0.0,
        accf: ArrayLike = 0.0,
    ) -> PolynomialSegment:
        """The quintic from ``x0`` [m], ``v0`` [m/s], ``acc0`` [m/s^2] at ``t0`` [s] to
        ``xf``, ``vf``, ``accf`` at ``tf`` (:func:`quintic_coefficients`); the
        accelerations default to rest."""
        a = quintic_coefficients(x0, xf, v0, vf, acc0, accf, t0, tf)
        if a[0].ndim > 1:
            raise ConfigurationError(f"x0, xf, v0, vf must broadcast to a vector, got {a[0].shape}")
        return cls(t0, tf, np.stack([np.atleast_1d(ak) for ak in a]))

    @property
    def degree(self) -> int:
        """The polynomial's degree K (its number of rows less one)."""
        return int(self.coefficients.shape[0]) - 1

    def polynomial(self) -> Array:
        """The (K + 1, D) coefficients."""
        return self.coefficients


@dataclass(frozen=True, eq=False)
class LinearSegment(Segment):
    """A straight segment from ``x0`` at ``t0`` to ``xf`` at ``tf``, at constant velocity.

    Attributes:
        t0: initial time [s].
        tf: final time [s], greater than ``t0``.
        x0: initial position [m], scalar or (D,).
        xf: final position [m], same shape as ``x0``.
    """

    t0: float
    tf: float
    x0: Array
    xf: Array

    def __post_init__(self) -> None:
        t0, tf = _check_times(self.t0, self.tf)
        x0, xf = _as_points(self.x0, self.xf)
        for name, value in (("t0", t0), ("tf", tf), ("x0", _read_only(x0)), ("xf", _read_only(xf))):
            object.__setattr__(self, name, value)

    @property
    def velocity(self) -> Array:
        """The constant velocity ``(xf - x0) / (tf - t0)``, shape (D,) [m/s]."""
        return (self.xf - self.x0) / (self.tf - self.t0)

    def polynomial(self) -> Array:
        """The (4, D) coefficients: ``x0``, the velocity, zeros."""
        zero = np.zeros_like(self.x0)
        return np.stack([self.x0, self.velocity, zero, zero])


class Path:
    """A trajectory made of segments of a common dimension D, contiguous in time.

    Before the first segment the path holds its start position, after the last its
    end position, with zero velocity and acceleration. At a boundary between two
    segments the later one is used.

    Args:
        segments: the segments in time order, each starting when the previous one ends.

    Raises:
        ConfigurationError: if there is no segment, or they differ in dimension or
            are not contiguous in time.
    """

    def __init__(self, segments: Iterable[Segment]) -> None:
        segments = tuple(segments)
        require(len(segments) > 0, "segments must contain at least one segment, got 0")
        for i, segment in enumerate(segments):
            if not isinstance(segment, Segment):
                kind = type(segment).__name__
                raise ConfigurationError(f"segments[{i}] must be a Segment, got {kind}")
        dimensions = [segment.dimension for segment in segments]
        for i in range(1, len(segments)):
            before, segment = segments[i - 1], segments[i]
            if dimensions[i] != dimensions[i - 1]:
                raise ConfigurationError(
                    f"segments must share one dimension, segment {i - 1} has "
                    f"{dimensions[i - 1]} and segment {i} has {dimensions[i]}"
                )
            if not _contiguous(before.tf, segment.t0):
                raise ConfigurationError(
                    f"segments must be contiguous in time: segment {i} starts at "
                    f"t0={segment.t0} s but segment {i - 1} ends at tf={before.tf} s"
                )
        self._segments = segments
        self._t0s = np.array([segment.t0 for segment in segments])
        polynomials = [segment.polynomial() for segment in segments]
        rows = max(4, *(len(a) for a in polynomials))  # degree 3 at least: Eq. (3)'s rows
        self._coefficients = np.stack(
            [np.pad(a, ((0, rows - len(a)), (0, 0))) for a in polynomials]
        )
        self._start = _read_only(segments[0].start)
        self._end = _read_only(segments[-1].end)

    def __len__(self) -> int:
        return len(self._segments)

    def __repr__(self) -> str:
        return f"Path({len(self)} segments, D={self.dimension}, t0={self.t0}, tf={self.tf})"

    @property
    def segments(self) -> tuple[Segment, ...]:
        """The segments in time order."""
        return self._segments

    @property
    def dimension(self) -> int:
        """Number D of coordinates."""
        return int(self._coefficients.shape[2])

    @property
    def degree(self) -> int:
        """The degree of its segments' polynomials, 3 at least (the lower ones padded
        with zeros, as the kernel evaluates them)."""
        return int(self._coefficients.shape[1]) - 1

    @property
    def coefficients(self) -> Array:
        """Every segment's coefficients, (n, degree + 1, D), row k multiplying
        ``(t - t0)**k`` (read-only)."""
        view = self._coefficients.view()
        view.setflags(write=False)
        return view

    @property
    def t0(self) -> float:
        """Start time [s]."""
        return self._segments[0].t0

    @property
    def tf(self) -> float:
        """End time [s]."""
        return self._segments[-1].tf

    @property
    def start(self) -> Array:
        """Position at ``t0``, shape (D,) [m] (read-only)."""
        return self._start

    @property
    def end(self) -> Array:
        """Position at ``tf``, shape (D,) [m] (read-only)."""
        return self._end

    def evaluate(self, t: ArrayLike) -> Evaluation:
        """Position [m], velocity [m/s], acceleration [m/s^2] at times ``t`` [s] of shape S.

        ``t`` may be in any order. Returns three arrays of shape S + (D,), e.g.
        (N, D) for t of shape (N,).
        """
        t = np.asarray(t, dtype=float)
        index = np.clip(np.searchsorted(self._t0s, t, side="right") - 1, 0, len(self) - 1)
        position, velocity, acceleration = _evaluate_polynomial(
            self._coefficients[index], t - self._t0s[index]
        )
        before, after = (t < self.t0)[..., None], (t > self.tf)[..., None]
        if not (before.any() or after.any()):  # every time on the path: nothing to hold
            return position, velocity, acceleration
        position = np.where(before, self._start, np.where(after, self._end, position))
        velocity = np.where(before | after, 0.0, velocity)
        acceleration = np.where(before | after, 0.0, acceleration)
        return position, velocity, acceleration

    def positions(self, t: ArrayLike) -> Array:
        """Positions at times ``t`` [s], shape S + (D,) [m]."""
        return self.evaluate(t)[0]

    def velocities(self, t: ArrayLike) -> Array:
        """Velocities at times ``t`` [s], shape S + (D,) [m/s]."""
        return self.evaluate(t)[1]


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
    t0, tf = _check_times(t0, tf)
    x0, xf = _as_points(x0, xf, size=3)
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
            pair = _as_array(name, getattr(self, name))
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
        v = _as_array("vector", vector).ravel()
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
        t0, tf = _check_times(t0, tf)
        x0, xf = _as_points(x0, xf, size=3)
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
    t0, tf = _check_times(t0, tf)
    x0, xf = _as_points(x0, xf)
    if shape not in TRAJECTORY_SHAPES:
        shape = "spline"
    if shape == "linear":
        return Path([LinearSegment(t0, tf, x0, xf)])
    rest = np.zeros_like(x0)
    if shape == "quintic":
        return Path([PolynomialSegment.quintic(x0, xf, rest, rest, t0, tf)])
    return Path([CubicSegment.from_boundary(x0, xf, rest, rest, t0, tf)])


def concatenate(paths: Sequence[Path]) -> Path:
    """Join consecutive paths into one, e.g. the base path of several cycles.

    Args:
        paths: paths in time order, each starting when the previous one ends.

    Raises:
        ConfigurationError: if ``paths`` is empty, or they are not contiguous in time
            or differ in dimension.
    """
    paths = tuple(paths)
    require(len(paths) > 0, "paths must contain at least one path, got 0")
    for k in range(1, len(paths)):
        before, path = paths[k - 1], paths[k]
        if not _contiguous(before.tf, path.t0):
            raise ConfigurationError(
                f"paths must be contiguous in time: path {k} starts at t0={path.t0} s "
                f"but path {k - 1} ends at tf={before.tf} s"
            )
        if path.dimension != before.dimension:
            raise ConfigurationError(
                f"paths must share one dimension, path {k - 1} has {before.dimension} "
                f"and path {k} has {path.dimension}"
            )
    return Path([segment for path in paths for segment in path.segments])
