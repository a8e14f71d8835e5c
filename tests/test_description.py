"""The robot description folder: complete, generated, physically valid."""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from gripwalk.model.robot import default_urdf_path, description_dir

ROOT = Path(__file__).resolve().parent.parent


def _generator():
    spec = importlib.util.spec_from_file_location(
        "generate", ROOT / "robot_description" / "generate.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_description_folder_is_complete():
    folder = ROOT / "robot_description"
    for name in ("generate.py", "README.md", "gripwalk_quadruped.urdf", "__init__.py"):
        assert (folder / name).is_file(), f"robot_description/{name} is missing"
    assert default_urdf_path().is_file()
    assert default_urdf_path().parent == description_dir()


def test_committed_urdf_equals_generator_output():
    generate = _generator()
    committed = (ROOT / "robot_description" / "gripwalk_quadruped.urdf").read_text()
    assert committed == generate.urdf_text(), (
        "robot_description/gripwalk_quadruped.urdf differs from the generator's output: "
        "run `python robot_description/generate.py`"
    )


def test_readme_documents_every_parameter():
    readme = (ROOT / "robot_description" / "README.md").read_text()
    generate = _generator()
    params = generate.PARAMETERS
    for key in ("link1", "link2", "link3"):
        assert f"{params['links'][key]['mass']:g}" in readme, f"{key} mass not documented"
    assert f"{params['gripper']['mass']:g}" in readme
    for key in ("damping", "armature"):
        assert f"{params['joints'][key]:g}" in readme, f"joint {key} not documented"
    assert "ClimbLab" in readme and "Table 1" in readme


def test_the_joints_dynamics_reach_the_loaded_model():
    """The joints' damping (URDF) and armature (legs.toml) are the parameter table's."""
    from gripwalk.model.robot import load_robot

    joints = _generator().PARAMETERS["joints"]
    robot = load_robot()
    np.testing.assert_allclose(robot.model.damping[robot.joint_v_index], joints["damping"])
    np.testing.assert_allclose(robot.model.armature[robot.joint_v_index], joints["armature"])
    np.testing.assert_array_equal(robot.model.damping[:6], 0.0)
    np.testing.assert_array_equal(robot.model.armature[:6], 0.0)


def _inertias(urdf: Path):
    for link in ET.parse(urdf).getroot().iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        i = inertial.find("inertia").attrib
        matrix = np.array(
            [
                [float(i["ixx"]), float(i["ixy"]), float(i["ixz"])],
                [float(i["ixy"]), float(i["iyy"]), float(i["iyz"])],
                [float(i["ixz"]), float(i["iyz"]), float(i["izz"])],
            ]
        )
        yield link.get("name"), float(inertial.find("mass").get("value")), matrix


def test_every_inertia_is_physically_valid():
    count = 0
    for name, mass, inertia in _inertias(default_urdf_path()):
        count += 1
        assert mass > 0, f"{name}: mass {mass} must be positive"
        eigenvalues = np.linalg.eigvalsh(inertia)
        assert np.all(eigenvalues > 0), f"{name}: inertia not positive definite {eigenvalues}"
        a, b, c = eigenvalues
        assert a + b >= c and a + c >= b and b + c >= a, f"{name}: triangle inequality fails"
    assert count == 1 + 4 * 4  # base, 3 links and a gripper per leg


def test_generator_rejects_a_table_that_leaves_no_base_mass():
    generate = _generator()
    params = {**generate.PARAMETERS, "total_mass": 3.9 * generate.leg_mass()}
    assert generate.base_mass(params) < 0  # documents why the table must be consistent
    with pytest.raises(ValueError, match="base mass"):
        generate.urdf_text(params)
