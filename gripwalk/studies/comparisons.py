"""The paper's two comparisons (Sections 5.2 and 5.3), run and set beside its numbers.

Comparison I: spline against linear trajectories, T = 4 s, 2 cycles, goal 10 cm;
the paper reports gripper 2. Comparison II: spline trajectories, T = 2 s against
T = 1 s, 4 cycles, goal 20 cm; the paper reports gripper 3. All four runs walk
on the same seeded fractal terrain::

    from gripwalk.studies.comparisons import paper_runs, run_comparisons, compare

    runs = paper_runs(seed=0)
    results = run_comparisons(runs)          # {run key: SimulationResult}
    for row in compare(results):
        print(row.label, row.paper, row.gripwalk, row.difference)

The mean and max forces are those of :mod:`gripwalk.results` (:data:`DEFINITIONS`).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripwalk.results import SimulationResult
from gripwalk.scenario import Scenario

#: The metric definitions, written once (report, CSV, tests).
DEFINITIONS = {
    "mean": "mean force of a gripper: the time average of the norm |F_e| of the ground's "
    "force on it over the whole run: Eq. (2) while it holds; while it swings or after it "
    "detaches, the ground contact's push where it touches the terrain, else zero "
    "(statistics over every time step, not the decimated log)",
    "max": "max force of a gripper: the largest |F_e| at any time step of the run",
}

#: What each anchor rule (``Scenario.anchor``) means, as the report states it.
ANCHOR_RULE_TEXT = {
    "foothold": "the spring's rest point x_c of Eq. (2) is the planned grasp point on the "
    'terrain (the paper\'s "contact point"), so a gripper that touches down off its '
    "foothold (PD tracking lag) is pulled onto it with a jump of force at touch-down",
    "gripper": "the spring's rest point x_c of Eq. (2) is where the gripper is when it "
    "attaches, so its force rises from zero at each touch-down",
}


@dataclass(frozen=True)
class PaperRun:
    """One of the paper's four simulations.

    Attributes:
        key: short name ("comparison_1_spline", ...).
        study: "I" or "II".
        label: what the paper calls it ("spline", "linear", "T = 2 s", "T = 1 s").
        scenario: the scenario.
        gripper: the gripper the paper reports (1..4).
    """

    key: str
    study: str
    label: str
    scenario: Scenario
    gripper: int


@dataclass(frozen=True)
class PaperValue:
    """A number of the paper's Section 5 (its text and Figs. 8-10).

    Attributes:
        run: key of the run.
        quantity: "mean" or "max" force [N].
        value: the paper's value [N].
        source: where it is in the paper.
    """

    run: str
    quantity: str
    value: float
    source: str


@dataclass(frozen=True)
class Comparison:
    """A paper number beside gripwalk's.

    Attributes:
        label: e.g. "I, linear, mean force, gripper 2".
        paper: the paper's value [N].
        gripwalk: gripwalk's value [N].
        source: where the paper's value is.
    """

    label: str
    run: str
    quantity: str
    gripper: int
    paper: float
    gripwalk: float
    source: str

    @property
    def difference(self) -> float:
        """Relative difference (gripwalk - paper) / paper."""
        return (self.gripwalk - self.paper) / self.paper


@dataclass(frozen=True)
class Outcome:
    """A qualitative result of the paper and whether gripwalk reproduces it."""

    name: str
    statement: str
    reproduced: bool
    detail: str


#: The paper's six numbers (paper Sections 5.2 and 5.3).
PAPER_VALUES: tuple[PaperValue, ...] = (
    PaperValue("comparison_1_linear", "mean", 0.084, "Sec. 5.2, Fig. 10"),
    PaperValue("comparison_1_spline", "mean", 0.028, "Sec. 5.2, Fig. 10 (-66.4 %)"),
    PaperValue("comparison_1_linear", "max", 1.25, "Sec. 5.2, Fig. 10"),
    PaperValue("comparison_1_spline", "max", 0.48, "Sec. 5.2, Fig. 10 (-61.6 %)"),
    PaperValue("comparison_2_T2", "max", 2.89, "Sec. 5.3, Fig. 12"),
    PaperValue("comparison_2_T1", "max", 7.54, "Sec. 5.3, Fig. 12 (at t = 1.5 s)"),
)

RUN_KEYS = ("comparison_1_spline", "comparison_1_linear", "comparison_2_T2", "comparison_2_T1")


def paper_runs(**changes: Any) -> list[PaperRun]:
    """The paper's four runs; ``changes`` (seed, dt, urdf, ...) apply to all of them."""
    return [
        PaperRun(
            "comparison_1_spline",
            "I",
            "spline",
            Scenario.paper_comparison_1("spline", **changes),
            2,
        ),
        PaperRun(
            "comparison_1_linear",
            "I",
            "linear",
            Scenario.paper_comparison_1("linear", **changes),
            2,
        ),
        PaperRun(
            "comparison_2_T2", "II", "T = 2 s", Scenario.paper_comparison_2(2.0, **changes), 3
        ),
        PaperRun(
            "comparison_2_T1", "II", "T = 1 s", Scenario.paper_comparison_2(1.0, **changes), 3
        ),
    ]


def _simulate(scenario: Scenario) -> SimulationResult:
    from gripwalk.simulation import simulate

    return simulate(scenario)


def default_workers(jobs: int) -> int:
    """Worker processes for ``jobs`` simulations: one per usable CPU, at most ``jobs``."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (not Linux)
        cpus = os.cpu_count() or 1
    return max(1, min(jobs, cpus))


def run_comparisons(
    runs: Sequence[PaperRun] | None = None,
    workers: int | None = None,
    progress: bool = True,
    on_done: Callable[[PaperRun, SimulationResult], None] | None = None,
) -> dict[str, SimulationResult]:
    """Simulate the runs, in parallel processes when there are two or more CPUs.

    Every simulation is deterministic, so the results do not depend on
    ``workers`` nor on the order in which runs finish.

    Args:
        runs: the runs (the paper's four if None).
        workers: processes; one per CPU up to the number of runs if None; 1 runs
            everything in this process.
        progress: show a tqdm progress bar (in simulated seconds).
        on_done: called with each run and its result as it finishes.

    Returns:
        The results keyed by run key, in the order of ``runs``.
    """
    from tqdm import tqdm

    runs = list(runs) if runs is not None else paper_runs()
    workers = default_workers(len(runs)) if workers is None else max(1, int(workers))
    total = sum(r.scenario.duration + r.scenario.settle_time for r in runs)
    results: dict[str, SimulationResult] = {}
    with tqdm(
        total=round(total, 2),
        unit="s sim",
        desc="paper comparisons",
        disable=not progress,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} simulated s [{elapsed}<{remaining}]",
    ) as bar:

        def finished(run: PaperRun, result: SimulationResult) -> None:
            results[run.key] = result
            bar.update(round(run.scenario.duration + run.scenario.settle_time, 2))
            bar.set_postfix_str(run.key)
            if on_done is not None:
                on_done(run, result)

        if workers == 1:
            for run in runs:
                finished(run, _simulate(run.scenario))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = {pool.submit(_simulate, run.scenario): run for run in runs}
                for future in as_completed(futures):
                    finished(futures[future], future.result())
    return {run.key: results[run.key] for run in runs}


def _runs_by_key(runs: Sequence[PaperRun] | None) -> dict[str, PaperRun]:
    return {r.key: r for r in (runs if runs is not None else paper_runs())}


def compare(
    results: Mapping[str, SimulationResult], runs: Sequence[PaperRun] | None = None
) -> list[Comparison]:
    """The paper's six numbers beside gripwalk's (the gripper the paper reports)."""
    by_key = _runs_by_key(runs)
    rows = []
    for ref in PAPER_VALUES:
        run = by_key[ref.run]
        summary = results[ref.run].summary()
        value = summary[f"{ref.quantity}_force"][run.gripper - 1]
        rows.append(
            Comparison(
                label=f"{run.study}, {run.label}: {ref.quantity} force, gripper {run.gripper}",
                run=ref.run,
                quantity=ref.quantity,
                gripper=run.gripper,
                paper=ref.value,
                gripwalk=float(value),
                source=ref.source,
            )
        )
    return rows


#: The paper's reductions by the spline, Comparison I, gripper 2 (Sec. 5.2): -66.4 % of
#: the mean force (0.084 -> 0.028 N), -61.6 % of the max force (1.25 -> 0.48 N).
PAPER_REDUCTION = {"mean": -0.664, "max": -0.616}


def _reduction(spline: float, linear: float, paper: float) -> str:
    if not linear > 0:
        return ""
    return f", {100 * (linear - spline) / linear:.1f} % less; the paper: {-100 * paper:.1f} % less"


#: The names of the paper's five qualitative outcomes, in the order of :func:`outcomes`.
OUTCOME_NAMES = (
    "spline_lowers_mean",
    "spline_lowers_max",
    "both_reach_goal",
    "slow_holds",
    "fast_floats",
)


def outcomes(
    results: Mapping[str, SimulationResult], runs: Sequence[PaperRun] | None = None
) -> list[Outcome]:
    """The paper's five qualitative outcomes, reproduced or not."""
    return outcomes_of({key: results[key].summary() for key in RUN_KEYS}, runs)


def outcomes_of(
    summaries: Mapping[str, Mapping[str, Any]], runs: Sequence[PaperRun] | None = None
) -> list[Outcome]:
    """:func:`outcomes` from the runs' summaries (``SimulationResult.summary()``), keyed
    by run key."""
    by_key = _runs_by_key(runs)
    s = summaries
    g1 = by_key["comparison_1_spline"].gripper - 1
    spline, linear = s["comparison_1_spline"], s["comparison_1_linear"]
    slow, fast = s["comparison_2_T2"], s["comparison_2_T1"]
    detached_fast = [k + 1 for k, d in enumerate(fast["detached"]) if d]
    return [
        Outcome(
            "spline_lowers_mean",
            "Comparison I: the spline lowers the mean force of gripper 2",
            spline["mean_force"][g1] < linear["mean_force"][g1],
            f"{spline['mean_force'][g1]:.4f} N against {linear['mean_force'][g1]:.4f} N"
            + _reduction(
                spline["mean_force"][g1], linear["mean_force"][g1], PAPER_REDUCTION["mean"]
            ),
        ),
        Outcome(
            "spline_lowers_max",
            "Comparison I: the spline lowers the max force of gripper 2",
            spline["max_force"][g1] < linear["max_force"][g1],
            f"{spline['max_force'][g1]:.4f} N against {linear['max_force'][g1]:.4f} N"
            + _reduction(spline["max_force"][g1], linear["max_force"][g1], PAPER_REDUCTION["max"]),
        ),
        Outcome(
            "both_reach_goal",
            "Comparison I: both trajectory shapes reach the goal 10 cm ahead",
            spline["goal_reached"] and linear["goal_reached"],
            f"spline {100 * spline['distance']:.2f} cm, linear {100 * linear['distance']:.2f} cm",
        ),
        Outcome(
            "slow_holds",
            "Comparison II: at T = 2 s no gripper detaches and the robot reaches the goal",
            not any(slow["detached"]) and slow["goal_reached"] and not slow["floating"],
            f"largest force {max(slow['max_force']):.3f} N, "
            f"{100 * slow['distance']:.2f} cm walked, "
            + ("goal reached" if slow["goal_reached"] else "goal NOT reached"),
        ),
        Outcome(
            "fast_floats",
            "Comparison II: at T = 1 s grippers detach and the robot floats away",
            bool(detached_fast) and fast["floating"],
            (
                "detached: "
                + (", ".join(f"{g} at {fast['detach_time'][g - 1]:.3f} s" for g in detached_fast))
                if detached_fast
                else "no gripper detaches"
            )
            + (
                f"; floating from {fast['floating_time']:.3f} s"
                if fast["floating"]
                else "; the robot does not float"
            ),
        ),
    ]


# --- tables ------------------------------------------------------------------------------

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
)


def summary_rows(
    results: Mapping[str, SimulationResult], runs: Sequence[PaperRun] | None = None
) -> list[dict[str, Any]]:
    """One row per run and gripper (forces [N], times [s]), as written to summary.csv."""
    by_key = _runs_by_key(runs)
    rows = []
    for key, result in results.items():
        s = result.summary()
        run = by_key.get(key)
        for k in range(4):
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
                }
            )
    return rows


def write_summary_csv(
    results: Mapping[str, SimulationResult],
    path: str | Path,
    runs: Sequence[PaperRun] | None = None,
) -> Path:
    """Write summary.csv: one row per run and gripper (empty detach_time: none)."""
    target = Path(path)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in summary_rows(results, runs):
        out = dict(row)
        for name in ("mean_force", "max_force", "max_force_time"):
            out[name] = repr(float(row[name]))
        out["detach_time"] = "" if row["detach_time"] is None else repr(float(row["detach_time"]))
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
    lines = [
        "# gripwalk against the paper: Comparisons I and II",
        "",
        "Ribeiro et al., *Analysis of Motion Control for a Quadruped Ground-Gripping Robot "
        "for Minor Body Exploration on Uneven Terrain*, Section 5 (its text and Figs. 8-10; "
        "the values are in `gripwalk/studies/comparisons.py`, `PAPER_VALUES`).",
        "",
        "## Setup",
        "",
        f"- terrain: seeded fractal, seed {first.seed}, RMS roughness "
        f"{100 * first.terrain_roughness:g} cm, Hurst exponent {first.terrain_hurst:g}",
        f"- gravity {first.gravity[2]:g} m/s^2; K_s = {first.stiffness:g} N/m, "
        f"D_s = {first.damping:g} N s/m; holding force {first.holding_force:g} N "
        f"(rule: {first.detachment}); k_p = {first.kp:g}, k_d = {first.kd:g}",
        f'- anchor rule: "{first.anchor}": '
        f"{ANCHOR_RULE_TEXT.get(first.anchor, 'see gripwalk.contact')}",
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


def _robot_figures(scenario: Scenario) -> tuple[float, float, float]:
    """The robot's mass [kg] and the damping and armature its leg joints run with."""
    from gripwalk.robot import load_robot
    from gripwalk.simulation import scenario_dynamics

    robot = load_robot(scenario.urdf, scenario.legs, robot=scenario.robot)
    dyn = scenario_dynamics(scenario, robot)
    joints = robot.joint_v_index
    return robot.mass, float(dyn.damping[joints].max()), float(dyn.model.armature[joints].max())
