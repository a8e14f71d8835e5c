"""``gripwalk plot`` and ``gripwalk simulate --plot``: one figure of a run, every bad input a
one-line error."""

from __future__ import annotations

import numpy as np
import pytest
from commandline import run_cli
from figure_checks import text_problems

from gripwalk.analysis.results import SimulationResult
from gripwalk.engine.simulation import simulate
from gripwalk.scenario import Scenario
from gripwalk.viz.run_plot import PANELS, run_figure

SHORT = ["--cycles", "1", "--period", "1", "--dt", "1e-3", "--settle-time", "0"]
#: The first bytes of each format.
MAGIC = {".png": b"\x89PNG", ".pdf": b"%PDF", ".svg": b"<?xml"}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A short run (T = 1 s, one cycle: grippers detach, the robot floats) and its file."""
    path = tmp_path_factory.mktemp("plot") / "run.npz"
    out = run_cli("simulate", *SHORT, "--out", str(path))
    assert out.returncode == 0, out.stderr
    return path


@pytest.mark.parametrize("suffix", sorted(MAGIC))
def test_plot_writes_each_format(short_run, tmp_path, suffix):
    figure = tmp_path / f"run{suffix}"
    out = run_cli("plot", str(short_run), "-o", str(figure))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"figure written to {figure}"
    assert figure.read_bytes()[:5].startswith(MAGIC[suffix])


def test_plot_defaults_to_the_result_name_with_png(short_run):
    out = run_cli("plot", str(short_run))
    assert out.returncode == 0, out.stderr
    assert short_run.with_suffix(".png").read_bytes()[:4] == MAGIC[".png"]


def test_panels_and_grippers_are_the_ones_asked_for(short_run):
    result = SimulationResult.load(short_run)
    fig = run_figure(result, ("margin", "forces"), (1, 3))
    axes = fig.get_axes()
    assert [ax.get_ylabel() for ax in axes] == ["accel. margin [m/s$^2$]", "|F| [N]"]
    labels = [t.get_text() for t in axes[1].get_legend().get_texts()]
    assert labels == ["gripper 1", "gripper 3", "holding 5.9 N"]
    assert text_problems(fig) == []


def test_every_panel_has_units_and_the_events_are_marked(short_run):
    result = SimulationResult.load(short_run)
    fig = run_figure(result)
    axes = fig.get_axes()
    assert len(axes) == len(PANELS)
    for ax in axes:
        assert ax.get_ylabel().endswith("]"), ax.get_ylabel()
    assert axes[-1].get_xlabel() == "time [s]"
    detach = [e.time for e in result.events_of("detach")]
    assert detach, "the short run should detach"
    marked = {
        round(line.get_xdata()[0], 6)
        for line in axes[0].get_lines()
        if line.get_color() == "tab:red" and len(line.get_xdata()) == 2
    }
    assert {round(t, 6) for t in detach} <= marked
    assert text_problems(fig) == []


def test_the_swing_panel_shows_each_grippers_height_and_its_plan(short_run):
    result = SimulationResult.load(short_run)
    (ax,) = run_figure(result, ("swing",), (3,)).get_axes()
    assert ax.get_ylabel() == "gripper z [m]"
    actual, planned = (line for line in ax.get_lines() if len(line.get_xdata()) > 2)
    np.testing.assert_array_equal(actual.get_ydata(), result.gripper_position[:, 2, 2])
    np.testing.assert_array_equal(planned.get_ydata(), result.gripper_position_desired[:, 2, 2])


def test_a_run_beside_stands_in_a_second_column_on_the_same_scales(short_run, tmp_path):
    result = SimulationResult.load(short_run)
    other = run_cli(
        "simulate", *SHORT, "--trajectory", "linear", "--period", "2", "-o", str(tmp_path / "b.npz")
    )
    assert other.returncode == 0, other.stderr
    beside = SimulationResult.load(tmp_path / "b.npz")
    fig = run_figure(result, ("forces", "swing"), beside=beside)
    axes = fig.get_axes()
    assert len(axes) == 4  # two rows, two columns
    left, right = axes[0::2], axes[1::2]
    assert [ax.get_title() for ax in (left[0], right[0])] == [
        f"{result.scenario['name']}: spline, T = 1 s",
        f"{beside.scenario['name']}: linear, T = 2 s",
    ]
    for a, b in zip(left, right, strict=True):
        assert a.get_ylim() == b.get_ylim()  # each row on one scale
        assert b.get_ylabel() == "" and b.get_legend() is not None and a.get_legend() is None
        # each column on its own run's time: the longer run is not cut to the shorter
        assert a.get_xlim() == (result.time[0], result.time[-1])
        assert b.get_xlim() == (beside.time[0], beside.time[-1])
    assert beside.time[-1] > result.time[-1] + 0.5
    assert text_problems(fig) == []
    figure = tmp_path / "both.png"
    out = run_cli("plot", str(short_run), "--beside", str(tmp_path / "b.npz"), "-o", str(figure))
    assert out.returncode == 0, out.stderr
    assert figure.read_bytes()[:4] == MAGIC[".png"]
    missing = run_cli("plot", str(short_run), "--beside", str(tmp_path / "none.npz"))
    assert missing.returncode == 2 and "no such file" in missing.stderr


def test_an_envelope_run_shows_the_grip_use():
    scenario = (
        Scenario.preset("comparison-2-T2")
        .with_gripper("spine")
        .replace(cycles=1, dt=1e-3, settle_time=0.0)
    )
    fig = run_figure(simulate(scenario), ("forces",))
    ax = fig.get_axes()[0]
    assert ax.get_ylabel() == "grip use [-]"
    assert "grip breaks" in [t.get_text() for t in ax.get_legend().get_texts()]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--panels", "force"],
            "--panels must be panel names separated by commas, from "
            "forces, swing, torques, base, tracking, margin; got 'force'",
        ),
        (["--panels", ","], "--panels must be panel names"),
        (
            ["--grippers", "5"],
            "--grippers must be gripper numbers from 1 to 4 separated by commas, got '5'",
        ),
        (["--grippers", "a"], "--grippers must be gripper numbers"),
        (["-o", "fig.jpg"], "a figure must end in .png, .svg or .pdf, got '.jpg'"),
    ],
)
def test_bad_options_exit_2_with_one_line(short_run, tmp_path, args, message):
    out = run_cli("plot", str(short_run), *args, cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    assert message in out.stderr


def test_a_file_that_is_not_a_result_exits_2(tmp_path):
    missing = run_cli("plot", str(tmp_path / "none.npz"))
    assert missing.returncode == 2 and "no such file" in missing.stderr
    other = tmp_path / "other.npz"
    other.write_bytes(b"not a zip")
    out = run_cli("plot", str(other))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1


def test_simulate_checks_plot_before_it_simulates(tmp_path):
    out = run_cli("simulate", *SHORT, "--plot", str(tmp_path / "fig.gif"))
    assert out.returncode == 2
    assert "--plot" in out.stderr and "got '.gif'" in out.stderr
    assert not (tmp_path / "result.npz").exists()
    bad = run_cli("simulate", *SHORT, "--plot", "f.png", "--plot-panels", "x", cwd=tmp_path)
    assert bad.returncode == 2 and "--plot-panels must be panel names" in bad.stderr
    assert not (tmp_path / "result.npz").exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    "scenario",
    [
        ["comparison-1-spline"],
        ["comparison-1-linear"],
        ["comparison-2-T2"],
        ["comparison-2-T1"],
        ["--robot", "solo12", "--cycles", "1"],
    ],
    ids=["I-spline", "I-linear", "II-T2", "II-T1", "solo12"],
)
def test_simulate_plot_on_each_paper_run_and_solo12(tmp_path, scenario):
    figure = tmp_path / "run.png"
    out = run_cli("simulate", *scenario, "-o", str(tmp_path / "run.npz"), "--plot", str(figure))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith(f"figure written to {figure}")
    assert figure.read_bytes()[:4] == MAGIC[".png"]
    result = SimulationResult.load(tmp_path / "run.npz")
    assert text_problems(run_figure(result)) == []
