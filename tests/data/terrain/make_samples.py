"""Make the terrain samples of this folder (a documented, seeded procedure; see README.md).

    python tests/data/terrain/make_samples.py

writes ``rocky_patch.ply`` (a point cloud with holes) and ``boulder_field.npz`` (a
height map) beside this script. The same numpy gives the same files byte for byte.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from gripwalk.world.terrain import Terrain

HERE = Path(__file__).resolve().parent
#: The patch: x from -0.30 to 0.55 m, y from -0.30 to 0.30 m (the paper robot's walk
#: starts at the origin with its grippers 0.19 m out and goes along +x).
X_RANGE, Y_RANGE = (-0.30, 0.55), (-0.30, 0.30)
#: Boulders: (x, y) [m] of the centre, radius [m], height [m]; half-ellipsoids.
BOULDERS = (
    ((0.08, 0.00), 0.05, 0.020),
    ((0.32, 0.12), 0.04, 0.025),
    ((-0.05, -0.24), 0.035, 0.015),
    ((0.45, -0.08), 0.06, 0.030),
    ((0.25, -0.26), 0.03, 0.012),
)
#: Holes of the point cloud (no returns: shadows behind boulders, dark patches): (x, y)
#: [m] of the centre and radius [m].
HOLES = (((0.40, 0.00), 0.035), ((0.02, 0.10), 0.03), ((-0.22, 0.06), 0.025))


def ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The sample's ground height [m]: a seeded fractal (seed 21, RMS 5 mm, H = 0.8,
    1.2 m square at 10 mm) plus the boulders."""
    base = Terrain.fractal(seed=21, roughness=0.005, hurst=0.8, size=(1.2, 1.2), resolution=121)
    z = np.asarray(base.height(x, y), dtype=float)
    for (cx, cy), radius, height in BOULDERS:
        r2 = ((x - cx) ** 2 + (y - cy) ** 2) / radius**2
        z = z + height * np.sqrt(np.clip(1.0 - r2, 0.0, None))
    return z


def rocky_patch() -> np.ndarray:
    """A stereo-camera-like cloud: a 10 mm grid jittered by up to 3 mm, heights with
    0.5 mm of noise, the points inside the holes removed; float32 like a camera's."""
    rng = np.random.default_rng(2021)
    gx, gy = np.meshgrid(
        np.arange(X_RANGE[0], X_RANGE[1] + 1e-9, 0.01),
        np.arange(Y_RANGE[0], Y_RANGE[1] + 1e-9, 0.01),
        indexing="ij",
    )
    x = np.clip(gx.ravel() + rng.uniform(-0.003, 0.003, gx.size), *X_RANGE)
    y = np.clip(gy.ravel() + rng.uniform(-0.003, 0.003, gy.size), *Y_RANGE)
    z = ground(x, y) + rng.normal(0.0, 0.0005, x.size)
    keep = np.ones(x.size, dtype=bool)
    for (cx, cy), radius in HOLES:
        keep &= np.hypot(x - cx, y - cy) > radius
    return np.column_stack([x, y, z])[keep].astype(np.float32)


def write_ply(path: Path, points: np.ndarray) -> None:
    """A binary little-endian PLY of vertices x, y, z (float32), no faces."""
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment gripwalk tests/data/terrain sample\n"
        f"element vertex {len(points)}\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n"
    )
    with path.open("wb") as out:
        out.write(header.encode("ascii"))
        out.write(struct.pack(f"<{points.size}f", *points.ravel().tolist()))


def boulder_field() -> dict[str, np.ndarray]:
    """A digital elevation model of the same ground: 10 mm cells, float32 heights."""
    x = np.arange(X_RANGE[0], X_RANGE[1] + 1e-9, 0.01)
    y = np.arange(Y_RANGE[0], Y_RANGE[1] + 1e-9, 0.01)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    heights = ground(gx, gy).astype(np.float32)
    return {"heights": heights, "cell_size": np.array(0.01), "origin": np.array([x[0], y[0]])}


if __name__ == "__main__":
    write_ply(HERE / "rocky_patch.ply", rocky_patch())
    np.savez_compressed(HERE / "boulder_field.npz", **boulder_field())
    for name in ("rocky_patch.ply", "boulder_field.npz"):
        print(f"{name}: {(HERE / name).stat().st_size / 1024:.0f} KB")
