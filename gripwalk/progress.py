"""A progress bar for one long simulation: the step count and an estimate of the time left.

:func:`run_progress` gives a callback for :func:`gripwalk.engine.simulation.simulate`
(and the interval to call it at), shown on standard error::

    with run_progress(scenario, wanted=None) as progress:
        result = simulate(scenario, callback=progress.callback,
                          callback_interval=progress.interval)

``wanted=None`` (the command line's default) shows the bar only on a terminal
and only once the run has taken :data:`SHOW_AFTER` seconds; ``True`` shows it
at once, in a pipe too; ``False`` never.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

#: A run that has taken this long [s] (wall-clock) shows its bar, when not asked.
SHOW_AFTER = 2.0
#: The bar moves this many times over a run.
UPDATES = 200


class RunProgress:
    """A tqdm bar of simulation steps, moved by the simulation's callback.

    Attributes:
        interval: the simulated time between two callbacks [s] (None: no bar).
        bar: the tqdm bar, or None when it is not shown.
    """

    def __init__(self, scenario: Any, wanted: bool | None, stream: TextIO | None = None) -> None:
        stream = stream if stream is not None else sys.stderr
        self.dt = scenario.dt
        self.steps = round((scenario.duration + scenario.settle_time) / scenario.dt)
        self.bar = None
        self.interval: float | None = None
        if wanted is False or (wanted is None and not _is_terminal(stream)):
            return
        from tqdm.auto import tqdm

        self.bar = tqdm(
            total=self.steps,
            desc=f"run {scenario.name}",
            unit="step",
            unit_scale=True,
            delay=0.0 if wanted else SHOW_AFTER,
            file=stream,
            leave=False,
        )
        self.interval = max(scenario.dt, self.steps * scenario.dt / UPDATES)

    @property
    def callback(self):
        """The ``callback(t, q, forces)`` to give the simulation (None: no bar)."""
        return None if self.bar is None else self._moved

    def _moved(self, t: float, q: Any, forces: Any) -> None:
        self.bar.update(round(t / self.dt) - self.bar.n)

    def __enter__(self) -> RunProgress:
        return self

    def __exit__(self, *exc_info: Any) -> None:
        if self.bar is not None:
            self.bar.close()


def run_progress(scenario: Any, wanted: bool | None, stream: TextIO | None = None) -> RunProgress:
    """The progress of one run (see the module's docstring)."""
    return RunProgress(scenario, wanted, stream)


class LineProgress:
    """The progress of a few long stages where no one watches a bar (a log file, a
    pipe): one line per finished stage, ``desc: postfix done (n/total unit, 4 s)``.
    It takes tqdm's calls that :func:`stage_progress`'s users make."""

    def __init__(self, total: float, desc: str, unit: str, stream: TextIO) -> None:
        import time

        self.total, self.desc, self.unit, self.stream = total, desc, unit, stream
        self.n = 0.0
        self.postfix = ""
        self._clock = time.monotonic
        self._start = self._clock()

    def set_postfix_str(self, text: str = "", refresh: bool = True) -> None:
        """Name the stage that the next :meth:`update` finishes (tqdm's call)."""
        self.postfix = text

    def update(self, n: float = 1) -> None:
        """A stage of ``n`` units finished: its line."""
        self.n += n
        what = f"{self.postfix} done" if self.postfix else "done"
        took = self._clock() - self._start
        print(
            f"{self.desc}: {what} ({self.n:g}/{self.total:g} {self.unit}, {took:.0f} s)",
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        """Nothing to clear (tqdm's call): the lines stay."""

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()


def stage_progress(
    total: float, desc: str, unit: str, enabled: bool = True, stream: TextIO | None = None, **bar
):
    """The progress of a few long stages: a tqdm bar on a terminal (``bar``: more of
    tqdm's arguments), one line per stage elsewhere (:class:`LineProgress`), nothing
    when not ``enabled``."""
    stream = stream if stream is not None else sys.stderr
    if enabled and not _is_terminal(stream):
        return LineProgress(total, desc, unit, stream)
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not enabled, file=stream, **bar)


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a closed or a fake stream
        return False
