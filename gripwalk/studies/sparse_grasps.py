"""A plate with sparse graspable points: where the fixed-stride crawl misses its grasps.

:func:`sparse_bump_terrain` builds a flat rock plate with small round bumps (Gaussian
caps, 8 mm tall, 20 mm wide by default) that the default spine gripper
(:class:`~gripwalk.world.graspability.GripperShape`) holds on their tops, and nothing else
it can hold (the spines slide on the flat plate). The bumps are thrown at random
(seeded) with a least spacing between them, one under each gripper of the robot's
initial stance (so the walk starts holding) and none within ``clearance`` of the
footholds the crawl would step on: a crawl of the same stride steps on flat plate at
every touch-down, and a free gait (:mod:`gripwalk.plan.free_gait`) has to find the bumps.

The procedure is documented here so that the terrain can be rebuilt anywhere
(``seed`` fixes it); it is a height field like any other
:class:`~gripwalk.world.terrain.Terrain`.
"""

from __future__ import annotations

import numpy as np

from gripwalk.errors import check_integer, check_number
from gripwalk.model.robot import Robot
from gripwalk.world.terrain import Terrain

__all__ = ["bump_centres", "sparse_bump_terrain"]


def bump_centres(
    robot: Robot,
    goal: float = 0.3,
    stride: float = 0.05,
    seed: int = 0,
    spacing: float = 0.045,
    clearance: float = 0.025,
    base_height: float | None = None,
    gripper_distance: float | None = None,
    tries: int = 4000,
) -> np.ndarray:
    """The bumps' centres (N, 2) [m] of :func:`sparse_bump_terrain` (its doc)."""
    stance = robot.stance(None, base_height=base_height, gripper_distance=gripper_distance)
    start = stance.gripper_positions_world[:, :2]
    steps = np.arange(1, int(np.ceil(goal / stride - 1e-9)) + 1) * stride
    crawl = (start[None, :, :] + np.stack([steps, 0 * steps], axis=-1)[:, None, :]).reshape(-1, 2)
    rng = np.random.default_rng(seed)
    centres = list(start)
    lo = np.array([start[:, 0].min() - 0.02, start[:, 1].min() - 0.05])
    hi = np.array([start[:, 0].max() + goal + 0.05, start[:, 1].max() + 0.05])
    for _ in range(tries):
        c = lo + rng.random(2) * (hi - lo)
        if np.min(np.hypot(*(np.array(centres) - c).T)) < spacing:
            continue
        if np.min(np.hypot(*(crawl - c).T)) < clearance:
            continue
        centres.append(c)
    return np.array(centres)


def sparse_bump_terrain(
    robot: Robot,
    goal: float = 0.3,
    stride: float = 0.05,
    seed: int = 0,
    bump_height: float = 0.008,
    bump_width: float = 0.02,
    spacing: float = 0.045,
    clearance: float = 0.025,
    cell: float = 0.004,
    margin: float = 0.3,
) -> Terrain:
    """A flat plate at z = 0 with sparse graspable bumps along a walk (module doc).

    Args:
        robot: the robot whose nominal stance (at the origin) and crawl footholds
            (``stride`` apart along x) place the bumps.
        goal: the walk's length along x [m].
        stride: the crawl's stride [m].
        seed: the bumps' random seed.
        bump_height: each bump's height [m].
        bump_width: each bump's standard deviation (a Gaussian cap) [m].
        spacing: the least distance between two bumps' centres [m].
        clearance: the least distance of a bump's centre from a crawl foothold [m].
        cell: the grid's cell size [m].
        margin: the plate's extent beyond the walk's footprint on every side [m].
    """
    check_number("goal", goal, "m", minimum=0.0, strict=True)
    check_number("stride", stride, "m", minimum=0.0, strict=True)
    check_integer("seed", seed, minimum=0)
    check_number("cell", cell, "m", minimum=0.0, strict=True)
    centres = bump_centres(robot, goal, stride, seed, spacing, clearance)
    x = np.arange(-margin, goal + margin + 0.5 * cell, cell)
    y = np.arange(-margin, margin + 0.5 * cell, cell)
    xx, yy = np.meshgrid(x, y, indexing="ij")
    heights = np.zeros_like(xx)
    for cx, cy in centres:
        heights += bump_height * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * bump_width**2))
    return Terrain(x, y, heights)
