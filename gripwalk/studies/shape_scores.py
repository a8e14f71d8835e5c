"""The score of a swing shape: its walks on the training seeds, simulated all at once,
and what :func:`~gripwalk.studies.gait_optimisation.optimize_gait` minimises.

:func:`score_shapes` gives each shape's :class:`ShapeScore` by one of the
:data:`OBJECTIVES` (the largest grip use, the force ratio to the spline's, or the
period of a safe walk), a walk that does not hold or does not run scoring above
every walk that holds (:data:`FAILURE_PENALTY`, :data:`FORCE_FAILURE_PENALTY`,
:data:`REFUSED_SCORE`); :func:`meets` says whether a score meets a target.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gripwalk.plan.swings import SwingShape
from gripwalk.scenario import Scenario

#: The objectives :func:`~gripwalk.studies.gait_optimisation.optimize_gait` knows.
OBJECTIVES = ("max_grip_use", "force_ratio", "fastest_period")
#: The periods the ``fastest_period`` objective searches by default [s] (the paper's
#: spline is safe from 1.1 s on Comparison II).
PERIOD_RANGE = (0.4, 2.0)
#: What a walk that does not hold adds to its ``max_grip_use`` score, for each failure.
FAILURE_PENALTY = 1.0
#: By ``fastest_period``, an unsafe walk's peak use above the safety factor counts up
#: to this (a run that flies off has a use without bound).
USE_EXCESS_CAP = 2.0
#: ... and to its ``force_ratio`` score (above any ratio a walk that holds reaches).
FORCE_FAILURE_PENALTY = 100.0
#: The score of a walk that does not run (its plan out of the legs' reach, a
#: divergence without a partial result): every failure's.
REFUSED_SCORE = {
    "max_grip_use": 2.0 + 3 * FAILURE_PENALTY,
    "force_ratio": 5 * FORCE_FAILURE_PENALTY,
    # (above the range's slowest, and above every walk that ran)
    "fastest_period": USE_EXCESS_CAP + 3 * FAILURE_PENALTY + 1.0,
}


@dataclass(frozen=True)
class ShapeScore:
    """A swing shape's score on the training seeds.

    Attributes:
        value: the objective (the worst seed's largest grip use, largest force ratio
            to the spline's, or by ``fastest_period`` the period of a safe walk; plus
            the penalties).
        uses: each seed's largest grip use.
        holds: each seed's walk held (no detachment, missed grasp or floating; the
            goal reached).
        peak_forces: each gripper's peak force over the seeds [N].
        seed_forces: each seed's peak force of each gripper [N].
        misses: each seed's largest distance from its foothold of a gripper's first
            missed grasp [m] (0: none missed; NaN: the walk did not run).
        period: the walk's period [s] (None in a checkpoint written before it was kept:
            the scenario's).
    """

    value: float
    uses: tuple[float, ...]
    holds: tuple[bool, ...]
    peak_forces: tuple[float, ...] = ()
    seed_forces: tuple[tuple[float, ...], ...] = ()
    misses: tuple[float, ...] = ()
    period: float | None = None


def meets(
    score: ShapeScore,
    spline: ShapeScore,
    by_force: bool = False,
    use_limit: float = 0.8,
    force_target: float = 0.5,
) -> bool:
    """Whether a walk holds on every seed, with every grip's peak use at most
    ``use_limit`` (or, ``by_force``, every gripper's peak force at most
    ``force_target`` times the ``spline``'s)."""
    if by_force:
        pairs = zip(score.peak_forces, spline.peak_forces, strict=True)
        within = all(f <= force_target * g for f, g in pairs)
    else:
        within = max(score.uses) <= use_limit
    return all(score.holds) and within


def shape_summary(scenario: Scenario) -> dict[str, Any] | None:
    """One walk's :meth:`~gripwalk.analysis.results.SimulationResult.summary` (of what was
    simulated, when it diverged), or None for a walk that did not run (its plan out
    of the legs' reach, a divergence without a partial result). The top-level
    function that worker processes and Dask workers import."""
    from gripwalk.errors import GripwalkError
    from gripwalk.studies.run_records import simulate_summary

    try:
        return simulate_summary(scenario)
    except GripwalkError as exc:
        partial = getattr(exc, "result", None)
        return None if partial is None else partial.summary()


def _summaries(scenarios: list[Scenario], workers: int | None, runner) -> list:
    """:func:`shape_summary` of each scenario, in order: on
    :func:`~gripwalk.engine.simulation.simulate_many`'s threads (no ``runner``, or a "local"
    or "threads" one), else on the runner's processes or Dask workers."""
    if not scenarios:
        return []
    if runner is None or runner.executor in ("local", "threads"):
        from gripwalk.engine.simulation import simulate_many

        out = []
        for result in simulate_many(scenarios, workers=workers, errors="return"):
            if isinstance(result, Exception):  # refused or diverged
                result = getattr(result, "result", None)
            out.append(None if result is None else result.summary())
        return out
    out = [None] * len(scenarios)
    for i, summary in runner.map_unordered(shape_summary, scenarios):
        out[i] = summary
    return out


def score_shapes(
    scenario: Scenario,
    shapes: Sequence[SwingShape | None],
    seeds: Sequence[int],
    workers: int | None = None,
    objective: str = "max_grip_use",
    reference: ShapeScore | None = None,
    runner=None,
    *,
    periods: Sequence[float] | None = None,
    safety_factor: float = 0.8,
    slowest: float | None = None,
    under_line: float | None = None,
) -> list[ShapeScore]:
    """Each shape's :class:`ShapeScore` on ``seeds`` (None: the scenario's own swings)
    by ``objective`` (:data:`OBJECTIVES`; "force_ratio" against ``reference``'s peak
    forces, seed by seed: the spline's score, else each shape its own;
    "fastest_period": the period where the walk is safe within ``safety_factor``, else
    above ``slowest``, the longest period searched: by default the longest of
    ``periods`` and :data:`PERIOD_RANGE`'s), all runs at once: on
    :func:`~gripwalk.engine.simulation.simulate_many`'s threads, or on a
    :class:`~gripwalk.studies.executors.Runner`'s worker processes or Dask cluster.
    ``periods``: each shape's period [s] (None: the scenario's). ``under_line``: a
    shape whose path goes further than this under the line between its footholds [in
    step heights; :meth:`~gripwalk.plan.swings.SwingShape.lowest`] is not simulated and
    scores as a walk that did not run (None: every shape runs)."""
    periods = [scenario.period] * len(shapes) if periods is None else [float(t) for t in periods]
    if slowest is None:
        slowest = max(PERIOD_RANGE[1], *periods) if periods else PERIOD_RANGE[1]
    scenarios = [
        scenario.at_period(period, seed=int(s), swing_shape=None if shape is None else shape.vector)
        for shape, period in zip(shapes, periods, strict=True)
        for s in seeds
    ]
    n = len(seeds)
    runs = [  # (a shape planned into the rock is not run)
        under_line is None or shape is None or shape.lowest()[0] >= -under_line
        for shape in shapes
        for _ in range(n)
    ]
    ran = iter(
        _summaries([sc for sc, go in zip(scenarios, runs, strict=True) if go], workers, runner)
    )
    summaries = [next(ran) if go else None for go in runs]
    scores = []
    for k in range(len(shapes)):
        uses, holds, values, peaks, misses = [], [], [], [], []
        for j, summary in enumerate(summaries[k * n : (k + 1) * n]):
            if summary is None:  # refused or diverged: fails on every count
                peaks.append(np.full(4, np.nan))
                uses.append(np.nan)
                misses.append(np.nan)
                holds.append(False)
                refused = REFUSED_SCORE[objective]
                values.append(refused + (slowest if objective == "fastest_period" else 0.0))
                continue
            force = np.asarray(summary["max_force"], dtype=float)
            peaks.append(force)
            misses.append(max((d for d in summary["miss_distance"] if d is not None), default=0.0))
            use = float(max(summary["max_grip_use"]))
            failures = sum(
                (
                    any(summary["missed"]),
                    bool(summary["floating"]),
                    not summary["goal_reached"],
                )
            )
            held = not any(summary["detached"]) and failures == 0
            uses.append(use)
            holds.append(held)
            if objective == "force_ratio":
                base = force if reference is None else np.asarray(reference.seed_forces[j])
                ratio = float(np.max(force / np.maximum(base, 1e-12)))
                failed = failures + any(summary["detached"])
                values.append(ratio + FORCE_FAILURE_PENALTY * failed)
            elif objective == "fastest_period":
                excess = min(max(use - safety_factor, 0.0), USE_EXCESS_CAP)
                safe = held and use <= safety_factor
                penalty = slowest + excess + FAILURE_PENALTY * failures
                values.append(periods[k] if safe else penalty)
            else:
                values.append(use + FAILURE_PENALTY * failures)
        peak = (
            tuple(float(f) for f in np.nanmax(np.array(peaks), axis=0))
            if any(np.isfinite(p).all() for p in peaks)
            else (float("nan"),) * 4
        )
        per_seed = tuple(tuple(float(f) for f in p) for p in peaks)
        scores.append(
            ShapeScore(
                max(values), tuple(uses), tuple(holds), peak, per_seed, tuple(misses), periods[k]
            )
        )
    return scores
