"""``gripwalk sweep``: many walks over a grid of parameters, in parallel, resumable.

Example::

    gripwalk sweep --preset comparison-2 --grid period=1,1.5,2 --grid seed=0..2 \\
        --executor processes --workers 2 --out sweep.csv

Each finished run is appended to ``--out`` (.csv or .parquet); the same command
run again skips the runs already there, so an interrupted sweep resumes.
"""

from __future__ import annotations

import argparse
from dataclasses import fields

from gripwalk.commands.simulate import add_scenario_arguments, scenario_from_args

NAME = "sweep"
HELP = "simulate a grid of scenarios (serial, local processes or Dask) into one table"
ORDER = 40


def add_base_arguments(parser: argparse.ArgumentParser) -> None:
    """The base scenario (a file, a preset and flags) and the executor flags."""
    add_scenario_arguments(parser)
    parser.add_argument(
        "--executor",
        choices=("serial", "processes", "dask"),
        default="processes",
        help="where the runs go (default: processes)",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: the CPUs)"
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

    from gripwalk.outputs import check_output
    from gripwalk.studies.sweeps import (
        RESULT_FORMATS,
        ResultStore,
        grid_scenarios,
        run_id,
        sweep,
    )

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
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            results_path=args.out,
            progress=args.progress,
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
    columns = ["run_id", *params, "peak_force", "any_detached", "goal_reached", "status"]
    shown = frame[[c for c in columns if c in frame.columns]]
    text = shown.head(limit).to_string(index=False, float_format=lambda x: f"{x:.4g}")
    if len(frame) > limit:
        text += f"\n... {len(frame) - limit} more rows"
    return text
