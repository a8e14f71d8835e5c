"""A scenario's vocabulary: the sections of its file, each field's unit, allowed values
and command-line flag (:data:`FIELDS`), and the paper presets' names.

One line of :data:`FIELDS` a field: the scenario file's reference table
(``docs/guide/scenario-file.md``), the file's sections (:mod:`gripwalk.scenario_file`)
and the ``gripwalk`` commands' flags (:mod:`gripwalk.commands.options`, grouped by
section) are all made from it, so a new field of the scenario is one line here (and
its section's list). The parser of the command line reads only this module: building
it loads neither numpy nor the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FieldInfo:
    """One field's unit, allowed values and command-line flag.

    Attributes:
        unit: its SI unit ("" for a number without one, or a word).
        low, high: the bounds of a number (None: none on that side).
        open_low, open_high: whether the bound itself is excluded.
        optional: whether None is allowed (and what it means is the field's doc).
        allowed: the allowed values in words, where they are not a range.
        kind: what its flag reads (:data:`FLAG_KINDS`): "float", "int", "str", "bool"
            (``--NAME`` / ``--no-NAME``), "numbers" (comma-separated, a tuple) or
            "gravity" (numbers or a preset's name).
        metavar: the flag's value in its help (``--period T``).
        help: the flag's help line (``gripwalk simulate --help``, docs/cli.md).
    """

    unit: str = ""
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    optional: bool = False
    allowed: str = ""
    kind: str = "float"
    metavar: str = ""
    help: str = ""

    def text(self) -> str:
        """The allowed values in words: "> 0", "[0.75, 1)", "one of ...", "or None"."""
        if self.allowed:
            words = self.allowed
        elif self.low is not None and self.high is not None:
            words = (
                f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}"
                f"{')' if self.open_high else ']'}"
            )
        elif self.low is not None:
            words = f"{'>' if self.open_low else '>='} {self.low:g}"
        elif self.high is not None:
            words = f"{'<' if self.open_high else '<='} {self.high:g}"
        else:
            words = "any"
        return f"{words}, or None" if self.optional else words


#: The paper's presets by name: the one list that every command, file and function
#: takes (:meth:`Scenario.preset`). Underscores and capitals are accepted too
#: ("comparison_2_T1", a preset scenario's own ``name``).
PRESET_NAMES = ("comparison-1-spline", "comparison-1-linear", "comparison-2-T2", "comparison-2-T1")
#: Short names: the first preset of each comparison.
PRESET_ALIASES = {"comparison-1": "comparison-1-spline", "comparison-2": "comparison-2-T2"}


def preset_name(name: str) -> str | None:
    """The canonical preset name that ``name`` spells (None when it names no preset)."""
    if not isinstance(name, str):
        return None
    key = name.strip().lower().replace("_", "-")
    canonical = {n.lower(): n for n in PRESET_NAMES}
    canonical.update({alias: target for alias, target in PRESET_ALIASES.items()})
    return canonical.get(key)


def preset_choices() -> str:
    """The preset names for a message: "comparison-1-spline, ..., comparison-1 (= ...)"."""
    aliases = [f"{alias} (= {target})" for alias, target in PRESET_ALIASES.items()]
    return ", ".join([*PRESET_NAMES, *aliases])


#: What a field's flag can read (:attr:`FieldInfo.kind`).
FLAG_KINDS = ("float", "int", "str", "bool", "numbers", "gravity")

_POSITIVE = {"low": 0.0, "open_low": True}
_NON_NEGATIVE = {"low": 0.0}

#: Each section's fields, in the order of the scenario file.
SECTIONS: dict[str, tuple[str, ...]] = {
    "gait": (
        "period",
        "duty_ratio",
        "stride",
        "step_height",
        "cycles",
        "sequence",
        "trajectory",
        "swing_shape",
        "gait_planner",
        "sway",
        "slowdown",
        "base_height",
        "gripper_distance",
        "goal_distance",
        "goal_tolerance",
    ),
    "robot": ("robot", "urdf", "legs", "joint_damping", "armature"),
    "control": ("controller", "kp", "kd", "torque_limit"),
    "gripper": (
        "stiffness",
        "damping",
        "holding_force",
        "detachment",
        "pull_off",
        "shear",
        "compression",
        "anchor",
        "regrasp",
        "grasp_tolerance",
        "graspability",
    ),
    "ground": (
        "ground_contact",
        "ground_stiffness",
        "ground_damping",
        "ground_under_grip",
        "ground_friction",
    ),
    "bodies": ("body_contact", "body_stiffness", "body_damping", "body_friction"),
    "site": (
        "terrain",
        "terrain_cell",
        "seed",
        "terrain_roughness",
        "terrain_hurst",
        "terrain_size",
        "terrain_resolution",
        "terrain_tilt",
        "gravity",
    ),
    "integration": ("dt", "integrator", "settle_time", "stop_on_floating"),
    "output": ("name", "log_interval"),
}

#: What each section is, for the docs.
SECTION_TITLES = {
    "gait": "the walk: its timing, its swings and its stance",
    "robot": "the robot model and its joints' passive dynamics",
    "control": "the joints' controller",
    "gripper": "the grasp spring, its holding envelope and when a gripper grasps",
    "ground": "the rock's push on a gripper that holds nothing",
    "bodies": "the base's and the links' contact with the rock",
    "site": "the terrain and its gravity",
    "integration": "the time step and its integrator",
    "output": "the run's name and its log",
}

_NAMES = "a name of gripwalk.registry.names({!r})"

#: Each field's unit and allowed values.
FIELDS: dict[str, FieldInfo] = {
    "period": FieldInfo("s", **_POSITIVE, metavar="T", help="gait period [s]"),
    "duty_ratio": FieldInfo(
        "", low=0.75, high=1.0, open_high=True, metavar="BETA", help="duty ratio, in [0.75, 1)"
    ),
    "stride": FieldInfo("m", **_NON_NEGATIVE, metavar="R", help="distance per cycle [m]"),
    "step_height": FieldInfo(
        "m", **_NON_NEGATIVE, metavar="H", help="swing height above the footholds' midpoint [m]"
    ),
    "cycles": FieldInfo(
        "", low=1, allowed="an integer >= 1", kind="int", metavar="N", help="number of gait cycles"
    ),
    "sequence": FieldInfo(
        "",
        allowed="a permutation of 1, 2, 3, 4",
        kind="numbers",
        metavar="ORDER",
        help="swing order, e.g. 1,3,4,2",
    ),
    "trajectory": FieldInfo(
        "",
        allowed=_NAMES.format("swing"),
        kind="str",
        metavar="SHAPE",
        help="spline, linear, quintic or a swing of a --plugin",
    ),
    "swing_shape": FieldInfo(
        "",
        optional=True,
        allowed="the 13 numbers of a SwingShape, within its BOUNDS",
        kind="numbers",
        metavar="P1,...,P13",
        help=(
            "the swings' shape of one's own: the 13 numbers of a SwingShape, in the"
            " order of gripwalk.plan.swings.SWING_PARAMETERS (default: the "
            "trajectory's)"
        ),
    ),
    "gait_planner": FieldInfo(
        "",
        allowed='"crawl" or "free"',
        kind="str",
        metavar="PLANNER",
        help=(
            "crawl (the paper's fixed-stride crawl) or free (each foothold on "
            "graspable rock within reach)"
        ),
    ),
    "sway": FieldInfo(
        "m",
        optional=True,
        **_NON_NEGATIVE,
        metavar="M",
        help=(
            "the crawl's sideways sway that keeps the centre of pressure over the holding"
            " grippers [m]"
            " (0: none; default: where the gripper cannot hold the robot's weight)"
        ),
    ),
    "slowdown": FieldInfo(
        "",
        optional=True,
        low=1.0,
        metavar="F",
        help=(
            "the factor the crawl's period is lengthened by (1: the period as it is; "
            "default: where the grippers alone carry the robot's planned motion's pull)"
        ),
    ),
    "base_height": FieldInfo(
        "m",
        optional=True,
        **_POSITIVE,
        metavar="M",
        help="initial base height above the ground [m]",
    ),
    "gripper_distance": FieldInfo(
        "m",
        optional=True,
        **_POSITIVE,
        metavar="M",
        help="initial gripper distance from the base's axis [m]",
    ),
    "goal_distance": FieldInfo(
        "m",
        optional=True,
        **_NON_NEGATIVE,
        metavar="M",
        help="goal distance [m] (default: cycles x stride)",
    ),
    "goal_tolerance": FieldInfo(
        "m", **_POSITIVE, metavar="M", help="how close to the goal counts as reaching it [m]"
    ),
    "robot": FieldInfo(
        "",
        optional=True,
        allowed=_NAMES.format("robot"),
        kind="str",
        metavar="NAME",
        help=(
            "a robot known by name: paper, solo12 (from example-robot-data) or one "
            "of a --plugin (default: paper; not with --urdf; `gripwalk info "
            "--parts` lists them)"
        ),
    ),
    "urdf": FieldInfo(
        "",
        optional=True,
        allowed="a URDF file",
        kind="str",
        metavar="FILE",
        help="a URDF file (default: the paper's robot; not with --robot)",
    ),
    "legs": FieldInfo(
        "",
        optional=True,
        allowed="a leg mapping TOML file",
        kind="str",
        metavar="FILE",
        help=(
            "the leg mapping TOML file of --urdf (default: <urdf>.legs.toml or "
            "legs.toml beside it, else the leg{i}_joint1..3 / gripper_{i} naming "
            "convention)"
        ),
    ),
    "joint_damping": FieldInfo(
        "N m s/rad",
        optional=True,
        **_NON_NEGATIVE,
        metavar="B",
        help="viscous damping of every joint [N m s/rad] (default: URDF)",
    ),
    "armature": FieldInfo(
        "kg m^2",
        optional=True,
        **_NON_NEGATIVE,
        metavar="KGM2",
        help="rotor inertia added at every joint [kg m^2] (default: 0)",
    ),
    "controller": FieldInfo(
        "",
        allowed=_NAMES.format("controller"),
        kind="str",
        metavar="NAME",
        help="the joints' controller: pd (Eq. 5) or one of a --plugin",
    ),
    "kp": FieldInfo(
        "N m/rad",
        optional=True,
        **_NON_NEGATIVE,
        metavar="KP",
        help="proportional gain of Eq. (5) [N m/rad]",
    ),
    "kd": FieldInfo(
        "N m s/rad",
        optional=True,
        **_NON_NEGATIVE,
        metavar="KD",
        help="derivative gain of Eq. (5) [N m s/rad]",
    ),
    "torque_limit": FieldInfo(
        "N m", optional=True, **_POSITIVE, metavar="NM", help="joint torque limit [N m]"
    ),
    "stiffness": FieldInfo(
        "N/m", **_NON_NEGATIVE, metavar="KS", help="gripper spring stiffness K_s [N/m]"
    ),
    "damping": FieldInfo(
        "N s/m", **_NON_NEGATIVE, metavar="DS", help="gripper damping D_s [N s/m]"
    ),
    "holding_force": FieldInfo("N", **_POSITIVE, metavar="N", help="gripper holding force [N]"),
    "detachment": FieldInfo(
        "",
        allowed='"norm", "pulling" or "envelope"',
        kind="str",
        metavar="RULE",
        help="norm (the paper), pulling, or envelope (--pull-off, --shear, --compression)",
    ),
    "pull_off": FieldInfo(
        "N",
        optional=True,
        **_POSITIVE,
        metavar="N",
        help=(
            "the holding envelope's pull-off limit [N] (detachment envelope; "
            "default: the holding force)"
        ),
    ),
    "shear": FieldInfo(
        "N",
        optional=True,
        **_POSITIVE,
        metavar="N",
        help="the holding envelope's shear limit [N] (default: the holding force)",
    ),
    "compression": FieldInfo(
        "N",
        optional=True,
        **_POSITIVE,
        metavar="N",
        help="the holding envelope's compression limit [N] (default: none)",
    ),
    "anchor": FieldInfo(
        "",
        allowed='"gripper" or "foothold"',
        kind="str",
        metavar="RULE",
        help="spring rest point at touch-down: gripper or foothold",
    ),
    "regrasp": FieldInfo(
        "",
        allowed="true or false",
        kind="bool",
        help="a detached gripper grasps again at its next touch-down (default: no)",
    ),
    "grasp_tolerance": FieldInfo(
        "m", **_POSITIVE, metavar="M", help="a touch-down this close to its foothold grasps [m]"
    ),
    "graspability": FieldInfo(
        "",
        allowed="true or false",
        kind="bool",
        help=(
            "a touch-down grasps only where the rock is graspable for the spine "
            "gripper (default: no: anywhere)"
        ),
    ),
    "ground_contact": FieldInfo(
        "",
        allowed="true or false",
        kind="bool",
        help=(
            "let grippers that hold nothing pass through the terrain (default: the "
            "ground pushes them out)"
        ),
    ),
    "ground_stiffness": FieldInfo(
        "N/m",
        optional=True,
        **_NON_NEGATIVE,
        metavar="KG",
        help=(
            "stiffness of the ground's push on a gripper that holds nothing [N/m] "
            "(default: --stiffness)"
        ),
    ),
    "ground_damping": FieldInfo(
        "N s/m",
        optional=True,
        **_NON_NEGATIVE,
        metavar="DG",
        help="damping of that push [N s/m] (default: --damping)",
    ),
    "ground_under_grip": FieldInfo(
        "",
        allowed="true or false",
        kind="bool",
        help=(
            "the ground also pushes a held gripper pressed below the rock (default:"
            " no, Eq. (2) alone)"
        ),
    ),
    "ground_friction": FieldInfo(
        "",
        **_NON_NEGATIVE,
        metavar="MU",
        help=(
            "friction coefficient of the rock on a gripper it pushes (a free one, or a held"
            " one pressed in with ground_under_grip; 0: frictionless)"
        ),
    ),
    "body_contact": FieldInfo(
        "",
        allowed="true or false",
        kind="bool",
        help="the base and the links are pushed out of the rock, with friction (default: yes)",
    ),
    "body_stiffness": FieldInfo(
        "N/m", **_POSITIVE, metavar="KB", help="stiffness of each body contact sphere [N/m]"
    ),
    "body_damping": FieldInfo(
        "N s/m", **_NON_NEGATIVE, metavar="DB", help="damping of each body contact sphere [N s/m]"
    ),
    "body_friction": FieldInfo(
        "", **_NON_NEGATIVE, metavar="MU", help="friction coefficient of the body contacts"
    ),
    "terrain": FieldInfo(
        "",
        optional=True,
        allowed="a terrain file (height map, cloud, mesh)",
        kind="str",
        metavar="FILE",
        help=(
            "a terrain file: height map (.npy .npz .csv .tif), point cloud (.ply "
            ".pcd .xyz) or mesh (.obj .stl .ply) (default: the seeded fractal)"
        ),
    ),
    "terrain_cell": FieldInfo(
        "m",
        optional=True,
        **_POSITIVE,
        metavar="M",
        help=(
            "grid spacing of --terrain [m]: a .npy/.csv map's (required), a cloud's"
            " or mesh's sampling grid (default: its point spacing)"
        ),
    ),
    "seed": FieldInfo(
        "", low=0, allowed="an integer >= 0", kind="int", metavar="SEED", help="terrain seed"
    ),
    "terrain_roughness": FieldInfo(
        "m", **_NON_NEGATIVE, metavar="M", help="RMS terrain roughness [m] (0: flat)"
    ),
    "terrain_hurst": FieldInfo(
        "",
        low=0.0,
        high=1.0,
        open_low=True,
        open_high=True,
        metavar="H",
        help="Hurst exponent of the fractal terrain, in (0, 1)",
    ),
    "terrain_size": FieldInfo(
        "m",
        allowed="two numbers > 0 (x, y)",
        kind="numbers",
        metavar="LX,LY",
        help="terrain extent along x, y [m]",
    ),
    "terrain_resolution": FieldInfo(
        "",
        low=8,
        allowed="an integer >= 8",
        kind="int",
        metavar="N",
        help="terrain grid nodes per axis",
    ),
    "terrain_tilt": FieldInfo(
        "deg",
        allowed="two numbers (roll, pitch) in [-180, 180]",
        kind="numbers",
        metavar="ROLL,PITCH",
        help=(
            "tilt of the terrain against the gravity's level frame [deg]: pitch > 0"
            " climbs along +x, roll > 0 raises +y; 0,90 is a wall (the gravity "
            "turns, the walk stays in the terrain's frame)"
        ),
    ),
    "gravity": FieldInfo(
        "m/s^2",
        allowed="three finite numbers, or a preset's name",
        kind="gravity",
        metavar="G",
        help="a preset (paper, earth, moon, mars, ceres, ryugu, zero) or gx,gy,gz [m/s^2]",
    ),
    "dt": FieldInfo("s", low=0.0, high=2e-3, open_low=True, metavar="S", help="time step [s]"),
    "integrator": FieldInfo(
        "",
        allowed=_NAMES.format("integrator"),
        kind="str",
        metavar="NAME",
        help="euler (semi-implicit), rk4 or one of a --plugin",
    ),
    "settle_time": FieldInfo(
        "s", **_NON_NEGATIVE, metavar="S", help="time simulated after the last cycle [s]"
    ),
    "stop_on_floating": FieldInfo(
        "",
        allowed="true or false",
        kind="bool",
        help="end the run when the robot floats (default: no)",
    ),
    "name": FieldInfo(
        "",
        allowed="a string",
        kind="str",
        metavar="NAME",
        help=(
            "the run's name in tables, plots and titles (default: the scenario's, "
            "with the flags that change it)"
        ),
    ),
    "log_interval": FieldInfo(
        "s",
        allowed=">= 0 (0: every step)",
        **_NON_NEGATIVE,
        metavar="S",
        help="time between logged samples [s] (0: every step)",
    ),
}

#: Each field's section.
SECTION_OF = {name: section for section, names in SECTIONS.items() for name in names}
