"""The module paths of gripwalk 0.1's flat folder, kept importable for one release.

gripwalk's modules live in folders that show its layers (``model/``, ``world/``,
``plan/``, ``engine/``, ``analysis/``); a script of today that imports
``gripwalk.terrain`` or ``from gripwalk.world import build_world`` still runs, with a
:class:`DeprecationWarning` naming the new path. :data:`MOVED` is the table of moves
(the closing note of the move lists it too); :class:`MovedFinder`, installed by
``import gripwalk``, imports the new module under the old name (the same module
object, so a class is the same class under both names).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

#: Old module path -> new module path (gripwalk 0.1 -> 0.2).
MOVED = {
    "gripwalk.robot": "gripwalk.model.robot",
    "gripwalk.legs": "gripwalk.model.legs",
    "gripwalk.leg_finder": "gripwalk.model.leg_finder",
    "gripwalk.kinematics": "gripwalk.model.kinematics",
    "gripwalk.dynamics": "gripwalk.model.dynamics",
    "gripwalk.sizing": "gripwalk.model.sizing",
    "gripwalk.terrain": "gripwalk.world.terrain",
    "gripwalk.terrain_files": "gripwalk.world.terrain_files",
    "gripwalk.contact": "gripwalk.world.contact",
    "gripwalk.gripper_presets": "gripwalk.world.gripper_presets",
    "gripwalk.bodies": "gripwalk.world.bodies",
    "gripwalk.graspability": "gripwalk.world.graspability",
    "gripwalk.gait": "gripwalk.plan.gait",
    "gripwalk.gait_files": "gripwalk.plan.gait_files",
    "gripwalk.trajectory": "gripwalk.plan.trajectory",
    "gripwalk.free_gait": "gripwalk.plan.free_gait",
    "gripwalk.driver": "gripwalk.engine.driver",
    "gripwalk.steppers": "gripwalk.engine.steppers",
    "gripwalk.native": "gripwalk.engine.native",
    "gripwalk.compiled": "gripwalk.engine.compiled",
    "gripwalk.own_parts": "gripwalk.engine.own_parts",
    "gripwalk.control": "gripwalk.engine.control",
    "gripwalk.simulation": "gripwalk.engine.simulation",
    "gripwalk.world_checks": "gripwalk.engine.assembly_checks",
    "gripwalk.stability": "gripwalk.analysis.stability",
    "gripwalk.results": "gripwalk.analysis.results",
    "gripwalk.result_codec": "gripwalk.analysis.result_codec",
    "gripwalk.outputs": "gripwalk.analysis.outputs",
}

#: Modules whose old path is now a folder's: their names are read from the folder.
MOVED_INTO_FOLDER = {
    "gripwalk.world": "gripwalk.engine.assembly",
    "gripwalk.plan": "gripwalk.plan.crawl",
}

#: Names that a module split in two gave to a new one: module -> {name: new module}.
#: Read from the old module, they warn and give the new module's object.
MOVED_NAMES: dict[str, dict[str, str]] = {
    "gripwalk.plan.trajectory": dict.fromkeys(
        (
            "DIP_TOLERANCE",
            "SWING_FIELDS",
            "SWING_PARAMETERS",
            "SWING_PATHS",
            "SwingShape",
            "base_path",
            "check_swing_entry",
            "swing_path",
        ),
        "gripwalk.plan.swings",
    ),
    "gripwalk.scenario": {
        **dict.fromkeys(
            ("GAIT_PLANNERS", "MANY_STEPS", "MAX_TIME_STEP"), "gripwalk.scenario_checks"
        ),
        **dict.fromkeys(("PRESET_ALIASES", "PRESET_NAMES"), "gripwalk.scenario_fields"),
    },
    "gripwalk.scenario_file": dict.fromkeys(
        ("FieldInfo", "preset_choices", "preset_name"),
        "gripwalk.scenario_fields",
    ),
    "gripwalk.viz.meshcat_viewer": dict.fromkeys(
        (
            "ARROW_HEAD_RADIUS",
            "ARROW_SHAFT_RADIUS",
            "BASE_PATH_COLOR",
            "FORCE_COLOR",
            "GOAL_COLOR",
            "GRASP_LIFT",
            "GRASP_RAMP",
            "MARKER_RADIUS",
            "SUPPORT_COLOR",
            "SWING_PATH_COLOR",
            "TERRAIN_RAMP",
            "TRAIL_COLOR",
            "WEAKEST_RADIUS",
        ),
        "gripwalk.viz.viewer_style",
    ),
    "gripwalk.model.kinematics": {
        "frame_id": "gripwalk.model.frames",
        "unique_frame_names": "gripwalk.model.frames",
    },
}


def new_path(old: str) -> str | None:
    """The new path of a module of the old layout (its submodules too), else None."""
    for before, after in MOVED.items():
        if old == before or old.startswith(before + "."):
            return after + old[len(before) :]
    return None


_HERE = Path(__file__).resolve().parent


def _internal(frame: Any) -> bool:
    """A frame of importlib, this module, a gripwalk folder's ``__init__`` or a gripwalk
    module's ``__getattr__`` (the ones that hand out moved names)."""
    filename = frame.f_code.co_filename
    if filename.startswith("<frozen importlib") or filename == importlib.__file__:
        return True
    path = Path(filename).resolve()
    inside = path.parent == _HERE or _HERE in path.parents
    return inside and (
        path.name in ("moved.py", "__init__.py") or frame.f_code.co_name == "__getattr__"
    )


def _warn(old: str, new: str) -> None:
    # the caller's frame: the first outside this module, the folders' __init__ and
    # importlib (warnings skips importlib's bootstrap frames itself)
    level, frame = 2, sys._getframe(1)
    while frame is not None and _internal(frame):
        if not frame.f_code.co_filename.startswith("<frozen importlib"):
            level += 1
        frame = frame.f_back
    warnings.warn(
        f"{old} is now {new} (gripwalk 0.2 moved its modules into folders); "
        "the old path goes in the next release",
        DeprecationWarning,
        stacklevel=level,
    )


class _Alias(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: Any) -> ModuleType:
        _warn(spec.name, self.new)
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        """The module ran under its new name already."""

    def is_package(self, fullname: str) -> bool:
        """Whether the new module is a package (``python -m gripwalk.native`` runs its
        ``__main__``)."""
        spec = importlib.util.find_spec(self.new)
        return spec is not None and spec.submodule_search_locations is not None

    def get_code(self, fullname: str) -> Any:
        """The new module's code, for ``python -m`` of an old path (runpy runs it)."""
        _warn(fullname, self.new)
        spec = importlib.util.find_spec(self.new)
        return spec.loader.get_code(self.new)


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds a module of the old layout at its new path (:data:`MOVED`)."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:
        """The spec of an old path's module (its loader imports the new one), else None."""
        new = new_path(fullname) if fullname.startswith("gripwalk.") else None
        if new is None:
            return None
        loader = _Alias(new)
        return importlib.util.spec_from_loader(fullname, loader, is_package=loader.is_package(new))


def install() -> None:
    """Put the finder first on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedFinder())


def folder_attribute(folder: str, name: str) -> Any:
    """A folder's submodule, or a name of the module whose path the folder took."""
    try:
        return importlib.import_module(f"{folder}.{name}")
    except ModuleNotFoundError as exc:
        if exc.name != f"{folder}.{name}":
            raise
    home = MOVED_INTO_FOLDER[folder]
    module = importlib.import_module(home)
    if name.startswith("__") or not hasattr(module, name):
        raise AttributeError(f"module {folder!r} has no attribute {name!r}")
    _warn(f"{folder}.{name}", f"{home}.{name}")
    value = getattr(module, name)
    setattr(sys.modules[folder], name, value)  # once: the next reads find it
    return value


def moved_name(module: str, name: str) -> Any:
    """A name that ``module`` gave to another module when it was split (:data:`MOVED_NAMES`),
    with a warning; an AttributeError for any other name (a module's ``__getattr__``)."""
    home = MOVED_NAMES.get(module, {}).get(name)
    if home is None:
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    _warn(f"{module}.{name}", f"{home}.{name}")
    return getattr(importlib.import_module(home), name)
