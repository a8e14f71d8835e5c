"""The figure of a graspability map (:class:`gripwalk.world.graspability.GraspMap`).

Two panels over world x, y [m], one aspect: on the left the terrain's heights
[mm] (grey shades, holes white) with the graspable nodes marked as dots coloured
by their score; on the right why each node is or is not graspable
(:data:`gripwalk.world.graspability.REASONS`, one colour each, with the node counts).
It reads the map only (no import of :mod:`gripwalk.world.graspability` at run time).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from gripwalk.viz.style import PAGE_WIDTH, new_figure, save, styled

if TYPE_CHECKING:
    from gripwalk.world.graspability import GraspMap

#: One colour per reason of :data:`gripwalk.world.graspability.REASONS`, in its order.
REASON_COLOURS = (
    "tab:green",  # graspable
    "black",  # hole
    "0.85",  # edge
    "tab:red",  # steep
    "tab:blue",  # not convex
    "tab:orange",  # too tall
    "tab:purple",  # rough
)
#: The colour map of the graspable nodes' scores (0 to 1).
SCORE_MAP = "viridis"


@styled
def grasp_map_figure(
    grasp_map: GraspMap, path: str | Path | None = None, title: str | None = None
) -> Figure:
    """The heights with the graspable nodes marked, and the reason per node.

    Args:
        grasp_map: the map.
        path: a file to write (.png, .svg or .pdf), or None.
        title: the figure title (default: the gripper and the graspable fraction).
    """
    m = grasp_map
    counts = m.counts()  # by reason, in the order of REASONS
    reasons = list(counts)
    fig = new_figure(PAGE_WIDTH, 3.2)
    left, right = fig.subplots(1, 2, sharex=True, sharey=True)
    dx = 0.5 * (m.x[-1] - m.x[0]) / (m.x.size - 1)
    dy = 0.5 * (m.y[-1] - m.y[0]) / (m.y.size - 1)
    extent = (m.x[0] - dx, m.x[-1] + dx, m.y[0] - dy, m.y[-1] + dy)
    image = left.imshow(
        1e3 * np.ma.masked_invalid(m.heights).T,
        origin="lower",
        extent=extent,
        cmap="Greys_r",
        interpolation="nearest",
    )
    xyz, score = m.points()
    dots = left.scatter(
        xyz[:, 0], xyz[:, 1], c=score, cmap=SCORE_MAP, vmin=0.0, vmax=1.0, s=2.0, linewidths=0
    )
    # constrained layout puts the last colour bar next to the axes: the heights'
    fig.colorbar(dots, ax=left, label="grasp score [-]", shrink=0.9)
    fig.colorbar(image, ax=left, label="height [mm]", shrink=0.9)
    left.set_title(f"graspable nodes ({m.graspable.sum()} of {m.graspable.size})")
    right.imshow(
        m.reason.T,
        origin="lower",
        extent=extent,
        cmap=ListedColormap(REASON_COLOURS),
        vmin=-0.5,
        vmax=len(reasons) - 0.5,
        interpolation="nearest",
    )
    handles = [
        Patch(color=colour, label=f"{name} ({counts[name]})")
        for name, colour in zip(reasons, REASON_COLOURS, strict=True)
        if counts[name]
    ]
    right.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    right.set_title("reason per node")
    for ax in (left, right):
        ax.set_xlabel("x [m]")
        ax.grid(False)
    left.set_ylabel("y [m]")
    g = m.gripper
    fig.suptitle(
        title
        if title is not None
        else f"{g.kind} gripper, palm {g.palm_diameter * 1e3:g} mm: "
        f"{100 * m.fraction:.1f} % graspable"
    )
    if path is not None:
        save(fig, path)
    return fig
