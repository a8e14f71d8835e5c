"""``gripwalk info``: the robot model, its nominal stance and the backend that runs it."""

from __future__ import annotations

import argparse

from gripwalk.lazy import lazy_module

np = lazy_module("numpy")  # on first use: `gripwalk --help` loads none of it

NAME = "info"
HELP = "summarise the robot model and its nominal stance"
ORDER = 90


def add_arguments(parser: argparse.ArgumentParser) -> None:

    parser.add_argument(
        "--urdf",
        default=None,
        help="a URDF file (default: the paper's quadruped; not with --robot)",
    )
    parser.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="a robot known by name: paper, solo12 or one of a --plugin (default: paper; "
        "not with --urdf)",
    )
    parser.add_argument(
        "--legs", default=None, metavar="FILE", help="the leg mapping TOML file of --urdf"
    )
    parser.add_argument(
        "--grippers",
        action="store_true",
        help="list the gripper presets (--gripper NAME of simulate, sweep, ...) and their sources",
    )
    parser.add_argument(
        "--parts",
        action="store_true",
        help="list the parts by name (integrators, swings, grippers, robots, controllers): "
        "gripwalk's and those a --plugin registers, with where each comes from",
    )


def run(args: argparse.Namespace) -> int:
    from gripwalk.commands.options import check_robot_flags
    from gripwalk.model.robot import load_robot

    if args.grippers:
        from gripwalk import registry

        for name in registry.names("gripper"):  # (those of plugins too)
            values, source = registry.lookup("gripper", name)
            shown = ", ".join(f"{k} = {v}" for k, v in values.items())
            print(f"{name:14s} {shown}\n{'':14s} {source}")
        return 0
    if args.parts:
        for line in parts_lines():
            print(line)
        return 0
    check_robot_flags(args)
    robot = load_robot(args.urdf, args.legs, robot=args.robot)
    stance = robot.stance()
    print(f"robot        {robot.name}  ({robot.urdf_path})")
    print(
        f"model        nq = {robot.model.nq}, nv = {robot.model.nv}, "
        f"{robot.model.njoints - 2} leg joints, free-flyer root"
    )
    print(f"total mass   {robot.mass:.4f} kg")
    joints = robot.joint_v_index
    damping, armature = robot.model.damping[joints], robot.model.armature[joints]
    print(
        f"joints       viscous damping {_span(damping)} N m s/rad, "
        f"rotor armature {_span(armature)} kg m^2"
    )
    for leg in robot.legs:
        links = " ".join(f"{length:.4f}" for length in leg.ik.lengths)
        angles = np.degrees(stance.q[leg.q_index])
        print(
            f"leg {leg.number}        links {links} m, gripper frame "
            f"{leg.gripper_frame}, nominal angles " + " ".join(f"{a:7.2f}" for a in angles) + " deg"
        )
    base = stance.base_position_world
    print(f"stance       base at z = {base[2]:.3f} m; grippers at")
    for leg, p in zip(robot.legs, stance.gripper_positions_world, strict=True):
        print(
            f"             {leg.number}: ({p[0]: .4f}, {p[1]: .4f}, {p[2]: .4f}) m, "
            f"{np.hypot(*(p[:2] - base[:2])):.4f} m from the base axis"
        )
    sizing = robot.sizing
    print(f"             from the {sizing.stance_source}")
    print(
        f"gains        kp = {sizing.kp:.4g} N m/rad, kd = {sizing.kd:.4g} N m s/rad "
        f"(a scenario's --kp and --kd win), from the {sizing.gains_source}"
    )
    print(f"period       {period_line(robot)}")
    print(f"backend      {backend_line(robot)}")
    for line in parts_lines():
        print(line)
    return 0


def period_line(robot) -> str:
    """The period the command's default walk (Comparison I, the paper's microgravity)
    takes for ``robot``, and where it came from (:mod:`gripwalk.plan.pace`)."""
    import warnings

    from gripwalk.engine.assembly import build_world
    from gripwalk.errors import GripwalkError
    from gripwalk.plan.pace import planned_pull
    from gripwalk.scenario import Scenario

    scenario = Scenario.paper_comparison_1()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            world = build_world(scenario, robot=robot)
    except GripwalkError as exc:
        return f"(the default walk does not build: {str(exc).splitlines()[0]})"
    period, asked = world.scenario.period, scenario.period
    pull = planned_pull(world.plan, robot) * (period / asked) ** 2  # at the asked period
    share = f"{pull:.3g} N, {pull / world.gripper.limits()[0]:.0%} of a grip's pull-off"
    if "period" in world.derived:
        return (
            f"T = {period:.3g} s for the default walk, from the rule of gripwalk.plan.pace: "
            f"its own motion at T = {asked:g} s would pull {share} (--slowdown 1 keeps it)"
        )
    return f"T = {period:g} s for the default walk, the scenario's (its motion pulls {share})"


def parts_lines() -> list[str]:
    """Each kind of part and its names (:mod:`gripwalk.registry`), a plugin's with the
    file or module it came from."""
    from gripwalk import registry

    registry.registered()  # (an installed package's plugins too)
    lines = []
    for kind, spec in registry.KINDS.items():
        shown = []
        for name in registry.names(kind):
            where = registry.origin(kind, name)
            shown.append(name if where == "gripwalk" else f"{name} (from {where})")
        lines.append(f"{kind + 's':12s} {', '.join(shown)}  [{spec.field}]")
    return lines


def backend_line(robot) -> str:
    """Which stepper ``simulate(..., backend="auto")`` runs for ``robot`` with the
    built-in parts and the Euler integrator, and why (never compiles)."""
    from gripwalk.engine import native

    try:
        native.check_model(robot.model)
    except native.NativeError as exc:
        return f"python (the Python loop: {exc})"
    path = native.library_path()
    if path is None:
        return "python (the Python loop: no C++ compiler found for the native kernel)"
    if native.available():
        return f"native (the compiled kernel {path})"
    if path.is_file():
        return f"python (the Python loop: the native kernel {path} does not load)"
    if not native.auto_build():
        return (
            f"python (the Python loop: the native kernel is not built and "
            f"{native.BUILD_ENV}=0; run `{native.BUILD_COMMAND}`)"
        )
    return (
        f"native (the kernel compiles once on the first run, 1-2 minutes, into {path.parent}; "
        f"or now: `{native.BUILD_COMMAND}`)"
    )


def _span(values) -> str:
    """One value, or the range of several."""
    low, high = float(np.min(values)), float(np.max(values))
    return f"{low:g}" if low == high else f"{low:g} to {high:g}"
