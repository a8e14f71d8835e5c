"""Solo12 (example-robot-data) through the same pipeline: legs, stance, a crawl walk.

gripwalk's leg numbering on Solo12: 1 left-front = FL, 2 left-rear = HL,
3 right-rear = HR, 4 right-front = FR; its feet are the grippers.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from gripwalk.analysis.results import SimulationResult
from gripwalk.cli import main
from gripwalk.engine.simulation import simulate
from gripwalk.model.legs import SOLO12_LEGS_TOML, solo12_urdf_path
from gripwalk.model.robot import load_robot
from gripwalk.scenario import Scenario
from gripwalk.world.contact import GripperState

#: A coarser time step than the paper's 2e-4 s keeps the test short; stable on
#: Solo12 with the paper's gains (kp = 3, kd = 0.02: no override needed).
DT = 5e-4


@pytest.fixture(scope="module")
def robot():
    return load_robot(robot="solo12")


def test_model_and_legs(robot):
    assert robot.model.nq == 19 and robot.model.nv == 18
    assert robot.mass == pytest.approx(2.5, abs=1e-3)
    assert [leg.joint_names[0] for leg in robot.legs] == ["FL_HAA", "HL_HAA", "HR_HAA", "FR_HAA"]
    assert [leg.gripper_frame for leg in robot.legs] == ["FL_FOOT", "HL_FOOT", "HR_FOOT", "FR_FOOT"]
    assert robot.legs[2].joint_names == ("HR_HAA", "HR_HFE", "HR_KFE")
    assert robot.urdf_path == solo12_urdf_path()
    # q and v indices are the model's, whatever its joint order (FL, FR, HL, HR)
    for leg in robot.legs:
        for name, qi in zip(leg.joint_names, leg.q_index, strict=True):
            assert robot.model.joints[robot.model.getJointId(name)].idx_q == qi
    assert sorted(robot.joint_q_index.tolist()) == list(range(7, 19))


def test_legs_file_beside_any_urdf_gives_the_same_robot(robot, tmp_path):
    legs = tmp_path / "solo12_legs.toml"
    legs.write_text(SOLO12_LEGS_TOML)
    other = load_robot(solo12_urdf_path(), legs=legs)
    assert [leg.joint_names for leg in other.legs] == [leg.joint_names for leg in robot.legs]
    assert other.nominal == robot.nominal
    assert str(legs) in other.mapping.source
    np.testing.assert_array_equal(other.stance().q, robot.stance().q)


def test_nominal_stance_is_reachable_with_feet_under_the_hips(robot):
    stance = robot.stance()
    grippers = robot.gripper_positions(stance.q)
    np.testing.assert_allclose(grippers, stance.gripper_positions_world, atol=1e-10)
    np.testing.assert_allclose(grippers[:, 2], 0.0, atol=1e-10)
    assert stance.q[2] == pytest.approx(0.22, abs=1e-12)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, stance.q)
    com = pin.centerOfMass(robot.model, data, stance.q)
    for leg, foot in zip(robot.legs, grippers, strict=True):
        hip = data.oMi[leg.joint_ids[0]].translation
        assert abs(foot[0] - hip[0]) < 2e-3, f"leg {leg.number}: foot not under the hip"
        assert abs(foot[1]) > abs(hip[1]), f"leg {leg.number}: foot inside the hip"
        angles = stance.q[leg.q_index]
        assert np.all(angles >= leg.ik.lower) and np.all(angles <= leg.ik.upper)
        # the knee branch of the seed (example-robot-data's standing posture)
        seed = robot.mapping.legs[leg.number - 1].seed
        assert np.sign(angles[2]) == np.sign(seed[2]) and 0.3 < abs(angles[2]) < 2.8
    np.testing.assert_allclose(
        grippers[:, :2] - com[:2], np.array(robot.nominal.foot_offsets), atol=1e-9
    )


def _scenario(robot, **changes):
    """Solo12 on Comparison I: its stance is its leg mapping's (nothing to set by hand)."""
    return Scenario.paper_comparison_1("spline").replace(robot="solo12", dt=DT, **changes)


def test_two_crawl_cycles_on_fractal_terrain_reach_the_goal(robot):
    scenario = _scenario(robot)
    assert scenario.cycles == 2 and scenario.terrain_roughness > 0
    assert scenario.gravity == (0.0, 0.0, -9.81e-4)  # the paper's microgravity
    result = simulate(scenario, robot=robot)
    summary = result.summary()
    # the walk started from Solo12's nominal stance, and the result says so
    assert result.scenario["base_height"] == robot.nominal.base_height == pytest.approx(0.22)
    assert result.scenario["gripper_distance"] == robot.nominal.gripper_distance
    assert result.q[0, 2] == pytest.approx(0.22, abs=0.02)
    assert summary["goal_reached"], result.format_summary()
    assert not any(summary["detached"]) and not summary["floating"]
    kinds = [event.kind for event in result.events]
    assert "detach" not in kinds and "floating" not in kinds
    assert kinds.count("liftoff") == 8 and kinds.count("touchdown") == 8
    assert np.all(result.gripper_state[-1] == int(GripperState.ATTACHED))
    assert np.isfinite(result.q).all()
    assert max(summary["max_force"]) < scenario.holding_force
    # the joints follow the plan (the walk is the planned one, not a drift)
    error = np.abs(result.q[:, robot.joint_q_index] - result.q_desired).max()
    assert error < 0.02, f"joint tracking error {error:.4f} rad"


def test_command_line_walks_solo12(tmp_path, capsys):
    path = tmp_path / "solo12.npz"
    code = main(["simulate", "--robot", "solo12", "--cycles", "1", "--dt", "5e-4", "-o", str(path)])
    assert code == 0, capsys.readouterr().err
    result = SimulationResult.load(path)
    assert result.scenario["robot"] == "solo12"
    assert result.scenario["base_height"] == pytest.approx(0.22)
    assert result.summary()["goal_reached"]
    assert "goal reached" in capsys.readouterr().out
