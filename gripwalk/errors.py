"""One exception hierarchy for everything gripwalk raises on purpose.

Every error a user can cause derives from :class:`GripwalkError`, so a caller
(and the command line) can catch them all in one place. Configuration errors
are also ``ValueError`` so that generic code that expects one still works.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import os
import sys
import tempfile
from collections.abc import Sequence

from gripwalk.lazy import lazy_module

# numpy on first use: `gripwalk --help` loads none of it
np = lazy_module("numpy")


class GripwalkError(Exception):
    """Base class of every error gripwalk raises on purpose."""


class GripwalkWarning(UserWarning):
    """A value that is allowed but surely not meant (the message names it and why)."""


class ConfigurationError(GripwalkError, ValueError):
    """A parameter has a value that is not allowed (the message names it)."""


class ModelError(GripwalkError):
    """A robot description is missing, malformed or lacks what gripwalk needs."""


class UnreachableTargetError(GripwalkError):
    """Inverse kinematics was asked for a point outside a leg's reach.

    Attributes:
        advised: the message says what to set (the run adds no advice of its own).
    """

    advised = False


class SimulationDivergedError(GripwalkError):
    """The simulated state became non-finite or exploded.

    Attributes:
        result: the :class:`~gripwalk.analysis.results.SimulationResult` of what was
            simulated before the divergence (may be ``None``).
    """

    def __init__(self, message: str, result: object | None = None) -> None:
        super().__init__(message)
        self.result = result


class PartError(SimulationDivergedError):
    """A part of one's own (a gripper model, a controller) raised, or returned an array
    of the wrong shape or a non-finite value, inside the loop: the run stopped at that
    step. A :class:`SimulationDivergedError` too, so that whatever handles a run that
    stopped early (the command line, the sweeps, the viewer) handles this one alike.

    Attributes:
        result: the :class:`~gripwalk.analysis.results.SimulationResult` of the steps before.
        exception: what the part raised (None for a wrong or non-finite value).
    """

    def __init__(
        self, message: str, result: object | None = None, exception: BaseException | None = None
    ) -> None:
        super().__init__(message, result)
        self.exception = exception


def read_text(path, source: str, error: type[GripwalkError]) -> str:
    """The UTF-8 text of the file at ``path``; else ``error`` with one line:
    ``<source>: no such file`` or ``<source>: cannot be read (why)``."""
    from pathlib import Path

    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{source}: cannot be read ({exc})") from None


def describe_part(part: object, method: str) -> str:
    """A part's method as a message names it: ``FrictionGripper.grip_force``."""
    return f"{type(part).__name__}.{method}"


def wrong_output(value: object, shape: tuple[int, ...]) -> str | None:
    """What is wrong with a part's output that must be a finite float array of
    ``shape`` (None: nothing)."""
    got = np.shape(value)
    if got != shape:
        return f"returned an array of shape {got}, not {shape}"
    if not np.isfinite(value).all():
        return f"returned a non-finite value (output {int(np.argmin(np.isfinite(value).ravel()))})"
    return None


def part_raised(exc: BaseException) -> str:
    """A part's exception in a few words: ``raised ValueError: its message's first line``."""
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"raised {type(exc).__name__}" + (f": {text}" if text else "")


class TerrainFileError(ConfigurationError):
    """A problem with a terrain file (the reader prefixes the message with the file's name)."""


def short_reason(exc: BaseException) -> str:
    """An exception's message on one line, at most 100 characters (its type if empty)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 100 else text[:97] + "..."


class ResultFileError(GripwalkError):
    """A result file is missing, truncated or not a gripwalk result."""


class OutputError(GripwalkError):
    """An output file could not be written after the work was done (the message says
    where a copy was saved instead)."""


@contextlib.contextmanager
def native_stderr():
    """Capture what compiled code writes to the process's stderr (file descriptor 2:
    urdfdom's "Error: ... at line ..." lines) while the block runs; yields the list of
    its non-blank lines, filled when the block ends (an error raised in the block is
    raised after). What Python writes to ``sys.stderr`` in the block is captured too
    (the blocks are single calls into compiled code); where no temporary file can be
    made, nothing is captured."""
    lines: list[str] = []
    try:
        sink = tempfile.TemporaryFile(mode="w+b")  # noqa: SIM115 (closed by the with below)
    except OSError:  # no room for it (a full or read-only temporary folder): no capture
        yield lines
        return
    with sink:
        try:
            saved = os.dup(2)
        except OSError:  # no stderr to capture
            yield lines
            return
        sys.stderr.flush()  # what Python wrote before goes where it was going
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            lines.extend(line for line in text.splitlines() if line.strip())


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigurationError` with ``message`` unless ``condition``."""
    if not condition:
        raise ConfigurationError(message)


def _real(value: object) -> float | None:
    """``value`` as a float when it is a real number (NumPy scalars included, not a bool
    nor a string), else None; an integer too large for a float is None too."""
    if not isinstance(value, numbers.Real) or isinstance(value, (bool, np.bool_)):
        return None
    try:
        return float(value)
    except OverflowError:
        return None


def check_number(
    name: str,
    value: object,
    unit: str = "",
    *,
    minimum: float | None = None,
    strict: bool = False,
    below: float | None = None,
) -> float:
    """``value`` as a float, or a :class:`ConfigurationError` naming ``name``: the one
    rule for a number parameter everywhere in gripwalk.

    A real number (Python or NumPy, not a bool nor a string), finite, ``>= minimum``
    (``> minimum`` with ``strict``) and ``< below`` where given. The message says
    all of it: "period must be a finite number > 0 [s], got 0.0".

    Args:
        name: the parameter's name.
        value: what was given.
        unit: the unit for the message, e.g. "s" ("" for none).
        minimum, strict, below: the allowed range.
    """
    number = _real(value)
    ok = number is not None and math.isfinite(number)
    if ok and minimum is not None:
        ok = number > minimum if strict else number >= minimum
    if ok and below is not None:
        ok = number < below
    if not ok:
        allowed = "a finite number"
        if minimum is not None and below is not None:
            allowed += f" in {'(' if strict else '['}{minimum:g}, {below:g})"
        elif minimum is not None:
            allowed += f" {'>' if strict else '>='} {minimum:g}"
        elif below is not None:
            allowed += f" < {below:g}"
        raise ConfigurationError(
            f"{name} must be {allowed}{f' [{unit}]' if unit else ''}, got {value!r}"
        )
    return number  # type: ignore[return-value]


def check_fields(part: object, rules: tuple[tuple[str, str, bool], ...]) -> None:
    """Check the number fields ``(name, unit, strict)`` of a frozen dataclass ``part``
    (each a :func:`check_number` ``>= 0``, ``> 0`` when ``strict``) and keep the floats."""
    for name, unit, strict in rules:
        value = check_number(name, getattr(part, name), unit, minimum=0.0, strict=strict)
        object.__setattr__(part, name, value)


def check_optional_number(name: str, value: object, unit: str = "", **limits) -> float | None:
    """None, or :func:`check_number` of ``value`` (the message adds "or None")."""
    if value is None:
        return None
    try:
        return check_number(name, value, unit, **limits)
    except ConfigurationError as error:
        text = str(error)
        where = text.index(", got ")
        raise ConfigurationError(text[:where] + " or None" + text[where:]) from None


def is_integer(value: object) -> bool:
    """Whether ``value`` is an integer (Python or NumPy), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def check_integer(name: str, value: object, minimum: int | None = None, detail: str = "") -> int:
    """``value`` as an int (Python or NumPy integer, not a bool) ``>= minimum``, else a
    :class:`ConfigurationError`: "cycles must be an integer >= 1, got 1.5"."""
    ok = is_integer(value)
    if ok and minimum is not None:
        ok = value >= minimum  # type: ignore[operator]
    if not ok:
        allowed = "an integer" + (f" >= {minimum}" if minimum is not None else "")
        raise ConfigurationError(f"{name} must be {allowed}{detail}, got {value!r}")
    return int(value)  # type: ignore[call-overload]


def check_flag(name: str, value: object) -> bool:
    """``value`` as a bool (Python or NumPy), else "regrasp must be true or false, got 1"."""
    require(isinstance(value, (bool, np.bool_)), f"{name} must be true or false, got {value!r}")
    return bool(value)


def check_choice(name: str, value: object, choices: Sequence[object]) -> object:
    """``value`` when it is one of ``choices``, else "anchor must be one of 'gripper',
    'foothold', got 'x'"."""
    require(
        isinstance(value, str) and value in choices,
        f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}",
    )
    return value
