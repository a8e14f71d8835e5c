"""simulate_many: many runs on threads, each the result simulate gives, in order."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import gripwalk
from gripwalk.engine.simulation import simulate, simulate_many
from gripwalk.errors import ConfigurationError, GripwalkError
from gripwalk.scenario import Scenario
from gripwalk.studies.executors import LOCAL_THREADS_BELOW_STEPS, Runner, local_executor
from gripwalk.studies.sweeps import sweep

#: A short walk (one cycle, coarse step, no settling): a fraction of a second.
SHORT = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=1e-3, settle_time=0.0)
ARRAYS = ("time", "q", "v", "q_desired", "gripper_force", "torque", "gripper_state")


def assert_identical(a, b) -> None:
    """Two results are the same bit for bit (arrays, events, summary, backend)."""
    assert a.backend == b.backend
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.events == b.events
    assert a.summary() == b.summary()


def test_exported_from_the_package():
    assert gripwalk.simulate_many is simulate_many
    assert "simulate_many" in gripwalk.__all__


@pytest.mark.parametrize("backend", ["native", "python"])
def test_threads_give_the_serial_results_in_order(kernel, backend):
    scenarios = [SHORT.replace(seed=s, period=p) for s in (0, 1, 2) for p in (1.0, 1.5)]
    serial = [simulate(sc, backend=backend) for sc in scenarios]
    threaded = simulate_many(scenarios, workers=2, backend=backend)
    assert len(threaded) == len(scenarios)
    for sc, a, b in zip(scenarios, serial, threaded, strict=True):
        assert (b.scenario["seed"], b.scenario["period"]) == (sc.seed, sc.period)
        assert_identical(a, b)
    assert {r.backend for r in threaded} == {backend}
    # one worker, more workers than runs, and no run at all
    for r, a in zip(
        simulate_many(scenarios[:2], workers=1, backend=backend), serial[:2], strict=True
    ):
        assert_identical(a, r)
    assert len(simulate_many(scenarios[:2], workers=8)) == 2
    assert simulate_many([], workers=2) == []


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_workers_must_be_a_positive_integer(workers):
    with pytest.raises(ConfigurationError, match="workers must be an integer >= 1, got"):
        simulate_many([SHORT], workers=workers)


def test_bad_scenarios_and_backend_are_named():
    with pytest.raises(ConfigurationError, match=r"scenarios\[1\] must be a Scenario"):
        simulate_many([SHORT, {"seed": 1}])
    with pytest.raises(ConfigurationError, match="takes a list of scenarios"):
        simulate_many(SHORT)
    with pytest.raises(ConfigurationError, match="backend must be one of"):
        simulate_many([SHORT], backend="fortran")


def test_the_first_failing_run_raises(kernel):
    bad = SHORT.replace(stride=0.9)  # the legs cannot reach it
    with pytest.raises(GripwalkError) as info:
        simulate(bad)
    with pytest.raises(type(info.value)):
        simulate_many([SHORT, bad, SHORT.replace(seed=1)], workers=2)


def test_sweeps_run_native_runs_on_threads_with_the_serial_table(kernel):
    grid = {"period": [1.0, 1.5], "seed": [0, 1]}
    serial = sweep(SHORT, grid, executor="serial")
    pd.testing.assert_frame_equal(sweep(SHORT, grid, executor="threads", workers=2), serial)
    pd.testing.assert_frame_equal(sweep(SHORT, grid), serial)  # the default: "local"
    assert local_executor([SHORT]) == "threads"
    long = [SHORT.replace(seed=s) for s in range(LOCAL_THREADS_BELOW_STEPS // 1000)]
    assert local_executor(long) == "processes"  # processes repay their start-up
    assert local_executor([SHORT.replace(integrator="rk4")]) == "processes"
    assert local_executor([SHORT], run_fn=dict) == "processes"
    with Runner("threads", workers=2) as runner:
        got = dict(runner.map_unordered(abs, [-1, -2, -3]))
        assert got == {0: 1, 1: 2, 2: 3}
        assert runner._threads is not None
    assert runner._threads is None


def test_threads_switch_the_gil_often_while_they_run(monkeypatch):
    """While simulate_many's threads run, the interpreter switches threads every
    THREAD_SWITCH_INTERVAL (a run back from the kernel does not wait 5 ms for the
    GIL); afterwards the interval is the one set before."""
    import sys

    from gripwalk.engine import simulation

    seen = []

    def fake(scenario, backend="auto"):
        seen.append(sys.getswitchinterval())
        return scenario.seed

    before = sys.getswitchinterval()
    monkeypatch.setattr(simulation, "simulate", fake)
    scenarios = [Scenario().replace(seed=s) for s in range(4)]
    assert simulation.simulate_many(scenarios, workers=2, backend="python") == [0, 1, 2, 3]
    assert seen == [pytest.approx(simulation.THREAD_SWITCH_INTERVAL)] * 4
    assert sys.getswitchinterval() == before


class CountingPD:
    """A stateful controller of one's own (the PD law; its calls counted): each run
    needs its own."""

    def __init__(self, scenario: Scenario) -> None:
        from gripwalk.engine.assembly import make_controller

        self.pd, self.calls = make_controller(scenario), 0

    def torques(self, t, angles, rates, angles_desired, rates_desired, gripper_state):
        self.calls += 1
        return self.pd.torques(t, angles, rates, angles_desired, rates_desired, gripper_state) * (
            1.0 - 0.05 * (rates != 0)
        )


def test_threads_with_parts_of_ones_own_give_the_serial_results(kernel):
    from dataclasses import fields

    from gripwalk.engine.assembly import make_gripper
    from gripwalk.engine.own_parts import StiffeningSpring

    def spring(scenario):
        base = make_gripper(scenario)
        return StiffeningSpring(**{f.name: getattr(base, f.name) for f in fields(base)})

    scenarios = [SHORT.replace(seed=s, period=p) for s in (0, 1) for p in (1.0, 1.5)]
    made = []

    def controller(scenario):
        made.append(CountingPD(scenario))
        return made[-1]

    serial = [simulate(sc, gripper=spring(sc), controller=CountingPD(sc)) for sc in scenarios]
    shared = spring(SHORT)  # a part that keeps no state may be shared by every run
    threaded = simulate_many(scenarios, workers=2, gripper=shared, controller=controller)
    assert {r.backend for r in threaded} == {"native"}
    for a, b in zip(serial, threaded, strict=True):
        assert_identical(a, b)
    assert len(made) == len(scenarios)
    assert sorted(c.calls for c in made) == sorted(int(r.stats["steps"]) for r in threaded)
    built_in = simulate(scenarios[0])
    assert np.abs(built_in.torque - threaded[0].torque).max() > 1e-6  # the parts ran


def test_a_class_given_for_a_part_is_refused_with_the_fix():
    with pytest.raises(
        ConfigurationError,
        match=r"controller must be a part, or a function "
        r"of the scenario that makes one, got the class CountingPD",
    ):
        simulate_many([SHORT], controller=CountingPD)
