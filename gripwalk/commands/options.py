"""The command-line options that several ``gripwalk`` commands share, in one place.

The scenario flags (one per scenario field: ``--period 2``, ``--no-regrasp``, ...), the
preset or TOML file they change, the robot flags, the executor flags of the studies,
``--realtime``, the parsing of ``--grid``, and the line that says where an output went.
Not a command itself (it has no ``NAME``).
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import fields
from pathlib import Path

#: Scenario fields offered as flags (``--period 2`` ...): type, metavar, help.
_FLAGS = {
    "period": (float, "T", "gait period [s]"),
    "duty_ratio": (float, "BETA", "duty ratio, in [0.75, 1)"),
    "stride": (float, "R", "distance per cycle [m]"),
    "step_height": (float, "H", "swing height above the footholds' midpoint [m]"),
    "cycles": (int, "N", "number of gait cycles"),
    "trajectory": (str, "SHAPE", "spline, linear, quintic or a swing of a --plugin"),
    "goal_distance": (float, "M", "goal distance [m] (default: cycles x stride)"),
    "goal_tolerance": (float, "M", "how close to the goal counts as reaching it [m]"),
    "base_height": (float, "M", "initial base height above the ground [m]"),
    "gripper_distance": (float, "M", "initial gripper distance from the base's axis [m]"),
    "kp": (float, "KP", "proportional gain of Eq. (5) [N m/rad]"),
    "kd": (float, "KD", "derivative gain of Eq. (5) [N m s/rad]"),
    "controller": (str, "NAME", "the joints' controller: pd (Eq. 5) or one of a --plugin"),
    "torque_limit": (float, "NM", "joint torque limit [N m]"),
    "joint_damping": (float, "B", "viscous damping of every joint [N m s/rad] (default: URDF)"),
    "armature": (float, "KGM2", "rotor inertia added at every joint [kg m^2] (default: 0)"),
    "stiffness": (float, "KS", "gripper spring stiffness K_s [N/m]"),
    "damping": (float, "DS", "gripper damping D_s [N s/m]"),
    "holding_force": (float, "N", "gripper holding force [N]"),
    "detachment": (
        str,
        "RULE",
        "norm (the paper), pulling, or envelope (--pull-off, --shear, --compression)",
    ),
    "anchor": (str, "RULE", "spring rest point at touch-down: gripper or foothold"),
    "grasp_tolerance": (float, "M", "a touch-down this close to its foothold grasps [m]"),
    "seed": (int, "SEED", "terrain seed"),
    "terrain_roughness": (float, "M", "RMS terrain roughness [m] (0: flat)"),
    "terrain_hurst": (float, "H", "Hurst exponent of the fractal terrain, in (0, 1)"),
    "terrain_resolution": (int, "N", "terrain grid nodes per axis"),
    "terrain": (
        str,
        "FILE",
        "a terrain file: height map (.npy .npz .csv .tif), point cloud (.ply .pcd .xyz) or "
        "mesh (.obj .stl .ply) (default: the seeded fractal)",
    ),
    "terrain_cell": (
        float,
        "M",
        "grid spacing of --terrain [m]: a .npy/.csv map's (required), a cloud's or mesh's "
        "sampling grid (default: its point spacing)",
    ),
    "dt": (float, "S", "time step [s]"),
    "integrator": (str, "NAME", "euler (semi-implicit), rk4 or one of a --plugin"),
    "settle_time": (float, "S", "time simulated after the last cycle [s]"),
    "log_interval": (float, "S", "time between logged samples [s] (0: every step)"),
}

#: Scenario switches offered as --NAME / --no-NAME.
_SWITCHES = {
    "regrasp": "a detached gripper grasps again at its next touch-down (default: no)",
    "stop_on_floating": "end the run when the robot floats (default: no)",
}


#: Scenario fields with flags of their own below (or none: ``name`` is ``--name``).
_SPECIAL = (
    "name",
    "ground_contact",
    "sequence",
    "terrain_size",
    "terrain_tilt",
    "gravity",
    "urdf",
    "robot",
    "legs",
    "swing_shape",
)


def scenario_flags(scenario_class: type | None = None) -> dict[str, tuple[type, str, str]]:
    """Every scenario field of one number or word, as ``--field-name VALUE``: the help
    of :data:`_FLAGS`, else the field's line in the Scenario docstring (so a new
    field of the scenario has its flag without an edit here): ``{field: (type,
    metavar, help)}``."""
    from gripwalk.scenario import Scenario
    from gripwalk.scenario_file import attribute_docs

    scenario_class = scenario_class or Scenario
    flags = dict(_FLAGS)
    docs = attribute_docs(scenario_class)
    kinds = {"float": float, "int": int, "str": str}
    for field in fields(scenario_class):
        kind = kinds.get(str(field.type).split(" ")[0].split("[")[0])
        if field.name in flags or field.name in _SPECIAL or kind is None:
            continue
        text = docs.get(field.name, "")
        unit = text.split("[", 1)[1].split("]", 1)[0] if "[" in text else ""
        metavar = unit.split("/")[0].strip().upper() or field.name.upper()
        flags[field.name] = (kind, metavar if metavar.isalpha() else "X", text)
    return flags


def scenario_switches(scenario_class: type | None = None) -> dict[str, str]:
    """Every true-or-false scenario field, as ``--field-name`` / ``--no-field-name``:
    ``{field: help}``."""
    from gripwalk.scenario import Scenario
    from gripwalk.scenario_file import attribute_docs

    scenario_class = scenario_class or Scenario
    docs = attribute_docs(scenario_class)
    switches = dict(_SWITCHES)
    for field in fields(scenario_class):
        if str(field.type) == "bool" and field.name not in (*switches, *_SPECIAL):
            switches[field.name] = docs.get(field.name, "")
    return switches


def add_ground_contact_flag(parser: argparse.ArgumentParser, why: str = "") -> None:
    """``--no-ground-contact``: ``args.ground_contact`` False when given, else None."""
    parser.add_argument(
        "--no-ground-contact",
        dest="ground_contact",
        action="store_const",
        const=False,
        default=None,
        help=f"let grippers that hold nothing pass through the terrain{why} (default: the "
        "ground pushes them out)",
    )


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags shared by commands that take a scenario."""
    from gripwalk.model.dynamics import GRAVITY_PRESETS
    from gripwalk.scenario import preset_choices

    parser.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help=f"a TOML scenario file, or a preset: {preset_choices()}",
    )
    parser.add_argument(
        "--preset",
        default=None,
        metavar="NAME",
        help="a paper preset as the base scenario (instead of SCENARIO), as above",
    )
    parser.add_argument(
        "--name",
        default=None,
        help="the run's name in tables, plots and titles (default: the scenario's, with "
        "the flags that change it)",
    )
    for name, (kind, metavar, text) in scenario_flags().items():
        parser.add_argument(
            f"--{name.replace('_', '-')}",
            dest=name,
            type=kind,
            default=None,
            metavar=metavar,
            help=text,
        )
    add_ground_contact_flag(parser)
    parser.add_argument(
        "--gripper",
        default=None,
        metavar="NAME",
        help="a gripper preset: paper, climblab, hubrobo-v2.2, hubrobo-v3.2, spine or one of "
        "a --plugin (its holding force and detachment rule, before the other flags; "
        "`gripwalk info --grippers` lists them with their sources)",
    )
    for name, text in scenario_switches().items():
        parser.add_argument(
            f"--{name.replace('_', '-')}",
            dest=name,
            action=argparse.BooleanOptionalAction,
            default=None,
            help=text,
        )
    parser.add_argument("--sequence", default=None, help="swing order, e.g. 1,3,4,2")
    parser.add_argument(
        "--gait",
        default=None,
        metavar="FILE",
        help="a gait file (gripwalk optimize writes them): its swing shape and period, "
        "before the other flags",
    )
    parser.add_argument(
        "--swing-shape",
        default=None,
        metavar="P1,...,P13",
        help="the swings' shape of one's own: the 13 numbers of a SwingShape, in the order "
        "of gripwalk.plan.swings.SWING_PARAMETERS (default: the trajectory's)",
    )
    parser.add_argument(
        "--terrain-size", default=None, metavar="LX,LY", help="terrain extent along x, y [m]"
    )
    parser.add_argument(
        "--terrain-tilt",
        default=None,
        metavar="ROLL,PITCH",
        help="tilt of the terrain against the gravity's level frame [deg]: pitch > 0 climbs "
        "along +x, roll > 0 raises +y; 0,90 is a wall (the gravity turns, the walk stays in "
        "the terrain's frame)",
    )
    parser.add_argument(
        "--gravity",
        default=None,
        help=f"a preset ({', '.join(GRAVITY_PRESETS)}) or gx,gy,gz [m/s^2]",
    )
    parser.add_argument(
        "--urdf", default=None, help="a URDF file (default: the paper's robot; not with --robot)"
    )
    parser.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="a robot known by name: paper, solo12 (from example-robot-data) or one of a "
        "--plugin (default: paper; not with --urdf; `gripwalk info --parts` lists them)",
    )
    parser.add_argument(
        "--legs",
        default=None,
        metavar="FILE",
        help="the leg mapping TOML file of --urdf (default: <urdf>.legs.toml or legs.toml "
        "beside it, else the leg{i}_joint1..3 / gripper_{i} naming convention)",
    )


def scenario_from_args(args: argparse.Namespace, default: str = "comparison-1-spline"):
    """Build the scenario a command line asks for: a preset or a TOML file (SCENARIO or
    ``--preset``, else ``default``), changed by the flags; its name says what changed."""
    from gripwalk.errors import ConfigurationError
    from gripwalk.scenario import (
        Scenario,
        preset_choices,
        preset_name,
    )
    from gripwalk.scenario_file import numbers_from_text
    from gripwalk.world.gripper_presets import GRIPPER_FIELDS

    source = args.scenario
    if getattr(args, "preset", None) is not None:
        if source is not None:
            raise ConfigurationError(
                f"give a SCENARIO or --preset, not both (got {source!r} and --preset {args.preset})"
            )
        if preset_name(args.preset) is None:
            raise ConfigurationError(
                f"--preset must be one of {preset_choices()}, got {args.preset!r}"
            )
        source = args.preset
    if source is None:
        base = Scenario.preset(default)
    elif preset_name(source) is not None:
        base = Scenario.preset(source)
    elif source.endswith(".toml") or Path(source).exists():
        base = Scenario.from_toml(source)
    else:
        raise ConfigurationError(
            f"scenario must be a TOML file or a preset ({preset_choices()}), got {source!r}"
        )
    check_robot_flags(args)
    changes = {
        name: getattr(args, name) for name in scenario_flags() if getattr(args, name) is not None
    }
    if getattr(args, "ground_contact", None) is not None:
        changes["ground_contact"] = args.ground_contact
    for name in scenario_switches():
        if getattr(args, name, None) is not None:
            changes[name] = getattr(args, name)
    for flag, field in (
        ("--sequence", "sequence"),
        ("--gravity", "gravity"),
        ("--terrain-size", "terrain_size"),
        ("--terrain-tilt", "terrain_tilt"),
        ("--swing-shape", "swing_shape"),
    ):
        text = getattr(args, field)
        if text is None:
            continue
        numbers = numbers_from_text(text)
        if field == "gravity" and numbers is None:
            changes[field] = text.strip()  # a preset name, checked by the scenario
        elif numbers is None:
            raise ConfigurationError(f"{flag} must be numbers separated by commas, got {text!r}")
        else:
            changes[field] = tuple(numbers)
    for name in ("urdf", "robot", "legs"):
        if getattr(args, name, None) is not None:
            changes[name] = getattr(args, name)
    if getattr(args, "gripper", None) is not None:  # the preset first, the flags on top
        preset = dataclasses.asdict(base.with_gripper(args.gripper))
        changes = {**{name: preset[name] for name in GRIPPER_FIELDS}, **changes}
    if getattr(args, "gait", None) is not None:  # the gait first, the flags on top
        from gripwalk.plan.gait_files import apply_gait, load_gait

        if "swing_shape" in changes:
            raise ConfigurationError(
                "--gait and --swing-shape both give the swings' shape; give one of them"
            )
        source = f"gait file {args.gait}"
        gaited = apply_gait(dataclasses.replace(base, **changes), load_gait(args.gait), source)
        changes = {"swing_shape": gaited.swing_shape, "period": gaited.period, **changes}
    scenario = dataclasses.replace(base, **changes) if changes else base
    if getattr(args, "name", None) is not None:
        scenario = dataclasses.replace(scenario, name=args.name)
    elif scenario != base:
        gait = getattr(args, "gait", None)
        scenario = dataclasses.replace(scenario, name=changed_name(base, scenario, gait))
    # a robot's stance is its leg mapping's unless set (gripwalk.engine.assembly.stance_of)
    return scenario


def check_robot_flags(args: argparse.Namespace) -> None:
    from gripwalk import registry
    from gripwalk.errors import ConfigurationError

    robot, urdf = getattr(args, "robot", None), getattr(args, "urdf", None)
    if robot is not None:
        try:
            registry.check("robot", robot, "--robot")
        except ConfigurationError as exc:
            raise ConfigurationError(f"{exc}; or give a URDF file with --urdf") from None
    if robot is not None and urdf is not None:
        raise ConfigurationError(
            f"--robot and --urdf exclude each other: --robot {robot} is a robot whose URDF "
            f"gripwalk knows, --urdf {urdf} another one; give one of them"
        )


def changed_name(base, scenario, gait: str | None = None) -> str:
    """The base's name and the fields that differ from it: "comparison_1_spline with
    period=2, cycles=1, trajectory=linear"; a swing shape of a gait file is the file's
    name ("comparison_2_T1 with gait gait.toml")."""
    changed = [] if gait is None else [f"gait {Path(gait).name}"]
    for field in dataclasses.fields(scenario):
        old, new = getattr(base, field.name), getattr(scenario, field.name)
        if gait is not None and field.name == "swing_shape":
            continue
        if field.name != "name" and old != new:
            changed.append(f"{field.name}={_shown(field.name, new)}")
    return f"{base.name} with {', '.join(changed)}" if changed else base.name


def _shown(name: str, value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return ",".join(_shown(name, v) for v in value)
    if name in ("urdf", "legs", "terrain") and value is not None:
        return Path(value).name
    return str(value)


def written(write, path, flag: str, what: str) -> str:
    """Write an output checked before the work; the line that says where it went."""
    from gripwalk.analysis.outputs import write_output

    path, note = write_output(write, path, flag)
    return f"{what} written to {path}" + (f" {note}" if note else "")


def add_viewer_arguments(parser: argparse.ArgumentParser) -> None:
    """``--realtime``, shared with ``simulate --viewer``."""
    parser.add_argument(
        "--realtime",
        type=float,
        default=1.0,
        metavar="FACTOR",
        help="real-time factor of the live view (1: real time; 0: as fast as it runs)",
    )


def add_base_arguments(parser: argparse.ArgumentParser) -> None:
    """The base scenario (a file, a preset and flags) and the executor flags."""
    add_scenario_arguments(parser)
    parser.add_argument(
        "--executor",
        choices=("local", "serial", "threads", "processes", "dask"),
        default="local",
        help="where the runs go (default: local, threads of this process for native runs, "
        "else worker processes)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="threads or worker processes (default: the CPUs)",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="a Dask scheduler, e.g. tcp://host:8786 (with --executor dask; "
        "default: a LocalCluster)",
    )
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar (default: on a terminal)",
    )


def base_scenario(args: argparse.Namespace, default: str = "comparison-1-spline"):
    """The base scenario of the command line (``--preset`` or SCENARIO, then flags)."""
    return scenario_from_args(args, default=default)


def parse_grid(items: list[str]) -> dict[str, list]:
    """``["period=1,1.5", "seed=0..3"]`` -> ``{"period": [1.0, 1.5], "seed": [0, 1, 2, 3]}``.

    Values are typed after the scenario field: integers accept ranges ``A..B``
    (inclusive); tuple fields (``sequence``, ``gravity``) separate values with
    ``;`` and components with ``,``; ``none`` is None for optional fields.
    """
    from gripwalk.errors import ConfigurationError
    from gripwalk.scenario import Scenario

    types = {f.name: str(f.type) for f in fields(Scenario)}
    grid: dict[str, list] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key or not text.strip():
            raise ConfigurationError(f"--grid must be FIELD=V1,V2,..., got {item!r}")
        if key not in types:
            raise ConfigurationError(
                f"--grid {item!r}: {key!r} is not a scenario parameter; known: "
                + ", ".join(sorted(types))
            )
        if key in grid:
            raise ConfigurationError(f"--grid {key} given twice")
        grid[key] = _values(key, types[key], text.strip(), item)
    return grid


def _values(key: str, annotation: str, text: str, item: str) -> list:
    from gripwalk.errors import ConfigurationError

    def bad(expected: str) -> ConfigurationError:
        return ConfigurationError(f"--grid {item!r}: {key} values must be {expected}")

    if annotation.startswith("tuple"):
        out = []
        for part in text.split(";"):
            if "," in part:
                try:
                    numbers = [float(x) for x in part.split(",")]
                except ValueError:
                    raise bad("numbers separated by ',' (values by ';')") from None
                out.append(
                    tuple(int(x) for x in numbers) if "int" in annotation else tuple(numbers)
                )
            else:
                out.append(part.strip())
        return out
    values: list = []
    for part in (p.strip() for p in text.split(",")):
        if part.lower() == "none" and "None" in annotation:
            values.append(None)
        elif annotation.startswith("bool"):
            if part.lower() not in ("true", "false"):
                raise bad("true or false")
            values.append(part.lower() == "true")
        elif annotation.startswith("int"):
            try:
                if ".." in part:
                    start, stop = (int(x) for x in part.split(".."))
                    values.extend(range(start, stop + 1))
                else:
                    values.append(int(part))
            except ValueError:
                raise bad("integers or ranges A..B") from None
        elif annotation.startswith("float"):
            try:
                values.append(float(part))
            except ValueError:
                raise bad("numbers") from None
        else:
            values.append(part)
    return values


def execution_options(args: argparse.Namespace, results: str | None = None) -> dict:
    """The keywords of :class:`~gripwalk.studies.sweeps.Execution` that the executor
    flags give (``add_base_arguments``), with ``results`` as the results file."""
    return {
        "executor": args.executor,
        "workers": args.workers,
        "address": args.address,
        "results_path": results,
        "progress": args.progress,
    }
