"""Studies that work from any script: a file without a main guard, standard input,
``python -c``; small jobs without a process pool; a clear word when a pool cannot work."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from gripwalk.scenario import Scenario
from gripwalk.studies import executors
from gripwalk.studies.executors import total_steps
from gripwalk.studies.sweep_grid import grid_scenarios
from gripwalk.studies.sweeps import SERIAL_BELOW_STEPS, sweep

#: A study at the top level of a script, as a new user writes one (no main guard):
#: a sweep big enough for the worker processes, and the fastest safe period on two workers.
GUARDLESS = textwrap.dedent(
    """
    from gripwalk.scenario import Scenario
    from gripwalk.studies import fastest_safe_period, sweep

    base = Scenario.paper_comparison_2()
    frame = sweep(base, {"seed": [0, 1, 2, 3]}, progress=False)
    print("sweep", sorted(frame["seed"]), sorted(set(frame["status"])))
    found = fastest_safe_period(
        base.replace(cycles=1), safety_factor=1.0, seeds=[0], t_min=1.0, t_max=2.0,
        tolerance=0.5, workers=2, progress=False,
    )
    print("safe", found.status, found.period)
    """
)


def test_the_guardless_sweep_is_big_enough_for_the_worker_processes():
    scenarios = grid_scenarios(Scenario.paper_comparison_2(), {"seed": [0, 1, 2, 3]})
    assert total_steps(scenarios) > SERIAL_BELOW_STEPS


@pytest.mark.parametrize("how", ["file", "stdin", "-c"])
def test_a_study_runs_from_a_guardless_script_standard_input_and_python_c(tmp_path, how):
    script = tmp_path / "study.py"
    script.write_text(GUARDLESS)
    command = {
        "file": [sys.executable, str(script)],
        "stdin": [sys.executable, "-"],
        "-c": [sys.executable, "-c", GUARDLESS],
    }[how]
    with script.open() as stdin:
        out = subprocess.run(
            command, stdin=stdin, capture_output=True, text=True, timeout=300, cwd=tmp_path
        )
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["sweep [0, 1, 2, 3] ['ok']", "safe bracketed 1.5"]
    assert "Traceback" not in out.stderr


def test_a_run_function_of_a_guardless_script_is_explained_in_one_line(tmp_path):
    script = tmp_path / "own.py"
    script.write_text(
        textwrap.dedent(
            """
            from gripwalk.scenario import Scenario
            from gripwalk.studies import sweep

            def mine(scenario):
                return {"max_force": [1.0] * 4, "detached": [False] * 4}

            sweep(Scenario(), {"seed": [0, 1]}, run_fn=mine, workers=2, progress=False)
            """
        )
    )
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert out.returncode != 0
    # the line of the error the script ends with (the dying workers may add warnings)
    assert (
        "gripwalk.errors.ConfigurationError: the worker processes could not start: the run "
        f"function is defined in {script}, which every worker runs again; put the study "
        'under `if __name__ == "__main__":` or define the function in a module, or use '
        "executor='serial'"
    ) in out.stderr.splitlines()


def test_a_small_job_starts_no_process_pool(monkeypatch):
    def no_pool(*args, **kwargs):
        raise AssertionError("a process pool was started for a small job")

    monkeypatch.setattr(executors.concurrent.futures, "ProcessPoolExecutor", no_pool)
    small = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=1e-3, settle_time=0.0)
    grid = {"seed": [0, 1, 2]}
    assert total_steps(grid_scenarios(small, grid)) < SERIAL_BELOW_STEPS
    frame = sweep(small, grid)  # the default executor, "local", without a worker count
    assert list(frame["seed"]) == [0, 1, 2] and (frame["status"] == "ok").all()
    frame = sweep(small, grid, workers=2)  # "local" runs a small native job on threads
    assert (frame["status"] == "ok").all()
    with pytest.raises(AssertionError, match="a process pool was started"):
        sweep(small, grid, executor="processes", workers=2)  # a worker count asks for the pool
