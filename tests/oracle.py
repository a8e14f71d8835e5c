"""An independent oracle for the simulation loop's bookkeeping.

:func:`check_run` takes a run logged at every step (``log_interval=0``) and
recomputes, from the logged states alone, what the loop must have done at each
step, then asserts that the result reports exactly that. Nothing here calls the
loop's code (``gripwalk.engine.simulation``'s helpers, ``gripwalk.world.contact``'s force laws,
``gripwalk.engine.control``, ``gripwalk.model.dynamics``): the equations are written out below,
the kinematics come from another Pinocchio algorithm (``forwardKinematics`` and
``getFrameVelocity`` rather than the loop's frame Jacobians), the forward dynamics
from CRBA and RNEA rather than ABA. What it takes from gripwalk is the input of
the loop, not its work: the scenario, the robot model, the terrain's height and
normal queries and the walk plan (swing times, footholds, joint targets).

What one step of the loop must do, in order (the paper's Fig. 6):

1. the touch-downs and lift-offs planned at this step (the step nearest to each
   planned time): a lift-off turns an attached gripper into a swinging one; a
   touch-down of a swinging gripper (or of a detached one, with ``regrasp``)
   grasps when the gripper is within ``grasp_tolerance`` of its planned foothold,
   with its anchor at the gripper or at the foothold (``anchor``), and misses
   otherwise (the gripper is then detached); when no gripper holds any more, the
   robot floats (once, for the whole run);
2. the forces: Eq. (2) on held grippers, ``F = -K_s (x - x_c) - D_s xdot``; on the
   others (with ``ground_contact``) the ground's one-sided push along the terrain's
   upward normal ``n``, ``max(0, K_s d - D_s xdot . n) n`` with ``d = (h - z) n_z``
   where ``d > 0`` (with ``ground_under_grip``, on the held ones too, added to Eq. (2)),
   and on every gripper it pushes the rock's stick-slip Coulomb friction
   (``ground_friction``; :func:`foot_friction`);
3. the torques of Eq. (5), ``tau = k_p (phi_des - phi) + k_d (phidot_des - phidot)``,
   clipped to the torque limit;
4. the forward dynamics of Eq. (1) and the semi-implicit Euler step (checked for
   the Euler integrator);
5. the detachment: a held gripper whose ``|F|`` is strictly above the holding force
   (and, with ``detachment="pulling"``, whose force pulls it off the surface,
   ``F . n_c < 0`` with ``n_c`` the normal at its anchor) lets go after this step;
6. the goal, once, on the first state after a step with the base ``goal -
   goal_tolerance`` ahead of its start while the robot does not float; the run
   stops after the step at which it floats when ``stop_on_floating``.

The statistics count every step (not the final sample): the mean and max of
``|F|`` and the time of the first step at the max. A swinging gripper more than
:data:`~gripwalk.engine.simulation.COLLISION_DEPTH` below the ground is one collision
event per swing, at its first such step. The final logged sample is the state
after the last step, with the forces of that state and the grippers' states
after the last step's detachment.

Where a decision is within rounding of its threshold (a force within
:data:`DECISION_TOL` of the holding force, a miss distance within
:data:`DISTANCE_TOL` of the tolerance) the oracle cannot say which way exact
arithmetic goes; it then follows the loop and counts the case in
``Replay.ambiguous``, which the tests keep at zero except where they put a force
on the threshold on purpose.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import pytest

from gripwalk.engine.assembly import gains_of, plan_walk
from gripwalk.engine.driver_state import COLLISION_DEPTH
from gripwalk.model.robot import Robot
from gripwalk.scenario import Scenario
from gripwalk.world.terrain import Terrain

SWING, ATTACHED, DETACHED = 0, 1, 2

#: Forces [N] and torques [N m] recomputed from the log agree with the logged ones
#: to this (rounding: another kinematics algorithm, K_s = 1000 N/m).
FORCE_ATOL = 1e-9
#: Configuration [rad or m] and velocity [rad/s or m/s] after an Euler step.
Q_ATOL = 1e-11
V_ATOL = 1e-8
#: Mean and max forces, relative.
STAT_RTOL = 1e-9
#: A force this close to the holding force [N], or a distance this close to the
#: grasp tolerance [m], is a decision the oracle leaves to the loop.
DECISION_TOL = 1e-9
DISTANCE_TOL = 1e-12


@dataclass
class Replay:
    """What the oracle recomputed (rows 0..steps-1 are the steps, row ``steps`` is the
    final sample), and how many of its decisions were within rounding of a threshold."""

    steps: int
    #: each held gripper's use of its grip (1: it breaks), 0 for the others
    uses: np.ndarray
    forces: np.ndarray
    torques: np.ndarray
    states: np.ndarray
    positions: np.ndarray
    events: list[tuple[int, str, int | None]] = field(default_factory=list)
    event_forces: dict[tuple[int, str, int | None], float] = field(default_factory=dict)
    mean_force: np.ndarray | None = None
    max_force: np.ndarray | None = None
    max_step: np.ndarray | None = None
    #: (leg, swing number) -> steps below the ground during that swing
    steps_below: dict[tuple[int, int], int] = field(default_factory=dict)
    ambiguous: int = 0
    #: touch-downs that grasped: (step, leg, distance from the foothold [m])
    grasps: list[tuple[int, int, float]] = field(default_factory=list)
    #: steps at which a held gripper was over the holding force but pushed into the
    #: surface, and so held on under ``detachment="pulling"``
    held_pushing: int = 0
    #: detachments whose force pulled the gripper off the surface (F . n_c < 0)
    pulled_off: int = 0
    #: steps at which a held gripper's |F| was above the holding force (or the
    #: envelope's smallest limit) and its grip held all the same
    held_over_limit: int = 0
    #: held grippers' steps with the rock pushing them too (``ground_under_grip``)
    pressed: int = 0
    #: free grippers' steps with the rock's friction on them (``ground_friction``)
    rubbed: int = 0
    #: torques (step, joint) that Eq. (5) asked above the torque limit
    clipped: int = 0
    #: the planned joint targets at every step (steps, 12)
    phi_des: np.ndarray | None = None
    rate_des: np.ndarray | None = None

    def kinds(self) -> list[str]:
        return [kind for _, kind, _ in self.events]


def grip_use(scenario: Scenario, force: np.ndarray, normal: np.ndarray) -> float:
    """How much of its grip a force uses under the scenario's rule (1: it breaks): the
    paper's ``|F| / H``; "pulling": that while the force pulls off the surface, else 0;
    "envelope": ``sqrt((S / F_t)^2 + (P / F_n)^2 + (C / F_c)^2)`` of the shear, pull-off
    and push parts in the frame of the anchor's normal, the shear less what the rock's
    friction mu of the push holds."""
    H = scenario.holding_force
    norm = float(np.sqrt(force @ force))
    along = float(force @ normal)
    if scenario.detachment == "norm":
        return norm / H
    if scenario.detachment == "pulling":
        return norm / H if along < 0.0 else 0.0
    pull_off = H if scenario.pull_off is None else scenario.pull_off
    shear_limit = H if scenario.shear is None else scenario.shear
    push = max(along, 0.0)
    tangential = float(np.linalg.norm(force - along * normal))
    pressed = scenario.ground_contact and scenario.ground_under_grip  # the rock pushes it
    shear = max(tangential - (scenario.ground_friction if pressed else 0.0) * push, 0.0)
    total = (shear / shear_limit) ** 2 + (max(-along, 0.0) / pull_off) ** 2
    if scenario.compression is not None:
        total += (max(along, 0.0) / scenario.compression) ** 2
    return float(np.sqrt(total))


class _Dynamics:
    """The robot's model as the scenario runs it (its gravity; its joint damping and
    armature on the leg joints where it sets them), for kinematics and Eq. (1)."""

    def __init__(self, scenario: Scenario, robot: Robot) -> None:
        model = pin.Model(robot.model)
        gravity = np.asarray(scenario.gravity, dtype=float)
        model.gravity = pin.Motion(np.concatenate((gravity, np.zeros(3))))
        self.damping = np.array(model.damping, dtype=float)
        self.armature = np.array(model.armature, dtype=float)
        legs = np.asarray(robot.joint_v_index)
        if scenario.joint_damping is not None:
            self.damping[legs] = scenario.joint_damping
        if scenario.armature is not None:
            self.armature[legs] = scenario.armature
        self.damping[:6] = 0.0
        model.armature = np.zeros(model.nv)  # added to CRBA's mass matrix by hand
        self.model, self.data = model, model.createData()
        self.frames = list(robot.gripper_frame_ids)
        self.jv = np.asarray(robot.joint_v_index)

    def grippers(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gripper positions and linear velocities (4, 3), world frame, by forward
        kinematics (not the loop's Jacobians)."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        pos = np.array([data.oMf[f].translation for f in self.frames])
        vel = np.array(
            [
                pin.getFrameVelocity(model, data, f, pin.LOCAL_WORLD_ALIGNED).linear
                for f in self.frames
            ]
        )
        return pos, vel

    def equation_1(self, q, v, torques, forces) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (1) as a linear system ``M a = b`` for the acceleration: CRBA's mass
        matrix plus the armature, ``b = tau - damping v + J^T F - c(q, v) - g(q)`` with
        RNEA's bias and the grippers' linear frame Jacobians (LOCAL_WORLD_ALIGNED)."""
        model, data = self.model, self.data
        M = pin.crba(model, data, q).copy()  # the upper triangle
        M[np.diag_indices_from(M)] += self.armature
        b = -self.damping * v - pin.rnea(model, data, q, v, np.zeros(model.nv))
        b[self.jv] += torques
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for f, force in zip(self.frames, forces, strict=True):
            b += pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:3].T @ force
        return M, b

    def check_euler(self, case: str, result, forces, torques, dt: float) -> None:
        """Each logged state after a step is the semi-implicit Euler step of Eq. (1)
        from the logged state before it: ``v' = v + a dt``, ``q' = q (+) v' dt``."""
        steps = torques.shape[0]
        nv = self.model.nv
        upper = np.triu(np.ones((nv, nv), dtype=bool), 1)
        for start in range(0, steps, 4096):
            rows = range(start, min(steps, start + 4096))
            systems = [
                self.equation_1(result.q[k], result.v[k], torques[k], forces[k]) for k in rows
            ]
            M = np.array([m for m, _ in systems])
            M.transpose(0, 2, 1)[:, upper] = M[:, upper]  # the lower triangle from the upper
            b = np.array([b for _, b in systems])
            a = np.linalg.solve(M, b[..., None])[..., 0]
            v_next = result.v[rows.start : rows.stop] + a * dt
            q_next = np.array(
                [pin.integrate(self.model, result.q[k], v_next[i] * dt) for i, k in enumerate(rows)]
            )
            scale = np.maximum(1.0, np.abs(v_next).max(axis=1, keepdims=True))
            for name, got, want, tol in (
                ("v", result.v[rows.start + 1 : rows.stop + 1], v_next, V_ATOL),
                ("q", result.q[rows.start + 1 : rows.stop + 1], q_next, Q_ATOL),
            ):
                bad = np.abs(got - want) > tol * scale
                if bad.any():
                    k = rows.start + int(np.flatnonzero(bad.any(axis=1))[0])
                    raise AssertionError(
                        f"{case}: {name} after step {k} is not the Euler step of Eq. (1): "
                        f"logged {got[k - rows.start]}, recomputed {want[k - rows.start]}"
                    )


def ground_push(terrain: Terrain, pos: np.ndarray, vel: np.ndarray, K: float, D: float):
    """The ground's push (n, 3) on free grippers at ``pos``, ``vel`` (n, 3): along the
    upward normal, ``max(0, K d - D xdot . n)`` with ``d = (h - z) n_z`` where
    ``d > 0``; none outside the terrain."""
    out = np.zeros_like(pos)
    x0, x1, y0, y1 = terrain.extent
    inside = (pos[:, 0] >= x0) & (pos[:, 0] <= x1) & (pos[:, 1] >= y0) & (pos[:, 1] <= y1)
    p, u = pos[inside], vel[inside]
    if p.shape[0] == 0:
        return out
    normal = terrain.normal(p[:, 0], p[:, 1])
    depth = (terrain.height(p[:, 0], p[:, 1]) - p[:, 2]) * normal[:, 2]
    push = K * depth - D * np.sum(u * normal, axis=1)
    push = np.where(depth > 0.0, np.maximum(push, 0.0), 0.0)
    out[inside] = push[:, None] * normal
    return out


def foot_friction(terrain, K: float, D: float, mu: float):
    """The rock's Coulomb friction on a gripper it pushes, step by step (it has a
    state): ``rub(leg, p, v, push)`` -> the tangential force [N] on gripper ``leg`` at
    ``p`` moving at ``v`` under the ground's ``push``: from an anchor set where its push
    began, ``F_t = -K s - D v_t`` (``s`` the offset from the anchor and ``v_t`` the
    velocity, both without their normal parts), at most ``mu F_n``; where it is more
    the gripper slides and the anchor moves to where the spring alone carries
    ``mu F_n``. Call it once a step for each gripper the ground may push."""
    anchors: list = [None] * 4

    def rub(leg: int, p: np.ndarray, v: np.ndarray, push: np.ndarray) -> np.ndarray:
        n = terrain.normal(p[0:1], p[1:2])[0]
        pushed = float(push @ n)
        if not (np.any(push) and pushed > 0.0):
            anchors[leg] = None
            return np.zeros(3)
        a = p if anchors[leg] is None else anchors[leg]
        s = (p - a) - float((p - a) @ n) * n
        t = -K * s - D * (v - float(v @ n) * n)
        size = math.sqrt(float(t @ t))
        if size > mu * pushed:
            t = t * (mu * pushed / size)
            a = p + t / K
        anchors[leg] = a
        return t

    return rub


def replay(result, scenario: Scenario, robot: Robot, terrain: Terrain) -> Replay:
    """Recompute every step of ``result`` (logged at every step) from its states."""
    dt = scenario.dt
    assert scenario.log_interval == 0.0, "the oracle needs a run logged at every step"
    steps = int(result.stats["steps"])
    n = steps + 1
    assert result.time.shape == (n,), (result.time.shape, steps)
    np.testing.assert_array_equal(result.time, np.arange(n) * dt)
    plan = plan_walk(scenario, robot, terrain)
    dyn = _Dynamics(scenario, robot)
    jq, jv = np.asarray(robot.joint_q_index), np.asarray(robot.joint_v_index)
    K, D, H = scenario.stiffness, scenario.damping, scenario.holding_force
    K_g = K if scenario.ground_stiffness is None else scenario.ground_stiffness
    D_g = D if scenario.ground_damping is None else scenario.ground_damping
    pressed = scenario.ground_contact and scenario.ground_under_grip
    rub = foot_friction(terrain, K_g, D_g, scenario.ground_friction)
    # the oracle writes out the grippers' forces, not the bodies': no body may touch
    assert not np.any(result.body_force), "the oracle does not cover body contact"

    # the plan's touch-downs and lift-offs, at the step nearest to each planned time
    schedule: dict[int, list[tuple[int, str, np.ndarray | None]]] = {}
    for swing in plan.swings:
        foothold = plan.footholds_world[swing.cycle + 1, swing.leg - 1]
        for t, kind in ((swing.t_start, "liftoff"), (swing.t_end, "touchdown")):
            schedule.setdefault(int(np.rint(t / dt)), []).append((swing.leg - 1, kind, foothold))

    out = Replay(
        steps=steps,
        uses=np.zeros((n, 4)),
        forces=np.zeros((n, 4, 3)),
        torques=np.zeros((n, jv.size)),
        states=np.zeros((n, 4), dtype=int),
        positions=np.zeros((n, 4, 3)),
    )
    velocities = np.zeros((n, 4, 3))
    swing_numbers = np.full((n, 4), -1)
    logged_state = np.asarray(result.gripper_state, dtype=int)
    state = [ATTACHED] * 4
    anchor = np.zeros((4, 3))
    anchor_normal = np.zeros((4, 3))
    swing_number = [-1] * 4  # while swinging: which swing of this leg
    swings_started = [0] * 4
    floating = goal = False
    goal_x = float(result.q[0, 0]) + scenario.goal - scenario.goal_tolerance

    def event(k: int, kind: str, leg: int | None, force: float | None = None) -> None:
        key = (k, kind, None if leg is None else leg + 1)
        out.events.append(key)
        if force is not None:
            out.event_forces[key] = force

    def no_grip(k: int) -> None:
        nonlocal floating
        if not floating and ATTACHED not in state:
            floating = True
            event(k, "floating", None)

    for k in range(n):
        pos, vel = dyn.grippers(result.q[k], result.v[k])
        out.positions[k], velocities[k] = pos, vel
        final = k == steps
        if k == 0:
            anchor[:] = pos
            anchor_normal[:] = terrain.normal(pos[:, 0], pos[:, 1])
        # 1. the scheduled changes (none at the final sample: it follows the last step)
        for leg, kind, foothold in () if final else schedule.get(k, ()):
            if kind == "liftoff":
                if state[leg] == ATTACHED:
                    state[leg] = SWING
                    swing_number[leg] = swings_started[leg]
                    swings_started[leg] += 1
                    event(k, "liftoff", leg)
                continue
            if not (state[leg] == SWING or (state[leg] == DETACHED and scenario.regrasp)):
                continue
            swing_number[leg] = -1
            miss = float(np.sqrt(np.sum((pos[leg] - foothold) ** 2)))
            if abs(miss - scenario.grasp_tolerance) < DISTANCE_TOL:
                out.ambiguous += 1
                grasped = logged_state[k, leg] == ATTACHED
            else:
                grasped = miss <= scenario.grasp_tolerance
            if not grasped:
                state[leg] = DETACHED
                event(k, "miss", leg)
                continue
            state[leg] = ATTACHED
            anchor[leg] = foothold if scenario.anchor == "foothold" else pos[leg]
            anchor_normal[leg] = terrain.normal(anchor[leg, 0], anchor[leg, 1])
            out.grasps.append((k, leg, miss))
            event(k, "touchdown", leg)
        if not final:
            no_grip(k)
        out.states[k] = state
        swing_numbers[k] = [s if state[i] == SWING else -1 for i, s in enumerate(swing_number)]
        # 2. Eq. (2) on the held grippers; the ground's push on the others, and on the
        # held ones pressed into the rock (ground_under_grip); the rock's friction where
        # it pushes
        for leg in range(4):
            held = state[leg] == ATTACHED
            force = -K * (pos[leg] - anchor[leg]) - D * vel[leg] if held else np.zeros(3)
            if scenario.ground_contact and (pressed or not held):
                push = ground_push(terrain, pos[leg : leg + 1], vel[leg : leg + 1], K_g, D_g)[0]
                force = force + push
                out.pressed += held and bool(push.any())
                if scenario.ground_friction > 0.0:
                    rubbing = rub(leg, pos[leg], vel[leg], push)
                    force = force + rubbing
                    out.rubbed += (not held) and bool(rubbing.any() or push.any())
            out.forces[k, leg] = force
            if held:
                out.uses[k, leg] = grip_use(scenario, force, anchor_normal[leg])
        if final:
            break
        # 5. detachment, on this step's force
        for leg in range(4):
            if state[leg] != ATTACHED:
                continue
            force = out.forces[k, leg]
            norm = float(np.sqrt(force @ force))
            pulls = float(force @ anchor_normal[leg]) < 0.0
            use = out.uses[k, leg]
            if scenario.detachment == "pulling" and not pulls:
                out.held_pushing += norm > H
                continue
            if abs(use - 1.0) < DECISION_TOL / H:
                out.ambiguous += 1
                breaks = logged_state[k + 1, leg] != ATTACHED
            else:
                breaks = use > 1.0
            radius = H
            if scenario.detachment == "envelope":
                limits = [scenario.pull_off or H, scenario.shear or H, scenario.compression]
                radius = min(x for x in limits if x is not None)
            out.held_over_limit += (not breaks) and norm > radius
            if breaks:
                state[leg] = DETACHED
                out.pulled_off += pulls
                event(k, "detach", leg, norm)
        no_grip(k)
        # 6. the goal, on the state after the step; the stop on floating
        if not goal and not floating and result.q[k + 1, 0] >= goal_x:
            goal = True
            event(k + 1, "goal", None)
        x0, x1, y0, y1 = terrain.extent
        bx, by = result.q[k + 1, 0], result.q[k + 1, 1]
        if not (x0 <= bx <= x1 and y0 <= by <= y1):  # the base left the terrain: the end
            event(k + 1, "left_terrain", None)
            assert k + 1 == steps, f"the run must end after step {k}, which left the terrain"
        if floating and scenario.stop_on_floating:
            assert k + 1 == steps, f"the run must stop after step {k}, the first that floats"

    norms = np.sqrt(np.sum(out.forces[:steps] ** 2, axis=2))
    # the statistics count the steps, not the final sample
    out.mean_force = norms.sum(axis=0) / max(steps, 1)
    out.max_force = norms.max(axis=0) if steps else np.zeros(4)
    out.max_step = norms.argmax(axis=0) if steps else np.zeros(4, dtype=int)
    # 3. Eq. (5) on the planned joint targets (the final sample repeats the last step's)
    times = np.arange(steps) * dt
    phi_des, rate_des = plan.joint_targets(robot, times)
    out.phi_des, out.rate_des = phi_des, rate_des
    kp, kd = gains_of(scenario, robot)  # the scenario's, or the robot's (None)
    torques = kp * (phi_des - result.q[:steps, jq]) + kd * (rate_des - result.v[:steps, jv])
    if scenario.torque_limit is not None:
        out.clipped = int(np.sum(np.abs(torques) > scenario.torque_limit))
        torques = np.clip(torques, -scenario.torque_limit, scenario.torque_limit)
    out.torques[:steps] = torques
    out.torques[steps] = torques[-1] if steps else 0.0
    # collisions: a swinging gripper below the ground, one event per swing
    rows, legs = np.nonzero(swing_numbers[:steps] >= 0)
    p = out.positions[rows, legs]
    x0, x1, y0, y1 = terrain.extent
    inside = (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)
    below = np.zeros(rows.size, dtype=bool)
    below[inside] = p[inside, 2] < terrain.height(p[inside, 0], p[inside, 1]) - COLLISION_DEPTH
    for k, leg in zip(rows[below].tolist(), legs[below].tolist(), strict=True):
        key = (leg, int(swing_numbers[k, leg]))
        if key not in out.steps_below:
            out.steps_below[key] = 0
            event(k, "collision", leg)
        out.steps_below[key] += 1
    # 4. Eq. (1) and the semi-implicit Euler step, from each logged state to the next
    if scenario.integrator == "euler":
        dyn.check_euler("Eq. (1)", result, out.forces[:steps], out.torques[:steps], dt)
    out.events.sort(key=lambda e: (e[0], e[1], e[2] or 0))
    return out


def check_run(case: str, result, scenario: Scenario, robot: Robot, terrain: Terrain) -> Replay:
    """Assert that ``result`` reports what :func:`replay` recomputes; returns the replay
    (for the caller's assertions on what happened). ``case`` names a failure."""
    out = replay(result, scenario, robot, terrain)
    steps = out.steps
    # the log: states, positions, forces, torques, targets, row by row
    np.testing.assert_array_equal(
        np.asarray(result.gripper_state, dtype=int), out.states, err_msg=f"{case}: gripper_state"
    )
    np.testing.assert_allclose(
        result.gripper_position, out.positions, rtol=0, atol=1e-12, err_msg=f"{case}: positions"
    )
    np.testing.assert_allclose(
        result.gripper_force, out.forces, rtol=0, atol=FORCE_ATOL, err_msg=f"{case}: forces"
    )
    np.testing.assert_allclose(
        result.torque, out.torques, rtol=0, atol=FORCE_ATOL, err_msg=f"{case}: torques"
    )
    np.testing.assert_allclose(
        result.q_desired[:steps], out.phi_des, rtol=0, atol=1e-12, err_msg=f"{case}: q_desired"
    )
    np.testing.assert_allclose(
        result.v_desired[:steps], out.rate_des, rtol=0, atol=1e-10, err_msg=f"{case}: v_desired"
    )
    if steps:  # the final sample keeps the last step's targets
        np.testing.assert_array_equal(result.q_desired[steps], result.q_desired[steps - 1])
    np.testing.assert_allclose(
        result.grip_use, out.uses, rtol=1e-9, atol=1e-12, err_msg=f"{case}: grip_use"
    )
    # the statistics
    stats = result.stats
    uses = out.uses[:steps]
    np.testing.assert_allclose(
        stats["max_grip_use"],
        uses.max(axis=0),
        rtol=STAT_RTOL,
        atol=1e-15,
        err_msg=f"{case}: max_grip_use",
    )
    for leg in range(4):
        at = round(stats["max_grip_use_time"][leg] / scenario.dt)
        ties = np.flatnonzero(uses[:, leg] >= uses[:, leg].max() - 1e-12)
        assert uses[:, leg].max() == 0.0 or at in ties, (case, "max_grip_use_time", leg)
    np.testing.assert_allclose(
        stats["mean_force"],
        out.mean_force,
        rtol=STAT_RTOL,
        atol=1e-15,
        err_msg=f"{case}: mean_force",
    )
    np.testing.assert_allclose(
        stats["max_force"], out.max_force, rtol=STAT_RTOL, atol=1e-15, err_msg=f"{case}: max_force"
    )
    norms = np.sqrt(np.sum(out.forces[:steps] ** 2, axis=2))
    for leg in range(4):
        at = round(stats["max_force_time"][leg] / scenario.dt)
        assert stats["max_force_time"][leg] == pytest.approx(at * scenario.dt, rel=1e-12), case
        # the first step at the max: the only step within rounding of it, or one of
        # several steps that tie to rounding
        ties = np.flatnonzero(norms[:, leg] >= out.max_force[leg] - FORCE_ATOL)
        assert at in ties, (
            f"{case}: gripper {leg + 1}'s max force reported at step {at}, recomputed at "
            f"step {'/'.join(map(str, ties[:5]))}"
        )
    expected = math.ceil((plan_duration(scenario) + scenario.settle_time) / scenario.dt - 1e-9)
    floats = "floating" in out.kinds()
    if "left_terrain" in out.kinds():
        expected = next(k for k, kind, _ in out.events if kind == "left_terrain")
    elif scenario.stop_on_floating and floats:
        first = next(k for k, kind, _ in out.events if kind == "floating")
        expected = first + 1
    assert steps == expected, f"{case}: {steps} steps, expected {expected}"
    assert stats["steps"] == steps and stats["simulated_time"] == steps * scenario.dt, case
    distance = float(result.q[-1, 0] - result.q[0, 0])
    assert stats["distance"] == distance, case
    # the events, at their steps
    got = sorted(
        ((round(e.time / scenario.dt), e.kind, e.gripper) for e in result.events),
        key=lambda e: (e[0], e[1], e[2] or 0),
    )
    for e in result.events:
        assert e.time == round(e.time / scenario.dt) * scenario.dt, (case, e)
    assert [e.time for e in result.events] == sorted(e.time for e in result.events), case
    assert got == out.events, f"{case}: events differ:\n{_diff(got, out.events)}"
    for e in result.events:
        key = (round(e.time / scenario.dt), e.kind, e.gripper)
        if key in out.event_forces:
            assert e.force == pytest.approx(out.event_forces[key], rel=1e-9), (case, e)
        if e.kind == "collision":  # its detail: how deep the gripper was at that step
            p = out.positions[key[0], e.gripper - 1]
            depth = float(terrain.height(p[:1], p[1:2])[0] - p[2])
            said = re.fullmatch(r"gripper (\S+) m below the ground", e.detail or "")
            assert said and float(said[1]) == pytest.approx(depth, abs=5.1e-5), (case, e, depth)
    # the summary, from the events
    summary = result.summary()
    # floating: no gripper holds at some point, or fewer than two hold at the end
    holding = int(np.sum(out.states[-1] == ATTACHED)) if len(out.states) else 4
    floats = floats or holding < 2
    assert summary["floating"] is floats, case
    detached = {g for _, kind, g in out.events if kind == "detach"}
    assert summary["detached"] == [g in detached for g in (1, 2, 3, 4)], case
    # reached: within the goal's tolerance on both sides
    assert summary["goal_reached"] is (
        not floats and abs(distance - scenario.goal) <= scenario.goal_tolerance
    ), case
    return out


def plan_duration(scenario: Scenario) -> float:
    """The planned walking time [s]: the gait's cycles of one period each."""
    return scenario.cycles * scenario.period


def _diff(got, want) -> str:
    only_got = [e for e in got if e not in want]
    only_want = [e for e in want if e not in got]
    return (
        f"  reported, not recomputed: {only_got[:10]}\n  recomputed, not reported: {only_want[:10]}"
    )
