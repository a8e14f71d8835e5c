"""`Scenario`: every parameter of one simulation, in SI units, validated.

A scenario is a frozen dataclass: build one from the paper's presets
(:meth:`Scenario.preset`, by the names of
:data:`~gripwalk.scenario_fields.PRESET_NAMES`, the ones every
command takes), change it with :meth:`Scenario.replace`, or read it from a TOML
file whose keys are the field names (or the command line's spellings,
``duty-ratio``)::

    period = 2.0          # [s]
    trajectory = "spline"
    gravity = [0.0, 0.0, -9.81e-4]   # or a preset, "moon", or "0,0,-1.62" as on the command line
    sequence = [1, 3, 4, 2]          # or "1,3,4,2"
    gripper = "spine"                # a gripper preset's values, the file's keys on top

Every bad value raises :class:`~gripwalk.errors.ConfigurationError` naming the
parameter, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from gripwalk import moved
from gripwalk.engine.control import PDController
from gripwalk.errors import (
    ConfigurationError,
    check_choice,
    read_text,
    require,
)
from gripwalk.model.dynamics import GRAVITY_PRESETS
from gripwalk.plan.gait import CrawlGait
from gripwalk.scenario_checks import (
    check_own_fields,
    warn_if_surely_not_meant,
)
from gripwalk.scenario_fields import SECTIONS, preset_choices, preset_name
from gripwalk.scenario_file import coerce_value, flatten, toml_value
from gripwalk.world.bodies import BodyContact
from gripwalk.world.contact import ContactModel
from gripwalk.world.gripper_presets import GRIPPER_FIELDS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The anchor rule of the paper's presets. The paper's text puts the rest point at
#: "the initial position x_c of the gripper when the attachment occurs", while its
#: nomenclature calls x_c the "contact point", and its Comparison II peak (7.54 N at
#: t = 1.5 s, T = 1 s) falls exactly on a touch-down of gripper 3: a jump at
#: touch-down that only an anchor at the planned contact point produces (with the
#: anchor where the gripper is, the force starts from zero at every touch-down).
#: The presets therefore grasp the planned foothold; ``anchor="gripper"`` is the
#: library's default for other scenarios.
PAPER_ANCHOR = "foothold"

#: The paper's Comparisons run with no friction of the rock on a free gripper
#: (``ground_friction=0``): its simulation has no ground under a free gripper at all
#: (gripwalk's push only keeps it out of the rock), and its numbers are reproduced
#: so. With the bodies' friction (0.8, every other scenario's default) the swing feet
#: that brush the rock are held rather than slide: Comparison II's peak at T = 2 s is
#: 1.73 N instead of 2.21 N and at T = 1 s 8.50 N instead of 8.21 N, every outcome
#: the same.
PAPER_GROUND_FRICTION = 0.0

#: The fields that name a file: the URDF, the leg mapping and the terrain file. A
#: result stores them absolute (:func:`absolute_paths`), so that it replays from any
#: working directory.
PATH_FIELDS = ("urdf", "legs", "terrain")


def absolute_paths(values: dict[str, Any]) -> dict[str, Any]:
    """A copy of a scenario's fields (:meth:`Scenario.to_dict`) with each file of
    :data:`PATH_FIELDS` made absolute against the current working directory (``~``
    expanded; symbolic links kept as they are, not followed); None stays None and
    an absolute path is kept as it is."""
    out = dict(values)
    for name in PATH_FIELDS:
        path = out.get(name)
        if isinstance(path, str) and path.strip():
            out[name] = os.path.abspath(os.path.expanduser(path))
    return out


@dataclass(frozen=True)
class Scenario:
    """All parameters of one simulation (SI units).

    Attributes:
        name: a label for tables and plots.
        period: gait period T [s].
        duty_ratio: duty ratio beta, in [0.75, 1) for a crawl.
        stride: distance R travelled per cycle by the base and by each leg [m].
        step_height: height H of the swing's intermediary point [m].
        cycles: number of gait cycles.
        sequence: swing order of the legs (a permutation of 1, 2, 3, 4).
        trajectory: "spline" (the paper's cubic splines), "linear" or "quintic" (a
            minimum-jerk swing), or a swing registered by name
            (:data:`gripwalk.plan.swings.SWING_PATHS`, :mod:`gripwalk.registry`).
        swing_shape: the swings' shape of one's own, instead of the trajectory's (the
            base keeps the trajectory's): the 13 numbers of a
            :class:`gripwalk.plan.swings.SwingShape` (its ``vector``, in the order of
            :data:`gripwalk.plan.swings.SWING_PARAMETERS`), or None.
        gait_planner: "crawl" (the paper's fixed-stride crawl) or "free" (the free
            gait of :mod:`gripwalk.plan.free_gait`: the crawl's timing, each foothold on a
            graspable point of the default spine gripper's grasp map within reach).
        sway: the crawl's sideways sway of the base that keeps the centre of pressure
            over the holding grippers [m] (:mod:`gripwalk.plan.sway`); 0: none (the paper's
            crawl); None: a sway where the robot's weight under the gravity exceeds
            its gripper's pull-off force, each foot down 0.85 of the cycle where the
            duty ratio is the paper's 0.75 (the run's scenario records the amplitude
            and the duty ratio), else none.
        slowdown: the factor (>= 1) by which the crawl's period is lengthened; 1: the
            period as it is; None: on a robot whose stance or gains gripwalk chose, where
            the grippers alone hold its weight and its planned motion pulls more than
            15 % of a grip's pull-off, the factor that brings it there
            (:mod:`gripwalk.plan.pace`), else 1 (the run's scenario records the period
            walked, and 1).
        goal_distance: distance to the goal along x [m]; cycles * stride if None.
        goal_tolerance: how close to the goal counts as reaching it [m].
        urdf: a URDF file; the named ``robot``'s (the paper's quadruped) if None.
        robot: a robot known by name ("paper", "solo12", or one registered:
            :mod:`gripwalk.registry`); the paper's quadruped if None.
        legs: a leg mapping TOML file (see :mod:`gripwalk.model.legs`); if None, the
            named robot's, else the one beside the URDF, else the naming convention.
        base_height: initial base height above the ground [m]; None: the robot's
            nominal one (its leg mapping's; 0.08 m for the paper's quadruped).
        gripper_distance: initial horizontal gripper distance from the CoM projection
            [m]; None: the robot's nominal one (0.19 m for the paper's quadruped).
        kp, kd: PD gains of Eq. (5) [N m/rad], [N m s/rad]; None: the robot's (its
            leg mapping's, 3 and 0.02 for the paper's quadruped, else derived from its
            legs' inertia: :mod:`gripwalk.model.sizing`).
        controller: the joints' controller by name: "pd" (the PD law of Eq. (5) with
            kp and kd) or one registered (:mod:`gripwalk.registry`, made from this
            scenario and the robot).
        torque_limit: joint torque limit [N m], or None for no limit.
        joint_damping: viscous damping of every actuated joint [N m s/rad], a
            passive torque ``-joint_damping * phidot`` beside Eq. (5) (servo back-EMF,
            gear friction); None: the URDF's ``<dynamics damping>`` (zero where it
            has none, as on the paper's quadruped).
        armature: rotor inertia added at every actuated joint [kg m^2] (a geared
            servo's reflected rotor inertia, Pinocchio's ``model.armature``); None:
            the robot model's (zero from a URDF).
        stiffness, damping: K_s [N/m], D_s [N s/m] of Eq. (2).
        holding_force: largest force a gripper holds [N].
        detachment: "norm" (the paper), "pulling" or "envelope" (the holding envelope
            of pull_off, shear and compression; see :mod:`gripwalk.world.contact`).
        regrasp: whether a detached gripper grasps again at its next touch-down.
        anchor: the spring's rest point at a touch-down: "gripper" (where the gripper
            is) or "foothold" (the planned grasp point on the terrain); see
            :class:`~gripwalk.world.contact.ContactModel`.
        ground_contact: whether a gripper that holds nothing (swinging or detached) is
            pushed out of the ground by a one-sided spring-damper (K_s, D_s) along
            the terrain normal (default), or passes through it; see
            :func:`~gripwalk.world.contact.ground_force`.
        pull_off: the holding envelope's pull-off limit [N] (detachment "envelope");
            None: the holding force.
        shear: the holding envelope's shear limit [N]; None: the holding force.
        compression: the holding envelope's compression limit [N]; None: pushing into
            the rock never breaks a grip.
        ground_stiffness: the stiffness of the ground's push on a gripper that holds
            nothing [N/m]; None: the grasp spring's (stiffness).
        ground_damping: the damping of that push [N s/m]; None: the grasp spring's.
        ground_under_grip: whether the ground also pushes a held gripper that is
            pressed below the rock (the rock carries the push and, by its friction,
            shear; the grip the rest); False: Eq. (2) alone, the paper's.
        ground_friction: the Coulomb friction coefficient of the rock on a gripper
            where the ground pushes it (one that holds nothing, and a held one pressed
            into the rock with ground_under_grip; stick and slip, the bodies' law; 0:
            frictionless); under the envelope rule it holds mu times a grip's push of
            its shear.
        body_contact: whether the base and the links are pushed out of the rock, with
            friction, on their URDF collision geometry (:mod:`gripwalk.world.bodies`; the
            default; False: they pass through it).
        body_stiffness: the stiffness of each body contact sphere [N/m].
        body_damping: its damping [N s/m].
        body_friction: the Coulomb friction coefficient of the body contacts.
        grasp_tolerance: a touch-down grasps only with the gripper this close to its
            planned foothold [m]; farther (a floating robot), it closes on nothing.
        graspability: whether a touch-down grasps only where the rock is graspable for
            the default spine gripper (:mod:`gripwalk.world.graspability`, the planner's
            gripper for the free gait); elsewhere it closes on nothing (a "miss", not
            graspable); False: it grasps anywhere (the paper's).
        gravity: gravity vector [m/s^2] (or a preset name when built in Python).
        seed: terrain seed.
        terrain_roughness: RMS height of the fractal terrain [m] (0 for flat).
        terrain_hurst: Hurst exponent of the fractal terrain, in (0, 1).
        terrain_size: terrain extent along x and y [m].
        terrain_resolution: grid nodes per axis.
        terrain: a terrain file (:mod:`gripwalk.world.terrain_files`): a height map (.npy,
            .npz, .csv, .tif), a point cloud (.ply, .pcd, .xyz) or a triangle mesh
            (.obj, .stl, .ply); relative to the working folder (to its own folder in a
            TOML file); None: the seeded fractal of seed, terrain_roughness,
            terrain_hurst, terrain_size and terrain_resolution.
        terrain_cell: the grid spacing of the terrain file [m]: a .npy or .csv height
            map's (required), another height map's instead of its own, the grid a point
            cloud or a mesh is sampled on (None: its mean point spacing or edge length).
        terrain_tilt: (roll, pitch) [deg] of the terrain against the level frame the
            gravity is given in: pitch > 0 makes the walk along +x climb, roll > 0
            raises the +y side; (0, 90) is a wall. The terrain keeps its own frame (the
            walk's) and the gravity turns into it (:attr:`gravity_terrain`).
        dt: time step [s].
        integrator: "euler" (semi-implicit), "rk4", or one registered
            (:mod:`gripwalk.registry`; it runs on the Python stepper).
        settle_time: time simulated after the last cycle [s].
        stop_on_floating: end the run when the robot floats.
        log_interval: time between logged samples [s]; every step if 0.
    """

    name: str = "custom"
    period: float = 4.0
    duty_ratio: float = 0.75
    stride: float = 0.05
    step_height: float = 0.03
    cycles: int = 2
    sequence: tuple[int, ...] = (1, 3, 4, 2)
    trajectory: str = "spline"
    swing_shape: tuple[float, ...] | None = None
    gait_planner: str = "crawl"
    sway: float | None = None
    slowdown: float | None = None
    goal_distance: float | None = None
    goal_tolerance: float = 0.005
    urdf: str | None = None
    robot: str | None = None
    legs: str | None = None
    base_height: float | None = None
    gripper_distance: float | None = None
    kp: float | None = None
    kd: float | None = None
    controller: str = "pd"
    torque_limit: float | None = None
    joint_damping: float | None = None
    armature: float | None = None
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
    body_contact: bool = True
    body_stiffness: float = 5.0e4
    body_damping: float = 50.0
    body_friction: float = 0.8
    grasp_tolerance: float = 0.01
    graspability: bool = False
    gravity: tuple[float, float, float] = field(default=GRAVITY_PRESETS["paper"])
    seed: int = 0
    terrain_roughness: float = 0.01
    terrain_hurst: float = 0.8
    terrain_size: tuple[float, float] = (1.2, 1.2)
    terrain_resolution: int = 128
    terrain: str | None = None
    terrain_cell: float | None = None
    terrain_tilt: tuple[float, float] = (0.0, 0.0)
    dt: float = 2e-4
    integrator: str = "euler"
    settle_time: float = 0.25
    stop_on_floating: bool = False
    log_interval: float = 1e-3

    def __post_init__(self) -> None:
        require(isinstance(self.name, str), f"name must be a string, got {self.name!r}")
        # the parts' parameters: each part checks its own (one rule and one message per
        # parameter); the scenario keeps what they made of them
        from gripwalk.plan.crawl import CrawlPlanner  # (the robot and the IK: not at import)

        gait = self.part(CrawlGait)
        # gains left to the robot (None: gripwalk.model.sizing) stay None
        robots = [name for name in ("kp", "kd") if getattr(self, name) is None]
        for part in (
            gait,
            self.part(CrawlPlanner, gait=gait),
            self.part(ContactModel),
            self.part(PDController, **dict.fromkeys(robots, 0.0)),
            self.part(BodyContact),
        ):
            for name in _part_fields(type(part)):
                object.__setattr__(self, name, getattr(part, name))
        for name in robots:
            object.__setattr__(self, name, None)
        check_own_fields(self)
        warn_if_surely_not_meant(self)

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def with_gripper(self, name: str) -> Scenario:
        """This scenario with a gripper of :data:`~gripwalk.world.gripper_presets.GRIPPER_PRESETS`
        (its holding force, detachment rule, envelope and ground; what it does not set
        back to the defaults)."""
        from gripwalk.world.gripper_presets import gripper_preset

        cleared = {name: _DEFAULTS[name] for name in GRIPPER_FIELDS}
        return self.replace(**{**cleared, **gripper_preset(name)})

    def part(self, part: type, **changes: Any) -> Any:
        """A part (a dataclass: gripwalk's or one's own) built from this scenario's
        fields of the same names, with ``changes`` on top; the part checks them. A new
        parameter of a part is a field of the part and one of the scenario, nothing
        else.

        Raises:
            ConfigurationError: a value the part does not accept (the message names it).
        """
        names = [f.name for f in fields(part) if f.init]
        values = {name: getattr(self, name) for name in names if name in _FIELD_NAMES}
        return part(**{**values, **changes})

    # --- derived quantities -------------------------------------------------------
    @property
    def goal(self) -> float:
        """Distance to the goal along x [m]."""
        return self.cycles * self.stride if self.goal_distance is None else self.goal_distance

    @property
    def gravity_terrain(self) -> tuple[float, float, float]:
        """The gravity vector in the terrain's (the walk's) frame [m/s^2]: ``gravity``
        (given in the level frame) turned by ``terrain_tilt``, ``R^T g`` with ``R =
        Rx(roll) Ry(-pitch)`` the terrain's axes in the level frame. No tilt: ``gravity``."""
        roll, pitch = (math.radians(a) for a in self.terrain_tilt)
        if roll == 0.0 and pitch == 0.0:
            return self.gravity
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        # columns: the terrain's x, y, z axes in the level frame, Rx(roll) @ Ry(-pitch)
        axes = ((cp, -sr * sp, cr * sp), (0.0, cr, sr), (-sp, -sr * cp, cr * cp))
        g = self.gravity
        return tuple(sum(a * b for a, b in zip(axis, g, strict=True)) for axis in axes)

    @property
    def duration(self) -> float:
        """Planned walking time, cycles * period [s]."""
        return self.cycles * self.period

    @property
    def speed(self) -> float:
        """Average walking speed R / T [m/s]."""
        return self.stride / self.period

    # --- construction ---------------------------------------------------------
    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again)."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise ConfigurationError(
                f"unknown scenario parameter {unknown[0]!r}; known: "
                + ", ".join(f.name for f in fields(self))
            )
        return dataclasses.replace(self, **changes)

    def at_period(self, period: float, **changes: Any) -> Scenario:
        """A copy walked at ``period`` [s] as it is (``slowdown = 1``: a study's or a
        gait file's period, not lengthened to what the grippers hold,
        :mod:`gripwalk.plan.pace`), with ``changes``."""
        return self.replace(period=period, slowdown=1.0, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain Python values (lists for tuples), for files."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any], source: str = "scenario") -> Scenario:
        """Build a scenario from plain values, checking keys and types. The key
        ``gripper`` names a gripper preset (:data:`~gripwalk.world.gripper_presets.GRIPPER_PRESETS`,
        or one registered): its values, with the other keys on top.

        Raises:
            ConfigurationError: unknown key or wrong type (the message names the
                key and ``source``) or a value that is not allowed.
        """
        known = {f.name: f for f in fields(cls)}
        kwargs: dict[str, Any] = {}
        values = flatten(dict(values), source)
        gripper = values.pop("gripper", None)
        if gripper is not None:  # a gripper preset: its values, the file's own on top
            try:
                preset = cls().with_gripper(gripper)
            except ConfigurationError as exc:
                raise ConfigurationError(f"{source}: {exc}") from None
            kwargs.update({name: getattr(preset, name) for name in GRIPPER_FIELDS})
        for key, value in values.items():
            if isinstance(key, str) and key.replace("-", "_") in known:
                key = key.replace("-", "_")  # the command line's spelling
            if key not in known:
                raise ConfigurationError(
                    f"{source}: unknown key {key!r}; known keys: " + ", ".join(known)
                )
            kwargs[key] = coerce_value(key, value, cls.__dataclass_fields__[key].type, source)
        try:
            return cls(**kwargs)
        except ConfigurationError as exc:
            raise ConfigurationError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML file: keys are the field names, flat or in their
        sections' tables (:mod:`gripwalk.scenario_file`), mixed as one likes."""
        file = Path(path)
        text = read_text(file, f"scenario file {file}", ConfigurationError)
        try:
            values = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigurationError(f"scenario file {file}: not valid TOML ({exc})") from None
        except (ValueError, RecursionError) as exc:  # a huge integer, arrays nested too deep
            reason = f"{type(exc).__name__}: {str(exc)[:80]}"
            raise ConfigurationError(f"scenario file {file}: not valid TOML ({reason})") from None
        values = flatten(values, source=f"scenario file {file}")
        terrain = values.get("terrain")
        if isinstance(terrain, str) and terrain.strip() and not Path(terrain).is_absolute():
            values["terrain"] = str(file.parent / terrain)  # beside the scenario file
        return cls.from_dict(values, source=f"scenario file {file}")

    def to_toml(self) -> str:
        """The scenario as TOML text, by section
        (:data:`~gripwalk.scenario_fields.SECTIONS`; None fields are left out)."""
        values = self.to_dict()
        listed = {name for names in SECTIONS.values() for name in names}
        # (fields of no section, a subclass's: flat, before the first table)
        flat = {k: v for k, v in values.items() if k not in listed and v is not None}
        lines = [f"{k} = {toml_value(v)}" for k, v in flat.items()]
        lines += [""] if lines else []
        for section, names in SECTIONS.items():
            given = [(n, values[n]) for n in names if values[n] is not None]
            if given:
                lines += [f"[{section}]", *(f"{n} = {toml_value(v)}" for n, v in given), ""]
        return "\n".join(lines)

    def section(self, name: str) -> dict[str, Any]:
        """The fields of one section (:data:`~gripwalk.scenario_fields.SECTIONS`:
        "gait", "robot", "control", "gripper", "ground", "bodies", "site",
        "integration", "output") and their values.

        Raises:
            ConfigurationError: an unknown section (the message lists them).
        """
        check_choice("section", name, tuple(SECTIONS))
        return {field: getattr(self, field) for field in SECTIONS[name]}

    # --- the paper's presets ------------------------------------------------------
    @classmethod
    def preset(cls, name: str) -> Scenario:
        """A paper preset by name (:data:`~gripwalk.scenario_fields.PRESET_NAMES`,
        :data:`~gripwalk.scenario_fields.PRESET_ALIASES`).

        Raises:
            ConfigurationError: not a preset name (the message lists them).
        """
        canonical = preset_name(name)
        if canonical is None:
            raise ConfigurationError(f"preset must be one of {preset_choices()}, got {name!r}")
        study, variant = canonical.split("-")[1:]
        if study == "1":
            return cls.paper_comparison_1(variant)
        return cls.paper_comparison_2(float(variant[1:]))

    @classmethod
    def paper_comparison_1(cls, trajectory: str = "spline", **changes: Any) -> Scenario:
        """Comparison I (paper Section 5.2): trajectory shape, T = 4 s, 2 cycles, goal 10 cm.

        The goal is ``cycles * stride`` (10 cm) unless ``goal_distance`` is given.
        The grippers grasp their planned footholds (``anchor="foothold"``, see
        :data:`PAPER_ANCHOR`), and the rock does not rub a free gripper
        (:data:`PAPER_GROUND_FRICTION`).
        """
        base = cls(
            name=f"comparison_1_{trajectory}",
            period=4.0,
            cycles=2,
            trajectory=trajectory,
            anchor=PAPER_ANCHOR,
            ground_friction=PAPER_GROUND_FRICTION,
        )
        return base.replace(**changes) if changes else base

    @classmethod
    def paper_comparison_2(cls, period: float = 2.0, **changes: Any) -> Scenario:
        """Comparison II (paper Section 5.3): spline, T = 2 s or 1 s, 4 cycles, goal 20 cm.

        The goal is ``cycles * stride`` (20 cm) unless ``goal_distance`` is given.
        The grippers grasp their planned footholds (``anchor="foothold"``, see
        :data:`PAPER_ANCHOR`), and the rock does not rub a free gripper
        (:data:`PAPER_GROUND_FRICTION`).
        """
        label = f"{period:g}" if isinstance(period, (int, float)) else str(period)
        base = cls(
            name=f"comparison_2_T{label}",
            period=period,
            cycles=4,
            trajectory="spline",
            anchor=PAPER_ANCHOR,
            ground_friction=PAPER_GROUND_FRICTION,
        )
        return base.replace(**changes) if changes else base


_FIELD_NAMES = frozenset(f.name for f in fields(Scenario))
_DEFAULTS = {f.name: f.default for f in fields(Scenario)}


@functools.cache
def _part_fields(part: type) -> tuple[str, ...]:
    """The scenario's fields that a part (a dataclass) checks."""
    return tuple(f.name for f in fields(part) if f.init and f.name in _FIELD_NAMES)


def __getattr__(name: str) -> object:
    # the bounds of the checks, in gripwalk.scenario_checks since 0.2 (gripwalk.moved)
    return moved.moved_name(__name__, name)
