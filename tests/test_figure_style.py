"""Every figure gripwalk draws reads at a glance: a two-column paper's widths, units on every
axis, no text running into another, nothing cut off at the edge (tests/figure_checks.py)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import pytest
from figure_checks import drawn_texts, text_problems

from gripwalk.commands.reproduce import FORCE_FIGURES, paper_peak
from gripwalk.engine.simulation import make_terrain, simulate
from gripwalk.model.robot import load_robot
from gripwalk.scenario import Scenario
from gripwalk.studies.montecarlo import monte_carlo, plot_monte_carlo
from gripwalk.studies.safe_speed import fastest_safe_period
from gripwalk.viz import figures
from gripwalk.viz.run_plot import run_figure
from gripwalk.viz.style import COLUMN_WIDTH, DPI, PAGE_WIDTH, RC

SHORT = {"cycles": 1, "dt": 1e-3, "settle_time": 0.0}
#: The reproduce command's runs, made short (their figures, titles and labels as written).
RUNS = ("comparison-1-linear", "comparison-1-spline", "comparison-2-T2", "comparison-2-T1")


@pytest.fixture(scope="module")
def runs():
    return {name: simulate(Scenario.preset(name).replace(**SHORT)) for name in RUNS}


def _fake_run(scenario):
    peak = 3.0 / scenario.period + 0.1 * scenario.seed
    return {
        "mean_force": [0.5] * 4,
        "max_force": [peak, peak / 2, peak / 3, peak / 4],
        "detached": [peak > scenario.holding_force, False, False, False],
        "goal_reached": True,
        "floating": False,
    }


def _figures(runs):
    """name -> a function that draws one figure of the project, as its command draws it."""
    out = {}
    for name, (keys, labels, gripper, title) in FORCE_FIGURES.items():
        names = [key.replace("_", "-").replace("comparison-2-t", "comparison-2-T") for key in keys]
        out[name] = lambda names=names, labels=labels, gripper=gripper, title=title, keys=keys: (
            figures.force_history_figure(
                [runs[n] for n in names],
                labels,
                gripper,
                title=title,
                holding_force=5.9,
                paper_peak=paper_peak(keys),
            )
        )
    robot = load_robot()
    for name in ("comparison-1-spline", "comparison-2-T1"):
        out[f"snapshots {name}"] = lambda name=name: figures.snapshot_figure(
            runs[name],
            robot,
            make_terrain(Scenario.preset(name)),
            title=f"Comparison II, {name}: motion snapshots (paper Fig. 11)",
        )
    out["plot, every panel"] = lambda: run_figure(runs["comparison-2-T1"])
    out["plot, two panels"] = lambda: run_figure(runs["comparison-1-spline"], ("forces", "base"))
    out["safe-speed"] = lambda: fastest_safe_period(
        Scenario.paper_comparison_2().replace(name="a scenario whose name is long " * 3),
        t_min=0.5,
        t_max=4.0,
        tolerance=0.2,
        seeds=(0, 1, 2),
        executor="serial",
        run_fn=_fake_run,
    ).plot()
    out["monte-carlo"] = lambda: plot_monte_carlo(
        monte_carlo(
            Scenario.paper_comparison_2(),
            periods=[1.0, 2.0],
            seeds=range(3),
            executor="serial",
            run_fn=_fake_run,
        )
    )
    return out


NAMES = [
    *FORCE_FIGURES,
    "snapshots comparison-1-spline",
    "snapshots comparison-2-T1",
    "plot, every panel",
    "plot, two panels",
    "safe-speed",
    "monte-carlo",
]


@pytest.mark.parametrize("name", NAMES)
def test_figure_reads_at_a_glance(runs, name):
    fig = _figures(runs)[name]()
    width, height = fig.get_size_inches()
    assert width in (COLUMN_WIDTH, PAGE_WIDTH), f"{name}: {width} in wide"
    for dpi in (100, DPI):  # on screen and in the file (text metrics change with dpi)
        with plt.rc_context(RC):
            fig.set_dpi(dpi)
            assert text_problems(fig) == [], name
    sizes = {round(t.get_fontsize(), 1) for t in drawn_texts(fig)}
    assert min(sizes) >= 6.5 and max(sizes) <= 9.0, (name, sizes)
    for ax in fig.get_axes():
        labels = [ax.get_xlabel(), ax.get_ylabel()]
        if hasattr(ax, "get_zlabel"):
            labels.append(ax.get_zlabel())
        for label in labels:
            assert not label or label.endswith("]"), f"{name}: axis label {label!r} has no unit"
        shared_x = ax.get_xlabel() or any(
            other.get_xlabel() for other in ax.get_shared_x_axes().get_siblings(ax)
        )
        assert shared_x and ax.get_ylabel(), f"{name}: an axis without a label"
    plt.close(fig)


def test_the_checks_see_an_overlap_and_a_cut():
    fig = plt.figure(figsize=(3.5, 2.0))
    fig.text(0.5, 0.5, "first text")
    fig.text(0.52, 0.5, "second text")
    fig.text(0.95, 0.1, "runs off the edge")
    problems = text_problems(fig)
    assert "overlap: 'first text' and 'second text'" in problems
    assert any(p.startswith("cut off: 'runs off the edge'") for p in problems)
    plt.close(fig)


def test_comparison_2_figure_marks_the_papers_peak(runs):
    """The reproduce command's Comparison II figure draws the paper's peak, 7.54 N at
    1.5 s, as a star with a vertical line at its time (Comparison I's has none)."""
    figs = _figures(runs)
    for name, expected in (("comparison_2_forces.png", True), ("comparison_1_forces.png", False)):
        fig = figs[name]()
        ax = fig.axes[0]
        stars = [line for line in ax.get_lines() if line.get_marker() == "*"]
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        if expected:
            assert len(stars) == 1
            assert list(stars[0].get_xdata()) == [1.5] and list(stars[0].get_ydata()) == [7.54]
            assert "paper's peak (7.54 N at 1.5 s)" in labels
            assert any(list(line.get_xdata()) == [1.5, 1.5] for line in ax.get_lines())
        else:
            assert not stars and not any("paper's peak" in label for label in labels)
        plt.close(fig)
