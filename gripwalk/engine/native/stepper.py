"""The compiled Euler step as a stepper of the one loop (``backend="native"``).

The kernel runs a segment of steps of the built-in parts (Eq. (2) and the ground's
push of :class:`~gripwalk.world.contact.ContactModel`, on the free grippers or, with
``ground_under_grip``, on every one; the bodies' contact with the rock of
:class:`~gripwalk.world.bodies.BodyTouch` with ``body_contact``; the PD law of
:class:`~gripwalk.engine.control.PDController`, ABA, semi-implicit Euler) and stops early
after a step at which a held gripper's ``|F|`` is above the holding force or the
state diverged; the driver (:mod:`gripwalk.engine.driver`) does the rest, as for every
stepper. The bodies' stick anchors live in the run's ``BodyTouch`` (its
``anchors`` and ``sticking``, which the kernel updates in place after each step,
as the driver's ``record_bodies`` would), and each step's body rows go to the
run's ``block_body``, ``block_depth``, ``block_deep`` and ``block_touch``. It keeps
the run's record (``keeps_record``): the kernel writes the log rows of its steps into
the run's log and their statistics (the forces, the grip use, the deepest point
below the rock) into arrays of its own (:meth:`NativeStepper.record`), as the driver
does for the Python stepper. After the loop it computes the run's stability margins
(:meth:`NativeStepper.margins`).
``tests/test_native.py`` holds it equal to the Python stepper
(:class:`gripwalk.engine.steppers.PythonStepper`), body contact included.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gripwalk.engine.control import PDController
from gripwalk.engine.native.margins import margin_series
from gripwalk.engine.native.model import NativeModel
from gripwalk.engine.native.parts import PartCalls, keeps_builtin_record
from gripwalk.engine.native.scenario import DEPTH_STATS, GRIP_STATS
from gripwalk.engine.native.targets import NativePlan
from gripwalk.engine.steppers import (
    DIVERGED,
    DONE,
    MAY_BREAK,
    PART_FAILED,
    gripper_methods,
    own_torques,
)
from gripwalk.world.contact import ContactModel

if TYPE_CHECKING:
    from gripwalk.engine.assembly import World
    from gripwalk.engine.driver_state import Run

#: The kernel's stops as the driver's (the driver sees for itself where the base left
#: the terrain, the kernel's 3).
_STOPS = {0: DONE, 1: MAY_BREAK, 2: DIVERGED, 3: DONE, 4: PART_FAILED}


class NativeStepper:
    """Advances a run in the native kernel ``kernel`` (a :class:`NativeModel` of the
    run's model, with its joint damping and armature), with the parts of ``world``:
    the built-in ones compiled, a part of one's own called from the kernel's loop
    (:mod:`gripwalk.engine.native.parts`)."""

    name = "native"
    #: The kernel writes each step's gripper depths below the ground and CoM rows.
    writes_gaps_and_com = True

    def __init__(self, kernel: NativeModel, world: World | None = None) -> None:
        self.kernel = kernel
        #: The kernel logs the steps and keeps their statistics (:meth:`record`), unless
        #: the gripper model has its own grip use (the driver then keeps them with it).
        self.keeps_record = world is None or keeps_builtin_record(world.gripper)
        self.parts: PartCalls | None = None

    def start(self, run: Run) -> None:
        gripper, pd = run.gripper, run.controller
        built_in = isinstance(gripper, ContactModel)
        if not isinstance(pd, PDController):  # (a controller of one's own: no PD gains)
            pd = PDController()
        limit = 0.0 if pd.torque_limit is None else float(pd.torque_limit)
        radius = float(gripper.safe_radius()) if built_in else 0.0
        self.gains = (
            float(gripper.stiffness) if built_in else 0.0,
            float(gripper.damping) if built_in else 0.0,
            float(pd.kp),
            float(pd.kd),
            limit,
            run.dt,
            radius**2,  # above it the driver asks gripper.breaks
            run.divergence_sq,
        )
        # the grip rule: the kernel stops where a held grip may break (the driver
        # decides), and the grip use of its record
        if built_in:
            self.kernel.set_grip(
                gripper.detachment,
                gripper.limits(),
                run.normal,
                gripper.holding_force,
                gripper.grip_friction(),
            )
        # the record: the log rows and the statistics of every step
        self.grips = np.zeros(len(run.state), dtype=GRIP_STATS)
        self.grips["force_step"] = self.grips["use_step"] = -1
        self.depth = np.zeros((), dtype=DEPTH_STATS)
        self.depth["step"] = self.depth["part"] = -1
        if self.keeps_record:
            log = run.log
            self.kernel.set_record(
                run.log_every, log.count, self.grips, self.depth, {**log.data, "com": log.com}
            )
        self.states = np.zeros(len(run.state), dtype=np.int8)
        # the parts of one's own, called from the kernel's loop
        force, breaks = gripper_methods(gripper)
        own_law = run.touch is not None and run.touch.own
        if force is not None or breaks or own_torques(run.controller) or own_law:
            self.parts = PartCalls(run, self.kernel)
        # 0: no push, 1: on the free grippers, 2: on every gripper
        self.ground = 0
        if built_in and gripper.ground_contact:
            self.ground = 2 if gripper.ground_under_grip else 1
        touch = run.touch
        # the terrain: the grippers' depths below it, the bodies' ground, the push
        gains = gripper.ground_gains() if built_in else (0.0, 0.0)
        self.kernel.set_ground(run.terrain, *gains)
        # the rock's friction on the grippers it pushes: the kernel updates run.feet in place
        # (where its push is the kernel's: a forces of one's own keeps its own state)
        friction = float(gripper.ground_friction) if self.ground and force != "forces" else 0.0
        self.kernel.set_feet(friction, run.feet)
        self.bodies = None
        if touch is not None:
            self.kernel.set_bodies(touch.spheres, touch.law, run.terrain)
            # the kernel updates the contact state in place: arrays of its own
            touch.anchors = np.array(touch.anchors, dtype=np.float64, order="C")
            touch.sticking = np.array(touch.sticking, dtype=np.bool_)
            self.bodies = (run.block_body, run.block_depth, run.block_deep, run.block_touch)
        # the plan's joint targets in compiled code (None: the plan's own, in numpy)
        self.plan = NativePlan.of(run.plan, run.world.robot)

    def joint_targets(self, run: Run, k: int, rows: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The joint angles [rad] and rates [rad/s] (rows, n_act) of steps k .. k + rows - 1
        in compiled code, as ``run.plan.joint_targets`` gives them; None when the kernel
        does not support the plan or a target is out of reach (the driver then asks the
        plan, which raises the proper error)."""
        if self.plan is None:
            return None
        return self.plan.joint_targets(k, rows, run.dt)

    def planned_positions(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The plan's base and gripper positions at ``times`` in compiled code, as
        ``run.plan.base_targets`` and ``gripper_targets`` give them; None when the
        kernel does not support the plan (the driver then asks the plan)."""
        return None if self.plan is None else self.plan.positions(times)

    def margins(
        self, com, grippers, grasping, mass, gravity, holding_force, acceleration
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The stability margins of the logged samples in compiled code, as
        :func:`gripwalk.analysis.stability.margin_series` gives them (its arguments, checks and
        numbers: :func:`gripwalk.engine.native.margins.margin_series`); None for arguments of shapes
        the kernel does not take (the driver then asks margin_series)."""
        return margin_series(com, grippers, grasping, mass, gravity, holding_force, acceleration)

    def part_times(self) -> dict[str, dict[str, float]]:
        """The Python parts' calls and seconds spent inside their methods
        (:meth:`PartCalls.times`; empty without a Python part)."""
        return {} if self.parts is None else self.parts.times()

    def record(self) -> dict[str, np.ndarray]:
        """The statistics of the steps so far (the driver's ``_Stats.fold`` takes them):
        per gripper ``force_sum``, ``force_max``, ``force_step``, ``use_max``,
        ``use_step``, ``use_force``, ``use_normal``; ``depth``, ``depth_step``,
        ``depth_part`` (:data:`gripwalk.engine.native.scenario.GRIP_STATS`, ``DEPTH_STATS``)."""
        out = {name: self.grips[name].copy() for name in GRIP_STATS.names}
        out["depth"] = float(self.depth["depth"])
        out["depth_step"] = int(self.depth["step"])
        out["depth_part"] = int(self.depth["part"])
        return out

    def advance(self, run: Run, k: int, n: int, row: int) -> tuple[int, int]:
        """Advance up to ``n`` steps from step ``k``, as the Python stepper does."""
        self.states[:] = run.state
        bodies = None
        if self.bodies is not None:
            touch = run.touch
            bodies = (touch.anchors, touch.sticking, *self.bodies)
        done, stop = self.kernel.run(
            n,
            run.q,
            run.v,
            run.phi_des,
            run.rate_des,
            run.jq,
            run.jv,
            run.anchor,
            run.held,
            self.gains,
            run.block,
            run.block_gap,
            run.block_com,
            self.ground,
            bodies,
            row,
            k,
            self.states,
        )
        return done, _STOPS[stop]

    def failure(self, step: int) -> tuple[str, BaseException | None]:
        """The one line of a part's failure at ``step`` (PART_FAILED), and what it
        raised (an interrupt is raised again as it was)."""
        message, exc = self.parts.failure(step)
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise exc
        return message, exc
