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
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import csv
import dataclasses
import hashlib
import io
import itertools
import json
import logging
import math
import multiprocessing
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gripwalk import registry
from gripwalk.errors import ConfigurationError, GripwalkError
from gripwalk.scenario import Scenario

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

#: The executors known by name.
EXECUTORS = ("local", "serial", "threads", "processes", "dask")
#: How long a Dask scheduler given by address has to answer [s].
DASK_CONNECT_TIMEOUT = 5.0
#: A "processes" job of fewer simulation steps than this (all runs together; about a
#: second of computing natively) runs in this process, unless ``workers`` is given.
SERIAL_BELOW_STEPS = 100_000
#: A "local" job of native runs with fewer simulation steps than this (all runs
#: together; about 20 s of computing natively) runs on threads; a longer one on worker
#: processes. Each native run still spends about 40 % of its time in Python, holding
#: the GIL, so threads reach about 1.5-1.7x on 2 cores and processes about 1.9x once
#: started (about 1 s): beyond about this many steps the start-up is repaid.
LOCAL_THREADS_BELOW_STEPS = 2_000_000
#: Suffixes of the results files.
RESULT_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}

#: A run function: a scenario in, a summary dict out (see ``simulate(...).summary()``).
RunFunction = Callable[[Scenario], Mapping[str, Any]]


# --- identities and grids -------------------------------------------------------------


def run_id(scenario: Scenario) -> str:
    """A stable id of a scenario: 16 hex digits of the SHA-256 of its fields as JSON.

    The same scenario gives the same id in every process and Python session.
    """
    text = json.dumps(scenario.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def grid_scenarios(
    scenario: Scenario | Sequence[Scenario], grid: Mapping[str, Sequence[Any]] | None = None
) -> list[Scenario]:
    """The cartesian product of ``grid`` applied to each base scenario.

    Args:
        scenario: a base scenario or a list of them.
        grid: scenario field -> the values it takes; the last field varies fastest.

    Raises:
        ConfigurationError: an unknown field, an empty list of values, or a value
            the scenario does not allow (the message names the field).
    """
    bases = [scenario] if isinstance(scenario, Scenario) else list(scenario)
    for base in bases:
        if not isinstance(base, Scenario):
            raise ConfigurationError(f"sweep scenarios must be Scenario objects, got {base!r}")
    if not grid:
        return bases
    known = {f.name for f in fields(Scenario)}
    for key in grid:
        if key not in known:
            raise ConfigurationError(
                f"grid parameter {key!r} is not a scenario parameter; known: "
                + ", ".join(sorted(known))
            )
    values = {key: _grid_values(key, grid[key]) for key in grid}
    keys = list(values)
    return [
        base.replace(**dict(zip(keys, combo, strict=True)))
        for base in bases
        for combo in itertools.product(*(values[k] for k in keys))
    ]


def _grid_values(key: str, values: Any) -> list[Any]:
    """A grid's values as a list of plain Python values (numpy scalars unwrapped)."""
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
        raise ConfigurationError(
            f"grid[{key!r}] must be a non-empty list of values, got {values!r}"
        )
    out = [v.item() if hasattr(v, "item") and hasattr(v, "dtype") else v for v in values]
    if not out:
        raise ConfigurationError(
            f"grid[{key!r}] must be a non-empty list of values, got {values!r}"
        )
    return out


def swept_parameters(
    scenarios: Sequence[Scenario], grid: Mapping[str, Sequence[Any]] | None = None
) -> list[str]:
    """The parameter columns of a sweep: the grid's fields, then any other field that varies."""
    names = list(grid or {})
    if scenarios:
        first, *rest = (sc.to_dict() for sc in scenarios)
        names += [
            f.name
            for f in fields(Scenario)
            if f.name not in names and any(d[f.name] != first[f.name] for d in rest)
        ]
    return names


# --- what runs in the workers ---------------------------------------------------------


def simulate_summary(scenario: Scenario) -> dict[str, Any]:
    """The default run function: ``simulate(scenario).summary()``."""
    from gripwalk.engine.simulation import simulate

    return simulate(scenario).summary()


def run_record(scenario: Scenario, run_fn: RunFunction | None = None) -> dict[str, Any]:
    """Run one scenario and flatten its summary into a row (plain Python values).

    A :class:`~gripwalk.errors.GripwalkError` raised by the run gives a row with
    ``status = "error"`` and its message (plus the partial summary a
    :class:`~gripwalk.errors.SimulationDivergedError` carries); any other
    exception propagates. The row ends with the provenance of the worker that ran
    it: ``gripwalk_version`` and ``model_hash``
    (:func:`~gripwalk.studies.columns.model_hash`). This is the top-level function
    that worker processes and Dask workers import.
    """
    from gripwalk import __version__
    from gripwalk.studies.columns import model_hash

    run_fn = run_fn or simulate_summary
    try:
        record = flatten_summary(run_fn(scenario))
        record["status"], record["error"] = "ok", ""
    except GripwalkError as exc:
        record = {}
        partial = getattr(exc, "result", None)
        if partial is not None:
            try:
                record = flatten_summary(partial.summary())
            except Exception:  # a partial result is a bonus, never required
                record = {}
        record["status"], record["error"] = "error", f"{type(exc).__name__}: {exc}"
    record["gripwalk_version"] = __version__
    record["model_hash"] = model_hash(scenario)
    return record


def flatten_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A summary dict as flat columns: a key with a unit gets it in its name
    (:func:`~gripwalk.studies.columns.metric_name`: ``max_force`` -> ``max_force_N``),
    lists become ``key_1 .. key_n`` (``max_force_N_1`` ..), None becomes NaN.

    Adds ``peak_force_N`` (max over grippers of ``max_force`` [N]), ``any_detached``
    and ``any_missed`` when the summary has ``max_force``, ``detached`` and ``missed``.
    """
    from gripwalk.studies.columns import metric_name

    out: dict[str, Any] = {}
    for key, value in summary.items():
        key = metric_name(key)
        if isinstance(value, (list, tuple)):
            for i, item in enumerate(value, start=1):
                out[f"{key}_{i}"] = _scalar(item)
        elif not isinstance(value, Mapping):
            out[key] = _scalar(value)
    if "max_force" in summary:
        forces = [float(f) for f in summary["max_force"]]
        out["peak_force_N"] = max(forces) if forces else math.nan
    if "detached" in summary:
        out["any_detached"] = bool(any(summary["detached"]))
    if "missed" in summary:
        out["any_missed"] = bool(any(summary["missed"]))
    return out


def _scalar(value: Any) -> Any:
    if value is None:
        return math.nan
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        return value.item()
    return value


def _parameter_value(value: Any) -> Any:
    """A scenario field as a table cell: tuples as "a,b,c", None as NaN."""
    if value is None:
        return math.nan
    if isinstance(value, (list, tuple)):
        return ",".join(str(v) for v in value)
    return value


# --- executors ------------------------------------------------------------------------


class Runner:
    """Runs a function over items on one executor, yielding results as they finish.

    A context manager that owns what it started (a process pool, a Dask client and
    cluster) and keeps it for every :meth:`map_unordered` call, so a study with
    many rounds (a bisection) starts its workers once.

    Args:
        executor: "local", "serial", "threads", "processes", "dask", a
            :class:`concurrent.futures.Executor` or a :class:`distributed.Client`
            (the last two are not closed). "local" is "threads" or "processes" as
            :func:`execute` decides for each round's runs (:func:`local_executor`).
        workers: threads for "threads", worker processes for "processes" and a Dask
            ``LocalCluster`` (default: the number of CPUs).
        address: a Dask scheduler address (``"tcp://host:8786"``) for "dask";
            a ``LocalCluster`` is started when None.
    """

    def __init__(self, executor: Any = "local", workers: int | None = None, address=None):
        if isinstance(executor, str) and executor not in EXECUTORS:
            raise ConfigurationError(
                f"executor must be one of {', '.join(map(repr, EXECUTORS))} (or an Executor "
                f"or a dask Client), got {executor!r}"
            )
        if workers is not None and (
            not isinstance(workers, int) or isinstance(workers, bool) or workers < 1
        ):
            raise ConfigurationError(f"workers must be an integer >= 1, got {workers!r}")
        if address is not None and executor != "dask":
            raise ConfigurationError(
                f"address is for the 'dask' executor only, got address={address!r} "
                f"with executor={executor!r}"
            )
        self.executor = executor
        self.workers_given = workers is not None
        self.workers = workers or os.cpu_count() or 1
        self.address = address
        self._pool: Any = None
        self._threads: concurrent.futures.ThreadPoolExecutor | None = None
        self._client: Any = None
        self._owned: list[Any] = []

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()

    @property
    def kind(self) -> str:
        """ "serial", "futures" or "dask" ("local" is "futures")."""
        if self.executor == "serial":
            return "serial"
        if self.executor in ("local", "threads", "processes") or isinstance(
            self.executor, concurrent.futures.Executor
        ):
            return "futures"
        return "dask"

    def close(self) -> None:
        """Close what this runner started (pending work is cancelled)."""
        while self._owned:
            thing = self._owned.pop()
            if isinstance(thing, concurrent.futures.Executor):
                thing.shutdown(wait=True, cancel_futures=True)
            else:
                thing.close()
        self._pool = self._threads = self._client = None

    def abort(self) -> None:
        """Stop the worker processes this runner started now, runs in progress included.

        For an interruption: the pool's pending calls fail (they are not waited for).
        Threads cannot be stopped: their calls not yet started are cancelled, and
        the runs in progress finish in the background.
        """
        if self._threads is not None:
            self._threads.shutdown(wait=False, cancel_futures=True)
            self._owned.remove(self._threads)
            self._threads = None
        if self._pool is not None:
            with _quiet_cancelled_futures():
                _terminate_workers(self._pool)
                self._pool.shutdown(wait=True)  # the workers are gone: this returns at once
            self._owned.remove(self._pool)
            self._pool = None

    def map_unordered(
        self, fn: Callable, items: Sequence[Any], local: str = "processes"
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(item))`` as each call finishes (completion order).

        ``local`` ("threads" or "processes") is where the calls of a "local" runner
        go. Closing the iterator early (an exception in the loop that consumes it, a
        ``KeyboardInterrupt``) cancels the calls not yet started.
        """
        if not items:
            return
        mode = local if self.executor == "local" else self.executor
        if mode == "serial" or (mode in ("threads", "processes") and len(items) == 1):
            for i, item in enumerate(items):
                yield i, fn(item)
        elif self.kind == "futures":
            yield from self._map_futures(fn, items, mode)
        else:
            yield from self._map_dask(fn, items)

    def _map_futures(self, fn, items, mode: Any = "processes"):
        if isinstance(self.executor, concurrent.futures.Executor):
            pool = self.executor
        elif mode == "threads":
            if self._threads is None:
                self._threads = concurrent.futures.ThreadPoolExecutor(
                    max_workers=self.workers, thread_name_prefix="gripwalk-run"
                )
                self._owned.append(self._threads)
            pool = self._threads
        else:
            if self._pool is None:
                self._pool = concurrent.futures.ProcessPoolExecutor(
                    max_workers=self.workers,
                    mp_context=_worker_context(),
                    initializer=_start_worker,
                    initargs=(registry.plugin_sources(),),
                )
                self._owned.append(self._pool)
            pool = self._pool
        with _main_script_kept_from_workers(fn):  # the workers start in submit
            futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
        try:
            for future in concurrent.futures.as_completed(futures):
                try:
                    result = future.result()
                except concurrent.futures.process.BrokenProcessPool:
                    _explain_broken_pool(fn)
                    raise
                yield futures[future], result
        finally:
            for future in futures:
                future.cancel()

    def _map_dask(self, fn, items):
        from distributed import as_completed

        client = self._dask_client()
        futures = [client.submit(fn, item, pure=False) for item in items]
        index = {future.key: i for i, future in enumerate(futures)}
        try:
            for future in as_completed(futures):
                yield index[future.key], future.result()
        finally:
            client.cancel([f for f in futures if not f.done()])

    def _dask_client(self):
        if self._client is not None:
            return self._client
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - depends on the environment
            raise ConfigurationError(
                "executor 'dask' needs dask.distributed: pip install gripwalk[dask]"
            ) from None
        if isinstance(self.executor, Client):
            self._client = self.executor
        elif self.address is not None:
            try:
                self._client = Client(self.address, timeout=DASK_CONNECT_TIMEOUT)
            except (OSError, TimeoutError) as exc:  # distributed raises both kinds
                raise ConfigurationError(
                    f"address {self.address!r}: no Dask scheduler answered within "
                    f"{DASK_CONNECT_TIMEOUT:g} s ({type(exc).__name__}); start one "
                    "(`dask scheduler`) or check the address"
                ) from None
            self._owned.append(self._client)
        else:
            with _interrupts_ignored():  # the workers inherit it: Ctrl-C is the parent's
                cluster = LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,  # no warnings of cancelled runs on Ctrl-C
                )
            self._owned.append(cluster)
            self._client = Client(cluster)
            self._owned.append(self._client)
        return self._client


@contextlib.contextmanager
def _interrupts_ignored() -> Iterator[None]:
    """SIGINT ignored while processes are started (a Ctrl-C at a terminal reaches the whole
    process group: the parent alone handles it, and stops the workers it started)."""
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set signal handlers
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _defined_in_main(fn: Callable) -> bool:
    """Whether ``fn`` (or a function bound in a ``functools.partial``) lives in ``__main__``:
    the workers then need the caller's main script to find it."""
    import functools

    parts: list[Any] = [fn]
    if isinstance(fn, functools.partial):
        parts = [fn.func, *fn.args, *fn.keywords.values()]
    return any(getattr(part, "__module__", None) == "__main__" for part in parts)


@contextlib.contextmanager
def _main_script_kept_from_workers(fn: Callable) -> Iterator[None]:
    """Worker processes started meanwhile do not re-run the caller's main script.

    "forkserver" and "spawn" workers run the parent's ``__main__`` file again (as
    ``__mp_main__``) to find functions defined there. A script without an ``if
    __name__ == "__main__":`` guard then starts its study again in every worker,
    and a script read from standard input cannot be run again at all. The default
    run function lives in gripwalk, so the workers need no main script: it is
    hidden from them while they start (unless ``fn`` comes from ``__main__``).
    """
    main = sys.modules.get("__main__")
    if main is None or _defined_in_main(fn):
        yield
        return
    names = ("__file__", "__spec__")
    saved = {name: main.__dict__[name] for name in names if name in main.__dict__}
    main.__dict__.pop("__file__", None)
    main.__dict__["__spec__"] = None
    try:
        yield
    finally:
        for name in names:
            main.__dict__.pop(name, None)
        main.__dict__.update(saved)


def _explain_broken_pool(fn: Callable) -> None:
    """A pool whose workers died at start because they re-ran a guard-less main script."""
    main = sys.modules.get("__main__")
    script = getattr(main, "__file__", None)
    if _defined_in_main(fn) and script is not None:
        raise ConfigurationError(
            f"the worker processes could not start: the run function is defined in "
            f"{script}, which every worker runs again; put the study under "
            '`if __name__ == "__main__":` or define the function in a module, or use '
            "executor='serial'"
        ) from None


def local_executor(scenarios: Sequence[Scenario], run_fn: RunFunction | None = None) -> str:
    """Where the "local" executor runs ``scenarios``: "threads" when every run is native
    (the default run function, the Euler integrator, a native kernel that builds and
    loads here: it is compiled on first use) and they have fewer than
    :data:`LOCAL_THREADS_BELOW_STEPS` steps together, else "processes"."""
    if run_fn is not None or any(sc.integrator != "euler" for sc in scenarios):
        return "processes"
    if total_steps(scenarios) >= LOCAL_THREADS_BELOW_STEPS:
        return "processes"
    from gripwalk.engine import native

    try:
        native.ensure()
    except native.NativeError:
        return "processes"
    return "threads"


def total_steps(scenarios: Sequence[Scenario]) -> float:
    """The simulation steps of all the scenarios together (their duration and settling)."""
    return sum((sc.duration + sc.settle_time) / sc.dt for sc in scenarios)


def _start_worker(plugins: Sequence[str] = ()) -> None:
    """A worker process leaves Ctrl-C to the parent, which stops it (no tracebacks),
    and loads the parent's plugins (:func:`gripwalk.registry.plugin_sources`: their
    names are valid in its scenarios)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for source in plugins:
        registry.load_plugin(source)


def _worker_context() -> multiprocessing.context.BaseContext:
    """Workers forked from a server that has imported gripwalk once ("forkserver", so
    a worker starts in milliseconds, not the second an import of Pinocchio and SciPy
    takes); "spawn" where there is no forkserver."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["gripwalk.engine.simulation", "gripwalk.studies.sweeps"])
    return context


@contextlib.contextmanager
def _quiet_cancelled_futures() -> Iterator[None]:
    """No traceback from a process pool's manager thread when its workers are stopped.

    It marks every call still queued as failed, and a call already cancelled (by
    the interruption) refuses that with ``InvalidStateError`` in the thread, which
    Python prints. Those calls are abandoned on purpose: nothing is lost.
    """
    previous = threading.excepthook

    def hook(args: threading.ExceptHookArgs) -> None:
        if not issubclass(args.exc_type, concurrent.futures.InvalidStateError):
            previous(args)

    threading.excepthook = hook
    try:
        yield
    finally:
        threading.excepthook = previous


def _terminate_workers(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Stop a process pool's workers now (Python 3.14 has a method for it)."""
    terminate = getattr(pool, "terminate_workers", None)
    if terminate is not None:  # pragma: no cover - Python >= 3.14
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()


# --- results files --------------------------------------------------------------------


class ResultStore:
    """The rows of a sweep by run id, mirrored to a CSV or Parquet file when given a path.

    CSV rows are appended one line per finished run; a Parquet file is rewritten
    (to a temporary file, then renamed) after each run, which costs more as the
    table grows: prefer CSV for sweeps of many thousand runs. A last CSV line cut short
    by an interruption is dropped when the file is opened again.

    Several sweeps (processes, machines sharing a folder with working locks) may
    write to one file at once: every write holds a lock on the file (a hidden
    ``.NAME.lock`` file beside it, :mod:`filelock`), first reads the rows the
    others added since, writes nothing for a run already there, and rewrites the
    file through a temporary file of a unique name. The file ends with the union
    of the rows, each run once.
    """

    def __init__(self, path: str | Path | None = None) -> None:
        self.path = Path(path) if path is not None else None
        self.format = None
        self.records: dict[str, dict[str, Any]] = {}
        self.columns: list[str] = []
        self._seen: tuple[int, int, int] | None = None  # the file as last read or written
        self._stale = False  # the file's header has old column names: rewrite, not append
        if self.path is not None:
            self.format = RESULT_FORMATS.get(self.path.suffix.lower())
            if self.format is None:
                raise ConfigurationError(
                    f"results_path must end in {', '.join(RESULT_FORMATS)}, got {str(path)!r}"
                )
            from gripwalk.analysis.outputs import check_output

            check_output(self.path, tuple(RESULT_FORMATS), "results_path", "results table")
            if self.path.exists():
                with self._locked(create=False):
                    self._sync()

    def __contains__(self, rid: str) -> bool:
        return rid in self.records

    def __len__(self) -> int:
        return len(self.records)

    def add(self, record: dict[str, Any]) -> None:
        """Store one row (it must have a ``run_id``) and write it to the file.

        A row whose run is already in the file (another sweep on the same file
        wrote it meanwhile) is not written again; the stored row is kept. Columns
        of the names from before the units were in them (``peak_force``) are
        stored under their names of now (``peak_force_N``).
        """
        from gripwalk.studies.columns import upgrade_column

        record = {upgrade_column(key): value for key, value in record.items()}
        if self.path is None:
            self.records[record["run_id"]] = record
            self.columns += [key for key in record if key not in self.columns]
            return
        with self._locked():
            self._sync()
            if record["run_id"] in self.records:
                return
            self.records[record["run_id"]] = record
            new = [key for key in record if key not in self.columns]
            if self.format == "csv" and not new and self._seen is not None and not self._stale:
                with self.path.open("a", newline="", encoding="utf-8") as handle:
                    handle.write(_csv_line([record.get(c) for c in self.columns]))
                    handle.flush()
            else:
                self.columns += new
                self._rewrite()
                self._stale = False
            self._seen = _identity(self.path)

    @contextlib.contextmanager
    def _locked(self, create: bool = True) -> Iterator[None]:
        """Hold the file's lock (a folder where no lock file can be made is read unlocked)."""
        from filelock import FileLock

        if create:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(self.path.with_name(f".{self.path.name}.lock")))
        try:
            lock.acquire()
        except OSError:
            if create:
                raise
            yield  # a read-only folder: nobody can write there either
            return
        try:
            yield
        finally:
            lock.release()

    def _sync(self) -> None:
        """Take in the rows that other writers added to the file since it was last seen."""
        seen = _identity(self.path)
        if seen is None or seen == self._seen:
            return
        if self.format == "csv":
            before = self._seen
            data = _whole_lines(self.path)
            if before is not None and seen[0] == before[0] and before[1] <= len(data):
                tail = data[before[1] :]  # only rows were appended since
                if tail:
                    self._take(_csv_line(self.columns).encode("utf-8") + tail)
            elif data.strip():
                self._take(data, replace_columns=True)
        else:
            self._take(None, replace_columns=True)
        self._seen = _identity(self.path)

    def _take(self, data: bytes | None, replace_columns: bool = False) -> None:
        """Add the rows of CSV ``data`` (or of the Parquet file when None) to the records."""
        pd = _pandas()
        if data is not None:
            # pandas 3 parses floats exactly by default (and deprecates the option)
            exact = (
                {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
            )
            frame = pd.read_csv(
                io.BytesIO(data), dtype={"run_id": str, "status": str, "error": str}, **exact
            )
        else:
            try:
                frame = pd.read_parquet(self.path)
            except Exception as exc:  # pyarrow raises many kinds
                raise ConfigurationError(
                    f"results file {self.path}: cannot be read as Parquet ({exc})"
                ) from None
        if "run_id" not in frame.columns:
            raise ConfigurationError(f"results file {self.path}: no run_id column")
        from gripwalk.studies.columns import upgrade_column

        upgraded = {c: upgrade_column(c) for c in frame.columns}
        if any(old != new for old, new in upgraded.items()):
            # a file from before the units were in the names: rewrite it at the next add
            frame = frame.rename(columns=upgraded)
            self._stale = True
        if replace_columns:
            self.columns = list(frame.columns) + [c for c in self.columns if c not in frame.columns]
        for record in frame.to_dict("records"):
            record = {k: math.nan if v is None else v for k, v in record.items()}
            if isinstance(record["run_id"], str) and record.get("status") in ("ok", "error"):
                if not isinstance(record.get("error"), str):
                    record["error"] = ""
                self.records[record["run_id"]] = record

    def _rewrite(self) -> None:
        fd, name = tempfile.mkstemp(
            prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent
        )
        tmp = Path(name)
        try:
            if self.format == "csv":
                with os.fdopen(fd, "w", newline="", encoding="utf-8") as handle:
                    handle.write(_csv_line(self.columns))
                    for record in self.records.values():
                        handle.write(_csv_line([record.get(c) for c in self.columns]))
            else:
                os.close(fd)
                pd = _pandas()
                frame = pd.DataFrame(list(self.records.values()), columns=self.columns)
                frame.to_parquet(tmp, index=False)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
            os.replace(tmp, self.path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def _identity(path: Path) -> tuple[int, int, int] | None:
    """(inode, size, mtime) of a file, None when there is none: whether it changed."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def _whole_lines(path: Path) -> bytes:
    """A CSV file's bytes up to its last newline; a line cut short is cut off the file."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):  # a line cut short by an interruption
        data = data[: data.rfind(b"\n") + 1]
        with path.open("r+b") as handle:
            handle.truncate(len(data))
    return data


def _csv_line(values: Sequence[Any]) -> str:
    cells = []
    for value in values:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            cells.append("")
        elif isinstance(value, float):
            cells.append(repr(value))
        else:
            cells.append(str(value))
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerow(cells)
    return out.getvalue()


def _pandas():
    try:
        import pandas
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigurationError("sweeps need pandas: pip install gripwalk[dask]") from None
    return pandas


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


#: Columns of a stored row that are parameters, not metrics (the scenario's fields).
PARAMETER_COLUMNS = frozenset(f.name for f in fields(Scenario))


def scenario_columns(scenario: Scenario, params: Sequence[str] = ()) -> dict[str, Any]:
    """Every field of a scenario as table cells (tuples as "a,b,c", None as NaN), the
    fields of ``params`` first, then the others in the scenario's order."""
    names = [*params, *(f.name for f in fields(Scenario) if f.name not in params)]
    return {name: _parameter_value(getattr(scenario, name)) for name in names}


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

    pd = _pandas()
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
