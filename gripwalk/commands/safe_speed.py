"""``gripwalk safe-speed``: the fastest gait that is safe on every terrain seed.

Safe: no gripper detaches or misses its grasp, the robot never floats, it
reaches its goal, and every gripper's peak force stays below the safety factor
times the holding force (:mod:`gripwalk.studies.safe_speed`). The report gives,
for every period tried, which of these failed.

Example::

    gripwalk safe-speed --preset comparison-2 --t-min 1 --t-max 2 --seeds 0,1,2 \\
        --tolerance 0.05 --workers 2 --plot safe_speed.png

Exit code 0 when a safe period was found in [t-min, t-max], 1 when even t-max is
unsafe.
"""

from __future__ import annotations

import argparse

from gripwalk.commands.options import add_base_arguments, base_scenario, execution_options

NAME = "safe-speed"
HELP = (
    "find the shortest gait period (fastest walk) that holds on every seed: no detachment, "
    "no missed grasp, no floating, goal reached, peak force below the limit"
)
ORDER = 45

#: The suffixes of ``--plot`` (formats matplotlib writes without extra packages).
PLOT_FORMATS = (".png", ".pdf", ".svg")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_base_arguments(parser)
    parser.add_argument(
        "--safety-factor",
        type=float,
        default=0.8,
        help="a gripper's peak force must stay below this fraction of the holding force "
        "(default: 0.8)",
    )
    parser.add_argument(
        "--min-margin",
        type=float,
        default=None,
        metavar="A",
        help="also require every run's smallest gravito-inertial acceleration margin to "
        "stay at or above A [m/s^2] (gripwalk.analysis.stability)",
    )
    parser.add_argument(
        "--seeds", default="0,1,2", help="terrain seeds, e.g. 0,1,2 or 0..4 (default: 0,1,2)"
    )
    parser.add_argument("--t-min", type=float, default=0.5, help="shortest period [s] (0.5)")
    parser.add_argument("--t-max", type=float, default=4.0, help="longest period [s] (4)")
    parser.add_argument(
        "--tolerance", type=float, default=0.05, help="bracket width to stop at [s] (0.05)"
    )
    parser.add_argument(
        "--out",
        "-o",
        "--results",  # its former name
        dest="out",
        default=None,
        help="a .csv or .parquet file for the runs (makes the search resumable), as for "
        "`gripwalk sweep --out`",
    )
    parser.add_argument(
        "--plot", default=None, help="save the peak force plot to this file (.png, .pdf, .svg)"
    )


def run(args: argparse.Namespace) -> int:
    from gripwalk.analysis.outputs import check_output
    from gripwalk.commands.options import parse_grid, written
    from gripwalk.errors import ConfigurationError
    from gripwalk.studies.result_store import RESULT_FORMATS

    scenario = base_scenario(args, default="comparison-2-T2")
    try:
        seeds = parse_grid([f"seed={args.seeds}"])["seed"]
    except ConfigurationError:
        raise ConfigurationError(
            f"--seeds must be integers or ranges A..B separated by commas, got {args.seeds!r}"
        ) from None
    if args.out is not None:
        check_output(args.out, tuple(RESULT_FORMATS), "--out", "results table")
    plot = None if args.plot is None else check_output(args.plot, PLOT_FORMATS, "--plot", "plot")
    try:
        found = search(scenario, seeds, args)
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"the finished runs are in {args.out}; run the same command again to resume"
            if args.out is not None
            else "no run was kept (with --out FILE an interrupted search resumes)"
        ) from None
    print(found.format())
    if plot is not None:
        print(written(found.plot, plot, "--plot", "plot"))
    return 0 if found.period is not None else 1


def search(scenario, seeds, args: argparse.Namespace):
    """The search the command line asks for."""
    from gripwalk.studies.safe_speed import fastest_safe_period

    return fastest_safe_period(
        scenario,
        safety_factor=args.safety_factor,
        seeds=seeds,
        t_min=args.t_min,
        t_max=args.t_max,
        tolerance=args.tolerance,
        min_margin=args.min_margin,
        **execution_options(args, args.out),
    )
