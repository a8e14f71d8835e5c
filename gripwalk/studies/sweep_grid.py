"""The scenarios of a sweep: their stable ids, the grid's cartesian product, and the
scenario's fields as a table's cells.

:func:`run_id` names a scenario by a hash of its fields (the same in every process
and session: a results file's key); :func:`grid_scenarios` applies a grid to base
scenarios; :func:`swept_parameters` and :func:`scenario_columns` give a sweep
table's parameter columns (:mod:`gripwalk.studies.sweeps`).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import fields
from typing import Any

from gripwalk.errors import ConfigurationError
from gripwalk.scenario import Scenario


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
    # a grid over the period walks each period it names: none slowed to what the
    # grippers hold (gripwalk.plan.pace) unless the base or the grid says otherwise
    pinned = {"slowdown": 1.0} if "period" in values and "slowdown" not in values else {}
    return [
        base.replace(
            **(pinned if base.slowdown is None else {}), **dict(zip(keys, combo, strict=True))
        )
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


#: Columns of a stored row that are parameters, not metrics (the scenario's fields).
PARAMETER_COLUMNS = frozenset(f.name for f in fields(Scenario))


def scenario_columns(scenario: Scenario, params: Sequence[str] = ()) -> dict[str, Any]:
    """Every field of a scenario as table cells (tuples as "a,b,c", None as NaN), the
    fields of ``params`` first, then the others in the scenario's order."""
    names = [*params, *(f.name for f in fields(Scenario) if f.name not in params)]
    return {name: _parameter_value(getattr(scenario, name)) for name in names}


def _parameter_value(value: Any) -> Any:
    """A scenario field as a table cell: tuples as "a,b,c", None as NaN."""
    if value is None:
        return math.nan
    if isinstance(value, (list, tuple)):
        return ",".join(str(v) for v in value)
    return value
