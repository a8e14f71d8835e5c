"""Matplotlib figures of the paper's Section 5 (Agg backend, files only).

- :func:`force_history_figure`: the ground reaction force of one gripper in two
  runs, with each run's mean as a dotted line (the paper's Figs. 10 and 12);
- :func:`snapshot_figure`: the robot and the terrain at several instants of a
  run (the paper's Figs. 9 and 11), in 3-D: links as lines between the joint
  positions from Pinocchio's forward kinematics on ``result.q``, grippers as dots
  coloured by their state, the terrain as a wireframe.

Figures are returned (and written when a path is given, in the format of its
suffix); nothing is shown. Both are drawn in the style of :mod:`gripwalk.viz.style`,
the width of a two-column paper's page.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from gripwalk.analysis.results import SimulationResult  # noqa: E402
from gripwalk.model.robot import Robot  # noqa: E402
from gripwalk.viz.style import PAGE_WIDTH, save, styled  # noqa: E402
from gripwalk.world.contact import GripperState  # noqa: E402
from gripwalk.world.terrain import Terrain  # noqa: E402

#: Colours of the paper's force figures: red for the first run, blue for the second.
RUN_COLOURS = ("tab:red", "tab:blue")

#: Gripper dot colours by state.
STATE_COLOURS = {
    int(GripperState.ATTACHED): "tab:green",
    int(GripperState.SWING): "tab:orange",
    int(GripperState.DETACHED): "tab:red",
}
STATE_NAMES = {
    int(GripperState.ATTACHED): "attached",
    int(GripperState.SWING): "swing",
    int(GripperState.DETACHED): "detached",
}


@styled
def force_history_figure(
    results: Sequence[SimulationResult],
    labels: Sequence[str],
    gripper: int,
    title: str = "",
    holding_force: float | None = None,
    path: str | Path | None = None,
    paper_peak: tuple[float, float] | None = None,
) -> Figure:
    """Ground reaction force |F_e| [N] of one gripper against time [s], run by run,
    above the runs' gravito-inertial acceleration margins [m/s^2]
    (:mod:`gripwalk.analysis.stability`; a gap where fewer than two grippers hold).

    Each run is a solid line; its mean force (the summary's, over every step) is a
    dotted line of the same colour.

    Args:
        results: the runs (two in the paper's figures).
        labels: one legend label per run.
        gripper: gripper number (1..4).
        title: the figure title.
        holding_force: drawn as a grey dashed line if given [N].
        path: a file to write (.png, .svg or .pdf).
        paper_peak: ``(time [s], force [N])`` of the paper's reported peak, drawn as a
            black star with a thin vertical line at its time (Comparison II: 7.54 N at
            1.5 s), if given.
    """
    fig, (ax, low) = plt.subplots(
        2,
        1,
        figsize=(PAGE_WIDTH, 3.9),
        layout="constrained",
        sharex=True,
        gridspec_kw={"height_ratios": (3, 1.2)},
    )
    for k, (result, label) in enumerate(zip(results, labels, strict=True)):
        colour = RUN_COLOURS[k % len(RUN_COLOURS)]
        force = result.gripper_force_norm[:, gripper - 1]
        summary = result.summary()
        mean = summary["mean_force"][gripper - 1]
        peak = summary["max_force"][gripper - 1]
        ax.plot(result.time, force, color=colour, lw=0.9, label=f"{label} (max {peak:.2f} N)")
        ax.axhline(mean, color=colour, ls=":", lw=1.4, label=f"{label} mean ({mean:.3f} N)")
        for event in result.events_of("detach"):
            if event.gripper == gripper:
                ax.plot(event.time, event.force, "x", color=colour, ms=6)
        margin = np.asarray(result.acceleration_margin, dtype=float)
        low.plot(result.time, np.where(np.isfinite(margin), margin, np.nan), color=colour, lw=1.0)
    low.axhline(0.0, color="0.4", ls="--", lw=0.8)
    low.set_ylabel("margin [m/s$^2$]")
    low.set_xlabel("time [s]")
    if holding_force is not None:
        ax.axhline(
            holding_force,
            color="0.4",
            ls="--",
            lw=1.0,
            label=f"holding force ({holding_force:g} N)",
        )
    if paper_peak is not None:
        t_peak, f_peak = (float(v) for v in paper_peak)
        ax.axvline(t_peak, color="0.2", ls=(0, (1, 2)), lw=0.8)
        ax.plot(
            t_peak,
            f_peak,
            "*",
            color="0.1",
            ms=9,
            label=f"paper's peak ({f_peak:g} N at {t_peak:g} s)",
        )
    ax.set_ylabel(f"|F_e|, gripper {gripper} [N]")
    ax.set_xlim(0.0, max(float(r.time[-1]) for r in results))
    ax.set_ylim(bottom=0.0)
    ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0))
    low.legend(
        handles=[Line2D([], [], color="0.4", ls="--", lw=0.8)],
        labels=["tumbles below 0"],
        loc="upper left",
        bbox_to_anchor=(1.005, 1.0),
    )
    if title:
        fig.suptitle(title)
    if path is not None:
        save(fig, path)
    return fig


def skeleton(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Joint positions for drawing, world frame [m].

    Returns:
        The four hip (joint 1) positions (4, 3), and for each leg the polyline
        (n + 1, 3): its n joints and the gripper.
    """
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    pin.updateFramePlacements(robot.model, data)
    hips, legs = [], []
    for leg in robot.legs:
        points = [data.oMi[j].translation.copy() for j in leg.joint_ids]
        points.append(data.oMf[leg.gripper_frame_id].translation.copy())
        hips.append(points[0])
        legs.append(np.array(points))
    return np.array(hips), legs


def snapshot_times(result: SimulationResult, count: int = 6) -> np.ndarray:
    """``count`` instants evenly spread over a run [s], first and last included."""
    return np.linspace(float(result.time[0]), float(result.time[-1]), count)


@styled
def snapshot_figure(
    result: SimulationResult,
    robot: Robot,
    terrain: Terrain,
    times: Sequence[float] | None = None,
    title: str = "",
    path: str | Path | None = None,
) -> Figure:
    """The robot on the terrain at several instants, one 3-D panel each.

    Each panel's camera follows the robot: it is centred on the base at that
    instant, over the same span in every panel (so a robot that floats away stays
    in view, the rock falling out of the frame below it).

    Args:
        result: a run.
        robot: the robot it simulated (for the forward kinematics).
        terrain: its terrain.
        times: the instants [s] (six evenly spread if None); each is drawn at the
            nearest logged sample.
        title: the figure title.
        path: a file to write (.png, .svg or .pdf).
    """
    times = snapshot_times(result) if times is None else np.asarray(times, dtype=float)
    indices = [int(np.argmin(np.abs(result.time - t))) for t in times]
    base = result.q[:, :3]
    reach = float(np.max(np.linalg.norm(result.gripper_position - base[:, None, :], axis=-1)))
    half = max(0.1, reach + 0.01)  # half the span of a panel [m]
    height = max(0.12, 2.0 * float(np.max(base[:, 2] - result.gripper_position[..., 2].min(1))))
    columns = 3 if len(indices) > 4 else len(indices)
    rows = int(np.ceil(len(indices) / columns))
    # A fixed layout: constrained layout costs seconds on 3-D axes.
    width = PAGE_WIDTH
    panel = width / columns
    fig = plt.figure(figsize=(width, panel * rows + 0.55))
    top = 1.0 - (0.32 if title else 0.1) / (panel * rows + 0.55)
    bottom = 0.3 / (panel * rows + 0.55)
    fig.subplots_adjust(left=0.0, right=0.93, bottom=bottom, top=top, wspace=0.18, hspace=0.12)
    for number_, index in enumerate(indices, start=1):
        ax = fig.add_subplot(rows, columns, number_, projection="3d")
        cx, cy, cz = (float(c) for c in base[index])
        gx = np.linspace(cx - half, cx + half, 17)
        gy = np.linspace(cy - half, cy + half, 17)
        grid_x, grid_y = np.meshgrid(gx, gy)
        grid_z = np.asarray(terrain.height(grid_x.ravel(), grid_y.ravel())).reshape(grid_x.shape)
        z_lo = cz - 0.75 * height
        z_hi = cz + 0.25 * height
        shown = (grid_z >= z_lo) & (grid_z <= z_hi)
        if shown.any():
            ax.plot_wireframe(grid_x, grid_y, np.where(shown, grid_z, np.nan), color="0.6", lw=0.3)
        hips, legs = skeleton(robot, result.q[index])
        ring = np.vstack((hips, hips[:1]))
        ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color="0.15", lw=1.6)
        for points in legs:
            ax.plot(points[:, 0], points[:, 1], points[:, 2], color="tab:blue", lw=1.2)
            ax.scatter(*points[:-1].T, color="0.15", s=3, depthshade=False)
        states = result.gripper_state[index]
        tips = np.array([points[-1] for points in legs])
        ax.scatter(
            tips[:, 0],
            tips[:, 1],
            tips[:, 2],
            c=[STATE_COLOURS[int(s)] for s in states],
            s=14,
            depthshade=False,
            edgecolors="k",
            linewidths=0.3,
        )
        ax.set_title(f"t = {result.time[index]:.2f} s", pad=0.0)
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
        ax.set_zlim(z_lo, z_hi)
        ax.set_box_aspect((1.0, 1.0, height / (2.0 * half)), zoom=0.9)
        ax.view_init(elev=22.0, azim=-60.0)
        for axis, name in ((ax.xaxis, "x"), (ax.yaxis, "y"), (ax.zaxis, "z")):
            axis.set_major_locator(MaxNLocator(2 if name == "z" else 3))
            axis.set_label_text(f"{name} [m]")
            axis.labelpad = -3.0 if name == "z" else 1.5
        ax.tick_params(labelsize=6.5, pad=-2.0)
    handles = [
        Line2D([], [], color=STATE_COLOURS[s], marker="o", ls="", label=STATE_NAMES[s])
        for s in STATE_COLOURS
    ]
    fig.legend(handles=handles, loc="lower center", ncols=3, frameon=False)
    if title:
        fig.suptitle(title, y=1.0 - 0.08 / (panel * rows + 0.55), va="top")
    if path is not None:
        save(fig, path)
    return fig
