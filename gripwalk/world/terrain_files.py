"""Terrain from files: height maps, point clouds and triangle meshes, into one :class:`Terrain`.

:func:`load_terrain` (also ``gripwalk.load_terrain``) reads a file by its suffix and
returns the same :class:`~gripwalk.world.terrain.Terrain` every part of gripwalk uses (a
height field ``z = h(x, y)`` on a regular grid, its bicubic spline, and a ``holes``
mask of the nodes with no measured ground):

**Height maps** (the node heights given directly):

- ``.npy``: a 2-D array ``heights[i, j]`` [m] at ``x = x0 + i dx``, ``y = y0 + j dy``
  (the layout of :attr:`Terrain.heights`, so ``numpy.save(f, terrain.heights)``
  reads back). It stores no spacing: give ``cell_size``.
- ``.npz``: the key ``heights`` (as above) and, optionally, ``cell_size`` (one number
  or ``(dx, dy)`` [m]), ``origin`` (``(x0, y0)`` [m], the position of node ``[0, 0]``)
  and ``holes`` (booleans of the heights' shape: cells with no measurement). The
  arguments override the stored keys.
- ``.csv`` / ``.txt``: the same 2-D grid as text (``numpy.loadtxt``, commas or
  whitespace, ``#`` comments), row ``i`` along x; give ``cell_size``.
- ``.tif`` / ``.tiff``: a GeoTIFF digital elevation model, read with **tifffile**
  (the optional extra ``gripwalk[terrain]``). tifffile is a small pure-Python reader
  with NumPy as its only dependency, kept up by one of NumPy's long-time maintainers,
  and it gives the GeoTIFF tags (pixel scale, tie point, no-data value) that a local
  height map needs; rasterio would bring GDAL (tens of MB) for reprojections that a
  site patch in a metric frame does not need. The raster's rows run north to south
  (y down), its columns along x; the model pixel scale is the cell size, the tie
  point the origin (pixel centres are the nodes, for ``PixelIsArea`` and
  ``PixelIsPoint`` alike), and no-data cells are holes. A raster in geographic
  degrees is refused: reproject it to a metric frame first (e.g. ``gdalwarp``).

Without ``origin`` in the file or the arguments, a height map is centred at
``(0.1, 0)`` m like :meth:`Terrain.fractal`, so that the walk (which starts at the
world origin) lies on it.

**Point clouds** (``.ply`` without faces, ``.pcd``, ``.xyz``): the points, in metres,
keep their coordinates (rotated first so that ``down`` points along -z). They are
gridded on square cells of ``cell_size`` (default: twice the mean point spacing
``sqrt(area / points)``, so that about 4 points fall in a cell and a scattered cloud
leaves few empty ones): a node's height is the linear interpolation of the points'
Delaunay triangulation in the x-y plane (scipy's ``griddata``), so the terrain
passes through the points to within the interpolation error; a node whose cell (the
square of side ``cell_size`` centred on it) holds no point is a **hole**,
and its height is interpolated across the hole from the points around it (the
nearest point's height outside their convex hull). Readers: ``.ply`` through
trimesh (already a dependency, through yourdfpy; it reads binary and ASCII PLY,
point clouds and meshes alike), ``.xyz`` (text, ``x y z`` per line, more columns
ignored) through ``numpy.loadtxt``, and ``.pcd`` (PCL's format: ``ascii``,
``binary`` and ``binary_compressed`` data, fields ``x y z``) through a small reader
here: the PCD readers on PyPI are either open3d (hundreds of MB) or little kept.
Points with a non-finite coordinate (the "no return" of an organised PCD) are
dropped.

**Triangle meshes** (``.obj``, ``.stl``, ``.ply`` with faces, ``.off``, ``.glb``),
read with trimesh: rotated so that ``down`` points along -z, then sampled by casting
one ray per node along -z, the local gravity direction, from above the mesh on a grid
of ``cell_size`` (default: the mean edge length): a node's height is the first (the
highest) surface the ray meets; a ray that meets nothing is a hole, its height
interpolated as for a cloud.

Grids have at most :data:`MAX_NODES` nodes per axis and at least 4. Every bad file
raises a one-line :class:`~gripwalk.errors.ConfigurationError` that names the file
and what is wrong: missing, empty, unreadable, of an unknown format, with non-finite
heights, too few nodes.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gripwalk.errors import ConfigurationError, TerrainFileError, short_reason
from gripwalk.world.pcd import read_pcd
from gripwalk.world.terrain import Terrain

__all__ = [
    "HEIGHT_MAPS",
    "MAX_NODES",
    "MESHES",
    "POINT_CLOUDS",
    "load_terrain",
    "read_points",
]

#: Height map suffixes.
HEIGHT_MAPS = (".npy", ".npz", ".csv", ".txt", ".tif", ".tiff")
#: Point cloud suffixes (a ``.ply`` with faces is a mesh).
POINT_CLOUDS = (".ply", ".pcd", ".xyz")
#: Triangle mesh suffixes.
MESHES = (".obj", ".stl", ".ply", ".off", ".glb")
#: Most grid nodes per axis of a terrain read from a file (a finer grid asks for a
#: larger ``cell_size``).
MAX_NODES = 1024
#: Where a height map without a stored origin is centred [m] (the fractal's centre).
DEFAULT_CENTER = (0.1, 0.0)

_EXTRA = "pip install 'gripwalk[terrain]' (or pip install tifffile)"
_EXTRA_MESH = "pip install 'gripwalk[terrain]' (or pip install rtree)"


def _fail(message: str) -> None:
    raise TerrainFileError(message)


def load_terrain(
    path: str | os.PathLike,
    *,
    cell_size: float | Sequence[float] | None = None,
    origin: Sequence[float] | None = None,
    down: Sequence[float] = (0.0, 0.0, -1.0),
) -> Terrain:
    """Read a terrain from a height map, point cloud or mesh file (module docstring).

    Args:
        path: the file; its suffix says the format (:data:`HEIGHT_MAPS`,
            :data:`POINT_CLOUDS`, :data:`MESHES`).
        cell_size: grid spacing [m], > 0: one number, or ``(dx, dy)`` for a height
            map. Height maps: the spacing of their nodes (required for ``.npy`` and
            text, else the file's); clouds and meshes: the grid they are sampled on
            (default: the mean point spacing, the mean edge length).
        origin: ``(x0, y0)`` [m], the position of a height map's node ``[0, 0]``
            (default: the file's, else the map centred at (0.1, 0) m); not for clouds
            and meshes, which keep their coordinates.
        down: the gravity direction in the file's frame for clouds and meshes (three
            numbers, any length > 0): the data are rotated (the smallest rotation) so
            that it points along -z before they are gridded or ray cast.

    Returns:
        The terrain, its :attr:`~gripwalk.world.terrain.Terrain.holes` marked.

    Raises:
        ConfigurationError: one line naming the file and what is wrong with it.
    """
    file = Path(path)
    try:
        return _load(file, cell_size, origin, down)
    except TerrainFileError as exc:
        raise ConfigurationError(f"terrain file {file}: {exc}") from None
    except ConfigurationError as exc:  # a rule of Terrain, broken by the file's content
        raise ConfigurationError(f"terrain file {file}: {exc}") from None


def _load(file: Path, cell_size, origin, down) -> Terrain:
    suffix = file.suffix.lower()
    known = sorted(set(HEIGHT_MAPS + POINT_CLOUDS + MESHES))
    if suffix not in known:
        _fail(f"unknown format {suffix or '(no suffix)'!r}; known: {', '.join(known)}")
    if not file.exists():
        _fail("no such file")
    if file.is_dir():
        _fail("is a folder, not a file")
    if file.stat().st_size == 0:
        _fail("is empty")
    cells = _cells(cell_size)
    if suffix in HEIGHT_MAPS:
        return _height_map(file, suffix, cells, origin)
    if origin is not None:
        _fail("origin is for height maps; a point cloud or a mesh keeps its coordinates")
    rotation = _rotation_to_down(down)
    if suffix in (".pcd", ".xyz"):
        return _from_points(read_points(file) @ rotation.T, cells)
    return _from_trimesh(file, rotation, cells)


def _cells(cell_size) -> tuple[float, float] | None:
    if cell_size is None:
        return None
    values = np.atleast_1d(np.asarray(cell_size, dtype=float)) if _numbers(cell_size) else None
    ok = values is not None and values.size in (1, 2) and np.all(np.isfinite(values))
    if not ok or np.any(values <= 0):
        raise ConfigurationError(
            f"cell_size must be a finite number > 0 [m] or two of them, got {cell_size!r}"
        )
    return (float(values[0]), float(values[-1]))


def _numbers(value) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _rotation_to_down(down) -> NDArray[np.float64]:
    """The smallest rotation that takes ``down`` to (0, 0, -1) (a matrix acting on
    column vectors)."""
    d = np.asarray(down, dtype=float) if _numbers(down) else np.zeros(0)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
        raise ConfigurationError(f"down must be three finite numbers, not all 0, got {down!r}")
    a, b = d / np.linalg.norm(d), np.array([0.0, 0.0, -1.0])
    axis, cos = np.cross(a, b), float(a @ b)
    if np.linalg.norm(axis) < 1e-12:
        return np.eye(3) if cos > 0 else np.diag([1.0, -1.0, -1.0])  # half a turn about x
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + cos)


# ------------------------------------------------------------------- height maps
def _height_map(file: Path, suffix: str, cells, origin) -> Terrain:
    stored_cells = stored_origin = holes = None
    if suffix == ".npy":
        heights = _read_numpy(file, "a .npy array")
    elif suffix == ".npz":
        with _read_numpy(file, "a .npz archive") as archive:
            if "heights" not in archive.files:
                _fail(f"has no key 'heights' (its keys: {', '.join(archive.files) or 'none'})")
            heights = archive["heights"]
            stored_cells = archive["cell_size"] if "cell_size" in archive.files else None
            stored_origin = archive["origin"] if "origin" in archive.files else None
            holes = archive["holes"] if "holes" in archive.files else None
        if stored_cells is not None:
            try:
                stored_cells = _cells(stored_cells.tolist())
            except ConfigurationError:
                _fail(f"key 'cell_size' must be one or two numbers > 0 [m], got {stored_cells}")
    elif suffix in (".csv", ".txt"):
        heights = _read_text_grid(file)
    else:
        heights, stored_cells, stored_origin, holes = _read_geotiff(file)
    heights = _check_heights(heights)
    if holes is not None:
        holes = np.asarray(holes)
        if holes.shape != heights.shape or holes.dtype != np.bool_:
            _fail(f"key 'holes' must be booleans of the heights' shape {heights.shape}")
    cells = cells or stored_cells
    if cells is None:
        _fail(
            f"a {suffix} height map stores no cell size: give cell_size [m] (a scenario's "
            "terrain_cell, --terrain-cell)"
        )
    nx, ny = heights.shape
    if origin is None and stored_origin is not None:
        origin = np.asarray(stored_origin, dtype=float).ravel().tolist()
    if origin is None:
        origin = [
            DEFAULT_CENTER[0] - 0.5 * (nx - 1) * cells[0],
            DEFAULT_CENTER[1] - 0.5 * (ny - 1) * cells[1],
        ]
    start = np.asarray(origin, dtype=float) if _numbers(origin) else np.zeros(0)
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        _fail(f"origin must be two finite numbers (x0, y0) [m], got {origin!r}")
    x = start[0] + cells[0] * np.arange(nx)
    y = start[1] + cells[1] * np.arange(ny)
    if holes is not None and holes.any():
        heights = _fill_holes(x, y, heights, holes)
    return Terrain(x, y, heights, holes=holes)


def _read_numpy(file: Path, what: str):
    try:
        return np.load(file, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        _fail(f"not {what} ({short_reason(exc)})")


def _read_text_grid(file: Path) -> NDArray:
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        _fail(f"cannot be read as text ({short_reason(exc)})")
    try:
        return np.loadtxt(io.StringIO(text.replace(",", " ")), ndmin=2, comments="#")
    except ValueError as exc:
        _fail(f"not a grid of numbers ({short_reason(exc)})")


def _check_heights(heights) -> NDArray[np.float64]:
    array = np.asarray(heights)
    if array.dtype.kind not in "biuf":
        _fail(f"heights must be numbers, got an array of {array.dtype}")
    array = array.astype(float)
    if array.ndim != 2:
        _fail(f"heights must be a 2-D grid, got shape {array.shape}")
    if array.size == 0:
        _fail(f"has no heights (shape {array.shape})")
    if min(array.shape) < 4:
        _fail(f"a {array.shape[0]} x {array.shape[1]} grid: a terrain needs >= 4 nodes per axis")
    if max(array.shape) > MAX_NODES:
        _fail(f"a {array.shape[0]} x {array.shape[1]} grid: at most {MAX_NODES} nodes per axis")
    bad = ~np.isfinite(array)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        _fail(
            f"{int(bad.sum())} heights are not finite (NaN or inf), the first at [{i}, {j}]; "
            "mark missing cells in an .npz key 'holes' (or a GeoTIFF no-data value) instead"
        )
    return array


def _read_geotiff(file: Path):
    try:
        import tifffile
    except ImportError:
        _fail(f"reading a GeoTIFF needs the optional package tifffile: {_EXTRA}")
    try:
        with tifffile.TiffFile(file) as tif:
            page = tif.pages[0]
            raster = page.asarray()
            tags = {tag.code: tag.value for tag in page.tags.values()}
    except Exception as exc:  # tifffile raises several kinds on a file that is no TIFF
        _fail(f"not a TIFF file ({short_reason(exc)})")
    if raster.ndim == 3 and 1 in (raster.shape[0], raster.shape[-1]):
        raster = raster.reshape(raster.shape[1:] if raster.shape[0] == 1 else raster.shape[:2])
    if raster.ndim != 2:
        _fail(f"a GeoTIFF height map must have one band, got shape {raster.shape}")
    if 34264 in tags:
        _fail("has a model transformation (a rotated raster): resample it to a north-up grid")
    keys = np.asarray(tags.get(34735, ()), dtype=int)
    geokeys = {int(k): int(v) for k, _, _, v in keys[4:].reshape(-1, 4)} if keys.size else {}
    if geokeys.get(1024) == 2:  # GTModelTypeGeoKey: geographic (degrees)
        _fail("is in geographic degrees: reproject it to a metric frame (e.g. gdalwarp)")
    if 33550 not in tags or 33922 not in tags:
        _fail("has no GeoTIFF pixel scale and tie point (not georeferenced)")
    sx, sy = (float(v) for v in tags[33550][:2])
    i, j, _, x_tie, y_tie, _ = (float(v) for v in tags[33922][:6])
    half = 0.5 if geokeys.get(1025, 1) == 1 else 0.0  # PixelIsArea: ties a pixel's corner
    z = raster.astype(float)
    holes = None
    if 42113 in tags:  # GDAL_NODATA, as text
        try:
            nodata = float(str(tags[42113]).strip("\x00 "))
        except ValueError:
            nodata = None
        if nodata is not None:
            holes = np.isnan(z) if math.isnan(nodata) else z == nodata
            z[holes] = 0.0
    # raster row r (north first), column c -> node (c, rows - 1 - r)
    rows = z.shape[0]
    origin = (x_tie + (half - i) * sx, y_tie - (rows - 1 + half - j) * sy)
    return _north_up(z), (sx, sy), origin, _north_up(holes)


def _north_up(raster):
    """A raster (rows north to south, columns along x) as nodes ``[i along x, j along y]``."""
    return None if raster is None else raster[::-1].T.copy()


def _fill_holes(x, y, heights, holes) -> NDArray[np.float64]:
    """Heights of the hole nodes, interpolated linearly from the other nodes (the
    nearest one's outside their convex hull)."""
    known = ~holes
    if not known.any():
        _fail("every cell is a hole: no ground")
    gx, gy = np.meshgrid(x, y, indexing="ij")
    return _interpolate(
        np.column_stack([gx[known], gy[known]]), heights[known], gx, gy, heights, holes
    )


def _interpolate(points, values, gx, gy, out=None, where=None) -> NDArray[np.float64]:
    from scipy.interpolate import griddata
    from scipy.spatial import QhullError

    out = np.zeros(gx.shape) if out is None else np.array(out, dtype=float)
    where = np.ones(gx.shape, dtype=bool) if where is None else where
    targets = np.column_stack([gx[where], gy[where]])
    try:
        z = griddata(points, values, targets, method="linear")
    except (QhullError, ValueError):  # collinear: no triangle to interpolate in
        z = np.full(len(targets), np.nan)
    outside = np.isnan(z)
    if outside.any():
        z[outside] = griddata(points, values, targets[outside], method="nearest")
    out[where] = z
    return out


# ------------------------------------------------------------------ point clouds
def read_points(path: str | os.PathLike) -> NDArray[np.float64]:
    """The points ``(n, 3)`` [m] of a ``.xyz``, ``.pcd`` or ``.ply`` point cloud file,
    non-finite ones dropped.

    Raises:
        ConfigurationError: one line naming the file and what is wrong.
    """
    file = Path(path)
    try:
        suffix = file.suffix.lower()
        if not file.exists():
            _fail("no such file")
        if suffix == ".xyz":
            points = _read_xyz(file)
        elif suffix == ".pcd":
            points = read_pcd(file)
        elif suffix == ".ply":
            points = np.asarray(_trimesh_load(file).vertices, dtype=float)
        else:
            _fail(f"not a point cloud format ({', '.join(POINT_CLOUDS)})")
        points = points[np.all(np.isfinite(points), axis=1)]
        if len(points) == 0:
            _fail("has no finite points")
        return points
    except TerrainFileError as exc:
        raise ConfigurationError(f"terrain file {file}: {exc}") from None


def _read_xyz(file: Path) -> NDArray[np.float64]:
    data = _read_text_grid(file)
    if data.shape[1] < 3:
        _fail(f"a .xyz file needs x y z columns, got {data.shape[1]}")
    return data[:, :3]


def _grid_axes(low: NDArray, high: NDArray, cells) -> tuple[NDArray, NDArray]:
    axes = []
    for lo, hi, cell in zip(low, high, cells, strict=True):
        count = int(math.floor((hi - lo) / cell + 1e-9)) + 1
        if count < 4:
            _fail(f"spans {hi - lo:.4g} m: fewer than 4 cells of {cell:g} m; give a smaller one")
        if count > MAX_NODES:
            _fail(
                f"spans {hi - lo:.4g} m: more than {MAX_NODES} cells of {cell:g} m per axis; "
                "give a larger cell_size"
            )
        axes.append(lo + cell * np.arange(count))
    return axes[0], axes[1]


def _default_cells(span: NDArray, per_area: float, what: str) -> tuple[float, float]:
    cell = max(per_area, float(span.max()) / (MAX_NODES - 1))
    if not cell > 0:
        _fail(f"its {what} span no area in the x-y plane")
    return (cell, cell)


def _from_points(points: NDArray, cells) -> Terrain:
    if len(points) < 3:
        _fail(f"has {len(points)} points: a terrain needs at least 3")
    low, high = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    span = high - low
    if cells is None:
        spacing = math.sqrt(span[0] * span[1] / len(points))
        cells = _default_cells(span, 2.0 * spacing, "points")
    x, y = _grid_axes(low, high, cells)
    ix = np.rint((points[:, 0] - x[0]) / cells[0]).astype(int)
    iy = np.rint((points[:, 1] - y[0]) / cells[1]).astype(int)
    inside = (ix >= 0) & (ix < x.size) & (iy >= 0) & (iy < y.size)
    counts = np.zeros((x.size, y.size), dtype=int)
    np.add.at(counts, (ix[inside], iy[inside]), 1)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    heights = _interpolate(points[:, :2], points[:, 2], gx, gy)
    return Terrain(x, y, heights, holes=counts == 0)


# ------------------------------------------------------------------------ meshes
def _trimesh_load(file: Path):
    import trimesh

    try:
        loaded = trimesh.load(file, process=False)
    except Exception as exc:  # trimesh raises many kinds on a malformed file
        _fail(f"cannot be read by trimesh ({short_reason(exc)})")
    if isinstance(loaded, trimesh.Scene):
        geometry = list(loaded.dump()) if loaded.geometry else []
        meshes = [g for g in geometry if isinstance(g, trimesh.Trimesh)]
        if meshes:
            return trimesh.util.concatenate(meshes)
        if geometry:
            return geometry[0]
        _fail("holds no geometry")
    return loaded


def _from_trimesh(file: Path, rotation: NDArray, cells) -> Terrain:
    import trimesh

    loaded = _trimesh_load(file)
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        points = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=float)
        if file.suffix.lower() != ".ply":
            _fail("has no triangles")
        points = points[np.all(np.isfinite(points), axis=1)]
        return _from_points(points @ rotation.T, cells)
    vertices = np.asarray(loaded.vertices, dtype=float) @ rotation.T
    if not np.all(np.isfinite(vertices)):
        _fail("has vertices that are not finite (NaN or inf)")
    mesh = trimesh.Trimesh(vertices=vertices, faces=loaded.faces, process=False)
    low, high = vertices[:, :2].min(axis=0), vertices[:, :2].max(axis=0)
    if cells is None:
        edges = mesh.edges_unique_length
        cells = _default_cells(high - low, float(edges.mean()) if edges.size else 0.0, "vertices")
    x, y = _grid_axes(low, high, cells)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    above = float(vertices[:, 2].max()) + 1.0 + 0.01 * float(np.ptp(vertices[:, 2]))
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, above)])
    directions = np.tile([0.0, 0.0, -1.0], (gx.size, 1))
    # trimesh's own numpy intersector (float64, the same on every machine; embree's,
    # where installed, is single precision)
    try:
        import rtree  # noqa: F401 - the triangles' search tree of trimesh's ray casting
    except ImportError:
        _fail(f"ray casting a mesh needs the optional package rtree: {_EXTRA_MESH}")
    caster = trimesh.ray.ray_triangle.RayMeshIntersector(mesh)
    hits, rays, _ = caster.intersects_location(origins, directions, multiple_hits=True)
    top = np.full(gx.size, -np.inf)
    np.maximum.at(top, rays, hits[:, 2])
    holes = ~np.isfinite(top).reshape(gx.shape)
    heights = np.where(holes, 0.0, top.reshape(gx.shape))
    if holes.all():
        _fail("no downward ray meets the mesh")
    if holes.any():
        heights = _fill_holes(x, y, heights, holes)
    return Terrain(x, y, heights, holes=holes)


def points_of(terrain: Terrain) -> NDArray[np.float64]:
    """The terrain's nodes as points ``(nx * ny, 3)`` [m], holes left out (e.g. to write
    a point cloud)."""
    gx, gy = np.meshgrid(terrain.x, terrain.y, indexing="ij")
    keep = ~terrain.holes
    return np.column_stack([gx[keep], gy[keep], terrain.heights[keep]])
