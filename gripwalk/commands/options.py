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

#: The flag kinds of :data:`~gripwalk.scenario_fields.FIELDS` read as one value.
_TYPES = {"float": float, "int": int, "str": str}
#: Fields whose flag is written below: the run's name (set after the other changes)
#: and the ground contact (only ``--no-ground-contact``, which ``reproduce`` takes too).
_OWN_FLAG = ("name", "ground_contact")


def scenario_flags(scenario_class: type | None = None) -> dict[str, tuple[type, str, str]]:
    """Every scenario field of one number or word, as ``--field-name VALUE``: its kind,
    metavar and help from :data:`~gripwalk.scenario_fields.FIELDS` (a new field there is
    its flag), and for a subclass of the scenario its fields that FIELDS lacks from
    their line in the class docstring: ``{field: (type, metavar, help)}``."""
    from gripwalk.scenario_fields import FIELDS

    flags = {
        name: (_TYPES[info.kind], info.metavar or name.upper(), info.help)
        for name, info in FIELDS.items()
        if info.kind in _TYPES and name not in _OWN_FLAG
    }
    for name, (kind, text) in _undescribed_fields(scenario_class).items():
        if kind in _TYPES:
            unit = text.split("[", 1)[1].split("]", 1)[0] if "[" in text else ""
            metavar = unit.split("/")[0].strip().upper() or name.upper()
            flags[name] = (_TYPES[kind], metavar if metavar.isalpha() else "X", text)
    return flags


def scenario_switches(scenario_class: type | None = None) -> dict[str, str]:
    """Every true-or-false scenario field, as ``--field-name`` / ``--no-field-name``:
    ``{field: help}`` (as :func:`scenario_flags`)."""
    from gripwalk.scenario_fields import FIELDS

    switches = {
        name: info.help
        for name, info in FIELDS.items()
        if info.kind == "bool" and name not in _OWN_FLAG
    }
    for name, (kind, text) in _undescribed_fields(scenario_class).items():
        if kind == "bool":
            switches[name] = text
    return switches


def scenario_lists() -> dict[str, tuple[str, str]]:
    """Every scenario field of several numbers, as ``--field-name A,B,...`` (the gravity:
    numbers or a preset's name): ``{field: (metavar, help)}``."""
    from gripwalk.scenario_fields import FIELDS

    return {
        name: (info.metavar or name.upper(), info.help)
        for name, info in FIELDS.items()
        if info.kind in ("numbers", "gravity")
    }


def _undescribed_fields(scenario_class: type | None) -> dict[str, tuple[str, str]]:
    """A scenario subclass's fields that :data:`~gripwalk.scenario_fields.FIELDS` lacks:
    ``{field: (kind, its line of the class docstring)}``."""
    if scenario_class is None:
        return {}
    from gripwalk.scenario_fields import FIELDS
    from gripwalk.scenario_file import attribute_docs

    docs = attribute_docs(scenario_class)
    out = {}
    for field in fields(scenario_class):
        if field.name not in FIELDS:
            kind = str(field.type).split(" ")[0].split("[")[0]
            out[field.name] = (kind, docs.get(field.name, ""))
    return out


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
    """Flags shared by commands that take a scenario: SCENARIO or ``--preset``, then one
    flag per scenario field, in a group per section of the scenario file
    (:data:`~gripwalk.scenario_fields.SECTIONS`), each with its kind, metavar and help
    from :data:`~gripwalk.scenario_fields.FIELDS`."""
    from gripwalk.scenario_fields import FIELDS, SECTION_TITLES, SECTIONS, preset_choices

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
    flags, switches, lists = scenario_flags(), scenario_switches(), scenario_lists()
    for section, names in SECTIONS.items():
        group = parser.add_argument_group(f"scenario [{section}]", SECTION_TITLES[section])
        if section == "gait":
            group.add_argument(
                "--gait",
                default=None,
                metavar="FILE",
                help="a gait file (gripwalk optimize writes them): its swing shape and "
                "period, before the other flags",
            )
        if section == "gripper":
            group.add_argument(
                "--gripper",
                default=None,
                metavar="NAME",
                help="a gripper preset: paper, climblab, hubrobo-v2.2, hubrobo-v3.2, spine or "
                "one of a --plugin (its holding force and detachment rule, before the other "
                "flags; `gripwalk info --grippers` lists them with their sources)",
            )
        for name in names:
            flag = f"--{name.replace('_', '-')}"
            if name in flags:
                kind, metavar, text = flags[name]
                group.add_argument(
                    flag, dest=name, type=kind, default=None, metavar=metavar, help=text
                )
            elif name in switches:
                group.add_argument(
                    flag,
                    dest=name,
                    action=argparse.BooleanOptionalAction,
                    default=None,
                    help=switches[name],
                )
            elif name in lists:
                metavar, text = lists[name]
                group.add_argument(flag, dest=name, default=None, metavar=metavar, help=text)
            elif name == "ground_contact":
                add_ground_contact_flag(group)
            elif name == "name":
                info = FIELDS["name"]
                group.add_argument("--name", default=None, metavar=info.metavar, help=info.help)


def scenario_from_args(args: argparse.Namespace, default: str = "comparison-1-spline"):
    """Build the scenario a command line asks for: a preset or a TOML file (SCENARIO or
    ``--preset``, else ``default``), changed by the flags; its name says what changed."""
    from gripwalk.errors import ConfigurationError
    from gripwalk.scenario import Scenario
    from gripwalk.scenario_fields import preset_choices, preset_name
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
    for field in scenario_lists():
        text = getattr(args, field)
        if text is None:
            continue
        numbers = numbers_from_text(text)
        if field == "gravity" and numbers is None:
            changes[field] = text.strip()  # a preset name, checked by the scenario
        elif numbers is None:
            flag = f"--{field.replace('_', '-')}"
            raise ConfigurationError(f"{flag} must be numbers separated by commas, got {text!r}")
        else:
            changes[field] = tuple(numbers)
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
