"""gripwalk: simulate and plan ground-gripping legged robots walking on small bodies."""

from __future__ import annotations

from gripwalk.errors import (
    ConfigurationError,
    GripwalkError,
    ModelError,
    PartError,
    ResultFileError,
    SimulationDivergedError,
    UnreachableTargetError,
)
from gripwalk.results import Event, SimulationResult
from gripwalk.robot import Robot, load_robot
from gripwalk.scenario import Scenario
from gripwalk.simulation import simulate, simulate_many
from gripwalk.terrain import Terrain
from gripwalk.terrain_files import load_terrain

__version__ = "0.1.0"

__all__ = [
    "ConfigurationError",
    "Event",
    "Robot",
    "Scenario",
    "SimulationResult",
    "Terrain",
    "GripwalkError",
    "ModelError",
    "ResultFileError",
    "PartError",
    "SimulationDivergedError",
    "UnreachableTargetError",
    "__version__",
    "load_robot",
    "load_terrain",
    "simulate",
    "simulate_many",
]
