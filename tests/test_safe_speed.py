"""The fastest safe gait: bracketing and bisection on known force models, then the paper's case."""

from __future__ import annotations

import math

import pytest
from commandline import SAFE_SPEED_SHORT

from gripwalk.cli import main
from gripwalk.engine.simulation import simulate
from gripwalk.errors import ConfigurationError, SimulationDivergedError
from gripwalk.scenario import Scenario
from gripwalk.studies.safe_speed import fastest_safe_period, run_is_safe

BASE = Scenario.paper_comparison_2()
LIMIT = 0.8 * BASE.holding_force  # 4.72 N


def inverse_force(scenario):
    """Peak force 3 / T + 0.1 seed [N]: the worst seed (2) is safe above T* = 3 / 4.52 s."""
    peak = 3.0 / scenario.period + 0.1 * scenario.seed
    return {
        "max_force": [peak, peak / 2, peak / 3, peak / 4],
        "detached": [peak > BASE.holding_force, False, False, False],
    }


T_STAR = 3.0 / (LIMIT - 0.2)


def test_bisection_brackets_the_known_threshold_to_the_tolerance():
    found = fastest_safe_period(
        BASE, t_min=0.5, t_max=4.0, tolerance=0.05, executor="serial", run_fn=inverse_force
    )
    assert found.status == "bracketed"
    assert found.lower.period < T_STAR < found.upper.period == found.period
    assert found.period - found.lower.period == pytest.approx(0.05)
    assert found.speed == BASE.stride / found.period
    # the bracket's ends are neighbours on the grid 0.5 + 0.05 k that a sweep would try
    k = round((found.period - 0.5) / 0.05)
    assert found.period == round(0.5 + k * 0.05, 12) and k == math.ceil((T_STAR - 0.5) / 0.05)
    # two ends, then at most ceil(log2(3.5 / 0.05)) = 7 halvings of the 70 grid steps
    n = len(found.evaluations)
    assert 2 + 6 <= n <= 2 + 7
    assert len(found.runs) == 3 * n and set(found.runs["seed"]) == {0, 1, 2}
    for e in found.evaluations:
        assert e.safe == (e.period > T_STAR), e.period
        assert e.peak_force == pytest.approx(3.0 / e.period + 0.2)
        assert e.worst_seed == 2
    periods = sorted(e.period for e in found.evaluations)
    assert periods.index(found.period) == periods.index(found.lower.period) + 1
    assert set(found.bracket_runs["period"]) == {found.lower.period, found.period}
    assert found.monotonic


def test_a_detached_gripper_is_unsafe_whatever_its_force():
    def detaches_below_1_2(scenario):
        return {"max_force": [1.0] * 4, "detached": [scenario.period < 1.2, False, False, False]}

    found = fastest_safe_period(
        BASE, t_min=1.0, t_max=2.0, tolerance=0.01, executor="serial", run_fn=detaches_below_1_2
    )
    assert found.status == "bracketed"
    assert found.lower.period < 1.2 <= found.period <= found.lower.period + 0.01
    assert all(e.peak_force == 1.0 for e in found.evaluations)


def floats_below_1_2(scenario):
    """Low forces everywhere, but below T = 1.2 s every touch-down misses and the robot floats."""
    fast = scenario.period < 1.2
    return {
        "max_force": [1.0] * 4,
        "detached": [False] * 4,
        "missed": [fast] * 4,
        "floating": fast,
        "goal_reached": not fast,
    }


def test_a_floating_robot_is_unsafe_however_low_its_forces():
    found = fastest_safe_period(
        BASE, t_min=0.5, t_max=2.0, tolerance=0.05, executor="serial", run_fn=floats_below_1_2
    )
    assert found.status == "bracketed"
    assert found.lower.period == pytest.approx(1.15) and found.period == pytest.approx(1.2)
    for e in found.evaluations:
        assert e.peak_force == 1.0
        assert e.safe == (e.period >= 1.2), e.period
        expected = () if e.safe else ("missed grasp", "floating", "goal not reached")
        assert e.why == expected and e.reasons == (expected,) * 3, e.period
    row = next(line for line in found.format().splitlines() if line.startswith("  0.5000 "))
    assert row.split()[:4] == ["0.5000", "100.00", "1.0000", "0"]
    assert row.endswith("   no: missed grasp, floating, goal not reached"), row
    table = found.table()
    assert list(table["unsafe_because"])[0] == "missed grasp, floating, goal not reached"


@pytest.mark.parametrize(
    ("changes", "reasons"),
    [
        ({}, ()),
        ({"any_detached": True}, ("detached",)),
        ({"missed_3": True}, ("missed grasp",)),  # per-gripper columns of an older file
        ({"any_missed": "True"}, ("missed grasp",)),  # a cell read back as text
        ({"floating": True}, ("floating",)),
        ({"goal_reached": False}, ("goal not reached",)),
        ({"peak_force": 4.8}, ("peak force above the limit",)),
        ({"peak_force": math.nan}, ("peak force above the limit",)),
        (
            {"status": "error", "error": "SimulationDivergedError: at t = 1 s"},
            ("run failed (SimulationDivergedError)",),
        ),
    ],
)
def test_unsafe_reasons_name_each_failed_condition(changes, reasons):
    from gripwalk.studies.safe_speed import REASONS, run_is_safe, unsafe_reasons

    row = {
        "status": "ok",
        "peak_force": 4.0,
        "any_detached": False,
        "any_missed": False,
        "floating": False,
        "goal_reached": True,
    }
    if "missed_3" in changes:
        del row["any_missed"]
    row.update(changes)
    assert unsafe_reasons(row, LIMIT) == reasons
    assert run_is_safe(row, LIMIT) == (reasons == ())
    assert all(r.split(" (")[0] in REASONS for r in reasons)


def test_a_failed_run_is_unsafe():
    def diverges_on_seed_1_below_1_5(scenario):
        if scenario.seed == 1 and scenario.period < 1.5:
            raise SimulationDivergedError("diverged (test)")
        return {"max_force": [1.0] * 4, "detached": [False] * 4}

    found = fastest_safe_period(
        BASE,
        t_min=1.0,
        t_max=2.0,
        tolerance=0.1,
        executor="serial",
        run_fn=diverges_on_seed_1_below_1_5,
    )
    assert found.lower.period < 1.5 <= found.period
    assert math.isnan(found.lower.peak_force) and found.lower.worst_seed == 1
    assert "SimulationDivergedError" in found.format()


def test_safe_at_t_min_and_unsafe_at_t_max_are_reported():
    fast = fastest_safe_period(BASE, t_min=1.0, t_max=2.0, executor="serial", run_fn=inverse_force)
    assert (fast.status, fast.period, fast.lower) == ("t_min_safe", 1.0, None)
    assert len(fast.evaluations) == 2
    assert "may be shorter" in fast.format()
    slow = fastest_safe_period(BASE, t_min=0.1, t_max=0.5, executor="serial", run_fn=inverse_force)
    assert (slow.status, slow.period, slow.speed, slow.upper) == ("none_safe", None, None, None)
    assert slow.lower.period == 0.5
    assert "no safe period up to t_max = 0.5000 s" in slow.format()


def test_a_search_with_a_results_file_resumes_without_rerunning(tmp_path):
    path = tmp_path / "safe.csv"
    first = fastest_safe_period(
        BASE, t_min=0.5, t_max=4.0, executor="serial", run_fn=inverse_force, results_path=path
    )
    computed = []
    again = fastest_safe_period(
        BASE,
        t_min=0.5,
        t_max=4.0,
        executor="serial",
        run_fn=inverse_force,
        results_path=path,
        on_result=computed.append,
    )
    assert computed == [] and again.period == first.period


def test_the_plot_is_written(tmp_path):
    found = fastest_safe_period(
        BASE, t_min=0.5, t_max=4.0, tolerance=0.2, executor="serial", run_fn=inverse_force
    )
    png = tmp_path / "safe.png"
    fig = found.plot(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "holding force" in labels and "safety limit (0.8 x holding)" in labels


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"safety_factor": 1.5}, "safety_factor must be in (0, 1], got 1.5"),
        ({"t_min": 0.0}, "t_min must be a finite number > 0 [s], got 0.0"),
        ({"t_min": 2.0, "t_max": 1.0}, "t_max must be a finite number > t_min = 2.0 [s], got 1.0"),
        ({"tolerance": 0}, "tolerance must be a finite number > 0 [s], got 0"),
        ({"seeds": ()}, "seeds must be a non-empty list of distinct integers, got ()"),
        ({"seeds": (0, 0)}, "seeds must be a non-empty list of distinct integers, got (0, 0)"),
    ],
)
def test_bad_arguments_raise_configuration_errors(kwargs, message):
    with pytest.raises(ConfigurationError) as info:
        fastest_safe_period(BASE, executor="serial", run_fn=inverse_force, **kwargs)
    assert str(info.value) == message


SHORT_FLAGS = SAFE_SPEED_SHORT


def test_safe_speed_command(tmp_path, capsys):
    png = tmp_path / "safe.png"
    assert main(["safe-speed", *SHORT_FLAGS, "--holding-force", "100", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "already safe at t_min = 1.0000 s (speed 50.00 mm/s)" in out
    assert png.exists()
    assert main(["safe-speed", *SHORT_FLAGS, "--holding-force", "0.01"]) == 1
    assert "no safe period up to t_max = 2.0000 s" in capsys.readouterr().out
    assert main(["safe-speed", "--seeds", "x"]) == 2
    assert "--seeds must be integers" in capsys.readouterr().err


# --- the paper's question ---------------------------------------------------------------


def test_fastest_safe_period_of_the_paper_lies_between_1_and_2_s():
    """Comparison II (spline, 4 cycles): T = 1 s detaches, T = 2 s holds (2.89 N in the paper).

    The paper's question is whether a grip breaks, so the limit is the holding force
    itself (safety factor 1): at T = 2 s the calibrated model's largest force over
    seeds 0-2 is 2.33 N, at T = 1 s a touch-down breaks a grip. dt = 5e-4 s instead of
    2e-4 s: the peak forces agree to 2 % (robot_description/README.md) and it runs 2.5
    times faster.
    """
    scenario = Scenario.paper_comparison_2(period=2.0).replace(dt=5e-4)
    found = fastest_safe_period(
        scenario,
        safety_factor=1.0,
        t_min=1.0,
        t_max=2.0,
        tolerance=0.05,
        executor="processes",
        workers=2,
    )
    ends = {e.period: e.peak_force for e in found.evaluations[:2]}
    assert found.status == "bracketed", (
        f"the paper's T = 1 s must be unsafe and T = 2 s safe; worst peak forces {ends} N "
        f"against the limit {found.force_limit:.2f} N"
    )
    assert 1.0 < found.period <= 2.0
    assert found.period - found.lower.period <= 0.05 + 1e-12  # neighbours on the 0.05 s grid
    # the bracket's runs behave as claimed: just above is safe on every seed, just below not
    limit = found.force_limit
    above = found.runs[found.runs["period"] == found.period]
    below = found.runs[found.runs["period"] == found.lower.period]
    assert len(above) == 3 and (above["peak_force_N"] < limit).all()
    assert not above["any_detached"].any()
    assert ((below["peak_force_N"] >= limit) | below["any_detached"]).any()
    # and an independent simulation of the worst seed on each side agrees
    worst_below = simulate(scenario.replace(period=found.lower.period, seed=found.lower.worst_seed))
    assert max(worst_below.summary()["max_force"]) >= limit
    worst_above = simulate(scenario.replace(period=found.period, seed=found.upper.worst_seed))
    assert max(worst_above.summary()["max_force"]) < limit
    assert not any(worst_above.summary()["detached"])


def test_search_on_the_real_simulation_brackets_a_limit_set_between_its_ends():
    """The whole path on real (short) runs, whatever the model's calibration.

    The holding force is put so that the limit lies halfway between the peak forces
    of the two ends; a run that stays below the limit never detaches, so its peak
    force does not depend on the holding force.
    """
    from gripwalk.studies.sweeps import sweep

    short = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=1e-3, settle_time=0.0)
    # the ends' peak forces with grippers that never let go
    ends = sweep(short.replace(holding_force=1e6), {"period": [1.0, 2.0]}, executor="serial")
    peak_fast, peak_slow = ends["peak_force_N"]
    assert peak_fast > peak_slow
    holding = 0.5 * (peak_fast + peak_slow) / 0.8
    scenario = short.replace(holding_force=holding)
    found = fastest_safe_period(
        scenario, seeds=(0,), t_min=1.0, t_max=2.0, tolerance=0.1, executor="serial"
    )
    assert found.status == "bracketed" and 1.0 < found.period <= 2.0
    assert found.evaluations[1].peak_force == peak_slow
    assert found.period - found.lower.period <= 0.1 + 1e-12  # neighbours on the 0.1 s grid
    above = simulate(scenario.replace(period=found.period)).summary()
    below = simulate(scenario.replace(period=found.lower.period)).summary()
    assert max(above["max_force"]) < found.force_limit and not any(above["detached"])
    assert max(below["max_force"]) >= found.force_limit or any(below["detached"])


def test_fastest_safe_period_of_comparison_2_agrees_with_a_sweep(tmp_path):
    """The default bounds (0.5 to 4 s): T = 0.5 s misses every grasp and floats with a
    low peak force, which must not pass for safe. The answer lies between the last
    unsafe and the first safe period of a sweep with the search's step (0.05 s)."""
    from gripwalk.studies.sweeps import sweep

    scenario = Scenario.paper_comparison_2()
    path = tmp_path / "runs.csv"  # the sweep reuses the search's runs
    found = fastest_safe_period(
        scenario, safety_factor=1.0, seeds=[0], executor="serial", results_path=path
    )
    fastest = min(found.evaluations, key=lambda e: e.period)
    assert fastest.period == 0.5 and not fastest.safe
    assert "missed grasp" in fastest.why and "floating" in fastest.why
    assert fastest.peak_force < found.force_limit  # the peak alone would call it safe
    row = next(line for line in found.format().splitlines() if line.startswith("  0.5000 "))
    assert row.endswith("   no: missed grasp, floating, goal not reached"), row

    periods = [round(0.5 + 0.05 * k, 12) for k in range(31)]  # 0.5 .. 2.0 s
    table = sweep(scenario, {"period": periods, "seed": [0]}, executor="serial", results_path=path)
    safe = {row["period"]: run_is_safe(row, found.force_limit) for _, row in table.iterrows()}
    unsafe = [T for T in periods if not safe[T]]
    last_unsafe = max(unsafe)
    first_safe = min(T for T in periods if last_unsafe < T)
    assert found.status == "bracketed"
    assert last_unsafe < found.period <= first_safe, (last_unsafe, found.period, first_safe)
    assert found.lower.period == pytest.approx(found.period - 0.05)
    assert all(safe[T] for T in periods if found.period <= T)


def test_safe_speed_command_reports_why_each_period_is_unsafe(tmp_path):
    """The real command in a subprocess: the reason of each unsafe period is printed."""
    import subprocess
    import sys

    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "gripwalk",
            "safe-speed",
            *SHORT_FLAGS[:8],  # --cycles 1 --dt 1e-3 --settle-time 0 --seeds 0
            "--t-min",
            "0.5",
            "--t-max",
            "2",
            "--tolerance",
            "0.5",
            "--safety-factor",
            "1",
            "--executor",
            "serial",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    row = next(line for line in lines if line.startswith("  0.5000"))
    assert row.endswith("no: missed grasp, floating, goal not reached"), row
    assert any(line.startswith("  2.0000") and line.endswith("yes") for line in lines)
    assert "Traceback" not in out.stderr


def test_an_envelope_is_judged_by_its_grip_use_not_a_force():
    """With a holding envelope a run is safe when every gripper's largest use of its
    envelope stays below the safety factor, whatever its force."""
    from gripwalk.studies.safe_speed import unsafe_reasons

    row = {
        "status": "ok",
        "peak_force": 9.0,  # far above 5.9 N, but a spine gripper may hold it in shear
        **{f"max_grip_use_{k}": u for k, u in enumerate([0.2, 0.79, 0.1, 0.3], start=1)},
    }
    assert unsafe_reasons(row, 0.8 * 5.9) == ("peak force above the limit",)
    assert unsafe_reasons(row, 0.8 * 5.9, use_limit=0.8) == ()
    assert unsafe_reasons({**row, "max_grip_use_2": 0.81}, 4.72, use_limit=0.8) == (
        "grip use above the limit",
    )


@pytest.mark.parametrize("gripper", [1, 2, 4])
@pytest.mark.parametrize("use", [0.8, math.nan, math.inf, None])
def test_an_envelope_use_at_the_limit_or_not_a_number_is_unsafe(gripper, use):
    """A grip use must stay strictly below the limit (0.8, the safety factor): one
    exactly at it is unsafe, and so is one that is NaN or missing (None: no column),
    whichever gripper's it is (a NaN is not the largest of the four, nor the
    smallest)."""
    from gripwalk.studies.safe_speed import run_is_safe, unsafe_reasons

    row = {
        "status": "ok",
        "peak_force": 1.0,
        **{f"max_grip_use_{k}": u for k, u in enumerate([0.2, 0.79, 0.1, 0.3], start=1)},
    }
    assert unsafe_reasons(row, 4.72, use_limit=0.8) == ()
    if use is None:
        del row[f"max_grip_use_{gripper}"]
    else:
        row[f"max_grip_use_{gripper}"] = use
    assert unsafe_reasons(row, 4.72, use_limit=0.8) == ("grip use above the limit",)
    assert not run_is_safe(row, 4.72, use_limit=0.8)


def test_the_search_under_an_envelope_calls_a_use_at_the_limit_or_nan_unsafe():
    """The search under an envelope (the 'spine' gripper) by the grip use alone: below
    T = 1.2 s gripper 2's use is exactly the safety factor, below 1.1 s NaN (gripper 3's
    too: not the first), above 1.2 s 0.5; the forces are far above the holding force
    throughout. The shortest safe period is the grid's first at or above 1.2 s."""
    envelope = BASE.with_gripper("spine")
    assert envelope.detachment == "envelope"

    def uses(scenario):
        T = scenario.period
        second = math.nan if T < 1.1 else 0.8 if T < 1.2 else 0.5
        return {
            "max_force": [50.0] * 4,
            "detached": [False] * 4,
            "max_grip_use": [0.1, second, second if T < 1.1 else 0.2, 0.3],
        }

    found = fastest_safe_period(
        envelope,
        safety_factor=0.8,
        t_min=1.0,
        t_max=2.0,
        tolerance=0.05,
        executor="serial",
        run_fn=uses,
    )
    assert found.status == "bracketed"
    assert found.lower.period < 1.2 <= found.period == pytest.approx(1.2)
    for e in found.evaluations:
        assert e.safe == (e.period >= 1.2), e.period
        assert e.why == (() if e.safe else ("grip use above the limit",))


def test_a_peak_force_at_the_limit_is_unsafe_a_margin_at_the_minimum_safe():
    """The peak force must stay strictly below the limit: at it, the run is unsafe;
    a hair below, safe. The smallest margin must stay at or above the minimum: at it,
    safe; a hair below or NaN, unsafe."""
    from gripwalk.studies.safe_speed import unsafe_reasons

    row = {"status": "ok", "peak_force": LIMIT}
    assert unsafe_reasons(row, LIMIT) == ("peak force above the limit",)
    assert unsafe_reasons({**row, "peak_force": math.nextafter(LIMIT, 0.0)}, LIMIT) == ()
    row = {"status": "ok", "peak_force": 1.0, "min_acceleration_margin_m_per_s2": 2.5}
    assert unsafe_reasons(row, LIMIT, min_margin=2.5) == ()
    for margin in (math.nextafter(2.5, 0.0), math.nan):
        below = {**row, "min_acceleration_margin_m_per_s2": margin}
        assert unsafe_reasons(below, LIMIT, min_margin=2.5) == ("margin below the minimum",)


def test_a_smallest_margin_is_a_criterion_beside_the_force():
    """min_margin: a run whose smallest acceleration margin falls below it is unsafe.
    On Comparison II (two cycles, seed 0) the margins measured: 5.03 m/s^2 at T = 2 s,
    5.65 at T = 3 s; asking 5.5 moves the fastest safe period from 2 s to 3 s."""
    from gripwalk.studies.safe_speed import fastest_safe_period, unsafe_reasons

    row = {"status": "ok", "peak_force": 1.0, "min_acceleration_margin": 4.0}
    assert unsafe_reasons(row, 4.72) == ()
    assert unsafe_reasons(row, 4.72, min_margin=4.5) == ("margin below the minimum",)
    assert unsafe_reasons({**row, "min_acceleration_margin": -math.inf}, 4.72, min_margin=0.0)
    base = Scenario.paper_comparison_2(cycles=2)
    search = {"seeds": [0], "t_min": 1.0, "t_max": 4.0, "tolerance": 1.0, "safety_factor": 1.0}
    plain = fastest_safe_period(base, executor="serial", progress=False, **search)
    firm = fastest_safe_period(base, min_margin=5.5, executor="serial", progress=False, **search)
    assert plain.period == 2.0 and firm.period == 3.0
    assert firm.lower.why == ("margin below the minimum",)
    assert "acceleration margin stays at or above 5.5 m/s^2" in firm.format()
    with pytest.raises(ConfigurationError, match="min_margin"):
        fastest_safe_period(base, min_margin=math.nan, **search)


def test_safe_speed_min_margin_on_the_command_line():
    from commandline import run_cli

    out = run_cli("safe-speed", *SAFE_SPEED_SHORT, "--min-margin", "100", "--no-progress")
    assert out.returncode == 1, out.stderr
    assert "margin below the minimum" in out.stdout and "Traceback" not in out.stderr
    bad = run_cli("safe-speed", *SAFE_SPEED_SHORT, "--min-margin", "inf")
    assert bad.returncode == 2 and "min_margin" in bad.stderr and "Traceback" not in bad.stderr
