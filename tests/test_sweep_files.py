"""Results files shared by several sweeps at once: locked, merged, every run once."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest

from gripwalk.studies.result_store import ResultStore


def row(seed: int, **extra) -> dict:
    return {
        "run_id": f"id{seed:02d}",
        "seed": seed,
        "peak_force": 1.0 + seed / 8,
        **extra,
        "status": "ok",
        "error": "",
    }


def leftovers(folder) -> list[str]:
    """Temporary files a rewrite left behind (none may stay)."""
    return [name for name in os.listdir(folder) if name.endswith(".tmp")]


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_two_stores_on_one_file_keep_the_union_of_their_rows_once(tmp_path, suffix):
    """Interleaved writes of two sweeps that opened the same (new) file: nothing is lost,
    a run written by both is stored once, and a new column rewrites the file with
    the other's rows too."""
    path = tmp_path / f"shared.{suffix}"
    a, b = ResultStore(path), ResultStore(path)  # both opened before either wrote
    a.add(row(0))
    b.add(row(3))  # a first write (all columns new) must not drop a's row
    a.add(row(1))
    b.add(row(4))
    b.add(row(1))  # a's run: not written twice
    a.add(row(5, detach_force_1=6.5))  # a new column: a rewrite, with b's rows
    b.add(row(6))
    a.add(row(6))
    stored = ResultStore(path)
    assert sorted(stored.records) == [f"id{s:02d}" for s in (0, 1, 3, 4, 5, 6)]
    frame = pd.read_csv(path) if suffix == "csv" else pd.read_parquet(path)
    assert sorted(frame["seed"]) == [0, 1, 3, 4, 5, 6]  # each run once in the file
    assert frame.set_index("seed").loc[5, "detach_force_N_1"] == 6.5
    assert stored.records["id03"]["peak_force_N"] == 1.0 + 3 / 8
    assert leftovers(tmp_path) == []


def test_a_store_sees_rows_another_appended_to_its_file(tmp_path):
    path = tmp_path / "shared.csv"
    a = ResultStore(path)
    a.add(row(0))
    b = ResultStore(path)
    assert "id00" in b
    b.add(row(1))
    a.add(row(2))  # reads b's appended row first
    assert set(a.records) == {"id00", "id01", "id02"}
    assert len(path.read_text().splitlines()) == 1 + 3


def test_two_sweep_commands_on_one_file_keep_every_row_once(tmp_path):
    """The issue's case: seeds 0..5 and 3..8 swept at the same time into one CSV file."""
    path = tmp_path / "c.csv"
    flags = ["--preset", "comparison-2", "--cycles", "1", "--dt", "1e-3", "--settle-time", "0"]
    flags += ["--out", str(path), "--executor", "serial", "--no-progress"]
    sweeps = [
        subprocess.Popen(
            [sys.executable, "-m", "gripwalk", "sweep", *flags, "--grid", f"seed={seeds}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for seeds in ("0..5", "3..8")
    ]
    for process in sweeps:
        _, err = process.communicate(timeout=300)
        assert process.returncode == 0, err
    table = pd.read_csv(path)
    assert sorted(table["seed"]) == list(range(9))
    assert table["run_id"].is_unique and (table["status"] == "ok").all()
    assert leftovers(tmp_path) == []


def test_a_results_path_that_cannot_be_written_is_refused_before_any_run(tmp_path):
    from gripwalk.errors import ConfigurationError
    from gripwalk.scenario import Scenario
    from gripwalk.studies.sweeps import sweep

    (tmp_path / "notes.txt").write_text("a file, not a folder\n")
    (tmp_path / "runs.csv").mkdir()
    runs = []

    def counted(scenario):
        runs.append(scenario)
        return {"max_force": [1.0] * 4, "detached": [False] * 4}

    in_a_file = tmp_path / "notes.txt" / "t.csv"
    folder = tmp_path / "runs.csv"
    for path, message in [
        (
            in_a_file,
            f"results_path '{in_a_file}': '{tmp_path / 'notes.txt'}' is a file, not a folder",
        ),
        (
            folder,
            f"results_path '{folder}' is a folder; give a results table name ending in "
            ".csv, .parquet or .pq",
        ),
    ]:
        with pytest.raises(ConfigurationError) as info:
            sweep(
                Scenario(), {"seed": [0, 1]}, executor="serial", results_path=path, run_fn=counted
            )
        assert str(info.value) == message
    assert runs == []
