"""``gripwalk sweep``: many walks over a grid of parameters, in parallel, resumable.

Example::

    gripwalk sweep --preset comparison-2 --grid period=1,1.5,2 --grid seed=0..2 \\
        --executor processes --workers 2 --out sweep.csv

Each finished run is appended to ``--out`` (.csv or .parquet); the same command
run again skips the runs already there, so an interrupted sweep resumes.
"""

from __future__ import annotations

import argparse

from gripwalk.commands.options import (
    add_base_arguments,
    base_scenario,
    execution_options,
    parse_grid,
)

NAME = "sweep"
HELP = "simulate a grid of scenarios (serial, local threads or processes, or Dask) into one table"
ORDER = 40


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_base_arguments(parser)
    parser.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="FIELD=V1,V2",
        help="a swept parameter and its values (repeat for a cartesian product); "
        "integers take ranges A..B, e.g. --grid period=1,1.5,2 --grid seed=0..9",
    )
    parser.add_argument(
        "--out",
        "-o",
        default="sweep.csv",
        help="results table (.csv or .parquet), appended run by run; runs already "
        "in it are skipped (default: sweep.csv)",
    )


def run(args: argparse.Namespace) -> int:

    from gripwalk.analysis.outputs import check_output
    from gripwalk.studies.result_store import RESULT_FORMATS, ResultStore
    from gripwalk.studies.sweep_grid import grid_scenarios, run_id
    from gripwalk.studies.sweeps import sweep

    base = base_scenario(args)
    grid = parse_grid(args.grid)
    scenarios = grid_scenarios(base, grid)
    check_output(args.out, tuple(RESULT_FORMATS), "--out", "results table")
    done = ResultStore(args.out)
    already = sum(rid in done for rid in {run_id(sc) for sc in scenarios})
    try:
        frame = sweep(
            base,
            grid,
            **execution_options(args, args.out),
        )
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"the finished runs are in {args.out}; run the same command again to resume"
        ) from None
    print(format_table(frame, list(grid)))
    failed = int((frame["status"] != "ok").sum())
    print(
        f"{len(frame)} runs ({len(frame) - already} computed, {already} already in "
        f"{args.out}{f', {failed} failed' if failed else ''}); table in {args.out}"
    )
    return 0


def format_table(frame, params: list[str], limit: int = 40) -> str:
    """The key columns of a sweep table as text (the first ``limit`` rows)."""
    columns = ["run_id", *params, "peak_force_N", "any_detached", "goal_reached", "status"]
    shown = frame[[c for c in columns if c in frame.columns]]
    text = shown.head(limit).to_string(index=False, float_format=lambda x: f"{x:.4g}")
    if len(frame) > limit:
        text += f"\n... {len(frame) - limit} more rows"
    return text
