"""gripwalk: simulate and plan ground-gripping legged robots walking on small bodies."""

from __future__ import annotations

from gripwalk.errors import (
    ConfigurationError,
    GripwalkError,
    ModelError,
    ResultFileError,
    SimulationDivergedError,
    UnreachableTargetError,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigurationError",
    "GripwalkError",
    "ModelError",
    "ResultFileError",
    "SimulationDivergedError",
    "UnreachableTargetError",
    "__version__",
]
