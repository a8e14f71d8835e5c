"""A robot's own stance and gains (gripwalk.model.sizing) and the checks before and at the
start of a walk (gripwalk.engine.assembly, gripwalk.engine.driver): the paper robot keeps its own,
Go1 (example-robot-data) stands as its SRDF says or as its legs allow, its gains
follow its legs' inertia and the gravity, and nonsense is refused in one line."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gripwalk as gw
from gripwalk.engine.assembly import build_world
from gripwalk.engine.assembly_checks import stance_sag
from gripwalk.errors import ConfigurationError, GripwalkWarning
from gripwalk.model.robot import load_robot
from gripwalk.model.sizing import (
    BANDWIDTH_HZ,
    DAMPING_RATIO,
    GRAVITY_SAG,
    KNEE_REACH,
    leg_inertia,
    rule_gains,
)

erd = pytest.importorskip("example_robot_data")

#: Go1's legs in gripwalk's order (1 left-front, 2 left-rear, 3 right-rear, 4
#: right-front), with no [stance] and no [gains]: the robot's own are derived.
GO1_LEGS = "\n".join(
    f'[[leg]]\njoints = ["{p}_hip_joint", "{p}_thigh_joint", "{p}_calf_joint"]\n'
    f'gripper = "{p}_foot"'
    for p in ("FL", "RL", "RR", "FR")
)


def go1_urdf() -> Path:
    from example_robot_data.robots_loader import Go1Loader as Loader

    sub = f"{Loader.path}/{Loader.urdf_subpath}/{Loader.urdf_filename}"
    return (Path(erd.getModelPath(sub)) / sub).resolve()


@pytest.fixture(scope="module")
def go1_with_srdf(tmp_path_factory):
    """Go1's URDF where example-robot-data keeps it (its SRDF in ../srdf) and a leg file."""
    legs = tmp_path_factory.mktemp("go1") / "go1.legs.toml"
    legs.write_text(GO1_LEGS)
    return go1_urdf(), legs


@pytest.fixture(scope="module")
def go1_alone(tmp_path_factory):
    """Go1's URDF copied alone (no SRDF) with its leg file beside it."""
    folder = tmp_path_factory.mktemp("go1_alone")
    urdf = folder / "go1.urdf"
    shutil.copy(go1_urdf(), urdf)
    (folder / "go1.legs.toml").write_text(GO1_LEGS)
    return urdf


def quiet_load(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Go1's <dynamics friction>
        return load_robot(*args, **kwargs)


def test_the_rule_closes_a_joint_at_its_bandwidth_and_damping_ratio():
    """The roots of I s^2 + kd s + kp: natural frequency 2 pi BANDWIDTH_HZ, damping
    ratio DAMPING_RATIO; with kp given (for gravity), the same damping ratio."""
    for inertia in (0.00365, 0.019, 1.0):
        for kp_given in (None, 300.0):
            kp, kd = rule_gains(inertia, kp=kp_given)
            roots = np.roots([inertia, kd, kp])
            omega = abs(roots[0])
            zeta = -roots[0].real / omega
            if kp_given is None:
                assert omega == pytest.approx(2 * math.pi * BANDWIDTH_HZ, rel=1e-12)
            else:
                assert kp == kp_given
            assert zeta == pytest.approx(DAMPING_RATIO, rel=1e-12)


def test_the_legs_inertia_is_what_rnea_needs_for_a_unit_acceleration():
    """RNEA (no gravity, at rest) for a unit acceleration of one joint: its torque is
    that joint's diagonal entry of the inertia, rotors included (CRBA's, another
    algorithm)."""
    robot = load_robot()
    q = robot.stance().q
    model = robot.model.copy()
    model.gravity.linear[:] = 0.0
    data = model.createData()
    torques = []
    for index in robot.joint_v_index:
        a = np.zeros(model.nv)
        a[index] = 1.0
        torques.append(pin.rnea(model, data, q, np.zeros(model.nv), a)[index])
    assert leg_inertia(robot, q) == pytest.approx(max(torques), rel=1e-12)


def test_the_paper_robot_keeps_its_stance_and_gains_and_the_rule_comes_near():
    robot = load_robot()
    sizing = robot.sizing
    assert (sizing.kp, sizing.kd) == (3.0, 0.02)
    assert sizing.stance.base_height == 0.08 and sizing.stance.gripper_distance == 0.19
    assert "legs.toml" in sizing.stance_source and "legs.toml" in sizing.gains_source
    # the module doc's figures: the rule would give 1.2x its kp and 8x its kd
    kp, kd = rule_gains(sizing.inertia)
    assert sizing.inertia == pytest.approx(0.00365, abs=5e-6)
    assert kp / 3.0 == pytest.approx(1.2, abs=0.01) and kd / 0.02 == pytest.approx(8.0, abs=0.1)


def test_go1_stands_as_its_srdf_says(go1_with_srdf):
    urdf, legs = go1_with_srdf
    robot = quiet_load(urdf, legs)
    sizing = robot.sizing
    assert sizing.stance_source == "srdf go1.srdf, reference configuration 'standing'"
    # the SRDF's base at 0.26 m, the feet's frames 6 mm up at that posture
    assert sizing.stance.base_height == pytest.approx(0.254, abs=1e-3)
    stance = robot.stance()
    reference = robot.model.copy()
    pin.loadReferenceConfigurations(reference, str(size_srdf(urdf)), False)
    standing = reference.referenceConfigurations["standing"]
    np.testing.assert_allclose(stance.q[7:], standing[7:], atol=2e-3)  # the same posture
    assert sizing.gains_source.startswith("rule:")
    assert (sizing.kp, sizing.kd) == rule_gains(sizing.inertia)


def size_srdf(urdf: Path) -> Path:
    return urdf.parent.parent / "srdf" / "go1.srdf"


def test_go1_alone_stands_on_its_legs_geometry_and_walks(go1_alone):
    robot = quiet_load(go1_alone)
    assert robot.sizing.stance_source.startswith("leg geometry")
    stance = robot.stance()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, stance.q)
    spans = []
    for leg in robot.legs:
        second = data.oMi[leg.joint_ids[1]].translation
        third = data.oMi[leg.joint_ids[2]].translation
        foot = data.oMf[leg.gripper_frame_id].translation
        reach = np.linalg.norm(third - second) + np.linalg.norm(foot - third)
        spans.append(np.linalg.norm(foot - second) / reach)
    # no leg stretched past the rule, the lowest at it
    assert max(spans) == pytest.approx(KNEE_REACH, abs=1e-6)
    scenario = gw.Scenario(urdf=str(go1_alone), cycles=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        result = gw.simulate(scenario)
    s = result.summary()
    assert not s["floating"] and s["goal_reached"]
    assert not [e for e in result.events if e.kind in ("detach", "missed_grasp")]
    assert result.scenario["kp"] == pytest.approx(robot.sizing.kp)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_under_the_moon_the_derived_gains_hold_the_weight(go1_alone):
    scenario = gw.Scenario(urdf=str(go1_alone), cycles=1, gravity="moon").with_gripper("spine")
    world = build_world(scenario)
    assert world.derived == ("stance", "gains")
    sag, _, torque = stance_sag(world)
    assert sag == pytest.approx(GRAVITY_SAG, rel=1e-9)
    assert world.scenario.kp == pytest.approx(abs(torque) / GRAVITY_SAG, rel=1e-12)
    # the user's gains are the user's
    given = build_world(scenario.replace(kp=50.0, kd=1.0))
    assert (given.scenario.kp, given.scenario.kd) == (50.0, 1.0) and given.derived == ("stance",)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_a_body_in_the_rock_at_the_start_is_refused(go1_with_srdf):
    urdf, legs = go1_with_srdf
    scenario = gw.Scenario(urdf=str(urdf), legs=str(legs), cycles=1, base_height=0.08)
    with pytest.raises(ConfigurationError, match=r"FL_thigh_0 5\d\.\d mm inside the rock at t = 0"):
        build_world(scenario)
    done = subprocess.run(
        [sys.executable, "-m", "gripwalk", "simulate", "--urdf", str(urdf), "--legs", str(legs)]
        + ["--base-height", "0.08", "--cycles", "1", "-o", "unused.npz"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    said = [line for line in done.stderr.splitlines() if "error" in line]
    assert done.returncode == 2 and len(said) == 1 and "inside the rock at t = 0" in said[0]
    assert "Traceback" not in done.stderr


def test_a_body_touching_the_rock_at_the_start_is_warned_of():
    scenario = gw.Scenario.paper_comparison_1(
        period=1.0, cycles=1, body_contact=True, gravity="moon", base_height=0.02
    )
    with pytest.warns(GripwalkWarning, match=r"base_0 1\.\d mm inside the rock at t = 0"):
        build_world(scenario)


def test_a_swing_out_of_reach_is_refused_before_the_run(monkeypatch, capsys):
    """A swing 0.5 m high leaves the paper robot's legs (0.183 m of reach): refused
    when the world is built, naming the leg, the time and what to set; a point between
    the samples the check takes stops the run at its first step, with the same words."""
    from gripwalk.cli import main
    from gripwalk.engine import assembly_checks as worlds

    high = gw.Scenario.paper_comparison_1(cycles=1, step_height=0.5)
    advice = r"; lower step_height \(--step-height\) or stride \(--stride\), or give a stance"
    with pytest.raises(gw.UnreachableTargetError, match=r"leg 1 at t = 0\.2500 s: .*" + advice):
        build_world(high)
    assert main(["simulate", "--step-height", "0.5", "--cycles", "1"]) == 2
    said = capsys.readouterr().err.strip().splitlines()
    assert len(said) == 1 and "out of reach" in said[0] and "--step-height" in said[0]
    # the swings' ends alone are reachable: the run meets the first point out of reach
    monkeypatch.setattr(worlds, "REACH_SAMPLES", 2)
    build_world(high)
    with pytest.raises(gw.UnreachableTargetError, match=r"leg 1 at t = 0\.2388 s: .*" + advice):
        gw.simulate(high)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_every_grip_broken_at_once_is_refused_where_gripwalk_chose_and_said_elsewhere(
    go1_alone,
):
    # grips of 5 mN: the three that hold at the start break by t = 0.032 s of 4.25 s
    weak = gw.Scenario(urdf=str(go1_alone), cycles=1, holding_force=0.005, pull_off=0.005)
    weak = weak.replace(shear=0.005, detachment="envelope")
    with pytest.raises(ConfigurationError, match=r"every grip broke within the first 1 % of"):
        gw.simulate(weak)
    sized = quiet_load(go1_alone).sizing
    chosen = weak.replace(kp=sized.kp, kd=sized.kd, base_height=sized.stance.base_height)
    with pytest.warns(GripwalkWarning, match="every grip broke .* floats from the start"):
        result = gw.simulate(chosen)
    assert result.summary()["floating"]


def test_the_default_terrain_grows_to_fit_a_larger_robots_walk():
    """HyQ's stance (feet 0.49 m from its base) does not fit on the default 1.2 m
    terrain: at the default size the terrain grows to a square the walk fits on, by
    0.1 m, at the default grid spacing; a size of one's own is kept and refused."""
    from example_robot_data.robots_loader import HyQLoader as Loader

    from gripwalk.engine.assembly import TERRAIN_MARGIN, check_walk_fits, fit_terrain, make_terrain

    sub = f"{Loader.path}/{Loader.urdf_subpath}/{Loader.urdf_filename}"
    urdf = (Path(erd.getModelPath(sub)) / sub).resolve()
    scenario = gw.Scenario(urdf=str(urdf), cycles=2)
    world = build_world(scenario)
    reach = world.scenario.gripper_distance
    assert reach > 0.45
    size = world.scenario.terrain_size
    # the footprint: x in [-reach, 2 stride + reach], y in [-reach, reach], + margin,
    # about the synthetic terrain's centre at x = 0.1 m
    far = reach + TERRAIN_MARGIN
    need = 2 * max(0.1 + far, 2 * scenario.stride + far - 0.1)
    assert size[0] == size[1] == pytest.approx(math.ceil(need / 0.1) * 0.1)
    x_min, x_max, y_min, y_max = world.terrain.extent
    assert (x_max - x_min, y_max - y_min) == pytest.approx(size)
    spacing = 1.2 / 127
    assert size[0] / (world.scenario.terrain_resolution - 1) <= spacing
    assert size[0] / (world.scenario.terrain_resolution - 2) > spacing
    check_walk_fits(world.scenario, world.terrain, reach)
    # the paper robot's walk fits on the default: nothing changes
    assert fit_terrain(gw.Scenario(), 0.19) == gw.Scenario()
    own = scenario.replace(terrain_size=(1.2, 1.3))
    assert fit_terrain(own, reach) is own
    with pytest.raises(ConfigurationError, match="terrain_size .* is too small for the walk"):
        check_walk_fits(own, make_terrain(own), reach)


def test_a_mesh_foot_and_the_lower_leg_beside_it_are_the_grippers():
    """Go2's foot is a mesh (a shell about 2.6 cm around the gripper point) and its
    lower leg's mesh reaches down beside it: both are the gripper's, so at its stance
    no body of Go2 is in the rock (before, the calves' samples 1-6 mm above the foot
    pushed the robot 10 cm up at the first step and broke a grip at the first
    touch-down)."""
    from example_robot_data.robots_loader import Go2Loader as Loader

    from gripwalk.world.bodies import FOOT_CLEARANCE, deepest_sphere, robot_spheres

    sub = f"{Loader.path}/{Loader.urdf_subpath}/{Loader.urdf_filename}"
    robot = quiet_load((Path(erd.getModelPath(sub)) / sub).resolve())
    spheres = robot_spheres(robot)
    data = robot.model.createData()
    q = robot.stance().q
    pin.framesForwardKinematics(robot.model, data, q)
    nearest = np.inf
    for leg in robot.legs:
        tip = data.oMf[leg.gripper_frame_id].translation
        for j, centre, radius in zip(spheres.joints, spheres.centers, spheres.radii, strict=True):
            if j == leg.joint_ids[-1]:
                placed = data.oMi[int(j)].act(np.asarray(centre))
                nearest = min(nearest, np.linalg.norm(placed - tip) - radius)
    assert nearest > 0.025  # past the foot shell's 2.6 cm, not FOOT_CLEARANCE's 2 cm
    assert FOOT_CLEARANCE < 0.025
    scenario = gw.Scenario(urdf=str(robot.urdf_path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        world = build_world(scenario, robot=robot)
    depth, _ = deepest_sphere(spheres, robot.model, world.plan.stance.q, world.terrain)
    assert depth <= 0.0
