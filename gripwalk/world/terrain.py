"""Seeded fractal height fields: the uneven ground the robot walks on.

A :class:`Terrain` is an immutable height field ``z = h(x, y)`` [m] on a regular
grid in the world frame (z up), interpolated by a bicubic interpolating spline
(``scipy.interpolate.RectBivariateSpline``, ``kx = ky = 3``, ``s = 0``): exact at
the nodes, C2 inside the extent, with analytic gradients and normals. Terrains read
from height maps, point clouds and meshes (:mod:`gripwalk.world.terrain_files`) are the
same type, with a :attr:`Terrain.holes` mask of the nodes nobody measured.

The paper's terrain is "based on the fractal surfaces theory" with a roughness of
about one centimetre. :meth:`Terrain.fractal` builds one by spectral synthesis of
fractional Brownian motion (fBm) with Hurst exponent ``H``:

1. On a periodic grid **twice as large** as the requested one in each axis (same
   node spacing), draw Fourier coefficients ``c(k) = (a + i b) |k|^-(H+1)`` with
   ``a, b`` standard normal from ``numpy.random.default_rng(seed)`` (uniform
   phases, Rayleigh amplitudes) and ``|k|`` the physical wavenumber [1/m]; the
   2-D power spectrum is ``P(k) ∝ |k|^-(2H+2)``, and ``c(0) = 0``.
2. Take the real part of the inverse FFT and crop the requested block from one
   corner, so the terrain is not periodic (opposite edges are unrelated).
3. Remove the mean and scale so that the RMS height about the mean over the grid
   equals ``roughness`` exactly (up to rounding); ``roughness = 0`` gives z = 0.

Parameters: ``seed`` (int >= 0), ``roughness`` (RMS height [m], >= 0), ``hurst``
(``H`` in (0, 1), larger is smoother; 0.8 is typical of rock surfaces), ``size``
(side lengths along x, y [m]), ``center`` (patch centre in the x-y plane [m]),
``resolution`` (grid nodes per axis, >= 8). Randomness goes only through a
:class:`numpy.random.Generator`, whose streams are platform independent: the same
seed gives bit-identical heights for a given numpy installation.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gripwalk.errors import ConfigurationError, check_integer, check_number, require

__all__ = ["Terrain"]

_MIN_NODES = 4  # a cubic interpolating spline needs at least 4 nodes per axis
_MIN_FRACTAL_RESOLUTION = 8
#: Up to this many points, height and gradient evaluate them one by one in plain floats
#: (:func:`_bicubic` of floats, the same numbers): numpy's cost per call outweighs its speed
#: per point below it (measured: about 13 us a point against 0.3 ms a call).
_FEW_POINTS = 16
Pair = tuple[float, float]
#: The centre of a synthetic terrain's patch in the world x-y plane [m] (the walks start
#: at the origin and go along +x).
CENTER: Pair = (0.1, 0.0)


def _as_float_array(name: str, values: ArrayLike) -> NDArray[np.float64]:
    try:
        return np.array(values, dtype=float)  # a private copy
    except (TypeError, ValueError) as error:
        message = f"{name} must be an array of numbers, got {values!r:.80}"
        raise ConfigurationError(message) from error


def _check_pair(name: str, value: Sequence[float], positive: bool) -> Pair:
    try:
        pair = tuple(float(v) for v in value)
    except (TypeError, ValueError, OverflowError):
        pair = ()
    allowed = "two finite numbers > 0 [m]" if positive else "two finite numbers [m]"
    ok = len(pair) == 2 and all(np.isfinite(pair)) and (not positive or min(pair) > 0)
    require(ok, f"{name} must be {allowed}, got {value!r}")
    return pair  # type: ignore[return-value]


def _cubic_basis(knots, x, span, zero, one) -> tuple[list, list]:
    """The 4 non-zero cubic B-spline basis values at ``x`` and their first derivatives,
    by Cox-de Boor, for one point in plain floats or many in arrays alike (the same
    operations in the same order, so the same numbers bit for bit): ``knots`` a list
    or an array, ``span`` the knot span (an int or an array of them), ``zero`` and
    ``one`` of ``x``'s kind (0.0 and 1.0, or arrays of them)."""
    left = [x - knots[span + 1 - j] for j in range(4)]
    right = [knots[span + j] - x for j in range(4)]
    basis = [one, zero, zero, zero]
    slope = [zero, zero, zero, zero]
    for j in range(1, 4):
        if j == 3:  # d/dx of the cubic basis from the quadratic one (de Boor)
            for r in range(3):
                temp = 3.0 * basis[r] / (right[r + 1] + left[3 - r])
                slope[r] = slope[r] - temp
                slope[r + 1] = slope[r + 1] + temp
        saved = zero
        for r in range(j):
            temp = basis[r] / (right[r + 1] + left[j - r])
            basis[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        basis[j] = saved
    return basis, slope


def _bicubic(spline, x, y, slopes: bool = True) -> tuple:
    """The tensor-product cubic spline, ``(h, dh/dx, dh/dy)`` at points ``(x, y)``
    inside the extent (the slopes 0 unless ``slopes``): the one evaluator of the
    terrain, for one point given as two floats (``spline`` then the spline as Python
    lists, ``Terrain._knots``: no numpy cost per call) or for arrays (``spline`` the
    arrays, ``Terrain._tck``), at a cost per point that does not grow with the grid
    (scipy's evaluator slows down on large grids). The native kernel's C++ does the
    same operations in the same order."""
    tx, ty, coef = spline
    point = isinstance(x, float)
    if point:  # Python floats, not numpy scalars
        x, y, zero, one = float(x), float(y), 0.0, 1.0
        span_x = min(max(bisect.bisect_right(tx, x) - 1, 3), len(tx) - 5)
        span_y = min(max(bisect.bisect_right(ty, y) - 1, 3), len(ty) - 5)
    else:
        zero, one = np.zeros_like(x), np.ones_like(x)
        span_x = np.clip(np.searchsorted(tx, x, side="right") - 1, 3, tx.size - 5)
        span_y = np.clip(np.searchsorted(ty, y, side="right") - 1, 3, ty.size - 5)
    bx, sx = _cubic_basis(tx, x, span_x, zero, one)
    by, sy = _cubic_basis(ty, y, span_y, zero, one)
    ix, iy = span_x - 3, span_y - 3
    h = hx = hy = zero
    for a in range(4):
        c = coef[ix + a][iy : iy + 4] if point else [coef[ix + a, iy + b] for b in range(4)]
        inner = zero + by[0] * c[0] + by[1] * c[1] + by[2] * c[2] + by[3] * c[3]
        h = h + bx[a] * inner
        if slopes:
            slope = zero + sy[0] * c[0] + sy[1] * c[1] + sy[2] * c[2] + sy[3] * c[3]
            hx = hx + sx[a] * inner
            hy = hy + bx[a] * slope
    return h, hx, hy


#: :meth:`Terrain.surface` evaluates up to this many points one by one (the loop's
#: four grippers: no numpy cost per call), more as arrays (the same numbers).
SURFACE_LOOP_BELOW = 16


def _read_only_view(array: NDArray) -> NDArray:
    view = array.view()
    view.flags.writeable = False
    return view


def _check_grid(name: str, values: ArrayLike) -> NDArray[np.float64]:
    grid = _as_float_array(name, values)
    require(grid.ndim == 1, f"{name} must be a 1-D array, got shape {grid.shape}")
    require(grid.size >= _MIN_NODES, f"{name} must have >= {_MIN_NODES} nodes, got {grid.size}")
    require(bool(np.all(np.isfinite(grid))), f"{name} must be finite, got non-finite values")
    steps = np.diff(grid)
    span = f"got steps in [{steps.min():.6g}, {steps.max():.6g}]"
    require(bool(np.all(steps > 0)), f"{name} must be strictly increasing, {span}")
    step = (grid[-1] - grid[0]) / (grid.size - 1)
    uniform = bool(np.all(np.abs(steps - step) <= 1e-6 * step))
    require(uniform, f"{name} must be uniformly spaced (to 1e-6 relative), {span}")
    grid.flags.writeable = False
    return grid


def _axes(size: Sequence[float], center: Sequence[float], nodes: int) -> list[NDArray]:
    lengths = _check_pair("size", size, positive=True)
    centre = _check_pair("center", center, positive=False)
    return [
        np.linspace(c - 0.5 * s, c + 0.5 * s, nodes) for c, s in zip(centre, lengths, strict=True)
    ]


class Terrain:
    """An immutable height field on a regular grid, in the world frame [m].

    Args:
        x: node coordinates along world x [m], shape ``(nx,)``, strictly
            increasing and uniformly spaced, ``nx >= 4``.
        y: node coordinates along world y [m], shape ``(ny,)``, same rules.
        heights: node heights [m], shape ``(nx, ny)``, ``heights[i, j]`` at
            ``(x[i], y[j])``; finite.
        seed: the seed the heights were generated from, or ``None``.
        holes: which nodes have no measured ground, shape ``(nx, ny)``, booleans
            (``None``: none). A hole still has a height (a file reader interpolates
            it from the measured nodes around it, :mod:`gripwalk.world.terrain_files`), so
            the spline is defined everywhere, but it is ground nobody saw: never a
            foothold to grasp.

    Raises:
        ConfigurationError: if a grid, the heights or the holes break the rules above.
    """

    __slots__ = (
        "_x",
        "_y",
        "_heights",
        "_holes",
        "_seed",
        "_spline",
        "_extent",
        "_rms",
        "_tck",
        "_knots",
        "_hull_top",
        "_top",
        "_hull_levels",
    )

    def __init__(
        self,
        x: ArrayLike,
        y: ArrayLike,
        heights: ArrayLike,
        *,
        seed: int | None = None,
        holes: ArrayLike | None = None,
    ) -> None:
        self._x, self._y = _check_grid("x", x), _check_grid("y", y)
        z = _as_float_array("heights", heights)
        shape = (self._x.size, self._y.size)
        require(
            z.shape == shape, f"heights must have shape (len(x), len(y)) = {shape}, got {z.shape}"
        )
        require(bool(np.all(np.isfinite(z))), "heights must be finite, got non-finite values")
        z.flags.writeable = False
        self._heights = z
        mask = np.zeros(shape, dtype=bool) if holes is None else np.array(holes)
        require(
            mask.shape == shape and mask.dtype == np.bool_,
            f"holes must be booleans of shape (len(x), len(y)) = {shape}, got "
            f"{mask.dtype} of shape {mask.shape}",
        )
        mask.flags.writeable = False
        self._holes = mask
        self._seed = None if seed is None else check_integer("seed", seed, minimum=0)
        from scipy.interpolate import RectBivariateSpline  # 0.6 s: only where a terrain is made

        self._spline = RectBivariateSpline(self._x, self._y, z, kx=3, ky=3, s=0)
        self._extent = tuple(float(v) for v in (self._x[0], self._x[-1], self._y[0], self._y[-1]))
        self._rms = float(np.sqrt(np.mean((z - z.mean()) ** 2)))
        tx, ty, c = self._spline.tck
        self._tck = (tx, ty, c.reshape(tx.size - 4, ty.size - 4))
        # the same, as Python lists, for the per-point evaluation of surface() and of
        # one point's height, gradient and normal
        self._knots = (tx.tolist(), ty.tolist(), self._tck[2].tolist())
        # per knot span, the largest of the 4 x 4 coefficients acting there
        coef = self._tck[2]
        spans = (coef.shape[0] - 3, coef.shape[1] - 3)
        windows = [coef[a : a + spans[0], b : b + spans[1]] for a in range(4) for b in range(4)]
        self._hull_top = np.max(windows, axis=0)
        self._top = float(self._hull_top.max())
        self._hull_levels = None  # hull_levels(), made on first use

    @classmethod
    def fractal(
        cls,
        seed: int = 0,
        roughness: float = 0.01,
        hurst: float = 0.8,
        size: Pair = (1.2, 1.2),
        center: Pair = CENTER,
        resolution: int = 128,
    ) -> Terrain:
        """A seeded fBm terrain, synthesised as the module docstring describes.

        Args:
            seed: seed of ``numpy.random.default_rng``, integer >= 0.
            roughness: RMS height about the mean over the grid [m], >= 0, finite.
            hurst: Hurst exponent ``H`` in (0, 1); the power spectrum decays as
                ``|k|^-(2H+2)``.
            size: side lengths of the patch along world x and y [m], > 0.
            center: centre of the patch in the world x-y plane [m].
            resolution: number of grid nodes per axis, integer >= 8.

        Raises:
            ConfigurationError: if a parameter is out of range.
        """
        seed = check_integer("seed", seed, minimum=0)
        n = check_integer("resolution", resolution, minimum=_MIN_FRACTAL_RESOLUTION)
        roughness = check_number("roughness", roughness, "m", minimum=0.0)
        hurst = check_number("hurst", hurst, minimum=0.0, strict=True, below=1.0)
        x, y = _axes(size, center, n)
        m = 2 * n  # synthesise on a periodic grid twice as large, then crop
        kx = np.fft.fftfreq(m, d=x[1] - x[0])[:, None]
        ky = np.fft.fftfreq(m, d=y[1] - y[0])[None, :]
        k = np.hypot(kx, ky)
        k[0, 0] = 1.0  # placeholder: the mean's amplitude is set to zero below
        amplitude = k ** (-(float(hurst) + 1.0))
        amplitude[0, 0] = 0.0
        rng = np.random.default_rng(seed)
        coefficients = rng.standard_normal((m, m)) + 1j * rng.standard_normal((m, m))
        field = np.fft.ifft2(coefficients * amplitude).real[:n, :n]
        field -= field.mean()
        rms = float(np.sqrt(np.mean(field**2)))
        scale = 0.0 if rms == 0.0 else float(roughness) / rms
        return cls(x, y, field * scale, seed=seed)

    @classmethod
    def flat(
        cls,
        height: float = 0.0,
        size: Pair = (1.2, 1.2),
        center: Pair = CENTER,
        resolution: int = 8,
    ) -> Terrain:
        """A flat terrain at constant ``height`` [m] (finite).

        ``size`` [m] (> 0) and ``center`` [m] as in :meth:`fractal`;
        ``resolution`` is the number of nodes per axis, integer >= 4.

        Raises:
            ConfigurationError: if a parameter is out of range.
        """
        height = check_number("height", height, "m")
        x, y = _axes(size, center, check_integer("resolution", resolution, minimum=_MIN_NODES))
        return cls(x, y, np.full((x.size, y.size), float(height)))

    @property
    def x(self) -> NDArray[np.float64]:
        """Node coordinates along world x [m], shape ``(nx,)``, read-only."""
        return self._x

    @property
    def y(self) -> NDArray[np.float64]:
        """Node coordinates along world y [m], shape ``(ny,)``, read-only."""
        return self._y

    @property
    def heights(self) -> NDArray[np.float64]:
        """Node heights [m], shape ``(nx, ny)``, read-only."""
        return self._heights

    @property
    def holes(self) -> NDArray[np.bool_]:
        """Nodes with no measured ground, shape ``(nx, ny)``, read-only (all False for
        a synthetic terrain); never graspable."""
        return self._holes

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` [m]."""
        return self._extent  # type: ignore[return-value]

    @property
    def roughness_rms(self) -> float:
        """Measured RMS of the node heights about their mean [m]."""
        return self._rms

    @property
    def seed(self) -> int | None:
        """The seed the terrain was generated from, or ``None``."""
        return self._seed

    @property
    def spline(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The interpolating bicubic B-spline: knots along x, knots along y, and the
        coefficients ``(len(tx) - 4, len(ty) - 4)`` (scipy's ``tck``), read-only views
        (no copy: a fine grid's coefficients are megabytes)."""
        return tuple(_read_only_view(a) for a in self._tck)

    @property
    def hull_top(self) -> NDArray[np.float64]:
        """The table of :meth:`ceiling` ``(len(tx) - 7, len(ty) - 7)``: per knot span,
        the largest of the 16 spline coefficients acting there [m], a read-only view."""
        return _read_only_view(self._hull_top)

    @property
    def hull_levels(self) -> tuple[NDArray[np.float64], ...]:
        """The pyramid of :attr:`hull_top`'s maxima: level ``k`` (from 0) holds, per
        block of ``2**(k+1) x 2**(k+1)`` entries of the table (the blocks at its far
        edges may be smaller), their largest; shapes ``ceil(n / 2**(k+1))`` per axis,
        down to ``(1, 1)``; read-only views (none for a ``(1, 1)`` table).

        An upper bound of :meth:`ceiling` over a rectangle is then the largest of the
        few blocks that cover its knot spans, at the level where they are at most 2 x 2,
        whatever the terrain's resolution (the native kernel's culling of the bodies'
        contact spheres). Made on first use and kept."""
        if self._hull_levels is None:
            levels, table = [], self._hull_top
            while table.shape != (1, 1):
                n_x, n_y = table.shape
                m_x, m_y = -(-n_x // 2), -(-n_y // 2)  # halves, rounded up
                padded = np.full((2 * m_x, 2 * m_y), -np.inf)
                padded[:n_x, :n_y] = table
                table = padded.reshape(m_x, 2, m_y, 2).max(axis=(1, 3))
                levels.append(table)
            self._hull_levels = tuple(levels)
        return tuple(_read_only_view(a) for a in self._hull_levels)

    @property
    def top(self) -> float:
        """An upper bound [m] of the height anywhere (the largest spline coefficient)."""
        return self._top

    def contains(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.bool_]:
        """Whether points ``(x, y)`` [m] lie inside the extent (edges included)."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        x0, x1, y0, y1 = self._extent
        return (xa >= x0) & (xa <= x1) & (ya >= y0) & (ya <= y1)

    def _points(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray, NDArray, bool]:
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        inside = self.contains(xa, ya)
        if not np.all(inside):
            i = np.unravel_index(np.argmin(inside), inside.shape)
            x0, x1, y0, y1 = self._extent
            raise ConfigurationError(
                f"point (x, y) = ({xa[i]:.6g}, {ya[i]:.6g}) lies outside the terrain extent "
                f"x in [{x0:.6g}, {x1:.6g}], y in [{y0:.6g}, {y1:.6g}]; enlarge terrain size"
            )
        return xa, ya, xa.ndim == 0

    def height(self, x: ArrayLike, y: ArrayLike) -> float | NDArray[np.float64]:
        """Terrain height [m] at world points ``(x, y)`` [m].

        Args:
            x: world x [m], scalar or array, broadcast with ``y``.
            y: world y [m], scalar or array.

        Returns:
            A float for scalar inputs, else an array of the broadcast shape.

        Raises:
            ConfigurationError: if a point lies outside :attr:`extent`.
        """
        if self._inside(x, y):  # one point: in plain floats
            return _bicubic(self._knots, x, y, slopes=False)[0]
        xa, ya, scalar = self._points(x, y)
        if xa.size <= _FEW_POINTS:
            z = self._point_by_point(xa, ya)[0]
        else:
            z = _bicubic(self._tck, xa.ravel(), ya.ravel(), slopes=False)[0].reshape(xa.shape)
        return float(z) if scalar else z

    def _point_by_point(self, xa: NDArray, ya: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Heights and slopes ``(h, dh/dx, dh/dy)`` at a few points inside the extent
        (arrays of one shape), each by :func:`_bicubic` of floats: the vectorised path's
        numbers, without its cost per call that few points do not pay back."""
        points = zip(xa.ravel().tolist(), ya.ravel().tolist(), strict=True)
        values = np.array([_bicubic(self._knots, px, py) for px, py in points])
        return tuple(values.reshape(-1, 3)[:, i].reshape(xa.shape) for i in range(3))

    def _inside(self, x, y) -> bool:
        """Whether (x, y) is one point given as two floats (numpy's float64 is one)
        inside the extent: what :meth:`height`, :meth:`gradient` and :meth:`normal`
        evaluate in plain floats (:func:`_bicubic` of floats, the same numbers as their
        vectorised path). Anything else, a point outside included, takes that path,
        which also raises for a point outside."""
        if not (isinstance(x, float) and isinstance(y, float)):
            return False
        x0, x1, y0, y1 = self._extent
        return x0 <= x <= x1 and y0 <= y <= y1

    def ceiling(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """An upper bound [m] of the height at world points ``(x, y)`` [m], cheaply.

        The largest of the 16 spline coefficients acting at the point: a B-spline
        surface lies in the convex hull of those coefficients (the basis is
        non-negative and sums to one), so a point above the bound is surely above
        the ground. Points outside the extent get the bound of the nearest knot span.
        It lets a caller skip the exact :meth:`height`.
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        tx, ty, _ = self._tck
        n_x, n_y = self._hull_top.shape
        i = np.clip(np.searchsorted(tx, xa, side="right") - 1, 3, n_x + 2) - 3
        j = np.clip(np.searchsorted(ty, ya, side="right") - 1, 3, n_y + 2) - 3
        return self._hull_top[i, j]

    def depth_below(self, x: ArrayLike, y: ArrayLike, z: ArrayLike) -> NDArray[np.float64]:
        """How far points ``(x, y, z)`` [m] are below the ground: ``height(x, y) - z``
        [m] (positive under the ground), and -inf where the point is off the extent or
        above :meth:`ceiling` (surely above the ground; the exact height is skipped)."""
        xa, ya, za = np.broadcast_arrays(
            np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(z, dtype=float)
        )
        out = np.full(xa.shape, -np.inf)
        near = (za < self.ceiling(xa, ya)) & self.contains(xa, ya)
        if near.any():
            out[near] = _bicubic(self._tck, xa[near], ya[near], slopes=False)[0] - za[near]
        return out

    def gradient(self, x: ArrayLike, y: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
        """Analytic slopes ``(dh/dx, dh/dy)`` [m/m] at ``(x, y)`` [m].

        Returns floats for scalar inputs, else arrays of the broadcast shape.

        Raises:
            ConfigurationError: if a point lies outside :attr:`extent`.
        """
        if self._inside(x, y):  # one point: in plain floats
            _, hx, hy = _bicubic(self._knots, x, y)
            return hx, hy
        xa, ya, scalar = self._points(x, y)
        if xa.size <= _FEW_POINTS:
            _, hx, hy = self._point_by_point(xa, ya)
        else:
            _, hx, hy = _bicubic(self._tck, xa.ravel(), ya.ravel())
            hx, hy = hx.reshape(xa.shape), hy.reshape(xa.shape)
        return (float(hx), float(hy)) if scalar else (hx, hy)

    def normal(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Unit upward surface normal ``(-hx, -hy, 1) / norm``, world frame.

        Returns:
            Array of shape ``(..., 3)`` (``(3,)`` for scalar inputs).

        Raises:
            ConfigurationError: if a point lies outside :attr:`extent`.
        """
        if self._inside(x, y):  # one point: in plain floats, as np.linalg.norm sums
            _, hx, hy = _bicubic(self._knots, x, y)
            size = math.sqrt(hx * hx + hy * hy + 1.0)
            return np.array((-hx / size, -hy / size, 1.0 / size))
        hx, hy = self.gradient(x, y)
        n = np.stack(np.broadcast_arrays(-np.asarray(hx), -np.asarray(hy), 1.0), axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def below_ceiling(self, x: float, y: float, z: float) -> bool:
        """:meth:`ceiling` for one point in plain floats (the simulation loop's fast
        test): whether ``z`` is below the bound, so the point may be under the
        ground. Outside the extent: False (no ground there)."""
        x0, x1, y0, y1 = self._extent
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return False
        tx, ty, _ = self._knots
        n_x, n_y = self._hull_top.shape
        i = min(max(bisect.bisect_right(tx, x) - 1, 3), n_x + 2) - 3
        j = min(max(bisect.bisect_right(ty, y) - 1, 3), n_y + 2) - 3
        return z < self._hull_top[i, j]

    def surface(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray, NDArray]:
        """Height [m] and upward unit normal at many points, for the simulation loop.

        Unlike :meth:`height` and :meth:`normal`, points outside :attr:`extent` raise
        nothing: they get height ``-inf`` (no ground there) and normal (0, 0, 1).

        Args:
            x, y: world coordinates [m], 1-D arrays of one length.

        Returns:
            ``(height (n,), normal (n, 3))``.
        """
        xs, ys = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
        height = np.full(xs.shape, -np.inf)
        normal = np.zeros((xs.size, 3))
        normal[:, 2] = 1.0
        x0, x1, y0, y1 = self._extent
        if xs.size > SURFACE_LOOP_BELOW:  # many points (a robot's spheres): as arrays
            inside = (x0 <= xs) & (xs <= x1) & (y0 <= ys) & (ys <= y1)
            h, hx, hy = _bicubic(self._tck, xs[inside], ys[inside])
            scale = 1.0 / np.sqrt(hx * hx + hy * hy + 1.0)
            height[inside] = h
            normal[inside] = np.stack([-hx * scale, -hy * scale, scale], axis=1)
            return height, normal
        for i, (px, py) in enumerate(zip(xs.tolist(), ys.tolist(), strict=True)):
            if not (x0 <= px <= x1 and y0 <= py <= y1):
                continue
            h, hx, hy = _bicubic(self._knots, px, py)
            scale = 1.0 / math.sqrt(hx * hx + hy * hy + 1.0)
            height[i] = h
            normal[i] = (-hx * scale, -hy * scale, scale)
        return height, normal

    def mesh(self, step: int = 1) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Triangle mesh of the grid, for viewers.

        Args:
            step: keep every ``step``-th node along each axis, integer >= 1; the
                last node is always kept so that the mesh covers the extent.

        Returns:
            ``(vertices, faces)``: vertices [m], shape ``(N, 3)``, kept node
            ``(i, j)`` at row ``i * nj + j``; faces, shape ``(M, 3)``, two
            triangles per cell, counter-clockwise seen from above (normals up).

        Raises:
            ConfigurationError: if ``step`` is not an integer >= 1.
        """
        step = check_integer("step", step, minimum=1)

        def kept(n: int) -> NDArray[np.int64]:
            idx = np.arange(0, n, step)
            return idx if idx[-1] == n - 1 else np.append(idx, n - 1)

        ix, iy = kept(self._x.size), kept(self._y.size)
        gx, gy = np.meshgrid(self._x[ix], self._y[iy], indexing="ij")
        vertices = np.column_stack([gx.ravel(), gy.ravel(), self._heights[np.ix_(ix, iy)].ravel()])
        nj = iy.size
        a = (np.arange(ix.size - 1)[:, None] * nj + np.arange(nj - 1)[None, :]).ravel()
        b, c, d = a + nj, a + nj + 1, a + 1  # nodes (i+1, j), (i+1, j+1), (i, j+1)
        faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
        return vertices, faces.astype(np.int64)

    def __repr__(self) -> str:
        x0, x1, y0, y1 = self._extent
        return (
            f"Terrain({self._x.size}x{self._y.size} nodes, x in [{x0:.4g}, {x1:.4g}] m, "
            f"y in [{y0:.4g}, {y1:.4g}] m, rms={self._rms:.4g} m, seed={self._seed}"
            + (f", {int(self._holes.sum())} holes)" if self._holes.any() else ")")
        )
