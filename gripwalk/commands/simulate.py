"""``gripwalk simulate``: one walk, from flags or a TOML scenario file."""

from __future__ import annotations

import argparse

from gripwalk.commands.options import (
    add_scenario_arguments,
    add_viewer_arguments,
    scenario_from_args,
    written,
)
from gripwalk.commands.plot import PLOT_FORMATS, add_plot_arguments, checked_plot_options
from gripwalk.errors import OutputError, PartError, SimulationDivergedError

NAME = "simulate"
HELP = "simulate one walk and write its result file"
ORDER = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_arguments(parser)
    parser.add_argument(
        "--out", "-o", default="result.npz", help="result file (.npz; default: result.npz)"
    )
    parser.add_argument(
        "--plot",
        default=None,
        metavar="FIG",
        help="also draw the run's figure (.png, .svg or .pdf; see `gripwalk plot`)",
    )
    add_plot_arguments(parser, prefix="plot-")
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
        help="the step loop: native (compiled; `python -m gripwalk.engine.native build`), python, "
        "or auto (native when built; default)",
    )


def kept_partial(exc: SimulationDivergedError, out) -> SimulationDivergedError:
    """The failure of a run on the command line, its partial result written to the
    result file: the same error, its line saying where the result went (or why not)."""
    message = str(exc).replace("; the result up to here is in the exception's .result", "")
    if exc.result is not None:
        try:
            message += "; " + written(exc.result.save, out, "--out", "the result up to here is")
        except OutputError as error:
            message += f"; the result up to here was not written: {error}"
    if isinstance(exc, PartError):
        return PartError(message, exc.result, exc.exception)
    return SimulationDivergedError(message, exc.result)


def run(args: argparse.Namespace) -> int:
    from gripwalk.analysis.outputs import check_output
    from gripwalk.engine.simulation import simulate
    from gripwalk.model.robot import load_robot

    scenario = scenario_from_args(args)
    out = check_output(args.out, (".npz",), "--out", "result file")
    plot = None if args.plot is None else check_output(args.plot, PLOT_FORMATS, "--plot", "figure")
    panels, grippers = checked_plot_options(args.plot_panels, args.plot_grippers, "plot-")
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
            try:
                result = simulate(
                    scenario,
                    robot=robot,
                    backend=args.backend,
                    callback=progress.callback,
                    callback_interval=progress.interval or 1.0,
                )
            except SimulationDivergedError as exc:
                raise kept_partial(exc, out) from None
    try:  # the result first: a closed pipe or a failed print must not lose it
        line = written(result.save, out, "--out", "result")
    finally:
        print(result.format_summary(), flush=True)
    print(line)
    if plot is not None:
        from gripwalk.commands.plot import draw

        print(written(lambda p: draw(result, panels, grippers, p), plot, "--plot", "figure"))
    return 0
