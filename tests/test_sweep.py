"""Sweeps: the same table on every executor, resumable results files, Monte Carlo statistics."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from gripwalk.cli import main
from gripwalk.engine.simulation import simulate
from gripwalk.errors import ConfigurationError, SimulationDivergedError
from gripwalk.scenario import Scenario
from gripwalk.studies.montecarlo import (
    detachment_statistics,
    monte_carlo,
    plot_monte_carlo,
    wilson_interval,
)
from gripwalk.studies.result_store import ResultStore
from gripwalk.studies.sweep_grid import grid_scenarios, run_id
from gripwalk.studies.sweeps import sweep

#: A short walk (one cycle, coarse step, no settling): a fraction of a second.
SHORT = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=1e-3, settle_time=0.0)
GRID = {"period": [1.0, 1.5], "seed": [0, 1]}


@pytest.fixture(scope="module")
def serial_frame() -> pd.DataFrame:
    return sweep(SHORT, GRID, executor="serial")


class Interrupt:
    """An ``on_result`` callback that raises KeyboardInterrupt after ``after`` runs."""

    def __init__(self, after: int) -> None:
        self.after = after
        self.calls = 0

    def __call__(self, record: dict) -> None:
        self.calls += 1
        if self.calls >= self.after:
            raise KeyboardInterrupt


class Counter:
    """An ``on_result`` callback counting the runs computed."""

    def __init__(self) -> None:
        self.ids: list[str] = []

    def __call__(self, record: dict) -> None:
        self.ids.append(record["run_id"])


# --- the table ------------------------------------------------------------------------


def test_grid_is_the_cartesian_product_in_order():
    scenarios = grid_scenarios(SHORT, GRID)
    assert [(sc.period, sc.seed) for sc in scenarios] == [(1.0, 0), (1.0, 1), (1.5, 0), (1.5, 1)]
    two = grid_scenarios([SHORT, SHORT.replace(trajectory="linear")], {"seed": [0, 1]})
    assert [(sc.trajectory, sc.seed) for sc in two] == [
        ("spline", 0),
        ("spline", 1),
        ("linear", 0),
        ("linear", 1),
    ]


def test_run_id_is_a_stable_hash_of_the_scenario():
    rid = run_id(SHORT)
    assert len(rid) == 16 and int(rid, 16) >= 0
    assert (
        run_id(Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=1e-3, settle_time=0.0))
        == rid
    )
    assert run_id(SHORT.replace(seed=1)) != rid


def test_sweep_table_columns_and_values_match_simulate(serial_frame):
    frame = serial_frame
    assert list(frame.columns[:3]) == ["run_id", "period", "seed"]
    for name in ("max_force_N_1", "max_force_N_4", "detached_1", "detached_4", "mean_force_N_2"):
        assert name in frame.columns, name
    # after the metrics: status, error, the other scenario fields, then the provenance
    status = list(frame.columns).index("status")
    assert list(frame.columns[status : status + 3]) == ["status", "error", "name"]
    assert list(frame.columns[-2:]) == ["gripwalk_version", "model_hash"]
    assert list(frame["run_id"]) == [run_id(sc) for sc in grid_scenarios(SHORT, GRID)]
    assert (frame["status"] == "ok").all()
    summary = simulate(SHORT.replace(period=1.5, seed=1)).summary()
    row = frame.iloc[3]
    assert [row[f"max_force_N_{g}"] for g in range(1, 5)] == summary["max_force"]
    assert [bool(row[f"detached_{g}"]) for g in range(1, 5)] == summary["detached"]
    assert row["peak_force_N"] == max(summary["max_force"])
    assert row["distance_m"] == summary["distance"]


def test_serial_processes_and_dask_give_identical_tables(serial_frame):
    from distributed import LocalCluster

    processes = sweep(SHORT, GRID, executor="processes", workers=2)
    pd.testing.assert_frame_equal(processes, serial_frame)
    with LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        dask = sweep(SHORT, GRID, executor="dask", address=cluster.scheduler_address)
    pd.testing.assert_frame_equal(dask, serial_frame)
    # without an address the sweep starts (and closes) its own LocalCluster
    own = sweep(SHORT, {"period": [1.5], "seed": [0, 1]}, executor="dask", workers=2)
    pd.testing.assert_frame_equal(own, serial_frame.iloc[2:].reset_index(drop=True))


# --- resuming -------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_interrupted_serial_sweep_resumes_without_recomputing(tmp_path, serial_frame, suffix):
    path = tmp_path / f"sweep.{suffix}"
    calls: list[Scenario] = []

    def counting(scenario):  # the real simulation, counted
        calls.append(scenario)
        return simulate(scenario).summary()

    with pytest.raises(KeyboardInterrupt):
        sweep(
            SHORT,
            GRID,
            executor="serial",
            results_path=path,
            run_fn=counting,
            on_result=Interrupt(after=2),
        )
    assert len(calls) == 2
    assert len(ResultStore(path)) == 2
    first = {run_id(sc) for sc in calls}
    calls.clear()
    frame = sweep(SHORT, GRID, executor="serial", results_path=path, run_fn=counting)
    assert len(calls) == 2 and not first & {run_id(sc) for sc in calls}
    pd.testing.assert_frame_equal(frame, serial_frame)
    calls.clear()
    again = sweep(SHORT, GRID, executor="serial", results_path=path, run_fn=counting)
    assert calls == []
    pd.testing.assert_frame_equal(again, serial_frame)


def test_interrupted_process_sweep_resumes_without_recomputing(tmp_path, serial_frame):
    path = tmp_path / "sweep.csv"
    with pytest.raises(KeyboardInterrupt):
        sweep(
            SHORT,
            GRID,
            executor="processes",
            workers=2,
            results_path=path,
            on_result=Interrupt(after=2),
        )
    stored = set(ResultStore(path).records)
    assert len(stored) == 2
    computed = Counter()
    frame = sweep(
        SHORT, GRID, executor="processes", workers=2, results_path=path, on_result=computed
    )
    assert len(computed.ids) == 2 and not stored & set(computed.ids)
    pd.testing.assert_frame_equal(frame, serial_frame)


def test_a_line_cut_short_is_dropped_and_rerun(tmp_path, serial_frame):
    path = tmp_path / "sweep.csv"
    sweep(SHORT, GRID, executor="serial", results_path=path)
    text = path.read_text()
    path.write_text(text[: len(text) - 25])  # the last row loses its end
    computed = Counter()
    frame = sweep(SHORT, GRID, executor="serial", results_path=path, on_result=computed)
    assert computed.ids == [serial_frame["run_id"].iloc[-1]]
    pd.testing.assert_frame_equal(frame, serial_frame)
    assert len(path.read_text().splitlines()) == 1 + len(serial_frame)


def test_a_wider_grid_on_the_same_file_runs_only_the_new_scenarios(tmp_path, serial_frame):
    path = tmp_path / "sweep.csv"
    sweep(SHORT, GRID, executor="serial", results_path=path)
    computed = Counter()
    frame = sweep(
        SHORT,
        {**GRID, "trajectory": ["spline", "linear"]},
        executor="serial",
        results_path=path,
        on_result=computed,
    )
    assert len(frame) == 8 and len(computed.ids) == 4
    assert set(frame.loc[frame["trajectory"] == "linear", "run_id"]) == set(computed.ids)


# --- failures and bad input -------------------------------------------------------------


def _diverges_at_short_periods(scenario):
    if scenario.period < 1.2:
        raise SimulationDivergedError("simulation diverged at t = 0.1 s (test)")
    return {"max_force": [1.0, 2.0, 3.0, 4.0], "detached": [False] * 4}


def test_a_failed_run_is_a_row_with_its_error_and_is_not_rerun(tmp_path):
    path = tmp_path / "sweep.csv"
    frame = sweep(
        SHORT, GRID, executor="serial", results_path=path, run_fn=_diverges_at_short_periods
    )
    assert list(frame["status"]) == ["error", "error", "ok", "ok"]
    assert (
        frame["error"].iloc[0] == "SimulationDivergedError: simulation diverged at t = 0.1 s (test)"
    )
    assert math.isnan(frame["peak_force_N"].iloc[0]) and frame["peak_force_N"].iloc[2] == 4.0
    computed = Counter()
    again = sweep(
        SHORT,
        GRID,
        executor="serial",
        results_path=path,
        run_fn=_diverges_at_short_periods,
        on_result=computed,
    )
    assert computed.ids == []
    pd.testing.assert_frame_equal(again, frame)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"grid": {"perod": [1.0]}}, "grid parameter 'perod' is not a scenario parameter"),
        ({"grid": {"period": []}}, "grid['period'] must be a non-empty list of values, got []"),
        ({"grid": {"period": [-1.0]}}, "period must be a finite number > 0 [s], got -1.0"),
        (
            {"executor": "fibers"},
            "executor must be one of 'local', 'serial', 'threads', 'processes', 'dask'",
        ),
        ({"workers": 0}, "workers must be an integer >= 1, got 0"),
        ({"executor": "serial", "address": "tcp://x:1"}, "address is for the 'dask' executor"),
        ({"results_path": "out.json"}, "results_path must end in .csv, .parquet, .pq"),
    ],
)
def test_bad_sweep_arguments_raise_configuration_errors(kwargs, message):
    kwargs = {"grid": GRID, **kwargs}
    with pytest.raises(ConfigurationError) as info:
        sweep(SHORT, **kwargs)
    assert message in str(info.value)


# --- the command line -----------------------------------------------------------------


def test_sweep_command_writes_the_table_and_resumes(tmp_path, capsys, serial_frame):
    out = tmp_path / "sweep.csv"
    argv = [
        "sweep",
        "--preset",
        "comparison-2-T1",
        "--cycles",
        "1",
        "--dt",
        "1e-3",
        "--settle-time",
        "0",
        "--grid",
        "period=1,1.5",
        "--grid",
        "seed=0..1",
        "--executor",
        "serial",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    assert "4 runs (4 computed, 0 already in" in capsys.readouterr().out
    table = pd.read_csv(out, dtype={"run_id": str})
    # the flags' scenario is SHORT, named after what the flags changed in the preset
    name = "comparison_2_T1 with cycles=1, dt=0.001, settle_time=0"
    assert (table["name"] == name).all()
    named = grid_scenarios(SHORT.replace(name=name), GRID)
    assert list(table["run_id"]) == [run_id(sc) for sc in named]
    assert list(table["max_force_N_3"]) == list(serial_frame["max_force_N_3"])
    assert main(argv) == 0
    assert "4 runs (0 computed, 4 already in" in capsys.readouterr().out


def test_sweep_command_bad_grid_exits_2_with_one_line(capsys):
    assert main(["sweep", "--grid", "seed=a", "--out", "unused.csv"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["gripwalk: error: --grid 'seed=a': seed values must be integers or ranges A..B"]


# --- Monte Carlo ----------------------------------------------------------------------


def _fake_terrain_run(scenario):
    """Seeds below 2 detach gripper 3 on the linear trajectory at T = 1 s; forces known."""
    linear = scenario.trajectory == "linear"
    detach = linear and scenario.period == 1.0 and scenario.seed < 2
    peak = 6.0 if detach else 1.0 / scenario.period + 0.1 * scenario.seed
    return {
        "mean_force": [0.5, 0.5, 0.5, 0.5],
        "max_force": [peak / 2, peak / 2, peak, peak / 2],
        "detached": [False, False, detach, False],
        "goal_reached": not detach,
        "floating": False,
    }


def test_monte_carlo_statistics_are_exact_on_a_known_model(tmp_path):
    stats = monte_carlo(
        SHORT, periods=[1.0, 2.0], seeds=range(4), executor="serial", run_fn=_fake_terrain_run
    )
    assert list(zip(stats["trajectory"], stats["period"], strict=True)) == [
        ("spline", 1.0),
        ("spline", 2.0),
        ("linear", 1.0),
        ("linear", 2.0),
    ]
    row = stats.iloc[2]
    assert row["runs"] == 4 and row["detached_runs"] == 2 and row["detach_probability"] == 0.5
    assert row["detach_probability_3"] == 0.5 and row["detach_probability_1"] == 0.0
    assert (row["detach_ci_low"], row["detach_ci_high"]) == wilson_interval(2, 4)
    assert row["goal_probability"] == 0.5 and row["peak_force_max_N"] == 6.0
    spline_1 = stats.iloc[0]
    assert spline_1["detach_probability"] == 0.0
    assert spline_1["peak_force_mean_N"] == pytest.approx(1.15)
    assert spline_1["peak_force_min_N"] == 1.0
    assert spline_1["peak_force_max_N"] == pytest.approx(1.3)
    assert stats["speed_m_per_s"].tolist() == [0.05, 0.025, 0.05, 0.025]
    assert (stats["holding_force"] == SHORT.holding_force).all()
    png = tmp_path / "montecarlo.png"
    plot_monte_carlo(stats, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_wilson_interval_matches_the_formula():
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and high == pytest.approx(0.27753, abs=1e-5)
    low, high = wilson_interval(5, 10)
    assert (low, high) == pytest.approx((0.23659, 0.76341), abs=1e-5)
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    for n in range(1, 40):  # the interval always holds the estimate (no negative error bars)
        for k in range(n + 1):
            low, high = wilson_interval(k, n)
            assert 0.0 <= low <= k / n <= high <= 1.0, (k, n)


def test_monte_carlo_runs_the_real_simulation(serial_frame):
    stats = monte_carlo(
        SHORT, periods=[1.0], trajectories=("spline",), seeds=[0, 1], executor="serial"
    )
    assert stats["runs"].tolist() == [2]
    peaks = serial_frame.loc[serial_frame["period"] == 1.0, "peak_force_N"]
    assert stats["peak_force_max_N"].iloc[0] == peaks.max()
    runs = sweep(
        SHORT, {"trajectory": ["spline"], "period": [1.0], "seed": [0, 1]}, executor="serial"
    )
    pd.testing.assert_frame_equal(
        detachment_statistics(runs, SHORT.holding_force, SHORT.stride), stats
    )


def test_grid_values_may_be_numpy_arrays_and_ranges():
    import numpy as np

    scenarios = grid_scenarios(SHORT, {"period": np.array([1.0, 2.0]), "seed": range(2)})
    assert [(sc.period, sc.seed) for sc in scenarios] == [(1.0, 0), (1.0, 1), (2.0, 0), (2.0, 1)]
    assert all(type(sc.period) is float and type(sc.seed) is int for sc in scenarios)


def test_one_execution_object_for_every_study(tmp_path, serial_frame):
    """sweep, monte_carlo and fastest_safe_period take the same Execution, or its fields
    as keywords; an unknown option is refused with the known ones."""
    from gripwalk.studies.safe_speed import fastest_safe_period
    from gripwalk.studies.sweeps import Execution

    serial = Execution(executor="serial")
    pd.testing.assert_frame_equal(sweep(SHORT, GRID, execution=serial), serial_frame)
    path = tmp_path / "runs.csv"
    # the object with a keyword on top: the keyword wins
    frame = sweep(SHORT, GRID, execution=serial, results_path=path)
    pd.testing.assert_frame_equal(frame, serial_frame)
    assert len(ResultStore(path)) == len(serial_frame)
    by_object = monte_carlo(
        SHORT, periods=[1.0], trajectories=["spline"], seeds=[0, 1], execution=serial
    )
    by_keywords = monte_carlo(
        SHORT, periods=[1.0], trajectories=["spline"], seeds=[0, 1], executor="serial"
    )
    pd.testing.assert_frame_equal(by_object, by_keywords)
    found = fastest_safe_period(SHORT, 1.0, [0], 1.0, 2.0, 0.5, execution=serial)
    again = fastest_safe_period(SHORT, 1.0, [0], 1.0, 2.0, 0.5, executor="serial")
    assert (found.period, found.status) == (again.period, again.status)
    pd.testing.assert_frame_equal(found.runs, again.runs)
    for study in (
        lambda: sweep(SHORT, GRID, executer="serial"),
        lambda: monte_carlo(SHORT, periods=[1.0], executer="serial"),
        lambda: fastest_safe_period(SHORT, executer="serial"),
    ):
        with pytest.raises(
            TypeError,
            match="unknown execution option 'executer'; the options "
            "are: executor, workers, address, results_path, progress, run_fn, "
            "on_result",
        ):
            study()
