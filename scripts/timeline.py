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

Usage::

    python scripts/timeline.py --samples 400 --out timeline.json
    python scripts/timeline.py --committed      # the committed model only
    python scripts/timeline.py --samples 200 --ideal-joints

It is a script of the source tree (not shipped with the package).
"""

from __future__ import annotations

import argparse
import json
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
    from gripwalk.scenario import Scenario
    from gripwalk.simulation import simulate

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
    lower = np.array([bounds[n][0] for n in names])
    upper = np.array([bounds[n][1] for n in names])
    history: list[dict] = []

    def objective(unit: np.ndarray) -> float:
        values = {**calibrate._values(unit, names), **fixed}
        entry = score(values, dt, folder, f"polish_{len(history):04d}")
        history.append(entry)
        return entry["objective"]

    x0 = np.array([(start[n] - lower[i]) / (upper[i] - lower[i]) for i, n in enumerate(names)])
    minimize(
        objective,
        np.clip(x0, 0.0, 1.0),
        method="Nelder-Mead",
        options={"maxfev": evaluations, "initial_simplex": calibrate._simplex(x0), "xatol": 1e-3},
    )
    return history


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
    args = parser.parse_args(argv)
    from scipy.stats import qmc

    names = calibrate.NAMES if args.ideal_joints else (*calibrate.NAMES, *calibrate.SERVO_BOUNDS)
    fixed = {"joint_damping": 0.0, "armature": 0.0} if args.ideal_joints else {}
    if args.committed:
        candidates = [calibrate.current_values()]
    else:
        units = qmc.LatinHypercube(d=len(names), seed=args.seed).random(args.samples)
        candidates = [{**calibrate._values(u, names), **fixed} for u in units]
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
