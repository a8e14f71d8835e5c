"""Calibrate the quadruped's mass distribution against the paper's results.

The paper (Ribeiro et al., Table 1) gives the base size, the three link lengths
and the total mass, 1.6 kg, but neither the link masses, nor the centres of
mass, nor the inertias. This script searches those free numbers, within
physically plausible bounds (:data:`BOUNDS`, each with its reason), so that
gripwalk's Comparison I and II come as close as they can to the paper's six
numbers (:data:`TARGETS`) and five qualitative outcomes.

The committed model comes from ``--frontier --servo --polish 150`` (below): the
six mass parameters and the joints' viscous damping and rotor armature
(:data:`SERVO_BOUNDS`), searched for the smallest use of the 25 % band by the worst
of the six numbers. The loss search (stages 1 to 4) is the older procedure over the
masses alone; ``--ideal-joints`` runs it with the paper's ideal joints and gives the
model calibrated before exactly.

What is searched and what is held:

- searched: the gripper mass, the masses of links 1, 2 and 3, and the centres
  of mass of links 2 and 3 along the link; with ``--servo`` also the joint damping
  and armature (the same on every leg joint); a search that does not search the
  joints runs with the committed model's (``--ideal-joints``: none);
- held: the link lengths (Table 1), the total mass (1.6 kg, Table 1: the base
  mass is derived as the rest), the joint layout and limits, the base inertia
  (HubRobo's, scaled by the derived base mass), every scenario parameter;
- inertias: each link keeps the HubRobo principal inertia scaled by its mass
  ratio (same radii of gyration), so positive definiteness and the triangle
  inequality hold; the gripper is a solid sphere of its mass.

The paper presets are run as they are, with ``anchor="foothold"`` (the spring's
rest point is the planned grasp point; ``gripwalk.scenario.PAPER_ANCHOR``).

Loss (:func:`loss`): for each number ``r = gripwalk / paper``, ``ln(r)^2`` plus a
hinge ``10 max(0, |ln r| - ln 1.25)^2`` outside the 25 % band; plus 1 for each of
the five qualitative outcomes not reproduced; plus 1 for each run that must hold
every grip (Comparison I, T = 2 s) whose largest force exceeds 0.9 x 5.9 N
(:func:`margin_penalty`). Stage 1 is a Latin hypercube over the bounds (seeded, so
the search is reproducible) plus two starts (:data:`START`, :data:`START_FOOTHOLD`);
stage 2 a Nelder-Mead refinement from the best sample, in the unit cube; stage 3
reruns the best distinct candidates on terrain seeds 1-3 and at the scenario's
default time step (:func:`robustness`); the chosen candidate is the first by
(robust, numbers within 25 %, loss) (:func:`rank_key`), shown at the default time
step. Each candidate costs four full simulations; the search uses ``--dt`` (1e-3 s
by default, converged to within 1 % for this robot, see README.md).

Usage::

    python scripts/calibrate.py                # search, print the best
    python scripts/calibrate.py --samples 8 --refine 0   # a quick look
    python scripts/calibrate.py --evaluate     # the committed model only
                                                         # (with its robustness check)
    python scripts/calibrate.py --convergence  # its time-step study
    python scripts/calibrate.py --frontier     # how close any candidate comes

``--frontier`` answers another question: not the best model but how close any
model within :data:`BOUNDS` comes to all six numbers at once. It runs a seeded
differential evolution on the band use of the worst number (:func:`frontier_objective`) and
prints what its candidates reach (:func:`format_frontier`): the smallest worst
deviation, how close each number comes while the other five are within 25 %, and
the mean-to-max ratios against the bound that all six within 25 % implies
(:data:`RATIO_BOUND`).

With ``--out FILE`` the result (best parameters, its table, the search history)
is also written as JSON. Copy the printed parameters into ``PARAMETERS`` in
``robot_description/generate.py`` and run ``python robot_description/generate.py``.

It is a script of the source tree (not shipped with the package): run it from a
checkout with gripwalk installed (``make install``).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from gripwalk.robot_description import generate  # the parameter table of the URDF

from gripwalk.studies.paper_numbers import OUTCOME_NAMES, PAPER_VALUES, outcomes_of, paper_runs

#: The paper's four runs (gripwalk.studies.comparisons) by their short names here.
SHORT = {
    "comparison_1_linear": "linear",
    "comparison_1_spline": "spline",
    "comparison_2_T2": "T2",
    "comparison_2_T1": "T1",
}
PAPER_RUNS = {SHORT[run.key]: run for run in paper_runs()}

#: The paper's results (gripwalk.studies.paper_numbers.PAPER_VALUES): run, the gripper
#: the paper reports, quantity, value [N].
TARGETS: dict[str, tuple[str, int, str, float]] = {
    f"{SHORT[v.run]}_{v.quantity}": (
        SHORT[v.run],
        PAPER_RUNS[SHORT[v.run]].gripper,
        v.quantity,
        v.value,
    )
    for v in PAPER_VALUES
}

#: Searched parameters: name, (lower, upper), and why these bounds.
BOUNDS: dict[str, tuple[float, float, str]] = {
    "gripper_mass": (
        0.005,
        0.150,
        "a passive spine gripper, from a bare fingertip (5 g) to a multi-finger "
        "gripper with its frame (150 g); the leg stays light next to the base",
    ),
    "link1_mass": (
        0.030,
        0.120,
        "the hip segment carries the joint-2 servo: 30 g (micro servo) to 120 g "
        "(HubRobo's 94.5 g with margin)",
    ),
    "link2_mass": (
        0.030,
        0.150,
        "the thigh carries the joint-3 servo: 30 g to 150 g (HubRobo's 110.4 g with margin)",
    ),
    "link3_mass": (
        0.005,
        0.050,
        "a thin 0.126 m shank: 5 g (carbon tube) to 50 g (aluminium with a fitting)",
    ),
    "link2_com": (
        0.30,
        0.70,
        "centre of mass along link 2, as a fraction of its length (HubRobo: the middle)",
    ),
    "link3_com": (
        0.35,
        0.75,
        "centre of mass along link 3, fraction of its length (HubRobo: 76/126 = 0.60)",
    ),
}

#: The base keeps at least this mass [kg] (electronics, battery, structure).
MIN_BASE_MASS = 0.60

#: Reference (HubRobo) masses whose inertias are scaled by the mass ratio.
_REFERENCE = copy.deepcopy(generate.PARAMETERS)
_REFERENCE_LINKS = {
    "link1": {"mass": 0.0945, "inertia": (4.29e-7, 1.687e-6, 1.687e-6)},
    "link2": {"mass": 0.1104, "inertia": (2.162e-5, 4.271e-5, 4.271e-5)},
    "link3": {"mass": 0.0088, "inertia": (1.61e-7, 4.37e-6, 4.37e-6)},
}

#: The search starts from the HubRobo-based model (reference.md) with a 10 g gripper,
#: whatever the committed table holds, so that a rerun repeats the search exactly.
START: dict[str, float] = {
    "gripper_mass": 0.010,
    "link1_mass": 0.0945,
    "link2_mass": 0.1104,
    "link3_mass": 0.0088,
    "link2_com": 0.5,
    "link3_com": 0.076 / 0.126,
}

#: A second start: the quick recalibration under anchor="foothold" that preceded
#: this search (README.md), so the search can only improve on it.
START_FOOTHOLD: dict[str, float] = {
    "gripper_mass": 0.020,
    "link1_mass": 0.071,
    "link2_mass": 0.129,
    "link3_mass": 0.026,
    "link2_com": 0.48,
    "link3_com": 0.62,
}

NAMES = tuple(BOUNDS)
LOWER = np.array([BOUNDS[n][0] for n in NAMES])
UPPER = np.array([BOUNDS[n][1] for n in NAMES])

#: Servo-like joints, which ``--frontier --servo`` adds to the search (Scenario fields,
#: the same on every actuated joint; the committed model and the paper use neither).
SERVO_BOUNDS: dict[str, tuple[float, float, str]] = {
    "joint_damping": (
        0.0,
        0.05,
        "viscous damping [N m s/rad]: 0 (the paper's ideal joint) to 0.05; a geared micro "
        "servo's back-EMF damping is about stall torque / no-load speed, 0.4 N m / 12 rad/s "
        "= 0.033",
    ),
    "armature": (
        0.0,
        5e-3,
        "reflected rotor inertia [kg m^2]: 0 to 5e-3; a 5e-8 kg m^2 rotor through a 238:1 "
        "gear gives 2.8e-3",
    ),
}


def parameters_for(values: dict[str, float], base: dict | None = None) -> dict:
    """A copy of ``generate.PARAMETERS`` with the searched values put in."""
    params = copy.deepcopy(base if base is not None else _REFERENCE)
    links = params["links"]
    for key in ("link1", "link2", "link3"):
        mass = float(values[f"{key}_mass"])
        ref = _REFERENCE_LINKS[key]
        links[key]["mass"] = round(mass, 6)
        links[key]["inertia"] = tuple(
            float(f"{value * mass / ref['mass']:.4g}") for value in ref["inertia"]
        )
    for key in ("link2", "link3"):
        fraction = float(values[f"{key}_com"])
        com = list(links[key]["com"])
        com[0] = round(fraction * links[key]["length"], 5)
        links[key]["com"] = tuple(com)
    params["gripper"]["mass"] = round(float(values["gripper_mass"]), 6)
    joints = params["joints"]
    joints["damping"] = float(values.get("joint_damping", joints["damping"]))
    joints["armature"] = float(values.get("armature", joints["armature"]))
    return params


def current_values(params: dict | None = None) -> dict[str, float]:
    """The searched quantities as they are in a parameter table."""
    p = params if params is not None else generate.PARAMETERS
    links = p["links"]
    return {
        "gripper_mass": p["gripper"]["mass"],
        "link1_mass": links["link1"]["mass"],
        "link2_mass": links["link2"]["mass"],
        "link3_mass": links["link3"]["mass"],
        "link2_com": links["link2"]["com"][0] / links["link2"]["length"],
        "link3_com": links["link3"]["com"][0] / links["link3"]["length"],
        "joint_damping": p["joints"]["damping"],
        "armature": p["joints"]["armature"],
    }


# --- simulation of one candidate -------------------------------------------------------


def _scenario(run: str):
    """The paper's scenario of a run (its short name)."""
    return PAPER_RUNS[run].scenario


RUNS = ("linear", "spline", "T2", "T1")


def simulate_run(job: tuple[str, str, float | None, int]) -> dict:
    """One of the four runs for one URDF: the numbers the loss needs."""
    from gripwalk.engine.simulation import simulate
    from gripwalk.errors import GripwalkError

    run, urdf, dt, seed, *servo = job
    changes = {"urdf": urdf, "seed": seed, **(servo[0] if servo else {})}
    if dt is not None:
        changes["dt"] = dt
    scenario = _scenario(run).replace(**changes)
    try:
        summary = simulate(scenario).summary()
    except GripwalkError as exc:
        return {"run": run, "error": str(exc).splitlines()[0]}
    return {
        "run": run,
        "summary": summary,
        "mean": summary["mean_force"],
        "max": summary["max_force"],
        "max_time": summary["max_force_time"],
        "detached": summary["detached"],
        "goal_reached": summary["goal_reached"],
        "floating": summary["floating"],
    }


def outcomes(metrics: dict[str, dict]) -> dict[str, bool]:
    """The paper's five qualitative outcomes, reproduced or not
    (gripwalk.studies.paper_numbers.outcomes_of, on the four runs' summaries)."""
    if any("error" in metrics[run] for run in RUNS):
        return dict.fromkeys(OUTCOME_NAMES, False)
    summaries = {key: metrics[short]["summary"] for key, short in SHORT.items()}
    return {o.name: bool(o.reproduced) for o in outcomes_of(summaries)}


def numbers(metrics: dict[str, dict]) -> dict[str, float]:
    """gripwalk's values of the six target numbers [N] (NaN for a failed run)."""
    out = {}
    for key, (run, gripper, quantity, _) in TARGETS.items():
        m = metrics[run]
        out[key] = math.nan if "error" in m else float(m[quantity][gripper - 1])
    return out


#: The target band: within 25 % of the paper's value.
TARGET_BAND = 0.25

#: Weight of the hinge term that pushes a number into the 25 % band.
BAND_WEIGHT = 10.0


def loss(metrics: dict[str, dict]) -> float:
    """Squared log ratios to the paper, a hinge outside the 25 % band, 1 per outcome missed.

    For each number ``r = gripwalk / paper``: ``ln(r)^2`` plus
    ``BAND_WEIGHT * max(0, |ln r| - ln 1.25)^2`` (zero inside the band), so the
    search prefers bringing one more number into the band to polishing one that is
    already in it; plus 1 for each of the five qualitative outcomes not reproduced.
    """
    total = 0.0
    edge = math.log(1.0 + TARGET_BAND)
    for key, value in numbers(metrics).items():
        if not value > 0:
            return 100.0
        ratio = math.log(value / TARGETS[key][3])
        total += ratio**2 + BAND_WEIGHT * max(0.0, abs(ratio) - edge) ** 2
    return total + sum(not ok for ok in outcomes(metrics).values()) + margin_penalty(metrics)


#: The runs that must hold every grip (Comparison I and T = 2 s) keep every gripper's
#: largest force below this fraction of the 5.9 N holding force: a grip that holds by
#: less is a knife edge that a smaller time step or another terrain breaks.
HOLD_MARGIN = 0.9
HOLDING_FORCE = PAPER_RUNS["T2"].scenario.holding_force


def margin_penalty(metrics: dict[str, dict]) -> float:
    """1 for each holding run whose largest force exceeds HOLD_MARGIN x holding force."""
    return float(
        sum(
            "error" in metrics[run] or max(metrics[run]["max"]) > HOLD_MARGIN * HOLDING_FORCE
            for run in ("linear", "spline", "T2")
        )
    )


class Evaluator:
    """Runs the four simulations of candidates on a process pool."""

    def __init__(
        self, workers: int, dt: float | None, seed: int, folder: Path, fixed: dict | None = None
    ) -> None:
        self.pool = ProcessPoolExecutor(workers) if workers > 1 else None
        self.dt, self.seed, self.folder = dt, seed, folder
        #: values every candidate takes (e.g. ideal joints: joint_damping and armature 0)
        self.fixed = dict(fixed or {})
        self.history: list[dict] = []
        self.count = 0

    def _urdf(self, params: dict) -> str:
        self.count += 1
        path = self.folder / f"candidate_{self.count:04d}.urdf"
        path.write_text(generate.urdf_text(params), encoding="utf-8")
        return str(path)

    def entries(self, candidates: list[dict[str, float]]) -> list[dict | None]:
        """The history entry of each candidate (None: below MIN_BASE_MASS, not simulated)."""
        candidates = [{**values, **self.fixed} for values in candidates]
        jobs, owners = [], []
        for index, values in enumerate(candidates):
            params = parameters_for(values)
            if generate.base_mass(params) < MIN_BASE_MASS:
                continue
            urdf = self._urdf(params)
            # the joints: the candidate's if searched, else the committed model's (the
            # URDF carries the damping, legs.toml the armature, which a candidate lacks)
            joints = params["joints"]
            servo = {"joint_damping": joints["damping"], "armature": joints["armature"]}
            for run in RUNS:
                jobs.append((run, urdf, self.dt, self.seed, servo))
                owners.append(index)
        mapper = self.pool.map if self.pool is not None else map
        results: dict[int, dict[str, dict]] = {}
        for index, out in zip(owners, mapper(simulate_run, jobs), strict=True):
            results.setdefault(index, {})[out["run"]] = out
        entries: list[dict | None] = []
        for index, values in enumerate(candidates):
            if index not in results:
                entries.append(None)
                continue
            entry = {
                "values": values,
                "loss": loss(results[index]),
                "numbers": numbers(results[index]),
                "outcomes": outcomes(results[index]),
                "margin_ok": margin_penalty(results[index]) == 0,
            }
            self.history.append(entry)
            entries.append(entry)
        return entries

    def many(self, candidates: list[dict[str, float]]) -> list[float]:
        """Loss of each candidate (infeasible ones: 100 without simulating)."""
        return [100.0 if e is None else e["loss"] for e in self.entries(candidates)]

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


def values_of(
    unit: np.ndarray, names: tuple[str, ...] = NAMES, bounds: dict | None = None
) -> dict[str, float]:
    """Parameter values of a point of the unit cube of ``bounds`` (default: the
    calibration's, :data:`BOUNDS` and :data:`SERVO_BOUNDS`), clipped to it."""
    bounds = {**BOUNDS, **SERVO_BOUNDS} if bounds is None else bounds
    lower = np.array([bounds[n][0] for n in names])
    upper = np.array([bounds[n][1] for n in names])
    x = lower + np.clip(unit, 0.0, 1.0) * (upper - lower)
    return dict(zip(names, (float(v) for v in x), strict=True))


def search(evaluator: Evaluator, samples: int, refine: int, seed: int) -> dict:
    """Latin hypercube, then Nelder-Mead from the best sample; returns the best entry."""
    from scipy.optimize import minimize
    from scipy.stats import qmc

    units = [
        np.clip(
            np.array([(s[n] - LOWER[i]) / (UPPER[i] - LOWER[i]) for i, n in enumerate(NAMES)]),
            0.0,
            1.0,
        )
        for s in (START, START_FOOTHOLD)
    ]
    if samples > 0:
        units += list(qmc.LatinHypercube(d=len(NAMES), seed=seed).random(samples))
    t0 = time.perf_counter()
    losses = evaluator.many([values_of(u) for u in units])
    best = int(np.argmin(losses))
    print(
        f"stage 1: {len(units)} candidates in {time.perf_counter() - t0:.0f} s, "
        f"best loss {losses[best]:.4f}",
        flush=True,
    )
    if refine > 0:
        t0 = time.perf_counter()

        def objective(unit: np.ndarray) -> float:
            return evaluator.many([values_of(unit)])[0]

        minimize(
            objective,
            units[best],
            method="Nelder-Mead",
            options={"maxfev": refine, "initial_simplex": simplex(units[best]), "xatol": 1e-3},
        )
        print(f"stage 2: {refine} evaluations in {time.perf_counter() - t0:.0f} s", flush=True)
    return min(evaluator.history, key=lambda entry: entry["loss"])


def within_band(entry_numbers: dict[str, float]) -> int:
    """How many of the six numbers are within 25 % of the paper's."""
    return sum(bool(abs(entry_numbers[k] / TARGETS[k][3] - 1.0) <= TARGET_BAND) for k in TARGETS)


def rank_key(entry: dict) -> tuple:
    """Order of preference: the outcomes on every seed checked, numbers in band, loss."""
    robust = entry.get("robust", all(entry["outcomes"].values()) and entry["margin_ok"])
    return (not robust, -within_band(entry["numbers"]), entry["loss"])


# --- the frontier: how close can the model family come at all? ---------------------


def _band_use(value: float, paper: float) -> float:
    ratio = value / paper
    return math.log(ratio) / math.log(1.0 + TARGET_BAND if ratio >= 1.0 else 1.0 - TARGET_BAND)


def band_use(entry_numbers: dict[str, float]) -> float:
    """The largest fraction of its 25 % band that any of the six numbers uses.

    ``ln r / ln 1.25`` for a number above the paper's (``r = gripwalk / paper``),
    ``ln r / ln 0.75`` below it: 0 on the paper's value, 1 on the band's edge, so
    all six are within 25 % exactly when this is at most 1 (inf for a failed run).
    """
    worst = 0.0
    for key, (_, _, _, paper) in TARGETS.items():
        value = entry_numbers[key]
        if not value > 0:
            return math.inf
        worst = max(worst, _band_use(value, paper))
    return worst


def frontier_objective(entry: dict | None) -> float:
    """:func:`band_use`, plus 1 per missed outcome and 1 for a failed hold margin."""
    if entry is None:
        return 100.0
    penalty = sum(not ok for ok in entry["outcomes"].values()) + (not entry["margin_ok"])
    return min(100.0, band_use(entry["numbers"]) + penalty)


#: A necessary condition for all six numbers within 25 %: the mean-to-max ratio of
#: gripper 2 at most (1.25 x paper mean) / (0.75 x paper max), for each shape.
RATIO_BOUND = {
    shape: (1.0 + TARGET_BAND)
    * TARGETS[f"{shape}_mean"][3]
    / ((1.0 - TARGET_BAND) * TARGETS[f"{shape}_max"][3])
    for shape in ("linear", "spline")
}


def _in_band(entry_numbers: dict[str, float], key: str) -> bool:
    return abs(entry_numbers[key] / TARGETS[key][3] - 1.0) <= TARGET_BAND


def frontier_summary(history: list[dict]) -> dict:
    """What the candidates of a search reach, among those with the five outcomes and margin.

    Returns ``candidates`` (how many qualify), ``best`` (the entry of the smallest
    :func:`band_use`, or None), ``most_in_band`` (the largest count of numbers
    within 25 %), ``closest`` (per number: how many candidates have the other five
    within 25 %, and the value of the one closest to the paper, or None) and
    ``ratio`` (per shape: the smallest mean/max ratio of gripper 2, with
    :data:`RATIO_BOUND`).
    """
    ok = [e for e in history if all(e["outcomes"].values()) and e["margin_ok"]]
    ok = [e for e in ok if math.isfinite(band_use(e["numbers"]))]
    closest: dict[str, tuple[int, float | None]] = {}
    for key in TARGETS:
        others = [e for e in ok if all(_in_band(e["numbers"], k) for k in TARGETS if k != key)]
        paper = TARGETS[key][3]
        near = min(others, key=lambda e: abs(math.log(e["numbers"][key] / paper)), default=None)
        closest[key] = (len(others), None if near is None else near["numbers"][key])
    ratio = {
        shape: (
            min(
                (e["numbers"][f"{shape}_mean"] / e["numbers"][f"{shape}_max"] for e in ok),
                default=math.nan,
            ),
            RATIO_BOUND[shape],
        )
        for shape in ("linear", "spline")
    }
    return {
        "candidates": len(ok),
        "best": min(ok, key=lambda e: band_use(e["numbers"]), default=None),
        "most_in_band": max((within_band(e["numbers"]) for e in ok), default=0),
        "closest": closest,
        "ratio": ratio,
    }


def format_frontier(summary: dict) -> str:
    """:func:`frontier_summary` as text."""
    lines = [f"candidates with the five outcomes and the hold margin: {summary['candidates']}"]
    best = summary["best"]
    if best is None:
        return "\n".join(lines)
    worst = band_use(best["numbers"])
    key = max(TARGETS, key=lambda k: _band_use(best["numbers"][k], TARGETS[k][3]))
    lines += [
        f"most numbers within 25 % in one candidate: {summary['most_in_band']} of 6",
        f"smallest band use: {worst:.3f} of the 25 % band, by {key} "
        f"{100 * (best['numbers'][key] / TARGETS[key][3] - 1):+.1f} % (all six within 25 % "
        "needs at most 1), at",
        "  " + ", ".join(f"{n} {v:.5g}" for n, v in best["values"].items()),
        table(best["numbers"]),
        "each number with the other five within 25 %:",
    ]
    for key, (count, value) in summary["closest"].items():
        paper = TARGETS[key][3]
        reach = (
            "none"
            if value is None
            else f"closest {value:.3f} N ({100 * (value / paper - 1):+.1f} %)"
        )
        lines.append(f"  {key:<12} {count:5d} candidates, {reach}")
    lines.append("mean/max ratio of gripper 2 (necessary for all six: at most the bound):")
    for shape, (smallest, bound) in summary["ratio"].items():
        lines.append(
            f"  {shape:<7} smallest {smallest:.3f}, bound {bound:.3f}, paper "
            f"{TARGETS[f'{shape}_mean'][3] / TARGETS[f'{shape}_max'][3]:.3f}"
        )
    return "\n".join(lines)


def frontier(
    evaluator: Evaluator, generations: int, popsize: int, seed: int, servo: bool = False
) -> dict:
    """Differential evolution on :func:`frontier_objective` over the bounds (seeded).

    The search answers a different question from :func:`search`: not the best model
    but how close any model of the family comes to all six numbers at once; with
    ``servo``, the family includes servo-like joints (:data:`SERVO_BOUNDS`). Returns
    :func:`frontier_summary` of every candidate evaluated.
    """
    names = NAMES + (tuple(SERVO_BOUNDS) if servo else ())
    t0 = time.perf_counter()

    def objective(units: np.ndarray) -> np.ndarray:
        # vectorized: one column per candidate
        entries = evaluator.entries([values_of(u, names) for u in np.atleast_2d(units.T)])
        return np.array([frontier_objective(e) for e in entries])

    def report(*_: object) -> None:
        values = [frontier_objective(e) for e in evaluator.history] or [math.inf]
        print(
            f"  {time.perf_counter() - t0:5.0f} s, {len(evaluator.history)} candidates, "
            f"best objective {min(values):.4f}",
            flush=True,
        )

    evolve(objective, len(names), generations, popsize, seed, report)
    return frontier_summary(evaluator.history)


def evolve(
    objective,
    dimensions: int,
    generations: int,
    popsize: int,
    seed: int,
    callback,
    x0: np.ndarray | None = None,
) -> None:
    """scipy's differential evolution over the unit cube of ``dimensions`` parameters,
    as the searches here run it: seeded, vectorised (``objective`` takes the
    candidates as columns), every generation evaluated together, no tolerance stop and
    no polish; ``callback`` after each generation, ``x0`` an optional first member."""
    from scipy.optimize import differential_evolution

    differential_evolution(
        objective,
        [(0.0, 1.0)] * dimensions,
        popsize=popsize,
        maxiter=generations,
        seed=seed,
        tol=0.0,
        polish=False,
        vectorized=True,
        updating="deferred",
        x0=x0,
        callback=callback,
    )


def polish(evaluator: Evaluator, start: dict[str, float], evaluations: int) -> dict:
    """Nelder-Mead on :func:`frontier_objective` from ``start``, in the unit cube of its
    parameters (those of ``start``: :data:`BOUNDS`, and :data:`SERVO_BOUNDS` if given).

    Runs at the evaluator's time step (the frontier polishes at the scenario's default);
    returns :func:`frontier_summary` of the candidates it evaluated.
    """
    from scipy.optimize import minimize

    names = tuple(start)
    bounds = {**BOUNDS, **SERVO_BOUNDS}
    lower = np.array([bounds[n][0] for n in names])
    upper = np.array([bounds[n][1] for n in names])
    unit = np.clip((np.array([start[n] for n in names]) - lower) / (upper - lower), 0.0, 1.0)

    def objective(u: np.ndarray) -> float:
        return frontier_objective(evaluator.entries([values_of(u, names)])[0])

    minimize(
        objective,
        unit,
        method="Nelder-Mead",
        options={
            "maxfev": evaluations,
            "initial_simplex": simplex(unit, 0.04),
            "xatol": 1e-4,
            "fatol": 1e-5,
        },
    )
    return frontier_summary(evaluator.history)


#: Terrain seeds on which the robustness stage checks the five outcomes.
ROBUST_SEEDS = (1, 2, 3)

#: Candidates checked for robustness differ by at least this much in some parameter
#: (as a fraction of its bounds' width).
MIN_DISTANCE = 0.02

#: Largest relative change of a number allowed between the search's time step and
#: the scenario's default one (the convergence criterion of README.md).
DT_TOLERANCE = 0.03


def robustness(
    history: list[dict],
    count: int,
    workers: int,
    dt: float | None,
    folder: Path,
    search_seed: int = 0,
) -> list[dict]:
    """Stage 3: the ``count`` best distinct candidates with the five outcomes and the hold
    margin on the search seed, ranked by numbers in band then loss, checked on
    :data:`ROBUST_SEEDS` as well.

    Each is also run on the search seed at the scenario's default time step. Returns
    those candidates, each with ``seeds`` (the outcomes missed per extra seed),
    ``default_dt_change`` (the largest change of a number at the default time step)
    and ``robust``: the five outcomes hold on every seed and at the default time step,
    and no number moves by more than :data:`DT_TOLERANCE`.
    """
    seen: list[np.ndarray] = []
    chosen = []
    for entry in sorted(history, key=rank_key):
        if not all(entry["outcomes"].values()) or not entry["margin_ok"]:
            continue
        unit = (np.array([entry["values"][n] for n in NAMES]) - LOWER) / (UPPER - LOWER)
        # distinct candidates only: the Nelder-Mead cluster would fill the list otherwise
        if any(np.max(np.abs(unit - other)) < MIN_DISTANCE for other in seen):
            continue
        seen.append(unit)
        chosen.append(dict(entry))
        if len(chosen) == count:
            break
    if not chosen:
        return []
    for entry in chosen:
        entry["seeds"] = {}
    for terrain_seed in ROBUST_SEEDS:
        evaluator = Evaluator(workers, dt, terrain_seed, folder)
        evaluator.many([entry["values"] for entry in chosen])
        evaluator.close()
        for entry, checked in zip(chosen, evaluator.history, strict=True):
            entry["seeds"][terrain_seed] = [
                k for k, ok in checked["outcomes"].items() if not ok
            ] + ([] if checked["margin_ok"] else ["hold_margin"])
    # the search seed again at the scenario's default time step: the numbers must not
    # move by more than DT_TOLERANCE (a grip that breaks at one step and not the other
    # is a knife edge, not a model)
    evaluator = Evaluator(workers, None, search_seed, folder)
    evaluator.many([entry["values"] for entry in chosen])
    evaluator.close()
    for entry, checked in zip(chosen, evaluator.history, strict=True):
        entry["default_dt_change"] = max(
            abs(checked["numbers"][k] / entry["numbers"][k] - 1.0) for k in TARGETS
        )
        entry["default_dt_outcomes"] = all(checked["outcomes"].values()) and checked["margin_ok"]
    for entry in chosen:
        entry["robust"] = (
            not any(entry["seeds"].values())
            and entry["default_dt_outcomes"]
            and entry["default_dt_change"] <= DT_TOLERANCE
        )
    return chosen


def simplex(center: np.ndarray, step: float = 0.08) -> np.ndarray:
    points = [center]
    for i in range(center.size):
        p = center.copy()
        p[i] = p[i] + step if p[i] + step <= 1.0 else p[i] - step
        points.append(p)
    return np.array(points)


def table(entry_numbers: dict[str, float]) -> str:
    lines = ["quantity          paper [N]   gripwalk [N]   difference"]
    for key, (_, _, _, paper) in TARGETS.items():
        value = entry_numbers[key]
        lines.append(f"{key:<16} {paper:10.3f} {value:14.3f} {100 * (value / paper - 1):+11.1f} %")
    return "\n".join(lines)


#: Time steps of the convergence study [s]: the halvings 1e-3 -> 5e-4 -> 2.5e-4 and
#: the default 2e-4 -> 1e-4.
CONVERGENCE_STEPS = (1e-3, 5e-4, 2.5e-4, 2e-4, 1e-4)


def convergence(workers: int, terrain_seed: int) -> int:
    """The six numbers and the outcomes of the committed model at each time step."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="gripwalk-convergence-") as folder:
        for dt in CONVERGENCE_STEPS:
            t0 = time.perf_counter()
            evaluator = Evaluator(workers, dt, terrain_seed, Path(folder))
            evaluator.many([current_values()])
            evaluator.close()
            entry = evaluator.history[0]
            rows.append((dt, entry))
            print(f"dt = {dt:g} s done in {time.perf_counter() - t0:.0f} s", flush=True)
    keys = list(TARGETS)
    print("\n" + f"{'dt [s]':>8} " + " ".join(f"{k:>12}" for k in keys) + "  outcomes")
    previous = None
    for dt, entry in rows:
        values = [entry["numbers"][k] for k in keys]
        print(
            f"{dt:8.2g} "
            + " ".join(f"{v:12.4f}" for v in values)
            + f"  {sum(entry['outcomes'].values())}/5"
        )
        if previous is not None:
            change = [100 * (v / p - 1) for v, p in zip(values, previous, strict=True)]
            print(f"{'change':>8} " + " ".join(f"{c:+11.2f}%" for c in change))
        previous = values
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200, help="Latin hypercube samples")
    parser.add_argument("--refine", type=int, default=120, help="Nelder-Mead evaluations")
    parser.add_argument(
        "--robust", type=int, default=30, help="candidates checked on the other seeds"
    )
    parser.add_argument("--dt", type=float, default=1e-3, help="time step of the search [s]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Latin hypercube")
    parser.add_argument("--terrain-seed", type=int, default=0, help="terrain seed")
    parser.add_argument("--workers", type=int, default=2, help="processes")
    parser.add_argument("--evaluate", action="store_true", help="only the committed model")
    parser.add_argument("--out", default=None, help="a JSON file for the result and history")
    parser.add_argument(
        "--convergence",
        action="store_true",
        help="only the time-step study of the committed model (dt = 1e-3 ... 1e-4 s)",
    )
    parser.add_argument(
        "--frontier",
        action="store_true",
        help="only the frontier: how close any candidate comes to all six numbers at once "
        "(differential evolution on the worst number's use of its 25 % band)",
    )
    parser.add_argument(
        "--generations", type=int, default=20, help="frontier: differential-evolution generations"
    )
    parser.add_argument(
        "--popsize", type=int, default=12, help="frontier: population per parameter"
    )
    parser.add_argument(
        "--servo",
        action="store_true",
        help="frontier: add servo-like joints (joint damping, armature) to the search",
    )
    parser.add_argument(
        "--ideal-joints",
        action="store_true",
        help="the paper's ideal joints (no damping, no armature) instead of the committed "
        "model's (frontier and loss search)",
    )
    parser.add_argument(
        "--polish",
        type=int,
        default=0,
        help="frontier: Nelder-Mead evaluations from its best candidate, at the "
        "scenario's default time step (default 0: none)",
    )
    args = parser.parse_args(argv)
    if args.convergence:
        return convergence(args.workers, args.terrain_seed)
    if args.servo and args.ideal_joints:
        parser.error("--servo searches the joints, --ideal-joints fixes them: give one")
    if args.frontier:
        polished = None
        with tempfile.TemporaryDirectory(prefix="gripwalk-frontier-") as folder:
            fixed = {"joint_damping": 0.0, "armature": 0.0} if args.ideal_joints else None
            evaluator = Evaluator(args.workers, args.dt, args.terrain_seed, Path(folder), fixed)
            try:
                summary = frontier(evaluator, args.generations, args.popsize, args.seed, args.servo)
            finally:
                evaluator.close()
            print(f"\nfrontier at dt = {args.dt:g} s, terrain seed {args.terrain_seed}:")
            print(format_frontier(summary), flush=True)
            if args.polish > 0 and summary["best"] is not None:
                fine = Evaluator(args.workers, None, args.terrain_seed, Path(folder), fixed)
                try:
                    polished = polish(fine, summary["best"]["values"], args.polish)
                finally:
                    fine.close()
                print(f"\npolished at the default time step ({args.polish} evaluations):")
                print(format_frontier(polished))
        if args.out is not None:
            out = {"summary": summary, "history": evaluator.history, "polished": polished}
            Path(args.out).write_text(json.dumps(out, indent=1), encoding="utf-8")
            print(f"written {args.out}")
        return 0

    with tempfile.TemporaryDirectory(prefix="gripwalk-calibrate-") as folder:
        fixed = {"joint_damping": 0.0, "armature": 0.0} if args.ideal_joints else None
        evaluator = Evaluator(args.workers, args.dt, args.terrain_seed, Path(folder), fixed)
        try:
            checked: list[dict] = []
            if args.evaluate:
                evaluator.many([current_values()])
                checked = robustness(
                    evaluator.history, 1, args.workers, args.dt, Path(folder), args.terrain_seed
                )
                best = checked[0] if checked else evaluator.history[0]
            else:
                search(evaluator, args.samples, args.refine, args.seed)
                t0 = time.perf_counter()
                checked = robustness(
                    evaluator.history,
                    args.robust,
                    args.workers,
                    args.dt,
                    Path(folder),
                    args.terrain_seed,
                )
                print(
                    f"stage 3: {len(checked)} candidates checked on seeds "
                    f"{', '.join(map(str, ROBUST_SEEDS))} in {time.perf_counter() - t0:.0f} s, "
                    f"{sum(e['robust'] for e in checked)} robust (outcomes on all, dt-consistent)",
                    flush=True,
                )
                best = min(checked or evaluator.history, key=rank_key)
            print(
                f"\nbest loss {best['loss']:.4f} at dt = {args.dt:g} s, "
                f"{within_band(best['numbers'])} of 6 numbers within 25 %, "
                f"outcomes missed on the other seeds: {best.get('seeds', 'not checked')}, "
                f"change at the default dt: {100 * best.get('default_dt_change', math.nan):.1f} %"
            )
            for name, value in best["values"].items():
                print(f"  {name:<13} {value:.5g}")
            print(table(best["numbers"]))
            print(
                "outcomes:",
                ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in best["outcomes"].items()),
            )
            # stage 4: the best candidate at the scenario's default time step
            check = Evaluator(args.workers, None, args.terrain_seed, Path(folder))
            check.many([best["values"]])
            check.close()
            final = check.history[0] if check.history else None
            if final is not None:
                print(f"\nat the default time step: loss {final['loss']:.4f}")
                print(table(final["numbers"]))
            params = parameters_for(best["values"])
            print(f"\nbase mass (derived): {generate.base_mass(params):.4f} kg")
            print("links:", json.dumps(params["links"], indent=1))
            print("gripper:", params["gripper"])
        finally:
            evaluator.close()
    if args.out is None:
        return 0
    Path(args.out).write_text(
        json.dumps(
            {
                "bounds": {n: BOUNDS[n][:2] for n in NAMES},
                "targets": {k: v[3] for k, v in TARGETS.items()},
                "dt": args.dt,
                "best": best,
                "default_dt_check": final,
                "robustness": checked,
                "history": evaluator.history,
            },
            indent=1,
        ),
        encoding="utf-8",
    )
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
