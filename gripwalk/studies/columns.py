"""The columns of the study tables: units in the names, and the provenance of each row.

Every column of a quantity with a unit ends in that unit, spelt so that the name
stays a Python identifier: ``peak_force_N``, ``max_force_N_1`` .. ``max_force_N_4``
(the gripper last), ``detach_time_s_2``, ``min_acceleration_margin_m_per_s2``. A
column without a unit suffix is a count, a flag, a word or a ratio (``seed``,
``any_detached``, ``max_grip_use_1``). Names with spaces or brackets (``peak_force
[N]``) were not chosen: an identifier works everywhere pandas takes a name --
``frame.peak_force_N``, ``frame.query("peak_force_N > 5")``, ``itertuples()``
(which renames fields that are not identifiers to ``_1`` ..), ``assign(**...)`` and
formula strings (statsmodels) -- and in R, spreadsheets and Parquet alike.

The unit spelling: the unit's symbols without spaces, ``/`` as ``_per_`` and no
``^`` (``N m/rad`` -> ``Nm_per_rad``, ``m/s^2`` -> ``m_per_s2``).

The scenario parameters keep the scenario fields' names (``period``, ``kp``,
``seed``): the names of ``--grid FIELD=...``, of the TOML scenario files and of
:class:`~gripwalk.scenario.Scenario`'s keywords, so that a row's parameters build
its scenario back (:func:`scenario_of`); their units are in
:data:`PARAMETER_UNITS` and in the Scenario's documentation.

Each row also records what produced it: ``gripwalk_version`` and ``model_hash``
(:func:`model_hash`, the robot description's files).

Files written before the units were in the names (``peak_force``, ``max_force_1``)
are read with their columns renamed (:func:`upgrade_column`).
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import fields
from functools import lru_cache
from pathlib import Path
from typing import Any

from gripwalk.scenario import Scenario

#: The unit of each summary key of :meth:`~gripwalk.analysis.results.SimulationResult.summary`
#: (and of ``peak_force``) that has one; the others are counts, flags or words.
METRIC_UNITS = {
    "mean_force": "N",
    "max_force": "N",
    "max_force_time": "s",
    "max_grip_use_time": "s",
    "detach_time": "s",
    "detach_force": "N",
    "miss_time": "s",
    "miss_distance": "m",
    "floating_time": "s",
    "distance": "m",
    "goal": "m",
    "simulated_time": "s",
    "max_depth": "m",
    "max_depth_time": "s",
    "min_tumble_margin": "m",
    "min_tumble_time": "s",
    "min_acceleration_margin": "m/s^2",
    "min_acceleration_time": "s",
    "peak_force": "N",
}

#: The unit of each scenario field that has one (the column keeps the field's name).
PARAMETER_UNITS = {
    "period": "s",
    "stride": "m",
    "step_height": "m",
    "goal_distance": "m",
    "goal_tolerance": "m",
    "base_height": "m",
    "gripper_distance": "m",
    "kp": "N m/rad",
    "kd": "N m s/rad",
    "torque_limit": "N m",
    "joint_damping": "N m s/rad",
    "armature": "kg m^2",
    "stiffness": "N/m",
    "damping": "N s/m",
    "holding_force": "N",
    "pull_off": "N",
    "shear": "N",
    "compression": "N",
    "ground_stiffness": "N/m",
    "ground_damping": "N s/m",
    "body_stiffness": "N/m",
    "body_damping": "N s/m",
    "grasp_tolerance": "m",
    "gravity": "m/s^2",
    "terrain_roughness": "m",
    "terrain_size": "m",
    "dt": "s",
    "settle_time": "s",
    "log_interval": "s",
}

#: The provenance columns of every row.
PROVENANCE = ("gripwalk_version", "model_hash")


def unit_suffix(unit: str) -> str:
    """A unit as a column-name suffix: ``"N m/rad"`` -> ``"Nm_per_rad"``."""
    return unit.replace(" ", "").replace("^", "").replace("/", "_per_")


def metric_name(key: str) -> str:
    """The column of a summary key: ``"max_force"`` -> ``"max_force_N"`` (a key
    without a unit is unchanged)."""
    unit = METRIC_UNITS.get(key)
    return f"{key}_{unit_suffix(unit)}" if unit else key


#: Old column -> new, for the summary keys with units: "peak_force", "max_force_3".
_OLD = re.compile(r"^(?P<key>[a-z_]+?)(?:_(?P<k>\d+))?$")


def upgrade_column(name: str) -> str:
    """A column of a file written before units were in the names, as it is named now
    (``"peak_force"`` -> ``"peak_force_N"``, ``"max_force_2"`` -> ``"max_force_N_2"``);
    any other name is unchanged."""
    if name in METRIC_UNITS:
        return metric_name(name)
    match = _OLD.match(name)
    if match and match["k"] and match["key"] in METRIC_UNITS:
        return f"{metric_name(match['key'])}_{match['k']}"
    return name


def scenario_of(row: Any) -> Scenario:
    """The scenario of a table row (a dict or a pandas row): its parameter columns
    (``name``, the scenario fields) as a :class:`~gripwalk.scenario.Scenario`.

    Tuples stored as ``"a,b,c"`` and blank cells (None) are read back; a field
    missing from the row (a file written before every field was recorded) keeps
    its default.
    """
    values = {}
    for field in fields(Scenario):
        if field.name not in row:
            continue
        value = row[field.name]
        if isinstance(value, float) and math.isnan(value):
            value = None
        elif hasattr(value, "item") and not isinstance(value, str):
            value = value.item()
        if isinstance(value, str) and str(field.type).startswith("tuple"):
            parts = [p for p in value.split(",") if p.strip()]
            numbers = [float(p) for p in parts]
            value = [int(x) for x in numbers] if "int" in str(field.type) else numbers
        elif isinstance(value, float) and value.is_integer() and str(field.type).startswith("int"):
            value = int(value)
        values[field.name] = value
    return Scenario.from_dict(values, source="table row")


def model_hash(scenario: Scenario) -> str:
    """A hash of the scenario's robot description: 16 hex digits of the SHA-256 of
    its URDF file's bytes and its leg mapping's (the ``legs`` file, or the text
    gripwalk holds for a robot known by name; "convention" when the joints' names
    give the mapping, "found" when the legs are found in the URDF's tree).

    The files, not the built Pinocchio model: reading two files costs nothing in
    the process that writes the table (no model is built there), and the hash does
    not change with the Pinocchio version. What the scenario sets on top of the
    files (``joint_damping``, ``armature``, the stance) is in its own columns.
    Meshes are not hashed (they are drawn, not simulated). "unknown" when the
    files cannot be read (the run then fails and says why).
    """
    from gripwalk.errors import GripwalkError

    try:
        from gripwalk.model.robot import resolve_description

        urdf, mapping = resolve_description(scenario.urdf, scenario.legs, scenario.robot)
        legs = _legs_source(scenario, urdf, mapping)
        return _hash_files(str(urdf.resolve()), legs, *_stamps(urdf, legs))
    except (GripwalkError, OSError):
        return "unknown"


def _legs_source(scenario: Scenario, urdf: Path, mapping) -> str:
    """The leg mapping's file, or ``"text:NAME"`` for one gripwalk holds or finds."""
    from gripwalk.model.legs import find_legs_file

    if scenario.legs is not None:
        return str(Path(scenario.legs).resolve())
    if scenario.robot == "solo12":
        return "text:solo12"
    beside = find_legs_file(urdf) if urdf.is_file() else None
    if beside is not None:
        return str(beside.resolve())
    return "text:convention" if mapping.is_convention else "text:found"


def _stamps(urdf: Path, legs: str) -> tuple:
    """What invalidates the cache: the files' sizes and modification times."""
    out = []
    for path in (str(urdf), legs):
        if path.startswith("text:"):
            out.append(None)
        else:
            st = Path(path).stat()
            out.append((st.st_size, st.st_mtime_ns))
    return tuple(out)


@lru_cache(maxsize=64)
def _hash_files(urdf: str, legs: str, *stamps: Any) -> str:
    from gripwalk.model.legs import SOLO12_LEGS_TOML

    digest = hashlib.sha256()
    digest.update(Path(urdf).read_bytes())
    digest.update(b"\0legs\0")
    if legs == "text:solo12":
        digest.update(SOLO12_LEGS_TOML.encode("utf-8"))
    elif legs in ("text:convention", "text:found"):
        digest.update(legs[5:].encode("ascii"))
    else:
        digest.update(Path(legs).read_bytes())
    return digest.hexdigest()[:16]
