"""The parts' protocols: every method and attribute that the loop and the studies read
of a part, with its units and shapes, in one place.

A part of one's own implements its kind's protocol (``isinstance(part, Gripper)``
checks the names: these are :func:`typing.runtime_checkable`); the built-in parts are
the reference implementations, and subclassing them is the short way to write one
(override what differs). Arrays are NumPy float64; ``n`` is the number of legs (4),
``...`` any leading shape; forces are world-frame newtons, positions metres, velocities
m/s. How each part is given: ``gw.simulate(scenario, gripper=..., controller=...,
planner=..., body_contact=...)``, or by name once registered
(:func:`gripwalk.registry.register`: integrators, swings, grippers' values, robots and
controllers).

The gripper's rules come in pairs that must agree: :meth:`Gripper.breaks` decides
when a grip lets go, :meth:`Gripper.grip_use` says how much of its grip a force uses
(1 = it breaks), and the records (``max_grip_use``), ``fastest_safe_period`` and the
optimiser judge a walk by the latter. A :class:`~gripwalk.world.contact.ContactModel`
subclass with its own ``breaks`` and the inherited ``grip_use`` is refused at
construction (:func:`~gripwalk.world.contact.check_grip_rules`) with the three ways to set it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Gripper(Protocol):
    """A gripper model (:class:`gripwalk.world.contact.ContactModel`)."""

    #: the grasp spring K_s [N/m] and damper D_s [N s/m] of Eq. (2) (the kernel's
    #: built-in law and the time-step checks read them)
    stiffness: float
    damping: float
    #: the largest force a grip holds [N] (reports, plots' limit lines)
    holding_force: float
    #: whether a detached gripper grasps again at its next planned touch-down
    regrasp: bool

    def forces(
        self,
        positions_world: np.ndarray,
        velocities_world: np.ndarray,
        anchors_world: np.ndarray,
        held: np.ndarray,
        terrain: Any,
        feet: Any = None,
    ) -> np.ndarray:
        """Every gripper's ground reaction (n, 3) [N] from its position (n, 3) [m],
        velocity (n, 3) [m/s], anchor x_c (n, 3) [m], ``held`` (n,) 1.0/0.0, the
        terrain and the grippers' stick anchors (a run's state, staged here)."""

    def anchor_point(self, position_world: np.ndarray, foothold_world: np.ndarray) -> np.ndarray:
        """The spring's rest point x_c (3,) [m] of a gripper that grasps at
        ``position_world`` (3,) with its planned foothold at ``foothold_world`` (3,)."""

    def breaks(
        self, forces_world: np.ndarray, normals_world: np.ndarray, held: np.ndarray | None = None
    ) -> np.ndarray:
        """Which held grips (...) let go under ``forces_world`` (..., 3) [N], with the
        upward unit terrain normals (..., 3) at their anchors; ``held`` (...) non-zero
        where a gripper holds (all if None). Called at every step."""

    def grip_use(self, forces_world: np.ndarray, normals_world: np.ndarray) -> np.ndarray:
        """How much of its grip each force uses (...), 1 where :meth:`breaks` starts;
        the records' ``grip_use`` and ``max_grip_use``, and the safety of a walk."""

    def use_direction(self, force_world: np.ndarray, normal_world: np.ndarray) -> str:
        """Which part of one force (3,) uses most of the grip: "pull-off", "shear",
        "compression", "any" (no direction) or "none"."""

    def describe_break(self, force_world: np.ndarray, normal_world: np.ndarray) -> str:
        """The detail of a "detach" event: why the force (3,) [N] broke the grip."""

    def limits(self) -> tuple[float, float, float | None]:
        """The holding envelope ``(pull_off, shear, compression)`` [N] (compression
        None: pushing never breaks), for the reports and the grasp maps."""

    def safe_radius(self) -> float:
        """The largest ``|F|`` [N] that never breaks a grip in any direction: a
        compiled stepper asks :meth:`breaks` only above it (0 for a rule of one's own)."""

    def grip_friction(self) -> float:
        """The rock's friction coefficient by which a held grip's shear is relieved
        under the envelope rule (0: none), for the compiled stepper's grip use."""


@runtime_checkable
class GripLaw(Gripper, Protocol):
    """What the loop calls of a :class:`~gripwalk.world.contact.ContactModel` subclass that
    overrides only the held gripper's law (``grip_force``, natively compiled with
    :func:`gripwalk.engine.compiled.compiled_grip_force` or in Python) or the free one's push
    (``free_force``): the loop then builds :meth:`Gripper.forces` from these."""

    def grip_force(
        self, position_world: np.ndarray, velocity_world: np.ndarray, anchor_world: np.ndarray
    ) -> np.ndarray:
        """The force on each held gripper (..., 3) [N] from its position [m], velocity
        [m/s] and anchor x_c [m] (..., 3): Eq. (2) for the built-in law."""

    def free_force(
        self,
        position_world: np.ndarray,
        velocity_world: np.ndarray,
        height: np.ndarray,
        normal_world: np.ndarray,
    ) -> np.ndarray:
        """The ground's push (..., 3) [N] on grippers that hold nothing, at the
        terrain's ``height`` (...) [m] and upward unit normal (..., 3) under each."""

    def add_ground_push(
        self,
        out: np.ndarray,
        positions_world: np.ndarray,
        velocities_world: np.ndarray,
        held: np.ndarray,
        terrain: Any,
        feet: Any = None,
    ) -> np.ndarray:
        """``out`` (n, 3) [N] with the ground's push and the rock's friction added on
        the grippers it pushes (in place; returned)."""

    def ground_gains(self) -> tuple[float, float]:
        """The ground push's ``(stiffness [N/m], damping [N s/m])``: the compiled
        kernel's built-in push reads them."""


@runtime_checkable
class Controller(Protocol):
    """The joints' controller (:class:`gripwalk.engine.control.PDController`, Eq. 5)."""

    def torques(
        self,
        t: float,
        angles: np.ndarray,
        rates: np.ndarray,
        angles_desired: np.ndarray,
        rates_desired: np.ndarray,
        gripper_state: Sequence[int],
    ) -> np.ndarray:
        """The actuated joints' torques (n_joints,) [N m] at time ``t`` [s] from their
        angles [rad] and rates [rad/s] (n_joints,), the plan's targets at ``t`` and
        each gripper's :class:`~gripwalk.world.contact.GripperState`. Called at every step.
        (A ``kp`` attribute [N m/rad], where there is one, is read by the warnings on
        sagging joints.)"""


@runtime_checkable
class Planner(Protocol):
    """A gait planner (:class:`gripwalk.plan.crawl.CrawlPlanner`, the free gait's)."""

    def plan(self, robot: Any, terrain: Any) -> Any:
        """The walk (:class:`gripwalk.plan.crawl.WalkPlan`): its ``stance``, ``duration`` [s],
        ``swings`` (each leg's lift-off and touch-down times and its foothold, the end
        of its ``path``), ``joint_targets(t)``, ``base`` and ``footholds_world``;
        computed once before the loop, so a planner runs on every backend."""


@runtime_checkable
class BodyContactLaw(Protocol):
    """The law of the base's and links' contact spheres with the rock
    (:class:`gripwalk.world.bodies.BodyContact`)."""

    def forces(
        self,
        points: np.ndarray,
        velocities: np.ndarray,
        depth: np.ndarray,
        normals: np.ndarray,
        anchors: np.ndarray,
        sticking: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The forces (m, 3) [N] on the ``m`` touching spheres, from their contact
        points (m, 3) [m], velocities (m, 3) [m/s], depths (m,) [m] > 0, upward unit
        normals (m, 3), stick anchors (m, 3) [m] and whether each already sticks (m,);
        and the anchors (m, 3) to keep if this state is the step's."""


@runtime_checkable
class Integrator(Protocol):
    """One time step (:data:`gripwalk.model.dynamics.STEPPERS`; registered by name)."""

    def __call__(
        self, model: Any, q: np.ndarray, v: np.ndarray, accel: Any, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q_next (nq,), v_next (nv,))`` after ``dt`` [s] from the Pinocchio model's
        configuration ``q`` and velocity ``v``, with ``accel(q, v) -> a (nv,)`` the
        free-floating dynamics' acceleration (forces, torques and gravity included)."""


@runtime_checkable
class SwingPath(Protocol):
    """A swing's shape (:data:`gripwalk.plan.swings.SWING_PATHS`; registered by name,
    then a scenario's ``trajectory``)."""

    def __call__(
        self, x0: np.ndarray, xf: np.ndarray, t0: float, tf: float, step_height: float
    ) -> Any:
        """The gripper's path (:class:`gripwalk.plan.trajectory.Path` of 3-vectors, of
        polynomial segments: the compiled loop runs them) from the foothold ``x0`` (3,)
        [m] at ``t0`` [s] to ``xf`` (3,) at ``tf``, clearing the line between them by
        the step height H [m]."""


#: The protocols by the kind of part.
PROTOCOLS = {
    "gripper": Gripper,
    "grip_law": GripLaw,
    "controller": Controller,
    "planner": Planner,
    "body_contact": BodyContactLaw,
    "integrator": Integrator,
    "swing": SwingPath,
}
