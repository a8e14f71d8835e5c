"""The meshcat viewer's standalone page and notebook cell: the legend, the HTML file
with the robot's meshes shared (:mod:`gripwalk.viz.meshes`), the server's scene and
the Jupyter cell.

:class:`ViewerPages` holds these methods of
:class:`~gripwalk.viz.meshcat_viewer.Viewer` (a base of it).
"""

from __future__ import annotations

import base64
import html
import warnings
from pathlib import Path

import umsgpack


class ViewerPages:
    """The pages' methods of :class:`~gripwalk.viz.meshcat_viewer.Viewer` (a base of it:
    they read its ``record``, ``vis``, visuals and run beside it)."""

    def legend(self) -> str:
        """What the colours and arrows mean."""
        return (
            f"{self.title}\n"
            f"grippers: green attached, yellow swing, red detached; "
            f"arrows: ground reaction force, {self.force_scale * 100:g} cm per N\n"
            "lines: planned swing paths (amber), planned base path (teal), "
            "actual base path (black); goal: purple flag\n"
            "support polygon of the grasping grippers: cyan; its weakest edge (thick) by "
            "the acceleration margin a: green a >= 1 m/s^2, yellow 0.5 to 1, "
            "orange 0 to 0.5, red a <= 0 (hidden with fewer than two grasping)\n"
            "graspable ground (if shown): green points, light (score 0) to deep (score 1)"
            + (
                ""
                if self._ghost is None
                else f"\nbeside (translucent blue robot, its swings and base path in blue): "
                f"{self._ghost.label}"
            )
        )

    def static_html(self) -> str:
        """The scene (and animation, if set) as one standalone HTML page (no server
        needed), each of the robot's mesh files embedded once
        (:meth:`share_meshes`)."""
        self.share_meshes()
        return self.record.static_html(title=self.title, legend=self.legend())

    def share_meshes(self) -> int:
        """Let the standalone page draw the robot's mesh visuals from shared meshes
        (:mod:`gripwalk.viz.meshes`: each file's geometry once, compact); the live
        server keeps meshcat's own objects. A file that cannot be read so stays as
        meshcat embeds it.

        Returns:
            the number of visuals drawn from shared meshes.
        """
        from gripwalk.viz.meshes import MESH_SUFFIXES, replay_mesh

        shared = 0
        objects = list(self.visual_model.geometryObjects)
        pairs = list(zip(objects, self._visual_paths, strict=True))
        if self._ghost is not None:  # (its own copy of the visuals)
            pairs += list(zip(objects, self._ghost.paths, strict=True))
        for obj, path in pairs:
            full = self.vis[path].path.lower()
            if full in self._shared or not obj.meshPath:
                shared += full in self._shared
                continue
            if Path(obj.meshPath).suffix.lower() not in MESH_SUFFIXES:
                continue
            node = self.record._nodes.get(tuple(p for p in full.split("/") if p))
            if node is None or node.object is None:
                continue
            try:
                mesh = replay_mesh(obj.meshPath)
            except Exception as exc:  # noqa: BLE001 - any reader's failure: keep meshcat's
                warnings.warn(
                    f"{obj.meshPath}: embedded as it is in the HTML page ({exc})", stacklevel=2
                )
                continue
            command = _shared_mesh_command(umsgpack.unpackb(node.object), mesh)
            if command is None:
                continue
            self.record.share_mesh(full, mesh, command)
            self._shared.add(full)
            shared += 1
        return shared

    def export_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to a file."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(self.static_html(), encoding="utf-8")
        return target

    def server_object_paths(self) -> list[str]:
        """The object paths of the scene the server holds (it is asked, not the record)."""
        import re

        page = self._window.get_scene()
        paths = []
        for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page):
            command = umsgpack.unpackb(base64.b64decode(blob))
            if command.get("type") == "set_object":
                paths.append(command["path"])
        return paths

    def jupyter_cell(self, height: int = 420):
        """Show the viewer in a notebook cell: the live page when there is a server,
        else the standalone scene (``IPython.display.HTML``)."""
        from IPython.display import HTML

        if self.url is not None:
            return self.vis.jupyter_cell(height=height)
        srcdoc = html.escape(self.static_html(), quote=True)
        return HTML(
            f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
            f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none">'
            "</iframe></div>"
        )

    def _repr_html_(self) -> str:
        return self.jupyter_cell().data


def _shared_mesh_command(command: dict, mesh) -> dict | None:
    """The ``set_object`` of a mesh visual with its geometry left to the page (a
    :class:`~gripwalk.viz.meshes.ReplayMesh`): a Collada object (``_meshfile_object``)
    becomes a plain mesh with the file's material (as meshcat's Collada loader makes
    it); an STL or OBJ geometry (``_meshfile_geometry``) keeps the object's material.
    None for any other object."""
    import uuid

    scene = command.get("object", {})
    obj = scene.get("object", {})
    if obj.get("type") == "_meshfile_object" and mesh.material is not None:
        material = {"uuid": str(uuid.uuid1()), **mesh.material}
        geometry = str(uuid.uuid1())
        body = {"uuid": obj.get("uuid", str(uuid.uuid1())), "type": "Mesh"}
        body.update(geometry=geometry, material=material["uuid"])
        if "matrix" in obj:
            body["matrix"] = [float(x) for x in obj["matrix"]]
        return {
            "type": "set_object",
            "path": command["path"],
            "object": {
                "metadata": {"version": 4.5, "type": "Object"},
                "geometries": [],
                "materials": [material],
                "object": body,
            },
        }
    geometries = scene.get("geometries", [])
    if (
        obj.get("type") == "Mesh"
        and len(geometries) == 1
        and geometries[0].get("type") in ("_meshfile", "_meshfile_geometry")
        and obj.get("geometry") == geometries[0].get("uuid")
    ):
        materials = list(scene.get("materials", []))
        body = dict(obj)
        if "matrix" in body:
            body["matrix"] = [float(x) for x in body["matrix"]]
        return {
            "type": "set_object",
            "path": command["path"],
            "object": {**scene, "geometries": [], "materials": materials, "object": body},
        }
    return None
