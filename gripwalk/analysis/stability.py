"""Stability margins of a gripping stance: tumble stability and the gravito-inertial
acceleration margin.

The support polygon is the convex hull of the grasping grippers seen from above the
terrain (their x, y; :func:`support_hull`); each of its edges is an axis the robot
can tumble about, and a gripper inside the hull is on no edge but holds the robot
down about every one. Where the grippers in leg order already make a convex polygon
(the crawl's stances), that polygon is the hull and its edges run in leg order.
Distances are in 3-D (the ground is uneven). For an edge from gripper A to gripper B,
with unit axis ``u``, the CoM ``c`` and the gravito-inertial force ``f = m (g - a)``
at the CoM (``a`` the CoM's acceleration):

- ``w`` is the unit vector perpendicular to ``u`` from the edge towards the
  grasping grippers' centroid (inside the hull), ``r`` the CoM's offset from the edge's line
  (perpendicular to ``u``), and ``N`` the unit vector perpendicular to ``u`` and ``w``
  on the CoM's side;
- the moment of ``f`` about the edge, positive when it presses the robot onto the
  edge's inner side, is ``M = f_w r_N - f_N r_w`` (components along ``w`` and ``N``);
  on flat ground under plain gravity it is the weight times the horizontal distance
  of the CoM's projection inside the edge;
- every *other* grasping gripper ``j`` resists tumbling about the edge with at most
  its holding force ``H_j`` times its distance ``d_j`` from the edge's line (the grip
  holds it down).

**Tumble stability margin** (Uno et al., "Gait Planning for a Free-Climbing Robot
Based on Tumble Stability", IEEE/SICE SII 2019; the paper's refs. 12-13): the
smallest over the edges of ``(M + sum_j H_j d_j) / (m |g - a|)`` [m]. Without grip
(``H = 0``) it is the classic distance of the CoM's projection from the polygon's
edge, negative outside it.

**Gravito-inertial acceleration margin** (Ribeiro et al., "Dynamic Equilibrium of
Climbing Robots based on Stability Polyhedron for Gravito-Inertial Acceleration",
CLAWAR 2020): for each edge, the face of the stability polyhedron is the plane
through the CoM and the edge, with unit normal ``n`` (perpendicular to ``u`` and
``r``) pointing away from the polygon. The grips resist an acceleration along ``n``
of at most ``sum_j H_j d_j / (m |r|)``; the face's margin is that limit minus
``(g - a) . n``, and the margin is the smallest face margin [m/s^2]. Per edge the two
margins have the same sign: ``face margin * m |r| = M + sum_j H_j d_j``.

The margin's weakest edge is that of the acceleration margin.

**Limits.** In microgravity the grips' moments dwarf the weight's: the tumble margin,
divided by a tiny ``m |g - a|``, becomes huge (hundreds of metres for the paper's
robot under the paper's gravity) and says little; read the acceleration margin
there, which stays in m/s^2. With fewer than two grasping grippers the robot can
tumble freely: both margins are ``-inf`` and the edge is ``(0, 0)``. Where ``g - a``
vanishes the tumble margin is ``+inf`` when grips resist and 0 when none do. The
grippers' holding force is one number per gripper, however the force is directed
(for a holding envelope, its pull-off limit: tumbling pulls the far grippers off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripwalk.errors import ConfigurationError


@dataclass(frozen=True)
class Margins:
    """The stability margins of one stance (module doc).

    Attributes:
        tumble: the tumble stability margin [m].
        acceleration: the gravito-inertial acceleration margin [m/s^2].
        edge: the gripper numbers (1-based, leg order) of the weakest edge of the
            acceleration margin, ``(0, 0)`` with fewer than two grasping grippers.
    """

    tumble: float
    acceleration: float
    edge: tuple[int, int]


def _vectors(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        array = np.array([np.nan])
    if array.shape != shape or not np.all(np.isfinite(array)):
        wanted = " x ".join(map(str, shape)) if shape else "a number"
        raise ConfigurationError(
            f"{name} must be finite numbers of shape {wanted}, got {value!r:.80}"
        )
    return array


def support_margins(
    com,
    grippers,
    grasping,
    mass: float,
    gravity,
    holding_force,
    acceleration=(0.0, 0.0, 0.0),
) -> Margins:
    """The tumble and gravito-inertial acceleration margins of one stance (module doc).

    Args:
        com: the centre of mass (3,) [m].
        grippers: (n, 3) gripper positions [m], in leg order.
        grasping: (n,) which grippers hold the rock.
        mass: the robot's mass [kg], > 0.
        gravity: the gravity vector (3,) [m/s^2].
        holding_force: each grasping gripper's holding force [N]: a number or (n,).
        acceleration: the CoM's acceleration (3,) [m/s^2].

    Raises:
        ConfigurationError: a value of the wrong shape, not finite, a mass <= 0 or a
            negative holding force.
    """
    points = np.asarray(grippers, dtype=float)
    n = points.shape[0] if points.ndim == 2 else -1
    points = _vectors("grippers", grippers, (max(n, 0), 3))
    held = np.asarray(grasping, dtype=bool)
    if held.shape != (n,):
        raise ConfigurationError(
            f"grasping must be {n} booleans (one per gripper), got {grasping!r}"
        )
    tumble, margin, edge = margin_series(
        _vectors("com", com, (3,))[None],
        points[None],
        held[None],
        mass,
        _vectors("gravity", gravity, (3,)),
        holding_force,
        _vectors("acceleration", acceleration, (3,))[None],
    )
    return Margins(float(tumble[0]), float(margin[0]), (int(edge[0, 0]), int(edge[0, 1])))


def margin_series(com, grippers, grasping, mass, gravity, holding_force, acceleration):
    """:func:`support_margins` of many stances at once, vectorised.

    The native backend's runs compute it in compiled code
    (:func:`gripwalk.engine.native.margin_series`, ``gripwalk/engine/native/margins.cpp``: the same
    operations in the same order, the same numbers).

    Args:
        com: (N, 3) [m]; grippers: (N, n, 3) [m]; grasping: (N, n) bools;
        mass: [kg]; gravity: (3,) [m/s^2]; holding_force: [N], a number or (n,);
        acceleration: (N, 3) the CoM's accelerations [m/s^2].

    Returns:
        ``(tumble (N,) [m], acceleration margin (N,) [m/s^2], weakest edge (N, 2))``.

    Raises:
        ConfigurationError: as :func:`series_arguments`.
    """
    com, points, held, holding = series_arguments(com, grippers, grasping, mass, holding_force)
    samples, n = held.shape
    gia = np.asarray(gravity, dtype=float)[None] - np.asarray(acceleration, dtype=float)
    tumble = np.full(samples, -np.inf)
    margin = np.full(samples, -np.inf)
    edges = np.zeros((samples, 2), dtype=int)
    # stances with the same grasping grippers share their polygon's edges (a pattern
    # as the integer whose bit i is gripper i)
    codes = held.astype(np.int64) @ (np.int64(1) << np.arange(n, dtype=np.int64))
    for code in np.unique(codes):
        legs = np.flatnonzero((int(code) >> np.arange(n)) & 1)
        if legs.size < 2:
            continue
        rows = np.flatnonzero(codes == code)
        stances = points[rows][:, legs]
        # the rows' hulls: leg order where it is convex, else each row's own
        own = np.flatnonzero(~_convex_in_order(stances))
        hulls = {((), ()): rows[np.setdiff1d(np.arange(rows.size), own)]}
        for i in own.tolist():
            hull, inner = support_hull(stances[i])
            hulls.setdefault((tuple(hull), tuple(inner)), []).append(rows[i])
        for (hull, inner), chosen in hulls.items():
            chosen = np.asarray(chosen, dtype=int)
            if chosen.size == 0:
                continue
            order = np.arange(legs.size) if not hull else np.asarray(hull)
            inside = np.asarray(inner, dtype=int)
            t, m, e = _margins(
                com[chosen],
                points[chosen][:, legs[order]],
                gia[chosen],
                mass,
                holding[legs[order]],
                points[chosen][:, legs],
                points[chosen][:, legs[inside]],
                holding[legs[inside]],
            )
            tumble[chosen], margin[chosen] = t, m
            corners = legs[order]
            edges[chosen] = corners[np.stack((e, (e + 1) % order.size), axis=1)] + 1
    return tumble, margin, edges


def _turns(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The z component of (b - a) x (c - a) of points (..., >= 2) seen from above:
    > 0 where a, b, c turn counter-clockwise."""
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
        c[..., 0] - a[..., 0]
    )


def _convex_in_order(stances: np.ndarray) -> np.ndarray:
    """Which stances (S, k, 3) make a strictly convex polygon in their order, seen
    from above: every stance of two or three grippers (any order of three is a
    triangle); of four, where the four turns have one strict sign; of more, none
    (their hull is always computed)."""
    k = stances.shape[1]
    if k <= 3:
        return np.ones(stances.shape[0], dtype=bool)
    if k > 4:
        return np.zeros(stances.shape[0], dtype=bool)
    turns = _turns(stances, np.roll(stances, -1, axis=1), np.roll(stances, -2, axis=1))
    # (a turn that is not a number, of coordinates not finite or too large: leg order)
    lost = ~np.all(np.isfinite(turns), axis=1)
    return np.all(turns > 0.0, axis=1) | np.all(turns < 0.0, axis=1) | lost


def support_hull(points) -> tuple[list[int], list[int]]:
    """The support polygon of grasping grippers at ``points`` (k, >= 2): their convex
    hull seen from above (x, y), by Andrew's monotone chain. Returns the indices of
    the hull's corners, counter-clockwise from the leftmost (lowest x, then y), and
    those of the grippers inside it or on an edge between two corners (in order).
    Fewer than three grippers, or all on one line: the two ends of the line. Where a
    turn is not a number (coordinates not finite, or so large that it overflows), the
    grippers in leg order, none inside."""
    xy = np.asarray(points, dtype=float)[:, :2]
    order = sorted(range(len(xy)), key=lambda i: (xy[i, 0], xy[i, 1], i))
    lost = [False]

    def chain(indices):
        out: list[int] = []
        for i in indices:
            while len(out) >= 2:
                turn = _turns(xy[out[-2]], xy[out[-1]], xy[i])
                lost[0] = lost[0] or not math.isfinite(turn)
                if not turn <= 0.0:
                    break
                out.pop()
            out.append(i)
        return out

    lower, upper = chain(order), chain(order[::-1])
    if lost[0] or not np.all(np.isfinite(xy)):
        return list(range(len(xy))), []
    hull = lower[:-1] + upper[:-1]
    if len(hull) < 3:  # on one line: its ends
        hull = [order[0], order[-1]]
    inner = [i for i in range(len(xy)) if i not in hull]
    return hull, inner


def series_arguments(com, grippers, grasping, mass, holding_force):
    """:func:`margin_series`'s arguments as arrays, checked (the native kernel's
    margins, :func:`gripwalk.engine.native.margin_series`, check them here too).

    Returns:
        ``(com, grippers, grasping (N, n) bools, holding force (n,))``.

    Raises:
        ConfigurationError: a mass <= 0 or not finite, a holding force < 0 or not finite.
    """
    com = np.asarray(com, dtype=float)
    points = np.asarray(grippers, dtype=float)
    held = np.asarray(grasping, dtype=bool)
    _, n = held.shape
    if not (np.isfinite(mass) and mass > 0):
        raise ConfigurationError(f"mass must be a finite number > 0 [kg], got {mass!r}")
    holding = np.broadcast_to(np.asarray(holding_force, dtype=float), (n,))
    if not np.all(np.isfinite(holding)) or np.any(holding < 0):
        raise ConfigurationError(
            f"holding_force must be finite numbers >= 0 [N], one or {n}, got {holding_force!r}"
        )
    return com, points, held, holding


def _perpendicular(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """x's part perpendicular to the unit vectors u (broadcast over (..., 3))."""
    return x - np.einsum("...i,...i->...", x, u)[..., None] * u


def _norm(x: np.ndarray) -> np.ndarray:
    """The lengths of the vectors x (..., 3) (np.linalg.norm over the last axis, in
    fewer passes)."""
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcast), as np.cross, without its axis shuffles."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _unit(x: np.ndarray) -> np.ndarray:
    size = _norm(x)[..., None]
    return x / np.where(size > 0.0, size, 1.0)


def _margins(com, points, gia, mass, holding, every, inner, inner_holding):
    """The margins of stances (S,) whose support polygons have k >= 2 corners each
    (S, k, 3), in order, with ``every`` grasping gripper (S, g, 3, leg order: their
    centroid is the inner side) and the grippers ``inner`` (S, m, 3) inside it (with
    their holding forces, (m,)): the tumble margin, the acceleration margin and the
    index of the weakest edge."""
    k = points.shape[1]
    a = points
    b = np.roll(points, -1, axis=1)  # edge e: corner e to corner e + 1
    u = _unit(b - a)  # (S, k, 3)
    r = _perpendicular(com[:, None] - a, u)  # the CoM's offset from each edge's line
    if k == 2:
        # a segment: the line both ways, with opposite inner sides
        side = _unit(_cross(u[:, :1], gia[:, None]))
        side = side * np.array([1.0, -1.0])[None, :, None]
        w = _unit(_perpendicular(side, u))
    else:
        w = _unit(_perpendicular(every.mean(axis=1, keepdims=True) - a, u))
    normal = _cross(u, w)
    normal = normal * np.where(np.einsum("sei,sei->se", normal, r) < 0.0, -1.0, 1.0)[..., None]
    force = mass * gia[:, None]  # (S, 1, 3)
    moment = np.einsum("sei,sei->se", force, w) * np.einsum("sei,sei->se", r, normal) - (
        np.einsum("sei,sei->se", force, normal) * np.einsum("sei,sei->se", r, w)
    )
    grip = _grip(points, a, u, holding)
    for j in range(inner.shape[1]):  # the grippers inside the hull hold about every edge
        grip = grip + _norm(_perpendicular(inner[:, j : j + 1] - a, u)) * inner_holding[j]
    resisted = moment + grip
    weight = mass * _norm(gia)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        tumble = np.where(
            weight > 0.0,
            resisted / np.where(weight > 0.0, weight, 1.0),
            np.where(grip > 0, np.inf, 0.0),
        )
    lever = _norm(r)
    # the face's normal: perpendicular to the edge and to r, away from the polygon
    face = _unit(_cross(u, r))
    face = face * np.where(np.einsum("sei,sei->se", face, w) > 0.0, -1.0, 1.0)[..., None]
    on_edge = lever <= 1e-12
    face = np.where(on_edge[..., None], -w, face)
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = np.where(on_edge, np.where(grip > 0, np.inf, 0.0), grip / (mass * lever))
    faces = limit - np.einsum("sei,sei->se", gia[:, None], face)
    weakest = faces.argmin(axis=1)
    rows = np.arange(points.shape[0])
    return tumble.min(axis=1), faces[rows, weakest], weakest


def _grip(points, a, u, holding):
    """Each edge's resistance to tumbling (S, k): the sum over the other grasping
    grippers (not the edge's ends) of their distance from the edge's line times their
    holding force.

    Up to four grippers, only the distances that count are computed (one or two other
    grippers per edge, the grippers rolled onto the edges): the same numbers as
    :func:`_grip_all`, which every gripper's distance from every edge multiplies by a
    0/1 mask (the same distances, bit for bit; a sum of one or two terms does not
    depend on their order)."""
    k = points.shape[1]
    if k not in (3, 4):
        return _grip_all(points, a, u, holding)
    grip = 0.0  # einsum's sum starts from 0 (the same signed zeros)
    for shift in range(2, k):  # edge e's other gripper e + shift
        distance = _norm(_perpendicular(np.roll(points, -shift, axis=1) - a, u))
        grip = grip + distance * np.roll(holding, -shift)
    return grip


def _grip_all(points, a, u, holding):
    """:func:`_grip` for any number of grippers: every gripper's distance from every
    edge's line, the edge's ends masked out."""
    k = points.shape[1]
    offsets = points[:, None, :, :] - a[:, :, None, :]  # (S, edge, gripper, 3)
    distance = _norm(_perpendicular(offsets, u[:, :, None, :]))
    others = np.ones((k, k), dtype=bool)
    others[np.arange(k), np.arange(k)] = False
    others[np.arange(k), (np.arange(k) + 1) % k] = False
    return np.einsum("seg,g,eg->se", distance, holding, others.astype(float))
