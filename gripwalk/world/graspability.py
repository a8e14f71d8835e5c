"""Graspable footholds: where a gripper of a given shape can hold on a terrain.

:func:`graspability` takes a height field (a :class:`~gripwalk.world.terrain.Terrain`,
or anything with ``x``, ``y`` and ``heights``), a :class:`GripperShape` and the
gravity direction, and returns a :class:`GraspMap`: per grid node whether the
gripper, centred there and pressed against the ground along gravity, can hold,
a score in [0, 1] and the reason when it cannot.

The criterion: a quadric fitted over the palm's footprint
------------------------------------------------------------
At every node, the surface under the palm (the nodes within ``palm_diameter / 2``
of it, in x-y) is fitted in the least-squares sense by a quadric
``z = a + b u + c v + d u^2 + e u v + f v^2`` (``u, v`` the offsets [m]). The fit
over a fixed disc of offsets is a fixed linear map of the disc's heights, so it is
one matrix product over all nodes at once. From it:

- **slope** [deg]: the angle between the fitted plane's upward normal
  ``(-b, -c, 1) / |.|`` and "up" = ``-gravity``; above ``max_slope`` the gripper
  slides off or cannot press (reason ``steep``);
- **convexity** [1/m]: minus the mean curvature of the fitted surface at the node
  (the graph formula with ``h_x = b, h_y = c, h_xx = 2d, h_xy = e, h_yy = 2f``),
  positive on bumps and ridges, negative in pits; its **bump height**
  ``convexity * R^2 / 2`` [m] (``R`` the palm radius) is how far the surface
  falls from the palm's centre to its rim, the sagitta of a cap of that curvature;
- **relief** [m]: the spread (max - min) of the heights within the palm about the
  fitted plane, measured along its normal: how uneven the ground under the palm is.

A **spine** gripper (the paper's class: a passive spine gripper whose fingers close
around a rock) holds where its spines can hook a convex feature: the bump height
reaches ``spine_depth`` (else ``not convex``: on a flat plate the spines slide),
and the relief fits between the opened fingers, ``relief <= spine_length *
cos(opening_angle / 2)`` (the depth the tips of fingers of that length, opened by
that angle, reach below the palm; else ``too tall``). A **palm** gripper (a flat
pad: adhesive, suction, a palm of microspines) holds where the ground under it is
flat: ``relief <= flatness`` (else ``rough``). Neither holds where any node under
the palm is a hole (``terrain.holes``, or a non-finite height: ``hole``), nor
where the palm's footprint leaves the map (``edge``: the ground there is unknown).

The **score** is the smallest normalised margin to the limits that apply, each
clipped to [0, 1]: ``1 - slope / max_slope``; ``1 - relief / limit``; for a spine
gripper also ``bump / spine_depth - 1``. It is 0 where the node is not graspable;
a planner may prefer the larger scores.

Why this criterion and not ClimbLab's voxel mask
------------------------------------------------
ClimbLab (Space Robotics Laboratory, Tohoku University) voxelises a point cloud
and counts, at each candidate, the terrain voxels inside a voxel mask of the
gripper (palm, spine cone of the opening angle, spine depth). On a point cloud
that sees overhangs this is the general answer. gripwalk's ground is a height
field ``z = h(x, y)`` (no overhangs), where the same question reduces to how the
heights under the palm are shaped, and the fit answers it better:

- accuracy: the limits are lengths and angles in metres and degrees, not counts
  of voxels; a voxel mask quantises heights to its voxel size (a 2 mm voxel makes
  a 2 mm spine depth one voxel: graspable or not by rounding), while the fit is
  exact on the known shapes (a plane has relief 0 and convexity 0 to rounding; a
  paraboloid's curvature is recovered exactly). Fitting over the palm's disc, not
  the spline's second derivatives at a node, measures the curvature at the scale
  the gripper feels: a pebble smaller than the palm does not make a bump;
- speed: one (nodes x disc) matrix product, vectorised in row blocks; a 128 x 128
  map with a 40 mm palm on the 1.2 m fractal patch (9.4 mm cells) takes a few
  milliseconds, where a voxel mask matching costs (nodes x mask voxels) with a 3-D
  volume per node.

What it does not see: overhangs and undercuts (a height field has none), and the
gripper's yaw (the disc is round; a ridge is graspable whatever its direction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gripwalk.errors import ConfigurationError, check_choice, check_number, require

__all__ = ["GRIPPER_KINDS", "REASONS", "GraspMap", "GripperShape", "graspability"]

#: The kinds of gripper :func:`graspability` knows.
GRIPPER_KINDS = ("spine", "palm")
#: Why a node is (not) graspable, indexed by :attr:`GraspMap.reason`: 0 graspable; then
#: in the order they are checked (the first that applies is kept).
REASONS = ("graspable", "hole", "edge", "steep", "not convex", "too tall", "rough")
_HOLE, _EDGE, _STEEP, _NOT_CONVEX, _TOO_TALL, _ROUGH = range(1, 7)
#: Rows of nodes per block of the fit (bounds the memory to rows x ny x disc floats).
_BLOCK_NODES = 1 << 16


@dataclass(frozen=True)
class GripperShape:
    """The geometry of a gripper, as :func:`graspability` uses it (module doc).

    The defaults are the paper's class of gripper: a passive spine gripper of a
    quadruped of this size, with a 40 mm palm.

    Attributes:
        kind: ``"spine"`` (holds convex bumps and ridges) or ``"palm"`` (holds flat
            ground).
        palm_diameter: diameter of the palm's footprint [m], > 0; on a terrain it
            must span at least 2.83 grid cells (the 3 x 3 nodes about a node).
        spine_length: length of the spine fingers [m], > 0 (spine kind).
        spine_depth: the least bump height the spines hook [m], > 0 (spine kind).
        opening_angle: the angle between opposite fingers when open [deg], in
            (0, 180) (spine kind).
        max_slope: the steepest ground the gripper holds, the angle between the
            ground's normal and "up" (against gravity) [deg], in (0, 90].
        flatness: the largest relief under the palm [m], > 0 (palm kind).
    """

    kind: str = "spine"
    palm_diameter: float = 0.04
    spine_length: float = 0.015
    spine_depth: float = 0.002
    opening_angle: float = 80.0
    max_slope: float = 45.0
    flatness: float = 0.002

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, GRIPPER_KINDS)
        for name, unit in (
            ("palm_diameter", "m"),
            ("spine_length", "m"),
            ("spine_depth", "m"),
            ("flatness", "m"),
        ):
            value = check_number(name, getattr(self, name), unit, minimum=0.0, strict=True)
            object.__setattr__(self, name, value)
        angle = check_number(
            "opening_angle", self.opening_angle, "deg", minimum=0.0, strict=True, below=180.0
        )
        object.__setattr__(self, "opening_angle", angle)
        slope = check_number("max_slope", self.max_slope, "deg", minimum=0.0, strict=True)
        require(slope <= 90.0, f"max_slope must be a finite number in (0, 90] [deg], got {slope!r}")
        object.__setattr__(self, "max_slope", slope)

    @classmethod
    def palm(cls, **changes) -> GripperShape:
        """A flat palm gripper (40 mm, 2 mm flatness, 30 deg steepest), with ``changes``."""
        return cls(**{"kind": "palm", "max_slope": 30.0, **changes})

    @property
    def radius(self) -> float:
        """Palm radius [m]."""
        return 0.5 * self.palm_diameter

    @property
    def max_relief(self) -> float:
        """The largest relief under the palm it holds [m]: ``spine_length *
        cos(opening_angle / 2)`` for a spine gripper, ``flatness`` for a palm."""
        if self.kind == "palm":
            return self.flatness
        return self.spine_length * math.cos(math.radians(0.5 * self.opening_angle))


@dataclass(frozen=True, eq=False)
class GraspMap:
    """Where a gripper can hold on a terrain, node by node (:func:`graspability`).

    Arrays are shaped like the terrain's heights, ``(nx, ny)``, index ``[i, j]`` at
    ``(x[i], y[j])``.

    Attributes:
        x, y: node coordinates [m], ``(nx,)`` and ``(ny,)``.
        heights: node heights [m] (NaN at holes).
        graspable: whether the gripper holds, centred at the node (bool).
        score: margin to the criterion's limits in [0, 1], 0 where not graspable.
        reason: index into :data:`REASONS` (0 where graspable).
        slope: angle of the fitted plane's normal from "up" [deg] (NaN at holes and edges).
        convexity: minus the mean curvature of the fitted quadric [1/m] (NaN likewise).
        relief: spread of the heights under the palm about the fitted plane [m].
        gripper: the gripper shape.
        gravity: the unit gravity direction used.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    heights: NDArray[np.float64]
    graspable: NDArray[np.bool_]
    score: NDArray[np.float64]
    reason: NDArray[np.int8]
    slope: NDArray[np.float64]
    convexity: NDArray[np.float64]
    relief: NDArray[np.float64]
    gripper: GripperShape = field(default_factory=GripperShape)
    gravity: tuple[float, float, float] = (0.0, 0.0, -1.0)

    @property
    def bump(self) -> NDArray[np.float64]:
        """Bump height under the palm, ``convexity * R^2 / 2`` [m] (module doc)."""
        return 0.5 * self.convexity * self.gripper.radius**2

    @property
    def fraction(self) -> float:
        """The fraction of the nodes that are graspable."""
        return float(self.graspable.mean())

    def counts(self) -> dict[str, int]:
        """How many nodes have each reason of :data:`REASONS`."""
        found = np.bincount(self.reason.ravel(), minlength=len(REASONS))
        return {name: int(n) for name, n in zip(REASONS, found, strict=True)}

    def _nearest(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray, NDArray, NDArray, bool]:
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        dx = (self.x[-1] - self.x[0]) / (self.x.size - 1)
        dy = (self.y[-1] - self.y[0]) / (self.y.size - 1)
        fi = np.rint((xa - self.x[0]) / dx)
        fj = np.rint((ya - self.y[0]) / dy)
        inside = (fi >= 0) & (fi < self.x.size) & (fj >= 0) & (fj < self.y.size)
        inside &= np.isfinite(xa) & np.isfinite(ya)
        i = np.where(inside, fi, 0).astype(np.intp)
        j = np.where(inside, fj, 0).astype(np.intp)
        return i, j, inside, xa.ndim == 0

    def graspable_at(self, x: ArrayLike, y: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether the gripper holds at world points ``(x, y)`` [m]: the nearest
        node's answer (False beyond half a cell outside the map).

        Returns a bool for scalar inputs, else an array of the broadcast shape.
        """
        i, j, inside, scalar = self._nearest(x, y)
        out = inside & self.graspable[i, j]
        return bool(out) if scalar else out

    def score_at(self, x: ArrayLike, y: ArrayLike) -> float | NDArray[np.float64]:
        """The nearest node's :attr:`score` at ``(x, y)`` [m] (0 outside the map)."""
        i, j, inside, scalar = self._nearest(x, y)
        out = np.where(inside, self.score[i, j], 0.0)
        return float(out) if scalar else out

    def reason_at(self, x: float, y: float) -> str:
        """Why the gripper holds or not at the world point ``(x, y)`` [m]: the nearest
        node's entry of :data:`REASONS` ("edge" beyond half a cell outside the map)."""
        i, j, inside, _ = self._nearest(x, y)
        return REASONS[int(self.reason[i, j])] if bool(inside) else REASONS[_EDGE]

    def points(self, lift: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The graspable nodes as points ``(N, 3)`` [m] (``lift`` [m] above the ground
        along world z) and their scores ``(N,)``."""
        i, j = np.nonzero(self.graspable)
        xyz = np.column_stack([self.x[i], self.y[j], self.heights[i, j] + float(lift)])
        return xyz, self.score[i, j]

    def figure(self, path: str | Path | None = None, title: str | None = None):
        """A matplotlib figure of the map: the heights [mm] over x, y [m] with the
        graspable nodes marked (:func:`gripwalk.viz.grasp_plot.grasp_map_figure`);
        written to ``path`` (.png, .svg, .pdf) if given."""
        from gripwalk.viz.grasp_plot import grasp_map_figure

        return grasp_map_figure(self, path=path, title=title)

    def __repr__(self) -> str:
        return (
            f"GraspMap({self.x.size}x{self.y.size} nodes, {self.gripper.kind} gripper "
            f"{self.gripper.palm_diameter * 1e3:g} mm, {self.graspable.sum()} graspable "
            f"({100 * self.fraction:.1f} %))"
        )


def _check_gravity(gravity: ArrayLike) -> NDArray[np.float64]:
    try:
        g = np.array(gravity, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        g = np.zeros(0)
    ok = g.size == 3 and bool(np.all(np.isfinite(g))) and float(np.linalg.norm(g)) > 0
    require(ok, f"gravity must be three finite numbers, not all zero, got {gravity!r}")
    return g / np.linalg.norm(g)


def _grid(name: str, values: ArrayLike) -> tuple[NDArray[np.float64], float]:
    axis = np.asarray(values, dtype=float)
    ok = axis.ndim == 1 and axis.size >= 2 and bool(np.all(np.diff(axis) > 0))
    require(ok, f"terrain {name} must be an increasing 1-D grid of >= 2 nodes")
    return axis, float((axis[-1] - axis[0]) / (axis.size - 1))


def _disc(gripper: GripperShape, dx: float, dy: float):
    """The node offsets under the palm: index offsets ``(K,)`` x 2, their half-widths,
    and the least-squares map ``(6, K)`` from the K heights to the quadric's
    coefficients ``a, b, c, d, e, f``."""
    r = gripper.radius
    hi, hj = int(math.floor(r / dx + 1e-9)), int(math.floor(r / dy + 1e-9))
    di, dj = np.meshgrid(np.arange(-hi, hi + 1), np.arange(-hj, hj + 1), indexing="ij")
    u, v = di * dx, dj * dy
    inside = u**2 + v**2 <= r**2 * (1 + 1e-9)
    di, dj, u, v = di[inside], dj[inside], u[inside], v[inside]
    design = np.column_stack([np.ones_like(u), u, v, u * u, u * v, v * v])
    if min(hi, hj) < 1 or np.linalg.matrix_rank(design) < 6:
        raise ConfigurationError(
            f"palm_diameter {gripper.palm_diameter:g} m spans too few terrain cells "
            f"({dx:.3g} x {dy:.3g} m) to fit the ground under it: the nodes within its "
            "radius must hold a 3 x 3 block (a diameter of >= 2.83 cells); use a finer "
            "terrain or a larger palm"
        )
    return di, dj, u, v, hi, hj, np.linalg.pinv(design)


def graspability(
    terrain,
    gripper: GripperShape | None = None,
    gravity: ArrayLike = (0.0, 0.0, -1.0),
) -> GraspMap:
    """The :class:`GraspMap` of ``gripper`` on ``terrain`` (criterion: module doc).

    Args:
        terrain: a :class:`~gripwalk.world.terrain.Terrain` (or an object with ``x``
            ``(nx,)``, ``y`` ``(ny,)`` uniformly spaced [m] and ``heights``
            ``(nx, ny)`` [m]); nodes where ``terrain.holes`` (a boolean ``(nx, ny)``
            mask, if the terrain has one) is True or the height is not finite are holes.
        gripper: the gripper shape (the default :class:`GripperShape` if None).
        gravity: the gravity direction, world frame (any length > 0).

    Raises:
        ConfigurationError: for a bad gravity, a holes mask of the wrong shape, or a
            palm that spans fewer than 2 cells of the grid.
    """
    gripper = GripperShape() if gripper is None else gripper
    require(
        isinstance(gripper, GripperShape),
        f"gripper must be a GripperShape, got {type(gripper).__name__}",
    )
    up = -_check_gravity(gravity)
    x, dx = _grid("x", terrain.x)
    y, dy = _grid("y", terrain.y)
    heights = np.array(terrain.heights, dtype=float)
    shape = (x.size, y.size)
    require(heights.shape == shape, f"terrain heights must have shape {shape}")
    holes = ~np.isfinite(heights)
    given = getattr(terrain, "holes", None)
    if given is not None:
        given = np.asarray(given, dtype=bool)
        require(given.shape == shape, f"terrain holes must have shape {shape}, got {given.shape}")
        holes |= given
    heights[holes] = np.nan
    di, dj, u, v, hi, hj, fit = _disc(gripper, dx, dy)

    nx, ny = shape
    slope = np.full(shape, np.nan)
    convexity = np.full(shape, np.nan)
    relief = np.full(shape, np.nan)
    hole_near = np.zeros(shape, dtype=bool)
    filled = np.where(holes, 0.0, heights)
    padded = np.pad(filled, ((hi, hi), (hj, hj)))
    padded_holes = np.pad(holes, ((hi, hi), (hj, hj)))
    rows = max(1, _BLOCK_NODES // (ny * di.size))
    cols = np.arange(ny)[:, None] + hj + dj[None, :]  # (ny, K) padded column indices
    for start in range(0, nx, rows):
        block = np.arange(start, min(nx, start + rows))
        r = block[:, None, None] + hi + di[None, None, :]  # (B, 1, K)
        under = padded[r, cols[None, :, :]]  # (B, ny, K)
        hole_near[block] = padded_holes[r, cols[None, :, :]].any(axis=-1)
        a, b, c, d, e, f = np.moveaxis(under @ fit.T, -1, 0)
        norm = np.sqrt(1.0 + b * b + c * c)
        cos_up = (up[2] - b * up[0] - c * up[1]) / norm
        slope[block] = np.degrees(np.arccos(np.clip(cos_up, -1.0, 1.0)))
        mean_curvature = ((1 + c * c) * 2 * d - 2 * b * c * e + (1 + b * b) * 2 * f) / (2 * norm**3)
        convexity[block] = -mean_curvature
        residual = under - (a[..., None] + b[..., None] * u + c[..., None] * v)
        relief[block] = (residual.max(axis=-1) - residual.min(axis=-1)) / norm

    edge = np.zeros(shape, dtype=bool)
    edge[:hi], edge[nx - hi :], edge[:, :hj], edge[:, ny - hj :] = True, True, True, True
    unknown = hole_near | edge
    for array in (slope, convexity, relief):
        array[unknown] = np.nan
    bump = 0.5 * convexity * gripper.radius**2
    reason = np.zeros(shape, dtype=np.int8)
    margins = [1.0 - slope / gripper.max_slope, 1.0 - relief / gripper.max_relief]
    if gripper.kind == "spine":
        margins.append(bump / gripper.spine_depth - 1.0)
        shape_checks = ((bump < gripper.spine_depth, _NOT_CONVEX),)
        shape_checks += ((relief > gripper.max_relief, _TOO_TALL),)
    else:
        shape_checks = ((relief > gripper.flatness, _ROUGH),)
    checks = ((hole_near, _HOLE), (edge, _EDGE), (slope > gripper.max_slope, _STEEP))
    for failed, code in reversed(checks + shape_checks):  # the first check wins
        reason[failed] = code
    graspable = reason == 0
    score = np.clip(np.min(np.stack(margins), axis=0), 0.0, 1.0)
    score = np.where(graspable, score, 0.0)
    for array in (heights, graspable, score, reason, slope, convexity, relief):
        array.flags.writeable = False
    x, y = x.copy(), y.copy()
    x.flags.writeable = y.flags.writeable = False
    return GraspMap(
        x,
        y,
        heights,
        graspable,
        score,
        reason,
        slope,
        convexity,
        relief,
        gripper,
        tuple(float(c) for c in -up),
    )
