"""When the T = 1 s walk fails: the timeline of Comparison II over the model family.

The paper (Sec. 5.3) puts gripper 3's peak force, 7.54 N, at t = 1.5 s: its second
touch-down (sequence 1-3-4-2, T = 1 s), after a first cycle that every grip
survived. This script asks whether any robot model within the calibration bounds
of ``scripts/calibrate.py`` (``BOUNDS`` and ``SERVO_BOUNDS``, the eight parameters
of ``robot_description/README.md``) walks that timeline, and what the committed
model does instead. For each candidate of a seeded Latin hypercube it runs the
paper's T = 1 s preset twice:

- as it is: the time of gripper 3's largest force and every detachment;
- with grips that never break (``holding_force`` 1e6 N): the peak force of each
  touch-down (the largest in the tenth of a period after it), cycle by cycle. The
  paper's timeline needs the first cycle's touch-downs below 5.9 N and a later one
  of gripper 3 above it.

Candidates whose gripper 3 peaks within 0.1 s of 1.5 s get the other three paper
runs too (the six numbers and the five outcomes, as ``calibrate.py`` scores them).

``--optimise`` is the constrained optimisation of issue 23 (:func:`optimise`):
minimise the worst of the six numbers' use of its 25 % band (``calibrate.band_use``)
subject to gripper 3's T = 1 s peak within 0.1 s of 1.5 s, the five outcomes and the
hold margin, within the bounds. A penalty method (:func:`constrained_objective`): 1 per
missed outcome or hold margin, and off the timeline 1 plus the first cycle's excess over
5.9 N (the largest force of the first touch-downs of grippers 1, 3 and 4 with grips
that never break, :func:`first_cycle_force`: a continuous measure of how far a
candidate is from a first cycle that holds). A seeded differential evolution over the
unit cube of the bounds (its first member the ``--start`` point if given), then
Nelder-Mead restarts from its best distinct candidates; every evaluation (dt
``--dt``, terrain seed 0) is kept. Then the best few candidates on the timeline are
rechecked at the presets' time step on terrain seeds 0 to 3 (:func:`recheck`), and
the trade-off is printed (:func:`tradeoff`: the smallest band use among candidates
with the five outcomes whose first-cycle force is at most each of a few limits, and
on the timeline). ``--widen F`` multiplies each bound's width by ``F`` about its
middle (physical floors kept: masses at least 1 g, centres of mass within the link,
damping and armature at least 0): which bounds the data asks to move, and how far.
``--limit C`` replaces the timeline constraint by the first cycle's force at most
``C`` [N] (an epsilon constraint): a few limits trace the trade-off between the first
cycle that the timeline needs and the six numbers; ``--tradeoff FILE ...`` prints the
table of the evaluations of several ``--out`` files together. ``--anchor gripper``
runs every simulation of the search with the spring's rest point where the gripper is
at touch-down instead of the presets' planned foothold.

Usage::

    python scripts/timeline.py --samples 400 --out timeline.json
    python scripts/timeline.py --committed      # the committed model only
    python scripts/timeline.py --samples 200 --ideal-joints
    python scripts/timeline.py --optimise --generations 24 --popsize 10 --restarts 2 \\
        --polish 250 --recheck 4 --workers 2 --start '{...}' --out bounded.json
    python scripts/timeline.py --optimise --widen 2 ... --out widen2.json
    python scripts/timeline.py --optimise --limit 7.0 --generations 10 --popsize 6 \\
        --restarts 2 --polish 150 --recheck 0 --start '{...}' --out limit_7.0.json
    python scripts/timeline.py --tradeoff bounded.json limit_*.json

It is a script of the source tree (not shipped with the package).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import calibrate  # noqa: E402  (the bounds, the parameter table, the six numbers)

#: The paper's time of gripper 3's peak at T = 1 s [s], and the tolerance of the issue.
PAPER_PEAK_TIME = 1.5
PEAK_TOLERANCE = 0.1
HOLDING = calibrate.HOLDING_FORCE
#: Crawl slots: gripper -> its place in the sequence 1-3-4-2 (touch-down at (slot + 1) T / 4).
SLOTS = {1: 0, 3: 1, 4: 2, 2: 3}


def touchdown_peaks(result, period: float, cycles: int) -> dict[int, list[float]]:
    """Per gripper, the largest force in the tenth of a period after each touch-down [N]."""
    t, force = result.time, result.gripper_force_norm
    out = {}
    for gripper, slot in SLOTS.items():
        peaks = []
        for c in range(cycles):
            t_td = c * period + (slot + 1) * period / 4
            m = (t >= t_td - 1e-9) & (t < t_td + 0.1 * period)
            peaks.append(float(force[m, gripper - 1].max()) if m.any() else float("nan"))
        out[gripper] = peaks
    return out


def run_candidate(job: tuple[str, float | None, dict]) -> dict:
    """The two T = 1 s runs of one URDF."""
    from gripwalk.engine.simulation import simulate
    from gripwalk.scenario import Scenario

    urdf, dt, servo = job
    changes = {"urdf": urdf, **servo}
    if dt is not None:
        changes["dt"] = dt
    scenario = Scenario.paper_comparison_2(period=1.0, **changes)
    actual = simulate(scenario).summary()
    free = simulate(scenario.replace(holding_force=1e6))
    return {
        "g3_max": actual["max_force"][2],
        "g3_max_time": actual["max_force_time"][2],
        "detach_time": actual["detach_time"],
        "floating_time": actual.get("floating_time"),
        "peaks": touchdown_peaks(free, 1.0, scenario.cycles),
    }


def verdict(entry: dict) -> dict:
    """What a candidate's runs say about the paper's timeline."""
    peaks = entry["peaks"]
    first = max(p[0] for p in peaks.values())
    later_g3 = max(peaks[3][1:])
    return {
        "peak_near_paper": abs(entry["g3_max_time"] - PAPER_PEAK_TIME) <= PEAK_TOLERANCE,
        "first_cycle_max": first,
        "first_cycle_holds": first <= HOLDING,
        "g3_later_breaks": later_g3 > HOLDING,
    }


def _urdf_and_joints(values: dict[str, float], folder: Path, name: str) -> tuple[str, dict]:
    params = calibrate.parameters_for(values)
    urdf = folder / f"{name}.urdf"
    urdf.write_text(calibrate.generate.urdf_text(params), encoding="utf-8")
    joints = params["joints"]
    return str(urdf), {"joint_damping": joints["damping"], "armature": joints["armature"]}


def score(values: dict[str, float], dt: float | None, folder: Path, name: str) -> dict:
    """The four paper runs of a candidate: its six numbers, outcomes, band use, and its
    T = 1 s gripper 3 peak time; ``objective`` is the band use plus 1 per missed outcome,
    per failed hold margin (calibrate.py) and, off the paper's timeline, 1 plus the
    offset [s]."""
    params = calibrate.parameters_for(values)
    if calibrate.generate.base_mass(params) < calibrate.MIN_BASE_MASS:
        return {"values": values, "objective": 100.0}
    urdf, servo = _urdf_and_joints(values, folder, name)
    metrics = {r: calibrate.simulate_run((r, urdf, dt, 0, servo)) for r in calibrate.RUNS}
    numbers = calibrate.numbers(metrics)
    outcomes = calibrate.outcomes(metrics)
    use = calibrate.band_use(numbers)
    peak = float(metrics["T1"]["max_time"][2]) if "error" not in metrics["T1"] else 99.0
    offset = peak - PAPER_PEAK_TIME
    late = 0.0 if abs(offset) <= PEAK_TOLERANCE else 1.0 + abs(offset)
    objective = (
        min(use, 10.0)
        + sum(not ok for ok in outcomes.values())
        + calibrate.margin_penalty(metrics)
        + late
    )
    return {
        "values": values,
        "numbers": numbers,
        "outcomes": outcomes,
        "band_use": use,
        "peak_time": peak,
        "objective": objective,
    }


def polish(start: dict[str, float], names, fixed, evaluations: int, dt, folder) -> list[dict]:
    """Nelder-Mead (in the unit cube of the bounds) on :func:`score`'s objective."""
    from scipy.optimize import minimize

    bounds = {**calibrate.BOUNDS, **calibrate.SERVO_BOUNDS}
    history: list[dict] = []

    def objective(unit: np.ndarray) -> float:
        values = {**calibrate.values_of(unit, names), **fixed}
        entry = score(values, dt, folder, f"polish_{len(history):04d}")
        history.append(entry)
        return entry["objective"]

    x0 = unit_of(start, names, bounds)
    minimize(
        objective,
        x0,
        method="Nelder-Mead",
        options={"maxfev": evaluations, "initial_simplex": calibrate.simplex(x0), "xatol": 1e-3},
    )
    return history


# --- the constrained optimisation (--optimise) -------------------------------------------

#: Every calibrated parameter and its documented bounds (calibrate.py).
ALL_BOUNDS = {n: b[:2] for n, b in {**calibrate.BOUNDS, **calibrate.SERVO_BOUNDS}.items()}
#: The physical floor and ceiling that ``--widen`` keeps: a mass of at least 1 g, a centre
#: of mass within its link, no negative damping or armature (None: no ceiling).
FLOORS = {
    "gripper_mass": (0.001, None),
    "link1_mass": (0.001, None),
    "link2_mass": (0.001, None),
    "link3_mass": (0.001, None),
    "link2_com": (0.0, 1.0),
    "link3_com": (0.0, 1.0),
    "joint_damping": (0.0, None),
    "armature": (0.0, None),
}
#: The grippers whose first touch-down comes before gripper 3's second (1, 3, 4 at 0.25,
#: 0.5, 0.75 s); gripper 2's first (1.0 s) may break on the paper's timeline.
FIRST_CYCLE = (1, 3, 4)
#: Scenario changes of every run of ``--optimise`` (``--anchor``; empty: the presets).
SCENARIO: dict = {}
#: First-cycle force limits [N] of the trade-off table (:func:`tradeoff`).
LIMITS = (HOLDING, 6.5, 7.0, 7.5, 8.0, 8.5, 9.0, 10.0, math.inf)


def widened(factor: float) -> dict[str, tuple[float, float]]:
    """The bounds with each width multiplied by ``factor`` about its middle (FLOORS kept)."""
    if factor == 1.0:
        return dict(ALL_BOUNDS)
    out = {}
    for name, (lo, hi) in ALL_BOUNDS.items():
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * factor
        floor, ceiling = FLOORS[name]
        out[name] = (
            max(floor, mid - half),
            mid + half if ceiling is None else min(ceiling, mid + half),
        )
    return out


def unit_of(values: dict[str, float], names, bounds: dict) -> np.ndarray:
    """The unit-cube point of parameter values (clipped to the bounds)."""
    return np.clip(
        [(values[n] - bounds[n][0]) / (bounds[n][1] - bounds[n][0]) for n in names], 0.0, 1.0
    )


def first_cycle_force(peaks: dict[int, list[float]]) -> float:
    """The largest first touch-down force of grippers 1, 3 and 4 (grips unbreakable) [N]."""
    return max(peaks[g][0] for g in FIRST_CYCLE)


def evaluate(job: tuple) -> dict:
    """One candidate: the four paper runs (``calibrate.simulate_run``) and the T = 1 s run
    with unbreakable grips, at time step ``dt`` (None: the presets') on terrain ``seed``."""
    from gripwalk.engine.simulation import simulate

    values, dt, seed, folder, name, *extra = job
    entry = {"values": values, "dt": dt, "seed": seed}
    params = calibrate.parameters_for(values)
    if calibrate.generate.base_mass(params) < calibrate.MIN_BASE_MASS:
        return {**entry, "feasible": False, "objective": 100.0}
    urdf, servo = _urdf_and_joints(values, Path(folder), name)
    servo = {**servo, **(extra[0] if extra else {})}  # and the scenario changes (--anchor)
    metrics = {r: calibrate.simulate_run((r, urdf, dt, seed, servo)) for r in calibrate.RUNS}
    entry["numbers"] = calibrate.numbers(metrics)
    entry["outcomes"] = calibrate.outcomes(metrics)
    entry["margin_ok"] = calibrate.margin_penalty(metrics) == 0
    entry["band_use"] = calibrate.band_use(entry["numbers"])
    t1 = metrics["T1"]
    entry["peak_time"] = float(t1["max_time"][2]) if "error" not in t1 else 99.0
    entry["on_time"] = abs(entry["peak_time"] - PAPER_PEAK_TIME) <= PEAK_TOLERANCE
    entry["detach_time"] = None if "error" in t1 else t1["summary"]["detach_time"]
    entry["floating_time"] = None if "error" in t1 else t1["summary"]["floating_time"]
    changes = {"urdf": urdf, "seed": seed, "holding_force": 1e6, **servo}
    if dt is not None:
        changes["dt"] = dt
    try:
        scenario = calibrate._scenario("T1").replace(**changes)
        entry["peaks"] = touchdown_peaks(simulate(scenario), 1.0, scenario.cycles)
        entry["first_cycle"] = first_cycle_force(entry["peaks"])
    except Exception as exc:  # noqa: BLE001  (a diverging candidate is scored, not fatal)
        entry["first_cycle"], entry["error"] = math.inf, str(exc).splitlines()[0]
    entry["feasible"] = True
    entry["objective"] = constrained_objective(entry)
    Path(urdf).unlink(missing_ok=True)
    return entry


def constrained_objective(entry: dict, limit: float | None = None) -> float:
    """Band use of the worst number (capped at 10), plus 1 per missed outcome and failed
    hold margin, plus, off the paper's timeline, 1 + max(0, first-cycle force - 5.9 N) / 5.9 N.

    With a ``limit`` [N] the constraint is the first cycle's force at most ``limit``
    instead of the timeline (the trade-off's epsilon constraint): above it, 1 plus the
    excess / 5.9 N."""
    if not entry.get("feasible", False):
        return 100.0
    penalty = sum(not ok for ok in entry["outcomes"].values()) + (not entry["margin_ok"])
    force = min(entry["first_cycle"], 50.0)
    late = 0.0
    if limit is not None:
        late = 0.0 if force <= limit else 1.0 + (force - limit) / HOLDING
    elif not entry["on_time"]:
        late = 1.0 + max(0.0, force - HOLDING) / HOLDING
    return min(entry["band_use"], 10.0) + penalty + late


def _nelder_mead(job: tuple) -> list[dict]:
    """A Nelder-Mead run (in one process) on :func:`constrained_objective`."""
    from scipy.optimize import minimize

    start, names, bounds, fixed, evaluations, dt, folder, tag, limit, changes = job
    history: list[dict] = []

    def objective(unit: np.ndarray) -> float:
        values = {**calibrate.values_of(unit, names, bounds), **fixed}
        entry = evaluate((values, dt, 0, folder, f"{tag}_{len(history):04d}", changes))
        entry["objective"] = constrained_objective(entry, limit)
        history.append(entry)
        return entry["objective"]

    x0 = unit_of(start, names, bounds)
    minimize(
        objective,
        x0,
        method="Nelder-Mead",
        options={
            "maxfev": evaluations,
            "initial_simplex": calibrate.simplex(x0, 0.05),
            "xatol": 1e-4,
            "fatol": 1e-4,
        },
    )
    return history


def distinct_best(history: list[dict], names, bounds, count: int, key, distance=0.05):
    """The ``count`` best entries by ``key``, at least ``distance`` apart in the unit cube."""
    chosen, seen = [], []
    for entry in sorted((e for e in history if e.get("feasible")), key=key):
        unit = unit_of(entry["values"], names, bounds)
        if any(np.max(np.abs(unit - other)) < distance for other in seen):
            continue
        seen.append(unit)
        chosen.append(entry)
        if len(chosen) == count:
            break
    return chosen


def optimise(
    names,
    fixed: dict,
    bounds: dict,
    generations: int,
    popsize: int,
    seed: int,
    restarts: int,
    evaluations: int,
    dt,
    workers: int,
    folder: Path,
    start: dict | None,
    limit: float | None = None,
) -> list[dict]:
    """Differential evolution, then Nelder-Mead restarts, on :func:`constrained_objective`
    (with ``limit``); returns every evaluation (dt ``dt``, terrain seed 0), each tagged
    with its ``stage``."""
    pool = ProcessPoolExecutor(workers) if workers > 1 else None
    mapper = pool.map if pool is not None else map
    history: list[dict] = []
    t0 = time.perf_counter()

    def population(units: np.ndarray) -> np.ndarray:
        units = np.atleast_2d(units.T)
        base = len(history)
        jobs = [
            (
                {**calibrate.values_of(u, names, bounds), **fixed},
                dt,
                0,
                str(folder),
                f"de_{base + i:05d}",
                SCENARIO,
            )
            for i, u in enumerate(units)
        ]
        entries = list(mapper(evaluate, jobs))
        for e in entries:
            e["stage"] = "de"
            e["objective"] = constrained_objective(e, limit)
        history.extend(entries)
        return np.array([e["objective"] for e in entries])

    def report(*_: object) -> None:
        best = min(history, key=lambda e: e["objective"])
        on = [e for e in history if e.get("on_time") and all(e["outcomes"].values())]
        least = min((e["band_use"] for e in on), default=math.inf)
        print(
            f"  {time.perf_counter() - t0:5.0f} s, {len(history)} evaluations, best objective "
            f"{best['objective']:.4f}; on the timeline with the five outcomes: {len(on)}, "
            f"least band use {least:.3f}",
            flush=True,
        )

    if generations > 0:
        x0 = None if start is None else unit_of(start, names, bounds)
        calibrate.evolve(population, len(names), generations, popsize, seed, report, x0=x0)
    if restarts > 0 and evaluations > 0:
        starts = distinct_best(history, names, bounds, restarts, lambda e: e["objective"])
        if not starts and start is not None:
            starts = [{"values": start}]
        jobs = [
            (
                e["values"],
                names,
                bounds,
                fixed,
                evaluations,
                dt,
                str(folder),
                f"nm{i}",
                limit,
                SCENARIO,
            )
            for i, e in enumerate(starts)
        ]
        for i, part in enumerate(mapper(_nelder_mead, jobs)):
            for e in part:
                e["stage"] = f"nelder-mead {i}"
            history.extend(part)
        print(f"  Nelder-Mead restarts done, {len(history)} evaluations", flush=True)
        report()
    if pool is not None:
        pool.shutdown()
    return history


def recheck(
    history: list[dict], names, bounds, count: int, workers: int, folder: Path, seeds=(0, 1, 2, 3)
) -> list[dict]:
    """The ``count`` best distinct candidates on the timeline with the five outcomes (by
    band use), rerun at the presets' time step on terrain ``seeds``."""
    ok = [e for e in history if e.get("on_time") and all(e["outcomes"].values()) and e["margin_ok"]]
    chosen = distinct_best(ok, names, bounds, count, lambda e: e["band_use"], 0.02)
    jobs = [
        (e["values"], None, s, str(folder), f"recheck_{i}_{s}", SCENARIO)
        for i, e in enumerate(chosen)
        for s in seeds
    ]
    pool = ProcessPoolExecutor(workers) if workers > 1 and len(jobs) > 1 else None
    runs = list((pool.map if pool is not None else map)(evaluate, jobs))
    if pool is not None:
        pool.shutdown()
    out = []
    for i, e in enumerate(chosen):
        mine = runs[i * len(seeds) : (i + 1) * len(seeds)]
        seed0 = mine[0]
        out.append(
            {
                "values": e["values"],
                "search": {k: e[k] for k in ("band_use", "numbers", "peak_time", "first_cycle")},
                "runs": mine,
                "meets": bool(
                    seed0.get("feasible")
                    and seed0["band_use"] <= 1.0
                    and seed0["on_time"]
                    and all(all(r["outcomes"].values()) and r["margin_ok"] for r in mine)
                ),
            }
        )
    return out


def tradeoff(history: list[dict], limits=LIMITS) -> list[dict]:
    """The smallest band use among candidates with the five outcomes and the hold margin,
    for each first-cycle force limit, and on the paper's timeline."""
    ok = [
        e
        for e in history
        if e.get("feasible")
        and all(e["outcomes"].values())
        and e["margin_ok"]
        and math.isfinite(e["band_use"])
    ]
    rows = []
    for limit in limits:
        inside = [e for e in ok if e["first_cycle"] <= limit]
        best = min(inside, key=lambda e: e["band_use"], default=None)
        rows.append({"limit": limit, "count": len(inside), "best": best})
    on = [e for e in ok if e["on_time"]]
    rows.append(
        {
            "limit": "on time",
            "count": len(on),
            "best": min(on, key=lambda e: e["band_use"], default=None),
        }
    )
    return rows


def deviations(entry: dict) -> str:
    """The six numbers' deviations from the paper's [%], in one line."""
    return ", ".join(
        f"{k} {100 * (v / calibrate.TARGETS[k][3] - 1):+.1f}" for k, v in entry["numbers"].items()
    )


def describe(entry: dict, bounds: dict) -> str:
    """One candidate as text: values (and which sit on a bound), numbers, timeline."""
    lines = []
    for n, v in entry["values"].items():
        lo, hi = bounds.get(n, (math.nan, math.nan))
        where = " (lower bound)" if abs(v - lo) <= 1e-3 * (hi - lo) else ""
        where = " (upper bound)" if abs(v - hi) <= 1e-3 * (hi - lo) else where
        lines.append(f"    {n:<13} {v:.5g} in [{lo:g}, {hi:g}]{where}")
    if "numbers" in entry:
        lines.append(
            "    numbers "
            + ", ".join(
                f"{k} {v:.4g} ({100 * (v / calibrate.TARGETS[k][3] - 1):+.1f} %)"
                for k, v in entry["numbers"].items()
            )
        )
        lines.append(
            f"    band use {entry['band_use']:.3f}, outcomes {sum(entry['outcomes'].values())}/5, "
            f"margin {'ok' if entry['margin_ok'] else 'NO'}, gripper 3 peak at "
            f"{entry['peak_time']:.3f} s, first cycle {entry.get('first_cycle', math.nan):.2f} N, "
            f"detach {entry.get('detach_time')}"
        )
    return "\n".join(lines)


def print_tradeoff(history: list[dict]) -> list[dict]:
    """Print :func:`tradeoff` of ``history``; returns its rows."""
    print(
        "trade-off: smallest band use with the five outcomes and the hold margin, by the "
        "first cycle's largest touch-down force (grippers 1, 3, 4; grips unbreakable)"
    )
    rows = tradeoff(history)
    for row in rows:
        best = row["best"]
        limit = row["limit"] if isinstance(row["limit"], str) else f"<= {row['limit']:g} N"
        text = (
            "none"
            if best is None
            else (
                f"{best['band_use']:.3f} (peak at {best['peak_time']:.3f} s, first cycle "
                f"{best['first_cycle']:.2f} N; " + deviations(best) + ")"
            )
        )
        print(f"  {limit:>10}: {row['count']:5d} candidates, least band use {text}")
    return rows


def run_optimise(args, names, fixed) -> int:
    """``--optimise``: the search, its trade-off and the recheck, printed (and ``--out``)."""
    bounds = widened(args.widen)
    if args.anchor is not None:
        SCENARIO["anchor"] = args.anchor
    for n, v in fixed.items():
        bounds.setdefault(n, (v, v))
    folder = Path(tempfile.mkdtemp(prefix="gripwalk_optimise_"))
    t0 = time.perf_counter()
    print(
        f"anchor {SCENARIO.get('anchor', 'foothold')}, limit {args.limit}, "
        f"bounds (widen {args.widen:g}): "
        + ", ".join(f"{n} [{bounds[n][0]:.4g}, {bounds[n][1]:.4g}]" for n in names)
    )
    history = optimise(
        names,
        fixed,
        bounds,
        args.generations,
        args.popsize,
        args.seed,
        args.restarts,
        args.polish,
        args.dt,
        args.workers,
        folder,
        args.start,
        args.limit,
    )
    print(f"{len(history)} evaluations in {time.perf_counter() - t0:.0f} s (dt {args.dt:g} s)")
    rows = print_tradeoff(history)
    on = rows[-1]["best"]
    if on is not None:
        print("best on the paper's timeline:")
        print(describe(on, bounds))
    checked = (
        recheck(history, names, bounds, args.recheck, args.workers, folder) if args.recheck else []
    )
    for i, c in enumerate(checked):
        print(f"recheck {i} at the presets' dt, seeds 0-3 (meets everything: {c['meets']}):")
        print(describe(c["runs"][0], bounds))
        for r in c["runs"][1:]:
            missed = [k for k, ok in r["outcomes"].items() if not ok] + (
                [] if r["margin_ok"] else ["hold_margin"]
            )
            print(
                f"    seed {r['seed']}: band use {r['band_use']:.3f}, peak at "
                f"{r['peak_time']:.3f} s, missed {missed or 'none'}"
            )
    if args.out:
        args.out.write_text(
            json.dumps(
                {"bounds": bounds, "history": history, "tradeoff": rows, "recheck": checked},
                default=float,
            ),
            encoding="utf-8",
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--ideal-joints", action="store_true", help="damping and armature 0")
    parser.add_argument("--committed", action="store_true", help="the committed model only")
    parser.add_argument("--out", type=Path)
    parser.add_argument(
        "--start",
        type=json.loads,
        default=None,
        help="polish from these values (a JSON object of the searched names) instead of "
        "the best sample",
    )
    parser.add_argument(
        "--polish",
        type=int,
        default=0,
        help="then a Nelder-Mead of this many evaluations from the best candidate on the "
        "paper's timeline, on band use + outcomes + timeline",
    )
    parser.add_argument(
        "--optimise",
        action="store_true",
        help="the constrained optimisation: differential evolution then Nelder-Mead restarts "
        "on band use subject to the timeline and the outcomes (--polish: evaluations per "
        "restart), then --recheck candidates at the presets' dt on seeds 0-3",
    )
    parser.add_argument("--generations", type=int, default=20, help="--optimise: DE generations")
    parser.add_argument(
        "--popsize", type=int, default=10, help="--optimise: DE population per parameter"
    )
    parser.add_argument("--restarts", type=int, default=2, help="--optimise: Nelder-Mead restarts")
    parser.add_argument("--recheck", type=int, default=4, help="--optimise: candidates rechecked")
    parser.add_argument(
        "--limit",
        type=float,
        default=None,
        help="--optimise: constrain the first cycle's force to at most this [N] instead of "
        "the timeline (a point of the trade-off)",
    )
    parser.add_argument(
        "--tradeoff",
        type=Path,
        nargs="+",
        default=None,
        help="only the trade-off table of the evaluations in these --optimise --out files",
    )
    parser.add_argument(
        "--anchor",
        choices=("foothold", "gripper"),
        default=None,
        help="--optimise: the anchor rule of every run (default: the presets', foothold)",
    )
    parser.add_argument("--widen", type=float, default=1.0, help="--optimise: bound width factor")
    args = parser.parse_args(argv)
    from scipy.stats import qmc

    names = calibrate.NAMES if args.ideal_joints else (*calibrate.NAMES, *calibrate.SERVO_BOUNDS)
    fixed = {"joint_damping": 0.0, "armature": 0.0} if args.ideal_joints else {}
    if args.tradeoff:
        history = []
        for path in args.tradeoff:
            history += json.loads(path.read_text(encoding="utf-8"))["history"]
        print(f"{len(history)} evaluations from {len(args.tradeoff)} files")
        print_tradeoff(history)
        return 0
    if args.optimise:
        return run_optimise(args, names, fixed)
    if args.committed:
        candidates = [calibrate.current_values()]
    else:
        units = qmc.LatinHypercube(d=len(names), seed=args.seed).random(args.samples)
        candidates = [{**calibrate.values_of(u, names), **fixed} for u in units]
    folder = Path(tempfile.mkdtemp(prefix="gripwalk_timeline_"))
    jobs, kept = [], []
    for index, values in enumerate(candidates):
        params = calibrate.parameters_for(values)
        if calibrate.generate.base_mass(params) < calibrate.MIN_BASE_MASS:
            continue
        urdf = folder / f"candidate_{index:04d}.urdf"
        urdf.write_text(calibrate.generate.urdf_text(params), encoding="utf-8")
        joints = params["joints"]
        servo = {"joint_damping": joints["damping"], "armature": joints["armature"]}
        jobs.append((str(urdf), args.dt, servo))
        kept.append(values)
    t0 = time.perf_counter()
    pool = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    mapper = pool.map if pool is not None else map
    entries = []
    for values, job, out in zip(kept, jobs, mapper(run_candidate, jobs), strict=True):
        entries.append({"values": values, "urdf": job[0], "servo": job[2], **out, **verdict(out)})
    print(f"{len(entries)} candidates in {time.perf_counter() - t0:.0f} s (dt {args.dt:g} s)")
    near = [e for e in entries if e["peak_near_paper"]]
    holds = [e for e in entries if e["first_cycle_holds"]]
    both = [e for e in holds if e["g3_later_breaks"]]
    if entries:
        times = np.array([e["g3_max_time"] for e in entries])
        print(f"gripper 3's largest force at t in [{times.min():.3f}, {times.max():.3f}] s")
        for lo, hi in ((0.0, 0.45), (0.45, 0.55), (0.55, 1.4), (1.4, 1.6), (1.6, 5.0)):
            count = int(((times >= lo) & (times < hi)).sum())
            print(f"  [{lo:.2f}, {hi:.2f}) s: {count}")
        first = np.array([e["first_cycle_max"] for e in entries])
        print(
            f"first cycle's largest touch-down force (grips unbreakable): "
            f"min {first.min():.2f} N, median {np.median(first):.2f} N; "
            f"{len(holds)} candidates hold it below {HOLDING} N, "
            f"{len(both)} of them with a later gripper 3 touch-down above it"
        )
        print(f"gripper 3 peaks within {PEAK_TOLERANCE} s of {PAPER_PEAK_TIME} s: {len(near)}")
    for e in near:  # the six numbers and the five outcomes of the candidates that time it
        metrics = {
            run: calibrate.simulate_run((run, e["urdf"], args.dt, 0, e["servo"]))
            for run in calibrate.RUNS
        }
        e["numbers"] = calibrate.numbers(metrics)
        e["outcomes"] = calibrate.outcomes(metrics)
        e["band_use"] = calibrate.band_use(e["numbers"])
        print(
            f"  g3 max {e['g3_max']:.2f} N at {e['g3_max_time']:.3f} s, band use "
            f"{e['band_use']:.3f}, outcomes {sum(e['outcomes'].values())}/5, numbers "
            + ", ".join(f"{k} {v:.3f}" for k, v in e["numbers"].items())
        )
    if args.polish and (near or args.start):
        if args.start:
            start = args.start
        else:
            best = min(near, key=lambda e: e["band_use"] + (5 - sum(e["outcomes"].values())))
            start = best["values"]
        history = polish(start, names, fixed, args.polish, args.dt, folder)
        top = min(history, key=lambda e: e["objective"])
        print(
            f"polish ({len(history)} evaluations): objective {top['objective']:.3f}, band use "
            f"{top['band_use']:.3f}, peak at {top['peak_time']:.3f} s, outcomes "
            f"{sum(top['outcomes'].values())}/5"
        )
        print("  values " + ", ".join(f"{k} {v:.6g}" for k, v in top["values"].items()))
        print("  numbers " + ", ".join(f"{k} {v:.4f}" for k, v in top["numbers"].items()))
        on_time = [
            e for e in history if abs(e.get("peak_time", 99) - PAPER_PEAK_TIME) <= PEAK_TOLERANCE
        ]
        if on_time:
            least = min(on_time, key=lambda e: e["band_use"])
            print(f"  smallest band use on the paper's timeline: {least['band_use']:.3f}")
        entries.append({"polish": history})
    if args.committed:
        for e in entries:
            print(json.dumps({k: v for k, v in e.items() if k != "values"}, default=float))
    if args.out:
        args.out.write_text(json.dumps(entries, indent=1, default=float), encoding="utf-8")
    if pool is not None:
        pool.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
