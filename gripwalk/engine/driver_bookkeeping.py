"""The driver's bookkeeping of a segment of steps, between the stepper's advances.

The functions the loop (:func:`gripwalk.engine.driver.run`) calls on a
:class:`~gripwalk.engine.driver_state.Run` around each segment: the schedule's
lift-offs and touch-downs (:func:`apply_changes`: the grasp or miss of each
touch-down, the anchor rule), the detachments (:func:`detach`) and the flotation
(with the error or warning when every grip breaks early, :data:`EARLY_SHARE`), the
goal (:func:`goal`), the end of the terrain (:func:`on_terrain`); the block's rows
the stepper did not write (:func:`gaps`), each step's grip use (:func:`grip_use`),
the log rows (:func:`log_rows`), the block's force statistics and depths below the
rock (:func:`close_block`); the events of the bodies' contact (:func:`body_events`)
and of the swinging grippers' collisions with the ground (:func:`collisions`).
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from gripwalk.analysis.results import Event
from gripwalk.engine.driver_state import ATTACHED, COLLISION_DEPTH, DETACHED, SWING, Run
from gripwalk.errors import ConfigurationError, GripwalkWarning
from gripwalk.model.robot import N_LEGS


def apply_changes(r: Run, t: float, changes) -> None:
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
        if kind == SWING and state[leg] == ATTACHED:
            state[leg] = SWING
            r.swing_tag[leg] = r.swings_started[leg]
            r.swings_started[leg] += 1
            r.events.append(Event(t, "liftoff", leg + 1))
        elif kind == ATTACHED and (state[leg] == SWING or (state[leg] == DETACHED and regrasp)):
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
                state[leg] = DETACHED
                detail = f"gripper {miss:.4f} m from its foothold {why}: nothing to grasp"
                r.events.append(Event(t, "miss", leg + 1, None, detail, distance=miss))
                continue
            state[leg] = ATTACHED
            r.anchor[leg] = r.gripper.anchor_point(positions[leg], foothold)
            r.normal[leg] = r.terrain.normal(r.anchor[leg, 0], r.anchor[leg, 1])
            r.events.append(Event(t, "touchdown", leg + 1))
    _held_changed(r, t)


def detach(r: Run, t: float, forces: np.ndarray) -> None:
    """Detach the held grippers whose force at time t breaks the grip (the gripper
    model's ``breaks``)."""
    broken = r.gripper.breaks(forces, r.normal, r.held)
    if not broken.any():
        return
    for leg in np.flatnonzero(broken):
        leg = int(leg)
        r.state[leg] = DETACHED
        norm = float(np.sqrt(forces[leg] @ forces[leg]))
        detail = r.gripper.describe_break(forces[leg], r.normal[leg])
        r.events.append(Event(t, "detach", leg + 1, norm, detail))
    _held_changed(r, t)


def _held_changed(r: Run, t: float) -> None:
    """Refresh ``held`` from the states; the robot floats (once, with an event) when
    no gripper holds it any more."""
    r.held[:] = [s == ATTACHED for s in r.state]
    r.any_held = ATTACHED in r.state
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
        flags = {"stance": "--base-height", "gains": "--kp, --kd", "period": "--slowdown"}
        raise ConfigurationError(
            f"{line}: the {' and the '.join(derived)} that gripwalk chose do not fit this "
            f"robot; set them ({', '.join(flags[d] for d in derived)}, or the leg file's "
            "[gains] and [stance])"
        )
    warnings.warn(f"{line}: the robot floats from the start", GripwalkWarning, stacklevel=4)


def goal(r: Run, step: int, x: float) -> None:
    """The goal event: the base reached the goal at step ``step``, at x = ``x`` [m]."""
    r.goal_event = True
    r.events.append(Event(step * r.dt, "goal", None, None, f"base {x - r.start_x:.4f} m ahead"))


def on_terrain(r: Run, row: int, done: int) -> tuple[int, bool]:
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


def grip_use(r: Run, row: int, r1: int, k: int) -> None:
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


def log_rows(r: Run, first: int, last: int) -> None:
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


def gaps(r: Run, row: int, r1: int) -> None:
    """Each step's gripper depths below the ground in rows row..r1 of the block (the
    terrain's :meth:`~gripwalk.world.terrain.Terrain.depth_below` of the logged positions),
    for a stepper that does not write them."""
    points = r.block[2][row:r1]
    r.block_gap[row:r1] = r.terrain.depth_below(points[..., 0], points[..., 1], points[..., 2])


def close_block(r: Run, rows: int) -> None:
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


def body_events(r: Run, row: int, r1: int, k: int) -> None:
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


def collisions(r: Run, row: int, r1: int) -> None:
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
