"""Where a study's runs go: :class:`Runner`, one executor (this process, threads,
worker processes or Dask) kept for every round of a study, and how the "local"
executor chooses between threads and processes (:func:`local_executor`).

The worker processes' start-up is :mod:`gripwalk.studies.workers`'; the sweep that
runs on a runner is :func:`~gripwalk.studies.sweeps.sweep`.
"""

from __future__ import annotations

import concurrent.futures
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from gripwalk import registry
from gripwalk.errors import ConfigurationError
from gripwalk.scenario import Scenario
from gripwalk.studies.run_records import RunFunction
from gripwalk.studies.workers import (
    explain_broken_pool,
    interrupts_ignored,
    main_script_kept_from_workers,
    quiet_cancelled_futures,
    start_worker,
    terminate_workers,
    worker_context,
)

#: The executors known by name.
EXECUTORS = ("local", "serial", "threads", "processes", "dask")
#: How long a Dask scheduler given by address has to answer [s].
DASK_CONNECT_TIMEOUT = 5.0
#: A "local" job of native runs with fewer simulation steps than this (all runs
#: together; about 20 s of computing natively) runs on threads; a longer one on worker
#: processes. Each native run still spends about 40 % of its time in Python, holding
#: the GIL, so threads reach about 1.5-1.7x on 2 cores and processes about 1.9x once
#: started (about 1 s): beyond about this many steps the start-up is repaid.
LOCAL_THREADS_BELOW_STEPS = 2_000_000


class Runner:
    """Runs a function over items on one executor, yielding results as they finish.

    A context manager that owns what it started (a process pool, a Dask client and
    cluster) and keeps it for every :meth:`map_unordered` call, so a study with
    many rounds (a bisection) starts its workers once.

    Args:
        executor: "local", "serial", "threads", "processes", "dask", a
            :class:`concurrent.futures.Executor` or a :class:`distributed.Client`
            (the last two are not closed). "local" is "threads" or "processes" as
            :func:`~gripwalk.studies.sweeps.execute` decides for each round's runs
            (:func:`local_executor`).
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
            with quiet_cancelled_futures():
                terminate_workers(self._pool)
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
                    mp_context=worker_context(),
                    initializer=start_worker,
                    initargs=(registry.plugin_sources(),),
                )
                self._owned.append(self._pool)
            pool = self._pool
        with main_script_kept_from_workers(fn):  # the workers start in submit
            futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
        try:
            for future in concurrent.futures.as_completed(futures):
                try:
                    result = future.result()
                except concurrent.futures.process.BrokenProcessPool:
                    explain_broken_pool(fn)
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
            with interrupts_ignored():  # the workers inherit it: Ctrl-C is the parent's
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
