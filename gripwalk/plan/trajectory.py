"""Trajectories of the paper's Sec. 3.2: cubic splines (Eq. (3)-(4)) and linear paths,
and quintic (minimum-jerk) segments beyond the paper; the swings and the base path made
of them are in :mod:`gripwalk.plan.swings`.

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

from gripwalk import moved
from gripwalk.errors import ConfigurationError, check_number, require

TRAJECTORY_SHAPES: tuple[str, ...] = ("spline", "linear", "quintic")
"""Trajectory shapes: the paper's smooth cubic splines, straight lines at constant
velocity, or quintics that also start and end at rest in acceleration (a minimum-jerk
swing: the gripper lands with no acceleration, where the spline's jumps)."""

#: The highest degree of a segment's polynomial (the kernel's paths take the same).
MAX_DEGREE = 15
_TIME_TOLERANCE = 1e-9  # relative; segments closer than this in time are contiguous

Array = NDArray[np.float64]
Evaluation = tuple[Array, Array, Array]


def check_times(t0: float, tf: float) -> tuple[float, float]:
    """A segment's start and end times [s], checked finite and ``tf > t0``."""
    t0, tf = check_number("t0", t0, "s"), check_number("tf", tf, "s")
    if not tf > t0:  # (the messages here are built only when they are raised)
        raise ConfigurationError(f"tf must be greater than t0, got t0={t0}, tf={tf}")
    return t0, tf


def as_array(name: str, value: ArrayLike) -> Array:
    """``value`` as a float array, checked real and finite (the error names ``name``)."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be real numbers, got {value!r}") from None
    if not np.isfinite(array).all():
        raise ConfigurationError(f"{name} must be finite, got {array.tolist()}")
    return array


def as_points(x0: ArrayLike, xf: ArrayLike, size: int | None = None) -> tuple[Array, Array]:
    """Validate two positions: 1-D (scalars become (1,)), equal shapes, ``size`` long if given."""
    points = tuple(np.atleast_1d(as_array(n, x)) for n, x in (("x0", x0), ("xf", xf)))
    for name, point in zip(("x0", "xf"), points, strict=True):
        ok = point.shape == (size,) if size else point.ndim == 1
        if not ok:
            wanted = f"a {size}-vector" if size else "a scalar or a 1-D vector"
            raise ConfigurationError(f"{name} must be {wanted}, got shape {point.shape}")
    x0, xf = points
    if x0.shape != xf.shape:
        raise ConfigurationError(f"x0 and xf must have one shape, got {x0.shape}, {xf.shape}")
    return x0, xf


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
    t0, tf = check_times(t0, tf)
    arrays = [as_array(n, x) for n, x in (("x0", x0), ("xf", xf), ("v0", v0), ("vf", vf))]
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
    t0, tf = check_times(t0, tf)
    names = ("x0", "xf", "v0", "vf", "acc0", "accf")
    arrays = [as_array(n, x) for n, x in zip(names, (x0, xf, v0, vf, acc0, accf), strict=True)]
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
    t0, tf = check_times(segment.t0, segment.tf)
    a = as_array("coefficients", segment.coefficients)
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
        t0, tf = check_times(self.t0, self.tf)
        x0, xf = as_points(self.x0, self.xf)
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


def __getattr__(name: str) -> object:
    # the swings' names, in gripwalk.plan.swings since 0.2 (gripwalk.moved)
    return moved.moved_name(__name__, name)
