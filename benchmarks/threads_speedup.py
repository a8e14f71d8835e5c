"""Throughput of ``gripwalk.simulate_many`` on threads against the same runs serially.

Runs ``n_runs`` short native simulations (the paper's Comparison I, one terrain
seed each: about 0.2 s each, 41,250 steps) one after the other, then with
``simulate_many(scenarios, workers=workers)`` (threads of this process: the native
kernel releases the GIL while it steps; nothing to start, nothing to pickle),
round-robin ``repeats`` times (serial first in even repetitions, threads first
in odd ones), and checks the results are the same bit for bit.
Target: at least 1.8x on 2 threads on an otherwise idle 2-core machine. The
1-minute load average before each timing is reported: a load above the CPU count
means other work shares the cores, and no parallel speed-up can then reach its
ideal.

Run standalone::

    python benchmarks/threads_speedup.py --n-runs 32 --workers 2
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

#: The speed-up 2 threads should reach (issue 20, goal 3).
TARGET_SPEEDUP = 1.8
#: The kernel's calls, (class of gripwalk.engine.native, method): all release the GIL.
KERNEL_CALLS = (
    ("NativeModel", "run"),
    ("NativePlan", "joint_targets"),
    ("NativePlan", "positions"),
)


def _same(a, b) -> bool:
    import numpy as np

    return (
        a.backend == b.backend
        and a.summary() == b.summary()
        and all(
            np.array_equal(getattr(a, k), getattr(b, k))
            for k in ("time", "q", "v", "gripper_force", "torque")
        )
    )


def gil_share(scenario) -> float:
    """The share of a native run's CPU time spent outside the kernel's calls (in Python,
    holding the GIL, and in numpy, which lets go of it in its larger loops): an upper
    bound of the GIL's share, with which ``workers`` threads can be at most
    ``1 / share`` times faster than serial (and at most ``workers`` times). The
    kernel's calls are its steps (``NativeModel.run``), its joint targets
    (``NativePlan.joint_targets``) and the planned positions at the logged times
    (``NativePlan.positions``), all of which release the GIL."""
    from gripwalk.engine import native
    from gripwalk.engine.simulation import simulate

    inside = [0.0]
    calls = [(getattr(native, cls), name) for cls, name in KERNEL_CALLS]
    originals = [cls.__dict__[name] for cls, name in calls]

    def timed(call):
        def wrapper(self, *args, **kwargs):
            start = time.thread_time()
            try:
                return call(self, *args, **kwargs)
            finally:
                inside[0] += time.thread_time() - start

        return wrapper

    for (cls, name), call in zip(calls, originals, strict=True):
        setattr(cls, name, timed(call))
    try:
        start = time.thread_time()
        simulate(scenario)
        total = time.thread_time() - start
    finally:
        for (cls, name), call in zip(calls, originals, strict=True):
            setattr(cls, name, call)
    return 1.0 - inside[0] / total


def threads_speedup(n_runs: int = 32, workers: int = 2, repeats: int = 2) -> dict:
    """Time ``n_runs`` short runs serially and with ``simulate_many`` on ``workers`` threads.

    Returns:
        A dict: n_runs, workers, cpu_count, backend, serial_s and threads_s (wall
        clock of each repetition [s]), speedups (serial / threaded, each
        repetition), speedup (their median), target, meets_target, identical (the
        threaded results equal the serial ones bit for bit), load_average (the
        1-minute load average before each repetition), gil_share (:func:`gil_share`)
        and bound (the speed-up it allows on ``workers`` threads).
    """
    from gripwalk.engine.simulation import simulate, simulate_many
    from gripwalk.scenario import Scenario

    base = Scenario.paper_comparison_1()
    scenarios = [base.replace(seed=seed) for seed in range(n_runs)]
    simulate(base.replace(seed=n_runs))  # warm this process (imports, the kernel)
    share = gil_share(base.replace(seed=n_runs))
    serial_s, threads_s, loads, identical, backend = [], [], [], True, None
    for i in range(repeats):
        loads.append(round(os.getloadavg()[0], 2))
        # serial first in even repetitions, threads first in odd ones: a drift of the
        # machine's speed during a repetition favours neither
        for threads_now in (False, True) if i % 2 == 0 else (True, False):
            start = time.perf_counter()
            if threads_now:
                threaded = simulate_many(scenarios, workers=workers)
                threads_s.append(time.perf_counter() - start)
            else:
                serial = [simulate(sc) for sc in scenarios]
                serial_s.append(time.perf_counter() - start)
        identical = identical and all(_same(a, b) for a, b in zip(serial, threaded, strict=True))
        backend = serial[0].backend
        del serial, threaded
    speedups = [s / t for s, t in zip(serial_s, threads_s, strict=True)]
    speedup = statistics.median(speedups)
    return {
        "n_runs": n_runs,
        "workers": workers,
        "cpu_count": os.cpu_count(),
        "backend": backend,
        "serial_s": [round(s, 3) for s in serial_s],
        "threads_s": [round(t, 3) for t in threads_s],
        "speedups": [round(s, 3) for s in speedups],
        "speedup": round(speedup, 3),
        "target": TARGET_SPEEDUP,
        "meets_target": speedup >= TARGET_SPEEDUP,
        "identical": identical,
        "load_average": loads,
        "gil_share": round(share, 3),
        "bound": round(min(workers, 1.0 / share), 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-runs", type=int, default=32)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    result = threads_speedup(args.n_runs, args.workers, args.repeats)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
