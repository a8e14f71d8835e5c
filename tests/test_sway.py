"""The crawl's sway under a gravity the grippers cannot hold (gripwalk.plan.sway): its
geometry against hand computations, its derivation from the robot's weight and its
gripper, and Go1 on the Moon holding with it and letting go without."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.engine.assembly import build_world, plan_walk
from gripwalk.errors import GripwalkWarning
from gripwalk.plan import sway
from gripwalk.plan.gait import CrawlGait

erd = pytest.importorskip("example_robot_data")


def go1_urdf() -> str:
    sub = "go1_description/urdf/go1.urdf"
    return str((Path(erd.getModelPath(sub)) / sub).resolve())


def moon(urdf: str | None = None, **changes) -> gw.Scenario:
    """Comparison I under the Moon's gravity with the spine gripper and its ground."""
    scenario = gw.Scenario.paper_comparison_1().replace(gravity="moon", **changes)
    if urdf is not None:
        scenario = scenario.replace(urdf=urdf)
    return scenario.with_gripper("spine")


@pytest.fixture(scope="module")
def go1():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return gw.load_robot(go1_urdf())


@pytest.fixture(scope="module")
def go1_moon_world(go1):
    with pytest.warns(GripwalkWarning, match=r"below go1's weight .* sideways sway of"):
        return build_world(moon(go1_urdf()), robot=go1)


def test_the_distance_inside_a_triangle_is_the_nearest_edge_s():
    triangle = np.array([[[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]]])
    # (1.5, 1): 1 from the x axis, 1.5 from the y axis, (12 - 4.5 - 4) / 5 from the
    # hypotenuse 3 x + 4 y = 12; (5, 0) is 0.6 beyond it, (1, -0.5) 0.5 below the x axis
    points = np.array([[1.5, 1.0], [1.0, 1.0], [5.0, 0.0], [1.0, -0.5]])
    got = sway._inside(points, np.repeat(triangle, 4, axis=0))
    np.testing.assert_allclose(got, [0.7, 1.0, -0.6, -0.5], atol=1e-12)
    clockwise = triangle[:, ::-1]  # the same triangle the other way round
    np.testing.assert_allclose(sway._inside(points[:1], clockwise), [0.7], atol=1e-12)


def test_the_centre_of_pressure_is_where_weight_and_inertia_have_no_moment():
    """The cart-table model's point p: at rest under a tilted gravity, the CoM's
    plumb line meets the ground there; accelerating, the moment about p of the force
    m (g - a) at the CoM has no horizontal part (by the cross product)."""
    com, height = np.array([[0.1, -0.2]]), 0.5
    tilted = np.array([0.3, 0.0, -1.5])
    at_rest = sway.centre_of_pressure(com, height, np.zeros((1, 3)), tilted)
    np.testing.assert_allclose(at_rest, [[0.1 + 0.5 * 0.3 / 1.5, -0.2]], atol=1e-15)
    rng = np.random.default_rng(7)
    accelerations = rng.normal(scale=0.4, size=(20, 3))
    moon = np.array([0.0, 0.0, -1.62])
    points = sway.centre_of_pressure(np.repeat(com, 20, axis=0), height, accelerations, moon)
    for p, a in zip(points, accelerations, strict=True):
        arm = np.array([com[0, 0] - p[0], com[0, 1] - p[1], height])
        moment = np.cross(arm, moon - a)
        np.testing.assert_allclose(moment[:2], 0.0, atol=1e-12)


def test_the_centre_of_pressure_asks_a_narrower_sway_than_the_com(go1, go1_moon_world):
    """Under the Moon's gravity the sway's own acceleration (against its offset) carries
    the centre of pressure further into the lean than the CoM (Go1: by h w^2 / g, about
    0.5 of the sway): the same sway keeps it further in, and a narrower one will do."""
    world = go1_moon_world
    plain = plan_walk(world.scenario.replace(sway=0.0), go1, world.terrain)
    shift = sway.forward_shift(go1, plain)
    amplitudes = np.array([0.02, 0.05, 0.08])
    gravity = world.scenario.gravity_terrain
    with_inertia = sway.pressure_margins(plain, go1, amplitudes, shift, gravity)
    com_only = sway.pressure_margins(plain, go1, amplitudes, shift)
    assert np.all(with_inertia > com_only)
    assert sway.best_sway(plain, go1, gravity)[0] < sway.best_sway(plain, go1)[0]


def test_the_sway_leans_away_from_the_side_that_swings_two_legs_in_a_row():
    gait = CrawlGait(period=4.0, duty_ratio=0.85)
    # the sequence 1-3-4-2: legs 2 (at 3 s) and 1 (at 4 s) swing one after the other
    centre = sway.sway_centre(gait)
    assert centre == pytest.approx((3.0 + 4.0 + 0.6) / 2.0)
    t = np.array([centre, centre - 2.0, centre + 1.0])
    position, velocity, acceleration = sway.sway_offset(gait, 0.05, t)
    np.testing.assert_allclose(position[:, 1], [-0.05, 0.05, 0.0], atol=1e-15)
    np.testing.assert_allclose(position[:, [0, 2]], 0.0)
    # the derivatives, by central differences
    h = 1e-6
    up, down = sway.sway_offset(gait, 0.05, t + h)[0], sway.sway_offset(gait, 0.05, t - h)[0]
    np.testing.assert_allclose(velocity, (up - down) / (2 * h), atol=1e-8)
    up, down = sway.sway_offset(gait, 0.05, t + h)[1], sway.sway_offset(gait, 0.05, t - h)[1]
    np.testing.assert_allclose(acceleration, (up - down) / (2 * h), atol=1e-6)
    with pytest.raises(gw.ConfigurationError, match=r"sequence \(1, 3, 2, 4\) does not swing"):
        sway.sway_centre(CrawlGait(sequence=(1, 3, 2, 4)))


def test_go1_on_the_moon_sways_as_little_as_its_margin_asks(go1, go1_moon_world):
    world = go1_moon_world
    amplitude = world.scenario.sway
    assert world.scenario.duty_ratio == sway.SWAY_DUTY_RATIO
    assert world.plan.sway == amplitude > 0.0
    # the crawl the sway was added to, and its margins along the amplitudes tried
    plain = plan_walk(world.scenario.replace(sway=0.0), go1, world.terrain)
    shift = sway.forward_shift(go1, plain)
    # the feet's smallest lateral distance from the CoM (the gait walks along x)
    com_y = plain.stance.base_position_world[1] + sway.com_offset(go1, plain)[1]
    reach = float(np.min(np.abs(plain.footholds_world[0, :, 1] - com_y)))
    step = reach / (sway.AMPLITUDES - 1)
    tried = np.array([0.0, amplitude - step, amplitude])
    margins = sway.pressure_margins(plain, go1, tried, shift, world.scenario.gravity_terrain)
    assert margins[0] < 0.0  # the plain crawl's centre of pressure leaves its triangles
    assert margins[1] < sway.MARGIN * reach <= margins[2]  # the smallest that keeps it in
    # the swayed base: the crawl's plus the sway and the shift at the knots, at rest
    knots = np.linspace(0.0, plain.duration, sway.KNOTS_PER_CYCLE * plain.gait.cycles + 1)
    want = plain.base.evaluate(knots)[0] + sway.sway_offset(plain.gait, amplitude, knots)[0]
    got, velocity, _ = world.plan.base.evaluate(knots)
    np.testing.assert_allclose(got, want + shift, atol=1e-12)
    np.testing.assert_allclose(velocity[[0, -1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(world.plan.stance.base_position_world, got[0], atol=1e-15)
    np.testing.assert_array_equal(world.plan.footholds_world, plain.footholds_world)


def test_the_sway_is_derived_only_where_the_gripper_cannot_hold_the_weight(go1):
    with warnings.catch_warnings():
        warnings.simplefilter("error", GripwalkWarning)
        micro = build_world(gw.Scenario.paper_comparison_1().replace(urdf=go1_urdf()), robot=go1)
        paper = build_world(moon())  # 1.6 kg: 2.6 N against the spine's 5.9 N
    assert (micro.scenario.sway, micro.scenario.duty_ratio) == (0.0, 0.75)
    assert (paper.scenario.sway, paper.scenario.duty_ratio) == (0.0, 0.75)
    assert micro.plan.sway == paper.plan.sway == 0.0
    # a duty ratio of one's own is kept; a sway of one's own is taken as it is
    with pytest.warns(GripwalkWarning, match=r"each foot down 0.9 of the cycle"):
        own = build_world(moon(go1_urdf(), duty_ratio=0.9), robot=go1)
    assert own.scenario.duty_ratio == 0.9
    chosen = build_world(moon(go1_urdf(), sway=0.03, duty_ratio=0.8), robot=go1)
    assert (chosen.scenario.sway, chosen.plan.sway, chosen.scenario.duty_ratio) == (0.03,) * 2 + (
        0.8,
    )


@pytest.mark.parametrize("amplitude", [None, 0.0])
def test_go1_holds_on_the_moon_with_its_sway_and_lets_go_without(go1, amplitude):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = gw.simulate(moon(go1_urdf(), sway=amplitude), robot=go1)
    s = result.summary()
    held = sum(not (s["detached"][k] or s["missed"][k]) for k in range(4))
    if amplitude is None:
        assert held == 4 and s["goal_reached"] and not s["floating"]
        assert max(result.stats["max_grip_use"]) < 0.6
        assert result.scenario["sway"] > 0.0 and result.scenario["duty_ratio"] == 0.85
    else:
        assert held == 0 and s["floating"]


def test_the_command_line_takes_a_sway(tmp_path, capsys):
    from gripwalk.cli import main

    code = main(["simulate", "--sway", "-1", "--out", str(tmp_path / "r.npz")])
    assert code == 2
    err = capsys.readouterr().err
    assert "sway" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
