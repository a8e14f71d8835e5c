"""One figure of one run: what ``gripwalk plot RESULT.npz`` draws.

Panels, top to bottom, on one time axis [s] (:data:`PANELS`):

- ``forces``: each gripper's ground reaction force ``|F_e|`` [N] against the holding
  force (under a holding envelope, ``detachment="envelope"``: the use of its grip,
  1 = it breaks);
- ``swing``: each gripper's height z [m] (solid) against its plan (dashed): the
  swings' shapes;
- ``torques``: the joint torques [N m] of the chosen grippers' legs, with the limit;
- ``base``: the base position x, y, z [m] (solid) against its plan (dashed);
- ``tracking``: each leg's joint tracking error ``|q - q_desired|`` [rad];
- ``margin``: the gravito-inertial acceleration margin [m/s^2]
  (:mod:`gripwalk.analysis.stability`; a gap where fewer than two grippers hold).

Events are marked on every panel: a detachment (red), a missed grasp (orange), the
robot floating (black, from then on shaded) and touch-downs (faint grey).

With ``beside`` (``gripwalk plot RESULT.npz --beside OTHER.npz``), a second run's
panels stand in a second column, each row on one scale: an optimised gait beside
the spline, say.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gripwalk.analysis.results import SimulationResult
from gripwalk.errors import ConfigurationError
from gripwalk.viz.panels import PANELS, parse_grippers, parse_panels  # noqa: F401 (re-exported)
from gripwalk.viz.style import PAGE_WIDTH, new_figure, save, styled

#: One colour per gripper (1..4).
GRIPPER_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
#: The joints of a leg (two to four), from the body outwards.
JOINT_STYLES = ("-", "--", ":", "-.")
#: How each marked event is drawn: colour, line style, width, transparency, legend label.
EVENT_STYLES = {
    "detach": ("tab:red", "-", 1.0, 0.9, "detach"),
    "miss": ("darkorange", "--", 1.0, 0.9, "missed grasp"),
    "floating": ("black", "-.", 1.0, 0.9, "floating"),
    "touchdown": ("0.6", "-", 0.5, 0.35, "touch-down"),
}
#: The height of each panel [in].
PANEL_HEIGHT = 1.35


@styled
def run_figure(
    result: SimulationResult,
    panels: Sequence[str] = PANELS,
    grippers: Sequence[int] | None = None,
    title: str | None = None,
    path: str | Path | None = None,
    beside: SimulationResult | None = None,
) -> Figure:
    """The chosen panels of one run, one above the other, events marked.

    Args:
        result: the run.
        panels: names from :data:`PANELS`, drawn in that order.
        grippers: gripper numbers (1-based) to draw (default: all).
        title: the figure title (default: the scenario's name).
        path: a .png, .svg or .pdf file to write.
        beside: a second run (of as many grippers), drawn in a second column, each
            row's scale shared; each column is headed by its run's name and swing.

    Returns:
        The figure (Agg canvas, nothing shown).

    Raises:
        ConfigurationError: an unknown panel or gripper.
    """
    panels = parse_panels(",".join(panels))
    count = result.gripper_force.shape[1]
    grippers = tuple(range(1, count + 1)) if grippers is None else tuple(grippers)
    parse_grippers(",".join(str(g) for g in grippers), count)
    runs = [result] if beside is None else [result, beside]
    if beside is not None and beside.gripper_force.shape[1] != count:
        raise ConfigurationError(
            f"beside: a run of {beside.gripper_force.shape[1]} grippers cannot stand beside "
            f"one of {count}"
        )
    width = PAGE_WIDTH * (1.0 if beside is None else 1.7)
    fig = new_figure(width, 0.55 + PANEL_HEIGHT * len(panels))
    # (each column on its run's time axis, each row on one scale)
    axes = fig.subplots(len(panels), len(runs), sharex="col", sharey="row", squeeze=False)
    for column, run in enumerate(runs):
        time = np.asarray(run.time, dtype=float)
        for ax, name in zip(axes[:, column], panels, strict=True):
            _DRAW[name](ax, run, grippers)
            _mark_events(ax, run, grippers)
            ax.set_xlim(float(time[0]), float(time[-1]))
            if column == len(runs) - 1:
                ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0))
            if column > 0:
                ax.set_ylabel("")
        axes[-1, column].set_xlabel("time [s]")
        if beside is not None:
            axes[0, column].set_title(run_label(run), fontsize="medium")
    handles = [
        Line2D([], [], color=c, ls=ls, lw=lw, alpha=a, label=label)
        for c, ls, lw, a, label in EVENT_STYLES.values()
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles))
    name = result.scenario.get("name", "run")
    shown = f"gripper{'s' * (len(grippers) > 1)} {', '.join(map(str, grippers))}"
    if beside is not None and beside.scenario.get("name", "run") != name:
        name = "two runs"  # (each column's title names its run)
    fig.suptitle(title if title is not None else f"{name}: {shown}")
    if path is not None:
        save(fig, path)
    return fig


def run_label(result: SimulationResult) -> str:
    """A run's name, the swing it walked and its period: "comparison_2_T1: spline, T = 1
    s", or "...: swing shape of one's own, ..." (a ``swing_shape``)."""
    scenario = result.scenario
    swing = (
        "swing shape of one's own"
        if scenario.get("swing_shape") is not None
        else str(scenario.get("trajectory", "spline"))
    )
    period = scenario.get("period")
    at = "" if period is None else f", T = {float(period):g} s"
    return f"{scenario.get('name', 'run')}: {swing}{at}"


def _forces(ax, result: SimulationResult, grippers) -> None:
    envelope = result.scenario.get("detachment") == "envelope"
    if envelope:
        use = np.asarray(result.grip_use, dtype=float)
        for g in grippers:
            ax.plot(result.time, use[:, g - 1], color=GRIPPER_COLOURS[g - 1], label=f"gripper {g}")
        ax.axhline(1.0, color="tab:red", ls="--", lw=0.8, label="grip breaks")
        ax.set_ylabel("grip use [-]")
    else:
        force = result.gripper_force_norm
        for g in grippers:
            ax.plot(
                result.time, force[:, g - 1], color=GRIPPER_COLOURS[g - 1], label=f"gripper {g}"
            )
        holding = result.scenario.get("holding_force")
        if holding is not None:
            ax.axhline(holding, color="tab:red", ls="--", lw=0.8, label=f"holding {holding:g} N")
        ax.set_ylabel("|F| [N]")
    ax.set_ylim(bottom=0.0)


def _swing(ax, result: SimulationResult, grippers) -> None:
    actual = np.asarray(result.gripper_position, dtype=float)
    plan = np.asarray(result.gripper_position_desired, dtype=float)
    for g in grippers:
        colour = GRIPPER_COLOURS[g - 1]
        ax.plot(result.time, actual[:, g - 1, 2], color=colour, label=f"gripper {g}")
        ax.plot(result.time, plan[:, g - 1, 2], color=colour, ls="--", lw=0.8)
    ax.plot([], [], color="0.3", ls="--", lw=0.8, label="plan")
    ax.set_ylabel("gripper z [m]")


def _torques(ax, result: SimulationResult, grippers) -> None:
    torque = np.asarray(result.torque, dtype=float)
    per_leg = torque.shape[1] // 4  # the legs' joints alike (gripwalk.model.legs)
    styles = JOINT_STYLES[:per_leg]
    for g in grippers:
        for j, style in enumerate(styles):
            ax.plot(
                result.time,
                torque[:, per_leg * (g - 1) + j],
                color=GRIPPER_COLOURS[g - 1],
                ls=style,
                lw=0.8,
                label=f"leg {g}" if j == 0 else None,
            )
    for j, style in enumerate(styles):
        ax.plot([], [], color="0.3", ls=style, lw=0.8, label=f"joint {j + 1}")
    limit = result.scenario.get("torque_limit")
    if limit is not None and np.isfinite(limit):
        peak = float(np.nanmax(np.abs(torque))) if torque.size else 0.0
        if peak > 0.5 * limit:  # a limit far above the torques would flatten them
            for sign in (1.0, -1.0):
                ax.axhline(sign * limit, color="0.4", ls="--", lw=0.8)
    ax.set_ylabel("torque [N m]")


def _base(ax, result: SimulationResult, grippers) -> None:
    actual = result.base_position
    plan = np.asarray(result.base_position_desired, dtype=float)
    for k, (axis, colour) in enumerate(
        zip("xyz", ("tab:blue", "tab:green", "tab:red"), strict=True)
    ):
        ax.plot(result.time, actual[:, k], color=colour, label=axis)
        ax.plot(result.time, plan[:, k], color=colour, ls="--", lw=0.8)
    ax.plot([], [], color="0.3", ls="--", lw=0.8, label="plan")
    ax.set_ylabel("base position [m]")


def _tracking(ax, result: SimulationResult, grippers) -> None:
    error = np.asarray(result.joint_angles, dtype=float) - np.asarray(result.q_desired)
    per_leg = error.shape[1] // 4
    for g in grippers:
        leg = np.linalg.norm(error[:, per_leg * (g - 1) : per_leg * g], axis=1)
        ax.plot(result.time, leg, color=GRIPPER_COLOURS[g - 1], label=f"leg {g}")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("|q - q_d| [rad]")


def _margin(ax, result: SimulationResult, grippers) -> None:
    margin = np.asarray(result.acceleration_margin, dtype=float)
    ax.plot(
        result.time, np.where(np.isfinite(margin), margin, np.nan), color="0.15", label="margin"
    )
    ax.axhline(0.0, color="tab:red", ls="--", lw=0.8, label="tumbles")
    ax.set_ylabel("accel. margin [m/s$^2$]")


_DRAW = {
    "forces": _forces,
    "swing": _swing,
    "torques": _torques,
    "base": _base,
    "tracking": _tracking,
    "margin": _margin,
}


def _mark_events(ax, result: SimulationResult, grippers) -> None:
    for kind in ("touchdown", "miss", "detach"):
        colour, style, width, alpha, _ = EVENT_STYLES[kind]
        for event in result.events_of(kind):
            if event.gripper is None or event.gripper in grippers:
                ax.axvline(event.time, color=colour, ls=style, lw=width, alpha=alpha, zorder=0.5)
    floating = result.events_of("floating")
    if floating:
        colour, style, width, alpha, _ = EVENT_STYLES["floating"]
        start = floating[0].time
        ax.axvline(start, color=colour, ls=style, lw=width, alpha=alpha)
        ax.axvspan(start, float(result.time[-1]), color="0.5", alpha=0.08, lw=0)
