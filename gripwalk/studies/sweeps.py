"""Sweeps: many simulations over a grid of scenarios, serially, on local threads or
processes, or on Dask.

A sweep turns scenarios into one table (a :class:`pandas.DataFrame`), one row per
run: a stable ``run_id`` (a hash of the scenario's fields, :func:`run_id`), the
swept parameters, the run's summary metrics flattened into columns with their
units in the names (``max_force_N_1`` .. ``max_force_N_4``, ``detached_1`` ..;
:mod:`gripwalk.studies.columns`), ``status`` and ``error``, then every other
scenario parameter (a ``kp`` sweep's rows still say which ``seed``, ``dt`` and
robot they ran) and the provenance: ``gripwalk_version`` and ``model_hash`` (a
hash of the robot description's files, :func:`~gripwalk.studies.columns.model_hash`)::

    from gripwalk.scenario import Scenario
    from gripwalk.studies.sweeps import sweep

    base = Scenario.paper_comparison_2()
    frame = sweep(base, {"period": [1.0, 1.5, 2.0], "seed": [0, 1, 2]},
                  executor="processes", workers=2, results_path="sweep.csv")

Executors: ``"local"`` (the default: ``"threads"`` when the runs are native, that
is the default run function, the Euler integrator and a native kernel that builds
here, and the job is below :data:`LOCAL_THREADS_BELOW_STEPS` steps; else
``"processes"``, whose start-up a longer job repays, as they do not share the GIL
for the Python part of each run), ``"serial"`` (this process), ``"threads"`` (threads of
this process: the native kernel releases the GIL while it steps, so native runs use
every core with nothing to start or pickle; runs on the Python loop or a user's
``run_fn`` hold the GIL and gain little), ``"processes"`` (local worker processes; a
job of less than :data:`SERIAL_BELOW_STEPS` simulation steps in all runs in this
process when no ``workers`` count is given, as starting the workers would cost
more; the workers never re-run the caller's main script, so a script without an
``if __name__ == "__main__":`` guard, standard input, ``python -c`` and notebooks
all work), ``"dask"`` (:mod:`dask.distributed`: a
``LocalCluster`` when no ``address`` is given, else the scheduler at
``address="tcp://host:8786"``, so the same call runs on a cluster), or an existing
:class:`concurrent.futures.Executor` or :class:`distributed.Client`.

With ``results_path`` (``.csv`` or ``.parquet``) each finished run is written as
soon as it finishes, and a later sweep with the same path skips the runs already
there (by run id): an interrupted sweep loses only the runs that were in flight.
Several sweeps may share one results file at once: each write is locked, and
the file keeps the union of their rows, every run once (:class:`ResultStore`).
The run id depends on the scenario only, not on the code: start a new results
file after changing the model (the ``gripwalk_version`` and ``model_hash`` columns
say which rows were computed by what). Files written before the units were in the
column names (``peak_force``, ``max_force_1``) resume as well: their columns are
renamed when read, and the file is rewritten with the new names and columns at
the next finished run (the old rows' provenance left blank: it is unknown).

Besides the summary keys of :meth:`~gripwalk.analysis.results.SimulationResult.summary`,
each row has ``peak_force_N`` (the largest ``max_force`` over the grippers [N]),
``any_detached``, ``any_missed``, ``status`` (``"ok"`` or ``"error"``) and ``error`` (the
message of a :class:`~gripwalk.errors.GripwalkError` raised by the run, such as
a divergence; the row then holds what was simulated until then, if anything).

pandas is needed for the tables (``pip install gripwalk[dask]``); Dask only for
the ``"dask"`` executor.

This module holds :func:`sweep`, :func:`execute` (a sweep's rounds on given workers
and results file) and :class:`Execution`; the parts are in their own modules, and
their names import from here too: the run ids, the grid and the parameter columns
(:mod:`gripwalk.studies.sweep_grid`), what the workers run
(:mod:`gripwalk.studies.run_records`), the executors (:class:`Runner`,
:mod:`gripwalk.studies.executors`), the worker processes' start-up
(:mod:`gripwalk.studies.workers`) and the results file (:class:`ResultStore`,
:mod:`gripwalk.studies.result_store`).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gripwalk.scenario import Scenario

# the sweep's parts, here too for the scripts and studies that import them from here
from gripwalk.studies.executors import (  # noqa: F401
    DASK_CONNECT_TIMEOUT,
    EXECUTORS,
    LOCAL_THREADS_BELOW_STEPS,
    Runner,
    local_executor,
    total_steps,
)
from gripwalk.studies.result_store import RESULT_FORMATS, ResultStore, require_pandas  # noqa: F401
from gripwalk.studies.run_records import (  # noqa: F401
    RunFunction,
    flatten_summary,
    run_record,
    simulate_summary,
)
from gripwalk.studies.sweep_grid import (  # noqa: F401
    PARAMETER_COLUMNS,
    grid_scenarios,
    run_id,
    scenario_columns,
    swept_parameters,
)

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

#: A "processes" job of fewer simulation steps than this (all runs together; about a
#: second of computing natively) runs in this process, unless ``workers`` is given.
SERIAL_BELOW_STEPS = 100_000


# --- the sweep ------------------------------------------------------------------------


@dataclass(frozen=True)
class Execution:
    """Where and how a study runs its simulations: the options that :func:`sweep`,
    :func:`~gripwalk.studies.montecarlo.monte_carlo` and
    :func:`~gripwalk.studies.safe_speed.fastest_safe_period` share, written once.

    Each of them takes ``execution=Execution(...)``, or the same fields as keywords
    (``sweep(base, grid, executor="dask", workers=4)``).

    Attributes:
        executor: "local" (default: "threads" for native runs of less than
            :data:`LOCAL_THREADS_BELOW_STEPS` steps, else "processes";
            :func:`local_executor`), "serial", "threads", "processes", "dask", a
            :class:`concurrent.futures.Executor` or a :class:`distributed.Client`.
        workers: threads for "threads", processes for "processes" and a Dask
            ``LocalCluster`` (default: the number of CPUs).
        address: the Dask scheduler (``"tcp://host:8786"``); a ``LocalCluster``
            on this machine when None.
        results_path: a ``.csv`` or ``.parquet`` file; each finished run is written
            at once, and runs already in the file are not run again.
        progress: show a tqdm progress bar; None shows it on a terminal only.
        run_fn: a top-level function ``scenario -> summary dict`` run instead of
            the simulation (it must be importable by the workers).
        on_result: called in this process with each newly computed row, after it
            is written.
    """

    executor: Any = "local"
    workers: int | None = None
    address: str | None = None
    results_path: str | Path | None = None
    progress: bool | None = None
    run_fn: RunFunction | None = None
    on_result: Callable[[dict[str, Any]], None] | None = None

    @classmethod
    def of(cls, execution: Execution | None = None, **options: Any) -> Execution:
        """``execution`` (the defaults if None) with ``options`` (its fields) on top.

        Raises:
            TypeError: an option that is not a field, named with the known ones.
        """
        known = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise TypeError(
                f"unknown execution option {unknown[0]!r}; the options are: {', '.join(known)}"
            )
        base = execution if execution is not None else cls()
        return dataclasses.replace(base, **options) if options else base

    def runner(self) -> Runner:
        """The workers (a context manager; started on entry, stopped on exit)."""
        return Runner(self.executor, self.workers, self.address)

    def store(self) -> ResultStore:
        """The results file (or none)."""
        return ResultStore(self.results_path)


def sweep(
    scenario: Scenario | Sequence[Scenario],
    grid: Mapping[str, Sequence[Any]] | None = None,
    *,
    execution: Execution | None = None,
    **options: Any,
) -> pd.DataFrame:
    """Simulate every scenario of a grid (or a list) and tabulate the summaries.

    Args:
        scenario: a base scenario, or a list of scenarios.
        grid: scenario field -> values; the cartesian product is applied to each
            base scenario with :meth:`~gripwalk.scenario.Scenario.replace`.
        execution: where and how the runs go (:class:`Execution`); its fields may
            be given as keywords instead (``executor``, ``workers``, ``address``,
            ``results_path``, ``progress``, ``run_fn``, ``on_result``).

    Returns:
        One row per distinct scenario (in grid order): ``run_id``, the swept
        parameters, the flattened summary (units in the names: ``peak_force_N``
        ..), ``any_detached``, ``status``, ``error``, every other scenario field,
        ``gripwalk_version`` and ``model_hash``.

    Raises:
        ConfigurationError: a bad grid, executor, worker count or results path.
    """
    run = Execution.of(execution, **options)
    scenarios = grid_scenarios(scenario, grid)
    params = swept_parameters(scenarios, grid)
    store = run.store()
    with run.runner() as runner:
        return execute(scenarios, runner, store, params, run)


def execute(
    scenarios: Sequence[Scenario],
    runner: Runner,
    store: ResultStore,
    params: Sequence[str],
    execution: Execution,
    description: str = "sweep",
) -> pd.DataFrame:
    """Run the scenarios not yet in ``store`` on ``runner``; the table of all of them.

    The building block of :func:`sweep`, for studies that run several rounds on
    the same workers and results file (``execution``'s progress, run function and
    result callback apply).
    """
    progress, run_fn, on_result = execution.progress, execution.run_fn, execution.on_result
    from functools import partial

    from tqdm.auto import tqdm

    ids = [run_id(sc) for sc in scenarios]
    unique: dict[str, Scenario] = {}
    for rid, sc in zip(ids, scenarios, strict=True):
        unique.setdefault(rid, sc)
    todo = [rid for rid in unique if rid not in store]
    rows_params = {rid: scenario_columns(sc, params) for rid, sc in unique.items()}
    bar = tqdm(
        total=len(unique),
        initial=len(unique) - len(todo),
        desc=description,
        unit="run",
        disable=(not progress) if progress is not None else None,
        file=sys.stderr,
    )
    try:
        work = partial(run_record, run_fn=run_fn)
        pending = [unique[rid] for rid in todo]
        local = "processes"
        if runner.executor == "local" and pending:
            local = local_executor(pending, run_fn)
        if (
            runner.executor in ("local", "processes")
            and local == "processes"
            and not runner.workers_given
            and run_fn is None
            and total_steps(pending) < SERIAL_BELOW_STEPS
        ):  # a small job: starting the workers would cost more than the runs
            results = Runner("serial").map_unordered(work, pending)
        else:
            results = runner.map_unordered(work, pending, local)
        try:
            for i, metrics in results:
                rid = todo[i]
                record = _ordered({"run_id": rid, **rows_params[rid], **metrics}, params)
                store.add(record)
                bar.update(1)
                if on_result is not None:
                    on_result(record)
        except KeyboardInterrupt:
            runner.abort()  # do not wait for the runs in progress
            raise
        finally:
            results.close()
    finally:
        bar.close()
    return _frame(unique, store, rows_params, params)


def _ordered(row: Mapping[str, Any], params: Sequence[str]) -> dict[str, Any]:
    """A row's columns in table order: ``run_id``, the swept parameters, the metrics,
    ``status``, ``error``, the other scenario fields, the provenance."""
    from gripwalk.studies.columns import PROVENANCE

    tail = ("status", "error")
    head = ["run_id", *params]
    others = [f.name for f in fields(Scenario) if f.name not in params]
    metrics = [k for k in row if k not in (*head, *tail, *others, *PROVENANCE)]
    order = [*head, *metrics, *tail, *others, *PROVENANCE]
    return {k: row[k] for k in order if k in row}


def _frame(unique, store, rows_params, params) -> pd.DataFrame:
    from gripwalk.studies.columns import PROVENANCE

    pd = require_pandas()
    rows = []
    for rid in unique:
        stored = store.records[rid]
        # the parameters come from the scenario (the run id is its hash), the rest from
        # the store; a row of an older file has no provenance (NaN: unknown)
        rest = {k: v for k, v in stored.items() if k != "run_id" and k not in PARAMETER_COLUMNS}
        rest.update({k: stored.get(k, math.nan) for k in PROVENANCE})
        rows.append(_ordered({"run_id": rid, **rows_params[rid], **rest}, params))
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    frame = pd.DataFrame(rows, columns=list(_ordered(dict.fromkeys(columns), params)))
    frame["error"] = frame["error"].fillna("").astype(str)
    return frame
