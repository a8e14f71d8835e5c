"""From a scenario to the world a run needs: robot, terrain, parts, plan (one place).

The library (:func:`gripwalk.simulate`), the command line, the viewer and the
studies all build a run's world here, so a scenario means the same everywhere:

- the robot: ``scenario.urdf`` / ``scenario.robot`` with its leg mapping;
- its stance: the scenario's ``base_height`` and ``gripper_distance`` where it sets
  them, else the robot's nominal stance from its leg mapping (the paper robot's
  8 cm and 19 cm; Solo12's own);
- the terrain: the scenario's terrain file, else seeded fractal, or flat when the
  roughness is 0; the gravity turned into its frame by ``terrain_tilt``;
- the parts, each built from the scenario's fields and validating them: the gripper
  model (:class:`~gripwalk.world.contact.ContactModel`), the controller
  (:class:`~gripwalk.engine.control.PDController`), the gait planner
  (:class:`~gripwalk.plan.crawl.CrawlPlanner`); a user's own part replaces any of them;
- the dynamics (gravity, joint damping, armature) and the walk plan, checked to fit
  on the terrain;
- and back from a result: the scenario it was simulated with, its files found where
  they are now (:func:`result_scenario`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripwalk.engine.assembly_checks import (
    compiled_plan,
    refuse_a_body_in_the_rock,
    refuse_an_unreachable_plan,
    stance_sag,
    warn_if_a_part_drops_the_scenarios_values,
    warn_if_the_ground_is_soft,
    warn_if_the_joints_sag,
    warn_if_the_swing_dips,
    warn_slowdown,
    warn_sway,
    weight_and_pull_off,
    with_reach_advice,
)
from gripwalk.engine.control import PDController
from gripwalk.errors import ConfigurationError, ResultFileError, UnreachableTargetError
from gripwalk.model.dynamics import FloatingDynamics
from gripwalk.model.robot import Robot, load_robot
from gripwalk.plan.crawl import CrawlPlanner, WalkPlan
from gripwalk.plan.gait import CrawlGait
from gripwalk.scenario import PATH_FIELDS, Scenario
from gripwalk.world import terrain as terrain_module
from gripwalk.world.bodies import BodyContact, ContactSpheres, robot_spheres
from gripwalk.world.contact import ContactModel
from gripwalk.world.terrain import Terrain
from gripwalk.world.terrain_files import load_terrain

#: Margin [m] kept between the walk's footprint and the terrain's edges.
TERRAIN_MARGIN = 0.02


def make_robot(scenario: Scenario) -> Robot:
    """The scenario's robot (its URDF or named robot, with its leg mapping)."""
    return load_robot(scenario.urdf, scenario.legs, robot=scenario.robot)


#: What each file of a scenario (:data:`~gripwalk.scenario.PATH_FIELDS`) is, in words,
#: and the command line's flag that gives its new place.
FILE_WORDS = {
    "urdf": ("URDF", "--urdf"),
    "legs": ("leg mapping", "--legs"),
    "terrain": ("terrain file", "--terrain"),
}


def result_scenario(result: Any, source: str | Path | None = None, **moved: Any) -> Scenario:
    """The scenario a result was simulated with, every file it names checked to be
    there, so that its robot and terrain load again from any working directory.

    Args:
        result: a :class:`~gripwalk.analysis.results.SimulationResult` (its ``scenario`` dict;
            a file saved so far holds its files absolute, an older one as typed).
        source: the result's file, named in the error (None: "result").
        **moved: the new place of a file that moved since the run, by its field
            (``urdf=``, ``legs=``, ``terrain=``; None: where the result says).

    Raises:
        ResultFileError: a file the scenario names is not there (the one line names
            the file, what it is, and what to do: put it back, or give its new place
            with the flag of :data:`FILE_WORDS`).
        ConfigurationError: ``moved`` names a field that is not a file, or the
            scenario is not valid.
    """
    from gripwalk.scenario import absolute_paths

    unknown = sorted(set(moved) - set(PATH_FIELDS))
    if unknown:
        raise ConfigurationError(
            f"moved files must be among {', '.join(PATH_FIELDS)}, got {', '.join(unknown)}"
        )
    values = dict(result.scenario)
    values.update({name: str(path) for name, path in moved.items() if path is not None})
    values = absolute_paths(values)
    where = "result" if source is None else f"result file {source}"
    for name in PATH_FIELDS:
        path = values.get(name)
        if isinstance(path, str) and not Path(path).is_file():
            what, flag = FILE_WORDS[name]
            stored = result.scenario.get(name)
            older = (
                f" (stored as {stored!r} by an older gripwalk: taken in the working directory)"
                if moved.get(name) is None and not os.path.isabs(os.path.expanduser(stored))
                else " (moved or deleted since the run)"
            )
            raise ResultFileError(
                f"{where}: its {what} {path} is missing{older}; "
                f"put it back there, or give its new place with {flag} FILE"
            )
    return Scenario.from_dict(values, source=f"{where}'s scenario")


def make_terrain(scenario: Scenario) -> Terrain:
    """The scenario's terrain: its file (``scenario.terrain``, read by
    :func:`~gripwalk.world.terrain_files.load_terrain` with ``terrain_cell``), else the
    seeded fractal, or flat when the roughness is 0 (:func:`_synthetic`)."""
    if scenario.terrain is not None:
        return _terrain_file(scenario.terrain, scenario.terrain_cell)
    return _synthetic(
        scenario.seed,
        scenario.terrain_roughness,
        scenario.terrain_hurst,
        tuple(scenario.terrain_size),
        scenario.terrain_resolution,
    )


@functools.lru_cache(maxsize=4)
def _synthetic(seed, roughness, hurst, size, resolution) -> Terrain:
    """The seeded fractal terrain of these parameters, or flat when the roughness is 0,
    made once per parameters: repeated runs and a sweep's runs on one terrain share it
    (a Terrain is immutable, and the same parameters give the same heights bit for bit)."""
    if roughness == 0.0:
        return Terrain.flat(size=size, resolution=8)
    return Terrain.fractal(
        seed=seed, roughness=roughness, hurst=hurst, size=size, resolution=resolution
    )


def _terrain_file(path: str, cell: float | None) -> Terrain:
    """The terrain of a file, read once per content (a sweep's runs share it; a Terrain
    is immutable): keyed by the resolved path, its size and modification time."""
    file = Path(path)
    try:
        stat = file.stat()
        key = (str(file.resolve()), stat.st_size, stat.st_mtime_ns, cell)
    except OSError:  # missing: load_terrain says so
        return load_terrain(file, cell_size=cell)
    return _cached_terrain(key, path)


@functools.lru_cache(maxsize=8)
def _cached_terrain(key: tuple, path: str) -> Terrain:
    return load_terrain(path, cell_size=key[3])


def make_gait(scenario: Scenario) -> CrawlGait:
    """The scenario's crawl gait (period, duty ratio, stride, step height, cycles,
    sequence)."""
    return scenario.part(CrawlGait)


def stance_of(scenario: Scenario, robot: Robot) -> tuple[float, float]:
    """``(base_height, gripper_distance)`` [m] the walk starts from: the scenario's
    where it sets them, else the robot's nominal stance (its leg mapping's)."""
    base, reach = scenario.part(CrawlPlanner, gait=make_gait(scenario)).stance(robot)
    return float(base), float(reach)


def make_planner(scenario: Scenario, robot: Robot | None = None) -> Any:
    """The scenario's gait planner: the crawl gait with its swing shape (or, with
    ``gait_planner = "free"``, the free gait of :mod:`gripwalk.plan.free_gait` with the
    crawl's timing, to the scenario's goal), from the scenario's stance, or the robot's
    where the scenario leaves it (None) and ``robot`` is given."""
    if scenario.gait_planner == "free":
        from gripwalk.plan.free_gait import FreeGaitPlanner

        # its grasp map and margins in the terrain's frame, with the grips' pull-off limit
        planner = scenario.part(
            FreeGaitPlanner,
            gait=make_gait(scenario),
            goal=scenario.goal,
            gravity=scenario.gravity_terrain,
            holding_force=make_gripper(scenario).limits()[0],
        )
    else:  # a sway the scenario leaves (None) is none here: build_world derives it
        sway = 0.0 if scenario.sway is None else scenario.sway
        planner = scenario.part(
            CrawlPlanner,
            gait=make_gait(scenario),
            sway=sway,
            gravity_terrain=scenario.gravity_terrain,
        )
    if robot is None:
        return planner
    base_height, gripper_distance = planner.stance(robot)
    return dataclasses.replace(planner, base_height=base_height, gripper_distance=gripper_distance)


def make_gripper(scenario: Scenario) -> ContactModel:
    """The scenario's gripper model (Eq. 2, its anchor and detachment rules)."""
    return scenario.part(ContactModel)


def make_controller(scenario: Scenario, robot: Robot | None = None) -> Any:
    """The scenario's controller: its ``controller`` of :data:`CONTROLLERS` (the PD law
    of Eq. 5 by default), made from the scenario with the gains of :func:`gains_of`
    where it leaves them to the robot."""
    if scenario.kp is None or scenario.kd is None:
        robot = robot if robot is not None else make_robot(scenario)
        kp, kd = gains_of(scenario, robot)
        scenario = scenario.replace(kp=kp, kd=kd)
    if scenario.controller == "pd":
        return _pd(scenario, robot)
    from gripwalk import registry

    make = registry.lookup("controller", scenario.controller)  # (a worker loads plugins)
    return make(scenario, robot if robot is not None else make_robot(scenario))


def _pd(scenario: Scenario, robot: Robot | None) -> PDController:
    """The PD law of Eq. (5) with the scenario's gains (and torque limit)."""
    return scenario.part(PDController)


#: The controllers by name (a scenario's ``controller``): ``make(scenario, robot) ->``
#: an object with ``torques(t, angles, rates, angles_desired, rates_desired,
#: gripper_state)`` (:class:`~gripwalk.engine.control.PDController`'s), made from the
#: scenario's values (its gains filled in from the robot where it leaves them);
#: one's own are added by ``gripwalk.register("controller", name, make)``
#: (:mod:`gripwalk.registry`).
CONTROLLERS = {"pd": _pd}


def gains_of(scenario: Scenario, robot: Robot) -> tuple[float, float]:
    """``(kp, kd)`` of the walk: the scenario's where it sets them, else the robot's
    (its leg mapping's ``[gains]``, else :mod:`gripwalk.model.sizing`'s rule)."""
    sizing = getattr(robot, "sizing", None)
    if sizing is None:  # a robot built by hand: the paper's gains
        from gripwalk.model.legs import PAPER_KD, PAPER_KP

        own = (PAPER_KP, PAPER_KD)
    else:
        own = (sizing.kp, sizing.kd)
    kp = own[0] if scenario.kp is None else scenario.kp
    kd = own[1] if scenario.kd is None else scenario.kd
    return float(kp), float(kd)


def sway_of(scenario: Scenario, robot: Robot) -> tuple[Scenario, bool]:
    """The scenario with its crawl's sway settled where it leaves it (None,
    :mod:`gripwalk.plan.sway`), and whether the planner is to find it: none (0) where
    the gripper's pull-off force holds the robot's weight under the scenario's gravity
    (the paper's microgravity, or any robot the grippers carry alone); else the
    planner's (the smallest sway that keeps the centre of pressure over the holding
    grippers), each foot down :data:`~gripwalk.plan.sway.SWAY_DUTY_RATIO` of the cycle
    where the scenario keeps the paper's duty ratio of 0.75. A free gait does not sway,
    nor a robot whose legs reach only their planes (two joints a leg)."""
    if scenario.sway is not None:
        return scenario, False
    weight, pull_off = weight_and_pull_off(scenario, robot)
    planar = any(leg.plane is not None for leg in robot.legs)
    held = weight <= pull_off
    if scenario.gait_planner != "crawl" or held or planar:
        return quietly_replaced(scenario, sway=0.0), False
    from gripwalk.plan.sway import SWAY_DUTY_RATIO

    duty = SWAY_DUTY_RATIO if scenario.duty_ratio == 0.75 else scenario.duty_ratio
    return quietly_replaced(scenario, duty_ratio=duty), True


def paced(
    scenario: Scenario, robot: Robot, terrain: Terrain, planner: Any, plan: Any, own: bool
) -> tuple[Scenario, Any, Any, bool]:
    """The scenario, planner and plan with the crawl's period lengthened by the
    scenario's ``slowdown``, or where it leaves it (None) by the factor of
    :mod:`gripwalk.plan.pace` (``own``: gripwalk's own crawl planner on a robot whose
    stance or gains gripwalk chose, not the paper robot's nor a leg file's with both;
    and a weight that the grippers hold alone, as in the paper's microgravity; else 1;
    the period it gives rounded up to the millisecond); the scenario records the
    period walked and ``slowdown = 1``; and whether gripwalk chose to slow it (a
    one-line warning says so).

    Raises:
        ConfigurationError: a slowdown for a planner without a crawl gait of its own.
        UnreachableTargetError: the plan asks a leg for a point out of its reach.
    """
    factor, chosen, before = scenario.slowdown, False, scenario.period
    period = before * (factor or 1.0)
    if factor is None:
        weight, pull_off = weight_and_pull_off(scenario, robot)
        if own and scenario.gait_planner == "crawl" and weight <= pull_off:
            from gripwalk.plan.pace import planned_pull, slowdown

            compiled = compiled_plan(plan, robot)
            try:
                targets = None if compiled is None else compiled.targets_at
                pull = planned_pull(plan, robot, targets)
            except UnreachableTargetError as exc:
                raise with_reach_advice(exc) from None
            factor = slowdown(pull, pull_off)
            chosen = factor > 1.0
            period = math.ceil(before * factor * 1e3) / 1e3 if chosen else before
    if period == before:
        return quietly_replaced(scenario, slowdown=1.0), planner, plan, False
    gait = getattr(planner, "gait", None)
    try:
        longer = dataclasses.replace(gait, period=gait.period * period / before)
        planner = dataclasses.replace(planner, gait=longer)
    except (TypeError, AttributeError):
        raise ConfigurationError(
            f"slowdown = {period / before:g} lengthens a crawl gait's period, and the planner "
            f"{type(planner).__name__} has no gait of its own to lengthen; set the period "
            "instead, or slowdown = 1"
        ) from None
    scenario = quietly_replaced(scenario, period=planner.gait.period, slowdown=1.0)
    plan = plan_walk(scenario, robot, terrain, planner)
    if chosen:
        warn_slowdown(scenario, robot, before, pull, pull_off)
    return scenario, planner, plan, chosen


def quietly_replaced(scenario: Scenario, **changes: Any) -> Scenario:
    """``scenario.replace(**changes)`` without the warnings of its checks again (they
    were given when the scenario was made; a value gripwalk derives adds none)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return scenario.replace(**changes)


def scenario_dynamics(scenario: Scenario, robot: Robot) -> FloatingDynamics:
    """The robot's dynamics as a scenario runs it: its gravity, and its joint damping
    and armature on the leg joints where the scenario sets them (else the robot's)."""
    return FloatingDynamics(
        robot.model,
        robot.gripper_frame_ids,
        scenario.gravity_terrain,
        scenario.joint_damping,
        scenario.armature,
        robot.joint_v_index,
    )


def walk_footprint(scenario: Scenario, gripper_distance: float) -> tuple[float, ...]:
    """``(x_min, x_max, y_min, y_max)`` [m] the walk needs on the terrain: within
    ``gripper_distance`` [m] of the base, from the start at the origin to ``cycles *
    stride`` ahead along +x, plus :data:`TERRAIN_MARGIN`."""
    reach = gripper_distance + TERRAIN_MARGIN
    return (-reach, scenario.cycles * scenario.stride + reach, -reach, reach)


def check_walk_fits(scenario: Scenario, terrain: Terrain, gripper_distance: float) -> None:
    """Raise a ConfigurationError unless the whole walk (:func:`walk_footprint`) lies
    on the terrain."""
    need = walk_footprint(scenario, gripper_distance)
    x_min, x_max, y_min, y_max = terrain.extent
    outside = need[0] < x_min or need[1] > x_max or need[2] < y_min or need[3] > y_max
    if outside and scenario.terrain is not None:
        raise ConfigurationError(
            f"terrain file {scenario.terrain}: the walk does not fit on it: it needs x in "
            f"[{need[0]:.3f}, {need[1]:.3f}] m and y in [{need[2]:.3f}, {need[3]:.3f}] m (it "
            f"starts at the origin and goes along +x), the terrain covers x in [{x_min:.3f}, "
            f"{x_max:.3f}] m, y in [{y_min:.3f}, {y_max:.3f}] m; walk fewer cycles or map a "
            "larger site"
        )
    if need[0] < x_min or need[1] > x_max or need[2] < y_min or need[3] > y_max:
        raise ConfigurationError(
            f"terrain_size {tuple(scenario.terrain_size)} m is too small for the walk: it needs "
            f"x in [{need[0]:.3f}, {need[1]:.3f}] m and y in [{need[2]:.3f}, {need[3]:.3f}] m, "
            f"the terrain covers x in [{x_min:.3f}, {x_max:.3f}] m, y in [{y_min:.3f}, "
            f"{y_max:.3f}] m (the terrain is centred at x = {terrain_module.CENTER[0]:g} m); "
            "enlarge terrain_size or "
            "walk fewer cycles"
        )


#: A terrain grown to fit the walk (:func:`fit_terrain`) grows by steps of this [m].
TERRAIN_SIZE_STEP = 0.1


def fit_terrain(scenario: Scenario, gripper_distance: float) -> Scenario:
    """``scenario`` with its synthetic terrain grown to fit the walk where it has the
    default ``terrain_size`` and the walk needs more (a larger robot's stance, more
    cycles): a square the walk's footprint (:func:`walk_footprint`) fits on, in steps
    of :data:`TERRAIN_SIZE_STEP`, with the scenario's grid spacing kept (its
    ``terrain_resolution`` raised with it). A terrain file, or a size of one's own, is
    kept as it is (and a walk that does not fit on it is refused)."""
    default = Scenario.__dataclass_fields__["terrain_size"].default
    if scenario.terrain is not None or tuple(scenario.terrain_size) != tuple(default):
        return scenario
    x_min, x_max, y_min, y_max = walk_footprint(scenario, gripper_distance)
    center = terrain_module.CENTER[0]
    half = max(center - x_min, x_max - center, -y_min, y_max)
    size = math.ceil(2.0 * half / TERRAIN_SIZE_STEP - 1e-9) * TERRAIN_SIZE_STEP
    if size <= max(default):
        return scenario
    spacing = default[0] / (scenario.terrain_resolution - 1)
    resolution = math.ceil(size / spacing - 1e-9) + 1
    return scenario.replace(terrain_size=(size, size), terrain_resolution=resolution)


def plan_walk(scenario: Scenario, robot: Robot, terrain: Terrain, planner: Any = None) -> WalkPlan:
    """The scenario's walk plan on ``terrain`` (checked to fit on it), by ``planner``
    (the scenario's crawl planner if None)."""
    planner = planner if planner is not None else make_planner(scenario, robot)
    reach = getattr(planner, "gripper_distance", None)
    check_walk_fits(scenario, terrain, stance_of(scenario, robot)[1] if reach is None else reach)
    return planner.plan(robot, terrain)


def walk_terrain(scenario: Scenario, robot: Robot | None = None) -> Terrain:
    """The terrain a run of ``scenario`` walks on, as :func:`build_world` makes it: the
    synthetic terrain grown to fit the walk (:func:`fit_terrain`), or the file's."""
    robot = robot if robot is not None else make_robot(scenario)
    return make_terrain(fit_terrain(scenario, stance_of(scenario, robot)[1]))


def scene(
    scenario: Scenario, robot: Robot | None = None, terrain: Terrain | None = None
) -> tuple[Robot, Terrain, WalkPlan]:
    """``(robot, terrain, plan)`` of a scenario, as :func:`build_world` makes them (for
    viewers, which need no dynamics)."""
    robot = robot if robot is not None else make_robot(scenario)
    terrain = walk_terrain(scenario, robot) if terrain is None else terrain
    return robot, terrain, plan_walk(scenario, robot, terrain)


@dataclass(frozen=True)
class World:
    """Everything one run needs, built from a scenario (:func:`build_world`).

    Attributes:
        scenario: the scenario, with its stance filled in (:func:`stance_of`).
        robot: the robot.
        terrain: the ground.
        gripper: the gripper model (the force law, anchor and break rules, the
            ground's push; :class:`~gripwalk.world.contact.ContactModel` by default).
        controller: the controller (``torques(t, angles, rates, angles_desired,
            rates_desired, gripper_state)``; :class:`~gripwalk.engine.control.PDController`
            by default).
        planner: the gait planner (``plan(robot, terrain) -> WalkPlan``;
            :class:`~gripwalk.plan.crawl.CrawlPlanner` by default).
        plan: the planned walk.
        dynamics: the robot's dynamics with the scenario's gravity, damping, armature.
        body_contact: the body contact law (:class:`~gripwalk.world.bodies.BodyContact`, or
            one of one's own with its ``forces``), or None when the bodies pass through
            the rock (``scenario.body_contact`` off).
        spheres: the robot's contact spheres (:func:`~gripwalk.world.bodies.robot_spheres`),
            or None without body contact.
        derived: what of the walk gripwalk chose for the robot, neither the scenario
            nor the leg mapping: "stance", "gains" (:mod:`gripwalk.model.sizing`).
        grasp_map: where a touch-down can grasp (a
            :class:`~gripwalk.world.graspability.GraspMap`: elsewhere it misses, "not
            graspable"), or None: anywhere (``scenario.graspability`` off).
    """

    scenario: Scenario
    robot: Robot
    terrain: Terrain
    gripper: Any
    controller: Any
    planner: Any
    plan: WalkPlan
    dynamics: FloatingDynamics
    body_contact: Any = None
    spheres: ContactSpheres | None = None
    grasp_map: Any = None
    derived: tuple[str, ...] = ()


def build_world(
    scenario: Scenario,
    robot: Robot | None = None,
    terrain: Terrain | None = None,
    *,
    gripper: Any = None,
    controller: Any = None,
    planner: Any = None,
    grasp_map: Any = None,
    body_contact: Any = None,
) -> World:
    """The run's world: the given robot, terrain and parts, the scenario's where None.

    The world's scenario is ``scenario`` with the stance it starts from
    (:func:`stance_of`) filled in where ``scenario`` leaves it to the robot. With
    ``scenario.graspability``, its grasp map is ``grasp_map``, else the map the
    planner stepped on (a free gait's), else the default spine gripper's on the
    terrain under the scenario's gravity.
    """
    robot = robot if robot is not None else make_robot(scenario)
    mapping = getattr(robot, "mapping", None)
    derived = tuple(
        name
        for name, chosen in (
            ("stance", scenario.base_height is None and not getattr(mapping, "has_stance", True)),
            (
                "gains",
                scenario.kp is None
                and controller is None
                and mapping is not None
                and mapping.kp is None,
            ),
        )
        if chosen
    )
    # the stance the walk starts from and its gains, recorded in the run's scenario
    base_height, gripper_distance = stance_of(scenario, robot)
    if (scenario.base_height, scenario.gripper_distance) != (base_height, gripper_distance):
        scenario = scenario.replace(base_height=base_height, gripper_distance=gripper_distance)
    if scenario.kp is None or scenario.kd is None:
        kp, kd = gains_of(scenario, robot)
        scenario = scenario.replace(kp=kp, kd=kd)
    if terrain is None:  # (grown to fit the walk at the default size: recorded)
        scenario = fit_terrain(scenario, gripper_distance)
        terrain = make_terrain(scenario)
    swaying, own_planner = False, planner is None
    if planner is None:
        scenario, swaying = sway_of(scenario, robot)
        planner = make_planner(scenario, robot)
        if swaying:  # the planner finds the amplitude
            planner = dataclasses.replace(planner, sway=None)
    plan = plan_walk(scenario, robot, terrain, planner)
    own = own_planner and bool(derived)  # (a robot's walk that gripwalk sizes)
    scenario, planner, plan, slowed = paced(scenario, robot, terrain, planner, plan, own)
    derived += ("period",) if slowed else ()
    if swaying:  # the sway the planner chose, recorded
        scenario = quietly_replaced(scenario, sway=plan.sway)
        warn_sway(scenario, robot)
    if scenario.graspability and grasp_map is None:
        grasp_map = getattr(plan, "grasp_map", None)
        if grasp_map is None:
            from gripwalk.world.graspability import graspability

            grasp_map = graspability(terrain, gravity=scenario.gravity_terrain)
    if body_contact is not None and not scenario.body_contact:
        raise ConfigurationError(
            "body_contact: a body-contact law needs the scenario's body_contact on (its "
            "bodies pass through the rock); set body_contact=True in the scenario"
        )
    law = body_contact if body_contact is not None else scenario.part(BodyContact)
    law = law if scenario.body_contact else None
    world = World(
        scenario=scenario,
        robot=robot,
        terrain=terrain,
        gripper=gripper if gripper is not None else make_gripper(scenario),
        controller=controller if controller is not None else make_controller(scenario, robot),
        planner=planner,
        plan=plan,
        dynamics=scenario_dynamics(scenario, robot),
        body_contact=law,
        spheres=robot_spheres(robot) if scenario.body_contact else None,
        grasp_map=grasp_map if scenario.graspability else None,
        derived=derived,
    )
    refuse_a_body_in_the_rock(world)
    refuse_an_unreachable_plan(world)
    if "gains" in derived and getattr(robot, "sizing", None) is not None:
        world = _stiff_enough(world)
    warn_if_the_joints_sag(world)
    warn_if_the_ground_is_soft(world)
    warn_if_the_swing_dips(world)
    warn_if_a_part_drops_the_scenarios_values(world, gripper, controller, body_contact)
    return world


def _stiff_enough(world: World) -> World:
    """The world with its derived gains (:func:`gripwalk.model.sizing.rule_gains`) raised
    where the stance's weight would make the joints sag more than
    :data:`gripwalk.model.sizing.GRAVITY_SAG`: kp to the weight's torque over it, kd with it
    at the same damping ratio."""
    from gripwalk.model.sizing import GRAVITY_SAG, rule_gains

    sag, _, torque = stance_sag(world)
    if not sag > GRAVITY_SAG:
        return world
    kp, kd = rule_gains(world.robot.sizing.inertia, kp=abs(torque) / GRAVITY_SAG)
    scenario = world.scenario.replace(kp=kp, kd=kd)
    controller = make_controller(scenario, world.robot)
    return dataclasses.replace(world, scenario=scenario, controller=controller)
