"""Matplotlib figures of the paper's Section 5 (Agg backend, files only).

- :func:`force_history_figure`: the ground reaction force of one gripper in two
  runs, with each run's mean as a dotted line (the paper's Figs. 10 and 12);
- :func:`snapshot_figure`: the robot and the terrain at several instants of a
  run (the paper's Figs. 9 and 11), in 3-D: links as lines between the joint
  positions from Pinocchio's forward kinematics on ``result.q``, grippers as dots
  coloured by their state, the terrain as a wireframe.

Figures are returned (and written when a path is given); nothing is shown.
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

from gripwalk.contact import GripperState  # noqa: E402
from gripwalk.results import SimulationResult  # noqa: E402
from gripwalk.robot import Robot  # noqa: E402
from gripwalk.terrain import Terrain  # noqa: E402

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


def force_history_figure(
    results: Sequence[SimulationResult],
    labels: Sequence[str],
    gripper: int,
    title: str = "",
    holding_force: float | None = None,
    path: str | Path | None = None,
) -> Figure:
    """Ground reaction force |F_e| [N] of one gripper against time [s], run by run,
    above the runs' gravito-inertial acceleration margins [m/s^2]
    (:mod:`gripwalk.stability`; a gap where fewer than two grippers hold).

    Each run is a solid line; its mean force (the summary's, over every step) is a
    dotted line of the same colour.

    Args:
        results: the runs (two in the paper's figures).
        labels: one legend label per run.
        gripper: gripper number (1..4).
        title: the figure title.
        holding_force: drawn as a grey dashed line if given [N].
        path: a PNG file to write.
    """
    fig, (ax, low) = plt.subplots(
        2,
        1,
        figsize=(8.0, 5.4),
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
        ax.plot(result.time, force, color=colour, lw=1.0, label=f"{label} (max {peak:.2f} N)")
        ax.axhline(mean, color=colour, ls=":", lw=1.6, label=f"{label} mean ({mean:.3f} N)")
        for event in result.events_of("detach"):
            if event.gripper == gripper:
                ax.plot(event.time, event.force, "x", color=colour, ms=8)
        margin = np.asarray(result.acceleration_margin, dtype=float)
        low.plot(result.time, np.where(np.isfinite(margin), margin, np.nan), color=colour, lw=1.0)
    low.axhline(0.0, color="0.4", ls="--", lw=0.8)
    low.set_ylabel("accel. margin\n[m/s$^2$]")
    low.set_xlabel("time [s]")
    low.grid(True, alpha=0.3)
    if holding_force is not None:
        ax.axhline(
            holding_force,
            color="0.4",
            ls="--",
            lw=1.0,
            label=f"holding force ({holding_force:g} N)",
        )
    ax.set_ylabel(f"ground reaction force, gripper {gripper} [N]")
    ax.set_xlim(0.0, max(float(r.time[-1]) for r in results))
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    if title:
        ax.set_title(title)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def skeleton(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Joint positions for drawing, world frame [m].

    Returns:
        The four hip (joint 1) positions (4, 3), and for each leg the polyline
        (4, 3): joints 1, 2, 3 and the gripper.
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


def snapshot_figure(
    result: SimulationResult,
    robot: Robot,
    terrain: Terrain,
    times: Sequence[float] | None = None,
    title: str = "",
    path: str | Path | None = None,
) -> Figure:
    """The robot on the terrain at several instants, one 3-D panel each.

    Args:
        result: a run.
        robot: the robot it simulated (for the forward kinematics).
        terrain: its terrain.
        times: the instants [s] (six evenly spread if None); each is drawn at the
            nearest logged sample.
        title: the figure title.
        path: a PNG file to write.
    """
    times = snapshot_times(result) if times is None else np.asarray(times, dtype=float)
    indices = [int(np.argmin(np.abs(result.time - t))) for t in times]
    base = result.q[:, :3]
    x_lo, x_hi = float(base[:, 0].min()) - 0.17, float(base[:, 0].max()) + 0.17
    y_lo, y_hi = float(base[:, 1].min()) - 0.17, float(base[:, 1].max()) + 0.17
    gx = np.linspace(x_lo, x_hi, 26)
    gy = np.linspace(y_lo, y_hi, 18)
    grid_x, grid_y = np.meshgrid(gx, gy)
    grid_z = np.asarray(terrain.height(grid_x.ravel(), grid_y.ravel())).reshape(grid_x.shape)
    z_lo = float(grid_z.min()) - 0.01
    z_hi = max(float(base[:, 2].max()), float(result.gripper_position[..., 2].max())) + 0.03
    columns = 3 if len(indices) > 4 else len(indices)
    rows = int(np.ceil(len(indices) / columns))
    # A fixed layout: constrained layout costs seconds on 3-D axes.
    fig = plt.figure(figsize=(4.2 * columns, 3.6 * rows + 0.6))
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.07, top=0.92, wspace=0.04, hspace=0.08)
    span = max(x_hi - x_lo, y_hi - y_lo)
    for panel, index in enumerate(indices, start=1):
        ax = fig.add_subplot(rows, columns, panel, projection="3d")
        ax.plot_wireframe(grid_x, grid_y, grid_z, color="0.55", lw=0.4, rstride=1, cstride=1)
        hips, legs = skeleton(robot, result.q[index])
        ring = np.vstack((hips, hips[:1]))
        ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color="0.15", lw=2.2)
        for points in legs:
            ax.plot(points[:, 0], points[:, 1], points[:, 2], color="tab:blue", lw=1.8)
            ax.scatter(*points[:-1].T, color="0.15", s=6, depthshade=False)
        states = result.gripper_state[index]
        tips = np.array([points[-1] for points in legs])
        ax.scatter(
            tips[:, 0],
            tips[:, 1],
            tips[:, 2],
            c=[STATE_COLOURS[int(s)] for s in states],
            s=28,
            depthshade=False,
            edgecolors="k",
            linewidths=0.4,
        )
        for number, tip in enumerate(tips, start=1):
            ax.text(tip[0], tip[1], tip[2] + 0.012, str(number), fontsize=7)
        ax.set_title(f"t = {result.time[index]:.2f} s", fontsize=9)
        ax.set_xlim(x_lo, x_lo + span)
        ax.set_ylim(y_lo, y_lo + span)
        ax.set_zlim(z_lo, z_hi)
        ax.set_box_aspect((1.0, 1.0, max(0.25, (z_hi - z_lo) / span)), zoom=1.1)
        ax.view_init(elev=22.0, azim=-60.0)
        ax.set_xlabel("x [m]", fontsize=7)
        ax.set_ylabel("y [m]", fontsize=7)
        ax.set_zlabel("z [m]", fontsize=7)
        ax.tick_params(labelsize=6)
    handles = [
        Line2D([], [], color=STATE_COLOURS[s], marker="o", ls="", label=STATE_NAMES[s])
        for s in STATE_COLOURS
    ]
    fig.legend(handles=handles, loc="lower center", ncols=3, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig
