"""The panels of a result's figure (:mod:`gripwalk.viz.run_plot`) and the parsing of
the command line's ``--panels`` and ``--grippers``: no matplotlib, so that the
command line builds its parser without importing it."""

from __future__ import annotations

from gripwalk.errors import ConfigurationError

#: The panels, in the order they are drawn.
PANELS = ("forces", "swing", "torques", "base", "tracking", "margin")


def parse_panels(text: str, flag: str = "--panels") -> tuple[str, ...]:
    """``"forces,base"`` -> ``("forces", "base")``, in the order given.

    Raises:
        ConfigurationError: a name that is not a panel, or none at all.
    """
    names = [word.strip() for word in text.split(",") if word.strip()]
    unknown = [name for name in names if name not in PANELS]
    if unknown or not names:
        raise ConfigurationError(
            f"{flag} must be panel names separated by commas, from {', '.join(PANELS)}; "
            f"got {text!r}"
        )
    return tuple(dict.fromkeys(names))


def parse_grippers(text: str, count: int = 4, flag: str = "--grippers") -> tuple[int, ...]:
    """``"1,3"`` -> ``(1, 3)``: gripper numbers (1..count).

    Raises:
        ConfigurationError: not integers in 1..count.
    """
    try:
        numbers = [int(word) for word in text.split(",") if word.strip()]
    except ValueError:
        numbers = []
    if not numbers or any(not 1 <= n <= count for n in numbers):
        raise ConfigurationError(
            f"{flag} must be gripper numbers from 1 to {count} separated by commas, got {text!r}"
        )
    return tuple(dict.fromkeys(numbers))
