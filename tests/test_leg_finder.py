"""Legs found from a URDF's kinematic tree alone: the quadrupeds of example-robot-data,
the paper's robot, URDFs written here (renamed, shuffled, too few or too many legs, a
wheel), ``load_robot`` without a mapping, and ``gripwalk legs``."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gripwalk as gw
from gripwalk.cli import main
from gripwalk.model.leg_finder import find_legs
from gripwalk.model.legs import (
    CONVENTION,
    NominalStance,
    parse_legs,
    read_legs_file,
    solo12_mapping,
)
from gripwalk.model.robot import default_urdf_path, load_robot

erd = pytest.importorskip("example_robot_data")
from example_robot_data.robots_loader import ROBOTS  # noqa: E402


def erd_urdf(name: str) -> Path:
    """A robot's URDF in example-robot-data (as ``legs.solo12_urdf_path`` finds Solo12's)."""
    loader = ROBOTS[name]
    subpath = f"{loader.path}/{loader.urdf_subpath}/{loader.urdf_filename}"
    return (Path(erd.getModelPath(subpath)) / subpath).resolve()


def _unitree(p: str) -> tuple[tuple[str, str, str], str]:
    return (f"{p}_hip_joint", f"{p}_thigh_joint", f"{p}_calf_joint"), f"{p}_foot"


def _anymal(p: str) -> tuple[tuple[str, str, str], str]:
    return (f"{p}_HAA", f"{p}_HFE", f"{p}_KFE"), f"{p}_FOOT"


def _hyq(p: str) -> tuple[tuple[str, str, str], str]:
    return (f"{p}_haa_joint", f"{p}_hfe_joint", f"{p}_kfe_joint"), f"{p}_foot"


#: Each robot's legs 1..4 (left-front, left-rear, right-rear, right-front): joints, foot.
EXPECTED = {
    **{name: [_unitree(p) for p in ("FL", "RL", "RR", "FR")] for name in ("go1", "go2", "a1")},
    **{name: [_unitree(p) for p in ("FL", "RL", "RR", "FR")] for name in ("b1", "laikago")},
    "anymal": [_anymal(p) for p in ("LF", "LH", "RH", "RF")],
    "anymal_c": [_anymal(p) for p in ("LF", "LH", "RH", "RF")],
    "hyq": [_hyq(p) for p in ("lf", "lh", "rh", "rf")],
    "solo12": [_anymal(p) for p in ("FL", "HL", "HR", "FR")],
    # two joints a leg: hip and knee flexion
    "solo8": [((f"{p}_HFE", f"{p}_KFE"), f"{p}_FOOT") for p in ("FL", "HL", "HR", "FR")],
}


def _load(urdf: Path, legs=None):
    """load_robot without the warning that the URDF's Coulomb friction is not modelled."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*Coulomb friction", category=UserWarning)
        return load_robot(urdf, legs)


def _feet_at_rest(robot) -> np.ndarray:
    """The feet in the base frame with every joint at zero (the base at the origin)."""
    return robot.gripper_positions(pin.neutral(robot.model))


def _feet(robot, q) -> np.ndarray:
    """The feet at ``q`` in the base frame (4, 3) [m]."""
    return robot.gripper_positions(q) - q[:3]


def _reaches(robot, targets: np.ndarray) -> float:
    """The largest miss [m] of the IK asked for ``targets`` (4, 3), base at the origin."""
    q = robot.configuration(np.zeros(3), targets)
    return float(np.abs(robot.gripper_positions(q) - targets).max())


def _check_ik(robot, seed: int = 0) -> None:
    """The IK reaches the feet of configurations within the joint limits, and the feet
    at rest where zero is within every joint's limits (it is not on most robots' knees)."""
    lower = np.concatenate([leg.ik.lower for leg in robot.legs])
    upper = np.concatenate([leg.ik.upper for leg in robot.legs])
    rng = np.random.default_rng(seed)
    low, high = np.clip(lower, -np.pi, np.pi), np.clip(upper, -np.pi, np.pi)
    for _ in range(3):
        q = pin.neutral(robot.model)
        q[robot.joint_q_index] = low + (high - low) * rng.uniform(0.2, 0.8, size=lower.size)
        targets = robot.gripper_positions(q)
        assert _reaches(robot, targets) < 1e-9
    if np.all((lower <= 0.0) & (upper >= 0.0)) and not _stretched_at_rest(robot):
        assert _reaches(robot, _feet_at_rest(robot)) < 1e-9


def _stretched_at_rest(robot) -> bool:
    """Whether a leg is stretched with every joint at zero (Solo12's): its foot is then
    as far from its second joint as the knee allows, on the workspace's boundary, where
    the numeric IK converges only linearly from a bent seed (an SRDF's standing
    posture) and stops short of 1e-12 m."""

    def span(leg, knee: float) -> float:
        q = pin.neutral(robot.model)
        q[leg.q_index[-1]] = knee
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q)
        second = data.oMi[leg.joint_ids[-2]].translation
        return float(np.linalg.norm(data.oMf[leg.gripper_frame_id].translation - second))

    return any(span(leg, 0.0) >= max(span(leg, -0.01), span(leg, 0.01)) for leg in robot.legs)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_the_legs_of_example_robot_data_quadrupeds(name):
    urdf = erd_urdf(name)
    mapping = find_legs(urdf)
    assert [(leg.number, leg.joints, leg.gripper) for leg in mapping.legs] == [
        (i, joints, foot) for i, (joints, foot) in enumerate(EXPECTED[name], start=1)
    ]
    assert mapping.source == f"found from the kinematic tree of {urdf}"
    assert mapping.urdf == urdf.name
    assert any(tag in mapping.legs[0].joints[0].upper() for tag in ("FL", "LF"))
    # load_robot finds the same legs by itself (no mapping file beside these URDFs)
    robot = _load(urdf)
    assert robot.mapping == mapping
    feet = _feet_at_rest(robot)  # Pinocchio's, not the finder's own kinematics
    signs = np.sign(feet[:, :2])
    np.testing.assert_array_equal(signs, [[1, 1], [-1, 1], [-1, -1], [1, -1]])
    _check_ik(robot)


def test_solo12_found_as_its_hand_written_mapping():
    found, written = find_legs(erd_urdf("solo12")), solo12_mapping()
    assert [(s.joints, s.gripper) for s in found.legs] == [
        (s.joints, s.gripper) for s in written.legs
    ]
    assert load_robot(robot="solo12").mapping == written  # the named robot keeps its own


def test_the_paper_robot_found_as_its_convention():
    found = find_legs(default_urdf_path())
    assert [(s.joints, s.gripper) for s in found.legs] == [
        (tuple(f"leg{i}_joint{k}" for k in (1, 2, 3)), f"gripper_{i}") for i in range(1, 5)
    ]
    assert load_robot().mapping.source.startswith("leg mapping ")  # its legs.toml still


def test_the_paper_robot_renamed_is_found_and_stands_as_before(tmp_path):
    text = default_urdf_path().read_text().replace("leg", "limb").replace("gripper_", "claw_")
    urdf = tmp_path / "renamed.urdf"
    urdf.write_text(text)
    robot = load_robot(urdf)
    assert robot.mapping.source == f"found from the kinematic tree of {urdf}"
    assert [leg.joint_names[0] for leg in robot.legs] == [f"limb{i}_joint1" for i in (1, 2, 3, 4)]
    assert [leg.gripper_frame for leg in robot.legs] == [f"claw_{i}" for i in (1, 2, 3, 4)]
    # the same legs: the paper robot's stance is the same configuration; its own stance
    # is derived (the renamed file has no leg mapping's [stance])
    paper = load_robot().stance()
    same = robot.configuration(paper.base_position_world, paper.gripper_positions_world)
    np.testing.assert_array_equal(same, paper.q)
    assert robot.sizing.stance_source.startswith("leg geometry")


def test_the_naming_convention_still_wins_without_a_file(tmp_path):
    urdf = tmp_path / "copy.urdf"
    urdf.write_text(default_urdf_path().read_text())
    assert load_robot(urdf).mapping.source == CONVENTION


def test_solo8_legs_of_two_joints_reach_their_planes_only():
    robot = _load(erd_urdf("solo8"))
    assert [len(leg.joint_ids) for leg in robot.legs] == [2, 2, 2, 2]
    assert robot.joint_q_index.size == 8 and robot.model.nv == 6 + 8
    leg = robot.legs[0]
    foot = leg.ik.forward(leg.ik.seed)
    assert leg.ik.out_of_plane(foot + [0.01, 0.0, -0.02]) == pytest.approx(0.0, abs=1e-12)
    assert leg.ik.out_of_plane(foot + [0.0, 0.003, 0.0]) == pytest.approx(0.003, abs=1e-12)
    with pytest.raises(
        gw.UnreachableTargetError,
        match=r"the target is 0\.003 m out of it: walk along the legs. planes",
    ):
        leg.ik.inverse(foot + [0.0, 0.003, 0.0])


# --- URDFs written here ------------------------------------------------------------


def _name(rng) -> str:
    """A name that says nothing: "k_q_w"."""
    return "_".join(rng.choice(list("abcdeghijklmnpqrsuvwxyz"), size=3))


def quadruped_urdf(
    angles_deg=(45, 135, 225, 315), joints: int = 3, wheel: bool = False, seed: int = 0
) -> tuple[str, list[tuple[tuple[str, ...], str]]]:
    """The text of a URDF with a leg at each hip direction (counter-clockwise from x
    [deg]) and the legs' (joints, foot) in the order of ``angles_deg``.

    Every name is made up (no foot, leg or FL in it). Each leg: a fixed mount on
    the body, then ``joints`` revolute joints (abduction about the leg's direction,
    then pitch joints; two: both pitch), a fixed link with a sensor (a leaf, no collision) and the
    foot (a leaf with a sphere collision) below it; with ``wheel``, a continuous
    joint after them holds a wheel at its axis. The body also carries a fixed
    camera. Joints and links are shuffled in the file.
    """
    rng = np.random.default_rng(seed)
    used: set[str] = set()

    def fresh() -> str:
        name = _name(rng)
        while name in used:
            name = _name(rng)
        used.add(name)
        return name

    body = fresh()
    links = [
        f'<link name="{body}"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" '
        'ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
    ]
    joint_xml = []
    legs = []

    def link(name: str, collision: str = "") -> None:
        links.append(
            f'<link name="{name}"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" '
            f'ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>{collision}</link>'
        )

    def joint(name, kind, parent, child, xyz="0 0 0", rpy="0 0 0", axis=None) -> None:
        limit = '<limit lower="-2.5" upper="2.5" effort="10" velocity="10"/>'
        joint_xml.append(
            f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>'
            + (f'<axis xyz="{axis}"/>' if axis else "")
            + (limit if kind == "revolute" else "")
            + "</joint>"
        )

    camera = fresh()
    link(camera, '<collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision>')
    joint(fresh(), "fixed", body, camera, xyz="0.3 0 0.05")
    for angle in np.radians(angles_deg):
        mount = fresh()
        link(mount)
        # the mount turns the leg's frame to point along its direction (x outwards)
        joint(
            fresh(),
            "fixed",
            body,
            mount,
            xyz=f"{0.2 * np.cos(angle)} {0.2 * np.sin(angle)} 0",
            rpy=f"0 0 {angle}",
        )
        parent, names = mount, []
        for k in range(joints):
            child = fresh()
            link(child, '<collision><geometry><box size="0.02 0.02 0.1"/></geometry></collision>')
            names.append(fresh())
            xyz = "0 0 0" if k == 0 else ("0.05 0 0" if k == 1 else "0.15 0 0")
            joint(
                names[-1],
                "revolute",
                parent,
                child,
                xyz=xyz,
                axis="1 0 0" if k == 0 and joints > 2 else "0 1 0",  # two: both pitch
            )
            parent = child
        shank_end, sensor, foot = fresh(), fresh(), fresh()
        link(shank_end)
        link(sensor)
        link(foot, '<collision><geometry><sphere radius="0.01"/></geometry></collision>')
        joint(fresh(), "fixed", parent, shank_end, xyz="0.1 0 0")
        joint(fresh(), "fixed", shank_end, sensor, xyz="0.01 0 0")
        joint(fresh(), "fixed", shank_end, foot, xyz="0.05 0 -0.02")
        if wheel:
            hub = fresh()
            link(
                hub,
                '<collision><geometry><cylinder radius="0.03" length="0.01"/></geometry>'
                "</collision>",
            )
            names.append(fresh())
            joint(names[-1], "continuous", foot, hub, axis="0 1 0")
            foot = hub
        legs.append((tuple(names), foot))
    rng.shuffle(links)
    rng.shuffle(joint_xml)
    items = links + joint_xml
    rng.shuffle(items)
    text = '<?xml version="1.0"?>\n<robot name="made_up">\n' + "\n".join(items) + "\n</robot>\n"
    return text, legs


def _write(tmp_path, text: str, name: str = "made_up.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_made_up_quadruped_is_found_and_numbered(tmp_path, seed):
    # hips listed right-front, left-rear, left-front, right-rear
    text, legs = quadruped_urdf(angles_deg=(-40, 140, 35, 220), seed=seed)
    urdf = _write(tmp_path, text)
    mapping = find_legs(urdf)
    front_left, rear_left, right_front, rear_right = legs[2], legs[1], legs[0], legs[3]
    assert [(s.joints, s.gripper) for s in mapping.legs] == [
        front_left,
        rear_left,
        rear_right,
        right_front,
    ]
    robot = load_robot(urdf)
    assert robot.mapping == mapping
    feet = _feet_at_rest(robot)
    np.testing.assert_array_equal(np.sign(feet[:, :2]), [[1, 1], [-1, 1], [-1, -1], [1, -1]])
    _check_ik(robot, seed)


def test_links_named_as_their_joints_load(tmp_path):
    """ANYmal C names links after joints: Pinocchio's frames share names."""
    text, legs = quadruped_urdf(seed=3)
    for joints, _ in legs:
        for joint in joints:  # the joint's child link takes the joint's name
            child = text.split(f'<joint name="{joint}"', 1)[1].split('<child link="', 1)[1]
            child = child.split('"', 1)[0]
            text = text.replace(f'"{child}"', f'"{joint}"')
    for _, foot in legs:  # and each foot takes the name of the fixed joint above it
        above = text.split(f'<child link="{foot}"/>', 1)[0].rsplit('<joint name="', 1)[1]
        text = text.replace(f'"{above.split(chr(34), 1)[0]}"', f'"{foot}"')
    robot = load_robot(_write(tmp_path, text))
    names = [frame.name for frame in robot.model.frames]
    assert names.count(legs[0][0][0]) == 2  # a joint frame and a body frame
    assert names.count(legs[0][1]) == 2  # a fixed joint's frame and a body frame
    for leg in robot.legs:  # the gripper is the foot link's frame
        assert robot.model.frames[leg.gripper_frame_id].type == pin.FrameType.BODY
    _check_ik(robot)


@pytest.mark.parametrize(("angles", "count"), [((90, 210, 330), 3), ((18, 90, 162, 234, 306), 5)])
def test_three_or_five_legs_are_refused_in_one_line(tmp_path, angles, count):
    text, legs = quadruped_urdf(angles_deg=angles)
    urdf = _write(tmp_path, text)
    with pytest.raises(gw.ModelError) as found:
        load_robot(urdf)
    said = str(found.value)
    head = f"robot description {urdf}: found {count} legs (chains of actuated joints ending in "
    tail = "); gripwalk supports exactly 4 legs of 2, 3 or 4 joints"
    assert said.startswith(head) and said.endswith(tail) and "\n" not in said
    feet = said[len(head) : -len(tail)].split(", ")  # in the file's order
    assert sorted(feet) == sorted(foot for _, foot in legs)


def test_five_joints_a_leg_are_refused(tmp_path):
    urdf = _write(tmp_path, quadruped_urdf(joints=5)[0])
    message = r"found 4 legs of 5 joints .*four legs of 2, 3 or 4 joints each, all alike$"
    with pytest.raises(gw.ModelError, match=message):
        find_legs(urdf)


def test_a_made_up_quadruped_of_two_joints_a_leg_is_found_and_reaches(tmp_path):
    text, legs = quadruped_urdf(joints=2, seed=3)
    urdf = _write(tmp_path, text)
    mapping = find_legs(urdf)
    assert [spec.joints for spec in mapping.legs] == [joints for joints, _ in legs]
    # its legs swing in the vertical planes of the diagonals: a stance along them
    stance = NominalStance(base_height=0.12, gripper_distance=0.3)
    robot = _load(urdf, dataclasses.replace(mapping, stance=stance, has_stance=True))
    _check_ik(robot)
    q = robot.stance().q  # the feet onto the planes, wherever the CoM puts them first
    assert all(
        leg.ik.out_of_plane(p) < 1e-12 for leg, p in zip(robot.legs, _feet(robot, q), strict=True)
    )


def test_a_wheel_is_refused(tmp_path):
    text, legs = quadruped_urdf(joints=2, wheel=True)
    urdf = _write(tmp_path, text)
    wheel = legs[0][1]
    with pytest.raises(
        gw.ModelError,
        match=rf"the leg of {wheel} ends in a wheel \(continuous joint {legs[0][0][-1]} with "
        rf"{wheel} on its axis\); gripwalk supports legs that end in a foot$",
    ):
        find_legs(urdf)


def test_a_malformed_urdf_still_says_so(tmp_path):
    urdf = _write(tmp_path, "<robot name='x'><link name='a'>")
    with pytest.raises(gw.ModelError, match=r"made_up\.urdf: not a valid URDF"):
        find_legs(urdf)
    with pytest.raises(gw.ModelError, match=r"made_up\.urdf: not a valid URDF"):
        load_robot(urdf)


# --- gripwalk legs -------------------------------------------------------------------


def test_the_command_writes_a_leg_file_that_reads_back_equal(tmp_path, capsys):
    urdf = _write(tmp_path, quadruped_urdf(angles_deg=(-40, 140, 35, 220))[0])
    found = find_legs(urdf)
    out = tmp_path / "out" / "mine.toml"
    assert main(["legs", str(urdf), "-o", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == f"legs found in the kinematic tree of {urdf}:"
    for line, leg, label in zip(
        printed[1:5],
        found.legs,
        ("left-front", "left-rear", "right-rear", "right-front"),
        strict=True,
    ):
        assert line.split() == [
            str(leg.number),
            label,
            "joints",
            *(j + "," for j in leg.joints[:2]),
            leg.joints[2],
            "foot",
            "frame",
            leg.gripper,
        ]
    assert printed[5] == f"leg file written to {out}"
    back = read_legs_file(out)
    assert back == dataclasses.replace(found, source=f"leg mapping {out}")
    assert load_robot(urdf, out).mapping == back  # --legs FILE


def test_the_command_writes_beside_the_urdf_and_keeps_a_file(tmp_path, capsys):
    urdf = _write(tmp_path, quadruped_urdf()[0])
    beside = tmp_path / "made_up.legs.toml"
    assert main(["legs", str(urdf)]) == 0
    first = beside.read_text()
    assert load_robot(urdf).mapping.source == f"leg mapping {beside}"  # found by itself
    beside.write_text(first + "# edited\n")
    capsys.readouterr()
    assert main(["legs", str(urdf)]) == 2
    said = capsys.readouterr().err
    assert said == (f"gripwalk: error: leg file '{beside}' exists already; --force overwrites it\n")
    assert beside.read_text().endswith("# edited\n")
    assert main(["legs", str(urdf), "--force"]) == 0
    assert beside.read_text() == first


def test_the_command_refuses_a_robot_it_cannot_map_in_one_line(tmp_path, capsys):
    urdf = _write(tmp_path, quadruped_urdf(angles_deg=(90, 210, 330))[0])
    assert main(["legs", str(urdf)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gripwalk: error: robot description ") and err.count("\n") == 1
    assert not (tmp_path / "made_up.legs.toml").exists()


def test_a_written_file_of_a_named_mapping_reads_back_equal():
    from gripwalk.model.legs import mapping_toml

    mapping = solo12_mapping()  # a stance and seeds too
    back = parse_legs(mapping_toml(mapping), "again")
    assert back == dataclasses.replace(mapping, source="again")


def test_the_model_hash_of_a_robot_found_in_its_tree(tmp_path):
    from gripwalk.scenario import Scenario
    from gripwalk.studies.columns import model_hash

    urdf = _write(tmp_path, quadruped_urdf()[0])
    found = model_hash(Scenario(urdf=str(urdf)))
    assert len(found) == 16 and found != "unknown"
    assert main(["legs", str(urdf)]) == 0  # the same legs, now from a file beside it
    assert model_hash(Scenario(urdf=str(urdf))) not in (found, "unknown")
