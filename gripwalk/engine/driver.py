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

Here: the loop (:func:`run`), its plan blocks and the result (with its stability
margins, and the errors of a run that diverged or whose part failed). The run's
state, its log and statistics and the driver's constants are
:mod:`gripwalk.engine.driver_state`'s (its :class:`~gripwalk.engine.driver_state.Run`
and constants are imported here too); the bookkeeping of each segment (the schedule,
the detachments, the goal, the log rows, the statistics, the events) is
:mod:`gripwalk.engine.driver_bookkeeping`'s.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from gripwalk.analysis.results import (
    MIN_HOLDING,
    Event,
    SimulationResult,
    grippers_holding,
    reaches_goal,
)
from gripwalk.analysis.stability import margin_series
from gripwalk.engine.assembly import World
from gripwalk.engine.assembly_checks import with_reach_advice
from gripwalk.engine.driver_bookkeeping import (
    EARLY_SHARE,  # noqa: F401 (the driver's names before the split: here too)
    apply_changes,
    body_events,
    close_block,
    collisions,
    detach,
    gaps,
    goal,
    grip_use,
    log_rows,
    on_terrain,
)
from gripwalk.engine.driver_state import (
    ATTACHED,
    COLLISION_DEPTH,  # noqa: F401 (here too)
    DIVERGENCE_SPEED,  # noqa: F401 (here too)
    PLAN_BLOCK,
    PLANNED_FIELDS,  # noqa: F401 (here too)
    Run,
)
from gripwalk.engine.steppers import PART_FAILED, gripper_forces
from gripwalk.errors import (
    PartError,
    SimulationDivergedError,
    UnreachableTargetError,
)
from gripwalk.model.robot import Robot
from gripwalk.scenario import absolute_paths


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
                close_block(r, row)
            r.block_start, row = k, 0
            r.phi_des, r.rate_des = _targets(r, k, stepper)
        changes = r.schedule.get(k)
        if changes:  # the kinematics are at (q, v): Run() and each segment's end put them there
            apply_changes(r, k * dt, changes)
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
            close_block(r, row)
            _part_failed(r, stepper, k)
        done, left = on_terrain(r, row, done)
        r1 = row + done
        if r.own_rows:
            gaps(r, row, r1)
        last, lr = k + done - 1, r1 - 1
        block_q, _, _, block_forces, block_torques = r.block
        if not r.keeps_record:
            grip_use(r, row, r1, k)
            log_rows(r, k, last)
        if r.touch is not None:
            body_events(r, row, r1, k)
        forces, torques = block_forces[lr], block_torques[lr]
        # the goal, for the segment's steps but its last (no detachment or divergence there)
        if not r.goal_event and not r.floating and done > 1:
            x_after = block_q[row + 1 : r1, 0]
            hits = np.flatnonzero(x_after >= r.goal_x)
            if hits.size:
                goal(r, k + int(hits[0]) + 1, float(x_after[hits[0]]))
        # the segment's last step: detachment, divergence, goal, callback, stop
        if r.any_held:
            detach(r, last * dt, forces)
        r.dynamics.update(r.q, r.v)
        diverged = not r.v.dot(r.v) < r.divergence_sq  # also catches NaN
        if not diverged and not r.goal_event and not r.floating and r.q[0] >= r.goal_x:
            goal(r, last + 1, float(r.q[0]))
        # (after the segment's other events: a collision comes after those at its time)
        collisions(r, row, r1)
        if diverged:
            close_block(r, r1)
            _diverged(r, stepper, last + 1)
        if why == PART_FAILED and not left:
            close_block(r, r1)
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
    close_block(r, steps - r.block_start)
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


# --- the plan blocks ---------------------------------------------------------------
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


# --- the result ------------------------------------------------------------------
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
        "joint_q_index": [int(i) for i in r.jq],  # q's columns, leg by leg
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
        arrays["gripper_state"] == ATTACHED,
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


def _velocity_name(robot: Robot, index: int) -> str:
    if index < 6:
        return f"the base ({'linear' if index < 3 else 'angular'} {'xyz'[index % 3]})"
    for leg in robot.legs:
        for name, vi in zip(leg.joint_names, leg.v_index, strict=True):
            if vi == index:
                return f"joint {name} (leg {leg.number})"
    return f"velocity index {index}"
