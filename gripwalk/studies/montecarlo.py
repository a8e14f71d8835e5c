"""Monte Carlo over terrain seeds: detachment probability and force statistics.

Each (trajectory shape, period) pair is simulated on many seeded fractal
terrains; :func:`monte_carlo` returns one tidy row per pair::

    from gripwalk.scenario import Scenario
    from gripwalk.studies.montecarlo import monte_carlo, plot_monte_carlo

    stats = monte_carlo(Scenario.paper_comparison_2(), periods=[1.0, 1.5, 2.0],
                        trajectories=("spline", "linear"), seeds=range(20),
                        results_path="montecarlo.csv")
    plot_monte_carlo(stats, "montecarlo.png")

The per-run table is the :func:`~gripwalk.studies.sweeps.sweep` of the grid
``{"trajectory": ..., "period": ..., "seed": ...}`` (what ``results_path``
holds); :func:`detachment_statistics` turns such a table into the statistics.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gripwalk.errors import ConfigurationError
from gripwalk.scenario import Scenario
from gripwalk.studies.sweeps import Execution, sweep

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.figure import Figure

#: z of the two-sided 95 % interval used for the detachment probability.
Z_95 = 1.959963984540054


def monte_carlo(
    scenario: Scenario,
    periods: Sequence[float],
    trajectories: Sequence[str] = ("spline", "linear"),
    seeds: Iterable[int] = range(10),
    *,
    execution: Execution | None = None,
    **options: Any,
) -> pd.DataFrame:
    """Detachment probability and force statistics against the period and trajectory shape.

    Args:
        scenario: the base scenario (its trajectory, period and seed are replaced).
        periods: gait periods T [s].
        trajectories: trajectory shapes ("spline", "linear"; any name of
            ``gripwalk.registry.names("swing")``).
        seeds: terrain seeds (one run per seed per pair).
        execution: where and how the runs go (:class:`~gripwalk.studies.sweeps.Execution`),
            or its fields as keywords, as for :func:`~gripwalk.studies.sweeps.sweep`.

    Returns:
        The :func:`detachment_statistics` of the runs: one row per trajectory and
        period.
    """
    seeds = list(seeds)
    if not seeds:
        raise ConfigurationError("seeds must be a non-empty list of terrain seeds, got []")
    runs = sweep(
        scenario,
        {"trajectory": list(trajectories), "period": list(periods), "seed": seeds},
        execution=Execution.of(execution, **options),
    )
    return detachment_statistics(runs, holding_force=scenario.holding_force, stride=scenario.stride)


def detachment_statistics(
    runs: pd.DataFrame,
    holding_force: float,
    stride: float | None = None,
    by: Sequence[str] = ("trajectory", "period"),
) -> pd.DataFrame:
    """Per-group statistics of a sweep's runs (a tidy table, one row per group).

    Args:
        runs: a :func:`~gripwalk.studies.sweeps.sweep` table with ``peak_force_N``,
            ``any_detached``, ``detached_1..4``, ``floating``, ``goal_reached``,
            ``mean_force_N_1..4`` and ``status`` (a table of a file written before
            the units were in the names, with ``peak_force`` and ``mean_force_1..4``,
            is read too).
        holding_force: the grippers' holding force [N] (a column, for plots).
        stride: the stride R [m]; adds ``speed`` = R / T [m/s] when given.
        by: the grouping columns.

    Returns:
        Columns: the ``by`` columns, ``speed_m_per_s`` [m/s], ``runs``, ``errors``,
        ``detached_runs``, ``detach_probability`` with its 95 % Wilson interval
        ``detach_ci_low`` / ``detach_ci_high``, ``detach_probability_1..4`` (per
        gripper), ``floating_probability``, ``goal_probability``, the peak gripper
        force ``peak_force_mean_N``, ``peak_force_std_N``, ``_min_N``, ``_median_N``,
        ``_max_N`` [N], ``mean_force_mean_N`` [N] (over grippers and runs),
        ``holding_force`` [N], then the columns that are the same in every run of
        the group (the other scenario fields, ``gripwalk_version``, ``model_hash``).
        Probabilities and forces are over the runs that did not fail.
    """
    import numpy as np
    import pandas as pd

    from gripwalk.studies.columns import PROVENANCE, upgrade_column
    from gripwalk.studies.sweep_grid import PARAMETER_COLUMNS

    by = list(by)
    runs = runs.rename(columns=upgrade_column)  # a table read from an older file
    constant = [
        c
        for c in runs.columns
        if (c in PARAMETER_COLUMNS or c in PROVENANCE) and c not in by and c != "holding_force"
    ]
    rows = []
    for key, group in runs.groupby(by, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        ok = group[group["status"] == "ok"]
        n = len(ok)
        row: dict[str, Any] = dict(zip(by, key, strict=True))
        if stride is not None and "period" in row:
            row["speed_m_per_s"] = stride / float(row["period"])
        detached = ok["any_detached"].astype(bool) if n else pd.Series(dtype=bool)
        k = int(detached.sum())
        low, high = wilson_interval(k, n)
        peaks = ok["peak_force_N"].to_numpy(dtype=float)
        grip_means = ok[[c for c in ok.columns if c.startswith("mean_force_N_")]].to_numpy(float)
        row.update(
            runs=n,
            errors=len(group) - n,
            detached_runs=k,
            detach_probability=k / n if n else math.nan,
            detach_ci_low=low,
            detach_ci_high=high,
        )
        for g in range(1, 5):
            column = f"detached_{g}"
            if column in ok:
                row[f"detach_probability_{g}"] = (
                    float(ok[column].astype(bool).mean()) if n else math.nan
                )
        row.update(
            floating_probability=float(ok["floating"].astype(bool).mean()) if n else math.nan,
            goal_probability=float(ok["goal_reached"].astype(bool).mean()) if n else math.nan,
            peak_force_mean_N=float(np.mean(peaks)) if n else math.nan,
            peak_force_std_N=float(np.std(peaks, ddof=1)) if n > 1 else math.nan,
            peak_force_min_N=float(np.min(peaks)) if n else math.nan,
            peak_force_median_N=float(np.median(peaks)) if n else math.nan,
            peak_force_max_N=float(np.max(peaks)) if n else math.nan,
            mean_force_mean_N=float(np.mean(grip_means)) if grip_means.size else math.nan,
            holding_force=float(holding_force),
        )
        for column in constant:  # the same in every run of the group (NaN counts as a value)
            if group[column].nunique(dropna=False) == 1:
                row[column] = group[column].iloc[0]
        rows.append(row)
    return pd.DataFrame(rows)


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion ((NaN, NaN) for no trials)."""
    if trials == 0:
        return math.nan, math.nan
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    # the interval holds p (rounding can put a bound a hair on the wrong side of it)
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def plot_monte_carlo(stats: pd.DataFrame, path: str | Path | None = None) -> Figure:
    """Detachment probability and peak force against the period, one line per trajectory.

    Args:
        stats: the table of :func:`monte_carlo` / :func:`detachment_statistics`.
        path: a file to save the figure to (.png, .svg or .pdf), if given.

    Returns:
        The matplotlib figure (made without pyplot, Agg canvas), the width of a
        two-column paper's page (:mod:`gripwalk.viz.style`).
    """
    from gripwalk.viz.style import styled

    return styled(_plot_monte_carlo)(stats, path=path)


def _plot_monte_carlo(stats: pd.DataFrame, path: str | Path | None = None) -> Figure:
    import numpy as np

    from gripwalk.viz.style import PAGE_WIDTH, new_figure, save

    fig = new_figure(PAGE_WIDTH, 3.0)
    ax_p, ax_f = fig.subplots(1, 2)
    groups = stats.groupby("trajectory", sort=False) if "trajectory" in stats else [("", stats)]
    for name, group in groups:
        group = group.sort_values("period")
        T = group["period"].to_numpy(float)
        p = group["detach_probability"].to_numpy(float)
        low, high = group["detach_ci_low"].to_numpy(float), group["detach_ci_high"].to_numpy(float)
        err = np.clip([p - low, high - p], 0.0, None)
        ax_p.errorbar(T, p, yerr=err, marker="o", capsize=3, label=str(name))
        mean = group["peak_force_mean_N"].to_numpy(float)
        std = group["peak_force_std_N"].fillna(0.0).to_numpy(float)
        (line,) = ax_f.plot(T, mean, marker="o", label=f"{name} mean")
        ax_f.fill_between(T, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        ax_f.plot(
            T,
            group["peak_force_max_N"],
            ls="--",
            marker="^",
            color=line.get_color(),
            label=f"{name} max",
        )
    if "holding_force" in stats and len(stats):
        ax_f.axhline(
            float(stats["holding_force"].iloc[0]), color="tab:red", lw=1, label="holding force"
        )
    ax_p.set_xlabel("gait period T [s]")
    ax_p.set_ylabel("P(detach), 95 % Wilson interval [-]")
    ax_p.set_ylim(-0.05, 1.05)
    ax_f.set_xlabel("gait period T [s]")
    ax_f.set_ylabel("peak force, mean ± std, max [N]")
    for ax in (ax_p, ax_f):
        ax.legend()
    runs = int(stats["runs"].max()) if "runs" in stats and len(stats) else 0
    fig.suptitle(f"Monte Carlo over terrain seeds ({runs} runs per point)")
    if path is not None:
        save(fig, path)
    return fig
