"""``gripwalk simulate``: one walk, from flags or a TOML scenario file."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

NAME = "simulate"
HELP = "simulate one walk and write its result file"
ORDER = 20

#: Scenario fields offered as flags (``--period 2`` ...): type, metavar, help.
_FLAGS = {
    "period": (float, "T", "gait period [s]"),
    "duty_ratio": (float, "BETA", "duty ratio, in [0.75, 1)"),
    "stride": (float, "R", "distance per cycle [m]"),
    "step_height": (float, "H", "swing height above the footholds' midpoint [m]"),
    "cycles": (int, "N", "number of gait cycles"),
    "trajectory": (str, "SHAPE", "spline or linear"),
    "goal_distance": (float, "M", "goal distance [m] (default: cycles x stride)"),
    "goal_tolerance": (float, "M", "how close to the goal counts as reaching it [m]"),
    "base_height": (float, "M", "initial base height above the ground [m]"),
    "gripper_distance": (float, "M", "initial gripper distance from the base's axis [m]"),
    "kp": (float, "KP", "proportional gain of Eq. (5) [N m/rad]"),
    "kd": (float, "KD", "derivative gain of Eq. (5) [N m s/rad]"),
    "torque_limit": (float, "NM", "joint torque limit [N m]"),
    "joint_damping": (float, "B", "viscous damping of every joint [N m s/rad] (default: URDF)"),
    "armature": (float, "KGM2", "rotor inertia added at every joint [kg m^2] (default: 0)"),
    "stiffness": (float, "KS", "gripper spring stiffness K_s [N/m]"),
    "damping": (float, "DS", "gripper damping D_s [N s/m]"),
    "holding_force": (float, "N", "gripper holding force [N]"),
    "detachment": (str, "RULE", "norm (the paper) or pulling"),
    "anchor": (str, "RULE", "spring rest point at touch-down: gripper or foothold"),
    "grasp_tolerance": (float, "M", "a touch-down this close to its foothold grasps [m]"),
    "seed": (int, "SEED", "terrain seed"),
    "terrain_roughness": (float, "M", "RMS terrain roughness [m] (0: flat)"),
    "terrain_hurst": (float, "H", "Hurst exponent of the fractal terrain, in (0, 1)"),
    "terrain_resolution": (int, "N", "terrain grid nodes per axis"),
    "dt": (float, "S", "time step [s]"),
    "integrator": (str, "NAME", "euler (semi-implicit) or rk4"),
    "settle_time": (float, "S", "time simulated after the last cycle [s]"),
    "log_interval": (float, "S", "time between logged samples [s] (0: every step)"),
}


#: Scenario switches offered as --NAME / --no-NAME.
_SWITCHES = {
    "regrasp": "a detached gripper grasps again at its next touch-down (default: no)",
    "stop_on_floating": "end the run when the robot floats (default: no)",
}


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
    from gripwalk.dynamics import GRAVITY_PRESETS
    from gripwalk.legs import ROBOT_NAMES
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
    for name, (kind, metavar, text) in _FLAGS.items():
        parser.add_argument(
            f"--{name.replace('_', '-')}",
            dest=name,
            type=kind,
            default=None,
            metavar=metavar,
            help=text,
        )
    add_ground_contact_flag(parser)
    for name, text in _SWITCHES.items():
        parser.add_argument(
            f"--{name.replace('_', '-')}",
            dest=name,
            action=argparse.BooleanOptionalAction,
            default=None,
            help=text,
        )
    parser.add_argument("--sequence", default=None, help="swing order, e.g. 1,3,4,2")
    parser.add_argument(
        "--terrain-size", default=None, metavar="LX,LY", help="terrain extent along x, y [m]"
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
        help=f"a robot known by name: {', '.join(ROBOT_NAMES)} (default: paper; "
        "solo12 from example-robot-data; not with --urdf)",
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
    from gripwalk.scenario import Scenario, numbers_from_text, preset_choices, preset_name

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
    changes = {name: getattr(args, name) for name in _FLAGS if getattr(args, name) is not None}
    if getattr(args, "ground_contact", None) is not None:
        changes["ground_contact"] = args.ground_contact
    for name in _SWITCHES:
        if getattr(args, name, None) is not None:
            changes[name] = getattr(args, name)
    for flag, field in (
        ("--sequence", "sequence"),
        ("--gravity", "gravity"),
        ("--terrain-size", "terrain_size"),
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
    scenario = dataclasses.replace(base, **changes) if changes else base
    if getattr(args, "name", None) is not None:
        scenario = dataclasses.replace(scenario, name=args.name)
    elif scenario != base:
        scenario = dataclasses.replace(scenario, name=changed_name(base, scenario))
    # a robot's stance is its leg mapping's unless set (gripwalk.world.stance_of)
    return scenario


def check_robot_flags(args: argparse.Namespace) -> None:
    from gripwalk.errors import ConfigurationError
    from gripwalk.legs import ROBOT_NAMES

    robot, urdf = getattr(args, "robot", None), getattr(args, "urdf", None)
    if robot is not None and robot not in ROBOT_NAMES:
        raise ConfigurationError(
            f"--robot must be one of {', '.join(ROBOT_NAMES)}, got {robot!r} (or give a URDF "
            "file with --urdf)"
        )
    if robot is not None and urdf is not None:
        raise ConfigurationError(
            f"--robot and --urdf exclude each other: --robot {robot} is a robot whose URDF "
            f"gripwalk knows, --urdf {urdf} another one; give one of them"
        )


def changed_name(base, scenario) -> str:
    """The base's name and the fields that differ from it: "comparison_1_spline with
    period=2, cycles=1, trajectory=linear"."""
    changed = []
    for field in dataclasses.fields(scenario):
        old, new = getattr(base, field.name), getattr(scenario, field.name)
        if field.name != "name" and old != new:
            changed.append(f"{field.name}={_shown(field.name, new)}")
    return f"{base.name} with {', '.join(changed)}" if changed else base.name


def _shown(name: str, value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return ",".join(_shown(name, v) for v in value)
    if name in ("urdf", "legs") and value is not None:
        return Path(value).name
    return str(value)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gripwalk.commands.view import add_viewer_arguments

    add_scenario_arguments(parser)
    parser.add_argument(
        "--out", "-o", default="result.npz", help="result file (.npz; default: result.npz)"
    )
    parser.add_argument(
        "--viewer",
        action="store_true",
        help="stream the run live to a meshcat viewer on 127.0.0.1 (see `gripwalk view`)",
    )
    add_viewer_arguments(parser)
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show the steps done and an estimate of the time left (default: on a terminal, "
        "once a run has taken 2 s; never in a pipe)",
    )
    parser.add_argument(
        "--backend",
        choices=("auto", "python", "native"),
        default="auto",
        help="the step loop: native (compiled; `python -m gripwalk.native build`), python, "
        "or auto (native when built; default)",
    )


def run(args: argparse.Namespace) -> int:
    from gripwalk.outputs import check_output
    from gripwalk.robot import load_robot
    from gripwalk.simulation import simulate

    scenario = scenario_from_args(args)
    out = check_output(args.out, (".npz",), "--out", "result file")
    robot = load_robot(scenario.urdf, scenario.legs, robot=scenario.robot)
    if args.viewer:
        from gripwalk.viz.live import simulate_live
        from gripwalk.viz.meshcat_viewer import Viewer

        with Viewer(robot) as viewer:
            print(f"meshcat viewer at {viewer.url}", flush=True)
            result, _ = simulate_live(scenario, viewer=viewer, robot=robot, realtime=args.realtime)
    else:
        from gripwalk.progress import run_progress

        with run_progress(scenario, args.progress) as progress:
            result = simulate(
                scenario,
                robot=robot,
                backend=args.backend,
                callback=progress.callback,
                callback_interval=progress.interval or 1.0,
            )
    try:  # the result first: a closed pipe or a failed print must not lose it
        line = written(result.save, out, "--out", "result")
    finally:
        print(result.format_summary(), flush=True)
    print(line)
    return 0


def written(write, path, flag: str, what: str) -> str:
    """Write an output checked before the work; the line that says where it went."""
    from gripwalk.outputs import write_output

    path, note = write_output(write, path, flag)
    return f"{what} written to {path}" + (f" {note}" if note else "")
