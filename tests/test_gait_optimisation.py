"""optimize_gait: the search over swing shapes (issue 33)."""

from __future__ import annotations

import dataclasses

import pytest

import gripwalk as gw
from gripwalk.errors import ConfigurationError, GripwalkWarning
from gripwalk.plan.swings import SwingShape
from gripwalk.studies import gait_optimisation, shape_scores
from gripwalk.studies.gait_optimisation import optimize_gait
from gripwalk.studies.shape_scores import score_shapes

#: Comparison II at T = 1 s, one cycle: the spline detaches at its first touch-downs.
FAST = gw.Scenario.paper_comparison_2(period=1.0, cycles=1)


def test_the_spline_at_one_second_is_judged_unsafe_and_the_shape_is_its_point(kernel):
    spline, same = score_shapes(FAST, [None, SwingShape.spline()], (0,), workers=1)
    assert spline.holds == (False,) and spline.value > 1.0  # it detaches: use > 1
    # the spline as a swing shape is the spline, to rounding
    assert spline.holds == same.holds and same.uses == pytest.approx(spline.uses, rel=1e-12)
    run = gw.simulate(FAST)
    assert spline.uses[0] == max(run.stats["max_grip_use"])
    # a missed grasp, floating and the goal not reached add 1 each
    s = run.summary()
    failures = any(s["missed"]) + bool(s["floating"]) + (not s["goal_reached"])
    assert spline.value == pytest.approx(spline.uses[0] + failures)
    # its largest miss of a foothold, as the run's summary has it
    assert any(s["missed"]) and spline.misses[0] > FAST.grasp_tolerance
    assert spline.misses[0] == max(d for d in s["miss_distance"] if d is not None)


def test_the_search_starts_at_the_spline_and_is_reproducible(kernel):
    a = optimize_gait(FAST, seeds=(0,), budget=13, population=6, workers=2)
    b = optimize_gait(FAST, seeds=(0,), budget=13, population=6, workers=2)
    assert a.spline == score_shapes(FAST, [SwingShape.spline()], (0,))[0]
    assert a.evaluations == 13 and len(a.history) == 2  # the spline, then 2 x 6
    assert a.score.value <= a.spline.value
    assert list(a.history) == sorted(a.history, reverse=True)  # the best so far
    assert a.shape == b.shape and a.score == b.score
    gait = a.gait()
    assert gait.period == 1.0 and gait.robot == "paper"
    assert gait.found["seeds"] == [0] and gait.found["value"] == a.score.value
    assert set(gait.found["versions"]) == {"gripwalk", "pin", "numpy", "cma"}


def test_the_budget_is_never_exceeded_and_a_failure_ranks_below_any_hold(kernel):
    # the spline, then whole populations while one fits: 1 + 6 of a budget of 10
    assert optimize_gait(FAST, seeds=(0,), budget=10, population=6).evaluations == 7
    # by force_ratio a walk that lets go scores above any ratio of a walk that holds
    (spline,) = score_shapes(FAST, [SwingShape.spline()], (0,), objective="force_ratio")
    assert spline.holds == (False,)
    assert spline.value >= shape_scores.FORCE_FAILURE_PENALTY


def test_an_interrupted_search_resumes_from_its_checkpoint(kernel, tmp_path, monkeypatch):
    whole = optimize_gait(FAST, seeds=(0,), budget=13, population=6, workers=2)
    checkpoint = tmp_path / "search.pkl"
    calls = []
    real = gait_optimisation.score_shapes

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:  # the spline, the first population, then Ctrl-C
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(gait_optimisation, "score_shapes", interrupted)
    stopped = optimize_gait(
        FAST, seeds=(0,), budget=13, population=6, workers=2, checkpoint=checkpoint
    )
    assert stopped.status == "interrupted" and stopped.evaluations == 7
    assert checkpoint.exists()
    monkeypatch.setattr(gait_optimisation, "score_shapes", real)
    resumed = optimize_gait(
        FAST, seeds=(0,), budget=13, population=6, workers=2, checkpoint=checkpoint
    )
    assert resumed.status == "budget" and resumed.evaluations == 13
    assert resumed.shape == whole.shape and resumed.history == whole.history


def test_the_population_runs_alike_on_worker_processes_and_a_dask_cluster(kernel):
    # the search's result does not depend on where its runs go
    threads = optimize_gait(FAST, seeds=(0, 1), budget=7, population=6, workers=2)
    for executor in ("processes", "dask"):
        found = optimize_gait(
            FAST, seeds=(0, 1), budget=7, population=6, workers=2, executor=executor
        )
        assert found.shape == threads.shape, executor
        assert found.score == threads.score and found.spline == threads.spline, executor


def test_by_fastest_period_a_safe_walk_scores_its_period_an_unsafe_one_above_all(kernel):
    spline = SwingShape.spline()
    slow, fast = score_shapes(
        FAST, [spline, spline], (0,), objective="fastest_period", periods=[2.0, 1.0], slowest=2.5
    )
    # at T = 2 s the spline holds with a peak use of 0.35: safe, it scores its period
    assert slow.period == 2.0 and slow.holds == (True,) and slow.uses[0] < 0.8
    assert slow.value == 2.0
    # at T = 1 s it lets go: above the slowest period searched, by how much and how
    assert fast.period == 1.0 and fast.holds == (False,) and fast.value > 2.5 + 1.0
    # a safety factor below the walk's peak use makes the same walk unsafe
    (strict,) = score_shapes(
        FAST, [spline], (0,), objective="fastest_period", periods=[2.0], safety_factor=0.3
    )
    assert strict.value == pytest.approx(shape_scores.PERIOD_RANGE[1] + slow.uses[0] - 0.3)


def test_the_fastest_period_search_moves_the_period_and_records_it(kernel):
    found = optimize_gait(
        FAST, seeds=(0,), objective="fastest_period", budget=33, population=16, workers=2
    )
    period = found.scenario.period
    assert found.spline.period == 1.0 and found.spline.value > 2.0  # the spline: unsafe
    # two populations find a safe walk (at 1.045 s): it scores its period
    assert found.score.holds == (True,) and found.score.uses[0] <= 0.8
    assert found.score.period == period == found.score.value and period != 1.0
    assert 0.4 <= period <= 2.0 and found.gait().period == period
    # the walk of the gait file at that period is the one scored
    again = score_shapes(found.scenario, [found.shape], (0,), objective="fastest_period")[0]
    assert again.uses == found.score.uses and again.value == period


#: A shape whose path dips a third of H under the line between its footholds after
#: its apex (the T = 1 s optimum of a search without the rule).
DIPPING = dataclasses.replace(
    SwingShape.spline(),
    duration=0.6463,
    apex_time=0.2025,
    apex_advance=0.6568,
    apex_height=1.0203,
    apex_speed=0.1608,
    lift_acceleration=(-8.7129, -25.0611),
    apex_acceleration_before=(-41.9966, -64.3784),
    apex_acceleration_after=(0.3686, -144.587),
    land_acceleration=(-4.7297, 74.5768),
)


def test_a_shape_planned_into_the_rock_is_not_run_and_scores_as_refused(monkeypatch):
    assert DIPPING.lowest()[0] < -0.3
    calls = []
    real = shape_scores._summaries

    def counted(scenarios, *args):
        calls.append(len(scenarios))
        return real(scenarios, *args)

    monkeypatch.setattr(shape_scores, "_summaries", counted)
    (refused,) = score_shapes(FAST, [DIPPING], (0, 1), under_line=0.02)
    assert calls == [0] and refused.holds == (False, False)
    assert refused.value == shape_scores.REFUSED_SCORE["max_grip_use"]
    # without the rule it runs (and the run is told of it: see test_trajectory)
    with pytest.warns(GripwalkWarning, match="under the line between its footholds"):
        (ran,) = score_shapes(FAST, [DIPPING], (0,), workers=1)
    assert calls[-1] == 1 and ran.holds == (True,)


def test_a_search_from_a_start_of_ones_own_scores_it_and_the_spline(kernel):
    begin = dataclasses.replace(SwingShape.spline(), duration=0.8)
    found = optimize_gait(FAST, seeds=(0,), budget=8, population=6, start=begin, workers=2)
    assert found.evaluations == 8  # the spline, the start, one population of 6
    (first,) = score_shapes(FAST, [begin], (0,))
    assert found.score.value <= first.value < found.spline.value
    assert found.spline == score_shapes(FAST, [SwingShape.spline()], (0,))[0]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"objective": "speed"},
            "objective must be one of max_grip_use, force_ratio, fastest_period, got 'speed'",
        ),
        ({"budget": 0}, "budget must be"),
        ({"population": 1}, "population must be"),
        ({"seeds": ()}, "seeds must name at least one terrain seed"),
        ({"executor": "gpu"}, "executor must be one of"),
        ({"address": "tcp://host:8786"}, "address is for the 'dask' executor only"),
        ({"safety_factor": 1.5}, r"safety_factor must be in \(0, 1\], got 1.5"),
        (
            {"start": dataclasses.replace(SwingShape.spline(), duration=0.2)},
            r"the search's start is outside its bounds: duration = 0.2 \(bounds 0.4 to 1\)",
        ),
        (
            {"budget": 1, "start": dataclasses.replace(SwingShape.spline(), duration=0.8)},
            "budget must be >= 2 with a start of one's own",
        ),
        (
            {"objective": "fastest_period", "period_range": (0.4, 0.9)},
            r"period_range \(0.4, 0.9\) s excludes the scenario's period 1 s",
        ),
        ({"objective": "fastest_period", "period_range": (2.0, 1.0)}, "0 < shortest < longest"),
    ],
)
def test_bad_input_is_named_before_any_simulation(kwargs, message, monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("simulated")

    monkeypatch.setattr(gait_optimisation, "score_shapes", never)
    with pytest.raises(ConfigurationError, match=message):
        optimize_gait(FAST, **kwargs)


def test_a_checkpoint_of_another_search_is_refused(kernel, tmp_path):
    checkpoint = tmp_path / "search.pkl"
    optimize_gait(FAST, seeds=(0,), budget=7, population=6, workers=2, checkpoint=checkpoint)
    with pytest.raises(ConfigurationError, match="is of another search"):
        optimize_gait(FAST, seeds=(1,), budget=7, population=6, checkpoint=checkpoint)


def test_the_command_line_optimises_checks_held_out_seeds_and_writes_the_gait(kernel, tmp_path):
    from commandline import run_cli

    from gripwalk.plan.gait_files import load_gait

    out = tmp_path / "gait.toml"
    args = ["--preset", "comparison-2-T1", "--seeds", "0", "--held-out", "10", "--budget", "13"]
    done = run_cli("optimize", *args, "--population", "6", "--out", str(out), cwd=tmp_path)
    assert done.returncode in (0, 1), done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("optimised the swing shape of comparison_2_T1 (T = 1 s)")
    rows = [line.split() for line in lines[2:6]]
    assert [row[:2] for row in rows] == [
        ["training", "spline"],
        ["training", "optimised"],
        ["held-out", "spline"],
        ["held-out", "optimised"],
    ]
    assert rows[0][2:4] == ["1.000", "0/1"]  # the spline detaches at T = 1 s
    gait = load_gait(out)
    assert gait.period == 1.0 and gait.found["seeds"] == [0] and gait.found["evaluations"] == 13
    # the gait file replays: the held-out row is the optimum's walk on seed 10
    replay = run_cli("simulate", "--preset", "comparison-2-T1", "--seed", "10", "--gait", str(out))
    assert replay.returncode == 0, replay.stderr
    brief = run_cli("optimize", *args, "--population", "6", "--brief", "--out", str(out))
    assert brief.returncode in (0, 1), brief.stderr
    (line,) = brief.stdout.splitlines()
    assert line.startswith("comparison_2_T1 (T = 1 s) on held-out seeds: the optimised swing")
    assert "the spline on 0/1" in line and str(out) in line
    bad = run_cli("optimize", "--preset", "comparison-2-T1", "--seed", "3", cwd=tmp_path)
    assert bad.returncode == 2 and "give the terrain seeds with --seeds" in bad.stderr
    assert "Traceback" not in bad.stderr
    # by fastest_period the period is searched too, and the line says where it ended
    fastest = run_cli(
        "optimize",
        *args,
        "--population",
        "6",
        "--brief",
        "--objective",
        "fastest_period",
        "--out",
        str(tmp_path / "fastest.toml"),
    )
    assert fastest.returncode in (0, 1), fastest.stderr
    (line,) = fastest.stdout.splitlines()
    # (13 shapes find none safe: the line says so, and where the best one is)
    assert line.startswith("comparison_2_T1: no walk found safe in (0.4, 2) s; the best is at T")
    period = float(line.split("T = ")[1].split()[0])
    assert load_gait(tmp_path / "fastest.toml").period == pytest.approx(period, abs=5e-4)
    narrow = run_cli(
        "optimize",
        *args,
        "--objective",
        "fastest_period",
        "--period-range",
        "0.4,0.9",
        cwd=tmp_path,
    )
    assert narrow.returncode == 2 and "--period-range (0.4, 0.9) s excludes" in narrow.stderr
    for flags, message in (
        (
            ["--objective", "fastest_period", "--period-range", "2,1"],
            "--period-range must be (shortest, longest) with 0 < shortest",
        ),
        (["--period-range", "0.4,2"], "--period-range is for --objective fastest_period"),
        (["--period-target", "0.5"], "--period-target is for --objective fastest_period"),
        (["--safety-factor", "1.2"], "--safety-factor must be in (0, 1], got 1.2"),
    ):
        refused = run_cli("optimize", *args, *flags, cwd=tmp_path)
        assert refused.returncode == 2 and message in refused.stderr, (flags, refused.stderr)
        assert refused.stderr.count("\n") == 1
