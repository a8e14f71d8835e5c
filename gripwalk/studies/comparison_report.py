"""The paper's comparisons as tables and a report: summary.csv (:func:`write_summary_csv`),
the console table (:func:`format_table`) and report.md (:func:`report_markdown`).

Their numbers are :mod:`gripwalk.studies.paper_numbers`' (the paper's, and gripwalk's
beside them); the runs are :func:`~gripwalk.studies.comparisons.run_comparisons`'.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from gripwalk.analysis.results import SimulationResult
from gripwalk.scenario import Scenario
from gripwalk.studies.paper_numbers import (
    ANCHOR_RULE_TEXT,
    DEFINITIONS,
    PAPER_PEAK_GRIPPER,
    PAPER_PEAK_RUN,
    PAPER_PEAK_TIME,
    PAPER_VALUES,
    PEAK_TIME_TOLERANCE,
    PaperRun,
    Timeline,
    compare,
    outcomes,
    paper_runs,
    runs_by_key,
    timeline,
)

CSV_COLUMNS = (
    "run",
    "study",
    "label",
    "gripper",
    "mean_force",
    "max_force",
    "max_force_time",
    "detached",
    "detach_time",
    "goal_reached",
    "floating",
    "floating_time",
    "paper_max_force",
    "paper_max_force_time",
)


def _paper_max(run_key: str, gripper: int, runs: Mapping[str, PaperRun]) -> tuple[Any, Any]:
    """The paper's max force [N] and its time [s] for a run's row of a gripper (None
    where the paper gives none: other grippers, or no time)."""
    run = runs.get(run_key)
    if run is None or gripper != run.gripper:
        return None, None
    force = next((v.value for v in PAPER_VALUES if v.run == run_key and v.quantity == "max"), None)
    time = PAPER_PEAK_TIME if run_key == PAPER_PEAK_RUN and gripper == PAPER_PEAK_GRIPPER else None
    return force, time


def summary_rows(
    results: Mapping[str, SimulationResult], runs: Sequence[PaperRun] | None = None
) -> list[dict[str, Any]]:
    """One row per run and gripper (forces [N], times [s]), as written to summary.csv."""
    by_key = runs_by_key(runs)
    rows = []
    for key, result in results.items():
        s = result.summary()
        run = by_key.get(key)
        for k in range(4):
            paper = _paper_max(key, k + 1, by_key)
            rows.append(
                {
                    "run": key,
                    "study": run.study if run else "",
                    "label": run.label if run else "",
                    "gripper": k + 1,
                    "mean_force": s["mean_force"][k],
                    "max_force": s["max_force"][k],
                    "max_force_time": s["max_force_time"][k],
                    "detached": s["detached"][k],
                    "detach_time": s["detach_time"][k],
                    "goal_reached": s["goal_reached"],
                    "floating": s["floating"],
                    "floating_time": s["floating_time"],
                    "paper_max_force": paper[0],
                    "paper_max_force_time": paper[1],
                }
            )
    return rows


def write_summary_csv(
    results: Mapping[str, SimulationResult],
    path: str | Path,
    runs: Sequence[PaperRun] | None = None,
) -> Path:
    """Write summary.csv: one row per run and gripper (empty detach_time: none).

    ``floating_time`` is when the robot floated (empty: it did not); ``paper_max_force``
    and ``paper_max_force_time`` are the paper's max force [N] and its time [s] on the
    row of the gripper the paper reports (gripper 2 in Comparison I, 3 in II; the time
    only for T = 1 s, 1.5 s), empty elsewhere."""
    target = Path(path)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in summary_rows(results, runs):
        out = dict(row)
        for name in ("mean_force", "max_force", "max_force_time"):
            out[name] = repr(float(row[name]))
        for name in ("detach_time", "floating_time", "paper_max_force", "paper_max_force_time"):
            out[name] = "" if row[name] is None else repr(float(row[name]))
        for name in ("detached", "goal_reached", "floating"):
            out[name] = "true" if row[name] else "false"
        writer.writerow(out)
    target.write_text(buffer.getvalue(), encoding="utf-8")
    return target


def format_table(
    results: Mapping[str, SimulationResult], runs: Sequence[PaperRun] | None = None
) -> str:
    """The paper's numbers beside gripwalk's and the outcomes, as console text."""
    lines = [
        f"{'quantity':<42} {'paper [N]':>10} {'gripwalk [N]':>13} {'difference':>11}",
    ]
    for row in compare(results, runs):
        lines.append(
            f"{row.label:<42} {row.paper:10.3f} {row.gripwalk:13.3f} {100 * row.difference:+10.1f}%"
        )
    lines.append("")
    for outcome in outcomes(results, runs):
        mark = "reproduced" if outcome.reproduced else "NOT reproduced"
        lines.append(f"[{mark}] {outcome.statement} ({outcome.detail})")
    return "\n".join(lines)


def report_markdown(
    results: Mapping[str, SimulationResult],
    runs: Sequence[PaperRun] | None = None,
    figures: Mapping[str, str] | None = None,
    notes: Sequence[str] = (),
) -> str:
    """report.md: setup, definitions, the numbers table, the outcomes, the figures."""
    runs = list(runs) if runs is not None else paper_runs()
    first = runs[0].scenario
    robot_mass, damping, armature = _robot_figures(first)
    from gripwalk.engine.assembly import make_controller

    pd = make_controller(first)  # the gains: the scenario's, or its robot's
    lines = [
        "# gripwalk against the paper: Comparisons I and II",
        "",
        "Ribeiro et al., *Analysis of Motion Control for a Quadruped Ground-Gripping Robot "
        "for Minor Body Exploration on Uneven Terrain*, Section 5 (its text and Figs. 8-10; "
        "the values are in `gripwalk/studies/paper_numbers.py`, `PAPER_VALUES`).",
        "",
        "## Setup",
        "",
        f"- terrain: seeded fractal, seed {first.seed}, RMS roughness "
        f"{100 * first.terrain_roughness:g} cm, Hurst exponent {first.terrain_hurst:g}",
        f"- gravity {first.gravity[2]:g} m/s^2; K_s = {first.stiffness:g} N/m, "
        f"D_s = {first.damping:g} N s/m; holding force {first.holding_force:g} N "
        f"(rule: {first.detachment}); k_p = {pd.kp:g}, k_d = {pd.kd:g}",
        f'- anchor rule: "{first.anchor}": '
        f"{ANCHOR_RULE_TEXT.get(first.anchor, 'see gripwalk.world.contact')}",
        "- ground contact: "
        + (
            "on (a gripper that holds nothing is pushed out of the terrain along its "
            "normal, one-sided K_s, D_s)"
            if first.ground_contact
            else "off (grippers that hold nothing pass through the terrain)"
        ),
        f"- robot: {first.urdf or 'the calibrated quadruped of robot_description/'} "
        f"({robot_mass:.3f} kg)",
        f"- joints: viscous damping {damping:g} N m s/rad, rotor armature {armature:g} kg m^2 "
        "(the leg joints', the largest if they differ; passive, beside the PD torque of "
        "Eq. (5))",
        f"- integration: {first.integrator}, dt = {first.dt:g} s",
        "",
        "| run | study | trajectory | period [s] | cycles | goal [cm] |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for run in runs:
        sc = run.scenario
        lines.append(
            f"| {run.key} | {run.study} | {sc.trajectory} | {sc.period:g} | {sc.cycles} | "
            f"{100 * sc.goal:g} |"
        )
    lines += [
        "",
        "## Definitions",
        "",
        f"- **mean**: {DEFINITIONS['mean']}.",
        f"- **max**: {DEFINITIONS['max']}.",
        "- difference: (gripwalk - paper) / paper.",
        "",
        "## The paper's numbers",
        "",
        "| quantity | paper [N] | gripwalk [N] | difference | paper source |",
        "| --- | --- | --- | --- | --- |",
    ]
    for row in compare(results, runs):
        lines.append(
            f"| {row.label} | {row.paper:.3f} | {row.gripwalk:.3f} | "
            f"{100 * row.difference:+.1f} % | {row.source} |"
        )
    lines += [
        "",
        "## Qualitative outcomes",
        "",
        "| outcome | reproduced | gripwalk |",
        "| --- | --- | --- |",
    ]
    for outcome in outcomes(results, runs):
        lines.append(
            f"| {outcome.statement} | {'yes' if outcome.reproduced else '**no**'} | "
            f"{outcome.detail} |"
        )
    lines += ["", *timeline_markdown(timeline(results, runs))]
    lines += [
        "",
        "## Every gripper",
        "",
        "| run | gripper | mean [N] | max [N] | at t [s] | detached | goal | floating |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in summary_rows(results, runs):
        det = "no" if row["detach_time"] is None else f"at {row['detach_time']:.3f} s"
        lines.append(
            f"| {row['run']} | {row['gripper']} | {row['mean_force']:.4f} | "
            f"{row['max_force']:.4f} | {row['max_force_time']:.3f} | {det} | "
            f"{'yes' if row['goal_reached'] else 'no'} | {'yes' if row['floating'] else 'no'} |"
        )
    if figures:
        lines += ["", "## Figures", ""]
        for caption, name in figures.items():
            lines.append(f"- {caption}: ![{caption}]({name})")
    if notes:
        lines += ["", "## Notes", ""]
        lines += [f"- {note}" for note in notes]
    return "\n".join(lines) + "\n"


def _seconds(t: float | None) -> str:
    return "no" if t is None else f"{t:.3f} s"


def timeline_markdown(tl: Timeline) -> list[str]:
    """The report's section on the T = 1 s timeline (:func:`timeline`), as lines."""
    touch = ", ".join(f"{t:g}" for t in tl.touchdowns)
    which = tl.touchdown_of(tl.peak_time)
    paper_which = tl.touchdown_of(tl.paper_time)
    on = "its " + _ordinal(which) + " touch-down" if which else "no touch-down"
    lines = [
        "## The T = 1 s timeline",
        "",
        f"Gripper {tl.gripper} touches down at {touch} s. The paper's peak, "
        f"{tl.paper_force:g} N at {tl.paper_time:g} s (Sec. 5.3), is its "
        f"{_ordinal(paper_which)} touch-down; the paper gives no detachment times "
        '("all grippers presented a similar behavior with high external forces, gradually '
        'detaching the robot from the ground").',
        "",
        "| event | paper | gripwalk |",
        "| --- | --- | --- |",
        f"| largest force of gripper {tl.gripper} | {tl.paper_force:g} N at "
        f"{tl.paper_time:g} s | {tl.peak_force:.3f} N at {tl.peak_time:.3f} s ({on}; "
        f"{tl.offset:+.3f} s from the paper's) |",
    ]
    for k, t in enumerate(tl.detach_times):
        lines.append(f'| gripper {k + 1} detaches | not given ("gradually") | {_seconds(t)} |')
    lines.append(f"| the robot floats | yes, time not given | {_seconds(tl.floating_time)} |")
    verdict = "within" if tl.on_time else "not within"
    lines += [
        "",
        f"gripwalk's peak is {verdict} {PEAK_TIME_TOLERANCE:g} s of the paper's "
        f'{tl.paper_time:g} s. `robot_description/README.md` (section "The T = 1 s '
        'timeline") gives why, with the runs (`scripts/timeline.py`).',
    ]
    return lines


def _ordinal(n: int | None) -> str:
    if n is None:
        return "no"
    return {1: "first", 2: "second", 3: "third", 4: "fourth"}.get(n, f"{n}th")


def _robot_figures(scenario: Scenario) -> tuple[float, float, float]:
    """The robot's mass [kg] and the damping and armature its leg joints run with."""
    from gripwalk.engine.simulation import scenario_dynamics
    from gripwalk.model.robot import load_robot

    robot = load_robot(scenario.urdf, scenario.legs, robot=scenario.robot)
    dyn = scenario_dynamics(scenario, robot)
    joints = robot.joint_v_index
    return robot.mass, float(dyn.damping[joints].max()), float(dyn.model.armature[joints].max())
