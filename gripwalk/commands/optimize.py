"""``gripwalk optimize``: the swing shape whose walk pulls least on its grippers.

CMA-ES over the swing's shape (:mod:`gripwalk.studies.gait_optimisation`) at the
scenario's period, on the training seeds; the result re-simulated on held-out seeds
the search never saw, against the spline, and written as a gait file that
``gripwalk simulate --gait FILE`` replays. The verdict: the optimised walk holds on
every seed (no detachment, missed grasp or floating; the goal reached) with the
peak use of every grip at most the safety factor (``--objective max_grip_use``), or
with every gripper's peak force at most ``--force-target`` times the spline's
(``--objective force_ratio``).

Example::

    gripwalk optimize --preset comparison-2-T1 --seeds 0..3 --held-out 10..13 \\
        --budget 480 --out gait.toml

Each population's runs go on this process's threads (``--executor local``, the
default), on worker processes (``processes``) or on a Dask cluster (``dask``, at
``--address`` or a ``LocalCluster``), as the sweeps' runs do.

Exit code 0 when the optimised walk holds within the safety factor on every seed
(by ``fastest_period``: at the period found, and that period at most
``--period-target`` when given), 1 when not.
"""

from __future__ import annotations

import argparse

from gripwalk.commands.options import add_base_arguments, scenario_from_args

NAME = "optimize"
HELP = (
    "optimise the swing's shape so that the walk pulls least on its grippers (CMA-ES), "
    "checked on held-out seeds, written as a gait file"
)
ORDER = 46


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_base_arguments(parser)  # (the scenario, and --executor, --workers, --address, --progress)
    parser.add_argument(
        "--seeds", default="0..3", help="training terrain seeds, e.g. 0..3 (default: 0..3)"
    )
    parser.add_argument(
        "--held-out",
        default="10..13",
        metavar="SEEDS",
        help="terrain seeds the search never sees, the result checked on (default: 10..13)",
    )
    parser.add_argument(
        "--objective",
        default="max_grip_use",
        help="max_grip_use (the largest use of any grip; default), force_ratio (the "
        "largest of each gripper's peak force over the spline's) or fastest_period (the "
        "shortest period whose walk is safe on every training seed: the period searched "
        "too, in --period-range)",
    )
    parser.add_argument(
        "--period-target",
        type=float,
        default=None,
        metavar="SECONDS",
        help="with fastest_period: the verdict also asks the period found to be at most this",
    )
    parser.add_argument(
        "--period-range",
        default=None,
        metavar="SHORTEST,LONGEST",
        help="with fastest_period: the periods searched [s] (default: 0.4,2.0; the "
        "scenario's period, where the search starts, inside it)",
    )
    parser.add_argument(
        "--force-target",
        type=float,
        default=0.5,
        help="with force_ratio: each gripper's peak force at most this times the spline's "
        "for the verdict (default: 0.5)",
    )
    parser.add_argument(
        "--budget", type=int, default=480, help="swing shapes evaluated at most (480)"
    )
    parser.add_argument(
        "--population", type=int, default=16, help="CMA-ES's population (default: 16)"
    )
    parser.add_argument(
        "--search-seed", type=int, default=0, help="the search's random seed (default: 0)"
    )
    parser.add_argument(
        "--safety-factor",
        type=float,
        default=0.8,
        help="the peak use of every grip the verdict allows (default: 0.8)",
    )
    parser.add_argument(
        "--start",
        default=None,
        metavar="GAIT",
        help="a gait file whose swing shape the search starts from (default: the spline)",
    )
    parser.add_argument(
        "--checkpoint",
        default=None,
        metavar="FILE",
        help="the search's state after each iteration; an interrupted search resumes from it",
    )
    parser.add_argument(
        "--out", "-o", default="gait.toml", help="the gait file written (default: gait.toml)"
    )
    parser.add_argument(
        "--brief",
        action="store_true",
        help="print one line: the held-out verdict against the spline, and the gait file",
    )


def run(args: argparse.Namespace) -> int:
    import sys
    import time

    from gripwalk.analysis.outputs import check_output
    from gripwalk.commands.options import written
    from gripwalk.errors import ConfigurationError, check_number
    from gripwalk.plan.gait_files import save_gait
    from gripwalk.plan.swings import SwingShape
    from gripwalk.studies.executors import Runner
    from gripwalk.studies.gait_optimisation import optimize_gait
    from gripwalk.studies.shape_scores import meets, score_shapes

    if args.seed is not None:  # (the scenario's terrain seed flag: the seeds say them)
        raise ConfigurationError("give the terrain seeds with --seeds and --held-out, not --seed")
    scenario = scenario_from_args(args, default="comparison-2-T1")
    seeds, held_out = _seeds("--seeds", args.seeds), _seeds("--held-out", args.held_out)
    factor = check_number("--safety-factor", args.safety_factor, minimum=0, strict=True)
    if factor > 1.0:
        raise ConfigurationError(f"--safety-factor must be in (0, 1], got {args.safety_factor!r}")
    target = check_number("--force-target", args.force_target, minimum=0, strict=True)
    period_range = _period_range(args, scenario.period)
    if args.period_target is not None:
        if args.objective != "fastest_period":
            raise ConfigurationError("--period-target is for --objective fastest_period")
        check_number("--period-target", args.period_target, "s", minimum=0, strict=True)
    begin = None
    if args.start is not None:  # (its robot checked; its period is not the search's)
        from gripwalk.plan.gait_files import apply_gait, load_gait

        shaped = apply_gait(scenario, load_gait(args.start), f"--start {args.start}")
        begin = SwingShape.from_vector(shaped.swing_shape)
    out = check_output(args.out, (".toml",), "--out", "gait file")
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    start = time.perf_counter()
    found = optimize_gait(
        scenario,
        seeds=seeds,
        budget=args.budget,
        population=args.population,
        seed=args.search_seed,
        objective=args.objective,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        checkpoint=args.checkpoint,
        progress=progress,
        safety_factor=factor,
        period_range=period_range,
        start=begin,
    )
    seconds = time.perf_counter() - start
    saved = written(lambda path: save_gait(path, found.gait()), out, "--out", "gait file")
    if found.status == "interrupted":
        print(
            f"interrupted after {found.evaluations} shapes: the best so far (worst training "
            f"seed's value {found.score.value:.3f}, the spline's {found.spline.value:.3f}); "
            f"{saved}" + (f"; resume from {args.checkpoint}" if args.checkpoint else "")
        )
        return 1
    shapes = [found.shape, SwingShape.spline()]
    walked = found.scenario  # (by fastest_period: at the period found)
    with Runner(args.executor, args.workers, args.address) as runner:
        optimised, spline = score_shapes(walked, shapes, held_out, args.workers, runner=runner)
    rows = [
        ("training", "spline", found.spline, None),
        ("training", "optimised", found.score, found.spline),
        ("held-out", "spline", spline, None),
        ("held-out", "optimised", optimised, spline),
    ]
    by_force = args.objective == "force_ratio"
    met = [meets(score, base, by_force, factor, target) for _, _, score, base in rows[1::2]]
    if args.objective == "fastest_period" and args.period_target is not None:
        met.append(walked.period <= args.period_target)
    verdict = "MET" if all(met) else "NOT MET"
    if args.brief and args.objective == "fastest_period":
        shortest, longest = period_range
        where = (
            f"the fastest safe walk found is at T = {walked.period:.3f} s"
            if meets(found.score, found.spline, use_limit=factor)
            else f"no walk found safe in ({shortest:g}, {longest:g}) s; the best is at "
            f"T = {walked.period:.3f} s"
        )
        print(
            f"{scenario.name}: {where} "
            f"(from {scenario.period:g} s); on held-out seeds there the optimised swing "
            f"holds on {sum(optimised.holds)}/{len(held_out)} with peak grip use "
            f"{max(optimised.uses):.2f}, the spline on {sum(spline.holds)}/{len(held_out)} "
            f"with {max(spline.uses):.2f}"
            + ("" if args.period_target is None else f"; target T <= {args.period_target:g} s")
            + f": {verdict} ({found.evaluations} shapes, {seconds:.0f} s; {saved})"
        )
        return 0 if all(met) else 1
    if args.brief:
        print(
            f"{scenario.name} (T = {scenario.period:g} s) on held-out seeds: the optimised "
            f"swing holds on {sum(optimised.holds)}/{len(held_out)} with peak grip use "
            f"{max(optimised.uses):.2f}, the spline on {sum(spline.holds)}/{len(held_out)} "
            f"with {max(spline.uses):.2f}: {verdict} ({found.evaluations} shapes, "
            f"{seconds:.0f} s; {saved})"
        )
        return 0 if all(met) else 1
    what = (
        f"and the period (from T = {scenario.period:g} s; found T = {walked.period:.3f} s)"
        if args.objective == "fastest_period"
        else f"(T = {scenario.period:g} s)"
    )
    print(
        f"optimised the swing shape of {scenario.name} {what} by CMA-ES: "
        f"{found.evaluations} shapes in {seconds:.0f} s ({found.status})"
    )
    rule = f"each force <= {target:g} x the spline's" if by_force else f"use <= {factor:g}"
    print(
        f"  {'seeds':<9} {'gait':<10} {'T [s]':>6} {'holds':>5} {'peak use':>8}  "
        f"{'peak force per gripper [N]':<28} verdict (holds, {rule})"
    )
    for which, gait, score, base in rows:
        forces = " ".join(f"{f:6.3f}" for f in score.peak_forces)
        shown = (
            "-"
            if base is None
            else ("MET" if meets(score, base, by_force, factor, target) else "NOT MET")
        )
        print(
            f"  {which:<9} {gait:<10} {score.period or walked.period:>6.3f} "
            f"{sum(score.holds):>3}/{len(score.holds)} {max(score.uses):>8.3f}  "
            f"{forces:<28} {shown}"
        )
    if args.objective == "fastest_period" and args.period_target is not None:
        shown = "MET" if walked.period <= args.period_target else "NOT MET"
        print(
            f"  the period found {walked.period:.3f} s, target <= {args.period_target:g} s: {shown}"
        )
    names = ", ".join(str(s) for s in seeds)
    print(f"  (training seeds {names}; held-out seeds {', '.join(str(s) for s in held_out)})")
    print(saved)
    return 0 if all(met) else 1


def _period_range(args: argparse.Namespace, start: float) -> tuple[float, float]:
    """``--period-range`` checked (only with fastest_period; the default without it)."""
    from gripwalk.errors import ConfigurationError
    from gripwalk.studies.gait_optimisation import check_period_range
    from gripwalk.studies.shape_scores import PERIOD_RANGE

    if args.period_range is None:
        return PERIOD_RANGE
    if args.objective != "fastest_period":
        raise ConfigurationError("--period-range is for --objective fastest_period")
    try:
        values = tuple(float(t) for t in args.period_range.split(","))
    except ValueError:
        values = args.period_range
    return check_period_range(values, start, "--period-range")


def _seeds(flag: str, text: str) -> tuple[int, ...]:
    from gripwalk.commands.options import parse_grid
    from gripwalk.errors import ConfigurationError

    try:
        return tuple(parse_grid([f"seed={text}"])["seed"])
    except ConfigurationError:
        raise ConfigurationError(
            f"{flag} must be integers or ranges A..B separated by commas, got {text!r}"
        ) from None
