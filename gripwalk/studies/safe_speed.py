"""The fastest safe gait: the shortest period whose walk is safe on every terrain seed.

The paper ends by asking for the optimal velocity. Walking faster (a shorter
period T, speed R / T) makes the ground reaction forces larger, until a gripper
lets go. :func:`fastest_safe_period` finds the shortest T whose walk is *safe*
on every terrain seed::

    from gripwalk.scenario import Scenario
    from gripwalk.studies.safe_speed import fastest_safe_period

    found = fastest_safe_period(Scenario.paper_comparison_2(), t_min=1.0, t_max=2.0)
    print(found.format())
    found.plot("safe_speed.png")

A run is *safe* (:func:`unsafe_reasons` says why not) when it ends without
error and

- no gripper detached (a held grip broke: ``|F|`` above the holding force),
- no touch-down missed its foothold (a gripper that closes on nothing),
- the robot never floated (some gripper held it at every time),
- it reached its goal, and
- every gripper's peak force (``max_force``) stayed below the limit,
  ``safety_factor`` times the holding force.

A low peak force alone proves nothing: a robot whose grippers hold nothing feels
little force. A period is safe when its runs on every seed are.

The search evaluates both ends of ``[t_min, t_max]`` and then bisects on the
grid ``t_min, t_min + tolerance, t_min + 2 tolerance, ...`` (and ``t_max``): it
ends on two neighbours of that grid, the longest unsafe period and the shortest
safe one, so the answer is a period that a sweep with step ``tolerance`` from
``t_min`` also tries, and the true threshold lies in ``(lower.period, period]``.
It assumes that safety is monotonic in T within the range (slower never less
safe), which is what the physics suggests but not a theorem; every evaluated
period is in the result, with why it is unsafe, and the report warns when the
worst peak force is not monotonic over them (a sweep of the range checks the
assumption).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gripwalk.errors import ConfigurationError, check_number
from gripwalk.scenario import Scenario
from gripwalk.studies.sweeps import Execution, execute

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.figure import Figure

#: The outcomes of a search.
STATUSES = ("bracketed", "t_min_safe", "none_safe")

#: Why a run is unsafe (see :func:`unsafe_reasons`), in the order they are reported;
#: a failed run's reason is "run failed (ErrorName)".
REASONS = (
    "run failed",
    "detached",
    "missed grasp",
    "floating",
    "goal not reached",
    "peak force above the limit",
    "grip use above the limit",
    "margin below the minimum",
)


@dataclass(frozen=True)
class PeriodEvaluation:
    """The runs of one period on every seed.

    Attributes:
        period: gait period T [s].
        peak_force: the worst peak gripper force over the seeds [N] (NaN if a run
            failed without a force history).
        safe: the run of every seed is safe (no reasons).
        seeds: the terrain seeds, in order.
        peak_forces: the peak gripper force of each seed [N].
        detached: whether a gripper detached, per seed.
        errors: the error message of each seed ("" when it ran).
        run_ids: the run id of each seed.
        reasons: why each seed's run is unsafe (:func:`unsafe_reasons`; empty
            when it is safe).
    """

    period: float
    peak_force: float
    safe: bool
    seeds: tuple[int, ...]
    peak_forces: tuple[float, ...]
    detached: tuple[bool, ...]
    errors: tuple[str, ...]
    run_ids: tuple[str, ...]
    reasons: tuple[tuple[str, ...], ...] = ()

    @property
    def why(self) -> tuple[str, ...]:
        """Why the period is unsafe: every seed's reasons, each once (empty when safe)."""
        return tuple(dict.fromkeys(r for seed in self.reasons for r in seed))

    @property
    def worst_seed(self) -> int:
        """The seed with the largest peak force (a failed run counts as the worst)."""
        keyed = [(math.inf if math.isnan(f) else f) for f in self.peak_forces]
        return self.seeds[max(range(len(keyed)), key=keyed.__getitem__)]


@dataclass(frozen=True, eq=False)
class SafePeriodResult:
    """The outcome of :func:`fastest_safe_period`.

    Attributes:
        period: the shortest period found safe [s]; None when ``t_max`` is unsafe.
        speed: the walking speed R / T at that period [m/s]; None likewise.
        status: "bracketed" (an unsafe period lies within ``tolerance`` below
            ``period``), "t_min_safe" (``t_min`` is already safe: the fastest safe
            period may be shorter) or "none_safe" (``t_max`` is unsafe).
        tolerance: the bracket width the search stopped at or below [s].
        safety_factor: the fraction of the holding force allowed.
        holding_force: the grippers' holding force [N].
        force_limit: ``safety_factor * holding_force`` [N].
        min_margin: the smallest acceleration margin required [m/s^2], or None.
        seeds: the terrain seeds.
        evaluations: every evaluated period, in the order evaluated.
        lower: the longest unsafe period evaluated below ``period`` (None if none).
        upper: the evaluation at ``period`` (None when none is safe).
        runs: every run, one row per period and seed (the :func:`~gripwalk.studies.
            sweep.sweep` columns).
        scenario: the base scenario.
    """

    period: float | None
    speed: float | None
    status: str
    tolerance: float
    safety_factor: float
    holding_force: float
    force_limit: float
    min_margin: float | None
    seeds: tuple[int, ...]
    evaluations: tuple[PeriodEvaluation, ...]
    lower: PeriodEvaluation | None
    upper: PeriodEvaluation | None
    runs: pd.DataFrame = field(repr=False)
    scenario: Scenario = field(repr=False)

    @property
    def monotonic(self) -> bool:
        """Whether the worst peak force never rises with the period over the evaluations.

        The bisection assumes safety is monotonic in T; a False here means the
        force curve has bumps, and a safe period below an unsafe one may exist.
        (A run whose grippers let go early may feel a low peak: its period is
        unsafe all the same.)
        """
        peaks = [e.peak_force for e in sorted(self.evaluations, key=lambda e: e.period)]
        return all(b <= a for a, b in zip(peaks, peaks[1:], strict=False))

    @property
    def bracket_runs(self) -> pd.DataFrame:
        """The runs at the bracket's ends (``lower`` and ``upper``), one row per seed."""
        periods = [e.period for e in (self.lower, self.upper) if e is not None]
        return self.runs[self.runs["period"].isin(periods)].reset_index(drop=True)

    def table(self) -> pd.DataFrame:
        """One row per evaluated period, by period: T, speed, worst peak force, safe, why not."""
        import pandas as pd

        rows = [
            {
                "period": e.period,
                "speed": self.scenario.stride / e.period,
                "peak_force": e.peak_force,
                "worst_seed": e.worst_seed,
                "any_detached": any(e.detached),
                "safe": e.safe,
                "unsafe_because": ", ".join(e.why),
            }
            for e in sorted(self.evaluations, key=lambda e: e.period)
        ]
        return pd.DataFrame(rows)

    def format(self) -> str:
        """The search as a small human-readable report."""
        lines = [
            f"fastest safe period of {self.scenario.name} on seeds "
            f"{', '.join(map(str, self.seeds))}: no gripper detaches or misses its grasp, "
            "the robot never floats and reaches its goal, and the peak gripper force stays "
            f"below {self.safety_factor:g} x {self.holding_force:g} N = {self.force_limit:.3f} N"
            + (
                ""
                if self.min_margin is None
                else f"; the acceleration margin stays at or above {self.min_margin:g} m/s^2"
            ),
            "   T [s]   speed [mm/s]   worst peak |F| [N]   seed   safe",
        ]
        for e in sorted(self.evaluations, key=lambda e: e.period):
            why = "yes" if e.safe else "no: " + ", ".join(e.why)
            lines.append(
                f"  {e.period:6.4f}   {self.scenario.stride / e.period * 1e3:12.2f}"
                f"   {e.peak_force:18.4f}   {e.worst_seed:4d}   {why}"
            )
        if not self.monotonic:
            lines.append(
                "note: the worst peak force is not monotonic in T over these periods "
                "(a walk whose grippers let go early feels little force); the bisection "
                "assumes only that safety is"
            )
        if self.status == "bracketed":
            lines.append(
                f"fastest safe period T = {self.period:.4f} s (speed "
                f"{self.speed * 1e3:.2f} mm/s), within {self.tolerance:g} s: "
                f"T = {self.lower.period:.4f} s is unsafe"
            )
        elif self.status == "t_min_safe":
            lines.append(
                f"already safe at t_min = {self.period:.4f} s (speed {self.speed * 1e3:.2f} "
                "mm/s): the fastest safe period may be shorter; lower t_min to search further"
            )
        else:
            lines.append(
                f"no safe period up to t_max = {self.lower.period:.4f} s; raise t_max "
                "or lower the force on the grippers"
            )
        return "\n".join(lines)

    def plot(self, path: str | Path | None = None) -> Figure:
        """Peak gripper force against T, with the holding force and the safety limit,
        one column of a two-column paper wide (:mod:`gripwalk.viz.style`).

        Args:
            path: a file to save the figure to (.png, .svg or .pdf), if given.

        Returns:
            The matplotlib figure (made without pyplot, Agg canvas).
        """
        from gripwalk.viz.style import styled

        return styled(self._plot)(path=path)

    def _plot(self, path: str | Path | None = None) -> Figure:
        import textwrap

        from gripwalk.viz.style import COLUMN_WIDTH, new_figure, save

        fig = new_figure(COLUMN_WIDTH, 3.6)
        ax = fig.add_subplot()
        evals = sorted(self.evaluations, key=lambda e: e.period)
        for e in evals:
            ax.scatter([e.period] * len(e.peak_forces), e.peak_forces, s=12, color="0.6", zorder=2)
        ax.plot(
            [e.period for e in evals],
            [e.peak_force for e in evals],
            color="0.3",
            lw=1,
            zorder=1,
            label="worst peak over seeds",
        )
        for safe, color, marker, label in (
            (True, "tab:green", "o", "safe"),
            (False, "tab:red", "x", "unsafe"),
        ):
            chosen = [e for e in evals if e.safe == safe]
            if chosen:
                ax.scatter(
                    [e.period for e in chosen],
                    [e.peak_force for e in chosen],
                    color=color,
                    marker=marker,
                    s=40,
                    zorder=3,
                    label=label,
                )
        ax.axhline(self.holding_force, color="tab:red", ls="-", lw=1, label="holding force")
        ax.axhline(
            self.force_limit,
            color="tab:orange",
            ls="--",
            lw=1,
            label=f"safety limit ({self.safety_factor:g} x holding)",
        )
        if self.period is not None:
            ax.axvline(
                self.period, color="tab:green", ls=":", lw=1, label=f"T = {self.period:.3f} s"
            )
        ax.set_xlabel("gait period T [s]")
        ax.set_ylabel("peak gripper force [N]")
        title = f"fastest safe gait: {self.scenario.name}, seeds {list(self.seeds)}"
        ax.set_title(textwrap.fill(title, 50))
        fig.legend(loc="outside lower center", ncols=2)
        if path is not None:
            save(fig, path)
        return fig


def fastest_safe_period(
    scenario: Scenario,
    safety_factor: float = 0.8,
    seeds: Sequence[int] = (0, 1, 2),
    t_min: float = 0.5,
    t_max: float = 4.0,
    tolerance: float = 0.05,
    *,
    min_margin: float | None = None,
    execution: Execution | None = None,
    **options: Any,
) -> SafePeriodResult:
    """The shortest gait period whose peak gripper force stays below the safety limit.

    Args:
        scenario: the base scenario (its period and seed are replaced).
        safety_factor: the fraction of ``scenario.holding_force`` a gripper's peak
            force must stay below, in (0, 1]; with a holding envelope
            (``detachment="envelope"``), the largest use of its envelope
            (``max_grip_use``) each gripper must stay below.
        seeds: the terrain seeds every period must be safe on.
        t_min, t_max: the period range searched [s], ``0 < t_min < t_max``.
        tolerance: the step of the grid of periods bisected, ``t_min + k
            tolerance`` (and ``t_max``): the final bracket is at most this wide [s].
        min_margin: when given, every run's smallest gravito-inertial acceleration
            margin (``min_acceleration_margin``, :mod:`gripwalk.analysis.stability`) must stay
            at or above it too [m/s^2].
        execution: where and how the runs go (:class:`~gripwalk.studies.sweeps.Execution`),
            or its fields as keywords, as for :func:`~gripwalk.studies.sweeps.sweep`:
            the workers are started once for the whole search, and a results file
            makes it resumable. Its ``run_fn`` (used instead of the simulation; tests
            inject cheap ones) must give ``max_force`` and ``detached``; ``missed``,
            ``floating`` and ``goal_reached`` count when it gives them.

    Returns:
        A :class:`SafePeriodResult`.

    Raises:
        ConfigurationError: a bad safety factor, range, tolerance or seed list.
    """
    _check(safety_factor, seeds, t_min, t_max, tolerance)
    if min_margin is not None:
        min_margin = check_number("min_margin", min_margin, "m/s^2")
    seeds = tuple(seeds)
    limit = safety_factor * scenario.holding_force
    # a holding envelope is judged by its use (1: breaks), not by a force limit
    use_limit = safety_factor if scenario.detachment == "envelope" else None
    run = Execution.of(execution, **options)
    store = run.store()
    frames = []
    evaluations: list[PeriodEvaluation] = []

    with run.runner() as runner:

        def evaluate(periods: Sequence[float]) -> list[PeriodEvaluation]:
            scenarios = [scenario.at_period(float(T), seed=s) for T in periods for s in seeds]
            frame = execute(
                scenarios,
                runner,
                store,
                ["period", "seed"],
                run,
                description="T = " + ", ".join(f"{T:.4g}" for T in periods) + " s",
            )
            frames.append(frame)
            out = [_evaluation(T, seeds, frame, limit, use_limit, min_margin) for T in periods]
            evaluations.extend(out)
            return out

        grid = _PeriodGrid(t_min, t_max, tolerance)
        lower, upper = evaluate([grid(0), grid(grid.last)])
        if lower.safe:
            status, lower, upper = "t_min_safe", None, lower
        elif not upper.safe:
            status, lower, upper = "none_safe", upper, None
        else:
            status = "bracketed"
            low, high = 0, grid.last
            while high - low > 1:
                middle_index = (low + high) // 2
                (middle,) = evaluate([grid(middle_index)])
                if middle.safe:
                    high, upper = middle_index, middle
                else:
                    low, lower = middle_index, middle

    import pandas as pd

    runs = pd.concat(frames, ignore_index=True).drop_duplicates("run_id", ignore_index=True)
    runs = runs.sort_values(["period", "seed"], kind="stable", ignore_index=True)
    period = upper.period if upper is not None else None
    return SafePeriodResult(
        period=period,
        speed=scenario.stride / period if period is not None else None,
        status=status,
        tolerance=tolerance,
        safety_factor=safety_factor,
        holding_force=scenario.holding_force,
        force_limit=limit,
        min_margin=min_margin,
        seeds=seeds,
        evaluations=tuple(evaluations),
        lower=lower,
        upper=upper,
        runs=runs,
        scenario=scenario,
    )


def unsafe_reasons(
    row: Any, force_limit: float, use_limit: float | None = None, min_margin: float | None = None
) -> tuple[str, ...]:
    """Why one run (a sweep row) is unsafe, in the order of :data:`REASONS`; () when safe.

    A run is safe when it ran without error, no gripper detached or missed its
    grasp, the robot never floated, it reached its goal and its peak gripper force
    (``peak_force_N``) stayed below ``force_limit`` [N], or, with ``use_limit``,
    every gripper's largest use of its holding envelope (``max_grip_use``) stayed
    below it (a holding envelope has no single force limit), and, with
    ``min_margin`` [m/s^2], its smallest acceleration margin
    (``min_acceleration_margin_m_per_s2``) stayed at or above it. A row without
    ``missed`` / ``floating`` / ``goal_reached`` columns (a test's run function) is
    not judged on them.
    """
    if row.get("status") != "ok":
        error = str(row.get("error", "") or "")
        return (f"run failed ({error.split(':')[0]})" if error else "run failed",)
    reasons = []
    if _any(row, "detached"):
        reasons.append("detached")
    if _any(row, "missed"):
        reasons.append("missed grasp")
    if _flag(row.get("floating", False)):
        reasons.append("floating")
    if not _flag(row.get("goal_reached", True)):
        reasons.append("goal not reached")
    if use_limit is not None:
        uses = [float(row.get(f"max_grip_use_{k}", math.nan)) for k in range(1, 5)]
        if not all(use < use_limit for use in uses):  # NaN included (max() would skip it)
            reasons.append("grip use above the limit")
    elif not _cell(row, "peak_force_N", "peak_force") < force_limit:  # NaN included
        reasons.append("peak force above the limit")
    if min_margin is not None and not (
        float(_cell(row, "min_acceleration_margin_m_per_s2", "min_acceleration_margin"))
        >= min_margin
    ):
        reasons.append("margin below the minimum")
    return tuple(reasons)


def run_is_safe(
    row: Any, force_limit: float, use_limit: float | None = None, min_margin: float | None = None
) -> bool:
    """Whether one run (a sweep row) is safe: :func:`unsafe_reasons` finds nothing."""
    return not unsafe_reasons(row, force_limit, use_limit, min_margin)


class _PeriodGrid:
    """The periods bisected: ``t_min + k tolerance`` below ``t_max``, then ``t_max``."""

    def __init__(self, t_min: float, t_max: float, tolerance: float) -> None:
        self.t_min, self.t_max, self.tolerance = t_min, t_max, tolerance
        # the last index, t_max: the grid points below it are t_min + k tolerance < t_max
        self.last = max(1, math.ceil((t_max - t_min) / tolerance - 1e-9))

    def __call__(self, k: int) -> float:
        if k >= self.last:
            return float(self.t_max)
        return round(self.t_min + k * self.tolerance, 12)  # 1.1, not 1.1000000000000001


def _evaluation(period, seeds, frame, limit, use_limit=None, min_margin=None) -> PeriodEvaluation:
    rows = frame[frame["period"] == float(period)].set_index("seed")
    picked = [rows.loc[s] for s in seeds]
    peaks = tuple(float(_cell(r, "peak_force_N", "peak_force")) for r in picked)
    reasons = tuple(unsafe_reasons(r, limit, use_limit, min_margin) for r in picked)
    return PeriodEvaluation(
        period=float(period),
        peak_force=max(peaks, key=lambda f: math.inf if math.isnan(f) else f),
        safe=not any(reasons),
        seeds=tuple(seeds),
        peak_forces=peaks,
        detached=tuple(_any(r, "detached") for r in picked),
        errors=tuple(str(r.get("error", "")) for r in picked),
        run_ids=tuple(str(r["run_id"]) for r in picked),
        reasons=reasons,
    )


def _cell(row: Any, name: str, old: str) -> Any:
    """A row's ``name`` column, else its name before the units were in the names
    (``old``: a row built by hand or a test's run function), else NaN."""
    if name in row:
        return row[name]
    return row.get(old, math.nan)


def _any(row: Any, key: str) -> bool:
    """Whether any gripper's ``key`` (detached, missed) is true in a row: its
    ``any_<key>`` column, else the per-gripper columns ``<key>_1`` .. ``<key>_4``."""
    if f"any_{key}" in row:
        return _flag(row[f"any_{key}"])
    return any(_flag(row.get(f"{key}_{k}", False)) for k in range(1, 5))


def _flag(value: Any) -> bool:
    """A boolean cell that may be missing (NaN) in a failed run's row, or read from a
    file as text."""
    if isinstance(value, str):
        return value.strip().lower() == "true"
    return bool(value) if not (isinstance(value, float) and math.isnan(value)) else False


def _check(safety_factor, seeds, t_min, t_max, tolerance) -> None:
    def number(value) -> bool:
        return (
            isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        )

    if not (number(safety_factor) and 0.0 < safety_factor <= 1.0):
        raise ConfigurationError(f"safety_factor must be in (0, 1], got {safety_factor!r}")
    if not (number(t_min) and t_min > 0.0):
        raise ConfigurationError(f"t_min must be a finite number > 0 [s], got {t_min!r}")
    if not (number(t_max) and t_max > t_min):
        raise ConfigurationError(
            f"t_max must be a finite number > t_min = {t_min!r} [s], got {t_max!r}"
        )
    if not (number(tolerance) and tolerance > 0.0):
        raise ConfigurationError(f"tolerance must be a finite number > 0 [s], got {tolerance!r}")
    try:
        ok = len(seeds) > 0 and len(set(seeds)) == len(seeds)
    except TypeError:
        ok = False
    if not ok or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
        raise ConfigurationError(
            f"seeds must be a non-empty list of distinct integers, got {seeds!r}"
        )
