"""Leg mappings: the file format, discovery beside a URDF, and the errors they raise."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.commands.options import add_scenario_arguments, scenario_from_args
from gripwalk.engine.assembly import make_robot, stance_of
from gripwalk.model.legs import (
    CONVENTION,
    PAPER_GRIPPER_DIRECTIONS_DEG,
    SOLO12_LEGS_TOML,
    NominalStance,
    convention_mapping,
    find_legs_file,
    parse_legs,
    read_legs_file,
    solo12_urdf_path,
)
from gripwalk.model.robot import default_urdf_path, description_dir, load_robot
from gripwalk.scenario import Scenario

PAPER_LEGS = description_dir() / "legs.toml"


@pytest.fixture(scope="module")
def paper():
    return load_robot()


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_paper_robot_uses_its_mapping_file(paper):
    assert paper.mapping.source == f"leg mapping {PAPER_LEGS}"
    assert find_legs_file(default_urdf_path()) == PAPER_LEGS
    convention = convention_mapping()
    assert [(s.joints, s.gripper) for s in paper.mapping.legs] == [
        (s.joints, s.gripper) for s in convention.legs
    ]
    assert paper.nominal == NominalStance()  # the paper's Section 5.1 stance


def test_convention_still_works_without_a_file(tmp_path):
    urdf = _write(tmp_path, "copy.urdf", default_urdf_path().read_text())
    robot = load_robot(urdf)
    assert robot.mapping.source == CONVENTION
    np.testing.assert_array_equal(robot.stance().q, load_robot().stance().q)


def test_paper_stance_is_unchanged(paper):
    """Default arguments give the paper's stance, bit for bit, as the explicit values."""
    stance = paper.stance()
    explicit = paper.stance(base_height=0.08, gripper_distance=0.19)
    np.testing.assert_array_equal(stance.q, explicit.q)
    angles = np.radians(PAPER_GRIPPER_DIRECTIONS_DEG)
    offsets = 0.19 * np.stack((np.cos(angles), np.sin(angles)), axis=1)
    np.testing.assert_array_equal(NominalStance().gripper_offsets(), offsets)
    wider = paper.stance(gripper_distance=0.2)
    com = np.mean(wider.gripper_positions_world[:, :2], axis=0)
    np.testing.assert_allclose(
        np.hypot(*(wider.gripper_positions_world[:, :2] - com).T), 0.2, atol=1e-9
    )


def test_foot_offsets_scale_with_the_gripper_distance():
    stance = parse_legs(SOLO12_LEGS_TOML).stance
    offsets = np.array(stance.foot_offsets)
    assert stance.gripper_distance == pytest.approx(np.mean(np.hypot(*offsets.T)))
    np.testing.assert_array_equal(stance.gripper_offsets(), offsets)
    np.testing.assert_allclose(
        stance.gripper_offsets(stance.gripper_distance / 2), offsets / 2, rtol=1e-15
    )


def test_a_file_beside_the_urdf_is_found(tmp_path):
    urdf = _write(tmp_path, "bot.urdf", default_urdf_path().read_text())
    text = PAPER_LEGS.read_text().replace("base_height = 0.08", "base_height = 0.09")
    legs = _write(tmp_path, "bot.legs.toml", text.replace('urdf = "gripwalk_quadruped.urdf"', ""))
    robot = load_robot(urdf)
    assert robot.mapping.source == f"leg mapping {legs}"
    assert robot.stance().q[2] == pytest.approx(0.09)


def test_a_shared_legs_toml_for_another_urdf_is_ignored(tmp_path):
    urdf = _write(tmp_path, "bot.urdf", default_urdf_path().read_text())
    _write(tmp_path, "legs.toml", PAPER_LEGS.read_text())  # says urdf = "gripwalk_quadruped.urdf"
    assert find_legs_file(urdf) is None
    assert load_robot(urdf).mapping.source == CONVENTION


def test_a_mapping_naming_a_missing_joint_names_file_and_joint(tmp_path):
    legs = _write(tmp_path, "bad.legs.toml", SOLO12_LEGS_TOML.replace('"HR_KFE"', '"HR_KNEE"'))
    with pytest.raises(gw.ModelError) as info:
        load_robot(solo12_urdf_path(), legs=legs)
    message = str(info.value)
    assert "solo12.urdf: leg 3 (right-rear) is incomplete, missing joint HR_KNEE" in message
    assert f"(named in leg mapping {legs})" in message


def test_a_mapping_naming_a_missing_frame_names_file_and_frame(tmp_path):
    legs = _write(tmp_path, "bad.legs.toml", SOLO12_LEGS_TOML.replace('"FR_FOOT"', '"FR_TOE"'))
    with pytest.raises(
        gw.ModelError,
        match=r"solo12\.urdf: leg 4 \(right-front\) is incomplete, missing frame FR_TOE "
        r"\(named in leg mapping .*bad\.legs\.toml\)",
    ):
        load_robot(solo12_urdf_path(), legs=legs)


def test_a_gripper_off_the_legs_chain_is_refused(tmp_path):
    text = SOLO12_LEGS_TOML.replace('gripper = "HL_FOOT"', 'gripper = "FL_FOOT"', 1)
    text = text.replace('gripper = "FL_FOOT"', 'gripper = "HL_FOOT"', 1)  # swap 1 and 2
    legs = _write(tmp_path, "swapped.legs.toml", text)
    with pytest.raises(gw.ModelError, match=r"leg 1: joints FL_HAA, FL_HFE, FL_KFE and frame "):
        load_robot(solo12_urdf_path(), legs=legs)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("[[leg]]", "[[limb]]"), r"unknown key 'limb'"),
        (('ik = "auto"', 'ik = "magic"'), r"key 'ik' must be one of 'auto', 'analytic', 'numeric'"),
        (("seed = [0.0, 0.8, -1.6]", "seed = [0.0, 0.8]"), r"leg 1 \(left-front\): 'seed' must"),
        (('"FL_HAA", "FL_HFE", "FL_KFE"]', '"FL_HAA"]'), r"'joints' must be two, three or four"),
        (('"FL_HFE", "FL_KFE"]', '"FL_HFE"]'), r"leg 1 \(left-front\): 'seed' must be 2 finite"),
        (('"HL_HAA"', '"FL_HAA"'), r"joint 'FL_HAA' belongs to more than one leg"),
        (("base_height = 0.22", "base_height = -1"), r"stance: 'base_height' must be"),
        (("base_height = 0.22", "base_height = 0.22\ngripper_distance = 0.2"), r"either"),
        (("foot_offsets = [[0.1946, 0.14745], ", "foot_offsets = ["), r"'foot_offsets' must be 4"),
        (("urdf = ", "urdf = = "), r"not valid TOML"),
        (('ik = "auto"', 'ik = "auto"\narmature = -0.001'), r"key 'armature' must be a finite"),
        (('ik = "auto"', 'ik = "auto"\narmature = "heavy"'), r"key 'armature' must be a finite"),
        (('ik = "auto"', 'ik = "auto"\narmature = true'), r"key 'armature' must be a finite"),
    ],
)
def test_bad_mapping_files_name_the_file_and_key(tmp_path, change, message):
    old, new = change
    assert old in SOLO12_LEGS_TOML
    path = _write(tmp_path, "robot.legs.toml", SOLO12_LEGS_TOML.replace(old, new, 1))
    with pytest.raises(gw.ModelError, match=rf"leg mapping .*robot\.legs\.toml: .*{message}"):
        read_legs_file(path)


def test_the_mapping_armature_reaches_every_leg_joint(tmp_path):
    """``armature`` in the mapping file is each leg joint's rotor inertia (model.armature)."""
    urdf = _write(tmp_path, "copy.urdf", default_urdf_path().read_text())
    lines = [
        line
        for line in PAPER_LEGS.read_text().splitlines()
        if not line.startswith(("armature", "urdf"))
    ]
    lines.insert(0, "armature = 0.0025")
    _write(tmp_path, "copy.legs.toml", "\n".join(lines) + "\n")
    robot = load_robot(urdf)
    assert robot.mapping.armature == 0.0025
    np.testing.assert_array_equal(robot.model.armature[:6], 0.0)
    np.testing.assert_array_equal(robot.model.armature[robot.joint_v_index], 0.0025)
    # without the key the model has no armature
    assert convention_mapping().armature == 0.0
    np.testing.assert_array_equal(load_robot(urdf, legs=convention_mapping()).model.armature, 0.0)


def test_coulomb_friction_in_the_urdf_is_said_not_to_be_modelled(tmp_path):
    text = (
        default_urdf_path()
        .read_text()
        .replace('<dynamics damping="', '<dynamics friction="0.01" damping="')
    )
    assert text.count('friction="0.01"') == 12
    urdf = _write(tmp_path, "rough.urdf", text)
    with pytest.warns(UserWarning, match=r"rough\.urdf: .*Coulomb friction .* not modelled"):
        robot = load_robot(urdf)
    np.testing.assert_allclose(robot.model.damping[robot.joint_v_index], 0.049945)


def test_three_legs_are_not_enough(tmp_path):
    text = SOLO12_LEGS_TOML[: SOLO12_LEGS_TOML.rindex("[[leg]]")]
    path = _write(tmp_path, "three.legs.toml", text)
    with pytest.raises(
        gw.ModelError, match=r"three\.legs\.toml: needs exactly 4 \[\[leg\]\] tables"
    ):
        read_legs_file(path)


def test_missing_mapping_file(tmp_path):
    with pytest.raises(gw.ModelError, match=r"leg mapping .*nope\.toml: no such file"):
        load_robot(legs=tmp_path / "nope.toml")


def test_unknown_robot_name():
    with pytest.raises(gw.ModelError, match=r"robot must be one of 'paper', 'solo12', got 'spot'"):
        load_robot(robot="spot")
    with pytest.raises(gw.ConfigurationError, match=r"robot must be one of 'paper', 'solo12'"):
        Scenario(robot="spot")
    with pytest.raises(gw.ConfigurationError, match=r"legs must be a leg mapping file path"):
        Scenario(legs=3)


def test_scenario_files_carry_robot_and_legs(tmp_path):
    path = _write(tmp_path, "s.toml", 'robot = "solo12"\nlegs = "my.legs.toml"\n')
    scenario = Scenario.from_toml(path)
    assert scenario.robot == "solo12" and scenario.legs == "my.legs.toml"
    assert Scenario.from_toml(_write(tmp_path, "t.toml", scenario.to_toml())) == scenario
    with pytest.raises(gw.ConfigurationError, match=r"key 'robot' must be a string"):
        Scenario.from_dict({"robot": 12})


def _cli(*argv):
    parser = argparse.ArgumentParser()
    add_scenario_arguments(parser)
    return scenario_from_args(parser.parse_args(list(argv)))


def test_command_line_flags_pick_the_robot_and_its_stance(tmp_path):
    """The command line leaves the stance to the robot: the world takes its leg
    mapping's (gripwalk.engine.assembly.stance_of), for the library and the CLI alike."""
    paper = _cli()
    assert paper.robot is None and paper.base_height is None and paper.gripper_distance is None
    assert stance_of(paper, load_robot()) == (0.08, 0.19)
    solo = _cli("--robot", "solo12")
    solo_robot = load_robot(robot="solo12")
    assert solo.robot == "solo12"
    base, reach = stance_of(solo, solo_robot)
    assert base == pytest.approx(0.22)
    assert reach == pytest.approx(solo_robot.nominal.gripper_distance)
    legs = _write(tmp_path, "solo.legs.toml", SOLO12_LEGS_TOML)
    other = _cli("--urdf", str(solo12_urdf_path()), "--legs", str(legs))
    assert other.legs == str(legs)
    assert stance_of(other, make_robot(other))[0] == pytest.approx(0.22)
    # a stance the scenario sets wins over the robot's
    assert stance_of(solo.replace(base_height=0.2), solo_robot) == (0.2, reach)
