"""The fastest gait that holds: optimise the swing's shape (issue 33).

:func:`optimize_gait` searches the swing shapes of
:class:`~gripwalk.plan.swings.SwingShape` (two quintics through an apex, the time the
path takes of the swing, its accelerations at lift-off, apex and touch-down; the
paper's spline is one point of it and the search starts there) for the one whose
walk pulls least on its grippers: the objective is the largest use of any grip over
the walk (``max_grip_use``: 1 breaks it) on every training seed, the worst seed's;
or (``force_ratio``) the largest of each gripper's peak force over the spline's peak
force of that gripper on the same seed (0.5: every gripper's peak force half the
spline's); or (``fastest_period``) the shortest period whose walk is safe on every
training seed (it holds, and every grip's peak use stays at most the safety factor:
under the paper's rule ``|F|`` at most that share of the holding force, as
:func:`~gripwalk.studies.safe_speed.fastest_safe_period` asks): the period is then
a 14th parameter of the search, in ``period_range``, and a walk that is not safe
scores above the slowest period of the range (by how much its peak use passes the
safety factor and how it failed), so the search first finds safety, then speed.
The gait's order, duty ratio, PD law and (but by ``fastest_period``) period stay the
scenario's, and so does the swing's clearance: its apex at least the scenario's step
height above the line between the footholds (``apex_height >= 1``).

A walk that does not hold scores above every walk that holds: by ``max_grip_use``
each of a missed grasp, floating and the goal not reached adds 1 (a detachment
already has a use >= 1, and a walk that holds one below 1); by ``force_ratio``
(whose ratios have no bound) each of them and a detachment adds
:data:`FORCE_FAILURE_PENALTY`.

The method is CMA-ES (the ``cma`` package, N. Hansen's reference implementation: a
derivative-free method for a dozen continuous parameters whose objective is a
simulation; bounds handled by the package), seeded, with the population's runs
(candidates x seeds) on :func:`~gripwalk.engine.simulation.simulate_many`'s threads, on
worker processes or on a Dask cluster (the sweeps' executors). A checkpoint file
(the search's state, pickled after every iteration) makes an interrupted search
resume where it stopped; Ctrl-C returns the best so far.

This module holds the search (:func:`optimize_gait`, its bounds, checkpoint and
result); a shape's score is :mod:`gripwalk.studies.shape_scores`' (:func:`score_shapes`,
:class:`ShapeScore`, :func:`meets`, the objectives and penalties), whose names import
from here too.
"""

from __future__ import annotations

import pickle
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gripwalk.errors import ConfigurationError, check_integer, check_number, require
from gripwalk.plan.swings import DIP_TOLERANCE, SWING_PARAMETERS, SwingShape
from gripwalk.scenario import Scenario

# the score of a shape, here too for the scripts and commands that import it from here
from gripwalk.studies.shape_scores import (  # noqa: F401
    FAILURE_PENALTY,
    FORCE_FAILURE_PENALTY,
    OBJECTIVES,
    PERIOD_RANGE,
    REFUSED_SCORE,
    USE_EXCESS_CAP,
    ShapeScore,
    meets,
    score_shapes,
    shape_summary,
)

#: The initial step of the period in the ``fastest_period`` objective's search [s]
#: (the periods it searches by default: :data:`PERIOD_RANGE`).
PERIOD_STEP = 0.15
#: The search's bounds of each parameter (:data:`~gripwalk.plan.swings.SWING_PARAMETERS`'
#: order) and its initial step (CMA-ES's standard deviation of that parameter).
BOUNDS = {
    "duration": (0.4, 1.0, 0.15),
    "apex_time": (0.2, 0.8, 0.1),
    "apex_advance": (0.1, 0.9, 0.1),
    "apex_height": (1.0, 2.0, 0.25),
    "apex_speed": (0.0, 3.0, 0.4),
    "lift_acceleration_along": (-60.0, 60.0, 8.0),
    "lift_acceleration_up": (-150.0, 150.0, 24.0),
    "apex_acceleration_before_along": (-60.0, 60.0, 8.0),
    "apex_acceleration_before_up": (-150.0, 150.0, 24.0),
    "apex_acceleration_after_along": (-60.0, 60.0, 8.0),
    "apex_acceleration_after_up": (-150.0, 150.0, 24.0),
    "land_acceleration_along": (-60.0, 60.0, 8.0),
    "land_acceleration_up": (-150.0, 150.0, 24.0),
}


@dataclass(frozen=True)
class GaitOptimum:
    """What :func:`optimize_gait` found.

    Attributes:
        shape: the best swing shape.
        score: its :class:`ShapeScore`.
        spline: the spline's score on the same seeds.
        scenario: the scenario searched (its period the one optimised for).
        seeds: the training seeds.
        objective: the objective's name.
        budget: the evaluations allowed (a shape on every seed is one).
        evaluations: the evaluations done.
        history: the best value after each iteration.
        status: "budget" (spent), "converged" (CMA-ES stopped on its own) or
            "interrupted" (Ctrl-C).
    """

    shape: SwingShape
    score: ShapeScore
    spline: ShapeScore
    scenario: Scenario
    seeds: tuple[int, ...]
    objective: str
    budget: int
    evaluations: int
    history: tuple[float, ...] = field(default_factory=tuple)
    status: str = "budget"

    def gait(self):
        """The optimum as a :class:`~gripwalk.plan.gait_files.Gait` (for
        :func:`~gripwalk.plan.gait_files.save_gait`), with how it was found."""
        from gripwalk.plan.gait_files import Gait, robot_of

        return Gait(
            self.shape,
            self.scenario.period,
            robot_of(self.scenario),
            {
                "objective": self.objective,
                "seeds": list(self.seeds),
                "budget": self.budget,
                "evaluations": self.evaluations,
                "status": self.status,
                "value": self.score.value,
                "spline_value": self.spline.value,
                "scenario": self.scenario.name,
                "method": "CMA-ES (cma)",
                "versions": versions(),
            },
        )


def versions() -> dict[str, str]:
    """The versions of gripwalk and of the packages a gait's search depends on."""
    import importlib.metadata as metadata

    from gripwalk import __version__

    out = {"gripwalk": __version__}
    for name in ("pin", "numpy", "cma"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def optimize_gait(
    scenario: Scenario,
    *,
    seeds: Sequence[int] = (0, 1, 2, 3),
    objective: str = "max_grip_use",
    budget: int = 300,
    population: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    executor: Any = "local",
    address: str | None = None,
    checkpoint: str | Path | None = None,
    progress: bool = False,
    safety_factor: float = 0.8,
    period_range: tuple[float, float] = PERIOD_RANGE,
    start: SwingShape | None = None,
) -> GaitOptimum:
    """The swing shape whose walk of ``scenario`` pulls least on its grippers (or, by
    ``fastest_period``, the swing shape and period of the fastest safe walk).

    Args:
        scenario: the walk (its period, gait, robot, terrain, gripper); its seed is
            replaced by each of ``seeds``.
        seeds: the training terrain seeds.
        objective: one of :data:`OBJECTIVES`.
        safety_factor: by ``fastest_period``: the peak use of every grip a safe walk
            stays at or below, in (0, 1] (``fastest_safe_period``'s).
        period_range: by ``fastest_period``: the periods searched ``(shortest,
            longest)`` [s]; the search starts at the scenario's period, inside it.
        start: the shape the search starts from (default: the spline; for example
            the optimum of another objective, a gait known to be safe), inside
            :data:`BOUNDS`; it costs one evaluation more than the spline, which is
            always scored (the reference of every verdict).
        budget: the shapes evaluated at most (each on every seed), >= 1: the spline,
            then whole populations while one fits.
        population: CMA-ES's population (default: the package's, 4 + 3 ln 13 = 11).
        seed: CMA-ES's random seed (the search is reproducible).
        workers: threads, worker processes or Dask workers of the runs (default:
            the CPUs).
        executor: where each population's runs go: "local" or "threads"
            (:func:`~gripwalk.engine.simulation.simulate_many`'s threads of this process),
            "serial", "processes", "dask" (a cluster at ``address``, else a
            ``LocalCluster`` of ``workers`` processes), a
            :class:`concurrent.futures.Executor` or a :class:`distributed.Client`:
            the executors of the sweeps (:class:`~gripwalk.studies.executors.Runner`),
            started once for the whole search. The search's result does not depend
            on it.
        address: the Dask scheduler (``"tcp://host:8786"``), with ``executor="dask"``.
        checkpoint: a file the search's state is saved to after each iteration, and
            resumed from when it exists.
        progress: a progress bar (tqdm) with the best value so far.

    Returns:
        A :class:`GaitOptimum`.

    Raises:
        ConfigurationError: an unknown objective or executor, a bad budget,
            population, seed list, safety factor or period range (one that excludes
            the scenario's period, where the search starts), or a checkpoint of
            another search (before any simulation).
    """
    import cma

    from gripwalk.studies.executors import Runner

    require(
        objective in OBJECTIVES,
        f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}",
    )
    budget = check_integer("budget", budget, minimum=1)
    if population is not None:
        population = check_integer("population", population, minimum=2)
    seed = check_integer("seed", seed, minimum=0)
    seeds = tuple(check_integer("seeds", s, minimum=0) for s in seeds)
    require(len(seeds) > 0, "seeds must name at least one terrain seed")
    check_number("period", scenario.period, "s", minimum=0, strict=True)
    factor = check_number("safety_factor", safety_factor, minimum=0, strict=True)
    require(factor <= 1.0, f"safety_factor must be in (0, 1], got {safety_factor!r}")
    lower, upper, steps = (np.array([BOUNDS[n][i] for n in SWING_PARAMETERS]) for i in range(3))
    begin = SwingShape.spline() if start is None else start
    if not isinstance(begin, SwingShape):
        raise ConfigurationError(f"start must be a SwingShape, got {type(start).__name__}")
    start = np.asarray(begin.vector, dtype=float)
    outside = [
        f"{name} = {value:g} (bounds {low:g} to {high:g})"
        for name, value, low, high in zip(SWING_PARAMETERS, start, lower, upper, strict=True)
        if not low <= value <= high
    ]
    if outside:
        raise ConfigurationError(
            f"the search's start is outside its bounds: {', '.join(outside)} "
            "(gait_optimisation.BOUNDS)"
        )
    own_start = begin != SwingShape.spline()
    require(
        budget >= 1 + own_start,
        f"budget must be >= 2 with a start of one's own (the spline and the start), got {budget}",
    )
    key = (scenario.to_dict(), seeds, objective, budget, population, seed)
    if own_start:
        key = (*key, tuple(start))
    by_period = objective == "fastest_period"
    shortest = longest = scenario.period
    if by_period:  # the period is the search's 14th parameter
        shortest, longest = check_period_range(period_range, scenario.period)
        lower, upper = np.append(lower, shortest), np.append(upper, longest)
        steps, start = np.append(steps, PERIOD_STEP), np.append(start, scenario.period)
        key = (*key, factor, (shortest, longest))
    scoring = {"safety_factor": factor, "slowest": longest, "under_line": DIP_TOLERANCE}
    path = Path(checkpoint) if checkpoint is not None else None
    if path is not None and not path.parent.is_dir():
        raise ConfigurationError(f"checkpoint {path}: its folder {path.parent} does not exist")
    state = _resume(path, key)
    with Runner(executor, workers, address) as runner:  # (started once)
        if state is None:
            options = {
                "bounds": [list(lower), list(upper)],
                "CMA_stds": list(steps),
                "seed": seed + 1,  # (cma takes 0 as "from the clock")
                # the search's own generator (pickled with it: a resumed search draws on)
                "randn": np.random.RandomState(seed + 1).randn,
                "maxfevals": budget,
                "verbose": -9,
            }
            if population is not None:
                options["popsize"] = population
            es = cma.CMAEvolutionStrategy(list(start), 1.0, options)
            try:
                spline = score_shapes(
                    scenario,
                    [SwingShape.spline()],
                    seeds,
                    workers,
                    objective,
                    runner=runner,
                    **scoring,
                )[0]
                first = spline
                if own_start:
                    first = score_shapes(
                        scenario, [begin], seeds, workers, objective, spline, runner, **scoring
                    )[0]
            except KeyboardInterrupt:  # (nothing to keep yet: stop the workers at once)
                runner.abort()
                raise
            state = {
                "key": key,
                "es": es,
                "spline": spline,
                "best": (first.value, start, first),
                "history": [],
                "evaluations": 1 + own_start,
            }
        bar = _bar(progress, budget, state["evaluations"])
        status = "budget"
        try:
            while state["evaluations"] + state["es"].popsize <= budget:
                es = state["es"]
                if es.stop() and not set(es.stop()) <= {"maxfevals"}:
                    status = "converged"
                    break
                asked = es.ask()
                points = [np.clip(x, lower, upper) for x in asked]
                shapes = [SwingShape.from_vector(x[: len(SWING_PARAMETERS)]) for x in points]
                periods = [float(x[-1]) for x in points] if by_period else None
                scores = score_shapes(
                    scenario,
                    shapes,
                    seeds,
                    workers,
                    objective,
                    state["spline"],
                    runner,
                    periods=periods,
                    **scoring,
                )
                es.tell(asked, [s.value for s in scores])
                state["evaluations"] += len(shapes)
                for point, score in zip(points, scores, strict=True):
                    if score.value < state["best"][0]:
                        state["best"] = (score.value, tuple(float(x) for x in point), score)
                state["history"].append(state["best"][0])
                _save(path, state)
                if bar is not None:
                    bar.update(len(shapes))
                    bar.set_postfix(best=f"{state['best'][0]:.3f}")
        except KeyboardInterrupt:
            status = "interrupted"
            runner.abort()  # (worker processes stop now, not after their runs)
        finally:
            if bar is not None:
                bar.close()
        value, vector, score = state["best"]
        return GaitOptimum(
            shape=SwingShape.from_vector(vector[: len(SWING_PARAMETERS)]),
            score=score,
            spline=state["spline"],
            scenario=scenario.at_period(float(vector[-1])) if by_period else scenario,
            seeds=seeds,
            objective=objective,
            budget=budget,
            evaluations=state["evaluations"],
            history=tuple(state["history"]),
            status=status,
        )


def check_period_range(
    period_range: Any, start: float, name: str = "period_range"
) -> tuple[float, float]:
    """``(shortest, longest)`` of ``period_range`` [s], checked to hold ``start`` (the
    scenario's period, where the search starts); ``name``: the parameter (or flag) the
    one-line error names."""
    try:
        shortest, longest = (float(t) for t in period_range)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"{name} must be two periods (shortest, longest) [s], got {period_range!r}"
        ) from None
    require(
        np.isfinite([shortest, longest]).all() and 0 < shortest < longest,
        f"{name} must be (shortest, longest) with 0 < shortest < longest [s], got {period_range!r}",
    )
    require(
        shortest <= start <= longest,
        f"{name} ({shortest:g}, {longest:g}) s excludes the scenario's period "
        f"{start:g} s, where the search starts; widen it or set the period inside it",
    )
    return shortest, longest


def _resume(path: Path | None, key: Any) -> dict | None:
    """The search state saved at ``path`` (None: none there)."""
    if path is None or not path.exists():
        return None
    try:
        with path.open("rb") as f:
            state = pickle.load(f)
    except Exception as exc:  # (a file of another program or of an older cma)
        raise ConfigurationError(f"checkpoint {path}: cannot be read ({exc})") from None
    if not isinstance(state, dict) or state.get("key") != key:
        raise ConfigurationError(
            f"checkpoint {path} is of another search (its scenario, seeds, objective, "
            "budget, population, seed, safety factor or period range differ); remove it "
            "or give another file"
        )
    return state


def _save(path: Path | None, state: dict) -> None:
    """Save the search state to ``path`` (written aside, then moved: never half)."""
    if path is None:
        return
    aside = path.with_name(path.name + ".part")
    try:
        with aside.open("wb") as f:
            pickle.dump(state, f)
        aside.replace(path)
    except OSError as exc:
        raise ConfigurationError(f"checkpoint {path}: cannot be written ({exc})") from None


def _bar(progress: bool, budget: int, done: int):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=budget, initial=done, desc="optimize", unit="shape")
