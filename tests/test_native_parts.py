"""Parts of one's own in the kernel's loop (gripwalk.engine.native.parts) against the Python
stepper, the reference: gripper laws (grip_force, forces, breaks, grip_use of one's
own), controllers (a wrapped PD with a damping term, a stateful feedforward), and
what a user gets from a part that fails.

Each case runs the same scenario on both steppers; the native run must equal the
Python one to rounding (forces within 1e-12 N), with the same events, and call the
part as often.
"""

from __future__ import annotations

import threading
import time
import warnings
from dataclasses import dataclass, field, fields

import numpy as np
import pytest
from oracle import check_run
from test_native import assert_same
from test_parts import PullOffShearGripper

from gripwalk.analysis.results import SimulationResult
from gripwalk.engine.assembly import make_controller, make_gripper
from gripwalk.engine.control import PDController
from gripwalk.engine.own_parts import CopyOfEq2, DampedPD, StiffeningSpring
from gripwalk.engine.simulation import make_terrain, simulate
from gripwalk.errors import ConfigurationError, GripwalkWarning, PartError
from gripwalk.scenario import Scenario
from gripwalk.world.bodies import BodyContact
from gripwalk.world.contact import ContactModel, ground_force

#: Comparison II at T = 1 s, one cycle: touch-downs whose forces break the paper's grip.
FAST = Scenario.paper_comparison_2(period=1.0, cycles=1)
#: Comparison II at T = 2 s, one cycle: every grip holds.
SLOW = Scenario.paper_comparison_2(period=2.0, cycles=1)
#: Forces of the two steppers agree within this [N] (the issue's 1e-12 N).
FORCE_TOLERANCE = 1e-12
BACKENDS = ("python", "native")


def gripper_like(cls, scenario, **extra):
    """A gripper model of class ``cls`` with the scenario's gripper parameters."""
    base = make_gripper(scenario)
    return cls(**{**{f.name: getattr(base, f.name) for f in fields(base)}, **extra})


@dataclass(frozen=True)
class SofterGround(ContactModel):
    """Its own ``forces``: Eq. (2) on the held grippers and half the ground's push on
    every gripper below the rock (the whole force method replaced)."""

    def forces(self, positions_world, velocities_world, anchors_world, held, terrain):
        out = self.grip_force(positions_world, velocities_world, anchors_world) * held[:, None]
        height, normal = terrain.surface(positions_world[:, 0], positions_world[:, 1])
        push = ground_force(positions_world, velocities_world, height, normal, *self.ground_gains())
        return out + 0.5 * push


@dataclass(frozen=True)
class HalfUse(ContactModel):
    """Its own grip use (half the built-in one): the driver keeps the record with it."""

    def grip_use(self, forces_world, normals_world):
        return 0.5 * super().grip_use(forces_world, normals_world)


class Feedforward:
    """Stateful: the PD law plus ``gain`` times the change of the planned rates since
    the previous call, and the time of every call kept."""

    def __init__(self, pd: PDController, gain: float) -> None:
        self.pd, self.gain = pd, gain
        self.previous = None
        self.times: list[float] = []

    def torques(self, t, angles, rates, angles_desired, rates_desired, gripper_state):
        self.times.append(t)
        before = rates_desired if self.previous is None else self.previous
        self.previous = np.array(rates_desired)
        tau = self.pd.torques(t, angles, rates, angles_desired, rates_desired, gripper_state)
        return tau + self.gain * (rates_desired - before)


def both(robot, scenario, **parts):
    """The run on the Python stepper and on the native one, with fresh parts each
    (``parts`` maps a part's name to a function of nothing that makes it)."""
    runs = {}
    for backend in ("python", "native"):
        made = {name: make() for name, make in parts.items()}
        runs[backend] = simulate(scenario, robot=robot, backend=backend, **made)
        runs[backend + " parts"] = made
    return runs


def assert_equal_runs(case, runs, scenario):
    python, nat = runs["python"], runs["native"]
    assert python.backend == "python" and nat.backend == "native", case
    assert_same(case, python, nat, scenario.dt)
    gap = np.abs(nat.gripper_force - python.gripper_force).max()
    assert gap <= FORCE_TOLERANCE, (case, gap)


CASES = {
    "copy of Eq. (2)": (SLOW, lambda: {"gripper": lambda: gripper_like(CopyOfEq2, SLOW)}),
    "stiffening spring": (
        FAST,
        lambda: {"gripper": lambda: gripper_like(StiffeningSpring, FAST)},
    ),
    "own forces": (FAST, lambda: {"gripper": lambda: gripper_like(SofterGround, FAST)}),
    "own break rule": (
        FAST,
        lambda: {
            "gripper": lambda: gripper_like(PullOffShearGripper, FAST, pull_off=4.0, shear=12.0)
        },
    ),
    "own grip use": (FAST, lambda: {"gripper": lambda: gripper_like(HalfUse, FAST)}),
    "damped PD": (FAST, lambda: {"controller": lambda: DampedPD(make_controller(FAST), 0.01)}),
    "feedforward and stiffening": (
        FAST,
        lambda: {
            "controller": lambda: Feedforward(make_controller(FAST), 0.05),
            "gripper": lambda: gripper_like(StiffeningSpring, FAST, cubic=1e6),
        },
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_part_of_ones_own_runs_in_the_kernel_as_on_the_python_stepper(kernel, robot, case):
    scenario, parts = CASES[case]
    runs = both(robot, scenario, **parts())
    assert_equal_runs(case, runs, scenario)


def test_a_copy_of_eq2_in_the_kernel_is_what_the_loop_oracle_recomputes(kernel, robot):
    """The oracle (tests/oracle.py) writes Eq. (2) out on its own, step by step."""
    scenario = SLOW.replace(log_interval=0.0)
    result = simulate(
        scenario, robot=robot, backend="native", gripper=gripper_like(CopyOfEq2, scenario)
    )
    assert result.backend == "native"
    check_run("copy of Eq. (2)", result, scenario, robot, make_terrain(scenario))


def test_the_parts_change_the_walk_where_they_should(kernel, robot):
    """Not a run that ignores the part: the stiffening spring lowers the touch-down
    peaks' travel, the break rule of one's own keeps grips the paper's rule breaks,
    and a copy of Eq. (2) is the built-in law to rounding."""
    built_in = simulate(FAST, robot=robot, backend="native")
    assert any(built_in.summary()["detached"])
    shear = simulate(
        FAST,
        robot=robot,
        backend="native",
        gripper=gripper_like(PullOffShearGripper, FAST, pull_off=5.9, shear=12.0),
    )
    assert sum(shear.summary()["detached"]) < sum(built_in.summary()["detached"])
    stiff = simulate(
        FAST, robot=robot, backend="native", gripper=gripper_like(StiffeningSpring, FAST)
    )
    assert np.abs(stiff.gripper_force - built_in.gripper_force[: len(stiff.time)]).max() > 0.1
    slow = simulate(SLOW, robot=robot, backend="native")
    copy = simulate(SLOW, robot=robot, backend="native", gripper=gripper_like(CopyOfEq2, SLOW))
    assert np.abs(copy.gripper_force - slow.gripper_force).max() <= FORCE_TOLERANCE


def test_a_stateful_controller_is_called_once_a_step_at_the_steps_times(kernel, robot):
    scenario = FAST.replace(settle_time=0.0)
    runs = both(robot, scenario, controller=lambda: Feedforward(make_controller(scenario), 0.05))
    python, nat = runs["python parts"]["controller"], runs["native parts"]["controller"]
    assert len(nat.times) == len(python.times) == runs["native"].stats["steps"]
    assert nat.times == python.times
    assert nat.times[:3] == [0.0, scenario.dt, 2 * scenario.dt]


@dataclass(frozen=True)
class Slow(ContactModel):
    """Eq. (2), taking at least ``wait`` seconds on the clock a call."""

    wait: float = 50e-6

    def grip_force(self, position_world, velocity_world, anchor_world):
        until = time.perf_counter() + self.wait
        while time.perf_counter() < until:
            pass
        return super().grip_force(position_world, velocity_world, anchor_world)


def test_the_run_says_how_long_each_python_part_took(kernel, robot, tmp_path):
    scenario = FAST.replace(settle_time=0.0, cycles=1, period=0.5)
    pd = make_controller(scenario)
    start = time.perf_counter()
    run = simulate(
        scenario,
        robot=robot,
        backend="native",
        gripper=gripper_like(Slow, scenario),
        controller=DampedPD(pd, 0.01),
    )
    wall = time.perf_counter() - start
    steps = run.stats["steps"]
    timed = run.stats["part_time"]
    assert set(timed) == {"gripper Slow.grip_force", "controller DampedPD.torques"}
    assert {t["calls"] for t in timed.values()} == {steps}  # each once a step
    grip = timed["gripper Slow.grip_force"]["seconds"]
    # at least the law's own wait a call; less than the whole run's time on the clock
    assert steps * Slow.wait <= grip < wall
    assert 0 < timed["controller DampedPD.torques"]["seconds"] < wall - grip
    assert SimulationResult.load(run.save(tmp_path / "slow.npz")).stats["part_time"] == timed
    assert "part_time" not in simulate(scenario, robot=robot, backend="native").stats


@dataclass(frozen=True)
class CompiledWhere(ContactModel):
    """A grip_force that is C code (numpy's where): no Python bytecode runs in its
    calls, so the interpreter never offers the GIL to another thread during them."""

    grip_force = staticmethod(np.where)


def test_a_run_with_python_parts_lets_other_threads_run(kernel, robot):
    """A run on the main thread holds the GIL for its whole length (pycall.cpp's calls
    take it at no cost) and lets other threads have it every 5 ms, even where the part
    is C code that never hands it over itself: a thread that wakes every millisecond
    keeps ticking through the run."""
    scenario = SLOW.replace(settle_time=0.0)
    ticks: list[float] = []
    stop = threading.Event()

    def tick() -> None:
        while not stop.is_set():
            time.sleep(0.001)
            ticks.append(time.perf_counter())

    thread = threading.Thread(target=tick)
    thread.start()
    try:
        while not ticks:  # the thread runs before the run starts
            time.sleep(0.001)
        start = time.perf_counter()
        run = simulate(scenario, robot=robot, backend="native", gripper=CompiledWhere())
        end = time.perf_counter()
    finally:
        stop.set()
        thread.join()
    assert run.backend == "native" and run.stats["steps"] == 10000
    assert run.stats["part_time"]["gripper CompiledWhere.grip_force"]["calls"] == 10000
    assert sum(start < t < end for t in ticks) >= 10


@dataclass(frozen=True)
class Failing(ContactModel):
    """Fails at step ``at`` in the way ``how`` says: "raise", "shape" or "nan"."""

    how: str = "raise"
    at: int = 300
    calls: list = None

    def grip_force(self, position_world, velocity_world, anchor_world):
        self.calls.append(1)
        force = super().grip_force(position_world, velocity_world, anchor_world)
        if len(self.calls) > self.at:
            if self.how == "raise":
                raise ZeroDivisionError("the law's own bug\nits second line")
            if self.how == "shape":
                return force[:, :2]
            force[1, 2] = np.nan
        return force


class FailingController:
    def __init__(self, pd, at: int) -> None:
        self.pd, self.at, self.calls = pd, at, 0

    def torques(self, t, angles, rates, angles_desired, rates_desired, gripper_state):
        self.calls += 1
        if self.calls > self.at:
            return np.zeros(3)
        return self.pd.torques(t, angles, rates, angles_desired, rates_desired, gripper_state)


FAILURES = {
    "raise": "gripper Failing.grip_force raised ZeroDivisionError: the law's own bug at step 300 "
    "(t = 0.06000 s)",
    "shape": "gripper Failing.grip_force returned an array of shape (4, 2), not (4, 3) at step "
    "300 (t = 0.06000 s)",
    "nan": "gripper Failing.grip_force returned a non-finite value (output 5) at step 300 "
    "(t = 0.06000 s)",
}


@pytest.mark.parametrize("how", list(FAILURES))
def test_a_failing_part_stops_the_run_with_one_line_and_the_result_so_far(kernel, robot, how):
    scenario = SLOW.replace(settle_time=0.0)
    messages = {}
    for backend in ("python", "native"):
        gripper = gripper_like(Failing, scenario, how=how, calls=[])
        with pytest.raises(PartError) as caught:
            simulate(scenario, robot=robot, backend=backend, gripper=gripper)
        message = str(caught.value)
        messages[backend] = message
        assert message.startswith(FAILURES[how]), (backend, message)
        assert "\n" not in message
        result = caught.value.result
        assert result.backend == backend
        assert result.stats["steps"] == 300
        assert result.time[-1] <= 300 * scenario.dt
        assert np.isfinite(result.gripper_force).all()
        if how == "raise":
            assert isinstance(caught.value.exception, ZeroDivisionError)
    assert messages["python"] == messages["native"]


def test_a_failing_controller_is_named(kernel, robot):
    scenario = SLOW.replace(settle_time=0.0)
    for backend in ("python", "native"):
        controller = FailingController(make_controller(scenario), at=40)
        with pytest.raises(
            PartError,
            match=r"^controller FailingController.torques returned an "
            r"array of shape \(3,\), not \(12,\) at step 40 \(t = 0.00800 s\)",
        ):
            simulate(scenario, robot=robot, backend=backend, controller=controller)


class Interrupting(ContactModel):
    def grip_force(self, position_world, velocity_world, anchor_world):
        raise KeyboardInterrupt


def test_an_interrupt_in_a_part_is_an_interrupt(kernel, robot):
    with pytest.raises(KeyboardInterrupt):
        simulate(SLOW, robot=robot, backend="native", gripper=Interrupting())


def test_auto_says_once_why_it_runs_the_python_stepper(kernel, robot, monkeypatch):
    from gripwalk.engine import simulation

    monkeypatch.setattr(simulation, "_FALLBACKS_SAID", set())
    scenario = SLOW.replace(integrator="rk4", cycles=1, settle_time=0.0, period=0.2, dt=1e-3)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = simulate(scenario, robot=robot)
        second = simulate(scenario, robot=robot)
    said = [str(w.message) for w in caught if issubclass(w.category, GripwalkWarning)]
    assert first.backend == second.backend == "python"
    assert said == [
        "the native kernel runs the 'euler' integrator only, got integrator 'rk4': backend "
        "'auto' runs the Python stepper, about 80x slower"
    ]


@dataclass(frozen=True)
class Returns(ContactModel):
    """Eq. (2)'s grip force handed back as ``kind`` says: a list of lists, float32, a
    non-contiguous view, or an int array of the break rule's, none of which pycall.cpp
    copies itself (its converter casts them, as the Python stepper's assignment does)."""

    kind: str = "list"

    def grip_force(self, position_world, velocity_world, anchor_world):
        f = super().grip_force(position_world, velocity_world, anchor_world)
        if self.kind == "list":
            return f.tolist()
        if self.kind == "float32":
            return f.astype(np.float32)
        if self.kind == "strided":
            return np.asfortranarray(f)
        return f

    grip_use = ContactModel.grip_use  # (breaks keeps the built-in limits)

    def breaks(self, forces_world, normals_world, held):
        broken = super().breaks(forces_world, normals_world, held)
        return broken.astype(np.int64) if self.kind == "int breaks" else broken


@pytest.mark.parametrize("kind", ["list", "float32", "strided", "int breaks"])
def test_a_result_of_another_type_is_cast_as_on_the_python_stepper(kernel, robot, kind):
    scenario = FAST.replace(cycles=1)
    runs = both(robot, scenario, gripper=lambda: gripper_like(Returns, scenario, kind=kind))
    if kind == "float32":  # the cast rounds the forces to float32's 1e-7 of them
        python, nat = runs["python"], runs["native"]
        assert nat.backend == "native" and python.events == nat.events
        assert np.abs(nat.gripper_force - python.gripper_force).max() <= 1e-5
    else:
        assert_equal_runs(kind, runs, scenario)


def test_without_pythons_headers_a_python_part_runs_on_the_python_stepper(
    kernel, robot, monkeypatch
):
    """A kernel built without Python.h cannot call a Python part: "auto" says so once
    and runs the Python stepper, "native" refuses; a compiled part still runs native."""
    from gripwalk.engine import simulation
    from gripwalk.engine.native import parts

    monkeypatch.setattr(simulation, "_FALLBACKS_SAID", set())
    monkeypatch.setattr(parts, "python_parts_available", lambda lib: False)
    scenario = SLOW.replace(cycles=1, period=0.2, settle_time=0.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = simulate(scenario, robot=robot, gripper=gripper_like(CopyOfEq2, scenario))
    said = [str(w.message) for w in caught if issubclass(w.category, GripwalkWarning)]
    assert result.backend == "python"
    assert len(said) == 1 and "cannot call the Python part CopyOfEq2.grip_force" in said[0]
    assert "Python.h" in said[0] and "80x slower" in said[0]
    with pytest.raises(ConfigurationError, match=r"backend 'native' cannot call the Python part"):
        simulate(scenario, robot=robot, backend="native", gripper=gripper_like(CopyOfEq2, scenario))
    assert simulate(scenario, robot=robot).backend == "native"  # the built-in parts


# --- a body-contact law of one's own -------------------------------------------------
@dataclass(frozen=True)
class CopyOfBodyLaw(BodyContact):
    """BodyContact.forces as a law of one's own: its outputs checked, called from the
    kernel's loop through pycall.cpp; the built-in law's forces to rounding."""

    calls: list = field(default_factory=list, compare=False)

    def forces(self, points, velocities, depth, normals, anchors, sticking):
        self.calls.append(len(depth))
        return BodyContact.forces(self, points, velocities, depth, normals, anchors, sticking)


@dataclass(frozen=True)
class HertzBodies(BodyContact):
    """A Hertzian push, k depth^1.5 / sqrt(1 mm), no friction, and a log of how many
    spheres each call had."""

    calls: list = field(default_factory=list, compare=False)

    def forces(self, points, velocities, depth, normals, anchors, sticking):
        self.calls.append(len(depth))
        speed = np.einsum("ij,ij->i", velocities, normals)
        push = self.body_stiffness * depth**1.5 / np.sqrt(1e-3) - self.body_damping * speed
        push = np.maximum(push, 0.0)
        return push[:, None] * normals, np.where(sticking[:, None], anchors, points)


@dataclass(frozen=True)
class BadBodies(BodyContact):
    """Returns ``how`` ("shape": forces of 2 columns; "nan"; "raise") at its 3rd call."""

    how: str = "shape"
    calls: list = field(default_factory=list, compare=False)

    def forces(self, points, velocities, depth, normals, anchors, sticking):
        self.calls.append(len(depth))
        forces, anchors = BodyContact.forces(
            self, points, velocities, depth, normals, anchors, sticking
        )
        if len(self.calls) == 3:
            if self.how == "raise":
                raise ZeroDivisionError("the rock is too hard")
            if self.how == "shape":
                return forces[:, :2], anchors
            forces = forces.copy()
            forces[-1, 2] = np.nan
        return forces, anchors


def _collapse():
    from test_bodies import COLLAPSE

    return COLLAPSE.replace(period=0.5, sway=0.0)


@pytest.mark.filterwarnings("ignore::gripwalk.errors.GripwalkWarning")  # limp, on purpose
def test_a_body_law_of_ones_own_runs_in_the_kernel_as_on_the_python_stepper(kernel, robot):
    scenario = _collapse()
    law = scenario.part(BodyContact)
    copies = {
        b: CopyOfBodyLaw(**{f.name: getattr(law, f.name) for f in fields(law)}) for b in BACKENDS
    }
    built_in = simulate(scenario, robot=robot, backend="native")
    assert built_in.summary()["body_contacts"] > 0  # the bodies land on the rock
    runs = {b: simulate(scenario, robot=robot, backend=b, body_contact=copies[b]) for b in BACKENDS}
    assert copies["native"].calls == copies["python"].calls and len(copies["native"].calls) > 10
    for backend, run in runs.items():  # (the bodies' forces to test_native's FORCE_ATOL)
        assert run.backend == backend
        assert_same(f"copy of the body law, {backend}", built_in, run, scenario.dt)
    # (the copy's numpy and the built-in law's C++ differ at rounding, which the
    # collapse's stiff contacts grow to 1e-11 N over the run: within FORCE_ATOL)
    hertz = {
        b: HertzBodies(**{f.name: getattr(law, f.name) for f in fields(law)}) for b in BACKENDS
    }
    runs = {b: simulate(scenario, robot=robot, backend=b, body_contact=hertz[b]) for b in BACKENDS}
    assert_same("Hertzian bodies", runs["python"], runs["native"], scenario.dt)
    # called at the same steps with the same spheres, and a law of its own: not the built-in
    assert hertz["native"].calls == hertz["python"].calls and len(hertz["native"].calls) > 10
    assert np.abs(runs["native"].body_force - built_in.body_force).max() > 1.0


BODY_FAILURES = {
    "shape": r"body contact BadBodies.forces returned forces of shape \(\d+, 2\), not \(\d+, 3\)",
    "nan": r"body contact BadBodies.forces returned a non-finite value \(output \d+\)",
    "raise": r"body contact BadBodies.forces raised ZeroDivisionError: the rock is too hard",
}


@pytest.mark.filterwarnings("ignore::gripwalk.errors.GripwalkWarning")
@pytest.mark.parametrize("how", list(BODY_FAILURES))
def test_a_failing_body_law_stops_the_run_with_one_line_on_both_steppers(kernel, robot, how):
    scenario = _collapse()
    law = scenario.part(BodyContact)
    said = {}
    for backend in BACKENDS:
        bad = BadBodies(**{f.name: getattr(law, f.name) for f in fields(law)}, how=how)
        with pytest.raises(PartError, match=BODY_FAILURES[how] + r" at step \d+") as caught:
            simulate(scenario, robot=robot, backend=backend, body_contact=bad)
        said[backend] = str(caught.value)
        assert caught.value.result.time.size > 0  # the run up to the step before
        assert len(bad.calls) == 3
    assert said["python"] == said["native"]


def test_a_body_law_needs_the_bodies_to_touch(robot):
    with pytest.raises(ConfigurationError, match="body_contact: a body-contact law needs"):
        simulate(SLOW.replace(body_contact=False), robot=robot, body_contact=CopyOfBodyLaw())
