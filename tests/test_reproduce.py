"""The paper's Section 5 reproduced: outcomes, numbers, and ``gripwalk reproduce``.

Full-length runs at the default time step (the paper's numbers need them); the
runs are shared by module-scoped fixtures and run in parallel processes.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math

import pytest

from gripwalk.cli import main
from gripwalk.engine.simulation import simulate
from gripwalk.scenario import Scenario
from gripwalk.studies.comparisons import run_comparisons
from gripwalk.studies.paper_numbers import (
    OUTCOME_NAMES,
    PAPER_PEAK_FORCE,
    PAPER_PEAK_TIME,
    PAPER_VALUES,
    PEAK_TIME_TOLERANCE,
    compare,
    outcomes,
    paper_runs,
    timeline,
)

#: Terrain seeds checked besides the default one.
EXTRA_SEEDS = (1, 2, 3)

#: The paper's six numbers [N] (source: paper Sections 5.2, 5.3 = reference.md), each with
#: the band gripwalk's calibrated model (robot_description/README.md, "Calibration"; paper
#: presets, anchor="foothold", ground contact, servo-like joints) is held to, as a ratio
#: gripwalk / paper. The model gives, seed 0, dt = 2e-4 s: 0.0648, 0.0345, 1.135, 0.404,
#: 2.206, 8.209 N (-22.9, +23.3, -9.2, -15.8, -23.7, +8.9 %); each band is that value with
#: a margin of about 7 % either side.
REFERENCE = {
    # key: (run, quantity, paper value [N], source, band (low, high) on gripwalk / paper)
    "I linear mean": ("comparison_1_linear", "mean", 0.084, "Sec. 5.2, Fig. 10", (0.72, 0.83)),
    "I spline mean": ("comparison_1_spline", "mean", 0.028, "Sec. 5.2, Fig. 10", (1.15, 1.32)),
    "I linear max": ("comparison_1_linear", "max", 1.25, "Sec. 5.2, Fig. 10", (0.85, 0.97)),
    "I spline max": ("comparison_1_spline", "max", 0.48, "Sec. 5.2, Fig. 10", (0.79, 0.90)),
    "II T=2 max": ("comparison_2_T2", "max", 2.89, "Sec. 5.3, Fig. 12", (0.71, 0.82)),
    "II T=1 max": ("comparison_2_T1", "max", 7.54, "Sec. 5.3, Fig. 12, t = 1.5 s", (1.01, 1.17)),
}

#: The issue's target band, +-25 % of the paper, and the numbers known not to reach it
#: (none: robot_description/README.md, "Calibration").
TARGET_BAND = 0.25
OUTSIDE_TARGET: set[str] = set()

#: Qualitative outcomes not reproduced on the default seed (none).
NOT_REPRODUCED: set[str] = set()

#: (seed, outcome) pairs not reproduced on the extra seeds, and why (none).
SEED_FAILURES: dict[tuple[int, str], str] = {}


@pytest.fixture(scope="module")
def results():
    """The paper's four runs on the default terrain (seed 0), default time step."""
    return run_comparisons(paper_runs(), progress=False)


@pytest.fixture(scope="module")
def seed_results():
    """The four runs on each extra terrain seed."""
    return {seed: run_comparisons(paper_runs(seed=seed), progress=False) for seed in EXTRA_SEEDS}


@pytest.fixture(scope="module")
def reproduce_run(tmp_path_factory):
    """``gripwalk reproduce --out DIR`` run once: its folder and what it printed."""
    out = tmp_path_factory.mktemp("reproduce")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["reproduce", "--out", str(out), "--no-progress"]) == 0
    return out, printed.getvalue()


@pytest.fixture(scope="module")
def reproduced(reproduce_run):
    return reproduce_run[0]


@pytest.fixture(scope="module")
def direct_fast_run():
    """Comparison II at T = 1 s simulated here, in this process, as a user would."""
    return simulate(Scenario.paper_comparison_2(1.0)).summary()


def _value(results, key):
    run, quantity, *_ = REFERENCE[key]
    gripper = 2 if run.startswith("comparison_1") else 3
    return results[run].summary()[f"{quantity}_force"][gripper - 1]


# --- qualitative outcomes --------------------------------------------------------------


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(
            n,
            marks=pytest.mark.xfail(strict=True, reason="not reproduced on seed 0"),
        )
        if n in NOT_REPRODUCED
        else n
        for n in OUTCOME_NAMES
    ],
)
def test_outcome_on_default_seed(results, name):
    outcome = {o.name: o for o in outcomes(results)}[name]
    assert outcome.reproduced, f"seed 0: {outcome.statement}: {outcome.detail}"


def test_outcomes_are_the_five_named_ones(results):
    """outcomes() gives the five of OUTCOME_NAMES, in that order (the parametrizations
    here and scripts/calibrate.py rely on them)."""
    assert [o.name for o in outcomes(results)] == list(OUTCOME_NAMES)
    assert OUTCOME_NAMES == (
        "spline_lowers_mean",
        "spline_lowers_max",
        "both_reach_goal",
        "slow_holds",
        "fast_floats",
    )


@pytest.mark.parametrize(
    ("seed", "name"),
    [
        pytest.param(
            seed,
            name,
            marks=pytest.mark.xfail(strict=True, reason=SEED_FAILURES[(seed, name)]),
        )
        if (seed, name) in SEED_FAILURES
        else (seed, name)
        for seed in EXTRA_SEEDS
        for name in OUTCOME_NAMES
    ],
)
def test_outcome_on_other_seeds(seed_results, seed, name):
    outcome = {o.name: o for o in outcomes(seed_results[seed])}[name]
    assert outcome.reproduced, f"seed {seed}: {outcome.statement}: {outcome.detail}"


@pytest.mark.parametrize("seed", (0, *EXTRA_SEEDS))
def test_fast_gait_detaches_a_gripper_on_every_seed(results, seed_results, seed):
    """The part of the T = 1 s outcome that is reproduced: a grip breaks, at T = 2 s none."""
    res = results if seed == 0 else seed_results[seed]
    fast, slow = res["comparison_2_T1"].summary(), res["comparison_2_T2"].summary()
    assert any(fast["detached"]), f"seed {seed}: no gripper detaches at T = 1 s"
    assert not any(slow["detached"]), f"seed {seed}: a gripper detaches at T = 2 s"
    for k, detached in enumerate(fast["detached"]):
        if detached:
            # the step that broke the grip carries the gripper's largest force
            assert fast["max_force"][k] > 5.9, (k, fast["max_force"][k])


# --- the paper's numbers -----------------------------------------------------------------


def test_reference_table_matches_the_comparison_module():
    """The numbers here are the paper's, as the report uses them."""
    ours = sorted((r, q, v) for r, q, v, *_ in REFERENCE.values())
    theirs = sorted((p.run, p.quantity, p.value) for p in PAPER_VALUES)
    assert ours == theirs


@pytest.mark.parametrize("key", list(REFERENCE))
def test_number_within_its_band(results, key):
    _, _, paper, source, (low, high) = REFERENCE[key]
    value = _value(results, key)
    assert low * paper <= value <= high * paper, (
        f"{key}: gripwalk {value:.4f} N, paper {paper} N ({source}); band {low}..{high} x paper"
    )


@pytest.mark.parametrize(
    "key",
    [
        pytest.param(
            k,
            marks=pytest.mark.xfail(
                strict=True,
                reason="outside 25 % with the calibrated model (robot_description/README.md)",
            ),
        )
        if k in OUTSIDE_TARGET
        else k
        for k in REFERENCE
    ],
)
def test_number_within_25_percent_of_the_paper(results, key):
    paper = REFERENCE[key][2]
    value = _value(results, key)
    assert abs(value / paper - 1.0) <= TARGET_BAND, f"{key}: {value:.4f} N against {paper} N"


#: The paper's relative reductions by the spline (Sec. 5.2, gripper 2: "a reduction of
#: 66.4 %" of the mean, "61.6 %" of the max) and the band, in percentage points, that the
#: calibrated model is held to (measured, seed 0: 46.7 % and 64.4 %; the mean's reduction
#: is the smaller because both means sit near opposite edges of their 25 % bands, the
#: linear one 22.9 % below the paper's and the spline one 23.3 % above).
REDUCTIONS = {"mean": (0.664, 0.25), "max": (0.616, 0.10)}


@pytest.mark.parametrize("quantity", list(REDUCTIONS))
def test_spline_reduction_near_the_papers(results, quantity):
    paper, band = REDUCTIONS[quantity]
    spline = results["comparison_1_spline"].summary()[f"{quantity}_force"][1]
    linear = results["comparison_1_linear"].summary()[f"{quantity}_force"][1]
    reduction = 1.0 - spline / linear
    assert abs(reduction - paper) <= band, (
        f"{quantity}: the spline takes {100 * reduction:.1f} % off, the paper {100 * paper:.1f} %"
    )
    detail = {o.name: o.detail for o in outcomes(results)}[f"spline_lowers_{quantity}"]
    assert f"{100 * reduction:.1f} % less; the paper: {100 * paper:.1f} % less" in detail


def test_compare_rows_are_the_summaries(results):
    for row in compare(results):
        summary = results[row.run].summary()
        assert row.gripwalk == summary[f"{row.quantity}_force"][row.gripper - 1]
        assert math.isclose(row.difference, row.gripwalk / row.paper - 1.0)


def test_results_do_not_depend_on_the_worker_process(results, direct_fast_run):
    assert direct_fast_run == results["comparison_2_T1"].summary()


# --- gripwalk reproduce --------------------------------------------------------------------

EXPECTED_FILES = (
    "comparison_1_forces.png",
    "comparison_2_forces.png",
    "snapshots_comparison_1_spline.png",
    "snapshots_comparison_1_linear.png",
    "snapshots_comparison_2_T2.png",
    "snapshots_comparison_2_T1.png",
    "summary.csv",
    "report.md",
)


def test_reproduce_writes_every_file(reproduced):
    for name in EXPECTED_FILES:
        path = reproduced / name
        assert path.is_file() and path.stat().st_size > 0, f"{name} missing or empty"
        if name.endswith(".png"):
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{name} is not a PNG"


def _csv(reproduced):
    with (reproduced / "summary.csv").open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_summary_csv_agrees_with_simulate(reproduced, results, direct_fast_run):
    rows = _csv(reproduced)
    assert len(rows) == 4 * 4
    expected = {"comparison_2_T1": direct_fast_run} | {
        key: res.summary() for key, res in results.items() if key != "comparison_2_T1"
    }
    for row in rows:
        s = expected[row["run"]]
        k = int(row["gripper"]) - 1
        assert float(row["mean_force"]) == s["mean_force"][k], row
        assert float(row["max_force"]) == s["max_force"][k], row
        assert (row["detached"] == "true") == s["detached"][k], row
        det = s["detach_time"][k]
        assert (row["detach_time"] == "") == (det is None), row
        if det is not None:
            assert float(row["detach_time"]) == det, row
        assert (row["goal_reached"] == "true") == s["goal_reached"], row
        assert (row["floating"] == "true") == s["floating"], row


def test_report_has_the_paper_numbers_definitions_and_outcomes(reproduced):
    report = (reproduced / "report.md").read_text()
    for _, _, paper, _, _ in REFERENCE.values():
        assert f"{paper:.3f}" in report
    assert "**mean**" in report and "**max**" in report
    assert report.count("time average") == 1, "mean is defined once"
    assert report.count("largest |F_e|") == 1, "max is defined once"
    assert 'anchor rule: "foothold"' in report, "the report states the anchor rule"
    assert "- ground contact: on" in report, "the report states the ground contact"
    for statement in (
        "the spline lowers the mean force",
        "the spline lowers the max force",
        "both trajectory shapes reach the goal",
        "at T = 2 s no gripper detaches",
        "at T = 1 s grippers detach and the robot floats away",
    ):
        assert statement in report, statement
    for name in EXPECTED_FILES[:6]:
        assert f"({name})" in report, f"report does not show {name}"


# --- the T = 1 s timeline ------------------------------------------------------------------


def test_timeline_is_the_fast_runs(results):
    """timeline(): gripper 3's planned touch-downs (sequence 1-3-4-2, T = 1 s), its largest
    force and when, every detachment and the floating, as the T = 1 s summary has them."""
    tl = timeline(results)
    s = results["comparison_2_T1"].summary()
    assert tl.gripper == 3
    assert tl.touchdowns == (0.5, 1.5, 2.5, 3.5)
    assert (tl.paper_time, tl.paper_force) == (1.5, 7.54) == (PAPER_PEAK_TIME, PAPER_PEAK_FORCE)
    assert tl.touchdown_of(PAPER_PEAK_TIME) == 2, "the paper's peak is the second touch-down"
    assert tl.touchdown_of(1.0) is None
    assert (tl.peak_time, tl.peak_force) == (s["max_force_time"][2], s["max_force"][2])
    assert list(tl.detach_times) == s["detach_time"]
    assert tl.floating_time == s["floating_time"]
    assert tl.offset == pytest.approx(tl.peak_time - 1.5)
    assert tl.on_time == (abs(tl.peak_time - 1.5) <= PEAK_TIME_TOLERANCE)


#: The calibrated model's T = 1 s timeline (seed 0; robot_description/README.md, "The
#: T = 1 s timeline"): gripper 1 breaks at its first touch-down, gripper 3 at its first,
#: the robot floats from 0.75 s; the paper's gripper 3 peaks at its second, 1.5 s.
KNOWN_TIMELINE = {"peak_time": 0.5, "detach_times": (0.25, None, 0.5, None), "floating": 0.75}


def test_timeline_of_the_calibrated_model(results):
    tl = timeline(results)
    assert tl.peak_time == pytest.approx(KNOWN_TIMELINE["peak_time"], abs=2e-3)
    assert tl.detach_times == pytest.approx(KNOWN_TIMELINE["detach_times"], abs=2e-3)
    assert tl.floating_time == pytest.approx(KNOWN_TIMELINE["floating"], abs=2e-3)
    assert not tl.on_time


def test_summary_csv_has_the_timeline_columns(reproduced, results, direct_fast_run):
    """summary.csv: the paper's max force on the row of the gripper it reports, its
    1.5 s beside gripwalk's time on the T = 1 s gripper 3 row only, and the floating time."""
    rows = _csv(reproduced)
    for column in ("max_force_time", "detach_time", "floating_time"):
        assert column in rows[0], column
    paper = {(v.run, v.quantity): v.value for v in PAPER_VALUES}
    for row in rows:
        run, gripper = row["run"], int(row["gripper"])
        reported = gripper == (2 if run.startswith("comparison_1") else 3)
        s = direct_fast_run if run == "comparison_2_T1" else results[run].summary()
        assert float(row["max_force_time"]) == s["max_force_time"][gripper - 1], row
        floating = s["floating_time"]
        assert row["floating_time"] == ("" if floating is None else repr(float(floating))), row
        assert row["paper_max_force"] == (repr(paper[run, "max"]) if reported else ""), row
        on_peak = run == "comparison_2_T1" and gripper == 3
        assert row["paper_max_force_time"] == ("1.5" if on_peak else ""), row


def test_report_has_the_timeline(reproduced, direct_fast_run):
    report = (reproduced / "report.md").read_text()
    section = report.split("## The T = 1 s timeline", 1)[1].split("\n## ", 1)[0]
    s = direct_fast_run
    assert "touches down at 0.5, 1.5, 2.5, 3.5 s" in section
    assert "7.54 N at 1.5 s" in section and "second touch-down" in section
    assert f"{s['max_force'][2]:.3f} N at {s['max_force_time'][2]:.3f} s" in section
    for k, t in enumerate(s["detach_time"]):
        when = "no" if t is None else f"{t:.3f} s"
        assert f"| gripper {k + 1} detaches | not given" in section
        assert f'("gradually") | {when} |' in section.split(f"gripper {k + 1} detaches")[1]
    floating = s["floating_time"]
    assert f"| the robot floats | yes, time not given | {floating:.3f} s |" in section
    assert "not within 0.1 s" in section


def test_reproduce_prints_the_table(reproduce_run):
    text = reproduce_run[1]
    assert "paper [N]" in text and "gripwalk [N]" in text
    for _, _, paper, _, _ in REFERENCE.values():
        assert f"{paper:.3f}" in text
    assert text.count("reproduced]") == 5
    assert text.count("[reproduced]") == 5 - len(NOT_REPRODUCED)


def test_reproduce_without_ground_contact_raises_the_spline_max(tmp_path, reproduced):
    """--no-ground-contact runs the same comparisons with grippers that pass through the
    rock: the lagging spline gripper then sinks in before its touch-down and the grasp
    spring snaps it out (measured, seed 0: max 0.637 N against 0.430 N with the contact)."""
    with contextlib.redirect_stdout(io.StringIO()):
        code = main(["reproduce", "--out", str(tmp_path), "--no-ground-contact", "--no-progress"])
    assert code == 0
    assert "- ground contact: off" in (tmp_path / "report.md").read_text()

    def spline_max(folder):
        rows = _csv(folder)
        return next(
            float(r["max_force"])
            for r in rows
            if r["run"] == "comparison_1_spline" and r["gripper"] == "2"
        )

    assert spline_max(tmp_path) > 1.3 * spline_max(reproduced)


def test_reproduce_rejects_bad_workers(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
