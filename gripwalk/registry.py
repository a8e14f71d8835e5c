"""Open registries: a part of one's own, named, is valid wherever a built-in's name is.

``gripwalk.register(kind, name, factory)`` adds ``name`` to the choices of one kind
of part; from then on the name is valid in a :class:`~gripwalk.scenario.Scenario`,
a TOML scenario file, a sweep axis and on the command line, and ``gripwalk info``
lists it with the file it came from. The kinds, what each entry is, and the field
or flag that names it:

============  ==========================================================  ===============
kind          the entry                                                   named by
============  ==========================================================  ===============
integrator    ``step(model, q, v, accel, dt) -> (q_next, v_next)``        ``integrator``
              (:data:`gripwalk.model.dynamics.STEPPERS`; Python stepper)
swing         ``path(x0, xf, t0, tf, step_height) -> Path`` of            ``trajectory``
              polynomial segments
              (:data:`gripwalk.plan.swings.SWING_PATHS`; the compiled
              loop runs it)
gripper       a dict of the gripper's scenario fields (a preset of        ``gripper``
              :data:`gripwalk.world.gripper_presets.GRIPPER_PRESETS`)     (TOML,
                                                                          ``--gripper``)
robot         a URDF path, a ``(urdf, legs)`` pair, or a function         ``robot``
              returning one (:data:`gripwalk.model.robot.ROBOTS`)
controller    ``make(scenario, robot) -> controller`` (its                ``controller``
              ``torques(...)``;
              :data:`gripwalk.engine.assembly.CONTROLLERS`)
============  ==========================================================  ===============

Each table lives in the module that owns the part; this module only adds to them,
checks what is added (before any run: a swing is evaluated once, a gripper's values
build a gripper) and finds the names. A registration is made by running Python:
a script's own ``import gripwalk; gripwalk.register(...)``; the command line's
``--plugin FILE.py`` (or a module name), which also goes to worker processes
through the environment variable ``GRIPWALK_PLUGINS`` (paths or module names
separated by ``os.pathsep``); and an installed package's entry point in the group
``gripwalk.plugins``, loaded the first time a name is not found.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripwalk.errors import ConfigurationError, require

#: The environment variable of the plugins every gripwalk process loads (paths of
#: Python files or module names, separated by ``os.pathsep``).
PLUGINS_VARIABLE = "GRIPWALK_PLUGINS"
#: The entry-point group of installed packages' plugins.
ENTRY_POINT_GROUP = "gripwalk.plugins"


@dataclass(frozen=True)
class Kind:
    """One kind of part: where its table is and what names it."""

    #: the module and the name of the table (a dict name -> entry)
    home: str
    table: str
    #: the scenario field (or TOML key) that names an entry
    field: str
    #: what an entry is, for messages
    entry: str
    #: a function's number of arguments (checked here), else None and ``check``: the
    #: function of the owner module (or a dotted path to one of another module) that
    #: checks an entry and returns what to keep
    arguments: int | None = None
    check: str = ""


KINDS: dict[str, Kind] = {
    "integrator": Kind(
        "gripwalk.model.dynamics",
        "STEPPERS",
        "integrator",
        "a function step(model, q, v, accel, dt)",
        arguments=5,
    ),
    "swing": Kind(
        "gripwalk.plan.swings",
        "SWING_PATHS",
        "trajectory",
        "a function path(x0, xf, t0, tf, step_height) -> gripwalk.plan.trajectory.Path",
        check="check_swing_entry",
    ),
    "gripper": Kind(
        "gripwalk.world.gripper_presets",
        "GRIPPER_PRESETS",
        "gripper",
        "a dict of the gripper's parameters",
        check="check_gripper_entry",
    ),
    "robot": Kind(
        "gripwalk.model.robot",
        "ROBOTS",
        "robot",
        "a URDF path, a (urdf, legs) pair or a function returning one",
        check="gripwalk.model.legs.check_robot_entry",
    ),
    "controller": Kind(
        "gripwalk.engine.assembly",
        "CONTROLLERS",
        "controller",
        "a function make(scenario, robot) -> a controller with torques(...)",
        arguments=2,
    ),
}

#: Where each entry registered here came from (kind, name) -> a file or module.
_ORIGINS: dict[tuple[str, str], str] = {}
_LOCK = threading.RLock()
#: the plugins run in this process, in order (a file's resolved path, or a module's name)
_LOADED: dict[str, None] = {}
_ENTRY_POINTS_LOADED = False


def _table(kind: str) -> dict[str, Any]:
    require(
        kind in KINDS,
        f"kind must be one of {', '.join(map(repr, KINDS))}, got {kind!r}",
    )
    spec = KINDS[kind]
    return getattr(importlib.import_module(spec.home), spec.table)


def register(kind: str, name: str, factory: Any, *, source: str = "", replace: bool = False):
    """Make ``factory`` the part ``name`` of ``kind`` (one of :data:`KINDS`).

    Args:
        kind: "integrator", "swing", "gripper", "robot" or "controller".
        name: the name a scenario, a file or a flag gives it (letters, digits, "-",
            "_" and "."; not a built-in's).
        factory: the entry (:data:`KINDS` says what each kind takes).
        source: a gripper preset's line on where its figures come from (``gripwalk
            info --grippers``); the registering file if empty.
        replace: whether ``name`` may already be registered (by this or another
            plugin; a built-in name stays the built-in's).

    Returns:
        ``factory`` (so that ``register`` can be used as a decorator's body).

    Raises:
        ConfigurationError: an unknown kind, a bad or taken name, or an entry that is
            not what the kind takes (a swing that is not a path from ``x0`` to ``xf``,
            a gripper's parameter that does not exist or is out of its bounds), before
            anything is registered.
    """
    table = _table(kind)
    require(
        isinstance(name, str) and name != "" and all(c.isalnum() or c in "-_." for c in name),
        f"name must be a non-empty string of letters, digits, '-', '_' and '.', got {name!r}",
    )
    if name in table and (kind, name) not in _ORIGINS:  # (a name nobody registered)
        raise ConfigurationError(f"name {name!r} is gripwalk's own {kind}; give yours another name")
    if name in table and not replace:
        raise ConfigurationError(
            f"{kind} {name!r} is already registered (from {_ORIGINS.get((kind, name), '?')}); "
            "pass replace=True to replace it"
        )
    where = _caller()
    entry = _entry(kind, name, factory, source or where)
    with _LOCK:
        if name in table and not replace:  # (registered meanwhile, by another thread)
            raise ConfigurationError(f"{kind} {name!r} is already registered; pass replace=True")
        table[name] = entry
        _ORIGINS[(kind, name)] = where
    return factory


def names(kind: str) -> tuple[str, ...]:
    """The names of ``kind``: the built-ins first, then those registered (installed
    packages' too), in order."""
    load_environment()
    _load_entry_points()
    return tuple(_table(kind))


def lookup(kind: str, name: Any, parameter: str | None = None) -> Any:
    """The entry ``name`` of ``kind``; an installed package's plugins are loaded the
    first time a name is missing.

    Raises:
        ConfigurationError: an unknown name: the message names ``parameter`` (the
            kind's field by default) and every known name.
    """
    check(kind, name, parameter)
    return _table(kind)[name]


def check(kind: str, name: Any, parameter: str | None = None) -> str:
    """``name`` if it names a part of ``kind``, else the error of :func:`lookup`."""
    table = _table(kind)
    load_environment()
    if isinstance(name, str) and name not in table:
        _load_entry_points()
    if isinstance(name, str) and name in table:
        return name
    field = parameter or KINDS[kind].field
    known = ", ".join(map(repr, table))
    raise ConfigurationError(
        f"{field} must be one of {known}, got {name!r} (or a {kind} registered with "
        f"gripwalk.register({kind!r}, name, ...))"
    )


def origin(kind: str, name: str) -> str:
    """Where the entry came from: "gripwalk" for a built-in, else the file that
    registered it (a plugin's, or a script's)."""
    _table(kind)
    return _ORIGINS.get((kind, name), "gripwalk")


def registered() -> dict[str, tuple[str, ...]]:
    """Each kind's names that plugins registered (not the built-ins)."""
    load_environment()
    _load_entry_points()
    return {kind: tuple(n for n in names(kind) if (kind, n) in _ORIGINS) for kind in KINDS}


def load_plugin(source: str | os.PathLike) -> None:
    """Run a plugin once: a Python file (its path) or an importable module (its name),
    under the registry's lock, and add it to :data:`PLUGINS_VARIABLE` (so that the
    processes started from this one, a Dask ``LocalCluster``'s workers among them, load
    it too). The file's folder is not put on ``sys.path``. A plugin that fails leaves
    none of its names registered, and may be loaded again once mended.

    Raises:
        ConfigurationError: no such file or module, or the plugin raised (its error in
            one line).
    """
    text = os.fspath(source)
    key = str(Path(text).resolve()) if text.endswith(".py") else text
    with _LOCK:  # (an RLock: the plugin's own register calls take it again)
        if key in _LOADED:
            return
        before = set(_ORIGINS)
        try:
            _run_plugin(text, key)
        except BaseException:
            for kind, name in set(_ORIGINS) - before:  # its names go with it
                _table(kind).pop(name, None)
                _ORIGINS.pop((kind, name), None)
            raise
        _LOADED[key] = None
    present = [s for s in os.environ.get(PLUGINS_VARIABLE, "").split(os.pathsep) if s]
    if key not in present:
        os.environ[PLUGINS_VARIABLE] = os.pathsep.join([*present, key])


def _run_plugin(text: str, key: str) -> None:
    try:
        if text.endswith(".py"):
            path = Path(key)
            require(path.is_file(), f"plugin {text}: no such file")
            # (a module of sys.modules: its dataclasses resolve their annotations, and
            # its parts pickle to worker processes, which load it under the same name)
            stem = "".join(c if c.isalnum() else "_" for c in path.stem)
            digest = hashlib.sha1(key.encode()).hexdigest()[:8]
            name = f"gripwalk_plugin_{stem}_{digest}"
            spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                sys.modules.pop(name, None)
                raise
        else:
            importlib.import_module(text)
    except ConfigurationError as exc:
        message = str(exc)
        raise ConfigurationError(
            message if message.startswith("plugin ") else f"plugin {text}: {message}"
        ) from None
    except ModuleNotFoundError as exc:
        raise ConfigurationError(f"plugin {text}: no such module ({exc.name})") from None
    except Exception as exc:  # a user's code: its error in one line
        raise ConfigurationError(f"plugin {text}: {type(exc).__name__}: {exc}") from None


def plugin_sources() -> list[str]:
    """The plugins this process has run (files resolved, modules by name), in order:
    what a worker process loads to know the same names."""
    with _LOCK:
        return list(_LOADED)


def use_plugins(sources: list[str]) -> None:
    """Load each of ``sources`` (:func:`load_plugin`, which also puts it in
    :data:`PLUGINS_VARIABLE`)."""
    for source in sources:
        load_plugin(source)


def load_environment() -> None:
    """Load the plugins that :data:`PLUGINS_VARIABLE` names (each once).

    Raises:
        ConfigurationError: one of them fails (:func:`load_plugin`).
    """
    for source in os.environ.get(PLUGINS_VARIABLE, "").split(os.pathsep):
        if source.strip():
            load_plugin(source.strip())


def _load_entry_points() -> None:
    """Run every installed package's plugin (the entry points of
    :data:`ENTRY_POINT_GROUP`) once; one that fails does not keep the others from
    loading, and its error is raised after them."""
    global _ENTRY_POINTS_LOADED
    with _LOCK:
        if _ENTRY_POINTS_LOADED:
            return
        _ENTRY_POINTS_LOADED = True
        from importlib.metadata import entry_points

        failed = None
        for point in entry_points(group=ENTRY_POINT_GROUP):
            try:
                loaded = point.load()
                if callable(loaded):
                    loaded()
            except Exception as exc:  # an installed package's bug: named, not a traceback
                failed = failed or ConfigurationError(
                    f"plugin {point.name} ({point.value}): {type(exc).__name__}: {exc}"
                )
        if failed is not None:
            raise failed


def _caller() -> str:
    """The file that called :func:`register` (for ``gripwalk info``)."""
    for frame in inspect.stack()[2:]:
        if not frame.filename.endswith(os.path.join("gripwalk", "registry.py")):
            return frame.filename
    return "?"


# --- what each kind takes -------------------------------------------------------------


def check_callable(kind: str, name: str, factory: Any, arguments: int) -> Callable:
    """``factory`` if it is a function of ``arguments`` positional arguments.

    Raises:
        ConfigurationError: not a function, or one of other arguments (naming ``kind``
            and ``name`` and what the kind takes).
    """
    if not callable(factory):
        raise ConfigurationError(
            f"{kind} {name!r} must be {KINDS[kind].entry}, got {type(factory).__name__}"
        )
    try:
        inspect.signature(factory).bind(*range(arguments))
    except TypeError:
        raise ConfigurationError(
            f"{kind} {name!r} must take {arguments} arguments: {KINDS[kind].entry}"
        ) from None
    except ValueError:  # (a builtin without a signature)
        pass
    return factory


def _entry(kind: str, name: str, factory: Any, source: str) -> Any:
    """The entry to keep: the kind's check in its owner module (``check_entry(name,
    factory, source)``: the owner knows what its parts must be), or a function's arity."""
    spec = KINDS[kind]
    if spec.arguments is not None:
        return check_callable(kind, name, factory, spec.arguments)
    home, _, function = spec.check.rpartition(".")
    owner = importlib.import_module(home or spec.home)
    return getattr(owner, function)(name, factory, source)
