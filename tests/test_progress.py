"""Long work shows itself: a progress bar for one run (on a terminal, or when asked), and a
word before a run of more than 10^7 steps."""

from __future__ import annotations

import io
import subprocess
import sys

import numpy as np
from commandline import run_cli

from gripwalk.engine.simulation import simulate
from gripwalk.progress import SHOW_AFTER, run_progress
from gripwalk.scenario import Scenario

SHORT = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, settle_time=0.0)


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_bar_shows_on_a_terminal_after_a_while_and_in_a_pipe_only_when_asked():
    terminal = run_progress(SHORT, None, Terminal())
    assert terminal.bar is not None and terminal.bar.delay == SHOW_AFTER
    assert terminal.bar.total == 5000  # steps of 2e-4 s in 1 s
    terminal.__exit__(None, None, None)
    assert run_progress(SHORT, None, io.StringIO()).callback is None  # a pipe
    assert run_progress(SHORT, False, Terminal()).callback is None  # --no-progress
    asked = run_progress(SHORT, True, io.StringIO())  # --progress, in a pipe
    assert asked.bar is not None and asked.bar.delay == 0.0
    asked.__exit__(None, None, None)


def test_the_bar_counts_the_steps_and_changes_nothing_in_the_run():
    stream = io.StringIO()
    with run_progress(SHORT, True, stream) as progress:
        shown = simulate(SHORT, callback=progress.callback, callback_interval=progress.interval)
        assert progress.bar.n == 5000 - round(progress.interval / SHORT.dt)  # the last update
    plain = simulate(SHORT)
    np.testing.assert_array_equal(shown.q, plain.q)
    np.testing.assert_array_equal(shown.gripper_force, plain.gripper_force)
    assert shown.summary() == plain.summary()
    assert "/5.00k" in stream.getvalue() and "step/s" in stream.getvalue()


def test_simulate_command_shows_the_bar_when_asked_and_never_in_a_pipe_otherwise(tmp_path):
    flags = ["--cycles", "1", "--settle-time", "0", "-o", "run.npz"]
    asked = run_cli("simulate", *flags, "--progress", cwd=tmp_path)
    assert asked.returncode == 0, asked.stderr
    assert "/20.0k" in asked.stderr and "step/s" in asked.stderr  # 4 s in steps of 2e-4 s
    quiet = run_cli("simulate", *flags, cwd=tmp_path)
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout.splitlines()[-1] == "result written to run.npz (replaced an older file)"


def test_a_run_of_more_than_ten_million_steps_says_so_before_it_starts(tmp_path):
    process = subprocess.Popen(
        [sys.executable, "-m", "gripwalk", "simulate", "--dt", "1e-7", "-o", "run.npz"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        first = process.stderr.readline()  # the run goes on for hours: read, then stop it
    finally:
        process.kill()
        process.communicate()
    assert first.rstrip("\n") == (
        "gripwalk: warning: dt = 1e-07 s makes 82,500,000 steps of simulation (more than "
        "10,000,000: minutes to hours of computing); the presets use dt = 0.0002 s"
    )


def test_stages_in_a_log_are_one_line_each_and_a_bar_on_a_terminal():
    """`make demo` into a log file: one line per finished run, not a redrawn bar."""
    import dataclasses

    from gripwalk.progress import stage_progress
    from gripwalk.studies.comparisons import run_comparisons
    from gripwalk.studies.paper_numbers import paper_runs

    log = io.StringIO()
    with stage_progress(3.0, "stages", "s", True, log) as progress:
        for name in ("a", "b", "c"):
            progress.set_postfix_str(name, refresh=False)
            progress.update(1.0)
    lines = log.getvalue().splitlines()
    assert [line.split(" (")[0] for line in lines] == [f"stages: {n} done" for n in "abc"]
    assert lines[-1].startswith("stages: c done (3/3 s, ")
    assert "\r" not in log.getvalue()
    quiet = io.StringIO()
    with stage_progress(3.0, "stages", "s", False, quiet) as progress:
        progress.update(1.0)
    assert quiet.getvalue() == ""
    terminal = Terminal()
    with stage_progress(3.0, "stages", "s", True, terminal) as progress:
        assert hasattr(progress, "format_dict")  # tqdm's
    # the paper comparisons print one line per run into a log (stderr is not a terminal)
    runs = [
        dataclasses.replace(run, scenario=run.scenario.replace(cycles=1, settle_time=0.0, dt=1e-3))
        for run in paper_runs()[:2]
    ]
    err = io.StringIO()
    saved, sys.stderr = sys.stderr, err
    try:
        run_comparisons(runs, workers=1)
    finally:
        sys.stderr = saved
    said = err.getvalue().splitlines()
    assert [line.split(" (")[0] for line in said] == [
        f"paper comparisons: {run.key} done" for run in runs
    ]
