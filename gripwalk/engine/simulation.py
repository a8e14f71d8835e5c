"""Simulate one walk: :func:`simulate`, the library's entry point.

Before the loop, everything that does not depend on the simulated state is built
and planned from the scenario (:mod:`gripwalk.engine.assembly`: the robot, the terrain, the
parts, the walk plan). The loop (:mod:`gripwalk.engine.driver`) then does, step by step,
with the stepper the backend chooses (:mod:`gripwalk.engine.steppers`,
:mod:`gripwalk.engine.native`):

    gripper kinematics -> touch-downs and lift-offs -> ground reaction forces (Eq. 2)
    -> torques (Eq. 5) -> forward dynamics (Eq. 1, ABA) -> integrate
    -> detachment check -> log -> flotation / time-out check

Any part can be the user's own: ``simulate(scenario, controller=..., gripper=...,
planner=...)`` (see :class:`gripwalk.engine.control.PDController`,
:class:`gripwalk.world.contact.ContactModel` and :class:`gripwalk.plan.crawl.CrawlPlanner` for
what each must provide).
"""

from __future__ import annotations

import contextlib
import functools
import sys
import threading
import types
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from gripwalk.analysis.results import SimulationResult
from gripwalk.engine import driver, driver_state

# the world-building helpers, here too for the scripts that import them from here
from gripwalk.engine.assembly import (  # noqa: F401
    TERRAIN_MARGIN,
    World,
    build_world,
    check_walk_fits,
    make_gait,
    make_terrain,
    plan_walk,
    scenario_dynamics,
)
from gripwalk.engine.steppers import PythonStepper
from gripwalk.errors import ConfigurationError, GripwalkError, GripwalkWarning
from gripwalk.model.dynamics import gravity_vector
from gripwalk.model.robot import Robot
from gripwalk.scenario import Scenario
from gripwalk.world.terrain import Terrain

#: The driver's constants, here too.
PLAN_BLOCK = driver_state.PLAN_BLOCK
DIVERGENCE_SPEED = driver_state.DIVERGENCE_SPEED
COLLISION_DEPTH = driver_state.COLLISION_DEPTH


def simulate(
    scenario: Scenario,
    robot: Robot | None = None,
    terrain: Terrain | None = None,
    callback: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
    callback_interval: float = 0.02,
    initial_velocity: np.ndarray | None = None,
    backend: str = "auto",
    *,
    controller: Any = None,
    gripper: Any = None,
    planner: Any = None,
    body_contact: Any = None,
) -> SimulationResult:
    """Simulate one walk.

    Args:
        scenario: all parameters.
        robot: a loaded robot (loaded from ``scenario.urdf`` if None).
        terrain: the terrain (made from the scenario if None).
        callback: called as ``callback(t, q, gripper_force)`` every
            ``callback_interval`` seconds of simulated time (a live viewer);
            never inside the dynamics.
        callback_interval: [s].
        initial_velocity: generalised velocity (nv,) at t = 0 (at rest if None).
        backend: "python" (the Python steppers), "native" (the compiled Euler step of
            :mod:`gripwalk.engine.native`, compiled on first use into a cache, with one line
            on stderr, or beforehand by ``python -m gripwalk.engine.native build``) or
            "auto": native when the integrator is "euler" and the robot's joints are
            supported, with any parts (a part of one's own is called from the
            kernel's loop, :mod:`gripwalk.engine.native.parts`); else python, with a
            :class:`~gripwalk.errors.GripwalkWarning` once per process and reason
            (another integrator, a joint the kernel lacks, no kernel built). Both
            give the same result to rounding (below 1e-12 N in the forces of the
            paper's runs), each bit for bit from run to run. ``result.backend`` says
            which ran.
        controller: the controller (the scenario's PD law of Eq. (5) if None); any
            object with :meth:`~gripwalk.engine.control.PDController.torques`.
        gripper: the gripper model (the scenario's :class:`~gripwalk.world.contact.ContactModel`
            if None); a subclass of it with its own force law or break rule.
        planner: the gait planner (the scenario's crawl gait if None); any object with
            ``plan(robot, terrain) -> WalkPlan`` (:class:`~gripwalk.plan.crawl.CrawlPlanner`).
        body_contact: the bodies' contact law (the scenario's
            :class:`~gripwalk.world.bodies.BodyContact` if None); any object with its
            ``forces``. It needs the scenario's ``body_contact`` on.

    Raises:
        ConfigurationError: the walk does not fit on the terrain, a bad
            initial velocity or backend, or backend "native" when it cannot run
            (another integrator, an unsupported joint, no kernel).
        PartError: a part of one's own raised, or returned a wrong or non-finite
            output; its ``result`` holds the run up to the step before.
        SimulationDivergedError: the state became non-finite or exploded; its
            ``result`` holds what was simulated until then.
        UnreachableTargetError: the plan asks a leg for a point out of reach.
    """
    _check_backend(backend)
    world = build_world(
        scenario,
        robot,
        terrain,
        controller=controller,
        gripper=gripper,
        planner=planner,
        body_contact=body_contact,
    )
    v0 = np.zeros(world.robot.model.nv)
    if initial_velocity is not None:
        v0 = np.array(initial_velocity, dtype=float)
        if v0.shape != (world.robot.model.nv,) or not np.isfinite(v0).all():
            raise ConfigurationError(
                f"initial_velocity must be {world.robot.model.nv} finite numbers, got "
                f"{np.array2string(np.asarray(initial_velocity), precision=4)}"
            )
    return driver.run(world, _stepper(backend, world), v0, callback, callback_interval)


BACKENDS = ("auto", "python", "native")


def simulate_many(
    scenarios: Iterable[Scenario],
    workers: int | None = None,
    *,
    backend: str = "auto",
    gripper: Any = None,
    controller: Any = None,
    planner: Any = None,
    body_contact: Any = None,
    errors: str = "raise",
) -> list[SimulationResult]:
    """Simulate many walks on threads of this process; the results in input order.

    The native kernel releases the GIL while it steps (ctypes does, for each
    segment of steps between two events), so native runs on ``workers`` threads
    use as many cores, with no process to start and nothing to pickle. Runs on the
    Python loop (``backend="python"``, another integrator) hold the GIL and gain
    little from threads: use :func:`gripwalk.studies.sweep` with
    ``executor="processes"`` for them, and its ``"dask"`` executor to go past one
    machine. Each result is the one ``simulate(scenario, backend=backend)`` gives,
    bit for bit.

    Parts of one's own (``gripper``, ``controller``, ``planner``, ``body_contact``) are given as for
    :func:`simulate`, each either one part that every run shares (it must keep no
    state between calls: runs on other threads call it too) or a function of the
    scenario that makes each run's own (``controller=lambda sc: Filtered(...)``;
    any part that keeps state, such as a filter or a log of its calls). A run with a
    part of one's own in Python holds the GIL while the part runs, once a step (a run
    on the main thread holds it throughout, which makes each call cheaper; the
    threads here take it for each call, so that they overlap the compiled steps; with
    ``workers=1``, or a single run, the runs go on the calling thread and hold it
    throughout, as there): two
    threads then gain less than with the built-in or compiled parts
    (:mod:`gripwalk.engine.compiled`), and processes (:func:`gripwalk.studies.sweep` with
    ``executor="processes"``) are the faster route for a part whose own time is
    larger than the kernel's step (docs/guide/own-part.md has the figures).

    Args:
        scenarios: the scenarios to run.
        workers: threads (default: the number of CPUs; never more than the runs).
        backend: as for :func:`simulate`.
        gripper, controller, planner, body_contact: a part for every run, or a
            function of the scenario making each run's (None: the scenario's built-in
            part).
        errors: "raise" (the first error a run raised, as below) or "return" (a run
            that raised a :class:`~gripwalk.errors.GripwalkError` has it in its place
            of the list, and the other runs go on: a search over many candidate walks,
            some of which a planner refuses).

    Returns:
        One :class:`~gripwalk.analysis.results.SimulationResult` per scenario (or, with
        ``errors="return"``, its GripwalkError), in order.

    Raises:
        ConfigurationError: ``workers`` not a positive integer, an item that is
            not a :class:`~gripwalk.scenario.Scenario`, a bad backend.
        GripwalkError: the first error (in input order) that a run raised, such
            as :class:`~gripwalk.errors.SimulationDivergedError`, once the runs in
            progress have finished (the runs not yet started are cancelled).
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    if workers is not None and (
        not isinstance(workers, int) or isinstance(workers, bool) or workers < 1
    ):
        raise ConfigurationError(f"workers must be an integer >= 1, got {workers!r}")
    _check_backend(backend)
    if errors not in ("raise", "return"):
        raise ConfigurationError(f"errors must be 'raise' or 'return', got {errors!r}")
    if isinstance(scenarios, Scenario):
        raise ConfigurationError("simulate_many takes a list of scenarios; for one, use simulate")
    items = list(scenarios)
    for i, sc in enumerate(items):
        if not isinstance(sc, Scenario):
            raise ConfigurationError(f"scenarios[{i}] must be a Scenario, got {sc!r}")
    makers = {
        name: _part_maker(name, part)
        for name, part in (
            ("gripper", gripper),
            ("controller", controller),
            ("planner", planner),
            ("body_contact", body_contact),
        )
    }
    if not items:
        return []
    if backend != "python" and any(sc.integrator == "euler" for sc in items):
        from gripwalk.engine import native

        # compile the kernel (if it must be) before the threads start; if it cannot
        # be, each run falls back (or raises) as simulate says
        with contextlib.suppress(native.NativeError):
            native.ensure()
    n = min(workers or os.cpu_count() or 1, len(items))

    def one(sc: Scenario) -> SimulationResult:
        parts = {name: make(sc) for name, make in makers.items()}
        given = {k: v for k, v in parts.items() if v is not None}
        if errors == "raise":
            return simulate(sc, backend=backend, **given)
        try:
            return simulate(sc, backend=backend, **given)
        except GripwalkError as exc:
            return exc

    if n == 1:
        return [one(sc) for sc in items]
    with (
        _short_switch_interval(),
        ThreadPoolExecutor(max_workers=n, thread_name_prefix="gripwalk") as pool,
    ):
        futures = [pool.submit(one, sc) for sc in items]
        try:
            return [future.result() for future in futures]
        finally:
            for future in futures:
                future.cancel()


#: The interpreter's thread switch interval [s] while :func:`simulate_many` runs
#: threads (Python's default is 5 ms). A thread back from the kernel waits for the
#: GIL until the thread holding it lets go, at the latest after this interval: with
#: the default, a run waits milliseconds at each of its events while the other is in
#: a stretch of Python (its setup, its result), the larger part of what keeps 2
#: threads from 2x.
THREAD_SWITCH_INTERVAL = 2e-4
_SWITCH_LOCK = threading.Lock()
_SWITCH_USERS = [0, 0.0]  # the simulate_many calls under way, the interval before them


@contextlib.contextmanager
def _short_switch_interval():
    """:data:`THREAD_SWITCH_INTERVAL` while any simulate_many call runs its threads;
    the interval that was set before, after the last one."""
    with _SWITCH_LOCK:
        if _SWITCH_USERS[0] == 0:
            _SWITCH_USERS[1] = sys.getswitchinterval()
            sys.setswitchinterval(min(_SWITCH_USERS[1], THREAD_SWITCH_INTERVAL))
        _SWITCH_USERS[0] += 1
    try:
        yield
    finally:
        with _SWITCH_LOCK:
            _SWITCH_USERS[0] -= 1
            if _SWITCH_USERS[0] == 0:
                sys.setswitchinterval(_SWITCH_USERS[1])


#: What :func:`simulate_many` takes for a function making each run's part.
_MAKERS = (types.FunctionType, types.MethodType, types.BuiltinFunctionType, functools.partial)


def _part_maker(name: str, part: Any) -> Callable[[Scenario], Any]:
    """A function of the scenario giving the run's part ``name``: ``part`` itself if
    it is such a function (a def, a lambda, a bound method, a partial), else one
    returning ``part`` (or None) for every run."""
    if isinstance(part, _MAKERS):
        return part
    if isinstance(part, type):
        raise ConfigurationError(
            f"{name} must be a part, or a function of the scenario that makes one, got "
            f"the class {part.__name__} (pass {part.__name__}(...) or "
            f"lambda scenario: {part.__name__}(...))"
        )
    return lambda _scenario: part


def _check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise ConfigurationError(
            f"backend must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}"
        )


def _stepper(backend: str, world: World):
    """The stepper of this run: the native one (the built-in parts compiled, a part of
    one's own called from its loop), or the Python stepper of the scenario's integrator
    where the kernel cannot run."""
    kernel = native_kernel(backend, world)
    if kernel is not None:
        from gripwalk.engine.native.stepper import NativeStepper

        return NativeStepper(kernel, world)
    return PythonStepper(world.scenario.integrator)


def native_kernel(backend: str, world: World):
    """The native kernel for this run (a ``NativeModel`` of the world's dynamics
    model, with its joint damping and armature), or None for a Python stepper.
    ``backend`` is one of :data:`BACKENDS`. Parts of one's own run in the kernel's
    loop; the kernel cannot run another integrator than "euler" or a joint it lacks,
    nor run where it cannot be built: "auto" then runs the Python stepper and says so
    once per process and reason (a :class:`~gripwalk.errors.GripwalkWarning`).

    Raises:
        ConfigurationError: backend "native" and the kernel cannot run this world.
    """
    if backend == "python":
        return None
    from gripwalk.engine import native

    scenario = world.scenario
    reason = None
    if scenario.integrator != "euler":
        reason = f"runs the 'euler' integrator only, got integrator {scenario.integrator!r}"
    else:
        try:
            native.check_model(world.dynamics.model)
        except native.NativeError as exc:
            reason = f"cannot run this robot: {exc}"
    if reason is not None:
        if backend == "auto":
            _warn_python_fallback(f"the native kernel {reason}")
            return None
        raise ConfigurationError(f"backend 'native' {reason}; use backend 'python' or 'auto'")
    try:
        lib = native.ensure()  # compiled on first use
    except native.NativeError as exc:
        if backend == "auto":
            first = str(exc).splitlines()[0] if str(exc) else "unknown reason"
            _warn_python_fallback(
                f"the native kernel is unavailable ({first}; `{native.BUILD_COMMAND}` says why)"
            )
            return None
        raise ConfigurationError(
            f"backend 'native' cannot run: {exc} (`{native.BUILD_COMMAND}` says why)"
        ) from exc
    from gripwalk.engine.native.parts import python_methods, python_parts_available

    own = python_methods(world.gripper, world.controller, world.body_contact)
    if own and not python_parts_available(lib):
        reason = (
            f"cannot call the Python part {own[0]} from its loop: it was built without "
            f"Python's headers (Python.h; install python3-dev, then "
            f"`{native.BUILD_COMMAND} --force`)"
        )
        if backend == "auto":
            _warn_python_fallback(f"the native kernel {reason}")
            return None
        raise ConfigurationError(f"backend 'native' {reason}; use backend 'python' or 'auto'")
    try:
        return native.NativeModel(
            world.dynamics.model,
            world.robot.gripper_frame_ids,
            gravity_vector(scenario.gravity_terrain),
        )
    except native.NativeError as exc:
        if backend == "auto":
            _warn_python_fallback(f"the native kernel cannot run this robot: {exc}")
            return None
        raise ConfigurationError(f"backend 'native' cannot run: {exc}") from exc


#: The reasons this process has said that "auto" runs the Python stepper.
_FALLBACKS_SAID: set[str] = set()
_FALLBACK_LOCK = threading.Lock()


def _warn_python_fallback(reason: str) -> None:
    """One warning per process and reason: "auto" runs the Python stepper."""
    with _FALLBACK_LOCK:
        if reason in _FALLBACKS_SAID:
            return
        _FALLBACKS_SAID.add(reason)
    import warnings

    warnings.warn(
        f"{reason}: backend 'auto' runs the Python stepper, about 80x slower",
        GripwalkWarning,
        stacklevel=5,
    )
