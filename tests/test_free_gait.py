"""The free gait: footholds on graspable, reachable points; it walks where the crawl misses.

The study terrain is a flat plate with sparse bumps that the default spine gripper
holds (:func:`gripwalk.studies.sparse_grasps.sparse_bump_terrain`): every crawl
foothold after the stance lies on flat plate, which the spines cannot hold.
"""

from __future__ import annotations

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.engine.assembly import make_planner
from gripwalk.errors import ConfigurationError
from gripwalk.plan.crawl import CrawlPlanner
from gripwalk.plan.free_gait import FreeGaitPlan, FreeGaitPlanner, NoFootholdError
from gripwalk.plan.gait import CrawlGait
from gripwalk.studies.sparse_grasps import bump_centres, sparse_bump_terrain
from gripwalk.world.graspability import graspability
from gripwalk.world.terrain import Terrain

CYCLES, GOAL = 6, 0.3


@pytest.fixture(scope="module")
def robot():
    return gw.load_robot()


@pytest.fixture(scope="module")
def sparse(robot):
    return sparse_bump_terrain(robot, goal=GOAL, seed=0)


@pytest.fixture(scope="module")
def free_plan(robot, sparse) -> FreeGaitPlan:
    return FreeGaitPlanner(gait=CrawlGait(cycles=CYCLES), goal=GOAL).plan(robot, sparse)


def scenario(**changes) -> gw.Scenario:
    return gw.Scenario.paper_comparison_1().replace(
        **{"cycles": CYCLES, "graspability": True, **changes}
    )


def plate(centres, cell=0.004) -> Terrain:
    """A flat plate with 8 mm bumps (20 mm wide) at ``centres`` [m]."""
    x = np.arange(-0.3, 0.6 + 0.5 * cell, cell)
    y = np.arange(-0.3, 0.3 + 0.5 * cell, cell)
    xx, yy = np.meshgrid(x, y, indexing="ij")
    heights = np.zeros_like(xx)
    for cx, cy in centres:
        heights += 0.008 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * 0.02**2))
    return Terrain(x, y, heights)


# --- the plan ------------------------------------------------------------------------
def test_every_foothold_is_graspable_and_reachable(robot, sparse, free_plan):
    grasp_map = graspability(sparse)
    footholds = free_plan.footholds_world[1:].reshape(-1, 3)
    assert grasp_map.graspable_at(footholds[:, 0], footholds[:, 1]).all()
    assert np.allclose(footholds[:, 2], sparse.height(footholds[:, 0], footholds[:, 1]))
    # each swing ends on its foothold; the joint targets of the whole walk are within
    # reach, and within the joint limits wherever the leg stands on a foothold (in the
    # air, at the swing's top, joint 3 grazes its limit by 0.01 rad, as in the crawl)
    for swing in free_plan.swings:
        row = sum(1 for s in free_plan.swings if s.leg == swing.leg and s.t_end <= swing.t_end)
        assert np.allclose(swing.path.end, free_plan.footholds_world[row, swing.leg - 1])
    times = np.arange(0.0, free_plan.duration, 0.01)
    angles, _ = free_plan.joint_targets(robot, times)  # raises if out of reach
    standing = ~free_plan.gait.swinging(times)
    for k, leg in enumerate(robot.legs):
        phi = angles[standing[:, k], 3 * k : 3 * k + 3]
        assert np.all(phi >= leg.ik.lower - 1e-9) and np.all(phi <= leg.ik.upper + 1e-9), k + 1


def test_it_keeps_the_crawl_timing_and_reaches_its_goal(free_plan):
    crawl = CrawlGait(cycles=CYCLES)
    got = [(s.leg, s.cycle, s.t_start, s.t_end) for s in free_plan.swings]
    assert got == crawl.swing_intervals()
    assert free_plan.stop is None and free_plan.distance == pytest.approx(GOAL)
    assert free_plan.duration == crawl.duration
    # not the crawl's stride: the footholds follow the bumps
    steps = np.diff(free_plan.footholds_world[:, :, 0], axis=0)
    assert np.ptp(steps) > 0.02
    # every choice kept a positive margin of the three-grip support it leads to
    assert free_plan.margins.shape == (4 * CYCLES,) and np.all(free_plan.margins > 0)
    assert np.all(free_plan.candidates >= 1)


def test_each_margin_is_that_of_the_support_at_the_next_lift_off(robot, free_plan):
    """Each swing's margin, recomputed from the plan alone: the grippers where the
    swings so far put them, the next swing's leg lifted, the base where the plan has
    it at that lift-off (the next swing's start, in every cycle), the CoM of that
    configuration, the quasi-static acceleration margin of the three grips (a
    triangle) holding the planner's 5.9 N under its gravity."""
    import pinocchio as pin

    from gripwalk.analysis.stability import support_margins

    planner = FreeGaitPlanner(gait=CrawlGait(cycles=CYCLES), goal=GOAL)
    data = robot.model.createData()
    grippers = free_plan.stance.gripper_positions_world.copy()
    swings = free_plan.swings
    assert swings[-1].cycle == CYCLES - 1  # lift-offs of the second and later cycles
    for i, (swing, following) in enumerate(zip(swings, swings[1:], strict=False)):
        grippers[swing.leg - 1] = swing.path.end
        base = free_plan.base.evaluate(following.t_start)[0]
        com = pin.centerOfMass(robot.model, data, robot.configuration(base, grippers))
        grasping = np.arange(1, 5) != following.leg
        margin = support_margins(
            com, grippers, grasping, robot.mass, planner.gravity, planner.holding_force
        ).acceleration
        assert free_plan.margins[i] == pytest.approx(margin, rel=1e-9), (swing.cycle, swing.leg)


def test_the_margin_is_the_objective(robot, sparse, free_plan):
    """No other reachable candidate of the first swing gives a larger margin: with a
    search radius so small that only the chosen bump's nodes are left, the margin
    cannot grow."""
    first = free_plan.swings[0]
    chosen = free_plan.footholds_world[1, first.leg - 1]
    nominal = free_plan.stance.gripper_positions_world[first.leg - 1, :2] + [0.05, 0.0]
    tight = FreeGaitPlanner(
        gait=CrawlGait(cycles=1),
        goal=0.05,
        search_radius=float(np.hypot(*(chosen[:2] - nominal))) + 1e-6,
    ).plan(robot, sparse)
    assert tight.margins[0] <= free_plan.margins[0] + 1e-12


def test_the_crawl_footholds_of_the_study_terrain_are_not_graspable(robot, sparse):
    grasp_map = graspability(sparse)
    crawl = CrawlPlanner(gait=CrawlGait(cycles=CYCLES)).plan(robot, sparse)
    later = crawl.footholds_world[1:].reshape(-1, 3)
    assert not grasp_map.graspable_at(later[:, 0], later[:, 1]).any()
    start = crawl.footholds_world[0]
    assert grasp_map.graspable_at(start[:, 0], start[:, 1]).all()
    assert bump_centres(robot, seed=0).shape[0] > 4 * CYCLES


# --- stopping ----------------------------------------------------------------------------
def test_no_foothold_at_all_is_a_configuration_error(robot):
    flat = plate([])
    with pytest.raises(NoFootholdError, match=r"leg 1 at t = 0.000 s: no graspable point") as err:
        FreeGaitPlanner(gait=CrawlGait(cycles=2)).plan(robot, flat)
    assert isinstance(err.value, ConfigurationError)
    assert err.value.stop.leg == 1 and err.value.stop.distance == 0.0
    assert "stops after 0.000 m of its 0.100 m goal" in str(err.value)


def test_the_plan_stops_where_the_bumps_end_and_says_how_far_it_got(robot, sparse):
    # the study's bumps up to x = 0.25 m only: the footholds beyond are flat plate
    centres = bump_centres(robot, seed=0)
    short = plate(centres[centres[:, 0] < 0.25])
    plan = FreeGaitPlanner(gait=CrawlGait(cycles=CYCLES), goal=GOAL).plan(robot, short)
    stop = plan.stop
    assert stop is not None and stop.leg in (1, 2, 3, 4)
    assert 0.0 < plan.distance < GOAL and stop.distance == pytest.approx(plan.distance)
    # it ends at the end of the cycle before, all four grippers holding
    assert plan.duration == pytest.approx(4.0 * (stop.time // 4.0))
    assert f"leg {stop.leg} at t = {stop.time:.3f} s" in stop.detail
    assert f"of its {GOAL:.3f} m goal" in stop.detail
    # every foothold it did plan is still graspable
    grasp_map = graspability(short)
    footholds = plan.footholds_world[1:].reshape(-1, 3)
    assert grasp_map.graspable_at(footholds[:, 0], footholds[:, 1]).all()
    # the run reports the stop as an event, and does not reach the goal
    result = gw.simulate(scenario(gait_planner="free"), robot=robot, terrain=short)
    (event,) = result.events_of("plan_stop")
    assert (event.gripper, event.time, event.detail) == (stop.leg, stop.time, stop.detail)
    s = result.summary()
    assert not s["goal_reached"] and not any(s["missed"]) and not s["floating"]
    assert s["distance"] == pytest.approx(plan.distance, abs=0.005)


def test_the_plan_walks_the_cycles_its_goal_needs_the_last_one_short(robot, sparse):
    """A goal of 0.17 m with 0.05 m strides and 8 cycles to spare: 4 cycles, the base
    advancing 0.05, 0.05, 0.05 and 0.02 m (the last cycle stops at the goal), no
    stop; with 2 cycles only, the plan ends at 0.1 m and says its cycles ran out."""
    plan = FreeGaitPlanner(gait=CrawlGait(cycles=8), goal=0.17).plan(robot, sparse)
    assert plan.gait.cycles == 4 and len(plan.swings) == 16 and plan.stop is None
    period = plan.gait.period
    ends = plan.base.evaluate(period * np.arange(5))[0][:, :2] @ np.asarray(plan.gait.direction)
    np.testing.assert_allclose(np.diff(ends), [0.05, 0.05, 0.05, 0.02], rtol=0, atol=1e-12)
    assert plan.duration == pytest.approx(4 * period) and plan.distance == pytest.approx(0.17)
    short = FreeGaitPlanner(gait=CrawlGait(cycles=2), goal=0.17).plan(robot, sparse)
    stop = short.stop
    assert short.gait.cycles == 2 and short.distance == pytest.approx(0.1)
    assert (stop.leg, stop.time, stop.goal) == (None, 2 * period, 0.17)
    assert stop.distance == pytest.approx(0.1)
    assert stop.detail == (
        "the gait's 2 cycles of 0.05 m end before the goal; the plan stops after 0.100 m "
        "of its 0.170 m goal"
    )


def test_graspable_points_out_of_reach_are_refused_by_the_ik(robot):
    # one bump, far ahead of leg 1: graspable, within the search radius, out of reach
    planner = FreeGaitPlanner(gait=CrawlGait(cycles=1), search_radius=0.3)
    with pytest.raises(NoFootholdError, match=r"leg 1 at t = 0.000 s: none of the \d+ graspable"):
        planner.plan(robot, plate([(0.45, 0.134)]))
    with pytest.raises(NoFootholdError, match=r"\(\d+ out of the leg's reach, \d+ beyond its"):
        planner.plan(robot, plate([(0.45, 0.134)]))


def test_bad_parameters_are_named():
    with pytest.raises(ConfigurationError, match="^search_radius must be"):
        FreeGaitPlanner(search_radius=0.0)
    with pytest.raises(ConfigurationError, match="^goal must be"):
        FreeGaitPlanner(goal=-1.0)
    with pytest.raises(ConfigurationError, match="^gripper must be a GripperShape"):
        FreeGaitPlanner(gripper="spine")
    with pytest.raises(ConfigurationError, match="^gait_planner must be"):
        gw.Scenario(gait_planner="trot")


# --- the scenario and the simulation -------------------------------------------------
def test_the_crawl_stays_the_default(robot):
    sc = gw.Scenario.paper_comparison_1()
    assert sc.gait_planner == "crawl" and sc.graspability is False
    assert isinstance(make_planner(sc, robot), CrawlPlanner)
    free = make_planner(sc.replace(gait_planner="free"), robot)
    assert isinstance(free, FreeGaitPlanner) and free.goal == sc.goal
    assert free.gravity == sc.gravity and free.base_height == 0.08


def test_without_a_grasp_map_the_crawl_grasps_anywhere(robot, sparse):
    result = gw.simulate(scenario(cycles=2, graspability=False), robot=robot, terrain=sparse)
    assert not any(result.summary()["missed"]) and result.summary()["goal_reached"]


def test_the_free_gait_reaches_the_goal_the_crawl_misses(robot, sparse):
    crawl = gw.simulate(scenario(), robot=robot, terrain=sparse)
    free = gw.simulate(scenario(gait_planner="free"), robot=robot, terrain=sparse)
    c, f = crawl.summary(), free.summary()
    assert any(c["missed"]) and not c["goal_reached"]
    misses = crawl.events_of("miss")
    assert "on rock that is not graspable (not convex)" in misses[0].detail
    assert not any(f["missed"]) and not any(f["detached"]) and not f["floating"]
    assert f["goal_reached"] and f["distance"] >= GOAL - 0.005
    assert f["min_acceleration_margin"] > 0


def test_the_scenario_s_free_gait_works_in_the_terrain_s_frame():
    """On a tilted terrain the free gait's grasp map and margins see the gravity turned
    into the terrain's frame, and its grips hold what the gripper's pull-off limit says;
    the free gait is a crawl planner with its own footholds (its stance is the crawl's)."""
    from gripwalk.engine.assembly import make_planner

    scenario = gw.Scenario(
        gait_planner="free", terrain_tilt=(0.0, 30.0), gravity="moon", detachment="envelope"
    ).replace(pull_off=2.5, shear=8.0)
    planner = make_planner(scenario)
    assert isinstance(planner, CrawlPlanner)
    assert planner.gravity == pytest.approx(scenario.gravity_terrain)
    assert planner.gravity != pytest.approx(scenario.gravity)
    assert planner.holding_force == 2.5
    crawl = make_planner(scenario.replace(gait_planner="crawl"))
    robot = gw.load_robot()
    assert planner.stance(robot) == crawl.stance(robot)
