"""The checks of a run's world before it runs: the refusals (a body inside the rock at
t = 0, a plan out of the legs' reach) and the one-line warnings (joints that sag under
the weight, a ground a gripper sinks into, a swing planned into the rock, a part of
one's own whose values differ from the scenario's). :func:`gripwalk.engine.assembly.build_world`
calls each.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from gripwalk.errors import ConfigurationError, UnreachableTargetError
from gripwalk.world.bodies import robot_spheres

if TYPE_CHECKING:
    from gripwalk.engine.assembly import World


#: A ground that lets a gripper sink more than this [m] under its share of the weight is
#: announced.
SINK_LIMIT = 1e-3

#: A stance whose joints sag more than this [rad] under the robot's weight with the
#: controller's proportional gain is announced (the walk will lag its plan).
SAG_LIMIT = 0.05


def stance_sag(world: World) -> tuple[float, int, float]:
    """How far [rad] the PD joints sag under the robot's weight at its stance:
    ``(largest sag, its velocity index, the weight's torque there [N m])``.

    Static balance with the grippers holding: the base rows of ``g(q) = tau + J^T F``
    give the gripper forces ``F`` (least norm), the joint rows the torques
    ``tau = g_j - J_j^T F`` the joints must hold, and a PD joint of gain k_p holds
    ``tau`` by lagging ``tau / k_p``.
    """
    import numpy as np
    import pinocchio as pin

    dyn, q = world.dynamics, world.plan.stance.q
    model = dyn.model
    gravity_torques = pin.rnea(model, model.createData(), q, np.zeros(model.nv), np.zeros(model.nv))
    dyn.update(q, np.zeros(model.nv))
    jacobian = dyn.jacobian
    forces, *_ = np.linalg.lstsq(jacobian[:, :6].T, gravity_torques[:6], rcond=None)
    tau = gravity_torques[6:] - jacobian[:, 6:].T @ forces
    kp = float(getattr(world.controller, "kp", 0.0))
    worst = int(np.argmax(np.abs(tau)))
    sag = abs(float(tau[worst])) / kp if kp > 0 else float("inf")
    return sag, 6 + worst, float(tau[worst])


def warn_if_the_joints_sag(world: World) -> None:
    """A :class:`~gripwalk.errors.GripwalkWarning` when the PD gain holds the stance only
    by sagging more than :data:`SAG_LIMIT` (e.g. the paper robot under Earth gravity)."""
    import warnings

    import numpy as np

    from gripwalk.errors import GripwalkWarning

    kp = getattr(world.controller, "kp", None)
    if kp is None or kp <= 0 or not np.any(world.scenario.gravity):
        return  # a user's controller, or limp joints (the scenario warns of those)
    sag, index, torque = stance_sag(world)
    if sag <= SAG_LIMIT:
        return
    name = next(
        (
            joint
            for leg in world.robot.legs
            for joint, vi in zip(leg.joint_names, leg.v_index, strict=True)
            if vi == index
        ),
        f"velocity index {index}",
    )
    g = float(np.linalg.norm(world.scenario.gravity))
    warnings.warn(
        f"under gravity {g:.3g} m/s^2 the joints hold the stance only by sagging "
        f"{sag:.3f} rad at {name} (the weight's torque there is {abs(torque):.3g} N m, "
        f"kp = {world.controller.kp:g} N m/rad): the walk will lag its plan; raise kp to "
        f"about {abs(torque) / SAG_LIMIT:.3g} N m/rad or more for a sag below {SAG_LIMIT:g} rad",
        GripwalkWarning,
        stacklevel=4,
    )


def stance_sink(world: World) -> tuple[float, float]:
    """How deep [m] a gripper sinks into the rock under a quarter of the robot's weight:
    ``(free, held)``, a free one on the ground's push alone, a held one on its grasp
    spring (and the ground's push with ``ground_under_grip``). 0 where the gripper
    model has no ground gains (a user's)."""
    import numpy as np

    gripper = world.gripper
    gains = getattr(gripper, "ground_gains", None)
    if gains is None:
        return 0.0, 0.0
    share = world.robot.mass * float(np.linalg.norm(world.scenario.gravity)) / 4.0
    ground = gains()[0] if getattr(gripper, "ground_contact", False) else 0.0
    held = float(gripper.stiffness) + (
        ground if getattr(gripper, "ground_under_grip", False) else 0.0
    )
    depth = [share / k if k > 0.0 else float("inf") for k in (ground, held)]
    return depth[0], depth[1]


def warn_if_the_swing_dips(world: World) -> None:
    """A :class:`~gripwalk.errors.GripwalkWarning` when the scenario's swing shape plans
    its path more than :data:`~gripwalk.plan.swings.DIP_TOLERANCE` step heights under the
    line between its footholds (:meth:`~gripwalk.plan.swings.SwingShape.lowest`)."""
    import warnings

    from gripwalk.errors import GripwalkWarning
    from gripwalk.plan.swings import DIP_TOLERANCE, SwingShape

    if world.scenario.swing_shape is None:
        return
    height, phase = SwingShape.from_vector(world.scenario.swing_shape).lowest()
    if height >= -DIP_TOLERANCE:
        return
    depth = -height * world.scenario.step_height * 1000.0
    warnings.warn(
        f"the swing shape plans its path {depth:.1f} mm ({-height:.2f} H) under the line "
        f"between its footholds at {100 * phase:.0f} % of the swing: it runs into the rock "
        "it was planned over unless the joints lag behind it; keep it above the line "
        "(gripwalk optimize refuses such shapes)",
        GripwalkWarning,
        stacklevel=4,
    )


def weight_and_pull_off(scenario, robot) -> tuple[float, float]:
    """The robot's weight under the scenario's gravity and its gripper's pull-off force
    [N]: whether the grippers alone hold it (:func:`gripwalk.engine.assembly.sway_of`)."""
    from gripwalk.world.contact import ContactModel

    weight = robot.mass * math.hypot(*scenario.gravity_terrain)
    return weight, scenario.part(ContactModel).limits()[0]


def warn_slowdown(scenario, robot, period: float, pull: float, pull_off: float) -> None:
    """A :class:`~gripwalk.errors.GripwalkWarning` that the crawl walks slower than the
    scenario's ``period`` [s] (:func:`gripwalk.engine.assembly.paced`): the planned
    pull [N] at that period against the grip's ``pull_off`` [N], and the period walked."""
    import warnings

    from gripwalk.errors import GripwalkWarning
    from gripwalk.plan.pace import PULL_SHARE

    name = robot.name or "the robot"
    warnings.warn(
        f"{name}'s own motion at T = {period:g} s pulls up to {pull:.3g} N on its "
        f"grippers, {pull / pull_off:.0%} of a grip's {pull_off:.3g} N pull-off: the crawl "
        f"walks at T = {scenario.period:.3g} s, where it pulls {PULL_SHARE:.0%} "
        f"(--slowdown 1 keeps T = {period:g} s)",
        GripwalkWarning,
        stacklevel=4,
    )


def warn_sway(scenario, robot) -> None:
    """A :class:`~gripwalk.errors.GripwalkWarning` that the crawl sways
    (:func:`gripwalk.engine.assembly.sway_of`): its amplitude, its duty ratio and why."""
    import warnings

    from gripwalk.errors import GripwalkWarning

    weight, pull_off = weight_and_pull_off(scenario, robot)
    name = robot.name or "the robot"
    warnings.warn(
        f"the gripper's pull-off force ({pull_off:.3g} N) is below {name}'s weight "
        f"({weight:.3g} N) under this gravity: the crawl keeps its centre of pressure over the "
        f"holding grippers (a sideways sway of {scenario.sway * 100:.1f} cm, each foot down "
        f"{scenario.duty_ratio:g} of the cycle; --sway 0 for the paper's crawl)",
        GripwalkWarning,
        stacklevel=4,
    )


def warn_if_the_ground_is_soft(world: World) -> None:
    """A :class:`~gripwalk.errors.GripwalkWarning` when the scenario's gravity presses a
    gripper more than :data:`SINK_LIMIT` into the rock (the paper's ground, K_s = 1000
    N/m, under Earth gravity)."""
    import warnings

    from gripwalk.errors import GripwalkWarning
    from gripwalk.world.gripper_presets import PHYSICAL_GROUND

    free, held = stance_sink(world)
    if max(free, held) <= SINK_LIMIT or math.isinf(max(free, held)):
        return
    which = "a free gripper" if free >= held else "a held gripper"
    warnings.warn(
        f"under this gravity {which} sinks about {max(free, held) * 1000:.1f} mm into the "
        f"rock under its share of the weight: a softer ground than rock; a physical one: "
        f"ground_stiffness {PHYSICAL_GROUND['ground_stiffness']:g} N/m, ground_damping "
        f"{PHYSICAL_GROUND['ground_damping']:g} N s/m, ground_under_grip (the gripper "
        f"presets but the paper's have it: --gripper spine)",
        GripwalkWarning,
        stacklevel=4,
    )


#: A body deeper than this in the rock at t = 0 [m] is refused (the bodies' spring
#: would push it out with 250 N at the default stiffness); one deeper than
#: :data:`BODY_NEAR` is warned of.
BODY_DEPTH_LIMIT, BODY_NEAR = 0.005, 0.001


def refuse_a_body_in_the_rock(world: World) -> None:
    """Raise a ConfigurationError when the stance the walk starts from puts a body of
    the robot (a link's contact sphere, the grippers' own left out) more than
    :data:`BODY_DEPTH_LIMIT` inside the rock; warn beyond :data:`BODY_NEAR`."""
    import warnings

    from gripwalk.errors import GripwalkWarning
    from gripwalk.world.bodies import deepest_sphere

    spheres = world.spheres if world.spheres is not None else robot_spheres(world.robot)
    if not len(spheres):
        return
    depth, name = deepest_sphere(spheres, world.robot.model, world.plan.stance.q, world.terrain)
    if not depth > BODY_NEAR:
        return
    sc = world.scenario
    where = (
        f"the stance puts {name} {1000 * depth:.1f} mm inside the rock at t = 0 (base height "
        f"{sc.base_height:.3f} m, gripper distance {sc.gripper_distance:.3f} m)"
    )
    if depth > BODY_DEPTH_LIMIT:
        raise ConfigurationError(
            f"{where}: raise base_height (--base-height), or give the robot's stance in its "
            f"leg file's [stance]"
        )
    warnings.warn(f"{where}: its contact pushes at once", GripwalkWarning, stacklevel=4)


#: Samples of each swing (its ends included) that the plan's reach is checked at before
#: the run (:func:`refuse_an_unreachable_plan`).
REACH_SAMPLES = 17
#: What to set when the plan asks a leg for a point out of its reach.
REACH_ADVICE = (
    "lower step_height (--step-height) or stride (--stride), or give a stance the legs "
    "reach (--base-height, --gripper-distance, or the leg file's [stance])"
)


def refuse_an_unreachable_plan(world: World) -> None:
    """Raise an UnreachableTargetError before the run when the plan asks a leg for a
    point out of its reach, naming the leg, the time and what to set.

    The joint targets are solved at :data:`REACH_SAMPLES` times of each swing (a
    swing's ends are the grippers' stance ends too, where a gripper held on the rock
    is farthest from its hip as the base moves past it), at t = 0 and at the end;
    the run solves every step's and stops at a point this misses, with the same
    message. They are solved in the native kernel where it is built and takes the
    plan (the plan's solves, to rounding), else by the plan; the plan's own solve
    names what is out of reach."""
    import numpy as np

    plan = world.plan
    times = [np.linspace(s.t_start, s.t_end, REACH_SAMPLES) for s in plan.swings]
    times = np.unique(np.concatenate([[0.0, plan.duration], *times]))
    compiled = compiled_plan(plan, world.robot)
    if compiled is not None and compiled.reaches(times):
        return
    try:
        plan.joint_targets(world.robot, times)
    except UnreachableTargetError as exc:
        raise with_reach_advice(exc) from None


def compiled_plan(plan, robot):
    """The plan of ``robot`` in the native kernel (:class:`~gripwalk.engine.native.
    targets.NativePlan`), or None where the kernel is not built (this never compiles
    it) or does not take the plan."""
    from gripwalk.engine import native

    if not native.available():
        return None
    from gripwalk.engine.native.targets import NativePlan

    try:
        return NativePlan.of(plan, robot)
    except native.NativeError:
        return None


def with_reach_advice(exc: UnreachableTargetError) -> UnreachableTargetError:
    """The plan's out-of-reach error with what to set (:data:`REACH_ADVICE`) added,
    unless it says what to set itself (a leg's plane, a four-joint leg's seed)."""
    if exc.advised:
        return exc
    return UnreachableTargetError(f"{exc}; {REACH_ADVICE}")


def warn_if_a_part_drops_the_scenarios_values(world: World, *parts: Any) -> None:
    """A :class:`~gripwalk.errors.GripwalkWarning` for each part given by hand (a
    gripper model, a PD controller or a body-contact law: one of the built-in classes
    or a subclass) whose fields of the built-in class differ from the scenario's: the
    run uses the part's, while the result records the scenario's.
    ``MyPart.from_scenario(sc)`` (or ``sc.part(MyPart)``) makes a part that takes them."""
    import dataclasses
    import warnings

    import numpy as np

    from gripwalk.engine.control import PDController
    from gripwalk.errors import GripwalkWarning
    from gripwalk.world.bodies import BodyContact
    from gripwalk.world.contact import ContactModel

    sc = world.scenario
    fields = {f.name for f in dataclasses.fields(sc)}
    for part in parts:
        # (the fields of the built-in part it is one of, that the scenario has too)
        base = next(
            (b for b in (ContactModel, PDController, BodyContact) if isinstance(part, b)), None
        )
        if base is None:
            continue
        shared = [f.name for f in dataclasses.fields(base) if f.name in fields]
        differ = [
            f"{name} = {getattr(part, name)!r} (scenario: {getattr(sc, name)!r})"
            for name in shared
            if not np.array_equal(
                np.asarray(getattr(part, name), dtype=object),
                np.asarray(getattr(sc, name), dtype=object),
            )
        ]
        if differ:
            kind = type(part).__name__
            warnings.warn(
                f"{kind} given by hand has {', '.join(differ)}: the run uses the part's, "
                f"the result records the scenario's; make it with {kind}.from_scenario(sc) "
                "or sc.part(...) to take the scenario's, or set them in the scenario",
                GripwalkWarning,
                stacklevel=4,
            )
