"""A robot's mesh files as compact geometry for the standalone HTML replay.

meshcat embeds a mesh file in the scene once per object that shows it (Go1's
four hips carry ``hip.dae`` four times) and as the file's own text (a Collada
file is XML: its 28 MB trunk is 351,394 triangles). The standalone page
(:meth:`gripwalk.viz.scene.SceneRecord.static_html`) instead embeds each file's
geometry once, as binary arrays that its objects reference: the triangles'
corners with shared positions (float32, as three.js loads them from the file)
and 16- or 32-bit indices. Nothing is simplified. A mesh whose normals are its
faces' own (Go1's, Solo12's: the file's faceted normals of a fine tessellation)
stores no normals: its vertices are split where faces meet at more than
:data:`CREASE_DEGREES` and the page's three.js computes the normals from the faces
around each vertex (flat-shading by screen derivatives instead bands the small
facets of Go1's hip motors); a mesh with smooth normals keeps them, as 8-bit unit
vectors. The colours are the ones meshcat's Collada loader takes from the file
(its ``<lambert>``/``<phong>`` effect's diffuse colour; white Phong without one);
STL and OBJ meshes keep the URDF's material, as in the live viewer. Rendered in
Chromium, Go1's replay differs from meshcat's own page in 338 of 750,000 pixels
(edges' anti-aliasing, at most 39 of 255).

Simplification was measured and left out: quadric decimation (fast-simplification,
trimesh's backend) of Go1's trunk to half its triangles moves the surface by up
to 1.2 mm, a visible change at the replay's zoom, and the page is within its size
without it.
"""

from __future__ import annotations

import base64
import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["MESH_SUFFIXES", "ReplayMesh", "replay_mesh"]

#: Mesh files meshcat loads, and so the replay shares.
MESH_SUFFIXES = (".dae", ".stl", ".obj")
#: A mesh is flat-shaded when this share of its corners have normals within
#: :data:`FLAT_DEGREES` of their face's normal.
FLAT_SHARE = 0.98
FLAT_DEGREES = 1.0
#: Such a mesh's vertices are split where its faces meet at more than this angle, and
#: the page's three.js computes its normals from the faces around each vertex.
CREASE_DEGREES = 30.0

_COLLADA = "{http://www.collada.org/2005/11/COLLADASchema}"


@dataclass(frozen=True)
class ReplayMesh:
    """One mesh file's geometry, as the standalone page embeds it.

    Attributes:
        source: the file.
        positions: (V, 3) float32 vertex positions in the file's frame [file units].
        indices: (F, 3) uint16 or uint32 triangle corners.
        normals: (V, 3) int8 unit normals x 127, or None when flat-shaded.
        colors: (V, 3) uint8 vertex colours (a file of several coloured parts), or None.
        material: the three.js material of a Collada file (its effect), without uuid;
            None for STL and OBJ (the URDF's material is kept).
    """

    source: Path
    positions: np.ndarray
    indices: np.ndarray
    normals: np.ndarray | None
    colors: np.ndarray | None
    material: dict | None

    @property
    def flat(self) -> bool:
        """Whether no normals are stored (the page's three.js computes them)."""
        return self.normals is None

    @property
    def triangles(self) -> int:
        """The number of triangles."""
        return int(self.indices.shape[0])

    def payload(self) -> dict:
        """The arrays as the page's script reads them (base64 of little-endian bytes)."""

        def encode(array: np.ndarray) -> str:
            little = np.ascontiguousarray(array, dtype=array.dtype.newbyteorder("<"))
            return base64.b64encode(little.tobytes()).decode("ascii")

        out = {
            "position": encode(self.positions),
            "index": encode(self.indices),
            "indexType": "Uint16Array" if self.indices.dtype == np.uint16 else "Uint32Array",
        }
        if self.normals is not None:
            out["normal"] = encode(self.normals)
        if self.colors is not None:
            out["color"] = encode(self.colors)
        return out


@functools.lru_cache(maxsize=64)
def _cached(path: str, mtime_ns: int, size: int) -> ReplayMesh:
    return _load(Path(path))


def replay_mesh(path: str | Path) -> ReplayMesh:
    """The :class:`ReplayMesh` of a mesh file (read once per file and version)."""
    source = Path(path).resolve()
    stat = source.stat()
    return _cached(str(source), stat.st_mtime_ns, stat.st_size)


def _load(source: Path) -> ReplayMesh:
    import trimesh

    scene = trimesh.load(str(source), force="scene", process=False)
    parts = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        mesh = scene.geometry[name]
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        parts.append((mesh, np.asarray(transform, dtype=float)))
    if not parts:
        raise ValueError(f"{source}: no triangles")
    corners, normals, colors = [], [], []
    for mesh, transform in parts:
        vertices = trimesh.transform_points(mesh.vertices, transform)
        corners.append(vertices[mesh.faces].reshape(-1, 3))
        rotation = transform[:3, :3]
        if source.suffix.lower() == ".stl":  # three.js's STL loader: the faces' normals
            face_normals = np.asarray(mesh.face_normals) @ rotation.T
            normals.append(np.repeat(face_normals, 3, axis=0))
        else:  # the file's (Collada, OBJ) or, without, trimesh's
            vertex_normals = np.asarray(mesh.vertex_normals) @ rotation.T
            normals.append(vertex_normals[mesh.faces].reshape(-1, 3))
        colors.append(np.repeat(_part_color(mesh)[None], 3 * len(mesh.faces), axis=0))
    corner = np.vstack(corners)
    corner_normal = np.vstack(normals)
    corner_normal /= np.maximum(np.linalg.norm(corner_normal, axis=1, keepdims=True), 1e-12)
    corner_color = np.vstack(colors)
    flat = source.suffix.lower() == ".stl" or _is_flat(corner, corner_normal)
    several_colors = bool(np.any(corner_color != corner_color[0]))
    key_parts = [corner.astype(np.float32).view(np.uint8).reshape(len(corner), -1)]
    quantised = np.round(corner_normal * 127.0).astype(np.int8)
    if not flat:
        key_parts.append(quantised.view(np.uint8))
    if several_colors:
        key_parts.append(corner_color)
    first, inverse = _unique_rows(np.hstack(key_parts))
    positions = corner[first].astype(np.float32)
    faces = inverse.reshape(-1, 3)
    smooth = flat and not several_colors
    if smooth:  # split at the creases; the page's three.js makes the normals
        creased = trimesh.graph.smooth_shade(
            trimesh.Trimesh(positions.astype(float), faces, process=False),
            angle=math.radians(CREASE_DEGREES),
            facet_minarea=None,
        )
        positions = np.asarray(creased.vertices).astype(np.float32)
        faces = np.asarray(creased.faces)
    index_type = np.uint16 if len(positions) < 2**16 else np.uint32
    material = _collada_material(source) if source.suffix.lower() == ".dae" else None
    if material is not None and several_colors:
        material = {**material, "color": 0xFFFFFF, "vertexColors": True}
    return ReplayMesh(
        source=source,
        positions=positions,
        indices=faces.astype(index_type),
        normals=None if flat else quantised[first],
        colors=corner_color[first] if several_colors else None,
        material=None if material is None else {**material, "flatShading": flat and not smooth},
    )


def _unique_rows(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first row of each distinct row of a (N, bytes) uint8 array, in order of
    first appearance, and each row's distinct row."""
    width = -(-key.shape[1] // 8) * 8
    padded = np.zeros((key.shape[0], width), dtype=np.uint8)
    padded[:, : key.shape[1]] = key
    words = padded.view(np.uint64)
    order = np.lexsort(words.T[::-1])
    ordered = words[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    group = np.cumsum(new) - 1
    starts = order[new]  # a row of each group (lexsort is stable: its first)
    rank = np.argsort(starts, kind="stable")  # groups in order of first appearance
    renumber = np.empty_like(rank)
    renumber[rank] = np.arange(len(rank))
    inverse = np.empty(len(order), dtype=np.int64)
    inverse[order] = renumber[group]
    return starts[rank], inverse


def _is_flat(corner: np.ndarray, corner_normal: np.ndarray) -> bool:
    """Whether the corners' normals are their faces' own (within FLAT_DEGREES)."""
    triangles = corner.reshape(-1, 3, 3)
    face = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(face, axis=1, keepdims=True)
    face = np.divide(face, length, out=np.zeros_like(face), where=length > 0)
    cosine = np.einsum("fkc,fc->fk", corner_normal.reshape(-1, 3, 3), face)
    return float(np.mean(cosine > math.cos(math.radians(FLAT_DEGREES)))) >= FLAT_SHARE


def _part_color(mesh) -> np.ndarray:
    """A part's colour (RGB uint8): its material's main colour, else white."""
    material = getattr(mesh.visual, "material", None)
    color = getattr(material, "main_color", None)
    if color is None:
        return np.array([255, 255, 255], dtype=np.uint8)
    return np.asarray(color, dtype=np.uint8)[:3]


def _collada_material(source: Path) -> dict:
    """The three.js material meshcat's Collada loader makes of a file's first effect:
    MeshLambertMaterial for ``<lambert>``, MeshPhongMaterial for ``<phong>`` and
    ``<blinn>`` (diffuse, emission, specular, shininess), a white MeshPhongMaterial for
    a file without an effect."""
    text = source.read_text(encoding="utf-8", errors="replace")
    start, end = text.find("<library_effects"), text.find("</library_effects>")
    effect = None
    if 0 <= start < end:  # only this part is parsed: the geometry can be tens of MB
        section = text[start : end + len("</library_effects>")]
        if "xmlns" not in section[: section.find(">")]:
            section = section.replace(
                "<library_effects", f'<library_effects xmlns="{_COLLADA[1:-1]}"', 1
            )
        for element in ET.fromstring(section).iter():
            if element.tag.removeprefix(_COLLADA) in ("lambert", "phong", "blinn"):
                effect = element
                break
    if effect is None:
        return {"type": "MeshPhongMaterial", "color": 0xFFFFFF}
    kind = effect.tag.removeprefix(_COLLADA)
    out: dict = {"type": "MeshLambertMaterial" if kind == "lambert" else "MeshPhongMaterial"}
    for name, key in (("diffuse", "color"), ("emission", "emissive"), ("specular", "specular")):
        color = effect.find(f"{_COLLADA}{name}/{_COLLADA}color")
        if color is not None and color.text:
            rgb = [float(c) for c in color.text.split()[:3]]
            if kind == "lambert" and key == "specular":
                continue
            out[key] = _hex(rgb)
    shininess = effect.find(f"{_COLLADA}shininess/{_COLLADA}float")
    if kind != "lambert" and shininess is not None and shininess.text:
        out["shininess"] = float(shininess.text)
    out.setdefault("color", 0xFFFFFF)
    return out


def _hex(rgb) -> int:
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb)
    return (r << 16) + (g << 8) + b
