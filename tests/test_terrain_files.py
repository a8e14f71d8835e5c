"""Tests of gripwalk.world.terrain_files: each format in, holes, bad files, scenario and CLI."""

from __future__ import annotations

import math
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from commandline import run_cli

from gripwalk.engine.assembly import build_world, make_terrain
from gripwalk.errors import ConfigurationError
from gripwalk.scenario import Scenario
from gripwalk.world.terrain import Terrain
from gripwalk.world.terrain_files import load_terrain, read_points

SAMPLES = Path(__file__).parent / "data" / "terrain"
CELL = 0.01


def smooth(x, y):
    """A smooth test ground [m] (centimetre bumps over decimetres)."""
    return 0.01 * np.sin(6.0 * x) * np.cos(5.0 * y) + 0.05 * x


def grid(cell: float = CELL, x0: float = -0.3, y0: float = -0.25, shape=(60, 50)):
    x = x0 + cell * np.arange(shape[0])
    y = y0 + cell * np.arange(shape[1])
    gx, gy = np.meshgrid(x, y, indexing="ij")
    return x, y, smooth(gx, gy)


def cloud(seed: int = 0, holes=(((0.1, 0.0), 0.04),)) -> np.ndarray:
    """A jittered 10 mm grid of points on :func:`smooth`, without those in the holes."""
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.arange(-0.3, 0.3001, CELL), np.arange(-0.25, 0.2501, CELL))
    x = np.clip(gx.ravel() + rng.uniform(-0.003, 0.003, gx.size), -0.3, 0.3)
    y = np.clip(gy.ravel() + rng.uniform(-0.003, 0.003, gy.size), -0.25, 0.25)
    keep = np.ones(x.size, dtype=bool)
    for (cx, cy), radius in holes:
        keep &= np.hypot(x - cx, y - cy) > radius
    return np.column_stack([x, y, smooth(x, y)])[keep]


def one_line_error(call, *words: str) -> str:
    with pytest.raises(ConfigurationError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for word in words:
        assert word in message, message
    return message


# ------------------------------------------------------------------- height maps
def test_npy_reads_the_heights_at_their_nodes(tmp_path: Path) -> None:
    x, y, z = grid()
    np.save(tmp_path / "map.npy", z)
    terrain = load_terrain(tmp_path / "map.npy", cell_size=CELL, origin=(x[0], y[0]))
    assert np.array_equal(terrain.heights, z)
    assert np.allclose(terrain.x, x, atol=1e-12) and np.allclose(terrain.y, y, atol=1e-12)
    assert not terrain.holes.any() and terrain.holes.shape == z.shape
    gx, gy = np.meshgrid(x[::7], y[::7], indexing="ij")
    assert np.allclose(terrain.height(gx, gy), smooth(gx, gy), atol=1e-12)
    # without an origin: centred at (0.1, 0) m, as the fractal is
    centred = load_terrain(tmp_path / "map.npy", cell_size=CELL)
    x0, x1, y0, y1 = centred.extent
    assert (x0 + x1) / 2 == pytest.approx(0.1) and (y0 + y1) / 2 == pytest.approx(0.0)


def test_npz_stores_cell_size_origin_and_holes(tmp_path: Path) -> None:
    x, y, z = grid()
    holes = np.zeros(z.shape, dtype=bool)
    holes[20:25, 10:14] = True
    damaged = np.where(holes, -1.0, z)  # the heights of holes are not used
    path = tmp_path / "map.npz"
    np.savez(path, heights=damaged, cell_size=(CELL, CELL), origin=(x[0], y[0]), holes=holes)
    terrain = load_terrain(path)
    assert np.allclose(terrain.x, x) and np.allclose(terrain.y, y)
    assert np.array_equal(terrain.holes, holes)
    assert np.array_equal(terrain.heights[~holes], z[~holes])
    # a hole's height is interpolated from the nodes around it (linear: to the curvature)
    assert np.abs(terrain.heights[holes] - z[holes]).max() < 1e-3
    # the arguments override the stored keys
    assert load_terrain(path, cell_size=0.02).x[1] - x[0] == pytest.approx(0.02)


def test_csv_grid(tmp_path: Path) -> None:
    x, y, z = grid()
    np.savetxt(tmp_path / "map.csv", z, delimiter=",", header="heights [m], row i along x")
    terrain = load_terrain(tmp_path / "map.csv", cell_size=CELL, origin=(x[0], y[0]))
    assert np.allclose(terrain.heights, z, atol=1e-15)


def _geotiff(
    path: Path, z: np.ndarray, x0: float, y_top: float, nodata=None, pixel: str = "area"
) -> None:
    """A GeoTIFF of heights z [i along x, j along y] whose node (0, ny - 1) is at (x0,
    y_top): a PixelIsArea raster ties the north-west corner of pixel (0, 0), half a
    cell beyond that node; a PixelIsPoint raster (GTRasterTypeGeoKey 1025 = 2) ties
    its centre, the node."""
    tifffile = pytest.importorskip("tifffile")
    raster = z[:, ::-1].T.astype(np.float32)  # rows north (largest y) first, columns along x
    half = CELL / 2 if pixel == "area" else 0.0
    keys = (1, 1, 0, 1, 1024, 0, 1, 1)  # GTModelType: projected
    if pixel == "point":
        keys = (1, 1, 0, 2, 1024, 0, 1, 1, 1025, 0, 1, 2)
    tags = [
        (33550, "d", 3, (CELL, CELL, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, x0 - half, y_top + half, 0.0), False),
        (34735, "H", len(keys), keys, False),
    ]
    if nodata is not None:
        tags.append((42113, "s", 0, str(nodata), False))
    tifffile.imwrite(path, raster, extratags=tags)


@pytest.mark.parametrize(
    ("pixel", "nodata"), [("area", -9999.0), ("point", math.nan), ("area", None)]
)
def test_geotiff_cell_size_origin_and_nodata(tmp_path: Path, pixel: str, nodata) -> None:
    """The nodes where the file's tie point and pixel type put them (PixelIsArea: half
    a cell inside its corner; PixelIsPoint: at it), the no-data value's cells holes
    (a NaN one too: NaN equals nothing), none without it."""
    x, y, z = grid()
    z = z.astype(np.float32).astype(float)
    holes = np.zeros(z.shape, dtype=bool)
    if nodata is not None:
        holes[30:33, 5:9] = True
    _geotiff(tmp_path / "dem.tif", np.where(holes, nodata, z), x[0], y[-1], nodata, pixel)
    terrain = load_terrain(tmp_path / "dem.tif")
    assert np.allclose(terrain.x, x, atol=1e-9) and np.allclose(terrain.y, y, atol=1e-9)
    assert np.array_equal(terrain.holes, holes)
    assert np.array_equal(terrain.heights[~holes], z[~holes])


def test_geotiff_without_tifffile_names_the_extra(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "dem.tif").write_bytes(b"II*\x00")
    monkeypatch.setitem(sys.modules, "tifffile", None)
    one_line_error(
        lambda: load_terrain(tmp_path / "dem.tif"), "dem.tif", "tifffile", "gripwalk[terrain]"
    )


def test_a_tilted_plane_file_gives_the_expected_normals(tmp_path: Path) -> None:
    x, y, _ = grid()
    gx, gy = np.meshgrid(x, y, indexing="ij")
    slope = (0.3, -0.2)  # dh/dx, dh/dy
    np.save(tmp_path / "plane.npy", 0.02 + slope[0] * gx + slope[1] * gy)
    terrain = load_terrain(tmp_path / "plane.npy", cell_size=CELL, origin=(x[0], y[0]))
    expected = np.array([-slope[0], -slope[1], 1.0]) / np.linalg.norm([*slope, 1.0])
    px, py = np.meshgrid(np.linspace(x[0], x[-1], 9), np.linspace(y[0], y[-1], 7))
    assert np.allclose(terrain.normal(px, py), expected, atol=1e-9)


# ------------------------------------------------------------------ point clouds
def _write_pcd(path: Path, points: np.ndarray, mode: str) -> None:
    n = len(points)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\n"
        f"SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\n"
        f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {mode}\n"
    )
    table = np.column_stack([points, np.ones(n)]).astype("<f4")
    if mode == "ascii":
        body = "\n".join(" ".join(repr(float(v)) for v in row) for row in table).encode()
    elif mode == "binary":
        body = table.tobytes()
    else:  # binary_compressed: one field after another, LZF (the test's own encoder)
        raw = table.T.copy().tobytes()
        packed = _lzf_compress(raw)
        assert len(packed) < 0.9 * len(raw)  # back-references (the intensity's 1.0s)
        body = struct.pack("<II", len(packed), len(raw)) + packed
    path.write_bytes(header.encode() + body)


def _lzf_compress(raw: bytes, chain: int = 16, copies: list | None = None) -> bytes:
    """liblzf's format, by a greedy search of the longest earlier match among the last
    ``chain`` places its first three bytes occur (the test's own encoder, apart from
    the reader's decoder): literal runs of 1 to 32 bytes (ctrl = run - 1, then the
    run) and back-references of 3 to 264 bytes at most 8192 back (ctrl = (length - 2)
    << 5 | (distance - 1) >> 8, and from length 9 on ctrl's length 7 and length - 9
    in a byte of its own, then (distance - 1) & 255); a copy may overlap what it
    writes (distance < length). ``copies`` gets each back-reference's (length,
    distance)."""
    out, literal, seen = bytearray(), bytearray(), {}

    def flush() -> None:
        for i in range(0, len(literal), 32):
            out.append(len(literal[i : i + 32]) - 1)
            out.extend(literal[i : i + 32])
        literal.clear()

    def remember(start: int, stop: int) -> None:
        for p in range(start, min(stop, len(raw) - 2)):
            seen.setdefault(raw[p : p + 3], []).append(p)

    i = 0
    while i < len(raw):
        best, distance = 0, 0
        for j in reversed(seen.get(raw[i : i + 3], [])[-chain:]):
            if i - j > 8192:
                break
            length = 0
            while length < 264 and i + length < len(raw) and raw[j + length] == raw[i + length]:
                length += 1
            if length > best:
                best, distance = length, i - j
        if best < 3:
            literal.append(raw[i])
            remember(i, i + 1)
            i += 1
            continue
        flush()
        if copies is not None:
            copies.append((best, distance))
        d = distance - 1
        if best < 9:
            out.extend(((best - 2) << 5 | d >> 8, d & 255))
        else:
            out.extend((7 << 5 | d >> 8, best - 9, d & 255))
        remember(i, i + best)
        i += best
    flush()
    return bytes(out)


def _compressed_pcd(path: Path, n: int, kind: str, packed: bytes, size: int) -> Path:
    """A PCD of n points, fields x y z of 4-byte ``kind`` (F or U), whose data is
    ``packed``, LZF of ``size`` bytes."""
    header = (
        f"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE {kind} {kind} {kind}\nCOUNT 1 1 1\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary_compressed\n"
    )
    path.write_bytes(header.encode() + struct.pack("<II", len(packed), size) + packed)
    return path


def _check_cloud_terrain(terrain: Terrain, points: np.ndarray, hole=((0.1, 0.0), 0.04)) -> None:
    """Heights at the points to the interpolation error, holes where there are none."""
    inside = terrain.contains(points[:, 0], points[:, 1])
    error = np.abs(terrain.height(points[inside, 0], points[inside, 1]) - points[inside, 2])
    assert error.max() < 2e-4, f"largest height error at the points {error.max():.3g} m"
    gx, gy = np.meshgrid(terrain.x, terrain.y, indexing="ij")
    (cx, cy), radius = hole
    distance = np.hypot(gx - cx, gy - cy)
    assert terrain.holes[distance < radius - 0.008].all(), "a node deep in the hole is not one"
    assert not terrain.holes[distance > radius + 0.008].any(), "a node among points is a hole"


@pytest.mark.parametrize("suffix", ["xyz", "ply", "pcd-ascii", "pcd-binary", "pcd-compressed"])
def test_point_clouds_give_heights_at_the_points_and_holes(tmp_path: Path, suffix: str) -> None:
    points = cloud()
    path = tmp_path / f"cloud.{suffix.split('-')[0]}"
    if suffix == "xyz":
        np.savetxt(path, points, header="x y z [m]")
    elif suffix == "ply":
        trimesh.PointCloud(points).export(path)
    else:
        mode = {"ascii": "ascii", "binary": "binary", "compressed": "binary_compressed"}
        _write_pcd(path, points, mode[suffix.split("-")[1]])
    tolerance = 0.0 if suffix == "xyz" else 1e-7  # float32 files
    assert np.allclose(read_points(path), points, atol=tolerance)
    terrain = load_terrain(path, cell_size=CELL)
    assert terrain.x[0] == pytest.approx(points[:, 0].min())
    _check_cloud_terrain(terrain, points)


def test_compressed_pcd_back_references_decode_exactly(tmp_path: Path) -> None:
    """LZF back-references by hand, then the test's own encoder's at their limits.

    By hand: the point (1, 1, 1) in float32 is 00 00 80 3f three times: a literal run
    of 4 bytes (ctrl 3) and a copy of 8 bytes from 4 back (ctrl (8 - 2) << 5 = 0xc0,
    then 4 - 1): it overlaps what it writes. Three such points: a copy of 32 bytes (ctrl
    7 << 5 = 0xe0, then 32 - 9 = 23, then 3). Then data that the encoder packs into
    copies from exactly 8192 bytes back and of 264 bytes (the longest), read back as
    uint32 fields bit for bit."""
    one = b"\x03\x00\x00\x80\x3f"
    path = _compressed_pcd(tmp_path / "one.pcd", 1, "F", one + b"\xc0\x03", 12)
    assert read_points(path).tolist() == [[1.0, 1.0, 1.0]]
    path = _compressed_pcd(tmp_path / "three.pcd", 3, "F", one + b"\xe0\x17\x03", 36)
    assert read_points(path).tolist() == [[1.0, 1.0, 1.0]] * 3
    rng = np.random.default_rng(3)
    head = rng.bytes(600)
    raw = head + rng.bytes(8192 - 600) + head + head + rng.bytes(12 * 50 - 8)  # 12 n bytes
    copies = []
    packed = _lzf_compress(raw, copies=copies)
    assert {(264, 8192), (264, 600)} <= set(copies)  # the longest, from the farthest
    n = len(raw) // 12
    path = _compressed_pcd(tmp_path / "far.pcd", n, "U", packed, len(raw))
    fields = np.frombuffer(raw, "<u4").reshape(3, n).T  # one field after another
    assert np.array_equal(read_points(path), fields.astype(float))


@pytest.mark.parametrize("mode", ["ascii", "binary", "binary_compressed"])
def test_pcd_fields_of_other_sizes_and_counts_before_x_y_z(tmp_path: Path, mode: str) -> None:
    """A PCD whose x, y, z come among fields of other sizes and counts: a label of two
    bytes, x (float32), a normal of three float32, y (float64), z (float32). Each
    mode finds x, y, z where their offsets put them: in an ascii row after the counts
    of the fields before (2 + 1 + 3 numbers before y), in a packed binary record, in
    the compressed data after all points' earlier fields."""
    rng = np.random.default_rng(4)
    n = 40
    points = rng.integers(-800, 800, (n, 3)) / 8.0  # exact in float32
    points[:, 1] += 1e-3  # y: float64 only
    dtype = np.dtype(
        [("label", "u1", (2,)), ("x", "<f4"), ("normal", "<f4", (3,)), ("y", "<f8"), ("z", "<f4")]
    )
    records = np.zeros(n, dtype=dtype)
    records["label"] = rng.integers(0, 255, (n, 2))
    records["normal"] = rng.normal(size=(n, 3))
    records["x"], records["y"], records["z"] = points.T
    header = (
        "VERSION 0.7\nFIELDS label x normal y z\nSIZE 1 4 4 8 4\nTYPE U F F F F\n"
        f"COUNT 2 1 3 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
        f"DATA {mode}\n"
    )
    if mode == "ascii":
        rows = [
            [
                *r["label"].tolist(),
                float(r["x"]),
                *r["normal"].tolist(),
                float(r["y"]),
                float(r["z"]),
            ]
            for r in records
        ]
        body = "\n".join(" ".join(repr(v) for v in row) for row in rows).encode()
    elif mode == "binary":
        assert dtype.itemsize == 2 + 4 + 12 + 8 + 4  # packed
        body = records.tobytes()
    else:
        raw = b"".join(np.ascontiguousarray(records[name]).tobytes() for name in dtype.names)
        packed = _lzf_compress(raw)
        body = struct.pack("<II", len(packed), len(raw)) + packed
    (tmp_path / "fields.pcd").write_bytes(header.encode() + body)
    np.testing.assert_array_equal(read_points(tmp_path / "fields.pcd"), points)


@pytest.mark.parametrize("mode", ["ascii", "binary", "binary_compressed"])
def test_an_organized_pcd_without_a_points_line_has_width_times_height(
    tmp_path: Path, mode: str
) -> None:
    """An organized cloud (WIDTH 5, HEIGHT 4) whose header has no POINTS line (it is
    redundant in the format): its 20 points, not its first row's 5 (and binary data
    a byte short of them is truncated)."""
    points = np.arange(60, dtype=float).reshape(20, 3) / 8.0
    table = points.astype("<f4")
    if mode == "ascii":
        body = "\n".join(" ".join(repr(float(v)) for v in row) for row in table).encode()
    elif mode == "binary":
        body = table.tobytes()
    else:
        raw = table.T.copy().tobytes()
        body = struct.pack("<II", len(_lzf_compress(raw)), len(raw)) + _lzf_compress(raw)
    header = (
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\nHEIGHT 4\n"
        f"DATA {mode}\n"
    )
    (tmp_path / "organized.pcd").write_bytes(header.encode() + body)
    np.testing.assert_array_equal(read_points(tmp_path / "organized.pcd"), points)
    if mode == "binary":  # one byte short of its 20 points of 12 bytes
        (tmp_path / "organized.pcd").write_bytes(header.encode() + body[:-1])
        one_line_error(
            lambda: read_points(tmp_path / "organized.pcd"), "truncated (239 bytes for 20 points)"
        )


@pytest.mark.parametrize(
    ("packed", "size", "n", "words"),
    [
        # a copy from 6 bytes back after 4 bytes: before the start (not a wrap-around)
        (b"\x03\x00\x00\x80\x3f\x20\x05", 7, 1, "PCD compressed data is corrupt"),
        # the stream ends inside a copy: its offset byte, or its length byte, missing
        (b"\x03\x00\x00\x80\x3f\xc0", 12, 1, "PCD compressed data is corrupt"),
        (b"\x03\x00\x00\x80\x3f\xe0", 36, 3, "PCD compressed data is corrupt"),
        # a literal run of 12 bytes with 2 left, and a stream shorter than its header says
        (b"\x0b\x00\x00", 12, 1, "gives 2 bytes, the header says 12"),
        (b"\x03\x00\x00\x80\x3f", 12, 1, "gives 4 bytes, the header says 12"),
        # whole, but too short for its points
        (b"\x03\x00\x00\x80\x3f\xc0\x03", 12, 2, "truncated (12 bytes for 2 points)"),
    ],
)
def test_corrupt_compressed_pcd_files_give_one_line_errors(
    tmp_path: Path, packed: bytes, size: int, n: int, words: str
) -> None:
    path = _compressed_pcd(tmp_path / "bad.pcd", n, "F", packed, size)
    one_line_error(lambda: read_points(path), "bad.pcd", words)
    sizes = path.read_bytes()
    path.write_bytes(sizes[: sizes.index(b"DATA binary_compressed\n") + 23] + b"\x07\x00")
    one_line_error(lambda: read_points(path), "bad.pcd", "no compressed sizes")


def test_cloud_default_cell_is_twice_the_mean_spacing(tmp_path: Path) -> None:
    points = cloud(holes=())
    np.savetxt(tmp_path / "cloud.xyz", points)
    terrain = load_terrain(tmp_path / "cloud.xyz")
    spacing = np.sqrt(np.ptp(points[:, 0]) * np.ptp(points[:, 1]) / len(points))
    assert terrain.x[1] - terrain.x[0] == pytest.approx(2 * spacing)
    assert not terrain.holes.any()


def test_down_rotates_a_cloud_before_it_is_gridded(tmp_path: Path) -> None:
    """A flat patch measured by a camera whose frame has gravity along -x: with
    ``down=(-1, 0, 0)`` it is level ground."""
    rng = np.random.default_rng(1)
    u, v = rng.uniform(-0.2, 0.2, (2, 3000))
    points = np.column_stack([np.full(u.size, 0.07), u, v])  # the plane x = 0.07 m
    np.savetxt(tmp_path / "wall.xyz", points)
    terrain = load_terrain(tmp_path / "wall.xyz", cell_size=0.02, down=(-1, 0, 0))
    assert np.allclose(terrain.heights, 0.07, atol=1e-9)
    assert np.allclose(terrain.normal(0.0, 0.0), (0, 0, 1), atol=1e-9)


# ------------------------------------------------------------------------ meshes
def _mesh_of(x, y, z, keep=None) -> trimesh.Trimesh:
    vertices, faces = Terrain(x, y, z).mesh()
    if keep is not None:  # drop the triangles whose centre is outside keep
        centre = vertices[faces].mean(axis=1)
        faces = faces[keep(centre[:, 0], centre[:, 1])]
    return trimesh.Trimesh(vertices, faces, process=False)


@pytest.mark.parametrize("suffix", ["obj", "stl", "ply"])
def test_meshes_are_ray_cast_downward(tmp_path: Path, suffix: str) -> None:
    x, y, _ = grid(cell=0.03, shape=(21, 17))
    gx, gy = np.meshgrid(x, y, indexing="ij")
    slope = (0.2, 0.1)
    plane = 0.01 + slope[0] * gx + slope[1] * gy
    path = tmp_path / f"plane.{suffix}"
    _mesh_of(x, y, plane, keep=lambda px, py: np.hypot(px - 0.0, py) > 0.06).export(path)
    terrain = load_terrain(path, cell_size=CELL)
    gx, gy = np.meshgrid(terrain.x, terrain.y, indexing="ij")
    expected = 0.01 + slope[0] * gx + slope[1] * gy
    distance = np.hypot(gx, gy)
    assert terrain.holes[distance < 0.03].all() and not terrain.holes[distance > 0.09].any()
    error = np.abs(terrain.heights - expected)
    assert error.max() < 1e-6  # holes too: the plane is interpolated across them exactly
    normal = np.array([-slope[0], -slope[1], 1.0]) / np.linalg.norm([*slope, 1.0])
    assert np.allclose(terrain.normal(0.15, -0.1), normal, atol=1e-6)


def test_a_mesh_gives_the_highest_surface_under_an_overhang(tmp_path: Path) -> None:
    x, y, _ = grid(cell=0.05, shape=(12, 10))
    z = np.zeros((x.size, y.size))
    low = _mesh_of(x, y, z)
    roof = _mesh_of(x[2:6], y[2:6], np.full((4, 4), 0.1))
    trimesh.util.concatenate([low, roof]).export(tmp_path / "ledge.obj")
    terrain = load_terrain(tmp_path / "ledge.obj", cell_size=0.025)
    assert terrain.height(x[3], y[3]) == pytest.approx(0.1, abs=1e-9)
    assert terrain.heights[0, 0] == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------------- bad files
def test_bad_files_give_one_line_errors(tmp_path: Path) -> None:
    def wrote(name: str, data: bytes) -> Path:
        (tmp_path / name).write_bytes(data)
        return tmp_path / name

    one_line_error(lambda: load_terrain(tmp_path / "site.ply"), "site.ply", "no such file")
    one_line_error(lambda: load_terrain(wrote("site.dem", b"1")), "site.dem", "unknown format")
    for name in ("a.npy", "a.ply", "a.xyz", "a.stl", "a.tif"):
        one_line_error(lambda n=name: load_terrain(wrote(n, b"")), name, "is empty")
    one_line_error(lambda: load_terrain(wrote("junk.npy", b"junk"), cell_size=0.01), "not a .npy")
    one_line_error(lambda: load_terrain(wrote("junk.pcd", b"VERSION .7\n")), "junk.pcd", "PCD")
    one_line_error(lambda: load_terrain(wrote("junk.csv", b"1,a\n")), "not a grid of numbers")
    one_line_error(lambda: load_terrain(wrote("junk.obj", b"v 1 2\n")), "junk.obj")
    nan = np.zeros((8, 8))
    nan[2, 3] = np.nan
    np.save(tmp_path / "nan.npy", nan)
    one_line_error(
        lambda: load_terrain(tmp_path / "nan.npy", cell_size=0.01),
        "nan.npy",
        "1 heights are not finite (NaN or inf), the first at [2, 3]",
    )
    np.save(tmp_path / "flat3.npy", np.zeros((3, 8)))
    one_line_error(lambda: load_terrain(tmp_path / "flat3.npy", cell_size=0.01), ">= 4 nodes")
    np.save(tmp_path / "cube.npy", np.zeros((4, 4, 4)))
    one_line_error(lambda: load_terrain(tmp_path / "cube.npy", cell_size=0.01), "2-D grid")
    np.save(tmp_path / "map.npy", np.zeros((8, 8)))
    one_line_error(lambda: load_terrain(tmp_path / "map.npy"), "map.npy", "terrain_cell")
    np.savez(tmp_path / "keys.npz", z=np.zeros((8, 8)))
    one_line_error(lambda: load_terrain(tmp_path / "keys.npz"), "no key 'heights'")
    np.savetxt(tmp_path / "nan.xyz", np.full((5, 3), np.nan))
    one_line_error(lambda: load_terrain(tmp_path / "nan.xyz"), "nan.xyz", "no finite points")


def test_a_walk_that_does_not_fit_names_the_file(tmp_path: Path) -> None:
    np.save(tmp_path / "small.npy", np.zeros((20, 20)))
    scenario = Scenario(terrain=str(tmp_path / "small.npy"), terrain_cell=0.01)
    one_line_error(lambda: build_world(scenario), "small.npy", "the walk does not fit")


# ----------------------------------------------------------- scenario and command line
def test_toml_terrain_is_relative_to_the_file_and_read_by_make_terrain(tmp_path: Path) -> None:
    x, y, z = grid()
    (tmp_path / "sites").mkdir()
    np.save(tmp_path / "sites" / "site.npy", z)
    (tmp_path / "walk.toml").write_text('terrain = "sites/site.npy"\nterrain_cell = 0.01\n')
    scenario = Scenario.from_toml(tmp_path / "walk.toml")
    assert Path(scenario.terrain) == tmp_path / "sites" / "site.npy"
    assert np.array_equal(make_terrain(scenario).heights, z)


def test_the_cli_prints_a_bad_terrain_file_in_one_line(tmp_path: Path) -> None:
    done = run_cli("simulate", "--terrain", "missing.ply", "--out", "r.npz", cwd=tmp_path)
    assert done.returncode != 0
    assert done.stderr.strip() == "gripwalk: error: terrain file missing.ply: no such file"
    assert not (tmp_path / "r.npz").exists()


def test_the_paper_robot_walks_on_the_shipped_point_cloud(tmp_path: Path) -> None:
    sample = SAMPLES / "rocky_patch.ply"
    done = run_cli(
        "simulate", "--terrain", str(sample), "--terrain-cell", "0.01", "--cycles", "1",
        "--out", "r.npz", cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "goal reached" in done.stdout, done.stdout


def test_the_shipped_samples_match_their_procedure() -> None:
    sys.path.insert(0, str(SAMPLES))
    try:
        import make_samples
    finally:
        sys.path.remove(str(SAMPLES))
    points = read_points(SAMPLES / "rocky_patch.ply")
    assert np.array_equal(points, make_samples.rocky_patch().astype(float))
    terrain = load_terrain(SAMPLES / "rocky_patch.ply", cell_size=0.01)
    gx, gy = np.meshgrid(terrain.x, terrain.y, indexing="ij")
    for (cx, cy), radius in make_samples.HOLES:
        assert terrain.holes[np.hypot(gx - cx, gy - cy) < radius - 0.008].all()
    points = points[terrain.contains(points[:, 0], points[:, 1])]  # float32 edges
    error = np.abs(terrain.height(points[:, 0], points[:, 1]) - points[:, 2])
    # the points' noise (0.5 mm) and the boulders' steep rims between nodes
    assert np.median(error) < 5e-4 and error.max() < 5e-3
    field = load_terrain(SAMPLES / "boulder_field.npz")
    assert np.array_equal(field.heights, make_samples.boulder_field()["heights"].astype(float))
    total = sum(f.stat().st_size for f in SAMPLES.iterdir() if f.is_file())
    assert total < 300_000


# ------------------------------------------------------------------ slopes and walls
@pytest.mark.parametrize(
    ("tilt", "expected"),
    [
        ((0.0, 0.0), (0.0, 0.0, -1.0)),
        ((0.0, 30.0), (-0.5, 0.0, -np.sqrt(3) / 2)),  # the walk along +x climbs
        ((30.0, 0.0), (0.0, -0.5, -np.sqrt(3) / 2)),  # the +y side is higher
        ((0.0, 90.0), (-1.0, 0.0, 0.0)),  # a wall: up is +x
        ((0.0, 180.0), (0.0, 0.0, 1.0)),  # a ceiling
    ],
)
def test_terrain_tilt_turns_the_gravity_into_the_terrain_frame(tilt, expected) -> None:
    scenario = Scenario(gravity=(0.0, 0.0, -1.0), terrain_tilt=tilt)
    assert np.allclose(scenario.gravity_terrain, expected, atol=1e-12)
    both = Scenario(gravity=(0.3, -0.2, -1.0), terrain_tilt=(25.0, -40.0)).gravity_terrain
    assert np.linalg.norm(both) == pytest.approx(np.linalg.norm((0.3, -0.2, -1.0)))
    one_line_error(lambda: Scenario(terrain_tilt=(0.0, 200.0)), "terrain_tilt", "[-180, 180]")


def test_terrain_tilt_from_the_command_line_and_toml(tmp_path: Path) -> None:
    import argparse

    from gripwalk.commands.options import add_scenario_arguments, scenario_from_args

    parser = argparse.ArgumentParser()
    add_scenario_arguments(parser)
    args = parser.parse_args(["--terrain-tilt", "10,90", "--terrain", "a.ply"])
    scenario = scenario_from_args(args)
    assert scenario.terrain_tilt == (10.0, 90.0) and scenario.terrain == "a.ply"
    (tmp_path / "wall.toml").write_text("terrain_tilt = [0, 90]\n")
    assert Scenario.from_toml(tmp_path / "wall.toml").terrain_tilt == (0.0, 90.0)


@pytest.mark.filterwarnings("ignore::gripwalk.errors.GripwalkWarning")
def test_the_paper_robot_climbs_a_wall_under_moon_gravity_with_spine_grippers() -> None:
    """terrain_tilt (0, 90): the ground is a wall and the walk along +x goes straight up.
    Measured (1 cycle of the paper's crawl, the spine preset, lunar 1.62 m/s^2): the
    goal is reached (4.7 of 5 cm, within the 5 mm tolerance: the stance sags under the
    weight now along the walk), no gripper lets go (largest force 6.6 N, inside the
    spine envelope's shear), and over the run the ground carries the weight along +x:
    the mean of the gripper and body forces is -m g in the terrain's frame."""
    import gripwalk as gw

    scenario = (
        Scenario.paper_comparison_1(cycles=1)
        .with_gripper("spine")
        .replace(gravity="moon", terrain_tilt=(0.0, 90.0))
    )
    assert np.allclose(scenario.gravity_terrain, (-1.62, 0.0, 0.0), atol=1e-12)
    result = gw.simulate(scenario)
    summary = result.summary()
    assert summary["goal_reached"] and not summary["floating"]
    assert not any(summary["detached"])
    carried = (result.gripper_force.sum(axis=1) + result.body_force).mean(axis=0)
    weight = gw.load_robot().mass * np.array((-1.62, 0.0, 0.0))
    assert np.allclose(carried, -weight, atol=0.01 * np.linalg.norm(weight)), carried
