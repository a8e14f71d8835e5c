"""gripwalk: simulate and plan ground-gripping legged robots walking on small bodies.

The names below are imported on first use (PEP 562), so that ``import gripwalk``
and the command line (``gripwalk --help``) start without loading Pinocchio, SciPy
and the simulation modules they do not need; ``gripwalk.simulate`` and
``from gripwalk import Scenario`` work as with eager imports, and so does a
submodule reached as an attribute (``gripwalk.engine.native``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from gripwalk import moved

moved.install()  # the module paths of 0.1's flat folder, for one release

if TYPE_CHECKING:
    from gripwalk.analysis.results import Event, SimulationResult
    from gripwalk.engine.control import PDController
    from gripwalk.engine.simulation import simulate, simulate_many
    from gripwalk.errors import (
        ConfigurationError,
        GripwalkError,
        ModelError,
        PartError,
        ResultFileError,
        SimulationDivergedError,
        UnreachableTargetError,
    )
    from gripwalk.model.robot import Robot, load_robot
    from gripwalk.plan.crawl import CrawlPlanner
    from gripwalk.plan.swings import SwingShape
    from gripwalk.protocols import (
        BodyContactLaw,
        Controller,
        GripLaw,
        Gripper,
        Integrator,
        Planner,
        SwingPath,
    )
    from gripwalk.registry import register
    from gripwalk.scenario import Scenario
    from gripwalk.studies.gait_optimisation import optimize_gait
    from gripwalk.world.bodies import BodyContact
    from gripwalk.world.contact import ContactModel
    from gripwalk.world.terrain import Terrain
    from gripwalk.world.terrain_files import load_terrain

__version__ = "0.2.0"

#: Each public name and the module that defines it.
_HOMES = {
    "ConfigurationError": "gripwalk.errors",
    "GripwalkError": "gripwalk.errors",
    "ModelError": "gripwalk.errors",
    "PartError": "gripwalk.errors",
    "ResultFileError": "gripwalk.errors",
    "SimulationDivergedError": "gripwalk.errors",
    "UnreachableTargetError": "gripwalk.errors",
    "register": "gripwalk.registry",
    "BodyContactLaw": "gripwalk.protocols",
    "Controller": "gripwalk.protocols",
    "Gripper": "gripwalk.protocols",
    "GripLaw": "gripwalk.protocols",
    "Integrator": "gripwalk.protocols",
    "Planner": "gripwalk.protocols",
    "SwingPath": "gripwalk.protocols",
    "BodyContact": "gripwalk.world.bodies",
    "ContactModel": "gripwalk.world.contact",
    "PDController": "gripwalk.engine.control",
    "CrawlPlanner": "gripwalk.plan.crawl",
    "Event": "gripwalk.analysis.results",
    "SimulationResult": "gripwalk.analysis.results",
    "Robot": "gripwalk.model.robot",
    "load_robot": "gripwalk.model.robot",
    "Scenario": "gripwalk.scenario",
    "simulate": "gripwalk.engine.simulation",
    "simulate_many": "gripwalk.engine.simulation",
    "Terrain": "gripwalk.world.terrain",
    "load_terrain": "gripwalk.world.terrain_files",
    "optimize_gait": "gripwalk.studies.gait_optimisation",
    "SwingShape": "gripwalk.plan.swings",
}

__all__ = [
    # the extension API: the parts' protocols, the built-in parts, register
    "BodyContact",
    "BodyContactLaw",
    "ContactModel",
    "Controller",
    "CrawlPlanner",
    "GripLaw",
    "Gripper",
    "Integrator",
    "PDController",
    "Planner",
    "SwingPath",
    "ConfigurationError",
    "Event",
    "Robot",
    "Scenario",
    "SimulationResult",
    "SwingShape",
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
    "optimize_gait",
    "register",
    "simulate",
    "simulate_many",
]


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is not None:
        value = getattr(importlib.import_module(home), name)
    elif not name.startswith("__"):
        try:
            value = importlib.import_module(f"gripwalk.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"gripwalk.{name}":
                raise
            raise AttributeError(f"module 'gripwalk' has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module 'gripwalk' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
