"""The standalone HTML replay embeds each mesh file once (issue 36): Solo12's legs
share their STL files, Go1's four hips, calves and thighs their Collada files, and
Go1's page stays under 15 MB."""

from __future__ import annotations

import base64
import json
import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import umsgpack

from gripwalk.model.legs import solo12_urdf_path
from gripwalk.model.robot import load_robot
from gripwalk.viz import meshcat_viewer as mv
from gripwalk.viz.meshes import MESH_SUFFIXES, replay_mesh

GO1_LEGS = """\
ik = "numeric"
[stance]
base_height = 0.27
foot_offsets = [[0.1881, 0.12675], [-0.1881, 0.12675], [-0.1881, -0.12675], [0.1881, -0.12675]]
""" + "".join(
    f"""
[[leg]]
joints = ["{leg}_hip_joint", "{leg}_thigh_joint", "{leg}_calf_joint"]
gripper = "{leg}_foot"
seed = [0.0, 0.8, -1.6]
"""
    for leg in ("FL", "RL", "RR", "FR")
)


def page_parts(page: str) -> tuple[list[dict], list]:
    """The page's shared meshes and its commands (base64 msgpack or shared objects)."""
    meshes = re.search(r"var gripwalkMeshes = (\[.*?\]);\n", page, re.S)
    commands = re.search(r"var gripwalkCommands = (\[.*?\]);\n", page, re.S)
    assert meshes and commands, "the page has no mesh table or no commands"
    return json.loads(meshes.group(1)), json.loads(commands.group(1))


def check_each_mesh_once(viewer: mv.Viewer) -> tuple[int, str]:
    """Every mesh visual is drawn from the page's mesh table, each file in it once;
    no command carries a mesh file. Returns the number of mesh visuals and the page."""
    page = viewer.static_html()
    meshes, commands = page_parts(page)
    files = [
        obj.meshPath
        for obj in viewer.visual_model.geometryObjects
        if Path(obj.meshPath).suffix.lower() in MESH_SUFFIXES
    ]
    shared = [c for c in commands if isinstance(c, dict)]
    assert len(shared) == len(files)  # every mesh visual, from the table
    assert len(meshes) == len(set(files)) < len(files)  # each file once, some shown twice
    uses = Counter(c["mesh"] for c in shared)
    by_file = Counter(files)
    assert sorted(uses.values()) == sorted(by_file.values())
    for c in commands:
        if isinstance(c, str):
            command = umsgpack.unpackb(base64.b64decode(c))
            assert "_meshfile" not in json.dumps(command, default=str)[:100_000]
    return len(files), page


def test_solo12s_replay_embeds_each_mesh_file_once():
    viewer = mv.Viewer(load_robot(robot="solo12"), server=False)
    count, page = check_each_mesh_once(viewer)
    assert count >= 13
    old = sum(len(n.object) for n in viewer.record._nodes.values() if n.shared)
    assert len(page) < 0.5 * (old * 4 / 3)  # the files base64'd once per visual before


def test_a_replay_mesh_has_the_files_triangles():
    """The same triangles as the file (positions as three.js loads them, float32)."""
    import trimesh

    stl = next(solo12_urdf_path().parent.parent.glob("meshes/stl/with_foot/solo_foot.stl"))
    mesh = replay_mesh(stl)
    original = trimesh.load(str(stl), process=False)
    assert mesh.triangles == len(original.faces)
    ours = np.sort(np.sort(mesh.positions[mesh.indices].reshape(-1, 9), axis=1), axis=0)
    theirs = original.vertices.astype(np.float32)[original.faces].reshape(-1, 9)
    np.testing.assert_array_equal(ours, np.sort(np.sort(theirs, axis=1), axis=0))
    assert mesh.normals is None  # faceted: three.js makes the normals
    assert mesh.indices.dtype == np.uint16


@pytest.mark.slow
def test_go1s_replay_embeds_each_mesh_once_and_is_under_15_mb(tmp_path):
    import example_robot_data as erd

    sub = "go1_description/urdf/go1.urdf"
    urdf = Path(erd.getModelPath(sub)) / sub
    legs = tmp_path / "go1.legs.toml"
    legs.write_text(GO1_LEGS)
    with pytest.warns(UserWarning, match="Coulomb friction"):
        robot = load_robot(urdf, legs)
    viewer = mv.Viewer(robot, server=False)
    count, page = check_each_mesh_once(viewer)
    assert count == 21
    size = len(page.encode("utf-8"))
    assert size < 12_000_000, f"{size} bytes without terrain and animation"  # 84 MB before
