"""The state of one run of the loop, shared by the driver and its stepper.

:class:`Run` holds what the driver (:mod:`gripwalk.engine.driver`) and the stepper
(:mod:`gripwalk.engine.steppers`) read and write as a run goes: the state, the
block of joint targets and the block's rows of each step, the grippers' states and
anchors, the touch-down / lift-off schedule, the events, the bodies' contact, the
log of the samples and the force statistics (preallocated, folded block by block).
The driver's constants are here too (:data:`PLAN_BLOCK`, :data:`DIVERGENCE_SPEED`,
:data:`COLLISION_DEPTH`), and the grippers' states as plain ints (:data:`ATTACHED`,
:data:`SWING`, :data:`DETACHED`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from gripwalk.analysis.results import ARRAY_FIELDS, MARGIN_FIELDS, Event, force_norms
from gripwalk.engine.assembly import World
from gripwalk.model.robot import N_LEGS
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

#: The grippers' states as plain ints (comparing with an IntEnum is slow).
ATTACHED, SWING, DETACHED = (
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
        self.state = [ATTACHED] * N_LEGS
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
            for time, kind in ((swing.t_start, SWING), (swing.t_end, ATTACHED)):
                self.schedule.setdefault(round(time / self.dt), []).append(
                    (swing.leg - 1, kind, swing.path.end)
                )
        self.log_every = max(1, round(sc.log_interval / self.dt)) if sc.log_interval > 0 else 1
        self.log = _Log(self.n_steps // self.log_every + 2, model.nq, model.nv, n_act)
        # the bodies' contact with the rock (None without body_contact): per step the
        # rock's total force on them, the deepest sphere and its depth, which bodies touch
        touch = world.body_contact is not None
        self.touch = BodyTouch(world.body_contact, world.spheres, world.terrain) if touch else None
        # the grippers' stick anchors on the rock (the ground's friction)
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
