"""The simulation loop with the compiled Euler step (``simulate(..., backend="native")``).

The same loop as :meth:`gripwalk.simulation._Loop.run` (Euler branch), cut into
segments: a segment runs in the kernel from one step to the next touch-down or
lift-off, the end of the plan block, or the next callback step, and the kernel
stops early after a step whose force breaks a grip or whose velocity diverges.
Python then does that step's bookkeeping in the Python loop's order (detachment,
divergence, goal, callback, flotation stop), logs the segment's samples and its
statistics from the kernel's per-step arrays, and goes on.
"""

from __future__ import annotations

import bisect

import numpy as np

from gripwalk.native import NativeModel
from gripwalk.results import Event, SimulationResult
from gripwalk.robot import N_LEGS


def run(loop, kernel: NativeModel) -> SimulationResult:
    """Run ``loop`` (a ``gripwalk.simulation._Loop`` with the Euler integrator) on ``kernel``."""
    from gripwalk.simulation import DIVERGENCE_SPEED, PLAN_BLOCK

    sc, dyn, dt, model = loop.sc, loop.dyn, loop.dt, loop.dyn.model
    q = np.array(loop.plan.stance.q, dtype=np.float64)
    v = np.array(loop.v0, dtype=np.float64)
    run_state = loop.start(q, v)
    state, held, anchor, normal = (
        run_state.state,
        run_state.held,
        run_state.anchor,
        run_state.normal,
    )
    held_flat = np.ones(N_LEGS)  # the kernel's copy of held
    block_forces, block_positions, block_swing = (
        run_state.block_forces,
        run_state.block_positions,
        run_state.block_swing,
    )
    swing_tag = run_state.swing_tag
    contact = loop.contact
    K, D = contact.stiffness, contact.damping
    pulling = contact.detachment == "pulling"
    holding = contact.holding_force
    holding_sq = holding * holding
    pd = loop.pd
    divergence_sq = DIVERGENCE_SPEED**2
    limit = 0.0 if pd.torque_limit is None else float(pd.torque_limit)
    gains = (float(K), float(D), float(pd.kp), float(pd.kd), limit, dt, holding_sq, divergence_sq)
    ground = contact.ground_contact
    if ground:
        kernel.set_ground(loop.terrain)
    jq = np.ascontiguousarray(loop.jq, dtype=np.intc)
    jv = np.ascontiguousarray(loop.jv, dtype=np.intc)
    n_act = jv.size

    log_every, start_x, goal_x = run_state.log_every, run_state.start_x, run_state.goal_x
    stats = run_state.stats
    block_q = np.zeros((PLAN_BLOCK, model.nq))  # the state before each step
    block_v = np.zeros((PLAN_BLOCK, model.nv))
    block_torques = np.zeros((PLAN_BLOCK, n_act))
    out = (block_q, block_v, block_positions, block_forces, block_torques)
    floating = goal_event = False
    any_held = True
    block_start, phi_des, rate_des = 0, None, None
    changes_at = sorted(loop.schedule)
    callback, every = loop.callback, loop.callback_every
    phi = rate = None
    torques = np.zeros(n_act)

    def close_block(rows: int) -> None:
        loop.close_block(run_state, rows, block_start)

    def log_rows(first: int, last: int) -> None:
        """Log the steps first..last (inclusive) that fall on the log interval."""
        j0 = -(-first // log_every) * log_every
        if j0 > last:
            return
        i0 = loop.k_log
        cap = loop.log["time"].shape[0]
        ks = np.arange(j0, last + 1, log_every)[: max(0, cap - i0)]
        if ks.size == 0:
            return
        rows = ks - block_start
        i1 = i0 + ks.size
        log = loop.log
        log["time"][i0:i1] = ks * dt
        log["q"][i0:i1] = block_q[rows]
        log["v"][i0:i1] = block_v[rows]
        log["q_desired"][i0:i1] = phi_des[rows]
        log["v_desired"][i0:i1] = rate_des[rows]
        log["gripper_position"][i0:i1] = block_positions[rows]
        log["gripper_force"][i0:i1] = block_forces[rows]
        log["gripper_state"][i0:i1] = state
        log["torque"][i0:i1] = block_torques[rows]
        loop.k_log = i1

    steps = loop.n_steps
    k = 0
    while k < loop.n_steps:
        row = k - block_start
        if phi_des is None or row >= PLAN_BLOCK:
            if phi_des is not None:
                close_block(row)
            block_start, row = k, 0
            phi_des, rate_des = loop.targets(k)
        changes = loop.schedule.get(k)
        if changes:
            t = k * dt
            any_held = loop.apply_changes(t, changes, run_state, dyn.positions)
            held_flat[:] = held[:, 0]
            floating = floating or loop._check_floating(t, any_held)
        # this segment: up to the next schedule step, the block's end, the next callback
        end = min(block_start + phi_des.shape[0], loop.n_steps)
        i = bisect.bisect_right(changes_at, k)
        if i < len(changes_at):
            end = min(end, changes_at[i])
        if callback is not None:
            end = min(end, -(-k // every) * every + 1)
        if floating and sc.stop_on_floating:
            end = k + 1  # floating from a schedule change: this step, then stop
        done, _why = kernel.run(
            end - k,
            q,
            v,
            phi_des[row:],
            rate_des[row:],
            jq,
            jv,
            anchor,
            held_flat,
            gains,
            tuple(a[row:] for a in out),
            ground,
        )
        r1 = row + done
        last, lr = k + done - 1, r1 - 1
        block_swing[row:r1] = swing_tag
        log_rows(k, last)
        forces = block_forces[lr]
        phi, rate, torques = phi_des[lr], rate_des[lr], block_torques[lr]
        # the goal, for the segment's steps but its last (no detachment or divergence there)
        if not goal_event and not floating and done > 1:
            x_after = block_q[row + 1 : r1, 0]
            hits = np.flatnonzero(x_after >= goal_x)
            if hits.size:
                goal_event = True
                loop.events.append(
                    Event(
                        (k + int(hits[0]) + 1) * dt,
                        "goal",
                        None,
                        None,
                        f"base {x_after[hits[0]] - start_x:.4f} m ahead",
                    )
                )
        # the segment's last step, in the Python loop's order
        if any_held and (forces * forces).sum(axis=1).max() > holding_sq:
            any_held, floating = loop._detach(
                last * dt, forces, normal, state, held, pulling, holding, floating
            )
            held_flat[:] = held[:, 0]
        dyn.update(q, v)
        if not v.dot(v) < divergence_sq:  # also catches NaN
            close_block(r1)
            loop._diverged((last + 1) * dt, q, v, stats, last + 1, start_x, floating)
        if not goal_event and not floating and q[0] >= goal_x:
            goal_event = True
            loop.events.append(
                Event((last + 1) * dt, "goal", None, None, f"base {q[0] - start_x:.4f} m ahead")
            )
        if callback is not None and last % every == 0:
            callback(last * dt, q.copy(), forces.copy())
        k = last + 1
        if floating and sc.stop_on_floating:
            steps = k
            break
    close_block(steps - block_start)
    # final sample: the state after the last step
    dyn.update(q, v)
    forces = loop.contact_forces(dyn.positions, dyn.velocities, anchor, held)
    loop._log(steps * dt, q, v, phi, rate, dyn.positions, forces, state, torques.copy())
    loop.events.sort(key=lambda event: event.time)
    return loop._result(steps, stats, start_x, q, floating)
