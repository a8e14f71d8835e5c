"""The one simulation loop: the bookkeeping of a run, around a stepper.

Before the loop, everything that does not depend on the simulated state is
planned (:mod:`gripwalk.engine.assembly`). The driver then owns what every run shares,
whatever advances its state (:mod:`gripwalk.engine.steppers`):

- the plan blocks: joint targets by inverse kinematics, :data:`PLAN_BLOCK` steps at
  a time (the stepper's ``joint_targets`` when it has one: the native stepper's are
  compiled; else the plan's);
- each step's gripper depths below the ground and centre of mass, for a stepper
  that does not write them (``writes_gaps_and_com``);
- the touch-down / lift-off schedule, the grasp or miss of each touch-down, the
  anchor rule (the gripper model's);
- the detachments (the gripper model's ``breaks``), the flotation, the goal, the
  divergence;
- the events, the logs, the force statistics, the result, its planned positions at
  the logged times (the stepper's ``planned_positions`` when it has them: the native
  stepper's are compiled; else the plan's) and its stability margins (the stepper's
  ``margins`` when it has them: the native stepper's are compiled; else
  :func:`~gripwalk.analysis.stability.margin_series`). A stepper that ``keeps_record``
  (the native one) writes the log rows and the statistics of its steps itself, as
  the driver would (its ``record`` gives the statistics after the loop); the driver
  then only logs the final sample.

It cuts the run into segments, from one step to the next scheduled change, the
end of a plan block or the next callback step; the stepper advances a segment
and stops early after a step at which a grip may break or the state diverged.
The driver then does that step's bookkeeping, in this order: detachment,
divergence, goal, callback, the stop on floating.
"""

from __future__ import annotations

import bisect
import math
import warnings
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from gripwalk.analysis.results import (
    ARRAY_FIELDS,
    MARGIN_FIELDS,
    MIN_HOLDING,
    Event,
    SimulationResult,
    force_norms,
    grippers_holding,
    reaches_goal,
)
from gripwalk.analysis.stability import margin_series
from gripwalk.engine.assembly import World
from gripwalk.engine.assembly_checks import with_reach_advice
from gripwalk.engine.steppers import PART_FAILED, gripper_forces
from gripwalk.errors import (
    ConfigurationError,
    GripwalkWarning,
    PartError,
    SimulationDivergedError,
    UnreachableTargetError,
)
from gripwalk.model.robot import N_LEGS, Robot
from gripwalk.scenario import absolute_paths
from gripwalk.world.bodies import BodyTouch
from gripwalk.world.contact import FootContacts, GripperState

#: Joint targets are planned this many steps at a time.
PLAN_BLOCK = 4096
#: A generalised velocity above this [m/s or rad/s] counts as a divergence.
DIVERGENCE_SPEED = 1e3
#: A swinging gripper this far below the ground [m] is a collision.
COLLISION_DEPTH = 1e-4

#: The result's arrays that the plan gives (at the logged times), not the log.
PLANNED_FIELDS = ("gripper_position_desired", "base_position_desired")

# gripper states as plain ints (comparing with an IntEnum is slow)
_ATTACHED, _SWING, _DETACHED = (
    int(GripperState.ATTACHED),
    int(GripperState.SWING),
    int(GripperState.DETACHED),
)


class Run:
    """The state of one run, shared by the driver and its stepper.

    Attributes a stepper reads or writes: ``q``, ``v`` (the state, updated in place),
    ``tau`` (nv,) scratch, ``dt``, ``jq``, ``jv`` (the actuated joints' indices),
    ``phi_des``, ``rate_des`` (the block's joint targets), ``state`` (gripper states,
    plain ints), ``held`` (4,) 1.0 where a gripper holds, ``anchor`` (4, 3),
    ``normal`` (4, 3) (the terrain normals at the anchors), ``block`` (the block
    buffers: state before each step, gripper positions, forces, torques),
    ``dynamics``, ``gripper``, ``controller``, ``terrain``, ``divergence_sq``.
    """

    def __init__(self, world: World, v0: np.ndarray, stepper=None) -> None:
        sc, robot, dyn = world.scenario, world.robot, world.dynamics
        model = dyn.model
        self.world, self.scenario, self.dt = world, sc, sc.dt
        self.dynamics, self.terrain = dyn, world.terrain
        self.gripper, self.controller, self.plan = world.gripper, world.controller, world.plan
        self.q = np.array(world.plan.stance.q, dtype=np.float64)
        self.v = np.array(v0, dtype=np.float64)
        self.tau = np.zeros(model.nv)
        self.jq = np.ascontiguousarray(robot.joint_q_index, dtype=np.intc)
        self.jv = np.ascontiguousarray(robot.joint_v_index, dtype=np.intc)
        self.divergence_sq = DIVERGENCE_SPEED**2
        self.n_steps = int(math.ceil((world.plan.duration + sc.settle_time) / self.dt - 1e-9))
        dyn.update(self.q, self.v)
        # all four grippers hold where they stand
        self.state = [_ATTACHED] * N_LEGS
        self.held = np.ones(N_LEGS)
        self.anchor = dyn.positions.copy()
        self.normal = world.terrain.normal(self.anchor[:, 0], self.anchor[:, 1])
        n_act = self.jv.size
        self.block = (
            np.zeros((PLAN_BLOCK, model.nq)),
            np.zeros((PLAN_BLOCK, model.nv)),
            np.zeros((PLAN_BLOCK, N_LEGS, 3)),
            np.zeros((PLAN_BLOCK, N_LEGS, 3)),
            np.zeros((PLAN_BLOCK, n_act)),
        )
        self.block_use = np.zeros((PLAN_BLOCK, N_LEGS))  # each step's grip use
        # each step's gripper depths below the ground (Terrain.depth_below) and centre
        # of mass: a stepper with ``writes_gaps_and_com`` writes them, else the driver
        self.block_gap = np.full((PLAN_BLOCK, N_LEGS), -np.inf)
        self.block_com = np.zeros((PLAN_BLOCK, 3))
        self.own_rows = not getattr(stepper, "writes_gaps_and_com", False)
        self.com_data = model.createData()  # the driver's CoM, apart from the stepper's
        # the stepper logs its steps and keeps their statistics (the driver, else)
        self.keeps_record = getattr(stepper, "keeps_record", False)
        self.swing_tag = np.full(N_LEGS, -1, dtype=np.int32)  # swing number while swinging
        self.swings_started = [0] * N_LEGS
        self.reported: set[tuple[int, int]] = set()  # (leg, swing) with a collision event
        self.phi_des = self.rate_des = None
        self.block_start = 0
        self.stats = _Stats(self.dt)
        self.events: list[Event] = []
        # where a touch-down can grasp (None: anywhere), and a plan's early stop
        self.grasp_map = getattr(world, "grasp_map", None)
        stop = getattr(world.plan, "stop", None)
        if stop is not None:
            self.events.append(Event(stop.time, "plan_stop", stop.leg, None, stop.detail))
        self.start_x = float(self.q[0])
        self.goal_x = self.start_x + sc.goal - sc.goal_tolerance
        self.floating = self.goal_event = False
        self.any_held = True
        # touch-downs and lift-offs at the step nearest to their planned time
        # (leg, what happens, the planned foothold of a touch-down)
        self.schedule: dict[int, list[tuple[int, int, np.ndarray]]] = {}
        for swing in world.plan.swings:
            for time, kind in ((swing.t_start, _SWING), (swing.t_end, _ATTACHED)):
                self.schedule.setdefault(round(time / self.dt), []).append(
                    (swing.leg - 1, kind, swing.path.end)
                )
        self.log_every = max(1, round(sc.log_interval / self.dt)) if sc.log_interval > 0 else 1
        self.log = _Log(self.n_steps // self.log_every + 2, model.nq, model.nv, n_act)
        # the bodies' contact with the rock (None without body_contact): per step the
        # rock's total force on them, the deepest sphere and its depth, which bodies touch
        touch = world.body_contact is not None
        self.touch = BodyTouch(world.body_contact, world.spheres, world.terrain) if touch else None
        # the free grippers' stick anchors on the rock (the ground's friction)
        self.feet = FootContacts(N_LEGS)
        self.body_names = world.spheres.names if touch else ()
        self.block_body = np.zeros((PLAN_BLOCK, 3))
        self.block_depth = np.zeros(PLAN_BLOCK)
        self.block_deep = np.full(PLAN_BLOCK, -1, dtype=np.int64)
        self.block_touch = np.zeros((PLAN_BLOCK, len(self.body_names)), dtype=bool)
        self.body_touching = np.zeros(len(self.body_names), dtype=bool)

    def part_name(self, part: int) -> str:
        """The name of a part that went below the rock: gripper ``part`` (0-based) below
        :data:`N_LEGS`, else the body of the contact sphere ``part - N_LEGS``."""
        if part < N_LEGS:
            return f"gripper {part + 1}"
        return self.body_names[self.touch.spheres.bodies[part - N_LEGS]]

    def record_bodies(self, row: int, stage) -> None:
        """Keep a step's body contacts (a stepper calls it after each step with its
        first stage's :meth:`~gripwalk.world.bodies.BodyTouch.stage`) in row ``row``."""
        touching, anchors, total, deepest, sphere = stage
        self.touch.commit(touching, anchors)
        self.block_body[row] = total
        self.block_depth[row] = deepest
        self.block_deep[row] = sphere
        self.block_touch[row] = False
        if sphere >= 0:
            self.block_touch[row, self.touch.spheres.bodies[touching]] = True


def run(
    world: World,
    stepper,
    v0: np.ndarray,
    callback: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
    callback_interval: float = 0.02,
) -> SimulationResult:
    """Simulate ``world``'s walk from its stance at velocity ``v0`` with ``stepper``.

    Raises:
        SimulationDivergedError: the state became non-finite or exploded; its
            ``result`` holds what was simulated until then.
        PartError: a part of one's own raised or returned a wrong or non-finite
            output; its ``result`` holds what was simulated until then.
    """
    sc, dt = world.scenario, world.scenario.dt
    r = Run(world, v0, stepper)
    stepper.start(r)
    every = max(1, round(callback_interval / dt))
    changes_at = sorted(r.schedule)
    steps = r.n_steps
    k = 0
    forces = torques = None
    while k < r.n_steps:
        row = k - r.block_start
        if r.phi_des is None or row >= PLAN_BLOCK:
            if r.phi_des is not None:
                _close_block(r, row)
            r.block_start, row = k, 0
            r.phi_des, r.rate_des = _targets(r, k, stepper)
        changes = r.schedule.get(k)
        if changes:  # the kinematics are at (q, v): Run() and each segment's end put them there
            _apply_changes(r, k * dt, changes)
        # this segment: up to the next schedule step, the block's end, the next callback
        end = min(r.block_start + r.phi_des.shape[0], r.n_steps)
        i = bisect.bisect_right(changes_at, k)
        if i < len(changes_at):
            end = min(end, changes_at[i])
        if callback is not None:
            end = min(end, -(-k // every) * every + 1)
        if r.floating and sc.stop_on_floating:
            end = k + 1  # floating from a schedule change: this step, then stop
        done, why = stepper.advance(r, k, end - k, row)
        if done == 0 and why == PART_FAILED:  # at the segment's first step
            _close_block(r, row)
            _part_failed(r, stepper, k)
        done, left = _on_terrain(r, row, done)
        r1 = row + done
        if r.own_rows:
            _gaps(r, row, r1)
        last, lr = k + done - 1, r1 - 1
        block_q, _, _, block_forces, block_torques = r.block
        if not r.keeps_record:
            _grip_use(r, row, r1, k)
            _log_rows(r, k, last)
        if r.touch is not None:
            _body_events(r, row, r1, k)
        forces, torques = block_forces[lr], block_torques[lr]
        # the goal, for the segment's steps but its last (no detachment or divergence there)
        if not r.goal_event and not r.floating and done > 1:
            x_after = block_q[row + 1 : r1, 0]
            hits = np.flatnonzero(x_after >= r.goal_x)
            if hits.size:
                _goal(r, k + int(hits[0]) + 1, float(x_after[hits[0]]))
        # the segment's last step: detachment, divergence, goal, callback, stop
        if r.any_held:
            _detach(r, last * dt, forces)
        r.dynamics.update(r.q, r.v)
        diverged = not r.v.dot(r.v) < r.divergence_sq  # also catches NaN
        if not diverged and not r.goal_event and not r.floating and r.q[0] >= r.goal_x:
            _goal(r, last + 1, float(r.q[0]))
        # (after the segment's other events: a collision comes after those at its time)
        _collisions(r, row, r1)
        if diverged:
            _close_block(r, r1)
            _diverged(r, stepper, last + 1)
        if why == PART_FAILED and not left:
            _close_block(r, r1)
            _part_failed(r, stepper, last + 1)
        if callback is not None and last % every == 0:
            callback(last * dt, r.q.copy(), forces.copy())
        k = last + 1
        if left:
            x, y = float(r.q[0]), float(r.q[1])
            x0, x1, y0, y1 = r.terrain.extent
            r.events.append(
                Event(
                    k * dt,
                    "left_terrain",
                    None,
                    None,
                    f"the base left the terrain at (x, y) = ({x:.3f}, {y:.3f}) m; it covers "
                    f"x in [{x0:.3f}, {x1:.3f}] m, y in [{y0:.3f}, {y1:.3f}] m: the run ends",
                )
            )
            steps = k
            break
        if r.floating and sc.stop_on_floating:
            steps = k
            break
    _close_block(r, steps - r.block_start)
    # the final sample: the state after the last step, its forces, the last step's
    # targets and torques
    dyn = r.dynamics
    final = gripper_forces(r.gripper, dyn, r.anchor, r.held, r.terrain, r.feet)
    body = np.zeros(3)
    if r.touch is not None:
        r.touch.generalised(dyn.model, dyn.data, r.v)
        body = r.touch.total
    r.log.add(
        pin.centerOfMass(dyn.model, r.com_data, r.q),
        steps * dt,
        r.q,
        r.v,
        r.phi_des[lr],
        r.rate_des[lr],
        dyn.positions,
        final,
        r.state,
        torques,
        r.gripper.grip_use(final, r.normal) * r.held,
        body,
    )
    return _result(r, stepper, steps)


# --- the bookkeeping --------------------------------------------------------------
def _targets(r: Run, k: int, stepper=None) -> tuple[np.ndarray, np.ndarray]:
    """Desired joint angles and rates (rows, n) of the block of steps from step k on,
    by inverse kinematics (C-contiguous float64, as the native kernel takes): the
    stepper's compiled ones when it has them (``joint_targets``, None when it does
    not support the plan or a target is out of reach), else the plan's."""
    rows = min(PLAN_BLOCK, r.n_steps - k)
    compiled = getattr(stepper, "joint_targets", None)
    targets = None if compiled is None else compiled(r, k, rows)
    if targets is not None:
        return targets
    times = (k + np.arange(rows)) * r.dt
    try:
        angles, rates = r.plan.joint_targets(r.world.robot, times)
    except UnreachableTargetError as exc:  # a point between the samples build_world checks
        raise with_reach_advice(exc) from None
    return (
        np.ascontiguousarray(angles, dtype=np.float64),
        np.ascontiguousarray(rates, dtype=np.float64),
    )


def _apply_changes(r: Run, t: float, changes) -> None:
    """Lift-offs and touch-downs scheduled at time t.

    A touch-down grasps only when the gripper is within ``grasp_tolerance`` of its
    planned foothold (a gripper far from it, e.g. on a floating robot, closes on
    nothing: a "miss" event, and it counts as detached) and, with a grasp map (the
    world's ``grasp_map``, ``scenario.graspability``), where the map says the rock
    is graspable under the gripper (else a "miss", not graspable); the gripper
    model's ``anchor_point`` puts the spring's rest point. A detached gripper grasps
    again only with ``regrasp``.
    """
    sc, state, positions = r.scenario, r.state, r.dynamics.positions
    regrasp = getattr(r.gripper, "regrasp", sc.regrasp)
    for leg, kind, foothold in changes:
        if kind == _SWING and state[leg] == _ATTACHED:
            state[leg] = _SWING
            r.swing_tag[leg] = r.swings_started[leg]
            r.swings_started[leg] += 1
            r.events.append(Event(t, "liftoff", leg + 1))
        elif kind == _ATTACHED and (state[leg] == _SWING or (state[leg] == _DETACHED and regrasp)):
            r.swing_tag[leg] = -1
            miss = float(np.linalg.norm(positions[leg] - foothold))
            x, y = float(positions[leg, 0]), float(positions[leg, 1])
            why = None
            if miss > sc.grasp_tolerance:
                why = f"> grasp_tolerance {sc.grasp_tolerance:g} m"
            elif r.grasp_map is not None and not r.grasp_map.graspable_at(x, y):
                why = (
                    f"on rock that is not graspable ({r.grasp_map.reason_at(x, y)}) at "
                    f"({x:.3f}, {y:.3f}) m"
                )
            if why is not None:
                state[leg] = _DETACHED
                detail = f"gripper {miss:.4f} m from its foothold {why}: nothing to grasp"
                r.events.append(Event(t, "miss", leg + 1, None, detail, distance=miss))
                continue
            state[leg] = _ATTACHED
            r.anchor[leg] = r.gripper.anchor_point(positions[leg], foothold)
            r.normal[leg] = r.terrain.normal(r.anchor[leg, 0], r.anchor[leg, 1])
            r.events.append(Event(t, "touchdown", leg + 1))
    _held_changed(r, t)


def _detach(r: Run, t: float, forces: np.ndarray) -> None:
    """Detach the held grippers whose force at time t breaks the grip (the gripper
    model's ``breaks``)."""
    broken = r.gripper.breaks(forces, r.normal, r.held)
    if not broken.any():
        return
    for leg in np.flatnonzero(broken):
        leg = int(leg)
        r.state[leg] = _DETACHED
        norm = float(np.sqrt(forces[leg] @ forces[leg]))
        detail = r.gripper.describe_break(forces[leg], r.normal[leg])
        r.events.append(Event(t, "detach", leg + 1, norm, detail))
    _held_changed(r, t)


def _held_changed(r: Run, t: float) -> None:
    """Refresh ``held`` from the states; the robot floats (once, with an event) when
    no gripper holds it any more."""
    r.held[:] = [s == _ATTACHED for s in r.state]
    r.any_held = _ATTACHED in r.state
    if not r.any_held and not r.floating:
        r.floating = True
        r.events.append(Event(t, "floating", None, None, "no gripper holds the robot any more"))
        _early_floating(r, t)


#: Every grip broken within this share of the walk says that the stance or the gains
#: do not fit the robot.
EARLY_SHARE = 0.01


def _early_floating(r: Run, t: float) -> None:
    """No grip holds within :data:`EARLY_SHARE` of the walk, the grips having broken
    (not a swing's lift-off or a missed grasp alone): where gripwalk chose
    the stance or the gains (``world.derived``), a ConfigurationError that says to set
    them; where the user set them all, a warning (the run goes on)."""
    duration = r.n_steps * r.dt
    broke = {e.gripper for e in r.events if e.kind == "detach"}
    if not (t < EARLY_SHARE * duration and broke):
        return
    sc = r.scenario
    line = (
        f"every grip broke within the first {100 * EARLY_SHARE:g} % of the walk (the last at "
        f"t = {t:.4f} s "
        f"of {duration:.3f} s; kp = {sc.kp:g} N m/rad, kd = {sc.kd:g} N m s/rad, base height "
        f"{sc.base_height:.3f} m)"
    )
    derived = r.world.derived
    if derived:
        raise ConfigurationError(
            f"{line}: the {' and the '.join(derived)} that gripwalk chose do not fit this "
            f"robot; set them (--kp, --kd, --base-height, or the leg file's [gains] and "
            f"[stance])"
        )
    warnings.warn(f"{line}: the robot floats from the start", GripwalkWarning, stacklevel=4)


def _goal(r: Run, step: int, x: float) -> None:
    r.goal_event = True
    r.events.append(Event(step * r.dt, "goal", None, None, f"base {x - r.start_x:.4f} m ahead"))


def _on_terrain(r: Run, row: int, done: int) -> tuple[int, bool]:
    """The steps of the segment to keep, and whether the base left the terrain: the run
    ends on the first state after a step with the base's (x, y) outside the terrain's
    extent (the state is put back to it; the steps after it are dropped)."""
    x0, x1, y0, y1 = r.terrain.extent
    x, y = float(r.q[0]), float(r.q[1])
    if x0 <= x <= x1 and y0 <= y <= y1:
        return done, False
    after = r.block[0][row + 1 : row + done, :2]  # the states after each step but the last
    outside = (after[:, 0] < x0) | (after[:, 0] > x1) | (after[:, 1] < y0) | (after[:, 1] > y1)
    first = int(np.argmax(outside)) if outside.any() else done - 1
    if first < done - 1:
        r.q[:] = r.block[0][row + first + 1]
        r.v[:] = r.block[1][row + first + 1]
    return first + 1, True


def _grip_use(r: Run, row: int, r1: int, k: int) -> None:
    """Each step's use of each held grip in the segment (rows row..r1 of the block,
    from step k on): the gripper model's ``grip_use`` of its force at its anchor's
    normal (held and normals are the segment's); and its largest so far."""
    forces = r.block[3][row:r1]
    use = r.gripper.grip_use(forces, r.normal) * r.held
    r.block_use[row:r1] = use
    at = use.argmax(axis=0)
    peak = use[at, np.arange(N_LEGS)]
    for leg in np.flatnonzero(peak > r.stats.max_use):
        r.stats.max_use[leg] = peak[leg]
        r.stats.max_use_time[leg] = (k + int(at[leg])) * r.dt
        r.stats.use_direction[leg] = r.gripper.use_direction(forces[at[leg], leg], r.normal[leg])


def _log_rows(r: Run, first: int, last: int) -> None:
    """Log the steps first..last (inclusive) that fall on the log interval."""
    every, start = r.log_every, r.block_start
    j0 = -(-first // every) * every
    if j0 <= last:
        ks = np.arange(j0, last + 1, every)
        # the block's rows ks - start, as a strided view (no copy before the log's)
        rows = slice(j0 - start, last + 1 - start, every)
        block_q, block_v, positions, forces, torques = r.block
        if r.own_rows:
            model, data = r.dynamics.model, r.com_data
            for row in range(rows.start, rows.stop, every):
                r.block_com[row] = pin.centerOfMass(model, data, block_q[row])
        r.log.add_rows(
            r.block_com[rows],
            ks * r.dt,
            block_q[rows],
            block_v[rows],
            r.phi_des[rows],
            r.rate_des[rows],
            positions[rows],
            forces[rows],
            r.state,
            torques[rows],
            r.block_use[rows],
            r.block_body[rows],
        )


def _gaps(r: Run, row: int, r1: int) -> None:
    """Each step's gripper depths below the ground in rows row..r1 of the block (the
    terrain's :meth:`~gripwalk.world.terrain.Terrain.depth_below` of the logged positions),
    for a stepper that does not write them."""
    points = r.block[2][row:r1]
    r.block_gap[row:r1] = r.terrain.depth_below(points[..., 0], points[..., 1], points[..., 2])


def _close_block(r: Run, rows: int) -> None:
    """Fold a block of steps into the statistics (unless the stepper keeps them)."""
    if r.keeps_record:
        return
    forces = r.block[3]
    r.stats.add(forces[:rows], r.block_start)
    _depths(r, rows)


def _depths(r: Run, rows: int) -> None:
    """The deepest any part went below the rock in a block: the grippers (their
    point's height below the ground) and the bodies (their spheres' depth)."""
    if rows == 0:
        return
    stats = r.stats
    gaps = r.block_gap[:rows].ravel()
    i = int(np.argmax(gaps))
    if gaps[i] > stats.max_depth:
        stats.max_depth = float(gaps[i])
        stats.max_depth_time = (r.block_start + i // N_LEGS) * r.dt
        stats.max_depth_part = r.part_name(i % N_LEGS)
    if r.touch is not None:
        i = int(np.argmax(r.block_depth[:rows]))
        if r.block_depth[i] > stats.max_depth:
            stats.max_depth = float(r.block_depth[i])
            stats.max_depth_time = (r.block_start + i) * r.dt
            stats.max_depth_part = r.part_name(N_LEGS + int(r.block_deep[i]))


def _body_events(r: Run, row: int, r1: int, k: int) -> None:
    """A "body_contact" event each time a body starts touching the rock."""
    touch = r.block_touch[row:r1]
    if not (touch.any() or r.body_touching.any()):  # no body touches, before nor during
        return
    before = np.vstack((r.body_touching[None], touch[:-1]))
    for i, body in zip(*np.nonzero(touch & ~before), strict=True):
        depth = r.block_depth[row + i]
        r.events.append(
            Event(
                (k + int(i)) * r.dt,
                "body_contact",
                None,
                None,
                f"{r.body_names[body]} touches the rock (deepest sphere {depth * 1000:.2f} mm in)",
            )
        )
    r.body_touching = touch[-1].copy()


def _collisions(r: Run, row: int, r1: int) -> None:
    """Collision events for swinging grippers more than :data:`COLLISION_DEPTH` below
    the ground in a segment (rows row..r1 of the block: their depths below it), once
    per swing.

    The event only reports the touch: the ground's push (the gripper model's) is what
    pushes the gripper back out.
    """
    tags = r.swing_tag  # the segment's (the schedule changes at segments' ends)
    legs = [
        leg for leg in range(N_LEGS) if tags[leg] >= 0 and (leg, int(tags[leg])) not in r.reported
    ]
    if not legs:
        return
    deep = r.block_gap[row:r1, legs] > COLLISION_DEPTH
    if not deep.any():
        return
    # each leg's first step that deep, in step then leg order
    hits = sorted(
        (int(np.argmax(deep[:, i])), leg) for i, leg in enumerate(legs) if deep[:, i].any()
    )
    for i, leg in hits:
        key = (leg, int(tags[leg]))
        r.reported.add(key)
        depth = r.block_gap[row + i, leg]
        r.events.append(
            Event(
                (r.block_start + row + i) * r.dt,
                "collision",
                key[0] + 1,
                None,
                f"gripper {depth:.4f} m below the ground",
            )
        )


def _result(r: Run, stepper, steps: int) -> SimulationResult:
    sc = r.scenario
    if r.keeps_record:
        r.stats.fold(stepper.record(), r.gripper, r.part_name)
    arrays = r.log.arrays()
    times = arrays["time"]
    compiled = getattr(stepper, "planned_positions", None)
    planned = None if compiled is None else compiled(times)
    if planned is None:
        planned = r.plan.base_targets(times)[0], r.plan.gripper_targets(times)[0]
    arrays["base_position_desired"], arrays["gripper_position_desired"] = planned
    arrays.update(_margins(r, arrays, stepper))
    q = np.nan_to_num(r.q)
    distance = float(q[0] - r.start_x)
    holding = grippers_holding(arrays["gripper_state"])  # at the end of the run
    summary = {
        "mean_force": r.stats.sum / max(steps, 1),
        "max_force": r.stats.max.copy(),
        "max_force_time": r.stats.max_time.copy(),
        "max_grip_use": r.stats.max_use.copy(),
        "max_grip_use_time": r.stats.max_use_time.copy(),
        "grip_use_direction": list(r.stats.use_direction),
        "max_depth": r.stats.max_depth,
        "max_depth_time": r.stats.max_depth_time,
        "max_depth_part": r.stats.max_depth_part,
        "steps": int(steps),
        "simulated_time": steps * r.dt,
        "distance": distance,
        "goal": float(sc.goal),
        "goal_reached": reaches_goal(
            distance,
            float(sc.goal),
            sc.goal_tolerance,
            r.floating or (holding is not None and holding < MIN_HOLDING),
        ),
        "dt": r.dt,
    }
    timed = getattr(stepper, "part_times", None)
    if timed is not None and (times := timed()):
        summary["part_time"] = times
    events = sorted(r.events, key=lambda event: event.time)
    return SimulationResult(
        scenario=absolute_paths(sc.to_dict()),
        events=events,
        stats=summary,
        backend=stepper.name,
        **arrays,
    )


def _margins(r: Run, arrays: dict[str, np.ndarray], stepper=None) -> dict[str, np.ndarray]:
    """The stability margins of the logged samples (:mod:`gripwalk.analysis.stability`): the
    logged CoM (the stepper's, else Pinocchio's), its acceleration by Newton from the
    logged forces (the grippers', the bodies', the weight), each gripper's pull-off
    limit as its holding force. The stepper's compiled margins when it has them
    (``margins``, None for arguments it does not take), else
    :func:`~gripwalk.analysis.stability.margin_series`."""
    com = r.log.com[: r.log.n]
    mass = r.world.robot.mass
    gravity = np.asarray(r.scenario.gravity_terrain, dtype=float)
    external = _external_force(arrays["gripper_force"], arrays["body_force"])
    limits = getattr(r.gripper, "limits", None)
    holding = limits()[0] if limits is not None else r.gripper.holding_force
    arguments = (
        com,
        arrays["gripper_position"],
        arrays["gripper_state"] == _ATTACHED,
        mass,
        gravity,
        holding,
        external / mass + gravity,
    )
    compiled = getattr(stepper, "margins", None)
    series = None if compiled is None else compiled(*arguments)
    tumble, margin, edge = margin_series(*arguments) if series is None else series
    return {
        "tumble_margin": tumble,
        "acceleration_margin": margin,
        "weakest_edge": edge.astype(np.int8),
    }


def _external_force(gripper_force: np.ndarray, body_force: np.ndarray) -> np.ndarray:
    """The logged samples' external forces but the weight (N, 3) [N]: the grippers'
    (N, n, 3) summed, then the bodies' (N, 3). The grippers' are added one at a time
    from +0: the numbers of ``gripper_force.sum(axis=1)``, signed zeros included, in
    a quarter of its time (its reduction loop runs over the 3 components)."""
    total = 0.0 + gripper_force[:, 0]
    for j in range(1, gripper_force.shape[1]):
        total += gripper_force[:, j]
    return total + body_force


def _diverged(r: Run, stepper, steps: int) -> None:
    t = steps * r.dt
    bad = ~np.isfinite(r.v)
    index = int(np.flatnonzero(bad)[0]) if bad.any() else int(np.argmax(np.abs(r.v)))
    where = _velocity_name(r.world.robot, index)
    value = r.v[index]
    result = _result(r, stepper, steps)
    raise SimulationDivergedError(
        f"simulation diverged at t = {t:.5f} s (step {steps}): velocity of {where} is "
        f"{float(value):.6g}; try a smaller time step than dt = {r.dt:g} s "
        f"(or integrator 'rk4'); the result up to here is in the exception's .result",
        result=result,
    )


def _part_failed(r: Run, stepper, step: int) -> None:
    """A part of one's own failed at ``step`` (not done): raise PartError with the
    stepper's one line and the result up to the step before."""
    message, exc = stepper.failure(step)
    result = _result(r, stepper, step)
    raise PartError(
        f"{message}; the result up to here is in the exception's .result", result, exc
    ) from exc


class _Stats:
    """Force statistics accumulated block by block over every step."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.sum = np.zeros(N_LEGS)
        self.max = np.zeros(N_LEGS)
        self.max_time = np.zeros(N_LEGS)
        self.max_use = np.zeros(N_LEGS)  # the largest grip use, when, in which direction
        self.max_use_time = np.zeros(N_LEGS)
        self.use_direction = ["none"] * N_LEGS
        self.max_depth, self.max_depth_time, self.max_depth_part = 0.0, 0.0, "none"

    def add(self, forces: np.ndarray, start: int) -> None:
        """Add a block of forces (n, 4, 3) whose first step is step ``start``."""
        if forces.shape[0] == 0:
            return
        norms = force_norms(forces)
        self.sum += norms.sum(axis=0)
        at = norms.argmax(axis=0)
        peak = norms[at, np.arange(N_LEGS)]
        over = peak > self.max
        self.max[over] = peak[over]
        self.max_time[over] = self.force_time(start, at[over])

    def force_time(self, start, offset):
        """The time [s] of a block's step ``offset`` (the block from step ``start``)."""
        return start * self.dt + offset * self.dt

    def fold(self, record: dict, gripper, part_name: Callable[[int], str]) -> None:
        """The statistics of a stepper that keeps them (its ``record()``: per gripper
        the sum and the largest of its ``|F|`` and the step of the largest, its
        largest grip use, the step, force and normal there; the deepest depth below
        the rock, its step and part, which ``part_name`` names); ``gripper`` the
        gripper model (it names the use's direction)."""
        self.sum = np.array(record["force_sum"], dtype=float)
        self.max = np.array(record["force_max"], dtype=float)
        steps = np.asarray(record["force_step"])
        self.max_time = np.where(
            steps >= 0, self.force_time(steps - steps % PLAN_BLOCK, steps % PLAN_BLOCK), 0.0
        )
        self.max_use = np.array(record["use_max"], dtype=float)
        self.max_use_time = np.where(record["use_step"] >= 0, record["use_step"] * self.dt, 0.0)
        self.use_direction = [
            gripper.use_direction(force, normal) if use > 0.0 else "none"
            for use, force, normal in zip(
                self.max_use, record["use_force"], record["use_normal"], strict=True
            )
        ]
        if record["depth_step"] >= 0:
            self.max_depth = float(record["depth"])
            self.max_depth_time = int(record["depth_step"]) * self.dt
            self.max_depth_part = part_name(int(record["depth_part"]))


class _Log:
    """The logged samples, preallocated."""

    #: the logged arrays, in the order add_rows takes them (the result's arrays but the
    #: plan's targets, which the result evaluates at the logged times)
    FIELDS = tuple(f for f in ARRAY_FIELDS if f not in PLANNED_FIELDS + MARGIN_FIELDS)

    def __init__(self, n: int, nq: int, nv: int, n_act: int) -> None:
        # the rows written (an array: a stepper that keeps the record writes it)
        self.count = np.zeros(1, dtype=np.int64)
        self.com = np.zeros((n, 3))  # the centre of mass (the margins need it)
        self.data = {
            "time": np.zeros(n),
            "q": np.zeros((n, nq)),
            "v": np.zeros((n, nv)),
            "q_desired": np.zeros((n, n_act)),
            "v_desired": np.zeros((n, n_act)),
            "gripper_position": np.zeros((n, N_LEGS, 3)),
            "gripper_force": np.zeros((n, N_LEGS, 3)),
            "gripper_state": np.zeros((n, N_LEGS), dtype=np.int8),
            "torque": np.zeros((n, n_act)),
            "grip_use": np.zeros((n, N_LEGS)),
            "body_force": np.zeros((n, 3)),
        }

    @property
    def n(self) -> int:
        return int(self.count[0])

    @n.setter
    def n(self, rows: int) -> None:
        self.count[0] = rows

    def add_rows(self, com, *columns) -> None:
        cap = self.data["time"].shape[0]
        rows = min(len(columns[0]), cap - self.n)
        if rows <= 0:
            return
        i0, i1 = self.n, self.n + rows
        self.com[i0:i1] = com[:rows]
        for name, values in zip(self.FIELDS, columns, strict=True):
            if name == "gripper_state":
                self.data[name][i0:i1] = values
            else:
                self.data[name][i0:i1] = values[:rows]
        self.n = i1

    def add(self, com, t, q, v, phi, rate, positions, forces, state, torques, use, body) -> None:
        self.add_rows(
            com[None],
            [t],
            q[None],
            v[None],
            phi[None],
            rate[None],
            positions[None],
            forces[None],
            state,
            torques[None],
            use[None],
            body[None],
        )

    def arrays(self) -> dict[str, np.ndarray]:
        # views of the log buffers (no copy: a long run's logs are the largest arrays)
        return {key: value[: self.n] for key, value in self.data.items()}


def _velocity_name(robot: Robot, index: int) -> str:
    if index < 6:
        return f"the base ({'linear' if index < 3 else 'angular'} {'xyz'[index % 3]})"
    for leg in robot.legs:
        for name, vi in zip(leg.joint_names, leg.v_index, strict=True):
            if vi == index:
                return f"joint {name} (leg {leg.number})"
    return f"velocity index {index}"
