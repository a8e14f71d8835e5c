"""Tables that explain themselves: every scenario field, the version, the model's hash and
units in the column names; old results files still resume; ``gripwalk monte-carlo``."""

from __future__ import annotations

import csv
from dataclasses import fields

import pandas as pd
import pytest
from commandline import run_cli

from gripwalk import __version__
from gripwalk.model.robot import default_urdf_path, description_dir
from gripwalk.scenario import Scenario
from gripwalk.studies.columns import (
    METRIC_UNITS,
    PARAMETER_UNITS,
    metric_name,
    model_hash,
    scenario_of,
    upgrade_column,
)
from gripwalk.studies.sweep_grid import run_id
from gripwalk.studies.sweeps import sweep

#: A short walk (one cycle, coarse step, no settling): a fraction of a second.
SHORT = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=1e-3, settle_time=0.0)
FIELDS = [f.name for f in fields(Scenario)]


def test_a_kp_sweep_records_every_scenario_field_the_version_and_the_model_hash(tmp_path):
    path = tmp_path / "kp.csv"
    frame = sweep(SHORT, {"kp": [0.5, 1.0]}, executor="serial", results_path=path)
    on_file = pd.read_csv(path)
    for table in (frame, on_file):
        assert set(FIELDS) <= set(table.columns)  # seed, dt, holding_force, robot, ...
        assert list(table.columns[:2]) == ["run_id", "kp"]  # the swept parameter first
        assert table["kp"].tolist() == [0.5, 1.0]
        assert (table["seed"] == SHORT.seed).all() and (table["dt"] == SHORT.dt).all()
        assert (table["holding_force"] == SHORT.holding_force).all()
        assert (table["gripwalk_version"] == __version__).all()
        assert (table["model_hash"] == model_hash(SHORT)).all()
        assert list(table.columns[-2:]) == ["gripwalk_version", "model_hash"]
    # a row gives its scenario back (the run id is the scenario's hash)
    for _, row in on_file.iterrows():
        assert run_id(scenario_of(row)) == row["run_id"]


def test_units_are_in_the_metric_column_names(tmp_path):
    frame = sweep(SHORT, {"seed": [0]}, executor="serial")
    columns = set(frame.columns)
    assert {"peak_force_N", "max_force_N_1", "max_force_N_4", "mean_force_N_2"} <= columns
    assert {"detach_time_s_3", "distance_m", "simulated_time_s"} <= columns
    assert "min_acceleration_margin_m_per_s2" in columns
    assert not {"peak_force", "max_force_1", "distance", "simulated_time"} & columns
    # every summary key with a unit carries it, and the names stay identifiers
    for key in METRIC_UNITS:
        assert not any(c == key or c.startswith(f"{key}_1") for c in columns), key
    assert all(c.isidentifier() for c in columns)
    assert frame.query("peak_force_N > 0").shape[0] == 1  # usable as is by pandas
    assert set(PARAMETER_UNITS) <= set(FIELDS)


def test_old_names_are_upgraded():
    assert upgrade_column("peak_force") == "peak_force_N"
    assert upgrade_column("max_force_3") == "max_force_N_3"
    assert upgrade_column("detach_time_1") == "detach_time_s_1"
    assert upgrade_column("min_acceleration_margin") == "min_acceleration_margin_m_per_s2"
    for same in ("seed", "period", "detached_2", "max_grip_use_1", "run_id", "peak_force_N"):
        assert upgrade_column(same) == same
    assert metric_name("kp") == "kp" and metric_name("goal") == "goal_m"


def test_an_old_results_file_without_the_new_columns_still_resumes(tmp_path):
    """A file written before: only the swept parameters, no units, no provenance."""
    done, todo = SHORT.replace(seed=0), SHORT.replace(seed=1)
    path = tmp_path / "old.csv"
    old_columns = ["run_id", "seed", "name", *[f"max_force_{g}" for g in range(1, 5)]]
    old_columns += ["peak_force", "any_detached", "status", "error"]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(old_columns)
        writer.writerow([run_id(done), 0, SHORT.name, 1.0, 2.0, 3.0, 4.5, 4.5, False, "ok", ""])
    ran = []

    def counted(scenario):
        ran.append(scenario.seed)
        return {"max_force": [1.0, 1.0, 1.0, 2.0], "detached": [False] * 4}

    frame = sweep(SHORT, {"seed": [0, 1]}, executor="serial", results_path=path, run_fn=counted)
    assert ran == [1]  # seed 0 was in the file
    assert frame["peak_force_N"].tolist() == [4.5, 2.0]
    assert frame["max_force_N_4"].tolist() == [4.5, 2.0]
    assert (frame["dt"] == SHORT.dt).all()  # the parameters come from the scenario
    assert pd.isna(frame["gripwalk_version"].iloc[0])  # unknown for the old row
    assert frame["gripwalk_version"].iloc[1] == __version__
    # the file was rewritten with the new names: both rows, each once
    on_file = pd.read_csv(path)
    assert "peak_force" not in on_file and on_file["peak_force_N"].tolist() == [4.5, 2.0]
    assert on_file["run_id"].tolist() == [run_id(done), run_id(todo)]
    # and resumes again with nothing to run
    again = sweep(SHORT, {"seed": [0, 1]}, executor="serial", results_path=path, run_fn=counted)
    assert ran == [1] and again["peak_force_N"].tolist() == [4.5, 2.0]


def test_the_model_hash_follows_the_robot_description_files(tmp_path):
    paper = model_hash(Scenario())
    assert len(paper) == 16 and paper == model_hash(SHORT)  # gains do not change the model
    urdf = tmp_path / "bot.urdf"
    urdf.write_text(default_urdf_path().read_text())
    legs = tmp_path / "bot.legs.toml"
    legs.write_text((description_dir() / "legs.toml").read_text().replace("urdf = ", "# urdf = "))
    copy = model_hash(Scenario(urdf=str(urdf)))
    assert copy != paper  # the same URDF, a leg mapping file of other bytes
    urdf.write_text(default_urdf_path().read_text() + "\n<!-- changed -->\n")
    assert model_hash(Scenario(urdf=str(urdf))) not in (copy, paper)
    assert model_hash(Scenario(urdf=str(tmp_path / "none.urdf"))) == "unknown"


def test_monte_carlo_command_writes_its_tables(tmp_path):
    flags = ["--cycles", "1", "--dt", "1e-3", "--settle-time", "0", "--executor", "serial"]
    found = run_cli(
        "monte-carlo",
        *flags,
        "--periods",
        "1,2",
        "--trajectories",
        "spline",
        "--seeds",
        "0..1",
        "--out",
        "runs.csv",
        "--stats",
        "stats.csv",
        "--no-progress",
        cwd=tmp_path,
    )
    assert found.returncode == 0, found.stderr
    assert "4 runs on seeds 0..1; runs in runs.csv" in found.stdout
    stats = pd.read_csv(tmp_path / "stats.csv")
    assert stats["period"].tolist() == [1.0, 2.0] and (stats["runs"] == 2).all()
    assert {"peak_force_mean_N", "speed_m_per_s", "gripwalk_version", "model_hash"} <= set(stats)
    assert (stats["dt"] == 1e-3).all() and "seed" not in stats  # the seed varies in a group
    runs = pd.read_csv(tmp_path / "runs.csv")
    assert len(runs) == 4 and set(FIELDS) <= set(runs.columns)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--seeds", "x"], "--seeds must be integers or ranges A..B"),
        (["--periods", "1,fast"], "--periods must be numbers"),
        (["--periods", "0"], "--periods must be finite numbers > 0 [s]"),
        (
            ["--trajectories", "spline,zigzag"],
            "--trajectories must be among spline, linear, quintic",
        ),
        (["--stats", "stats.json"], "--stats 'stats.json': a table must end in .csv"),
        (["--out", "runs.txt"], "--out 'runs.txt': a results table must end in .csv"),
    ],
)
def test_monte_carlo_command_refuses_bad_input_in_one_line(tmp_path, flags, message):
    found = run_cli("monte-carlo", *flags, "--executor", "serial", cwd=tmp_path)
    assert found.returncode == 2
    assert found.stderr.startswith(f"gripwalk: error: {message}"), found.stderr
    assert len(found.stderr.strip().splitlines()) == 1 and "Traceback" not in found.stderr
    assert list(tmp_path.iterdir()) == []  # refused before any work
