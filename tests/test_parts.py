"""A user's own parts run without editing gripwalk: a gripper law and a controller
defined here, in the test file, walk the paper's Comparison I.

The gripper law holds more in shear than in pull-off (spine grippers do); the
controller is the PD law of Eq. (5) plus a feedforward of the planned joint
accelerations. With the default parts passed explicitly, a run equals the
default run bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from oracle import check_run

from gripwalk.analysis.results import ARRAY_FIELDS
from gripwalk.engine.assembly import make_controller, make_gripper, make_planner, make_terrain
from gripwalk.engine.control import PDController
from gripwalk.engine.simulation import simulate
from gripwalk.scenario import Scenario
from gripwalk.world.contact import ContactModel


@dataclass(frozen=True)
class PullOffShearGripper(ContactModel):
    """A grip that lets go when the force pulls it off the surface harder than
    ``pull_off`` [N] or drags it along the surface harder than ``shear`` [N]."""

    pull_off: float = 2.0
    shear: float = 6.0
    grip_use = ContactModel.grip_use_from_breaks

    def breaks(self, forces_world, normals_world, held=None):
        forces = np.asarray(forces_world)
        normal_part = np.einsum("...i,...i->...", forces, normals_world)
        tangential = forces - normal_part[..., None] * normals_world
        shear = np.sqrt(np.einsum("...i,...i->...", tangential, tangential))
        broken = (-normal_part > self.pull_off) | (shear > self.shear)
        return broken if held is None else broken & (np.asarray(held) != 0)

    def describe_break(self, force_world, normal_world):
        return f"pull-off {-float(force_world @ normal_world):.3f} N or shear over the limits"


class FeedforwardPD:
    """Eq. (5) (``pd``, a PDController) plus ``gain`` [N m s^2/rad] times the planned
    joint accelerations (differences of the planned rates from one step to the next)."""

    def __init__(self, pd: PDController, gain: float, dt: float) -> None:
        self.pd, self.gain, self.dt = pd, gain, dt
        self.previous = None

    def torques(self, t, angles, rates, angles_desired, rates_desired, gripper_state):
        before = rates_desired if self.previous is None else self.previous
        self.previous = np.array(rates_desired)
        feedforward = self.gain * (rates_desired - before) / self.dt
        return self.pd.torques(t, angles, rates, angles_desired, rates_desired, gripper_state) + (
            feedforward
        )


SCENARIO = Scenario.paper_comparison_1("spline")


@pytest.fixture(scope="module")
def default_run(robot, kernel):
    return simulate(SCENARIO, robot=robot, backend="native")


def test_a_user_gripper_law_and_controller_walk_comparison_1(robot, default_run):
    gripper = PullOffShearGripper(
        stiffness=SCENARIO.stiffness,
        damping=SCENARIO.damping,
        anchor=SCENARIO.anchor,
        ground_friction=SCENARIO.ground_friction,
        pull_off=0.3,
        shear=5.9,
    )
    controller = FeedforwardPD(make_controller(SCENARIO), gain=1e-4, dt=SCENARIO.dt)
    result = simulate(SCENARIO, robot=robot, gripper=gripper, controller=controller)
    assert result.backend == "native"  # a user's parts run in the kernel's loop
    # the default run holds (max 0.63 N); a 0.3 N pull-off limit breaks grips
    assert default_run.events_of("detach") == []
    detach = result.events_of("detach")
    assert detach and all(e.detail.startswith("pull-off") for e in detach)
    # and the controller's feedforward is in the torques: they differ from Eq. (5)'s
    rows = result.time < detach[0].time
    assert not np.allclose(result.torque[rows][1:], default_run.torque[rows][1:], atol=1e-9)
    assert np.isfinite(result.q).all()


def test_a_user_controller_is_what_runs(robot):
    """The oracle's Eq. (5) disagrees with a run whose controller adds a feedforward,
    and agrees with the same run at zero feedforward gain."""
    scenario = SCENARIO.replace(cycles=1, period=2.0, log_interval=0.0)
    terrain = make_terrain(scenario)
    zero = FeedforwardPD(make_controller(scenario), gain=0.0, dt=scenario.dt)
    run = simulate(scenario, robot=robot, terrain=terrain, controller=zero)
    check_run("zero feedforward", run, scenario, robot, terrain)
    some = FeedforwardPD(make_controller(scenario), gain=1e-4, dt=scenario.dt)
    run = simulate(scenario, robot=robot, terrain=terrain, controller=some)
    with pytest.raises(AssertionError, match="not the Euler step of Eq. .1.|torques"):
        check_run("feedforward", run, scenario, robot, terrain)


@pytest.mark.parametrize("backend", ["python", "native"])
def test_the_default_parts_passed_explicitly_give_the_default_run(request, robot, backend):
    if backend == "native":
        request.getfixturevalue("kernel")
    scenario = SCENARIO.replace(cycles=1)
    default = simulate(scenario, robot=robot, backend=backend)
    explicit = simulate(
        scenario,
        robot=robot,
        backend=backend,
        gripper=make_gripper(scenario),
        controller=make_controller(scenario),
        planner=make_planner(scenario, robot),
    )
    assert explicit.backend == default.backend == backend
    for name in ARRAY_FIELDS:
        assert getattr(explicit, name).tobytes() == getattr(default, name).tobytes(), name
    assert explicit.events == default.events
    assert explicit.summary() == default.summary()


def test_a_user_part_runs_on_the_native_backend_by_name(robot, kernel):
    """A part of one's own no longer moves a run to the Python stepper: "native" and
    "auto" run it in the kernel's loop (tests/test_native_parts.py holds the numbers)."""
    scenario = SCENARIO.replace(cycles=1)
    for backend in ("native", "auto"):
        result = simulate(scenario, robot=robot, backend=backend, gripper=PullOffShearGripper())
        assert result.backend == "native"
    controller = FeedforwardPD(PDController(), gain=0.0, dt=scenario.dt)
    assert simulate(scenario, robot=robot, controller=controller).backend == "native"


class ShiftedPlanner:
    """A planner of one's own (not a subclass): the crawl plan, walked from a base
    1 cm higher. Planners run on every backend: the plan is computed before the loop."""

    def __init__(self, crawl) -> None:
        self.crawl = crawl
        self.gripper_distance = crawl.gripper_distance

    def plan(self, robot, terrain):
        from dataclasses import replace

        return replace(self.crawl, base_height=self.crawl.base_height + 0.01).plan(robot, terrain)


def test_a_user_planner_runs_on_every_backend(robot):
    scenario = SCENARIO.replace(cycles=1)
    planner = ShiftedPlanner(make_planner(scenario, robot))
    runs = {
        backend: simulate(scenario, robot=robot, planner=planner, backend=backend)
        for backend in ("python", "auto")
    }
    higher = scenario.replace(base_height=0.09)
    expected = simulate(higher, robot=robot, backend="python")
    np.testing.assert_allclose(runs["python"].q, expected.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(runs["auto"].q, expected.q, rtol=0, atol=1e-10)
