"""The fastest gait that holds: issue 33's headline targets, one table (``make gaits``).

Comparison II's robot, terrain and gripper (the paper presets, four cycles), the
swing's shape optimised by :func:`gripwalk.studies.gait_optimisation.optimize_gait`
on the training seeds 0-3 and every figure re-simulated on the held-out seeds
10-13, under the presets' ``anchor="foothold"`` and under ``anchor="gripper"``:

1. at T = 2 s (objective ``force_ratio``): every gripper's peak force at least 50 %
   below the spline's on the same seeds;
2. at T = 1 s, where the spline detaches (objective ``max_grip_use``): a walk that
   holds with the peak use of every grip at most 0.8;
3. the fastest safe period (safety factor 0.8) at most 0.55 s: the shape optimised
   at each period of a descending grid until one does not hold; the shortest that
   held on the training and held-out seeds.

Each optimisation: CMA-ES, population 16, budget ``--budget`` shapes (each on the
four training seeds), search seed 0; each optimum is written as a gait file to
``--out`` (``gripwalk simulate --preset comparison-2-T1 --gait out/gaits/...``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

#: The training and held-out terrain seeds.
TRAINING, HELD_OUT = (0, 1, 2, 3), (10, 11, 12, 13)
#: The periods tried for the fastest safe period, in order [s] (the spline's is 1.1 s).
PERIODS = (1.0, 0.9, 0.8, 0.7, 0.6, 0.55)
SAFETY_FACTOR, FORCE_TARGET, PERIOD_TARGET = 0.8, 0.5, 0.55


#: Where each optimum's gait file goes (``--out``).
OUT = Path("out/gaits")


def optimised(scenario, objective: str, budget: int, out: Path = OUT):
    """(the optimum, its held-out score, the spline's held-out score, seconds)."""
    from gripwalk.gait_files import save_gait
    from gripwalk.studies.gait_optimisation import optimize_gait, score_shapes
    from gripwalk.trajectory import SwingShape

    start = time.perf_counter()
    found = optimize_gait(
        scenario, seeds=TRAINING, objective=objective, budget=budget, population=16
    )
    seconds = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    save_gait(out / f"{scenario.anchor}_T{scenario.period:g}_{objective}.toml", found.gait())
    shapes = [found.shape, SwingShape.spline()]
    held, spline = score_shapes(scenario, shapes, HELD_OUT, objective=objective)
    return found, held, spline, seconds


def safe(score) -> bool:
    from gripwalk.studies.gait_optimisation import meets

    return meets(score, score, use_limit=SAFETY_FACTOR)


def rows_of(anchor: str, budget: int, out: Path = OUT) -> list[str]:
    import gripwalk as gw
    from gripwalk.studies.gait_optimisation import meets

    lines = []

    def preset(period: float):
        return gw.Scenario.paper_comparison_2(period=period).replace(anchor=anchor)

    found, held, spline, seconds = optimised(preset(2.0), "force_ratio", budget, out)
    ratios = [
        max(f / g for f, g in zip(a.peak_forces, b.peak_forces, strict=True))
        for a, b in ((found.score, found.spline), (held, spline))
    ]
    ok = meets(found.score, found.spline, True, force_target=FORCE_TARGET) and meets(
        held, spline, True, force_target=FORCE_TARGET
    )
    lines.append(
        f"  {anchor:<8} 1. T = 2 s, largest peak force / spline's    train {ratios[0]:.3f}  "
        f"held-out {ratios[1]:.3f}  (<= {FORCE_TARGET})  {'MET' if ok else 'NOT MET'}  "
        f"[{seconds:.0f} s]"
    )
    at_one = optimised(preset(1.0), "max_grip_use", budget, out)
    found, held, spline, seconds = at_one
    ok = safe(found.score) and safe(held)
    lines.append(
        f"  {anchor:<8} 2. T = 1 s, holds / peak use (spline {max(spline.uses):.2f}, "
        f"{sum(spline.holds)}/4)  train {sum(found.score.holds)}/4 {max(found.score.uses):.3f}  "
        f"held-out {sum(held.holds)}/4 {max(held.uses):.3f}  (<= {SAFETY_FACTOR})  "
        f"{'MET' if ok else 'NOT MET'}  [{seconds:.0f} s]"
    )
    fastest, why = None, ""
    for period in PERIODS:
        if period == 1.0:  # (row 2's)
            found, held, spline, seconds = at_one
        else:
            found, held, spline, seconds = optimised(preset(period), "max_grip_use", budget, out)
        if not (safe(found.score) and safe(held)):
            why = f"T = {period:g} s: {_why(found.score)} (train), {_why(held)} (held-out)"
            break
        fastest = period
    shown = "none of the grid" if fastest is None else f"{fastest:g} s"
    met = fastest is not None and fastest <= PERIOD_TARGET
    lines.append(
        f"  {anchor:<8} 3. fastest safe period (factor {SAFETY_FACTOR}): {shown}  "
        f"(<= {PERIOD_TARGET} s)  {'MET' if met else 'NOT MET'}; first unsafe {why}"
    )
    return lines


def _why(score) -> str:
    if all(score.holds):
        return f"peak use {max(score.uses):.2f}"
    return f"{len(score.holds) - sum(score.holds)}/{len(score.holds)} let go or missed"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=480, help="shapes per optimisation")
    parser.add_argument(
        "--anchor", action="append", default=None, help="foothold, gripper (default: both)"
    )
    parser.add_argument("--out", default=str(OUT), help="the folder of the gait files")
    args = parser.parse_args(argv)
    print(
        f"  issue 33: Comparison II, training seeds {TRAINING}, held-out {HELD_OUT}, "
        f"CMA-ES budget {args.budget}"
    )
    for anchor in args.anchor or ("foothold", "gripper"):
        for line in rows_of(anchor, args.budget, Path(args.out)):
            print(line, flush=True)


if __name__ == "__main__":
    main()
