"""The checks of a scenario's own fields (those no part owns), and its warnings.

:class:`~gripwalk.scenario.Scenario` hands each part (gait, planner, gripper,
controller, bodies) the fields of its section to check; :func:`check_own_fields`
checks the rest (the goal, the robot's files, the dynamics, the ground, the
integration and the output), one rule and one message per field, and keeps what
the checks made of them (floats, tuples). :func:`warn_if_surely_not_meant` warns of
legal values that make no walk.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

from gripwalk import registry
from gripwalk.errors import (
    ConfigurationError,
    GripwalkWarning,
    check_choice,
    check_flag,
    check_integer,
    check_number,
    check_optional_number,
    require,
)
from gripwalk.model.dynamics import gravity_vector

#: The gait planners a scenario names (``gait_planner``): the crawl and the free gait.
GAIT_PLANNERS = ("crawl", "free")

#: Largest time step [s] accepted. Semi-implicit Euler on the paper robot's stiffest
#: modes (the PD-driven distal joint and the gripper springs) loses stability between
#: 3e-3 and 4e-3 s with ideal joints (``armature=0``, ``joint_damping=0``: the light
#: shank and the spring) and near 1.5e-2 s with its calibrated servo joints (measured,
#: spline walk at T = 2 s); the bound keeps a factor of 1.5 below the former.
MAX_TIME_STEP = 2e-3

#: A run of more steps than this is announced with a warning before it starts (at
#: about 9 us a step natively and 45 us in Python, 10^7 steps are minutes to hours).
MANY_STEPS = 10_000_000


def _count(number: float) -> str:
    """A large count for a message: 82,500,000, or 1.2e+15 beyond a trillion."""
    return f"{number:,.0f}" if number < 1e12 else f"{number:.2g}"


def _set(scenario: Any, name: str, value: Any) -> None:
    object.__setattr__(scenario, name, value)


def check_own_fields(sc: Any) -> None:
    """Check the scenario's fields that no part checks, and keep what the checks made
    of them (``sc`` a :class:`~gripwalk.scenario.Scenario` being made).

    Raises:
        ConfigurationError: a value out of its bounds (the message names the field).
    """
    number, optional = check_number, check_optional_number
    _set(sc, "goal_distance", optional("goal_distance", sc.goal_distance, "m", minimum=0))
    _set(sc, "slowdown", optional("slowdown", sc.slowdown, "", minimum=1))
    _set(
        sc,
        "goal_tolerance",
        number("goal_tolerance", sc.goal_tolerance, "m", minimum=0, strict=True),
    )
    require(
        sc.urdf is None or isinstance(sc.urdf, str),
        f"urdf must be a file path or None, got {sc.urdf!r}",
    )
    if sc.robot is not None:
        try:
            registry.check("robot", sc.robot)
        except ConfigurationError as exc:
            raise ConfigurationError(f"{exc}; or None (the paper's quadruped)") from None
    require(
        sc.legs is None or (isinstance(sc.legs, str) and sc.legs != ""),
        f"legs must be a leg mapping file path or None, got {sc.legs!r}",
    )
    _set(sc, "joint_damping", optional("joint_damping", sc.joint_damping, "N m s/rad", minimum=0))
    _set(sc, "armature", optional("armature", sc.armature, "kg m^2", minimum=0))
    _set(
        sc,
        "grasp_tolerance",
        number("grasp_tolerance", sc.grasp_tolerance, "m", minimum=0, strict=True),
    )
    check_choice("gait_planner", sc.gait_planner, GAIT_PLANNERS)
    _set(sc, "graspability", check_flag("graspability", sc.graspability))
    try:
        gravity = gravity_vector(sc.gravity)
    except OverflowError:
        raise ConfigurationError(
            f"gravity must be a preset name or three finite numbers [m/s^2], got {sc.gravity!r}"
        ) from None
    _set(sc, "gravity", tuple(float(g) for g in gravity))
    _set(sc, "seed", check_integer("seed", sc.seed, minimum=0))
    _set(
        sc,
        "terrain_roughness",
        number("terrain_roughness", sc.terrain_roughness, "m", minimum=0),
    )
    _set(
        sc,
        "terrain_hurst",
        number("terrain_hurst", sc.terrain_hurst, minimum=0, strict=True, below=1),
    )
    _set(sc, "terrain_size", _pair("terrain_size", sc.terrain_size))
    _set(
        sc,
        "terrain_resolution",
        check_integer(
            "terrain_resolution",
            sc.terrain_resolution,
            minimum=8,
            detail=" (grid nodes per axis)",
        ),
    )
    require(
        sc.terrain is None or (isinstance(sc.terrain, str) and sc.terrain.strip() != ""),
        f"terrain must be a terrain file path or None, got {sc.terrain!r}",
    )
    _set(sc, "terrain_cell", optional("terrain_cell", sc.terrain_cell, "m", minimum=0, strict=True))
    _set(sc, "terrain_tilt", _tilt(sc.terrain_tilt))
    _set(sc, "dt", number("dt", sc.dt, "s", minimum=0, strict=True))
    require(
        sc.dt <= MAX_TIME_STEP,
        f"dt must be in (0, {MAX_TIME_STEP:g}] [s] (above that the explicit integration "
        f"of the stiff joint and contact modes is unstable), got {sc.dt!r}",
    )
    registry.check("integrator", sc.integrator)
    registry.check("controller", sc.controller)
    _set(sc, "settle_time", number("settle_time", sc.settle_time, "s", minimum=0))
    _set(sc, "stop_on_floating", check_flag("stop_on_floating", sc.stop_on_floating))
    _set(sc, "body_contact", check_flag("body_contact", sc.body_contact))
    _set(sc, "log_interval", number("log_interval", sc.log_interval, "s", minimum=0))


def warn_if_surely_not_meant(sc: Any) -> None:
    """A :class:`~gripwalk.errors.GripwalkWarning` for a scenario's legal values that make
    no walk (called by ``Scenario.__post_init__``: the warning points at its caller)."""
    notes = []
    if sc.stiffness == 0.0:
        notes.append(
            "stiffness = 0: the grippers hold by their damping alone and the robot "
            "drifts off its footholds"
        )
    if sc.kp == 0.0 and sc.kd == 0.0:
        notes.append("kp = kd = 0: the joints are limp and do not follow the gait")
    seconds = sc.duration + sc.settle_time
    steps = seconds / sc.dt
    if steps > MANY_STEPS:
        # the cause: a time step below the presets', else the walk's length
        presets = type(sc).dt  # the field's default
        cause = f"the presets use dt = {presets:g} s"
        if sc.dt >= presets:
            cause = (
                f"the walk lasts {seconds:.10g} s (cycles = {sc.cycles} of period = "
                f"{sc.period:g} s, settle_time = {sc.settle_time:g} s)"
            )
        notes.append(
            f"dt = {sc.dt:g} s makes {_count(steps)} steps of simulation (more than "
            f"{MANY_STEPS:,}: minutes to hours of computing); {cause}"
        )
    for note in notes:
        warnings.warn(note, GripwalkWarning, stacklevel=4)


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        pair = tuple(float(v) for v in value)
    except (TypeError, ValueError, OverflowError):
        pair = ()
    if len(pair) != 2 or not all(math.isfinite(v) and v > 0 for v in pair):
        raise ConfigurationError(f"{name} must be two finite numbers > 0 [m], got {value!r}")
    return pair


def _tilt(value: Any) -> tuple[float, float]:
    try:
        pair = tuple(float(v) for v in value)
    except (TypeError, ValueError, OverflowError):
        pair = ()
    if len(pair) != 2 or not all(math.isfinite(v) and abs(v) <= 180 for v in pair):
        raise ConfigurationError(
            f"terrain_tilt must be two numbers (roll, pitch) in [-180, 180] [deg], got {value!r}"
        )
    return pair
