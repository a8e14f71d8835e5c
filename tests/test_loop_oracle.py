"""The loop's bookkeeping against an independent oracle (tests/oracle.py), on both backends.

Each case is simulated with every step logged; :func:`oracle.check_run` recomputes
every step from the logged states (forces, torques, detachments, the schedule,
events, statistics, the final sample, the Euler step of Eq. (1)) and asserts that
the result reports exactly that. Each case's ``expect`` then asserts that the
branch it is there for really ran: a comparison between backends, or a check of
a function the loop does not call, cannot see a bug in the bookkeeping that both
backends share.
"""

from __future__ import annotations

import warnings
from collections import Counter
from collections.abc import Callable

import numpy as np
import pytest
from oracle import ATTACHED, DETACHED, Replay, check_run

from gripwalk.engine.assembly import gains_of
from gripwalk.engine.simulation import make_gait, make_terrain, simulate
from gripwalk.errors import GripwalkWarning
from gripwalk.scenario import Scenario

EVERY_STEP = {"log_interval": 0.0}
T1 = Scenario.paper_comparison_2(period=1.0).replace(**EVERY_STEP)
#: Comparison II at T = 1 s with the anchor at the gripper and a wide grasp tolerance:
#: gripper 1 breaks at 1.26 s while the three others hold the robot, and comes back
#: to its next foothold at 2.25 s.
T1_ONE_BREAKS = T1.replace(anchor="gripper", grasp_tolerance=0.1, cycles=3)


def _events(replay: Replay, kind: str) -> list[tuple[int, int | None]]:
    return [(k, g) for k, kind_, g in replay.events if kind_ == kind]


def holds(replay: Replay, result, scenario: Scenario) -> None:
    kinds = Counter(replay.kinds())
    assert kinds["detach"] == kinds["miss"] == kinds["floating"] == 0
    assert kinds["goal"] == 1 and result.summary()["goal_reached"]
    assert kinds["touchdown"] == kinds["liftoff"] == 4 * scenario.cycles
    assert replay.ambiguous == 0


def floats(replay: Replay, result, scenario: Scenario) -> None:
    """Comparison II at T = 1 s: grippers 1 and 3 break at their first touch-downs, the
    robot floats, the others miss; a swing scrapes the ground for many steps and is
    one collision event."""
    assert [g for _, g in _events(replay, "detach")] == [1, 3]
    assert len(_events(replay, "floating")) == 1 and _events(replay, "miss")
    assert not result.summary()["goal_reached"] and _events(replay, "goal") == []
    assert max(replay.steps_below.values()) > 100
    assert len(_events(replay, "collision")) == len(replay.steps_below)
    assert replay.ambiguous == 0


def pulling(replay: Replay, result, scenario: Scenario) -> None:
    """A gripper over the holding force that pushes into the rock holds on; one that
    pulls off breaks."""
    assert replay.pulled_off > 0 and replay.held_pushing > 0
    assert all(g in (1, 3) for _, g in _events(replay, "detach"))
    assert replay.ambiguous == 0


def _after_its_detachment(replay: Replay, gripper: int) -> list[tuple[int, str]]:
    broke = min(k for k, g in _events(replay, "detach") if g == gripper)
    return [(k, kind) for k, kind, g in replay.events if g == gripper and k > broke]


def regrasps(replay: Replay, result, scenario: Scenario) -> None:
    """regrasp=True: gripper 1 grasps again at its next touch-down after it broke."""
    assert [g for _, g in _events(replay, "detach")][:1] == [1]
    assert _events(replay, "floating") == []
    later = _after_its_detachment(replay, 1)
    assert later and later[0][1] == "touchdown"
    assert replay.states[later[0][0], 0] == ATTACHED


def stays_detached(replay: Replay, result, scenario: Scenario) -> None:
    """regrasp=False: after it broke, gripper 1 stays detached and silent at its later
    lift-offs and touch-downs (the plan has some), and feels only the ground."""
    broke = min(k for k, g in _events(replay, "detach") if g == 1)
    assert _after_its_detachment(replay, 1) == []
    swings = make_gait(scenario).swing_intervals()
    assert any(leg == 1 and t_end / scenario.dt > broke for leg, _, _, t_end in swings)
    assert np.all(replay.states[broke + 1 :, 0] == DETACHED)
    assert np.all(result.gripper_state[broke + 1 :, 0] == DETACHED)


def regrasps_while_floating(replay: Replay, result, scenario: Scenario) -> None:
    """regrasp=True on a robot that floats: grippers grasp again, break again; the robot
    floats once (a sticky state), and its grippers miss when they come back far."""
    floating = _events(replay, "floating")
    assert len(floating) == 1
    after = [(k, g) for k, g in _events(replay, "touchdown") if k > floating[0][0]]
    assert after
    assert max(Counter(g for _, g in _events(replay, "detach")).values()) >= 2
    assert _events(replay, "miss")


def envelope(replay: Replay, result, scenario: Scenario) -> None:
    """A holding envelope (3 N pull-off, 8 N shear, pushing never breaks): grips break
    on their pull-off, and hold under forces above 3 N that do not pull them off (the
    native kernel stops there and the driver lets the envelope decide)."""
    detach = result.events_of("detach")
    assert detach and all(e.detail.startswith("pull-off") for e in detach)
    assert replay.held_over_limit > 0
    summary = result.summary()
    broken = [e.gripper - 1 for e in detach]
    assert all(summary["max_grip_use"][k] > 1.0 for k in broken)
    assert set(summary["grip_use_direction"]) <= {"pull-off", "shear", "none"}
    assert replay.ambiguous == 0


def held_in_shear(replay: Replay, result, scenario: Scenario) -> None:
    """Gravity tilted 40 degrees across the walk (a slope): every grip holds, the crawl
    reaches its goal, and the envelope, in the frame of the terrain's normal, sees the
    weight as shear."""
    holds(replay, result, scenario)
    assert result.summary()["grip_use_direction"] == ["shear"] * 4


def pressed_in(replay: Replay, result, scenario: Scenario) -> None:
    """The spine preset under Earth gravity (kp = 10 lifts the robot): the weight presses
    the held grippers into the rock, which pushes them back (``ground_under_grip``); every
    grip holds and the robot reaches its goal, less than 1 mm deep."""
    holds(replay, result, scenario)
    assert replay.pressed > 1000
    assert result.summary()["max_depth"] < 1e-3


def held_by_friction(replay: Replay, result, scenario: Scenario) -> None:
    """The spine preset under Earth gravity, its shear limit 5.5 N: a held grip's shear
    passes the limit while the weight presses it into the rock, whose friction holds the
    rest (the envelope counts what it does not hold); every grip holds to the goal."""
    holds(replay, result, scenario)
    held = result.gripper_state == 1
    force, position = result.gripper_force[held], result.gripper_position[held]
    normal = make_terrain(scenario).normal(position[:, 0], position[:, 1])
    along = np.einsum("ij,ij->i", force, normal)
    shear = np.linalg.norm(force - along[:, None] * normal, axis=1)
    assert shear.max() > scenario.shear  # the spines alone would have let go


def late_touchdowns(replay: Replay, result, scenario: Scenario) -> None:
    """Touch-downs that arrive off their foothold (the anchor rule decides the force)."""
    assert max(distance for _, _, distance in replay.grasps) > 2e-3


def scrapes(replay: Replay, result, scenario: Scenario) -> None:
    """Low swings scrape the rough ground: one collision event per swing, however many
    steps it stays below."""
    below = list(replay.steps_below.values())
    assert len(below) >= 4 and max(below) > 100
    per_leg = Counter(g for _, g in _events(replay, "collision"))
    assert sum(per_leg.values()) == len(below)
    assert max(per_leg.values()) == 2  # two swings of one leg, one event each


def pushed_harder(replay: Replay, result, scenario: Scenario) -> None:
    """Low swings on a 20x stiffer ground (the oracle checks the push against the
    scenario's ground gains): the ground pushes the swinging grippers, and none sinks
    deeper than the collision depth, where the grasp spring's K_s let them (the
    "scraping_swings" case: a swing 913 steps below)."""
    free = (replay.states != ATTACHED) & (np.linalg.norm(replay.forces, axis=2) > 0)
    assert free.sum() > 100
    assert replay.steps_below == {}


def leaves(replay: Replay, result, scenario: Scenario) -> None:
    """Under Earth gravity the paper's rule breaks the grips the weight presses in; the
    robot slides off the patch and the run ends the step its base leaves the terrain."""
    ((k, _, _),) = [e for e in replay.events if e[1] == "left_terrain"]
    assert replay.steps == k < make_gait(scenario).duration / scenario.dt
    assert result.summary()["left_terrain"] and not result.summary()["goal_reached"]
    x0, x1, y0, y1 = make_terrain(scenario).extent
    assert not (x0 <= result.q[-1, 0] <= x1 and y0 <= result.q[-1, 1] <= y1)
    assert x0 <= result.q[-2, 0] <= x1 and y0 <= result.q[-2, 1] <= y1


def rubs(replay: Replay, result, scenario: Scenario) -> None:
    """The scraping swings with the rock's friction: it acts on the swinging grippers
    the ground pushes (the oracle adds it step by step), along the surface."""
    assert replay.rubbed > 100
    free = (replay.states != ATTACHED) & (np.linalg.norm(replay.forces, axis=2) > 0)
    normals = make_terrain(scenario).normal(
        replay.positions[free][:, 0], replay.positions[free][:, 1]
    )
    forces = replay.forces[free]
    along = np.einsum("ij,ij->i", forces, normals)
    shear = np.linalg.norm(forces - along[:, None] * normals, axis=1)
    assert shear.max() > 0.05 and np.all(shear <= scenario.ground_friction * along + 1e-12)


def stops(replay: Replay, result, scenario: Scenario) -> None:
    ((k, _),) = _events(replay, "floating")
    assert replay.steps == k + 1


def no_ground(replay: Replay, result, scenario: Scenario) -> None:
    free = replay.states != ATTACHED
    assert free.any() and np.all(result.gripper_force[free] == 0.0)
    assert replay.steps_below  # the swings pass through the rock, unpushed


def clips(replay: Replay, result, scenario: Scenario) -> None:
    assert replay.clipped > 0
    assert np.abs(result.torque).max() == pytest.approx(scenario.torque_limit)


CASES: dict[str, tuple[Scenario, Callable]] = {
    "comparison_1_spline": (Scenario.paper_comparison_1("spline").replace(**EVERY_STEP), holds),
    "comparison_1_linear": (Scenario.paper_comparison_1("linear").replace(**EVERY_STEP), holds),
    "comparison_2_T2": (Scenario.paper_comparison_2(period=2.0).replace(**EVERY_STEP), holds),
    "comparison_2_T1": (T1, floats),
    "pulling_detachment": (T1.replace(detachment="pulling", cycles=1), pulling),
    "regrasp": (T1_ONE_BREAKS.replace(regrasp=True), regrasps),
    "no_regrasp": (T1_ONE_BREAKS.replace(regrasp=False), stays_detached),
    "regrasp_while_floating": (
        T1.replace(regrasp=True, grasp_tolerance=0.1, cycles=2),
        regrasps_while_floating,
    ),
    "envelope": (T1.replace(detachment="envelope", pull_off=3.0, shear=8.0, cycles=2), envelope),
    # the Moon's gravity presses the grippers in: the envelope (pushing never breaks)
    # walks the crawl to its goal with every grip held
    "envelope_on_the_moon": (
        Scenario.paper_comparison_1("spline").replace(
            gravity="moon", detachment="envelope", cycles=1, **EVERY_STEP
        ),
        holds,
    ),
    "envelope_under_tilted_gravity": (
        Scenario.paper_comparison_1("spline").replace(
            gravity=(0.0, 1.0, -1.2), detachment="envelope", cycles=1, **EVERY_STEP
        ),
        held_in_shear,
    ),
    # the spine preset on Earth with the rock's friction: its push holds the shear past
    # the spines' 5.5 N
    "spine_held_by_friction": (
        Scenario.paper_comparison_1("spline", cycles=1, period=2.0, kp=10.0, **EVERY_STEP)
        .with_gripper("spine")
        .replace(gravity="earth", sway=0.0, shear=5.5, ground_friction=0.8),
        held_by_friction,
    ),
    "spine_on_earth": (
        Scenario.paper_comparison_1("spline", cycles=1, period=2.0, kp=10.0, **EVERY_STEP)
        .with_gripper("spine")
        .replace(gravity="earth", sway=0.0),  # (the plain crawl, pressed into the rock)
        pressed_in,
    ),
    "late_touchdown_anchor_foothold": (T1.replace(cycles=1, anchor="foothold"), late_touchdowns),
    "late_touchdown_anchor_gripper": (T1.replace(cycles=1, anchor="gripper"), late_touchdowns),
    "scraping_swings": (
        Scenario.paper_comparison_1("linear").replace(step_height=0.001, **EVERY_STEP),
        scrapes,
    ),
    "scraping_swings_with_friction": (
        Scenario.paper_comparison_1("linear").replace(
            step_height=0.001, cycles=1, ground_friction=0.8, **EVERY_STEP
        ),
        rubs,
    ),
    "stop_on_floating": (T1.replace(stop_on_floating=True), stops),
    # (the bodies pass through the rock here: the oracle does not write out their contact,
    # and their friction would hold the sliding robot on the patch)
    "leaves_the_terrain": (
        Scenario.paper_comparison_1("spline").replace(
            gravity="earth", cycles=1, body_contact=False, sway=0.0, **EVERY_STEP
        ),
        leaves,
    ),
    # the ground's push with its own stiffness and damping, not the grasp spring's
    "stiff_ground": (
        Scenario.paper_comparison_1("linear").replace(
            step_height=0.001, cycles=1, ground_stiffness=2e4, ground_damping=20.0, **EVERY_STEP
        ),
        pushed_harder,
    ),
    "no_ground_contact": (
        Scenario.paper_comparison_1("spline").replace(ground_contact=False, cycles=1, **EVERY_STEP),
        no_ground,
    ),
    "servo_joints_clipped": (
        Scenario.paper_comparison_2(period=2.0).replace(
            joint_damping=0.02, armature=1e-3, torque_limit=0.1, cycles=1, **EVERY_STEP
        ),
        clips,
    ),
}


@pytest.fixture(params=["python", "native"])
def backend(request) -> str:
    if request.param == "native":
        request.getfixturevalue("kernel")
    return request.param


#: Cases whose Python-stepper run tests/test_native.py::test_native_matches_python holds
#: to the kernel's run of the same scenario to rounding (states, forces, events): the
#: oracle checks them on the kernel alone (the Python stepper's copy would take minutes
#: to check the same numbers again).
NATIVE_ONLY = ("comparison_1_spline", "comparison_1_linear", "comparison_2_T2", "comparison_2_T1")
BOTH = [(case, backend) for case in CASES for backend in ("python", "native")]


@pytest.mark.parametrize(
    ("case", "backend"),
    [(c, b) for c, b in BOTH if not (b == "python" and c in NATIVE_ONLY)],
    indirect=["backend"],
)
def test_the_oracle_agrees(case, backend, robot):
    scenario, expect = CASES[case]
    robot, terrain = robot, make_terrain(scenario)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GripwalkWarning)
        result = simulate(scenario, robot=robot, terrain=terrain, backend=backend)
    # a stance the PD gains cannot hold (Earth gravity, kp = 3) is announced, and a ground
    # softer than rock (the paper's K_s under Earth gravity); nothing else warns
    earth = np.linalg.norm(scenario.gravity) > 5.0
    kp = gains_of(scenario, robot)[0]
    sags, sinks = earth and kp < 5.8, earth and scenario.ground_stiffness is None
    messages = [str(w.message) for w in caught]
    assert [m for m in messages if "sagging" in m] == messages[: int(sags)], case
    assert len([m for m in messages if "sinks" in m]) == int(sinks), case
    assert len(messages) == int(sags) + int(sinks), case
    replay = check_run(f"{case} ({backend})", result, scenario, robot, terrain)
    expect(replay, result, scenario)


def test_the_oracle_agrees_with_rk4(robot):
    """RK4 logs the forces and torques of its first stage, at the logged state."""
    scenario = Scenario.paper_comparison_1("spline").replace(
        period=2.0, cycles=1, integrator="rk4", **EVERY_STEP
    )
    robot, terrain = robot, make_terrain(scenario)
    result = simulate(scenario, robot=robot, terrain=terrain, backend="python")
    holds(check_run("rk4", result, scenario, robot, terrain), result, scenario)


def test_the_oracle_agrees_with_rk4_and_the_rocks_friction(robot):
    """RK4's four stages read the grippers' stick anchors of the step's start and
    keep those of its first stage (the oracle adds the friction step by step)."""
    scenario = Scenario.paper_comparison_1("linear").replace(
        period=2.0, step_height=0.001, cycles=1, ground_friction=0.8, integrator="rk4"
    )
    scenario = scenario.replace(**EVERY_STEP)
    terrain = make_terrain(scenario)
    result = simulate(scenario, robot=robot, terrain=terrain, backend="python")
    rubs(check_run("rk4, friction", result, scenario, robot, terrain), result, scenario)


def test_detachment_is_strictly_above_the_holding_force(backend, robot):
    """The loop breaks a grip only on |F| strictly above the holding force: at a holding
    force equal to a run's peak nothing breaks; just below it, that gripper breaks at
    that step."""
    scenario = Scenario.paper_comparison_2(period=2.0).replace(cycles=1, **EVERY_STEP)
    robot, terrain = robot, make_terrain(scenario)
    first = simulate(scenario, robot=robot, terrain=terrain, backend=backend)
    peaks = first.stats["max_force"]
    gripper = int(np.argmax(peaks))
    step = round(first.stats["max_force_time"][gripper] / scenario.dt)
    peak = float(peaks[gripper])

    at_peak = scenario.replace(holding_force=peak)
    same = simulate(at_peak, robot=robot, terrain=terrain, backend=backend)
    assert same.events_of("detach") == []
    np.testing.assert_array_equal(same.gripper_force, first.gripper_force)
    check_run("holding force = peak", same, at_peak, robot, terrain)

    below_peak = scenario.replace(holding_force=peak * (1.0 - 1e-12))
    broken = simulate(below_peak, robot=robot, terrain=terrain, backend=backend)
    detach = broken.events_of("detach")
    assert detach and detach[0].gripper == gripper + 1
    assert round(detach[0].time / scenario.dt) == step
    check_run("holding force just below the peak", broken, below_peak, robot, terrain)


# --- the oracle itself can fail ---------------------------------------------------
@pytest.fixture(scope="module")
def short_run(robot):
    scenario = T1.replace(cycles=1)
    robot, terrain = robot, make_terrain(scenario)
    return scenario, robot, terrain, simulate(scenario, robot=robot, terrain=terrain)


def _tampered(result, **changes):
    from dataclasses import replace

    return replace(result, **changes)


TAMPERING = {
    # the step of a max, one step late
    "max_force_time": lambda r, dt: {
        "stats": {**r.stats, "max_force_time": r.stats["max_force_time"] + np.array([dt, 0, 0, 0])}
    },
    "mean_force": lambda r, dt: {
        "stats": {**r.stats, "mean_force": r.stats["mean_force"] * (1 + 1e-6)}
    },
    "an event dropped": lambda r, dt: {"events": r.events[1:]},
    "an event one step late": lambda r, dt: {
        "events": [type(e)(e.time + dt, e.kind, e.gripper, e.force, e.detail) for e in r.events[:1]]
        + r.events[1:]
    },
    "a force in the final sample": lambda r, dt: {
        "gripper_force": np.concatenate((r.gripper_force[:-1], r.gripper_force[-1:] * 1.001 + 1e-6))
    },
    "a torque": lambda r, dt: {
        "torque": r.torque + (np.arange(r.torque.shape[0]) == 7)[:, None] * 1e-6
    },
    "a gripper state": lambda r, dt: {
        "gripper_state": np.where(
            np.arange(r.gripper_state.shape[0])[:, None] == 2000, 2, r.gripper_state
        ).astype(r.gripper_state.dtype)
    },
    "a state after a step": lambda r, dt: {
        "v": r.v + (np.arange(r.v.shape[0]) == 3000)[:, None] * 1e-6
    },
}


@pytest.mark.parametrize("tampering", list(TAMPERING))
def test_the_oracle_sees_a_tampered_result(short_run, tampering):
    scenario, robot, terrain, result = short_run
    check_run("untouched", result, scenario, robot, terrain)
    bad = _tampered(result, **TAMPERING[tampering](result, scenario.dt))
    with pytest.raises(AssertionError):
        check_run(tampering, bad, scenario, robot, terrain)
