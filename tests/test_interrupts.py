"""Clean stops: Ctrl-C is one line and exit 130 with the finished rows kept; an
unreachable Dask scheduler is one line and exit 2."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pandas as pd

from gripwalk.studies.executors import DASK_CONNECT_TIMEOUT, Runner


def test_stopping_a_process_pool_with_cancelled_calls_prints_nothing(capfd, monkeypatch):
    """An interruption cancels the queued calls, then stops the workers: the pool's
    manager thread must not print an InvalidStateError traceback."""
    raised = []  # what a thread raised and Python would print
    monkeypatch.setattr(threading, "excepthook", raised.append)
    with Runner("processes", workers=2) as runner:
        calls = runner.map_unordered(time.sleep, [0.2] * 40)
        next(calls)
        calls.close()  # what an exception in the consuming loop does: cancel the rest
        runner.abort()
    assert [args.exc_type.__name__ for args in raised] == []
    err = capfd.readouterr().err
    assert "Traceback" not in err and "InvalidStateError" not in err, err


def interrupt_when_rows_appear(argv: list[str], table) -> subprocess.CompletedProcess:
    """Run the command in its own process group and press Ctrl-C (SIGINT to the whole
    group, as a terminal does) once its results table has a finished row."""
    process = subprocess.Popen(
        [sys.executable, "-m", "gripwalk", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        # as at a terminal: a test run started in the background (a non-interactive
        # shell's `&`, some CI runners) has SIGINT ignored, and children inherit that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        for _ in range(6000):  # at most 10 minutes of polling
            if table.exists() and len(table.read_text().splitlines()) >= 2:
                break
            if process.poll() is not None:
                break
            time.sleep(0.1)
        assert process.poll() is None, "the command ended before it could be interrupted"
        os.killpg(process.pid, signal.SIGINT)
        out, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


def kept_rows(table) -> pd.DataFrame:
    frame = pd.read_csv(table)
    assert len(frame) >= 1 and frame["run_id"].is_unique
    assert (frame["status"] == "ok").all()
    return frame


def test_ctrl_c_in_a_process_sweep_is_one_line_and_keeps_the_rows(tmp_path):
    table = tmp_path / "c.csv"
    done = interrupt_when_rows_appear(
        ["sweep", "--preset", "comparison-2", "--grid", "seed=0..199", "--out", str(table)]
        + ["--executor", "processes", "--workers", "2", "--no-progress"],
        table,
    )
    assert done.returncode == 130, done.stderr
    assert done.stderr.splitlines() == [
        f"gripwalk: interrupted: the finished runs are in {table}; run the same command "
        "again to resume"
    ]
    assert len(kept_rows(table)) < 200


def test_ctrl_c_in_a_safe_speed_search_is_one_line_and_keeps_the_rows(tmp_path):
    table = tmp_path / "safe.csv"
    done = interrupt_when_rows_appear(
        ["safe-speed", "--seeds", "0..99", "--out", str(table), "--executor", "serial"]
        + ["--no-progress"],
        table,
    )
    assert done.returncode == 130, done.stderr
    assert done.stderr.splitlines() == [
        f"gripwalk: interrupted: the finished runs are in {table}; run the same command "
        "again to resume"
    ]
    assert set(kept_rows(table)["period"]) <= {0.5, 4.0}  # the first round: both ends


def test_an_unreachable_dask_scheduler_is_one_line_and_exit_2(tmp_path):
    assert DASK_CONNECT_TIMEOUT <= 10
    done = subprocess.run(
        [sys.executable, "-m", "gripwalk", "sweep", "--grid", "seed=0,1", "--cycles", "1"]
        + ["--executor", "dask", "--address", "tcp://127.0.0.1:1"]
        + ["--out", str(tmp_path / "d.csv")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        "gripwalk: error: address 'tcp://127.0.0.1:1': no Dask scheduler answered within "
        f"{DASK_CONNECT_TIMEOUT:g} s (OSError); start one (`dask scheduler`) or check the "
        "address"
    ]
    assert done.stdout == "" and not (tmp_path / "d.csv").exists()
