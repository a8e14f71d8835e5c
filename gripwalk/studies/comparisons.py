"""The paper's two comparisons (Sections 5.2 and 5.3), run and set beside its numbers.

Comparison I: spline against linear trajectories, T = 4 s, 2 cycles, goal 10 cm;
the paper reports gripper 2. Comparison II: spline trajectories, T = 2 s against
T = 1 s, 4 cycles, goal 20 cm; the paper reports gripper 3. All four runs walk
on the same seeded fractal terrain::

    from gripwalk.studies.comparisons import paper_runs, run_comparisons, compare

    runs = paper_runs(seed=0)
    results = run_comparisons(runs)          # {run key: SimulationResult}
    for row in compare(results):
        print(row.label, row.paper, row.gripwalk, row.difference)

The mean and max forces are those of :mod:`gripwalk.analysis.results` (:data:`DEFINITIONS`).

This module runs the four simulations (:func:`run_comparisons`); the paper's runs and
numbers and gripwalk's beside them are :mod:`gripwalk.studies.paper_numbers`', the
tables and the report :mod:`gripwalk.studies.comparison_report`'s, and their names
import from here too.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from gripwalk.analysis.results import SimulationResult
from gripwalk.scenario import Scenario

# the comparisons' parts, here too for the scripts and commands that import them from here
from gripwalk.studies.comparison_report import (  # noqa: F401
    CSV_COLUMNS,
    format_table,
    report_markdown,
    summary_rows,
    timeline_markdown,
    write_summary_csv,
)
from gripwalk.studies.paper_numbers import (  # noqa: F401
    ANCHOR_RULE_TEXT,
    DEFINITIONS,
    OUTCOME_NAMES,
    PAPER_PEAK_FORCE,
    PAPER_PEAK_GRIPPER,
    PAPER_PEAK_RUN,
    PAPER_PEAK_TIME,
    PAPER_REDUCTION,
    PAPER_VALUES,
    PEAK_TIME_TOLERANCE,
    RUN_KEYS,
    Comparison,
    Outcome,
    PaperRun,
    PaperValue,
    Timeline,
    compare,
    outcomes,
    outcomes_of,
    paper_runs,
    timeline,
)


def _simulate(scenario: Scenario) -> SimulationResult:
    from gripwalk.engine.simulation import simulate

    return simulate(scenario)


def default_workers(jobs: int) -> int:
    """Worker processes for ``jobs`` simulations: one per usable CPU, at most ``jobs``."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (not Linux)
        cpus = os.cpu_count() or 1
    return max(1, min(jobs, cpus))


def run_comparisons(
    runs: Sequence[PaperRun] | None = None,
    workers: int | None = None,
    progress: bool = True,
    on_done: Callable[[PaperRun, SimulationResult], None] | None = None,
) -> dict[str, SimulationResult]:
    """Simulate the runs, in parallel processes when there are two or more CPUs.

    Every simulation is deterministic, so the results do not depend on
    ``workers`` nor on the order in which runs finish.

    Args:
        runs: the runs (the paper's four if None).
        workers: processes; one per CPU up to the number of runs if None; 1 runs
            everything in this process.
        progress: show the progress: a tqdm bar (in simulated seconds) on a terminal,
            one line per finished run elsewhere (a log file).
        on_done: called with each run and its result as it finishes.

    Returns:
        The results keyed by run key, in the order of ``runs``.
    """
    from gripwalk.progress import stage_progress

    runs = list(runs) if runs is not None else paper_runs()
    workers = default_workers(len(runs)) if workers is None else max(1, int(workers))
    total = sum(r.scenario.duration + r.scenario.settle_time for r in runs)
    results: dict[str, SimulationResult] = {}
    with stage_progress(
        round(total, 2),
        "paper comparisons",
        "simulated s",
        progress,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} simulated s [{elapsed}<{remaining}]",
    ) as bar:

        def finished(run: PaperRun, result: SimulationResult) -> None:
            results[run.key] = result
            bar.set_postfix_str(run.key, refresh=False)
            bar.update(round(run.scenario.duration + run.scenario.settle_time, 2))
            if on_done is not None:
                on_done(run, result)

        if workers == 1:
            for run in runs:
                finished(run, _simulate(run.scenario))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = {pool.submit(_simulate, run.scenario): run for run in runs}
                for future in as_completed(futures):
                    finished(futures[future], future.result())
    return {run.key: results[run.key] for run in runs}
