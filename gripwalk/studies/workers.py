"""The start-up and the stopping of a sweep's worker processes.

The processes are forked from a server that has imported gripwalk once
(:func:`worker_context`), leave Ctrl-C to the parent and load its plugins
(:func:`start_worker`), never re-run the caller's main script
(:func:`main_script_kept_from_workers`; :func:`explain_broken_pool` names the
script when they did), and are stopped at once on an interruption
(:func:`terminate_workers`, :func:`quiet_cancelled_futures`). The executors that
start them are :class:`~gripwalk.studies.executors.Runner`'s.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from gripwalk import registry
from gripwalk.errors import ConfigurationError


@contextlib.contextmanager
def interrupts_ignored() -> Iterator[None]:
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
def main_script_kept_from_workers(fn: Callable) -> Iterator[None]:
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


def explain_broken_pool(fn: Callable) -> None:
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


def start_worker(plugins: Sequence[str] = ()) -> None:
    """A worker process leaves Ctrl-C to the parent, which stops it (no tracebacks),
    and loads the parent's plugins (:func:`gripwalk.registry.plugin_sources`: their
    names are valid in its scenarios)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for source in plugins:
        registry.load_plugin(source)


def worker_context() -> multiprocessing.context.BaseContext:
    """Workers forked from a server that has imported gripwalk once ("forkserver", so
    a worker starts in milliseconds, not the second an import of Pinocchio and SciPy
    takes); "spawn" where there is no forkserver."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["gripwalk.engine.simulation", "gripwalk.studies.sweeps"])
    return context


@contextlib.contextmanager
def quiet_cancelled_futures() -> Iterator[None]:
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


def terminate_workers(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Stop a process pool's workers now (Python 3.14 has a method for it)."""
    terminate = getattr(pool, "terminate_workers", None)
    if terminate is not None:  # pragma: no cover - Python >= 3.14
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()
