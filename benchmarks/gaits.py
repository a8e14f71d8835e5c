"""The fastest gait that holds: issue 33's headline targets, one table (``make gaits``).

Comparison II's robot, terrain and gripper (the paper presets, four cycles), the
swing's shape optimised by :func:`gripwalk.studies.gait_optimisation.optimize_gait`
on the training seeds 0-3 and every figure re-simulated on the held-out seeds
10-13, under the presets' ``anchor="foothold"`` and under ``anchor="gripper"``:

1. at T = 2 s (objective ``force_ratio``): every gripper's peak force at least 50 %
   below the spline's on the same seeds;
2. at T = 1 s, where the spline detaches (objective ``max_grip_use``): a walk that
   holds with the peak use of every grip at most 0.8;
3. the fastest safe period (safety factor 0.8) at most 0.55 s (objective
   ``fastest_period``: the shape and the period searched together, from row 2's
   optimum at T = 1 s):
   the shortest period found safe on the training seeds, re-simulated there on the
   held-out seeds.

Then, from those runs and a few more:

- the split of each anchor's gain: how much of the fall of the spline's peak use
  at T = 1 s comes from landing on the foothold (the foothold anchor's spline down
  to the gripper anchor's, whose spring rests where the gripper closes) and how
  much from lower swing and body reactions (the rest);
- the clearance table: the fastest safe period (``fastest_safe_period``, safety
  factor 0.8, held-out seeds) of the spline and of the swing optimised at T = 1 s,
  at step heights H = 1, 2 and 3 cm;
- the joints' authority: the swing optimised at T = 0.55 s with the scenario's PD
  law (kp = 3 N m/rad, kd = 0.02 N m s/rad) and with stiffer joints at the same
  damping ratio (kp x 4 and x 16, kd x 2 and x 4), each gripper's largest miss of
  its foothold against the grasp tolerance.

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
SAFETY_FACTOR, FORCE_TARGET, PERIOD_TARGET = 0.8, 0.5, 0.55


#: Where each optimum's gait file goes (``--out``).
OUT = Path("out/gaits")


def optimised(scenario, objective: str, budget: int, out: Path = OUT, tag: str = "", start=None):
    """(the optimum, its held-out score, the spline's held-out score, seconds); its gait
    file is ``out/<anchor>_T<period>_<objective><tag>.toml``."""
    from gripwalk.plan.gait_files import save_gait
    from gripwalk.plan.swings import SwingShape
    from gripwalk.studies.gait_optimisation import optimize_gait
    from gripwalk.studies.shape_scores import score_shapes

    began = time.perf_counter()
    found = optimize_gait(
        scenario, seeds=TRAINING, objective=objective, budget=budget, population=16, start=start
    )
    seconds = time.perf_counter() - began
    out.mkdir(parents=True, exist_ok=True)
    name = f"{scenario.anchor}_T{scenario.period:g}_{objective}{tag}.toml"
    save_gait(out / name, found.gait())
    shapes = [found.shape, SwingShape.spline()]
    # (by fastest_period, at the period found)
    held, spline = score_shapes(found.scenario, shapes, HELD_OUT, objective=objective)
    return found, held, spline, seconds


def safe(score) -> bool:
    from gripwalk.studies.shape_scores import meets

    return meets(score, score, use_limit=SAFETY_FACTOR)


def preset(period: float, anchor: str = "foothold"):
    import gripwalk as gw

    return gw.Scenario.paper_comparison_2(period=period).replace(anchor=anchor)


def rows_of(anchor: str, budget: int, out: Path = OUT) -> tuple[list[str], tuple]:
    """The three targets' lines under ``anchor``, and T = 1 s's (optimum, held-out
    score, spline's held-out score, seconds)."""
    from gripwalk.studies.shape_scores import meets

    lines = []

    found, held, spline, seconds = optimised(preset(2.0, anchor), "force_ratio", budget, out)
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
    at_one = optimised(preset(1.0, anchor), "max_grip_use", budget, out)
    found, held, spline, seconds = at_one
    ok = safe(found.score) and safe(held)
    lines.append(
        f"  {anchor:<8} 2. T = 1 s, holds / peak use (spline {max(spline.uses):.2f}, "
        f"{sum(spline.holds)}/4)  train {sum(found.score.holds)}/4 {max(found.score.uses):.3f}  "
        f"held-out {sum(held.holds)}/4 {max(held.uses):.3f}  (<= {SAFETY_FACTOR})  "
        f"{'MET' if ok else 'NOT MET'}  [{seconds:.0f} s]"
    )
    # (from row 2's optimum: a walk known to hold at T = 1 s)
    found, held, spline, seconds = optimised(
        preset(1.0, anchor), "fastest_period", budget, out, start=at_one[0].shape
    )
    period = found.scenario.period
    met = safe(found.score) and safe(held) and period <= PERIOD_TARGET
    shown = f"{period:.3f} s" if safe(found.score) else "none safe in (0.4, 2) s"
    lines.append(
        f"  {anchor:<8} 3. fastest safe period (factor {SAFETY_FACTOR}; shape and period "
        f"searched): train {shown} ({_why(found.score)}); held-out at that period: "
        f"{_why(held)}  (<= {PERIOD_TARGET} s)  {'MET' if met else 'NOT MET'}  [{seconds:.0f} s]"
    )
    return lines, at_one


def _why(score) -> str:
    if all(score.holds):
        return f"{len(score.holds)}/{len(score.holds)} hold, peak use {max(score.uses):.2f}"
    import numpy as np

    text = f"{len(score.holds) - sum(score.holds)}/{len(score.holds)} let go or missed"
    miss = np.nanmax(score.misses) if score.misses and not np.isnan(score.misses).all() else 0
    return text + (f", missed by up to {1000 * miss:.1f} mm" if miss > 0 else "")


def split_lines(at_one: dict) -> list[str]:
    """How much of the fall of the spline's peak use at T = 1 s comes from landing on
    the foothold, and how much from lower swing and body reactions (held-out seeds)."""
    _, held, spline, _ = at_one["foothold"]
    _, held_g, spline_g, _ = at_one["gripper"]
    start, landing, end = max(spline.uses), max(spline_g.uses), max(held.uses)
    fall = start - end
    share = (start - landing) / fall if fall > 0 else float("nan")
    return [
        f"  split at T = 1 s (held-out seeds, peak use): the foothold anchor's spline "
        f"{start:.2f} -> its optimised swing {end:.2f}; the gripper anchor's spline "
        f"{landing:.2f} (its spring rests where the gripper closes: no landing error)",
        f"    landing on the foothold: {start - landing:.2f} of the fall ({100 * share:.0f} %); "
        f"lower swing and body reactions: {landing - end:.2f} ({100 * (1 - share):.0f} %); "
        f"the gripper anchor's optimised swing: {max(held_g.uses):.2f}, "
        f"{sum(held_g.holds)}/{len(held_g.holds)} hold",
    ]


def clearance_lines(budget: int, at_one, out: Path = OUT) -> list[str]:
    """The fastest safe period of the spline and of the swing optimised at T = 1 s, at
    H = 1, 2 and 3 cm (foothold anchor, held-out seeds, safety factor 0.8)."""
    from gripwalk.studies.safe_speed import fastest_safe_period

    def fastest(scenario) -> str:
        found = fastest_safe_period(
            scenario, SAFETY_FACTOR, HELD_OUT, t_min=0.4, t_max=3.0, tolerance=0.05
        )
        if found.period is None:
            return "none <= 3 s"
        return f"{found.period:.2f} s" + (" (<= t_min)" if found.lower is None else "")

    lines = [
        "  clearance: the fastest safe period (factor 0.8, held-out seeds) of the spline "
        "and of the swing optimised at T = 1 s",
        f"    {'H':>5}  {'spline':>12}  {'optimised':>12}  optimised at T = 1 s (held-out)",
    ]
    for height in (0.01, 0.02, 0.03):
        scenario = preset(1.0).replace(step_height=height)
        if height == 0.03 and at_one is not None:
            found, held = at_one[0], at_one[1]
        else:
            tag = f"_H{100 * height:g}cm"
            found, held, _, _ = optimised(scenario, "max_grip_use", budget, out, tag)
        shaped = scenario.replace(swing_shape=found.shape.vector)
        lines.append(
            f"    {100 * height:>2.0f} cm  {fastest(scenario):>12}  {fastest(shaped):>12}  "
            f"{sum(held.holds)}/{len(held.holds)} hold, peak use {max(held.uses):.2f}"
        )
    return lines


def authority_lines(budget: int, out: Path = OUT) -> list[str]:
    """The swing optimised at T = 0.55 s with the scenario's PD law and stiffer joints
    at the same damping ratio (foothold anchor): where the physics stops the search."""
    base = preset(PERIOD_TARGET)
    kp, kd = 3.0, 0.02  # the paper robot's (the scenario's default)
    lines = [
        f"  the joints' authority at T = {PERIOD_TARGET} s (foothold anchor, held-out seeds; "
        f"grasp tolerance {1000 * base.grasp_tolerance:g} mm):"
    ]
    for factor in (1, 4, 16):
        scenario = base.replace(kp=kp * factor, kd=kd * factor**0.5)
        tag = f"_kp{kp * factor:g}"
        found, held, spline, seconds = optimised(scenario, "max_grip_use", budget, out, tag)
        lines.append(
            f"    kp = {kp * factor:g} N m/rad, kd = {kd * factor**0.5:g} N m s/rad: optimised "
            f"{_outcome(held)}; spline {_outcome(spline)}  [{seconds:.0f} s]"
        )
    return lines


def _outcome(score) -> str:
    import numpy as np

    miss = np.nanmax(score.misses) if not np.isnan(score.misses).all() else float("nan")
    return (
        f"{sum(score.holds)}/{len(score.holds)} hold, peak use {np.nanmax(score.uses):.2f}, "
        f"largest miss {1000 * miss:.1f} mm"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=480, help="shapes per optimisation")
    parser.add_argument(
        "--anchor", action="append", default=None, help="foothold, gripper (default: both)"
    )
    parser.add_argument("--out", default=str(OUT), help="the folder of the gait files")
    parser.add_argument(
        "--extras",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the clearance table and the joints' authority (default: on)",
    )
    args = parser.parse_args(argv)
    print(
        f"  issue 33: Comparison II, training seeds {TRAINING}, held-out {HELD_OUT}, "
        f"CMA-ES budget {args.budget}"
    )
    out = Path(args.out)
    at_one = {}
    for anchor in args.anchor or ("foothold", "gripper"):
        lines, at_one[anchor] = rows_of(anchor, args.budget, out)
        for line in lines:
            print(line, flush=True)
    if set(at_one) == {"foothold", "gripper"}:
        for line in split_lines(at_one):
            print(line, flush=True)
    if args.extras:
        for line in clearance_lines(args.budget, at_one.get("foothold"), out):
            print(line, flush=True)
        for line in authority_lines(max(1, args.budget // 2), out):
            print(line, flush=True)


if __name__ == "__main__":
    main()
