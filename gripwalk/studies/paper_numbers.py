"""The paper's four runs and its numbers (Sections 5.2 and 5.3), and gripwalk's set
beside them: the six forces (:func:`compare`), the five qualitative outcomes
(:func:`outcomes`) and the T = 1 s timeline (:func:`timeline`).

The runs are simulated by :func:`~gripwalk.studies.comparisons.run_comparisons`; the
tables and the report are :mod:`gripwalk.studies.comparison_report`'s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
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
    run = runs_by_key(runs)[PAPER_PEAK_RUN]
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


def runs_by_key(runs: Sequence[PaperRun] | None) -> dict[str, PaperRun]:
    """The runs by their key (the paper's four if None)."""
    return {r.key: r for r in (runs if runs is not None else paper_runs())}


def compare(
    results: Mapping[str, SimulationResult], runs: Sequence[PaperRun] | None = None
) -> list[Comparison]:
    """The paper's six numbers beside gripwalk's (the gripper the paper reports)."""
    by_key = runs_by_key(runs)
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
    by_key = runs_by_key(runs)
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
