"""Speed-up of a sweep on 2 workers against the same sweep run serially.

Runs ``n_runs`` real simulations (the paper's Comparison I, spline, 8.25 s
simulated at dt = 2e-4 s: about 0.2 s each with the native backend, one terrain
seed each) with ``executor="serial"``, with the default executor ``"local"``
(native jobs on threads of this process, :func:`gripwalk.simulate_many`) and with
``executor="processes"`` (worker processes, for the Python loop's jobs that hold
the GIL), each on ``workers`` workers, checks that all give the same table, and
reports the wall-clock times. Target: the default executor at least 1.7x on 2
workers, on an otherwise idle machine. The processes' time includes starting the
workers (forked from a server that imports gripwalk, Pinocchio and SciPy once:
about a second, a sixth of the serial sweep's time now that a run takes 0.2 s),
which keeps them below it; it is reported beside.

Run standalone::

    python benchmarks/sweep_speedup.py --n-runs 32 --workers 2
"""

from __future__ import annotations

import argparse
import json
import os
import time

#: The speed-up a 2-worker sweep should reach.
TARGET_SPEEDUP = 1.7


def sweep_speedup(n_runs: int = 32, workers: int = 2) -> dict:
    """Time a sweep of ``n_runs`` short simulations serially and on ``workers`` processes.

    Returns:
        A dict: n_runs, workers, cpu_count, serial_s, parallel_s (wall clock [s]),
        per_run_s (serial time per run [s]), speedup, efficiency (speedup / workers),
        target, meets_target, identical (the two tables are equal),
        load_average_before (the 1-minute load average when the timing started: a
        load above ``cpu_count`` means other work shares the CPUs).
    """
    import pandas as pd

    from gripwalk.scenario import Scenario
    from gripwalk.studies.run_records import simulate_summary
    from gripwalk.studies.sweeps import sweep

    base = Scenario.paper_comparison_1()
    grid = {"seed": list(range(n_runs))}
    simulate_summary(base.replace(seed=n_runs))  # warm this process (imports, first-run caches)
    load_before = os.getloadavg()[0]  # other work on the machine skews the speed-up

    start = time.perf_counter()
    serial = sweep(base, grid, executor="serial", progress=False)
    serial_s = time.perf_counter() - start

    start = time.perf_counter()
    parallel = sweep(base, grid, workers=workers, progress=False)  # executor "local"
    parallel_s = time.perf_counter() - start

    start = time.perf_counter()  # the workers' start-up counts
    processes = sweep(base, grid, executor="processes", workers=workers, progress=False)
    processes_s = time.perf_counter() - start

    try:
        pd.testing.assert_frame_equal(serial, parallel)
        pd.testing.assert_frame_equal(serial, processes)
        identical = True
    except AssertionError:
        identical = False
    speedup = serial_s / parallel_s
    return {
        "n_runs": n_runs,
        "workers": workers,
        "cpu_count": os.cpu_count(),
        "serial_s": round(serial_s, 3),
        "parallel_s": round(parallel_s, 3),
        "processes_s": round(processes_s, 3),
        "per_run_s": round(serial_s / n_runs, 4),
        "speedup": round(speedup, 3),
        "processes_speedup": round(serial_s / processes_s, 3),
        "efficiency": round(speedup / workers, 3),
        "target": TARGET_SPEEDUP,
        "meets_target": speedup >= TARGET_SPEEDUP,
        "identical": identical,
        "load_average_before": round(load_before, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-runs", type=int, default=32)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    result = sweep_speedup(args.n_runs, args.workers)
    print(json.dumps(result, indent=2))
    print(
        f"{result['n_runs']} runs: serial {result['serial_s']:.2f} s, {result['workers']} "
        f"workers {result['parallel_s']:.2f} s -> speed-up {result['speedup']:.2f}x "
        f"(target {TARGET_SPEEDUP}x: {'met' if result['meets_target'] else 'NOT met'}); "
        f"{result['workers']} processes {result['processes_s']:.2f} s -> "
        f"{result['processes_speedup']:.2f}x; "
        f"load average "
        f"{result['load_average_before']:.1f} on {result['cpu_count']} CPUs"
    )


if __name__ == "__main__":
    main()
