"""A free gait: a non-periodic walk that steps only where the gripper can hold.

:class:`FreeGaitPlanner` follows the gait planner protocol (``plan(robot, terrain)
-> WalkPlan``) and keeps the crawl's timing: the same period, duty ratio, leg
sequence and swing intervals as the :class:`~gripwalk.plan.gait.CrawlGait` it is given,
the same spline (or linear) swings and base path (:mod:`gripwalk.plan.trajectory`). What
it changes is *where* each foot goes and how far the base goes:

- **the base** advances ``stride`` per cycle along the gait's direction, less in
  the last cycle so that it stops at the goal (``goal`` [m] ahead of its start), a
  level base ``base_height`` above the ground under its centre as in the crawl;
- **the candidates** of a swing are the graspable nodes of the terrain's grasp map
  (:func:`~gripwalk.world.graspability.graspability`, for ``gripper``) within
  ``search_radius`` of the crawl's foothold (the leg's initial offset from the base,
  carried to the base's position at the end of the cycle), and not behind the
  leg's previous foothold;
- **reach**: a candidate is kept only if the leg's inverse kinematics puts the
  gripper on it, within the joint limits, from the planned base at touch-down and
  all along the stance it starts (sampled up to the leg's next lift-off, with the
  next cycle's base advancing a full stride);
- **the objective**: among the reachable candidates, the one with the largest
  gravito-inertial acceleration margin (:func:`~gripwalk.analysis.stability.support_margins`,
  quasi-static: CoM acceleration 0, each grip holding ``holding_force``) of the
  support the step leads to: the three grippers that hold while the *next* leg of
  the sequence swings, with the base where it is at that lift-off. That is the
  weakest stance the new foothold has to carry (with a duty ratio of 0.75 the next
  swing starts at this touch-down); the four-grip stance at touch-down is always
  stronger. The CoM is the whole robot's (Pinocchio), at that configuration.

When a swing has no candidate (no graspable node near, or none in reach) the cycle
is tried again with half the base's advance; when that fails too, the plan stops at
the end of the previous cycle with all four grippers holding, and
:attr:`FreeGaitPlan.stop` says which leg, at which time and why, and how far the
plan got of its goal (the simulation logs it as a "plan_stop" event). When not even
the first cycle can be walked, :class:`NoFootholdError` (a
:class:`~gripwalk.errors.ConfigurationError`) says the same.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from gripwalk.analysis.stability import support_margins
from gripwalk.errors import (
    ConfigurationError,
    UnreachableTargetError,
    check_number,
    check_optional_number,
    require,
)
from gripwalk.model.robot import N_LEGS, Robot
from gripwalk.plan.crawl import CrawlPlanner, Swing, WalkPlan
from gripwalk.plan.swings import base_path
from gripwalk.plan.trajectory import concatenate
from gripwalk.world.graspability import GraspMap, GripperShape, graspability
from gripwalk.world.terrain import Terrain

__all__ = ["FreeGaitPlan", "FreeGaitPlanner", "FreeGaitStop", "NoFootholdError"]

#: How far [rad] beyond a joint limit a foothold still counts as within it (rounding).
LIMIT_SLACK = 1e-9
#: Base positions sampled along a stance for the reach check.
STANCE_SAMPLES = 9
#: The fractions of a stride the base tries to advance in a cycle, in order.
ADVANCES = (1.0, 0.5)


class NoFootholdError(ConfigurationError):
    """The free gait cannot walk even one cycle: a swing has no graspable foothold
    within reach. ``stop`` is the :class:`FreeGaitStop` (leg, time, why)."""

    def __init__(self, message: str, stop: FreeGaitStop) -> None:
        super().__init__(message)
        self.stop = stop


@dataclass(frozen=True)
class FreeGaitStop:
    """Why and where a free gait stopped short of its goal.

    Attributes:
        leg: the leg (1..4) whose swing found no foothold; None when the gait's
            cycles ran out before the goal.
        time: the planned start of that swing [s] (the end of the plan otherwise).
        reason: what was wrong, in words.
        distance: how far the plan takes the base along the direction of travel [m].
        goal: the distance the plan was to walk [m].
    """

    leg: int | None
    time: float
    reason: str
    distance: float
    goal: float

    @property
    def detail(self) -> str:
        """One line: the leg, the time, why, and how far the plan got."""
        who = f"leg {self.leg} at t = {self.time:.3f} s: " if self.leg is not None else ""
        return (
            f"{who}{self.reason}; the plan stops after {self.distance:.3f} m of its "
            f"{self.goal:.3f} m goal"
        )


@dataclass(frozen=True)
class FreeGaitPlan(WalkPlan):
    """A :class:`~gripwalk.plan.crawl.WalkPlan` of the free gait, with what it chose.

    Attributes:
        grasp_map: the grasp map the footholds were chosen on.
        margins: (swings,) the objective of each chosen foothold: the acceleration
            margin [m/s^2] of the support it leads to (module doc).
        candidates: (swings,) how many graspable nodes were in reach of each swing.
        stop: why the plan ends short of its goal, or None when it reaches it.
        goal: the distance the plan was to walk [m].
    """

    grasp_map: GraspMap | None = None
    margins: np.ndarray = field(default_factory=lambda: np.zeros(0))
    candidates: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    stop: FreeGaitStop | None = None
    goal: float = 0.0

    @property
    def distance(self) -> float:
        """How far the planned base goes along the direction of travel [m]."""
        d = np.asarray(self.gait.direction)
        return float((self.base.end[:2] - self.base.start[:2]) @ d)


@dataclass(frozen=True)
class FreeGaitPlanner(CrawlPlanner):
    """The free gait (module doc): the crawl's timing, footholds on graspable rock.

    It is a :class:`~gripwalk.plan.crawl.CrawlPlanner` (its ``gait``, ``trajectory``,
    ``base_height``, ``gripper_distance`` and their checks, its ``stance``) whose
    ``plan`` chooses the footholds.

    Attributes:
        gait: the crawl gait whose period, duty ratio, sequence, step height and
            direction it keeps; its ``stride`` is the base's advance per cycle [m] and
            its ``cycles`` the most cycles walked.
        goal: the distance to walk along the direction [m]; None: ``cycles * stride``.
        gripper: the gripper's shape for the grasp map.
        gravity: the gravity vector [m/s^2] (the grasp map's "down" and the margins').
        holding_force: each grip's holding force for the margins [N].
        search_radius: how far from the crawl's foothold a candidate may lie [m].
        grasp_map: a grasp map to use; None: computed on the terrain in ``plan``.
    """

    goal: float | None = None
    gripper: GripperShape = field(default_factory=GripperShape)
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81e-4)
    holding_force: float = 5.9
    search_radius: float = 0.04
    grasp_map: GraspMap | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        goal = check_optional_number("goal", self.goal, "m", minimum=0.0)
        object.__setattr__(self, "goal", goal)
        require(
            isinstance(self.gripper, GripperShape),
            f"gripper must be a GripperShape, got {self.gripper!r}",
        )
        gravity = np.asarray(self.gravity, dtype=float)
        require(
            gravity.shape == (3,) and bool(np.all(np.isfinite(gravity))),
            f"gravity must be three finite numbers [m/s^2], got {self.gravity!r}",
        )
        object.__setattr__(self, "gravity", tuple(float(g) for g in gravity))
        force = check_number("holding_force", self.holding_force, "N", minimum=0.0)
        object.__setattr__(self, "holding_force", force)
        radius = check_number("search_radius", self.search_radius, "m", minimum=0.0, strict=True)
        object.__setattr__(self, "search_radius", radius)
        require(
            self.grasp_map is None or isinstance(self.grasp_map, GraspMap),
            f"grasp_map must be a GraspMap or None, got {type(self.grasp_map).__name__}",
        )

    def grasp_map_on(self, terrain: Terrain) -> GraspMap:
        """The grasp map the planner steps on: its own, else ``gripper``'s on ``terrain``."""
        if self.grasp_map is not None:
            return self.grasp_map
        return graspability(terrain, self.gripper, self.gravity)

    def plan(self, robot: Robot, terrain: Terrain) -> FreeGaitPlan:
        """The free walk of ``robot`` over ``terrain`` from its stance at the origin.

        Raises:
            NoFootholdError: not even the first cycle can be walked (names the leg,
                the time and why).
        """
        return _Planner(self, robot, terrain).run()


class _Planner:
    """One planning of a free gait: the state carried from cycle to cycle."""

    def __init__(self, planner: FreeGaitPlanner, robot: Robot, terrain: Terrain) -> None:
        self.p, self.robot, self.terrain = planner, robot, terrain
        gait = planner.gait
        self.base_height, gripper_distance = planner.stance(robot)
        self.stance = robot.stance(
            terrain.height,
            base_xy=(0.0, 0.0),
            base_height=self.base_height,
            gripper_distance=gripper_distance,
        )
        self.direction = np.asarray(gait.direction, dtype=float)
        self.goal = gait.cycles * gait.stride if planner.goal is None else planner.goal
        self.grasp_map = planner.grasp_map_on(terrain)
        points, _ = self.grasp_map.points()
        self.points = points[np.asarray(terrain.contains(points[:, 0], points[:, 1]))]
        grippers, base = self.stance.gripper_positions_world, self.stance.base_position_world
        self.offsets = grippers[:, :2] - base[:2]  # each gripper's from the base
        self.data = robot.model.createData()
        self.mass = robot.mass
        # the swing intervals of one cycle, in the sequence's order (cycle 0)
        self.slots = [(leg, t0, t1) for leg, c, t0, t1 in gait.swing_intervals() if c == 0]

    # --- the walk, cycle by cycle -----------------------------------------------------
    def run(self) -> FreeGaitPlan:
        p, gait = self.p, self.p.gait
        footholds = self.stance.gripper_positions_world.copy()
        base = self.stance.base_position_world.copy()
        rows, segments, swings, margins, counts = [footholds.copy()], [], [], [], []
        stop = None
        for cycle in range(gait.cycles):
            progress = float((base[:2] - self.stance.base_position_world[:2]) @ self.direction)
            remaining = self.goal - progress
            if remaining <= 1e-9:
                break
            failure = None
            for fraction in ADVANCES:
                advance = min(fraction * gait.stride, remaining)
                next_advance = min(gait.stride, remaining - advance)
                walked = self._cycle(cycle, base, footholds, advance, next_advance)
                if not isinstance(walked, FreeGaitStop):
                    break
                failure = walked
            else:
                stop = dataclasses.replace(failure, distance=progress, goal=self.goal)
                break
            segment, cycle_swings, new_footholds, cycle_margins, cycle_counts = walked
            segments.append(segment)
            swings.extend(cycle_swings)
            margins.extend(cycle_margins)
            counts.extend(cycle_counts)
            footholds = new_footholds
            rows.append(footholds.copy())
            base = segment.end
        if not segments:
            raise NoFootholdError(f"the free gait cannot start: {stop.detail}", stop)
        base_plan = concatenate(segments)
        distance = float((base_plan.end[:2] - base_plan.start[:2]) @ self.direction)
        if stop is None and distance < self.goal - 1e-9:
            stop = FreeGaitStop(
                None,
                len(segments) * gait.period,
                f"the gait's {gait.cycles} cycles of {gait.stride:g} m end before the goal",
                distance,
                self.goal,
            )
        return FreeGaitPlan(
            gait=dataclasses.replace(gait, cycles=len(segments)),
            stance=self.stance,
            footholds_world=np.array(rows),
            base=base_plan,
            swings=tuple(swings),
            shape=p.trajectory,
            grasp_map=self.grasp_map,
            margins=np.array(margins),
            candidates=np.array(counts, dtype=int),
            stop=stop,
            goal=self.goal,
        )

    def _base_point(self, xy: np.ndarray) -> np.ndarray:
        z = float(self.terrain.height(xy[0], xy[1])) + self.base_height
        return np.array([xy[0], xy[1], z])

    def _cycle(
        self,
        cycle: int,
        base: np.ndarray,
        footholds: np.ndarray,
        advance: float,
        next_advance: float,
    ):
        """The cycle's base segment, swings, footholds, margins and candidate counts,
        with the base advancing ``advance`` [m] (and ``next_advance`` [m] the next
        cycle, at most, for the reach along the stances that run into it); or the
        FreeGaitStop of its first swing without a foothold."""
        p, gait = self.p, self.p.gait
        period, shape = gait.period, p.trajectory
        t_cycle = cycle * period
        end = self._base_point(base[:2] + advance * self.direction)
        segment = base_path(base, end, t_cycle, t_cycle + period, shape=shape)
        # the next cycle's base, as far as it may go (for the reach along the stances
        # that run into it)
        ahead = self._base_point(end[:2] + max(next_advance, 0.0) * self.direction)
        following = base_path(end, ahead, t_cycle + period, t_cycle + 2 * period, shape=shape)
        footholds = footholds.copy()
        swings, margins, counts = [], [], []
        for j, (leg, t0, t1) in enumerate(self.slots):
            t_start, t_end = t_cycle + t0, t_cycle + t1
            k = leg - 1
            nominal = end[:2] + self.offsets[k]
            # the stance this foothold starts: from touch-down to the next lift-off
            stance_times = np.linspace(t_end, t_start + period, STANCE_SAMPLES)
            bases = np.array(
                [
                    (segment if t <= t_cycle + period else following).evaluate(t)[0]
                    for t in stance_times
                ]
            )
            found = self._choose(leg, footholds, nominal, bases, t_end, j, segment, following)
            if isinstance(found, str):
                why = f"{found} (the base advancing {advance:.3f} m in cycle {cycle + 1})"
                return FreeGaitStop(leg, t_start, why, 0.0, 0.0)
            foothold, margin, count = found
            path = p.swing(footholds[k], foothold, t_start, t_end)
            swings.append(Swing(leg, cycle, t_start, t_end, path))
            footholds[k] = foothold
            margins.append(margin)
            counts.append(count)
        return segment, swings, footholds, margins, counts

    # --- one foothold -----------------------------------------------------------------
    def _choose(self, leg, footholds, nominal, bases, t_end, j, segment, following):
        """The chosen foothold (3,), its margin and the count of reachable candidates;
        or why there is none (a string)."""
        p, k = self.p, leg - 1
        near = np.hypot(self.points[:, 0] - nominal[0], self.points[:, 1] - nominal[1])
        ahead = (self.points[:, :2] - footholds[k, :2]) @ self.direction >= 0.0
        chosen = self.points[(near <= p.search_radius) & ahead]
        where = f"({nominal[0]:.3f}, {nominal[1]:.3f}) m"
        if chosen.shape[0] == 0:
            return (
                f"no graspable point within search_radius {p.search_radius:g} m of its "
                f"nominal foothold {where} (and not behind its last one)"
            )
        ik = self.robot.legs[k].ik
        reachable, out_of_reach, beyond = [], 0, 0
        for point in chosen:
            try:
                angles = ik.inverse(point[None, :] - bases)
            except UnreachableTargetError:
                out_of_reach += 1
                continue
            if np.any(angles < ik.lower - LIMIT_SLACK) or np.any(angles > ik.upper + LIMIT_SLACK):
                beyond += 1
                continue
            reachable.append(point)
        if not reachable:
            return (
                f"none of the {chosen.shape[0]} graspable points within {p.search_radius:g} m "
                f"of its nominal foothold {where} is reachable along its stance "
                f"({out_of_reach} out of the leg's reach, {beyond} beyond its joint limits)"
            )
        # the support the step leads to: the next leg of the sequence lifts off
        next_leg, next_start = self._next_swing(j, t_end)
        base_then = (segment if next_start <= segment.tf else following).evaluate(next_start)[0]
        grasping = np.ones(N_LEGS, dtype=bool)
        grasping[next_leg - 1] = False
        best, best_margin = None, -np.inf
        for point in reachable:
            grippers = footholds.copy()
            grippers[k] = point
            q = self.robot.configuration(base_then, grippers)
            com = pin.centerOfMass(self.robot.model, self.data, q)
            margin = support_margins(
                com, grippers, grasping, self.mass, p.gravity, p.holding_force
            ).acceleration
            if margin > best_margin:
                best, best_margin = point, margin
        return best.copy(), float(best_margin), len(reachable)

    def _next_swing(self, j: int, t_end: float) -> tuple[int, float]:
        """The leg that swings after the j-th of the cycle and its lift-off time [s]."""
        period = self.p.gait.period
        cycle_start = t_end - self.slots[j][2]
        if j + 1 < len(self.slots):
            leg, t0, _ = self.slots[j + 1]
            return leg, cycle_start + t0
        leg, t0, _ = self.slots[0]
        return leg, cycle_start + period + t0
