"""Gait files: a swing shape of one's own (an optimised one) as a small TOML file.

A gait file holds a :class:`~gripwalk.plan.swings.SwingShape` by its named parameters,
the period and the robot it was made for, and how it was found (the objective, the
training seeds, the budget, its value and the spline's, the package versions)::

    # gripwalk gait file
    format = 1
    robot = "paper"
    period = 1.0

    [swing]
    apex_time = 0.5
    apex_advance = 0.5
    apex_height = 1.2
    apex_speed = 0.8
    lift_acceleration = [8.0, 24.0]
    ...

    [found]
    objective = "max_grip_use"
    seeds = [0, 1, 2, 3]
    ...

``gripwalk simulate --gait FILE`` and :func:`apply_gait` give a scenario the file's
swing shape and period (the flags on top); the scenario then carries the shape's 13
numbers (``swing_shape``), so that its runs, their result files and sweeps replay it
bit for bit. :func:`save_gait` writes one, :func:`load_gait` reads one back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gripwalk.errors import ConfigurationError, read_text
from gripwalk.plan.swings import SWING_FIELDS, SwingShape

#: The gait file format this gripwalk writes (and the newest it reads).
GAIT_FORMAT = 1


@dataclass(frozen=True)
class Gait:
    """A gait file's content.

    Attributes:
        shape: the swing shape.
        period: the gait period it was made for [s].
        robot: the robot it was made for (:func:`robot_of`).
        found: how it was found (objective, seeds, budget, values, versions), as
            written (an empty dict for a gait written by hand).
    """

    shape: SwingShape
    period: float
    robot: str
    found: dict[str, Any] = field(default_factory=dict)


def robot_of(scenario) -> str:
    """The robot a scenario walks, as a gait file names it: its ``robot`` name, its
    URDF's file name, or "paper"."""
    if scenario.robot is not None:
        return str(scenario.robot)
    if scenario.urdf is not None:
        return Path(scenario.urdf).name
    return "paper"


def save_gait(path, gait: Gait) -> Path:
    """Write ``gait`` to ``path`` (a .toml file) and return the path."""
    from gripwalk.scenario_file import toml_value

    lines = [
        "# gripwalk gait file: a swing shape (gripwalk simulate --gait FILE)",
        f"format = {GAIT_FORMAT}",
        f"robot = {toml_value(gait.robot)}",
        f"period = {toml_value(float(gait.period))}",
        "",
        "[swing]",
    ]
    for name in SWING_FIELDS:
        value = getattr(gait.shape, name)
        lines.append(f"{name} = {toml_value(list(value) if isinstance(value, tuple) else value)}")
    if gait.found:
        lines += ["", "[found]"]
        tables = []
        for key, value in gait.found.items():
            if isinstance(value, dict):
                tables.append((key, value))
            else:
                lines.append(f"{key} = {toml_value(_plain(value))}")
        for key, table in tables:
            lines += ["", f"[found.{key}]"]
            lines += [f"{k} = {toml_value(_plain(v))}" for k, v in table.items()]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def load_gait(path) -> Gait:
    """The gait of the file at ``path``.

    Raises:
        ConfigurationError: no such file, not TOML, a format newer than this
            gripwalk's, a missing or bad value (one line naming it).
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    source = f"gait file {path}"
    text = read_text(path, source, ConfigurationError)
    try:
        values = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"{source}: not TOML ({exc})") from None
    version = values.get("format")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ConfigurationError(f"{source}: format must be an integer >= 1, got {version!r}")
    if version > GAIT_FORMAT:
        raise ConfigurationError(
            f"{source}: format {version} is of a newer gripwalk (this one reads 1 to {GAIT_FORMAT})"
        )
    swing = values.get("swing")
    if not isinstance(swing, dict):
        raise ConfigurationError(f"{source}: no [swing] table")
    unknown = sorted(set(swing) - set(SWING_FIELDS))
    missing = [name for name in SWING_FIELDS if name not in swing]
    if missing:
        raise ConfigurationError(f"{source}: [swing] lacks {', '.join(missing)}")
    if unknown:
        raise ConfigurationError(
            f"{source}: unknown swing parameter {unknown[0]!r}; known: {', '.join(SWING_FIELDS)}"
        )
    try:
        shape = SwingShape(**{k: tuple(v) if isinstance(v, list) else v for k, v in swing.items()})
    except ConfigurationError as exc:
        raise ConfigurationError(f"{source}: {exc}") from None
    period = values.get("period")
    if isinstance(period, bool) or not isinstance(period, (int, float)) or not period > 0:
        raise ConfigurationError(f"{source}: period must be a number > 0 [s], got {period!r}")
    robot = values.get("robot")
    if not isinstance(robot, str) or not robot:
        raise ConfigurationError(f"{source}: robot must be a robot's name, got {robot!r}")
    found = values.get("found", {})
    if not isinstance(found, dict):
        raise ConfigurationError(f"{source}: found must be a table, got {found!r}")
    return Gait(shape, float(period), robot, dict(found))


def apply_gait(scenario, gait: Gait, source: str = "the gait"):
    """``scenario`` walking ``gait``: its swing shape and period.

    Raises:
        ConfigurationError: the gait was made for another robot.
    """
    robot = robot_of(scenario)
    if gait.robot != robot:
        raise ConfigurationError(
            f"{source} was made for the robot {gait.robot!r}, not this scenario's {robot!r}"
        )
    shape = tuple(float(x) for x in gait.shape.vector)
    return scenario.at_period(gait.period, swing_shape=shape)  # (the period it was made for)


def _plain(value: Any) -> Any:
    """A value as TOML takes it: lists for tuples and arrays, floats for numpy's."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value
