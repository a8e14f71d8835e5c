"""``gripwalk monte-carlo``: detachment probability and force statistics over terrain seeds.

Each (trajectory shape, period) pair is walked on every seeded fractal terrain
(:mod:`gripwalk.studies.montecarlo`); the command prints one row per pair: the
runs, the detachment probability with its 95 % Wilson interval and the peak
gripper force's statistics [N].

Example::

    gripwalk monte-carlo --preset comparison-2 --periods 1,1.5,2 \\
        --trajectories spline,linear --seeds 0..19 --workers 2 \\
        --out montecarlo_runs.csv --stats montecarlo.csv --plot montecarlo.png

``--out`` keeps every run (the table of ``gripwalk sweep``: the same command run
again skips the runs already there, so an interrupted study resumes); ``--stats``
writes the statistics.
"""

from __future__ import annotations

import argparse

from gripwalk.commands.options import add_base_arguments, base_scenario, execution_options

NAME = "monte-carlo"
HELP = (
    "walk each trajectory shape and period on many terrain seeds: detachment probability "
    "with its Wilson interval, and the peak gripper force's statistics"
)
ORDER = 42

#: The suffixes of ``--plot`` (formats matplotlib writes without extra packages).
PLOT_FORMATS = (".png", ".pdf", ".svg")
#: The suffixes of ``--stats``.
STATS_FORMATS = (".csv", ".parquet", ".pq")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_base_arguments(parser)
    parser.add_argument(
        "--periods",
        default=None,
        metavar="T1,T2",
        help="gait periods [s], e.g. 1,1.5,2 (default: the scenario's period)",
    )
    parser.add_argument(
        "--trajectories",
        default="spline,linear",
        metavar="SHAPES",
        help="trajectory shapes among spline, linear and quintic (default: spline,linear)",
    )
    parser.add_argument(
        "--seeds", default="0..9", help="terrain seeds, e.g. 0,1,2 or 0..19 (default: 0..9)"
    )
    parser.add_argument(
        "--out",
        "-o",
        default=None,
        help="a .csv or .parquet file for the runs, appended run by run (makes the study "
        "resumable), as for `gripwalk sweep --out`",
    )
    parser.add_argument(
        "--stats",
        default=None,
        help="save the statistics, one row per trajectory and period (.csv or .parquet)",
    )
    parser.add_argument(
        "--plot",
        default=None,
        help="save the detachment probability and peak force plot (.png, .pdf, .svg)",
    )


def run(args: argparse.Namespace) -> int:
    from gripwalk import registry
    from gripwalk.analysis.outputs import check_output
    from gripwalk.commands.options import written
    from gripwalk.errors import ConfigurationError
    from gripwalk.studies.montecarlo import monte_carlo
    from gripwalk.studies.result_store import RESULT_FORMATS

    scenario = base_scenario(args, default="comparison-2")
    seeds = _parsed("--seeds", f"seed={args.seeds}", "integers or ranges A..B")["seed"]
    periods = (
        [scenario.period]
        if args.periods is None
        else _parsed("--periods", f"period={args.periods}", "numbers")["period"]
    )
    if not all(p > 0 for p in periods) or not all(p < float("inf") for p in periods):
        raise ConfigurationError(f"--periods must be finite numbers > 0 [s], got {args.periods!r}")
    shapes = [s.strip() for s in args.trajectories.split(",")]
    known = registry.names("swing")
    if not shapes or any(s not in known for s in shapes):
        raise ConfigurationError(
            f"--trajectories must be among {', '.join(known)} (or swings registered by a "
            f"--plugin) separated by commas, got {args.trajectories!r}"
        )
    if args.out is not None:
        check_output(args.out, tuple(RESULT_FORMATS), "--out", "results table")
    stats_path = (
        None if args.stats is None else check_output(args.stats, STATS_FORMATS, "--stats", "table")
    )
    plot = None if args.plot is None else check_output(args.plot, PLOT_FORMATS, "--plot", "plot")
    try:
        stats = monte_carlo(
            scenario,
            periods=periods,
            trajectories=list(dict.fromkeys(shapes)),
            seeds=seeds,
            **execution_options(args, args.out),
        )
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"the finished runs are in {args.out}; run the same command again to resume"
            if args.out is not None
            else "no run was kept (with --out FILE an interrupted study resumes)"
        ) from None
    print(format_stats(stats))
    errors = int(stats["errors"].sum())
    total = int(stats["runs"].sum()) + errors
    print(
        f"{total} runs on seeds {args.seeds}"
        + (f" ({errors} failed)" if errors else "")
        + (f"; runs in {args.out}" if args.out is not None else "")
    )
    if stats_path is not None:
        print(written(lambda p: _write_table(stats, p), stats_path, "--stats", "statistics"))
    if plot is not None:
        from gripwalk.studies.montecarlo import plot_monte_carlo

        print(written(lambda p: plot_monte_carlo(stats, p), plot, "--plot", "plot"))
    return 0


def _parsed(flag: str, item: str, expected: str) -> dict[str, list]:
    """A list of values parsed as ``--grid`` does; a bad one names ``flag``."""
    from gripwalk.commands.options import parse_grid
    from gripwalk.errors import ConfigurationError

    try:
        return parse_grid([item])
    except ConfigurationError:
        raise ConfigurationError(
            f"{flag} must be {expected} separated by commas, got {item.split('=', 1)[1]!r}"
        ) from None


def _write_table(stats, path) -> None:
    from pathlib import Path

    if Path(path).suffix.lower() == ".csv":
        stats.to_csv(path, index=False)
    else:
        stats.to_parquet(path, index=False)


def format_stats(stats) -> str:
    """The key columns of the statistics as text."""
    columns = [
        "trajectory",
        "period",
        "runs",
        "detach_probability",
        "detach_ci_low",
        "detach_ci_high",
        "peak_force_mean_N",
        "peak_force_max_N",
        "holding_force",
    ]
    shown = stats[[c for c in columns if c in stats.columns]]
    return shown.to_string(index=False, float_format=lambda x: f"{x:.4g}")
