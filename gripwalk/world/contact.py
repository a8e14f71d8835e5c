"""Gripper contact: states, the spring-damper force of Eq. (2), detachment.

A gripper that attaches is tied to its anchor ``x_c`` (where it is at the moment
it attaches) by a spring-damper in x, y and z (paper Eq. (2), Fig. 3):

    F_e = -K_s (x_e - x_c) - D_s xdot_e

``F_e`` is the ground reaction force on the gripper, in the world frame. The
gripper detaches when ``|F_e|`` exceeds the holding force (the paper's rule,
``detachment="norm"``), or, with ``detachment="pulling"``, only when in addition
the force pulls the gripper away from the surface: a gripper displaced away from
the ground feels a reaction pointing into it, ``F_e . n < 0`` with ``n`` the
terrain's upward normal. Pushing into the ground never detaches in that variant.

With ``detachment="envelope"`` the grip holds within a holding envelope in the
frame of the terrain's normal ``n`` at its anchor: the force's pull-off part
``P = max(0, -F . n)``, its push ``C = max(0, F . n)`` and its shear
``S = max(0, |F - (F . n) n| - mu C)`` (what the rock's friction of the push, mu =
``ground_friction``, does not hold, where the rock pushes a held gripper:
``ground_under_grip``; else mu = 0) use

    u = sqrt((S / F_t)^2 + (P / F_n)^2 + (C / F_c)^2)

of it (an ellipse in (shear, pull-off), the compression term absent when no
compression limit ``F_c`` is set: pushing then never breaks a grip), and the grip
breaks when ``u > 1``. The paper's rule is the sphere ``F_n = F_t = F_c =`` the
holding force: ``u = |F| / 5.9 N``. Every rule reports its use ``u`` of the grip
per gripper and step (:meth:`ContactModel.grip_use`, 1 = breaks).

A gripper that holds nothing (swinging, or detached) cannot pass through the rock:
with ``ground_contact`` (the default) the ground pushes it out along the terrain's
upward unit normal ``n`` at the gripper's (x, y) by a one-sided spring-damper with
the same ``K_s`` and ``D_s`` (:func:`ground_force`), frictionless:

    d = (h(x, y) - z) n_z,   F = max(0, K_s d - D_s xdot_e . n) n   where d > 0

``d`` is the depth below the tangent plane of the surface. The paper's simulation
leaves this out of Eq. (2) but names its effect ("collide with the surface,
inducing higher reaction forces", Sec. 3.3); without it a lagging gripper sinks
into the terrain before it grasps, and the grasp spring then snaps it back out.

The rock under a gripper it pushes also resists its sliding, with the bodies' Coulomb
law (:func:`~gripwalk.world.friction.coulomb_friction`): a tangential spring-damper
of the push's gains from a stick anchor set where the contact began, clipped at
``mu |F . n|`` (``ground_friction``, 0.8 as the bodies' by default; 0: frictionless):

    F_t = -K_s s - D_s v_t,   |F_t| <= mu F_n

so that a robot lying on its feet and belly on a slope below the friction angle
stays, and slides at ``g (sin a - mu cos a)`` above it. The anchors are a run's
state (:class:`~gripwalk.world.friction.FootContacts`), kept from each step's first
stage as the bodies' are.
A held gripper that the rock pushes too (``ground_under_grip``) feels it as well: a
heavy robot stands on the rock's friction as a foot does, its grips carrying the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING, Any

import numpy as np

from gripwalk.errors import (
    ConfigurationError,
    check_choice,
    check_fields,
    check_flag,
    check_optional_number,
    require,
)
from gripwalk.world.friction import FootContacts, coulomb_friction

if TYPE_CHECKING:
    from gripwalk.world.terrain import Terrain

DETACHMENT_RULES = ("norm", "pulling", "envelope")
ANCHOR_RULES = ("gripper", "foothold")


class GripperState(IntEnum):
    """What a gripper is doing."""

    SWING = 0
    ATTACHED = 1
    DETACHED = 2


@dataclass(frozen=True)
class ContactModel:
    """Parameters of the gripper contact.

    Attributes:
        stiffness: K_s of Eq. (2) [N/m].
        damping: D_s of Eq. (2) [N s/m].
        holding_force: largest ground reaction force a gripper holds [N].
        detachment: "norm" (the paper: |F| > holding force), "pulling" (|F| >
            holding force and F pulls away from the surface) or "envelope" (the
            holding envelope of ``pull_off``, ``shear`` and ``compression``; module doc).
        regrasp: when True, a detached gripper grasps again at its next planned
            touch-down; when False (default), it never grasps again.
        anchor: where the spring's rest point x_c is put at a touch-down:
            "gripper" (default): where the gripper is at that moment, the paper's
            words ("the initial position x_c of the gripper when the attachment
            occurs"); "foothold": the planned grasp point on the terrain (x_c as the
            "contact point" of the paper's nomenclature), so that a gripper that
            arrives off its foothold is pulled onto it.
        ground_contact: when True (default), a gripper that holds nothing is pushed
            out of the ground (:func:`ground_force`); when False it passes through.
        pull_off: the envelope's pull-off limit F_n [N] (``detachment="envelope"``);
            None: the holding force.
        shear: the envelope's shear limit F_t [N]; None: the holding force.
        compression: the envelope's compression limit F_c [N]; None: pushing into the
            rock never breaks the grip.
        ground_stiffness: the ground's push on a free gripper, its stiffness [N/m];
            None: the grasp spring's K_s (the paper presets').
        ground_damping: its damping [N s/m]; None: the grasp spring's D_s.
        ground_under_grip: when True, the ground pushes a held gripper too where it is
            pressed below the rock (the rock carries the push and, by its friction,
            shear; the force the grip feels and reports is their sum); when False
            (the paper's), a held gripper feels Eq. (2) alone.
        ground_friction: mu, the Coulomb friction of the rock on a gripper where it
            pushes it (one that holds nothing, and a held one pressed into it with
            ``ground_under_grip``; module doc; the bodies' 0.8 by default; 0:
            frictionless); under the envelope rule, the shear ``mu C`` of a held grip's
            push C is the rock's, not the grip's.
    """

    stiffness: float = 1000.0
    damping: float = 1.0
    holding_force: float = 5.9
    detachment: str = "norm"
    regrasp: bool = False
    anchor: str = "gripper"
    ground_contact: bool = True
    pull_off: float | None = None
    shear: float | None = None
    compression: float | None = None
    ground_stiffness: float | None = None
    ground_damping: float | None = None
    ground_under_grip: bool = False
    ground_friction: float = 0.8

    def __post_init__(self) -> None:
        check_grip_rules(type(self))
        # every rule of these parameters, for the scenario too (it builds this part)
        check_fields(
            self,
            (
                ("stiffness", "N/m", False),
                ("damping", "N s/m", False),
                ("holding_force", "N", True),
                ("ground_friction", "", False),
            ),
        )
        require(
            self.stiffness > 0.0 or self.damping > 0.0,
            "stiffness and damping must not both be 0 (a grip with neither spring nor "
            f"damper holds nothing), got stiffness={self.stiffness!r}, damping={self.damping!r}",
        )
        check_choice("detachment", self.detachment, DETACHMENT_RULES)
        object.__setattr__(self, "regrasp", check_flag("regrasp", self.regrasp))
        check_choice("anchor", self.anchor, ANCHOR_RULES)
        object.__setattr__(
            self, "ground_contact", check_flag("ground_contact", self.ground_contact)
        )
        object.__setattr__(
            self, "ground_under_grip", check_flag("ground_under_grip", self.ground_under_grip)
        )
        for name in ("pull_off", "shear", "compression"):
            limit = check_optional_number(name, getattr(self, name), "N", minimum=0.0, strict=True)
            object.__setattr__(self, name, limit)
        for name, unit in (("ground_stiffness", "N/m"), ("ground_damping", "N s/m")):
            value = check_optional_number(name, getattr(self, name), unit, minimum=0.0)
            object.__setattr__(self, name, value)

    @classmethod
    def from_scenario(cls, scenario: Any, **changes: Any) -> ContactModel:
        """This model (a subclass too) with the scenario's values of its fields (its
        stiffness, anchor, holding envelope, ...; :meth:`Scenario.part
        <gripwalk.scenario.Scenario.part>`), ``changes`` on top: a part of one's own
        made so drops none of them, where ``FrictionGripper()`` takes the class's
        defaults."""
        return scenario.part(cls, **changes)

    def ground_gains(self) -> tuple[float, float]:
        """The ground push's ``(stiffness [N/m], damping [N s/m])``: its own, else the
        grasp spring's K_s and D_s."""
        return (
            self.stiffness if self.ground_stiffness is None else self.ground_stiffness,
            self.damping if self.ground_damping is None else self.ground_damping,
        )

    def limits(self) -> tuple[float, float, float | None]:
        """The envelope's ``(pull_off, shear, compression)`` limits [N] (compression None:
        pushing never breaks): the holding force where ``pull_off`` or ``shear`` is None."""
        return (
            self.holding_force if self.pull_off is None else self.pull_off,
            self.holding_force if self.shear is None else self.shear,
            self.compression,
        )

    def grip_friction(self) -> float:
        """The mu by which the envelope's shear is relieved (module doc): the rock's
        ``ground_friction`` where the rock pushes a held gripper (``ground_contact`` and
        ``ground_under_grip``) under the envelope rule, else 0."""
        pushed = self.ground_contact and self.ground_under_grip
        return self.ground_friction if pushed and self.detachment == "envelope" else 0.0

    def safe_radius(self) -> float:
        """The largest ``|F|`` [N] that never breaks a grip under this rule, in any
        direction (a compiled stepper stops above it and lets :meth:`breaks` decide)."""
        if self.detachment != "envelope":
            return self.holding_force
        pull_off, shear, compression = self.limits()
        return min(pull_off, shear, math.inf if compression is None else compression)

    # --- the gripper model: what the simulation loop calls ------------------------------
    # A gripper law of one's own subclasses ContactModel and overrides what differs
    # (most often :meth:`breaks`); the loop calls nothing else.
    def forces(
        self,
        positions_world: np.ndarray,
        velocities_world: np.ndarray,
        anchors_world: np.ndarray,
        held: np.ndarray,
        terrain: Terrain,
        feet: FootContacts | None = None,
    ) -> np.ndarray:
        """The ground reaction force on every gripper (n, 3) [N], world frame: Eq. (2)
        (:meth:`grip_force`) on the held ones, the ground's push (:meth:`free_force`) on
        the others (and on the held ones too with ``ground_under_grip``), where they may
        be under the ground, with the rock's friction where it pushes.

        Args:
            positions_world, velocities_world: gripper positions [m] and velocities
                [m/s], (n, 3).
            anchors_world: the held grippers' anchors x_c [m], (n, 3).
            held: (n,) 1.0 where a gripper holds the rock, 0.0 where it does not.
            terrain: the ground.
            feet: the grippers' stick anchors on the rock (a run's state, which
                this call stages); None: every contact begins now.
        """
        out = self.grip_force(positions_world, velocities_world, anchors_world)
        out *= held[:, None]
        return self.add_ground_push(out, positions_world, velocities_world, held, terrain, feet)

    def add_ground_push(
        self,
        out: np.ndarray,
        positions_world: np.ndarray,
        velocities_world: np.ndarray,
        held: np.ndarray,
        terrain: Terrain,
        feet: FootContacts | None = None,
    ) -> np.ndarray:
        """Add the ground's push (:meth:`free_force`) to ``out`` (n, 3) [N] in place, on
        the grippers that do not hold (and the held ones too with ``ground_under_grip``)
        where they may be under the ground, and the rock's friction on those it pushes
        (:func:`coulomb_friction`, bounded by ``ground_friction`` times the push),
        as :meth:`forces` does; returns ``out``. With ``feet``, the friction's anchors
        are read from it and this state's are staged in it (:meth:`FootContacts.stage`).
        """
        n = len(held)
        touching, anchors = np.zeros(n, dtype=bool), None
        if self.ground_contact:
            below, every = terrain.below_ceiling, self.ground_under_grip
            free = [
                leg
                for leg, (h, (x, y, z)) in enumerate(
                    zip(held.tolist(), positions_world.tolist(), strict=True)
                )
                if (every or h == 0.0) and below(x, y, z)
            ]
            if free:
                height, normal = terrain.surface(positions_world[free, 0], positions_world[free, 1])
                push = self.free_force(
                    positions_world[free], velocities_world[free], height, normal
                )
                out[free] += push
                if self.ground_friction > 0.0:
                    legs, anchors = self._friction(
                        out, free, push, normal, positions_world, velocities_world, feet
                    )
                    touching[legs] = True
        if feet is not None:
            feet.stage(touching, feet.anchors if anchors is None else anchors)
        return out

    def _friction(self, out, free, push, normal, positions, velocities, feet):
        """Add the rock's friction on the grippers among ``free`` that it pushes (``push``,
        their rows of the ground's push: the free ones, and the held ones pressed into
        the rock with ``ground_under_grip``) to ``out``; returns those grippers (a list)
        and the anchors of every gripper after this state."""
        new = positions.copy() if feet is None else feet.anchors.copy()
        along = np.einsum("ij,ij->i", push, normal)
        pressed = along > 0.0
        rows = [i for i, p in enumerate(pressed.tolist()) if p]
        if not rows:
            return [], new
        legs = [free[i] for i in rows]
        sticking = np.zeros(len(legs), dtype=bool) if feet is None else feet.sticking[legs]
        stiffness, damping = self.ground_gains()
        tangential, anchors = coulomb_friction(
            positions[legs],
            velocities[legs],
            normal[rows],
            along[pressed],
            new[legs],
            sticking,
            stiffness,
            damping,
            self.ground_friction,
        )
        out[legs] += tangential
        new[legs] = anchors
        return legs, new

    def grip_force(
        self, position_world: np.ndarray, velocity_world: np.ndarray, anchor_world: np.ndarray
    ) -> np.ndarray:
        """The force on a held gripper (..., 3) [N]: Eq. (2), :func:`spring_damper_force`."""
        return spring_damper_force(
            position_world, velocity_world, anchor_world, self.stiffness, self.damping
        )

    def free_force(
        self,
        position_world: np.ndarray,
        velocity_world: np.ndarray,
        height: np.ndarray,
        normal_world: np.ndarray,
    ) -> np.ndarray:
        """The ground's push on grippers that hold nothing (..., 3) [N]: :func:`ground_force`
        with :meth:`ground_gains`, at the terrain's ``height`` [m] and upward unit
        ``normal_world`` under each gripper."""
        return ground_force(
            position_world, velocity_world, height, normal_world, *self.ground_gains()
        )

    def anchor_point(self, position_world: np.ndarray, foothold_world: np.ndarray) -> np.ndarray:
        """The spring's rest point x_c [m] of a gripper that grasps at ``position_world``
        with its planned foothold at ``foothold_world`` (the ``anchor`` rule)."""
        return np.array(foothold_world if self.anchor == "foothold" else position_world, float)

    def breaks(
        self, forces_world: np.ndarray, normals_world: np.ndarray, held: np.ndarray | None = None
    ) -> np.ndarray:
        """Which grippers (...) let go under these forces [N] (..., 3): the held ones
        whose ``|F|`` is strictly above the holding force and, with
        ``detachment="pulling"``, whose force pulls them off the surface (``F . n < 0``,
        ``normals_world`` the upward unit normals at their anchors). ``held`` (...):
        non-zero where a gripper holds (all of them if None)."""
        force = np.asarray(forces_world, dtype=float)
        squared = np.einsum("...i,...i->...", force, force)
        radius = self.safe_radius()
        over = squared > radius * radius  # cheap: most steps stop here
        if held is not None:
            over &= np.asarray(held) != 0
        if not over.any():
            return over
        if self.detachment == "envelope":
            return over & (self.grip_use(force, normals_world) > 1.0)
        over &= np.sqrt(squared) > self.holding_force
        if self.detachment == "pulling":
            over &= np.einsum("...i,...i->...", force, normals_world) < 0.0
        return over

    def grip_use(self, forces_world: np.ndarray, normals_world: np.ndarray) -> np.ndarray:
        """How much of its grip each force (..., 3) [N] uses (...), 1 = it breaks: ``|F|``
        over the holding force ("norm"; "pulling": while it pulls, else 0), or the
        envelope's ``u`` ("envelope", module doc). ``normals_world``: the upward unit
        normals at the anchors."""
        force = np.asarray(forces_world, dtype=float)
        normal = np.asarray(normals_world, dtype=float)
        if self.detachment != "envelope":
            use = np.sqrt(np.einsum("...i,...i->...", force, force)) / self.holding_force
            if self.detachment == "pulling":
                use = np.where(np.einsum("...i,...i->...", force, normal) < 0.0, use, 0.0)
            return use
        pull, shear, push = _envelope_parts(force, normal, self.grip_friction())
        pull_off, shear_limit, compression = self.limits()
        squared = (shear / shear_limit) ** 2 + (pull / pull_off) ** 2
        if compression is not None:
            squared = squared + (push / compression) ** 2
        return np.sqrt(squared)

    def grip_use_from_breaks(
        self, forces_world: np.ndarray, normals_world: np.ndarray
    ) -> np.ndarray:
        """A grip use consistent with this model's :meth:`breaks`, for a rule of one's
        own that has no closed form: for each force (..., 3) [N], ``1 / c`` with ``c``
        the scale at which ``breaks(c F)`` starts (found by bisection on ``log2 c`` in
        [-20, 20], 2^-30 of it: about 50 calls of ``breaks``), so that the use passes 1
        exactly where the grip breaks (for a rule that breaks more the harder it is
        pulled along each direction). A model opts in with ``grip_use =
        ContactModel.grip_use_from_breaks``."""
        force = np.asarray(forces_world, dtype=float)
        normal = np.broadcast_to(np.asarray(normals_world, dtype=float), force.shape)
        low = np.full(force.shape[:-1], -20.0)
        high = np.full(force.shape[:-1], 20.0)
        held = np.ones(force.shape[:-1], dtype=bool)
        never = ~np.asarray(self.breaks(force * 2.0**20, normal, held), dtype=bool)
        for _ in range(46):  # (40 / 2^46 of log2 c: 1e-12 of the use)
            middle = 0.5 * (low + high)
            broken = np.asarray(self.breaks(force * np.exp2(middle)[..., None], normal, held))
            high = np.where(broken, middle, high)
            low = np.where(broken, low, middle)
        return np.where(never, 0.0, np.exp2(-high))

    def use_direction(self, force_world: np.ndarray, normal_world: np.ndarray) -> str:
        """Which part of a force (3,) uses most of the grip: "pull-off", "shear" or
        "compression" ("any" under the paper's rule, which has no direction)."""
        if self.detachment == "norm":
            return "any"
        mu = self.grip_friction()
        pull, shear, push = (float(x) for x in _envelope_parts(force_world, normal_world, mu))
        pull_off, shear_limit, compression = self.limits()
        if self.detachment == "pulling":
            pull_off = shear_limit = self.holding_force
        parts = {"pull-off": pull / pull_off, "shear": shear / shear_limit}
        if compression is not None:
            parts["compression"] = push / compression
        direction = max(parts, key=parts.get)
        return direction if parts[direction] > 0.0 else "none"

    def describe_break(self, force_world: np.ndarray, normal_world: np.ndarray) -> str:
        """The detail of a "detach" event: why this force broke the grip (a model's
        own ``breaks`` without its own ``describe_break`` is named, with the force:
        the built-in limits did not decide)."""
        norm = float(np.sqrt(np.dot(force_world, force_world)))
        if type(self).breaks is not ContactModel.breaks:
            return f"{type(self).__name__}.breaks: |F| = {norm:.3f} N"
        if self.detachment != "envelope":
            return f"|F| = {norm:.3f} N > {self.holding_force:g} N"
        pull, shear, push = (float(x) for x in _envelope_parts(force_world, normal_world))
        use = float(self.grip_use(force_world, normal_world))
        rubbed = min(shear, self.grip_friction() * push)
        held = f" ({rubbed:.3f} N of it held by friction)" if rubbed > 0.0 else ""
        return (
            f"pull-off {pull:.3f} N, shear {shear:.3f} N{held}, push {push:.3f} N: "
            f"{use:.3f} of the envelope ({self.use_direction(force_world, normal_world)})"
        )


def check_grip_rules(model: type) -> None:
    """Refuse a gripper model whose own :meth:`~ContactModel.breaks` comes with
    :class:`ContactModel`'s :meth:`~ContactModel.grip_use` (|F| over the holding force,
    or the envelope's): the records, ``max_grip_use`` and ``fastest_safe_period``
    would judge it by a rule it no longer obeys.

    Raises:
        ConfigurationError: the model defines ``breaks`` below the class that defines
            its ``grip_use`` (the message says the three ways to set it).
    """

    def definer(name: str) -> int:
        return next(i for i, k in enumerate(model.__mro__) if name in vars(k))

    if definer("breaks") < definer("grip_use"):
        raise ConfigurationError(
            f"gripper model {model.__name__} has its own breaks but ContactModel's "
            "grip_use, by which the records and fastest_safe_period judge its grips: "
            "define grip_use(forces_world, normals_world) (each force's use of its grip, "
            "1 = it breaks) to match breaks, or set grip_use = "
            "ContactModel.grip_use_from_breaks (derived from breaks; slower), or grip_use "
            "= ContactModel.grip_use if breaks keeps the built-in limits"
        )


def _envelope_parts(force: np.ndarray, normal: np.ndarray, mu: float = 0.0) -> tuple:
    """``(pull-off, shear, push)`` parts [N] of forces (..., 3) at unit normals (..., 3),
    the shear less what the rock's friction ``mu`` of the push holds (module doc)."""
    force, normal = np.asarray(force, dtype=float), np.asarray(normal, dtype=float)
    along = np.einsum("...i,...i->...", force, normal)
    tangential = force - along[..., None] * normal
    shear = np.sqrt(np.einsum("...i,...i->...", tangential, tangential))
    push = np.maximum(along, 0.0)
    shear = np.maximum(shear - mu * push, 0.0) if mu > 0.0 else shear
    return np.maximum(-along, 0.0), shear, push


def spring_damper_force(
    position_world: np.ndarray,
    velocity_world: np.ndarray,
    anchor_world: np.ndarray,
    stiffness: float,
    damping: float,
) -> np.ndarray:
    """Ground reaction force of Eq. (2) [N], world frame; broadcasts over grippers.

    Args:
        position_world: gripper positions x_e [m], (..., 3).
        velocity_world: gripper velocities xdot_e [m/s], (..., 3).
        anchor_world: anchors x_c [m], (..., 3).
        stiffness: K_s [N/m].
        damping: D_s [N s/m].
    """
    return -stiffness * (np.asarray(position_world) - anchor_world) - damping * np.asarray(
        velocity_world
    )


def ground_force(
    position_world: np.ndarray,
    velocity_world: np.ndarray,
    height: np.ndarray,
    normal_world: np.ndarray,
    stiffness: float,
    damping: float,
) -> np.ndarray:
    """The ground's push on grippers that hold nothing [N], world frame (module doc).

    One-sided: zero above the surface, and zero where the damping would pull the
    gripper into the ground (a gripper leaving the surface fast). Broadcasts over
    grippers.

    Args:
        position_world: gripper positions [m], (..., 3).
        velocity_world: gripper velocities [m/s], (..., 3).
        height: terrain height h(x, y) under each gripper [m], (...).
        normal_world: upward unit terrain normals there, (..., 3).
        stiffness: K_s [N/m].
        damping: D_s [N s/m].
    """
    position = np.asarray(position_world, dtype=float)
    normal = np.asarray(normal_world, dtype=float)
    depth = (np.asarray(height, dtype=float) - position[..., 2]) * normal[..., 2]
    speed = np.einsum("...i,...i->...", np.asarray(velocity_world, dtype=float), normal)
    push = np.where(depth > 0.0, np.maximum(stiffness * depth - damping * speed, 0.0), 0.0)
    return push[..., None] * normal
