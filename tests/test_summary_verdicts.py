"""The run summary's verdicts follow what happened: "held by its grippers" only with
at least two grippers holding at the end, "goal reached" only within the goal's
tolerance on both sides; the summary's fields (which sweeps and the safe-speed
search read) say the same as its line."""

from __future__ import annotations

import numpy as np
import pytest
from test_results import make_result

import gripwalk as gw
from gripwalk.analysis.results import Event, reaches_goal
from gripwalk.studies.run_records import flatten_summary
from gripwalk.studies.safe_speed import unsafe_reasons

HOLDS, LOST = 1, 2  # GripperState.ATTACHED, DETACHED


def verdict_line(result) -> str:
    """The summary's line of verdicts (goal; grip)."""
    return next(line for line in result.format_summary().splitlines() if "walked" in line)


def constructed(distance: float, goal: float = 0.1, end_state=(HOLDS,) * 4, floating_at=None):
    """A result that walked ``distance`` [m] of ``goal`` (tolerance 5 mm), its grippers
    holding throughout and ``end_state`` from the 10th logged sample on, with a
    "floating" event at ``floating_at`` [s] if given."""
    result = make_result()
    result.gripper_state[:] = HOLDS
    result.gripper_state[10:] = end_state
    result.events = [] if floating_at is None else [Event(floating_at, "floating")]
    result.stats.update(distance=distance, goal=goal, goal_reached=True)
    assert result.scenario["goal_tolerance"] == 0.005
    return result


def row_of(result) -> dict:
    """The sweep row of a result, as the sweeps and the safe-speed search see it."""
    return {"status": "ok", **flatten_summary(result.summary())}


def test_held_by_its_grippers_with_two_holding_at_the_end():
    result = constructed(0.1, end_state=(HOLDS, LOST, HOLDS, LOST))
    s = result.summary()
    assert s["grippers_holding"] == 2 and s["floating"] is False and s["floating_time"] is None
    assert verdict_line(result).endswith(
        "; robot held by its grippers (2 of 4 grippers hold at the end)"
    )
    assert unsafe_reasons(row_of(result), force_limit=100.0) == ()


def test_one_gripper_holding_is_floating_not_held():
    """One holds, two missed, one detached: no "floating" event (a gripper still
    holds), but the robot is not held: the line, the fields and the safe-speed
    search say so."""
    result = constructed(0.1, end_state=(LOST, HOLDS, LOST, LOST))
    s = result.summary()
    assert s["grippers_holding"] == 1
    assert s["floating"] is True
    assert s["floating_time"] == pytest.approx(result.time[10])  # fewer than two from there
    assert s["goal_reached"] is False  # a floating robot reaches no goal
    line = verdict_line(result)
    assert "held by its grippers" not in line
    assert line.endswith(
        f"; FLOATING from t = {result.time[10]:.4f} s: 1 of 4 grippers holds at the end"
    )
    assert "floating" in unsafe_reasons(row_of(result), force_limit=100.0)


def test_the_floating_event_still_makes_a_run_float():
    result = constructed(0.1, end_state=(LOST,) * 4, floating_at=1.5)
    s = result.summary()
    assert s["floating"] is True and s["floating_time"] == 1.5 and s["grippers_holding"] == 0
    assert verdict_line(result) == (
        "goal NOT reached: the robot floats (walked 100.0 mm of 100.0 mm, tolerance 5 mm); "
        "FLOATING from t = 1.5000 s: 0 of 4 grippers hold at the end"
    )


@pytest.mark.parametrize(
    ("distance", "reached", "verdict"),
    [
        (0.1, True, "goal reached (walked 100.0 mm of 100.0 mm, tolerance 5 mm)"),
        (0.1045, True, "goal reached (walked 104.5 mm of 100.0 mm, tolerance 5 mm)"),
        (0.0955, True, "goal reached (walked 95.5 mm of 100.0 mm, tolerance 5 mm)"),
        (0.11, False, "overshot the goal by 10.0 mm (walked 110.0 mm of 100.0 mm, tolerance 5 mm)"),
        (0.09, False, "goal missed by 10.0 mm (walked 90.0 mm of 100.0 mm, tolerance 5 mm)"),
        (0.0, False, "goal missed by 100.0 mm (walked 0.0 mm of 100.0 mm, tolerance 5 mm)"),
    ],
)
def test_goal_reached_only_within_its_tolerance_on_both_sides(distance, reached, verdict):
    """The run's own stats say reached (an old file's one-sided rule): the summary
    judges again, from distance, goal and tolerance."""
    result = constructed(distance)
    assert result.summary()["goal_reached"] is reached
    assert verdict_line(result).startswith(verdict + "; robot held by its grippers")
    reasons = unsafe_reasons(row_of(result), force_limit=100.0)
    assert ("goal not reached" in reasons) is (not reached)


def test_reaches_goal():
    assert reaches_goal(0.1, 0.1, 0.005, floating=False)
    assert not reaches_goal(0.1, 0.1, 0.005, floating=True)
    assert not reaches_goal(0.106, 0.1, 0.005, floating=False)
    assert not reaches_goal(0.094, 0.1, 0.005, floating=False)


def test_a_walk_past_its_goal_overshoots():
    """A real run: one cycle (50 mm) towards a goal 40 mm ahead (tolerance 5 mm) walks
    10 mm past it, all grippers holding: the run's stats, its summary and its line say
    overshot, not reached."""
    scenario = gw.Scenario.paper_comparison_1().replace(cycles=1, period=2.0, goal_distance=0.04)
    result = gw.simulate(scenario)
    s = result.summary()
    assert s["grippers_holding"] == 4 and not s["floating"]
    assert s["distance"] == pytest.approx(0.05, abs=1e-3)
    assert result.stats["goal_reached"] is False
    assert s["goal_reached"] is False
    overshoot = (s["distance"] - 0.04) * 1e3
    assert verdict_line(result).startswith(
        f"overshot the goal by {overshoot:.1f} mm (walked {s['distance'] * 1e3:.1f} mm of 40.0 mm"
    )
    assert np.count_nonzero(result.gripper_state[-1] == HOLDS) == 4
    # and the same run with its goal where it walked reaches it
    exact = gw.simulate(scenario.replace(goal_distance=None))
    assert exact.stats["goal_reached"] is True and exact.summary()["goal_reached"] is True
    assert verdict_line(exact).startswith("goal reached (walked 50.0 mm of 50.0 mm")
