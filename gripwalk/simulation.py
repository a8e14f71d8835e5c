"""The explicit integration loop of the paper's Fig. 6.

Before the loop: the terrain, the gait, the footholds, the base and swing paths
and, block by block, the joint targets by inverse kinematics (none of it depends
on the simulated state). Each step of the loop then does only what must be done
per step:

    gripper kinematics -> touch-downs and lift-offs -> ground reaction forces (Eq. 2)
    -> PD torques (Eq. 5) -> forward dynamics (Eq. 1, ABA) -> integrate
    -> detachment check -> log -> flotation / time-out check
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from gripwalk.contact import ContactModel, GripperState, ground_force
from gripwalk.control import PDController
from gripwalk.dynamics import STEPPERS, FloatingDynamics, gravity_vector
from gripwalk.errors import ConfigurationError, SimulationDivergedError
from gripwalk.gait import CrawlGait
from gripwalk.plan import WalkPlan, make_plan
from gripwalk.results import Event, SimulationResult
from gripwalk.robot import N_LEGS, Robot, load_robot
from gripwalk.scenario import Scenario
from gripwalk.terrain import Terrain

#: Joint targets are planned this many steps at a time.
PLAN_BLOCK = 4096
#: A generalised velocity above this [m/s or rad/s] counts as a divergence.
DIVERGENCE_SPEED = 1e3
#: A swinging gripper this far below the ground [m] is a collision.
COLLISION_DEPTH = 1e-4

ATTACHED, SWING, DETACHED = GripperState.ATTACHED, GripperState.SWING, GripperState.DETACHED
# the same as plain ints, for the loops' state lists (comparing with IntEnum is slow)
_ATTACHED, _SWING, _DETACHED = int(ATTACHED), int(SWING), int(DETACHED)


def make_terrain(scenario: Scenario) -> Terrain:
    """The scenario's terrain: seeded fractal, or flat when the roughness is 0."""
    if scenario.terrain_roughness == 0.0:
        return Terrain.flat(size=scenario.terrain_size, resolution=8)
    return Terrain.fractal(
        seed=scenario.seed,
        roughness=scenario.terrain_roughness,
        hurst=scenario.terrain_hurst,
        size=scenario.terrain_size,
        resolution=scenario.terrain_resolution,
    )


def make_gait(scenario: Scenario) -> CrawlGait:
    """The scenario's crawl gait."""
    return CrawlGait(
        period=scenario.period,
        duty_ratio=scenario.duty_ratio,
        stride=scenario.stride,
        step_height=scenario.step_height,
        cycles=scenario.cycles,
        sequence=scenario.sequence,
    )


#: Margin [m] kept between the walk's footprint and the terrain's edges.
TERRAIN_MARGIN = 0.02


def check_walk_fits(scenario: Scenario, terrain: Terrain) -> None:
    """Raise a ConfigurationError unless the whole walk lies on the terrain.

    The footprint is bounded by ``gripper_distance`` around the base, from the
    start to ``cycles * stride`` ahead, plus :data:`TERRAIN_MARGIN`.
    """
    reach = scenario.gripper_distance + TERRAIN_MARGIN
    need = (-reach, scenario.cycles * scenario.stride + reach, -reach, reach)
    x_min, x_max, y_min, y_max = terrain.extent
    if need[0] < x_min or need[1] > x_max or need[2] < y_min or need[3] > y_max:
        raise ConfigurationError(
            f"terrain_size {tuple(scenario.terrain_size)} m is too small for the walk: it needs "
            f"x in [{need[0]:.3f}, {need[1]:.3f}] m and y in [{need[2]:.3f}, {need[3]:.3f}] m, "
            f"the terrain covers x in [{x_min:.3f}, {x_max:.3f}] m, y in [{y_min:.3f}, "
            f"{y_max:.3f}] m (the terrain is centred at x = 0.1 m); enlarge terrain_size or "
            "walk fewer cycles"
        )


def plan_walk(scenario: Scenario, robot: Robot, terrain: Terrain) -> WalkPlan:
    """The scenario's walk plan on ``terrain`` (checked to fit on it)."""
    check_walk_fits(scenario, terrain)
    return make_plan(
        robot,
        terrain,
        make_gait(scenario),
        shape=scenario.trajectory,
        base_height=scenario.base_height,
        gripper_distance=scenario.gripper_distance,
    )


def simulate(
    scenario: Scenario,
    robot: Robot | None = None,
    terrain: Terrain | None = None,
    callback: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
    callback_interval: float = 0.02,
    initial_velocity: np.ndarray | None = None,
    backend: str = "auto",
) -> SimulationResult:
    """Simulate one walk.

    Args:
        scenario: all parameters.
        robot: a loaded robot (loaded from ``scenario.urdf`` if None).
        terrain: the terrain (made from the scenario if None).
        callback: called as ``callback(t, q, gripper_force)`` every
            ``callback_interval`` seconds of simulated time (a live viewer);
            never inside the dynamics.
        callback_interval: [s].
        initial_velocity: generalised velocity (nv,) at t = 0 (at rest if None).
        backend: "python" (the loop below), "native" (the compiled Euler step of
            :mod:`gripwalk.native`, built by ``python -m gripwalk.native build``) or
            "auto": native when it is built, the integrator is "euler" and the
            robot's joints are supported; else python. Both give the same result to
            rounding (below 1e-12 N in the forces of the paper's runs), each bit for bit
            from run to run.

    Raises:
        ConfigurationError: the walk does not fit on the terrain, a bad
            initial velocity or backend, or backend "native" when it cannot run.
        SimulationDivergedError: the state became non-finite or exploded; its
            ``result`` holds what was simulated until then.
        UnreachableTargetError: the plan asks a leg for a point out of reach.
    """
    robot = (
        robot
        if robot is not None
        else load_robot(scenario.urdf, scenario.legs, robot=scenario.robot)
    )
    terrain = terrain if terrain is not None else make_terrain(scenario)
    v0 = np.zeros(robot.model.nv)
    if initial_velocity is not None:
        v0 = np.array(initial_velocity, dtype=float)
        if v0.shape != (robot.model.nv,) or not np.isfinite(v0).all():
            raise ConfigurationError(
                f"initial_velocity must be {robot.model.nv} finite numbers, got "
                f"{np.array2string(np.asarray(initial_velocity), precision=4)}"
            )
    _check_backend(backend)
    plan = plan_walk(scenario, robot, terrain)
    loop = _Loop(scenario, robot, terrain, plan, callback, callback_interval, v0)
    kernel = _native_kernel(backend, scenario, loop.dyn.model, robot.gripper_frame_ids)
    if kernel is not None:
        from gripwalk.native.loop import run as run_native

        return run_native(loop, kernel)
    return loop.run()


BACKENDS = ("auto", "python", "native")


def scenario_dynamics(scenario: Scenario, robot: Robot) -> FloatingDynamics:
    """The robot's dynamics as a scenario runs it: its gravity, and its joint damping
    and armature on the leg joints where the scenario sets them (else the robot's)."""
    return FloatingDynamics(
        robot.model,
        robot.gripper_frame_ids,
        scenario.gravity,
        scenario.joint_damping,
        scenario.armature,
        robot.joint_v_index,
    )


def _check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise ConfigurationError(
            f"backend must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}"
        )


def _native_kernel(backend: str, scenario: Scenario, model, frame_ids):
    """The native kernel for this run (a ``NativeModel`` of ``model``, the loop's own,
    with its joint damping and armature), or None for the Python loop. ``backend`` is
    one of :data:`BACKENDS` (:func:`simulate` checks it before planning)."""
    if backend == "python":
        return None
    from gripwalk import native

    if scenario.integrator != "euler":
        if backend == "auto":
            return None
        raise ConfigurationError(
            f"backend 'native' runs the 'euler' integrator only, got integrator "
            f"{scenario.integrator!r}; use backend 'python' or 'auto'"
        )
    if backend == "auto" and not native.available():
        return None
    try:
        return native.NativeModel(model, frame_ids, gravity_vector(scenario.gravity))
    except native.NativeError as exc:
        if backend == "auto":
            return None
        raise ConfigurationError(f"backend 'native' cannot run: {exc}") from exc


class _Loop:
    """State of one run of the loop (kept out of the public API)."""

    def __init__(self, scenario, robot, terrain, plan, callback, callback_interval, v0) -> None:
        self.v0 = v0
        self.sc = scenario
        self.robot = robot
        self.terrain = terrain
        self.plan = plan
        self.callback = callback
        self.callback_every = max(1, round(callback_interval / scenario.dt))
        self.dyn = scenario_dynamics(scenario, robot)
        self.pd = PDController(scenario.kp, scenario.kd, scenario.torque_limit)
        self.contact = ContactModel(
            scenario.stiffness,
            scenario.damping,
            scenario.holding_force,
            scenario.detachment,
            scenario.regrasp,
            scenario.anchor,
            scenario.ground_contact,
        )
        self.step = STEPPERS[scenario.integrator]
        self.dt = scenario.dt
        self.n_steps = int(math.ceil((plan.duration + scenario.settle_time) / self.dt - 1e-9))
        self.jq = robot.joint_q_index
        self.jv = robot.joint_v_index
        # touch-downs and lift-offs, keyed by step index
        # (leg, what happens, the planned foothold of a touch-down)
        self.schedule: dict[int, list[tuple[int, GripperState, np.ndarray]]] = {}
        for swing in plan.swings:
            for time, kind in ((swing.t_start, SWING), (swing.t_end, ATTACHED)):
                self.schedule.setdefault(round(time / self.dt), []).append(
                    (swing.leg - 1, kind, swing.path.end)
                )
        self.events: list[Event] = []

    # --- the loop -----------------------------------------------------------------
    def run(self) -> SimulationResult:
        sc, dyn, dt, model = self.sc, self.dyn, self.dt, self.dyn.model
        q = self.plan.stance.q.copy()
        v = self.v0.copy()
        run = self.start(q, v)
        pos, vel = dyn.positions, dyn.velocities  # buffers, refreshed by dyn.update
        state, held, anchor, normal, stats = run.state, run.held, run.anchor, run.normal, run.stats
        block_forces, block_positions, block_swing = (
            run.block_forces,
            run.block_positions,
            run.block_swing,
        )
        swing_tag = run.swing_tag
        K, D = self.contact.stiffness, self.contact.damping
        pulling = self.contact.detachment == "pulling"
        ground = self.contact.ground_contact
        holding = self.contact.holding_force
        holding_sq = holding * holding
        kp, kd, limit = self.pd.kp, self.pd.kd, self.pd.torque_limit
        jq, jv = _as_slice(self.jq), _as_slice(self.jv)
        tau = np.zeros(model.nv)
        euler = sc.integrator == "euler"
        stepper, update, acceleration = self.step, dyn.update, dyn.acceleration
        jacobian_t = dyn.jacobian.T
        damped, damping = dyn.damped, dyn.damping
        aba, integrate = pin.aba, pin.integrate
        forces = np.zeros((N_LEGS, 3))
        forces_flat = forces.reshape(-1)
        scratch = np.zeros((N_LEGS, 3))

        log_every, start_x, goal_x = run.log_every, run.start_x, run.goal_x
        floating = goal_event = False
        any_held = True
        divergence_sq = DIVERGENCE_SPEED**2
        block_start, phi_des, rate_des = 0, None, None
        first: list = [None, None, None]  # RK4: the first stage's positions, forces, torques
        phi = rate = None
        torques = np.zeros(len(self.jv))

        def accel(q_s: np.ndarray, v_s: np.ndarray) -> np.ndarray:
            update(q_s, v_s)
            f_s = (-K * (dyn.positions - anchor) - D * dyn.velocities) * held
            if ground:
                self.ground_forces(dyn.positions, dyn.velocities, held, f_s)
            t_s = kp * (phi - q_s[jq]) + kd * (rate - v_s[jv])
            if limit is not None:
                np.clip(t_s, -limit, limit, out=t_s)
            if first[0] is None:
                first[0], first[1], first[2] = dyn.positions.copy(), f_s, t_s
            tau[jv] = t_s
            return acceleration(q_s, v_s, tau, f_s)

        def close_block(rows: int) -> None:
            self.close_block(run, rows, block_start)

        steps = self.n_steps
        for k in range(self.n_steps):
            row = k - block_start
            if phi_des is None or row >= PLAN_BLOCK:
                if phi_des is not None:
                    close_block(row)
                block_start, row = k, 0
                phi_des, rate_des = self.targets(k)
            changes = self.schedule.get(k)
            if changes:
                t = k * dt
                if not euler:
                    update(q, v)
                any_held = self.apply_changes(t, changes, run, dyn.positions)
                floating = floating or self._check_floating(t, any_held)
            phi, rate = phi_des[row], rate_des[row]
            if euler:
                # Eq. (2) in place, Eq. (5), Eq. (1) by ABA, then semi-implicit Euler
                np.subtract(pos, anchor, out=forces)
                forces *= -K
                np.multiply(vel, D, out=scratch)
                forces -= scratch
                forces *= held
                if ground:
                    self.ground_forces(pos, vel, held, forces)
                torques = kp * (phi - q[jq]) + kd * (rate - v[jv])
                if limit is not None:
                    np.clip(torques, -limit, limit, out=torques)
                tau[jv] = torques
                generalised = tau + jacobian_t @ forces_flat
                if damped:  # the joints' viscous damping (passive, after the torque limit)
                    generalised -= damping * v
                a = aba(model, dyn.data, q, v, generalised)
                v_next = v + a * dt
                q_next = integrate(model, q, v_next * dt)
                block_positions[row] = pos
            else:
                first[0] = None
                q_next, v_next = stepper(model, q, v, accel, dt)
                block_positions[row], forces[:], torques = first
            block_forces[row] = forces
            block_swing[row] = swing_tag
            if k % log_every == 0:
                self._log(k * dt, q, v, phi, rate, block_positions[row], forces, state, torques)
            # detachment check (paper Fig. 6): this step's force against the limit
            if any_held and (forces * forces).sum(axis=1).max() > holding_sq:
                any_held, floating = self._detach(
                    k * dt, forces, normal, state, held, pulling, holding, floating
                )
            q, v = q_next, v_next
            if euler:
                update(q, v)
            if not v.dot(v) < divergence_sq:  # also catches NaN
                close_block(row + 1)
                self._diverged((k + 1) * dt, q, v, stats, k + 1, start_x, floating)
            if not goal_event and not floating and q[0] >= goal_x:
                goal_event = True
                self.events.append(
                    Event((k + 1) * dt, "goal", None, None, f"base {q[0] - start_x:.4f} m ahead")
                )
            if self.callback is not None and k % self.callback_every == 0:
                self.callback(k * dt, q, forces)
            if floating and sc.stop_on_floating:
                steps = k + 1
                break
        close_block(steps - block_start)
        # final sample: the state after the last step
        update(q, v)
        forces = self.contact_forces(dyn.positions, dyn.velocities, anchor, held)
        # with the last step's targets and torques (RK4's: its first stage's, as logged)
        self._log(steps * dt, q, v, phi, rate, dyn.positions, forces, state, torques)
        self.events.sort(key=lambda event: event.time)
        return self._result(steps, stats, start_x, q, floating)

    def ground_forces(self, positions, velocities, held, out) -> None:
        """Add the ground's push (:func:`gripwalk.contact.ground_force`) on the grippers
        that hold nothing (``held`` 0) and may be under the ground to ``out`` (4, 3)."""
        below = self.terrain.below_ceiling
        legs = [
            leg
            for leg, (h, (x, y, z)) in enumerate(zip(held[:, 0], positions.tolist(), strict=True))
            if h == 0.0 and below(x, y, z)
        ]
        if legs:
            height, normal = self.terrain.surface(positions[legs, 0], positions[legs, 1])
            c = self.contact
            out[legs] += ground_force(
                positions[legs], velocities[legs], height, normal, c.stiffness, c.damping
            )

    def contact_forces(self, positions, velocities, anchor, held) -> np.ndarray:
        """All gripper forces (4, 3) [N]: Eq. (2) on the held ones, the ground's push
        on the others (with ``ground_contact``)."""
        c = self.contact
        forces = (-c.stiffness * (positions - anchor) - c.damping * velocities) * held
        if c.ground_contact:
            self.ground_forces(positions, velocities, held, forces)
        return forces

    def start(self, q: np.ndarray, v: np.ndarray) -> _Run:
        """The per-run state both loops share, at the initial state (q, v): all four
        grippers attached where they stand; the logs allocated."""
        self.dyn.update(q, v)
        self.k_log = 0
        log_every = max(1, round(self.sc.log_interval / self.dt)) if self.sc.log_interval > 0 else 1
        self._alloc(self.n_steps // log_every + 2, self.dyn.model)
        return _Run(self, q, log_every)

    def targets(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Desired joint angles and rates (rows, 12) of the block of steps from step k
        on, by inverse kinematics (C-contiguous float64, as the native kernel takes)."""
        times = (k + np.arange(min(PLAN_BLOCK, self.n_steps - k))) * self.dt
        angles, rates = self.plan.joint_targets(self.robot, times)
        return (
            np.ascontiguousarray(angles, dtype=np.float64),
            np.ascontiguousarray(rates, dtype=np.float64),
        )

    def close_block(self, run: _Run, rows: int, block_start: int) -> None:
        """Fold a block of steps into the statistics and check it for collisions."""
        run.stats.add(run.block_forces[:rows], block_start * self.dt)
        self._collisions(
            run.block_positions[:rows], run.block_swing[:rows], block_start, run.reported
        )

    def apply_changes(self, t, changes, run: _Run, positions) -> bool:
        """Lift-offs and touch-downs scheduled at time t; returns whether any gripper
        holds afterwards.

        A touch-down grasps only when the gripper is within ``grasp_tolerance`` of its
        planned foothold (a gripper far from it, e.g. on a floating robot, closes on
        nothing: a "miss" event, and it counts as detached). The anchor is the
        gripper's position or the planned foothold, as ``anchor`` asks.
        """
        sc = self.sc
        state, swing_tag, swings_started = run.state, run.swing_tag, run.swings_started
        anchor, normal = run.anchor, run.normal
        for leg, kind, foothold in changes:
            if kind == SWING and state[leg] == _ATTACHED:
                state[leg] = _SWING
                swing_tag[leg] = swings_started[leg]
                swings_started[leg] += 1
                self.events.append(Event(t, "liftoff", leg + 1))
            elif kind == ATTACHED and (
                state[leg] == _SWING or (state[leg] == _DETACHED and sc.regrasp)
            ):
                swing_tag[leg] = -1
                miss = float(np.linalg.norm(positions[leg] - foothold))
                if miss > sc.grasp_tolerance:
                    state[leg] = _DETACHED
                    self.events.append(
                        Event(
                            t,
                            "miss",
                            leg + 1,
                            None,
                            f"gripper {miss:.4f} m from its foothold > grasp_tolerance "
                            f"{sc.grasp_tolerance:g} m: nothing to grasp",
                        )
                    )
                    continue
                state[leg] = _ATTACHED
                anchor[leg] = foothold if sc.anchor == "foothold" else positions[leg]
                normal[leg] = self.terrain.normal(anchor[leg, 0], anchor[leg, 1])
                self.events.append(Event(t, "touchdown", leg + 1))
        run.held[:, 0] = [s == _ATTACHED for s in state]
        return _ATTACHED in state

    def _detach(self, t, forces, normal, state, held, pulling, holding, floating):
        """Detach the attached grippers whose force breaks the grip; returns
        (any gripper still held, floating)."""
        norms = np.sqrt(np.einsum("ij,ij->i", forces, forces))
        broken = (held[:, 0] > 0) & (norms > holding)
        if pulling:
            broken &= np.einsum("ij,ij->i", forces, normal) < 0.0
        for leg in np.flatnonzero(broken):
            state[leg] = int(DETACHED)
            self.events.append(
                Event(
                    t,
                    "detach",
                    int(leg) + 1,
                    float(norms[leg]),
                    f"|F| = {norms[leg]:.3f} N > {holding:g} N",
                )
            )
        held[:, 0] = [s == int(ATTACHED) for s in state]
        any_held = bool(held.any())
        return any_held, floating or self._check_floating(t, any_held)

    def _check_floating(self, t: float, any_held: bool) -> bool:
        """True, with a "floating" event, when no gripper holds the robot any more
        (called where that may change: detachments and the scheduled changes)."""
        if any_held:
            return False
        self.events.append(Event(t, "floating", None, None, "no gripper holds the robot any more"))
        return True

    def _collisions(self, positions, swing_tags, block_start, reported) -> None:
        """Collision events for swinging grippers below the ground, once per swing.

        Checked once per block of steps, vectorised. The event only reports the
        touch: the ground contact (``Scenario.ground_contact``) is what pushes the
        gripper back out, at every step.
        """
        rows, legs = np.nonzero(swing_tags >= 0)
        if rows.size == 0:
            return
        points = positions[rows, legs]
        # the exact height only where the cheap upper bound does not clear the point
        near = points[:, 2] < self.terrain.ceiling(points[:, 0], points[:, 1]) - COLLISION_DEPTH
        near &= self.terrain.contains(points[:, 0], points[:, 1])
        ground = np.full(rows.size, -np.inf)
        ground[near] = self.terrain.height(points[near, 0], points[near, 1])
        below = points[:, 2] < ground - COLLISION_DEPTH
        for i in np.flatnonzero(below):
            key = (int(legs[i]), int(swing_tags[rows[i], legs[i]]))
            if key in reported:
                continue
            reported.add(key)
            depth = points[i, 2] - ground[i]
            self.events.append(
                Event(
                    (block_start + int(rows[i])) * self.dt,
                    "collision",
                    key[0] + 1,
                    None,
                    f"gripper {depth:.4f} m below the ground",
                )
            )

    # --- helpers ------------------------------------------------------------------
    def _alloc(self, n: int, model: pin.Model) -> None:
        self.log = {
            "time": np.zeros(n),
            "q": np.zeros((n, model.nq)),
            "v": np.zeros((n, model.nv)),
            "q_desired": np.zeros((n, 12)),
            "v_desired": np.zeros((n, 12)),
            "gripper_position": np.zeros((n, N_LEGS, 3)),
            "gripper_force": np.zeros((n, N_LEGS, 3)),
            "gripper_state": np.zeros((n, N_LEGS), dtype=np.int8),
            "torque": np.zeros((n, 12)),
        }

    def _log(self, t, q, v, phi, rate, pos, forces, state, tau) -> None:
        i = self.k_log
        if i >= self.log["time"].shape[0]:
            return
        log = self.log
        log["time"][i] = t
        log["q"][i] = q
        log["v"][i] = v
        log["q_desired"][i] = phi
        log["v_desired"][i] = rate
        log["gripper_position"][i] = pos
        log["gripper_force"][i] = forces
        log["gripper_state"][i] = state
        log["torque"][i] = tau
        self.k_log = i + 1

    def _result(self, steps, stats, start_x, q, floating):
        n = self.k_log
        # views of the log buffers (no copy: a long run's logs are the largest arrays)
        arrays = {key: value[:n] for key, value in self.log.items()}
        times = arrays["time"]
        arrays["base_position_desired"], _ = self.plan.base_targets(times)
        arrays["gripper_position_desired"], _ = self.plan.gripper_targets(times)
        distance = float(q[0] - start_x)
        summary = {
            "mean_force": stats.sum / max(steps, 1),
            "max_force": stats.max.copy(),
            "max_force_time": stats.max_time.copy(),
            "steps": int(steps),
            "simulated_time": steps * self.dt,
            "distance": distance,
            "goal": float(self.sc.goal),
            "goal_reached": bool(
                not floating and distance >= self.sc.goal - self.sc.goal_tolerance
            ),
            "dt": self.dt,
        }
        return SimulationResult(
            scenario=self.sc.to_dict(), events=list(self.events), stats=summary, **arrays
        )

    def _diverged(self, t, q, v, stats, steps, start_x, floating):
        bad = ~np.isfinite(v)
        index = int(np.flatnonzero(bad)[0]) if bad.any() else int(np.argmax(np.abs(v)))
        where = _velocity_name(self.robot, index)
        self.events.sort(key=lambda event: event.time)
        result = self._result(steps, stats, start_x, np.nan_to_num(q), floating)
        raise SimulationDivergedError(
            f"simulation diverged at t = {t:.5f} s (step {steps}): velocity of {where} is "
            f"{v[index]!r}; try a smaller time step than dt = {self.dt:g} s "
            f"(or integrator 'rk4'); the result up to here is in the exception's .result",
            result=result,
        )


class _Run:
    """The state of one run that both loops (Python and native) share.

    Gripper states are plain ints (comparing with an IntEnum is slow); ``held`` is
    1.0 where a gripper is attached; the block buffers collect every step's gripper
    positions, forces and swing numbers until the block is closed.
    """

    def __init__(self, loop: _Loop, q: np.ndarray, log_every: int) -> None:
        dyn = loop.dyn
        self.state = [_ATTACHED] * N_LEGS
        self.held = np.ones((N_LEGS, 1))
        self.anchor = dyn.positions.copy()
        self.normal = loop.terrain.normal(self.anchor[:, 0], self.anchor[:, 1])
        self.stats = _Stats(loop.dt)
        self.block_forces = np.zeros((PLAN_BLOCK, N_LEGS, 3))
        self.block_positions = np.zeros((PLAN_BLOCK, N_LEGS, 3))
        self.block_swing = np.full((PLAN_BLOCK, N_LEGS), -1, dtype=np.int32)
        self.swing_tag = np.full(N_LEGS, -1, dtype=np.int32)  # swing number while swinging
        self.swings_started = [0] * N_LEGS
        self.reported: set[tuple[int, int]] = set()  # (leg, swing) with a collision event
        self.log_every = log_every
        self.start_x = float(q[0])
        self.goal_x = self.start_x + loop.sc.goal - loop.sc.goal_tolerance


class _Stats:
    """Force statistics accumulated block by block over every step."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.sum = np.zeros(N_LEGS)
        self.max = np.zeros(N_LEGS)
        self.max_time = np.zeros(N_LEGS)

    def add(self, forces: np.ndarray, t0: float) -> None:
        """Add a block of forces (n, 4, 3) whose first step is at time t0 [s]."""
        if forces.shape[0] == 0:
            return
        norms = np.sqrt(np.einsum("kij,kij->ki", forces, forces))
        self.sum += norms.sum(axis=0)
        at = norms.argmax(axis=0)
        peak = norms[at, np.arange(N_LEGS)]
        over = peak > self.max
        self.max[over] = peak[over]
        self.max_time[over] = t0 + at[over] * self.dt


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A slice for contiguous indices (cheaper to apply than fancy indexing)."""
    index = np.asarray(index)
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


def _velocity_name(robot: Robot, index: int) -> str:
    if index < 6:
        return f"the base ({'linear' if index < 3 else 'angular'} {'xyz'[index % 3]})"
    for leg in robot.legs:
        for name, vi in zip(leg.joint_names, leg.v_index, strict=True):
            if vi == index:
                return f"joint {name} (leg {leg.number})"
    return f"velocity index {index}"
