"""The walk plan: footholds on the terrain, base and swing paths, joint targets.

Everything here is independent of the simulated state, so it is computed before
the simulation loop and vectorised over blocks of time steps (paper Fig. 6:
"gait determination" and "current step desired position" and "inverse
kinematics").

The base stays level; its path is one cubic (or linear segment) per cycle,
from ``base_height`` above the ground under its centre at the start of the cycle
to the same height above the ground under its centre one stride ahead. Each
swing goes from a foothold to the next one, ``stride`` ahead, both on the
terrain, through the intermediary point ``step_height`` above their midpoint.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gripwalk import registry
from gripwalk.errors import check_optional_number, require
from gripwalk.model.robot import N_LEGS, Robot, Stance
from gripwalk.plan.gait import CrawlGait
from gripwalk.plan.swings import SwingShape, base_path, swing_path
from gripwalk.plan.trajectory import Path, concatenate
from gripwalk.world.terrain import Terrain


@dataclass(frozen=True)
class Swing:
    """One planned swing of one leg."""

    leg: int
    cycle: int
    t_start: float
    t_end: float
    path: Path


@dataclass(frozen=True)
class WalkPlan:
    """The planned walk of a robot over a terrain.

    Attributes:
        gait: the crawl gait.
        stance: the initial stance.
        footholds_world: (cycles + 1, 4, 3) foothold of every leg before the walk
            and after each of its swings [m].
        base: the base position path (3-D) [m].
        swings: every swing, in time order.
        shape: "spline" or "linear".
        sway: the base's sideways sway [m] (:mod:`gripwalk.plan.sway`; 0: none).
    """

    gait: CrawlGait
    stance: Stance
    footholds_world: np.ndarray
    base: Path
    swings: tuple[Swing, ...]
    shape: str
    sway: float = 0.0

    @property
    def duration(self) -> float:
        """Planned walking time [s]."""
        return self.gait.duration

    def base_targets(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Desired base position and velocity at times t, (N, 3) each [m], [m/s]."""
        pos, vel, _ = self.base.evaluate(np.asarray(t, dtype=float))
        return pos, vel

    def gripper_targets(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Desired gripper positions and velocities at times t (N,) [s], (N, 4, 3) each.

        ``t`` may be in any order; a scalar counts as one time (N = 1).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pos = np.empty((t.size, N_LEGS, 3))
        vel = np.zeros((t.size, N_LEGS, 3))
        for leg in range(N_LEGS):
            ends = np.array([s.t_end for s in self.swings if s.leg == leg + 1])
            done = np.searchsorted(ends, t, side="right")
            pos[:, leg] = self.footholds_world[done, leg]
        if t.size == 0:
            return pos, vel
        t_lo, t_hi = t.min(), t.max()
        # in time order (a run's logged times), each swing's times are one slice
        ordered = bool(np.all(t[1:] >= t[:-1]))
        for swing in self.swings:
            if swing.t_end < t_lo or swing.t_start > t_hi:
                continue
            if ordered:
                first, stop = np.searchsorted(t, (swing.t_start, swing.t_end), side="left")
                inside, some = slice(int(first), int(stop)), stop > first
            else:
                inside = (t >= swing.t_start) & (t < swing.t_end)
                some = np.any(inside)
            if some:
                p, v, _ = swing.path.evaluate(t[inside])
                pos[inside, swing.leg - 1] = p
                vel[inside, swing.leg - 1] = v
        return pos, vel

    def joint_targets(self, robot: Robot, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Desired joint angles and velocities (N, the legs' joints), leg by leg, by
        inverse kinematics.

        Raises:
            UnreachableTargetError: a target is out of a leg's reach (names the
                leg, the time, the target and the reach).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        base_pos, base_vel = self.base_targets(t)
        grip_pos, grip_vel = self.gripper_targets(t)
        width = sum(len(leg.q_index) for leg in robot.legs)
        angles, rates = np.empty((t.size, width)), np.empty((t.size, width))
        start = 0
        for k, leg in enumerate(robot.legs):
            rel_pos = grip_pos[:, k] - base_pos  # level base: world axes = base axes
            rel_vel = grip_vel[:, k] - base_vel
            phi = leg.ik.inverse(rel_pos, times=t)
            columns = slice(start, start + phi.shape[1])
            angles[:, columns] = phi
            rates[:, columns] = leg.ik.joint_velocities(phi, rel_vel)
            start = columns.stop
        return angles, rates


@dataclass(frozen=True)
class CrawlPlanner:
    """The default gait planner: the crawl gait with spline or linear swings.

    A gait planner is any object with ``plan(robot, terrain) -> WalkPlan``; the loop
    reads the plan's ``stance``, ``duration``, ``swings`` (the touch-down and lift-off
    schedule with each swing's foothold, ``swing.path.end``) and ``joint_targets``,
    and the result its ``base_targets`` and ``gripper_targets``.

    Attributes:
        gait: the crawl gait (period, duty ratio, stride, step height, cycles, sequence).
        trajectory: the swing and base path shape, one of
            :data:`~gripwalk.plan.swings.SWING_PATHS` (the built-ins, or one registered).
        base_height: the base's height above the ground [m]; None: the robot's
            nominal one.
        gripper_distance: the grippers' horizontal distance from the base [m]; None:
            the robot's nominal one.
        swing_shape: the swings' shape of one's own: the 13 numbers of a
            :class:`~gripwalk.plan.swings.SwingShape` (its
            :attr:`~gripwalk.plan.swings.SwingShape.vector`; a SwingShape is taken too),
            or None: the ``trajectory``'s (the base follows the ``trajectory`` either
            way).
        sway: the base's sideways sway [m] that keeps the centre of pressure over the holding
            grippers (:mod:`gripwalk.plan.sway`): 0 none (the paper's crawl), None the
            smallest amplitude that keeps the centre of pressure inside them
            (:func:`~gripwalk.plan.sway.best_sway`).
        gravity_terrain: the gravity vector [m/s^2] in the terrain's frame (the
            scenario's ``gravity_terrain``), by which the sway finds the centre of
            pressure; None: the CoM stands for it.
    """

    gait: CrawlGait = field(default_factory=CrawlGait)
    trajectory: str = "spline"
    base_height: float | None = None
    gripper_distance: float | None = None
    swing_shape: tuple[float, ...] | None = None
    sway: float | None = 0.0
    gravity_terrain: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        # every rule of these parameters, for the scenario too (it builds this part)
        require(isinstance(self.gait, CrawlGait), f"gait must be a CrawlGait, got {self.gait!r}")
        sway = check_optional_number("sway", self.sway, "m", minimum=0.0)
        object.__setattr__(self, "sway", sway)
        registry.check("swing", self.trajectory, "trajectory")
        gravity = self.gravity_terrain
        if gravity is not None:
            vector = np.asarray(gravity, dtype=float)
            require(
                vector.shape == (3,) and bool(np.all(np.isfinite(vector))),
                f"gravity_terrain must be None or three finite numbers [m/s^2], got {gravity!r}",
            )
            object.__setattr__(self, "gravity_terrain", tuple(float(g) for g in vector))
        for name in ("base_height", "gripper_distance"):
            value = check_optional_number(name, getattr(self, name), "m", minimum=0.0, strict=True)
            object.__setattr__(self, name, value)
        shape = self.swing_shape
        if shape is not None:  # (checked by the shape; kept as its numbers)
            shape = shape if isinstance(shape, SwingShape) else SwingShape.from_vector(shape)
            object.__setattr__(self, "swing_shape", tuple(float(x) for x in shape.vector))

    @property
    def shape(self) -> SwingShape | None:
        """The swings' :class:`~gripwalk.plan.swings.SwingShape` (None: the trajectory's)."""
        return None if self.swing_shape is None else SwingShape.from_vector(self.swing_shape)

    def swing(self, x0, xf, t_start: float, t_end: float) -> Path:
        """The swing from foothold ``x0`` at ``t_start`` to ``xf`` at ``t_end`` [m, s]:
        of :attr:`swing_shape`, else of the ``trajectory`` (:func:`swing_path`), through
        the gait's step height."""
        height = self.gait.step_height
        return _swing(x0, xf, t_start, t_end, height, self.trajectory, self.shape)

    def stance(self, robot: Robot) -> tuple[float, float]:
        """``(base_height, gripper_distance)`` [m]: the planner's, else the robot's nominal."""
        nominal = robot.nominal
        return (
            nominal.base_height if self.base_height is None else self.base_height,
            nominal.gripper_distance if self.gripper_distance is None else self.gripper_distance,
        )

    def plan(self, robot: Robot, terrain: Terrain) -> WalkPlan:
        """The walk of ``robot`` over ``terrain`` (:func:`make_plan`)."""
        base_height, gripper_distance = self.stance(robot)
        plan = make_plan(
            robot,
            terrain,
            self.gait,
            shape=self.trajectory,
            base_height=base_height,
            gripper_distance=gripper_distance,
            swing=self.shape,
        )
        if self.sway == 0.0:
            return plan
        from gripwalk.plan.sway import best_sway, swayed

        amplitude = (
            best_sway(plan, robot, self.gravity_terrain)[0] if self.sway is None else self.sway
        )
        return swayed(plan, robot, amplitude)


def make_plan(
    robot: Robot,
    terrain: Terrain,
    gait: CrawlGait,
    shape: str = "spline",
    base_height: float = 0.08,
    gripper_distance: float = 0.19,
    swing: SwingShape | None = None,
) -> WalkPlan:
    """Plan a crawl walk of ``robot`` over ``terrain`` from its nominal stance at the
    origin; its swings of ``swing``'s shape where given, else of ``shape``."""
    stance = robot.stance(
        terrain.height,
        base_xy=(0.0, 0.0),
        base_height=base_height,
        gripper_distance=gripper_distance,
    )
    initial_xy = stance.gripper_positions_world[:, :2]
    footholds_xy = gait.footholds(initial_xy)
    footholds = np.empty(footholds_xy.shape[:2] + (3,))
    footholds[..., :2] = footholds_xy
    footholds[..., 2] = terrain.height(footholds_xy[..., 0], footholds_xy[..., 1])
    footholds[0] = stance.gripper_positions_world

    base_xy = gait.base_targets(stance.base_position_world[:2])
    base_points = np.empty((base_xy.shape[0], 3))
    base_points[:, :2] = base_xy
    base_points[:, 2] = terrain.height(base_xy[:, 0], base_xy[:, 1]) + base_height
    base_points[0] = stance.base_position_world
    base = concatenate(
        [
            base_path(
                base_points[c],
                base_points[c + 1],
                c * gait.period,
                (c + 1) * gait.period,
                shape=shape,
            )
            for c in range(gait.cycles)
        ]
    )
    swings = []
    for leg, cycle, t_start, t_end in gait.swing_intervals():
        x0, xf = footholds[cycle, leg - 1], footholds[cycle + 1, leg - 1]
        path = _swing(x0, xf, t_start, t_end, gait.step_height, shape, swing)
        swings.append(Swing(leg, cycle, t_start, t_end, path))
    return WalkPlan(
        gait=gait,
        stance=stance,
        footholds_world=footholds,
        base=base,
        swings=tuple(swings),
        shape=shape,
    )


def _swing(x0, xf, t_start, t_end, height, shape: str, swing: SwingShape | None) -> Path:
    """A swing of ``swing``'s shape where given, else of the trajectory ``shape``."""
    if swing is not None:
        return swing.path(x0, xf, t_start, t_end, height)
    return swing_path(x0, xf, t_start, t_end, height, shape=shape)
