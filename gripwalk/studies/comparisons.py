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

The mean and max forces are those of :mod:`gripwalk.analysis.results` (:data:`DEFINITIONS`).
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

from gripwalk.analysis.results import SimulationResult
from gripwalk.plan.gait import CrawlGait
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

#: The paper's T = 1 s timeline (Sec. 5.3): "the peak ground reaction force is observed as
#: 7.54 N at 1.5 s" (gripper 3, Fig. 12), then "all grippers presented a similar behavior
#: with high external forces, gradually detaching the robot from the ground". With the
#: sequence 1-3-4-2 and T = 1 s, gripper 3 touches down at 0.5, 1.5, 2.5 and 3.5 s: the
#: paper's peak is its second touch-down. The paper gives no detachment times.
PAPER_PEAK_RUN = "comparison_2_T1"
PAPER_PEAK_GRIPPER = 3
PAPER_PEAK_FORCE = 7.54
PAPER_PEAK_TIME = 1.5
#: How close to the paper's 1.5 s gripwalk's peak must fall to count as on its timeline [s].
PEAK_TIME_TOLERANCE = 0.1


@dataclass(frozen=True)
class Timeline:
    """When the T = 1 s walk fails, gripwalk's against the paper's (:func:`timeline`).

    Attributes:
        gripper: the gripper the paper reports (3).
        paper_time: the paper's time of its largest force [s] (1.5).
        paper_force: the paper's largest force [N] (7.54).
        peak_time: gripwalk's time of that gripper's largest force [s].
        peak_force: gripwalk's largest force of that gripper [N].
        touchdowns: the planned touch-down times of that gripper [s].
        detach_times: per gripper (1 to 4), when it detached [s] (None: it held).
        floating_time: when the robot floated [s] (None: it did not).
    """

    gripper: int
    paper_time: float
    paper_force: float
    peak_time: float
    peak_force: float
    touchdowns: tuple[float, ...]
    detach_times: tuple[float | None, ...]
    floating_time: float | None

    @property
    def offset(self) -> float:
        """gripwalk's peak time less the paper's [s]."""
        return self.peak_time - self.paper_time

    @property
    def on_time(self) -> bool:
        """Whether gripwalk's peak is within :data:`PEAK_TIME_TOLERANCE` of the paper's."""
        return abs(self.offset) <= PEAK_TIME_TOLERANCE

    def touchdown_of(self, time: float) -> int | None:
        """Which touch-down (1-based) of the gripper ``time`` [s] falls on (within a
        hundredth of a period after it), None if none."""
        period = self.touchdowns[1] - self.touchdowns[0] if len(self.touchdowns) > 1 else 1.0
        for k, t in enumerate(self.touchdowns):
            if t - 1e-9 <= time <= t + 0.01 * period + 1e-9:
                return k + 1
        return None


def timeline(
    results: Mapping[str, SimulationResult], runs: Sequence[PaperRun] | None = None
) -> Timeline:
    """The T = 1 s run's timeline beside the paper's: the time of gripper 3's largest
    force, its touch-downs, every gripper's detachment and the floating."""
    run = _runs_by_key(runs)[PAPER_PEAK_RUN]
    result = results[PAPER_PEAK_RUN]
    s = result.summary()
    k = run.gripper - 1
    touchdowns = tuple(
        float(t_end)
        for leg, _, _, t_end in run.scenario.part(CrawlGait).swing_intervals()
        if leg == run.gripper
    )
    return Timeline(
        gripper=run.gripper,
        paper_time=PAPER_PEAK_TIME,
        paper_force=PAPER_PEAK_FORCE,
        peak_time=float(s["max_force_time"][k]),
        peak_force=float(s["max_force"][k]),
        touchdowns=touchdowns,
        detach_times=tuple(None if t is None else float(t) for t in s["detach_time"]),
        floating_time=None if s["floating_time"] is None else float(s["floating_time"]),
    )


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
    from gripwalk.engine.simulation import simulate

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
        progress: show the progress: a tqdm bar (in simulated seconds) on a terminal,
            one line per finished run elsewhere (a log file).
        on_done: called with each run and its result as it finishes.

    Returns:
        The results keyed by run key, in the order of ``runs``.
    """
    from gripwalk.progress import stage_progress

    runs = list(runs) if runs is not None else paper_runs()
    workers = default_workers(len(runs)) if workers is None else max(1, int(workers))
    total = sum(r.scenario.duration + r.scenario.settle_time for r in runs)
    results: dict[str, SimulationResult] = {}
    with stage_progress(
        round(total, 2),
        "paper comparisons",
        "simulated s",
        progress,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} simulated s [{elapsed}<{remaining}]",
    ) as bar:

        def finished(run: PaperRun, result: SimulationResult) -> None:
            results[run.key] = result
            bar.set_postfix_str(run.key, refresh=False)
            bar.update(round(run.scenario.duration + run.scenario.settle_time, 2))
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
    by_key = _runs_by_key(runs)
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
        "the values are in `gripwalk/studies/comparisons.py`, `PAPER_VALUES`).",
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
