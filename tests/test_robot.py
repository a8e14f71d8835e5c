"""Loading the paper's quadruped: model, legs, Table 1 geometry, nominal stance."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import gripwalk as gw
from gripwalk.model.robot import default_urdf_path, load_robot

TABLE_1_LINKS = (0.0296, 0.0572, 0.1260)  # [m], the paper's Table 1
TABLE_1_BASE = 0.108  # [m] side of the square base
TABLE_1_MASS = 1.6  # [kg]


def test_free_flyer_model(robot):
    assert robot.model.nq == 19
    assert robot.model.nv == 18
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert [leg.number for leg in robot.legs] == [1, 2, 3, 4]
    assert [leg.gripper_frame for leg in robot.legs] == [f"gripper_{i}" for i in range(1, 5)]


def test_total_mass(robot):
    assert abs(robot.mass - TABLE_1_MASS) < 1e-9
    data = robot.model.createData()
    pin.crba(robot.model, data, pin.neutral(robot.model))
    assert abs(data.M[0, 0] - TABLE_1_MASS) < 1e-9  # CRBA's translational block


def test_link_lengths_from_frame_placements(robot):
    data = robot.model.createData()
    rng = np.random.default_rng(3)
    q = pin.neutral(robot.model)
    q[7:] = rng.uniform(-0.5, 0.5, 12)
    pin.framesForwardKinematics(robot.model, data, q)
    for leg in robot.legs:
        j1, j2, j3 = leg.joint_ids
        points = [data.oMi[j].translation for j in (j1, j2, j3)]
        points.append(data.oMf[leg.gripper_frame_id].translation)
        lengths = [np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:], strict=True)]
        np.testing.assert_allclose(lengths, TABLE_1_LINKS, atol=1e-12, err_msg=f"leg {leg.number}")


def test_legs_attach_at_base_corners(robot):
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, pin.neutral(robot.model))
    corners = np.array([data.oMi[leg.joint_ids[0]].translation for leg in robot.legs])
    half = TABLE_1_BASE / 2
    expected = np.array([[half, half, 0], [-half, half, 0], [-half, -half, 0], [half, -half, 0]])
    np.testing.assert_allclose(corners, expected, atol=1e-12)


def test_nominal_stance_geometry(robot):
    stance = robot.stance()
    com = pin.centerOfMass(robot.model, robot.model.createData(), stance.q)
    grippers = robot.gripper_positions(stance.q)
    np.testing.assert_allclose(grippers, stance.gripper_positions_world, atol=1e-10)
    np.testing.assert_allclose(grippers[:, 2], 0.0, atol=1e-10)  # on flat ground
    assert abs(stance.q[2] - 0.08) < 1e-12  # base 8 cm above the ground
    distances = np.hypot(*(grippers[:, :2] - com[:2]).T)
    np.testing.assert_allclose(distances, 0.19, atol=1e-9)
    # diametrically opposed: 1 opposite 3, 2 opposite 4, through the CoM projection
    np.testing.assert_allclose(grippers[0, :2] + grippers[2, :2], 2 * com[:2], atol=1e-9)
    np.testing.assert_allclose(grippers[1, :2] + grippers[3, :2], 2 * com[:2], atol=1e-9)
    lower = robot.model.lowerPositionLimit[7:]
    upper = robot.model.upperPositionLimit[7:]
    assert np.all(stance.q[7:] >= lower) and np.all(stance.q[7:] <= upper)


def test_stance_on_uneven_ground(robot):
    def ground(x, y):
        return 0.01 * np.sin(7 * x) + 0.005 * y

    stance = robot.stance(ground, base_xy=(0.02, -0.01))
    grippers = robot.gripper_positions(stance.q)
    for p in grippers:
        assert abs(p[2] - ground(p[0], p[1])) < 1e-10
    assert abs(stance.q[2] - (ground(0.02, -0.01) + 0.08)) < 1e-12


def test_pinocchio_and_yourdfpy_agree(robot):
    urdf = yourdfpy.URDF.load(str(default_urdf_path()))
    masses = sum(link.inertial.mass for link in urdf.robot.links if link.inertial is not None)
    assert abs(masses - robot.mass) < 1e-12
    rng = np.random.default_rng(11)
    data = robot.model.createData()
    for _ in range(5):
        q = pin.neutral(robot.model)
        cfg = {}
        for leg in robot.legs:
            angles = rng.uniform(leg.ik.lower, leg.ik.upper)
            q[leg.q_index] = angles
            cfg.update(dict(zip(leg.joint_names, angles, strict=True)))
        urdf.update_cfg(cfg)
        pin.framesForwardKinematics(robot.model, data, q)
        for leg in robot.legs:
            transform = urdf.get_transform(leg.gripper_frame, "base")
            np.testing.assert_allclose(
                transform[:3, 3], data.oMf[leg.gripper_frame_id].translation, atol=1e-12
            )


def test_missing_file_raises_model_error(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(gw.ModelError, match=r"nope\.urdf: no such file"):
        load_robot(missing)


def test_malformed_file_raises_model_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(gw.ModelError, match=r"bad\.urdf: not a valid URDF"):
        load_robot(bad)


def test_urdf_without_grippers_raises_model_error(tmp_path):
    text = default_urdf_path().read_text().replace('"gripper_3"', '"claw_3"')
    path = tmp_path / "no_gripper.urdf"
    path.write_text(text)
    with pytest.raises(gw.ModelError, match=r"no_gripper\.urdf: leg 3 .*missing frame gripper_3"):
        load_robot(path)


def test_load_robot_accepts_a_copy_elsewhere(tmp_path):
    path = tmp_path / "copy.urdf"
    path.write_text(default_urdf_path().read_text())
    robot = load_robot(path)
    assert robot.urdf_path == path and robot.model.nq == 19


@pytest.mark.parametrize("ik", ["auto", "numeric"])
def test_each_load_is_its_own_robot_built_once_per_content(tmp_path, ik):
    """load_robot parses a URDF once per content (and mapping, IK choice) and hands out
    copies: each robot equals a fresh build (the uncached path), shares nothing a
    caller can change with any other, and a changed file is parsed again."""
    from gripwalk.model.kinematics import AnalyticLegIK
    from gripwalk.model.numeric_ik import NumericLegIK
    from gripwalk.model.robot import _build, resolve_description

    path = tmp_path / "copy.urdf"
    text = default_urdf_path().read_text()
    path.write_text(text)
    first, second = load_robot(path, ik=ik), load_robot(path, ik=ik)
    fresh_model, fresh_legs = _build(path, resolve_description(path, None, None)[1], ik)
    assert first.model is not second.model and first.data is not second.data
    assert first.model == second.model == fresh_model
    angles = np.array([[0.1, 0.7, -1.9], [-0.2, 0.8, -2.0], [0.0, 0.75, -2.1]])
    for a, b, fresh in zip(first.legs, second.legs, fresh_legs, strict=True):
        assert a.ik is not b.ik and a.q_index is not b.q_index
        assert type(a.ik) is type(fresh.ik) is (NumericLegIK if ik == "numeric" else AnalyticLegIK)
        assert (a.number, a.joint_ids, a.gripper_frame_id) == (
            fresh.number,
            fresh.joint_ids,
            fresh.gripper_frame_id,
        )
        np.testing.assert_array_equal(a.q_index, fresh.q_index)
        np.testing.assert_array_equal(a.v_index, fresh.v_index)
        targets = fresh.ik.forward(angles)
        np.testing.assert_array_equal(a.ik.inverse(targets), fresh.ik.inverse(targets))
    # what one robot changes, the next load does not see
    first.model.armature = np.full(first.model.nv, 0.5)
    first.legs[0].q_index[0] = 99
    first.legs[0].ik.lower[:] = 0.0
    third = load_robot(path, ik=ik)
    assert third.model == fresh_model and third.legs[0].q_index[0] == fresh_legs[0].q_index[0]
    np.testing.assert_array_equal(third.legs[0].ik.lower, fresh_legs[0].ik.lower)
    # a new content is a new robot
    path.write_text(text.replace('<mass value="1.170488"/>', '<mass value="2.170488"/>', 1))
    assert load_robot(path, ik=ik).mass == pytest.approx(first.mass + 1.0, abs=1e-12)


def test_continuous_joints_walk_as_revolute_joints_without_limits(tmp_path, robot, kernel):
    """A URDF's continuous joints (Pinocchio's unbounded revolute joints, an angle as
    its cosine and sine) load as revolute joints about the same axes with no limits:
    the paper robot with its 12 joints made continuous walks as the original, on the
    native kernel, to rounding."""
    import re

    source = default_urdf_path()
    text = source.read_text()
    assert len(re.findall(r'type="revolute"', text)) == 12
    urdf = tmp_path / source.name
    urdf.write_text(text.replace('type="revolute"', 'type="continuous"'))
    (tmp_path / "legs.toml").write_bytes((source.parent / "legs.toml").read_bytes())
    raw = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    assert raw.nq == 7 + 24  # cosine and sine of each angle
    continuous = load_robot(urdf)
    model = continuous.model
    assert (model.nq, model.nv) == (robot.model.nq, robot.model.nv) == (19, 18)
    assert np.isinf(model.upperPositionLimit[7:]).all()
    assert [f.name for f in model.frames] == [f.name for f in robot.model.frames]
    rng = np.random.default_rng(0)
    q = robot.stance().q.copy()
    q[7:] += rng.uniform(-0.5, 0.5, 12)
    mass = [pin.crba(m, m.createData(), q) for m in (model, robot.model)]
    np.testing.assert_allclose(mass[0], mass[1], rtol=0, atol=1e-14)
    scenario = gw.Scenario.paper_comparison_2(period=2.0, cycles=1)
    a = gw.simulate(scenario, robot=robot)
    b = gw.simulate(scenario, robot=continuous)
    assert a.backend == b.backend == "native"
    assert np.abs(a.gripper_force - b.gripper_force).max() < 1e-11
    assert np.abs(a.q - b.q).max() < 1e-12
