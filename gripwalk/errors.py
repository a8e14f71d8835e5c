"""One exception hierarchy for everything gripwalk raises on purpose.

Every error a user can cause derives from :class:`GripwalkError`, so a caller
(and the command line) can catch them all in one place. Configuration errors
are also ``ValueError`` so that generic code that expects one still works.
"""

from __future__ import annotations


class GripwalkError(Exception):
    """Base class of every error gripwalk raises on purpose."""


class GripwalkWarning(UserWarning):
    """A value that is allowed but surely not meant (the message names it and why)."""


class ConfigurationError(GripwalkError, ValueError):
    """A parameter has a value that is not allowed (the message names it)."""


class ModelError(GripwalkError):
    """A robot description is missing, malformed or lacks what gripwalk needs."""


class UnreachableTargetError(GripwalkError):
    """Inverse kinematics was asked for a point outside a leg's reach."""


class SimulationDivergedError(GripwalkError):
    """The simulated state became non-finite or exploded.

    Attributes:
        result: the :class:`~gripwalk.results.SimulationResult` of what was
            simulated before the divergence (may be ``None``).
    """

    def __init__(self, message: str, result: object | None = None) -> None:
        super().__init__(message)
        self.result = result


class ResultFileError(GripwalkError):
    """A result file is missing, truncated or not a gripwalk result."""


class OutputError(GripwalkError):
    """An output file could not be written after the work was done (the message says
    where a copy was saved instead)."""


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigurationError` with ``message`` unless ``condition``."""
    if not condition:
        raise ConfigurationError(message)


def finite_number(name: str, value: object, unit: str = "") -> float:
    """``value`` as a finite float, else a :class:`ConfigurationError` naming ``name``.

    Args:
        name: the parameter's name, for the message.
        value: what was given.
        unit: appended to "a real number" in the message, e.g. " [s]".
    """
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise ConfigurationError(f"{name} must be a real number{unit}, got {value!r}") from None
    require(
        bool(number == number and abs(number) != float("inf")),
        f"{name} must be finite{unit}, got {number}",
    )
    return number
