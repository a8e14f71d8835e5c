"""What a sweep's workers run: one scenario's simulation flattened into a table's row.

:func:`run_record` is the top-level function that worker processes and Dask workers
import (:mod:`gripwalk.studies.sweeps`); :func:`simulate_summary` is the default run
function, and :func:`flatten_summary` turns a summary into flat columns with their
units in the names (:mod:`gripwalk.studies.columns`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from gripwalk.errors import GripwalkError
from gripwalk.scenario import Scenario

#: A run function: a scenario in, a summary dict out (see ``simulate(...).summary()``).
RunFunction = Callable[[Scenario], Mapping[str, Any]]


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
