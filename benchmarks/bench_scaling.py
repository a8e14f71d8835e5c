"""How gripwalk's cost scales: with simulated time, with terrain resolution, in memory.

- ``cycles_scaling``: cost per step of Comparison I with 1, 2 and 4 gait cycles
  (robot and terrain built once and passed in, so the per-step figure is the
  plan and the loop). A run costs a fixed part (its world, plan and result: about
  10 ms) and a part per step; linear cost means a constant cost per added step:
  ``spread`` compares the cost per step added from 1 to 2 cycles with that from 2
  to 4 (a cost per step that grew with the run's length would make the second
  larger), and ``whole_run_spread`` the whole runs' cost per step, in which the
  fixed part weighs more on the shorter runs.
- ``terrain_scaling``: cost per step on a 64^2 and a 1024^2 terrain grid, the
  terrain generated beforehand (``terrain_s`` reports its generation time apart).
- ``memory_peak``: peak resident memory of a fresh Python process that runs a
  60 s simulation at dt = 1e-4 s (602,500 steps) with default logging, read in
  that process (``VmHWM`` on Linux); ``baseline_mb`` is the same process after
  its imports and the robot's loading, before the run.

Scaling points are run round-robin, one repetition of each in turn, so that
drift on a shared machine affects all of them alike, after one untimed warm-up
round; each figure is the fastest repetition.

Run ``python benchmarks/bench_scaling.py --memory-child`` to do only the 60 s run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from gripwalk.engine.simulation import make_terrain
from gripwalk.model.robot import load_robot
from gripwalk.scenario import Scenario

try:  # as a module of the benchmarks folder, or run as a script from it
    from bench_step import gripwalk_cost
except ImportError:  # pragma: no cover
    from benchmarks.bench_step import gripwalk_cost


def long_scenario(seconds: float = 60.0, dt: float = 1e-4) -> Scenario:
    """Comparison II (T = 2 s) walked for ``seconds`` of gait (30 cycles = 1.5 m for 60 s).

    The terrain is stretched to 4.0 m x 1.2 m (x from -1.9 m to 2.1 m) so the
    1.5 m walk stays on it.
    """
    cycles = max(1, round(seconds / 2.0))
    return Scenario.paper_comparison_2(period=2.0).replace(
        cycles=cycles, dt=dt, terrain_size=(4.0, 1.2), terrain_resolution=256
    )


def _interleaved(cases: dict, repeats: int, robot, terrains: dict) -> dict:
    """Run the cases round-robin (so drift on a shared machine hits all alike), after
    one untimed round that warms caches and the kernel; each point's figure is its
    fastest repetition (interference from other processes only ever adds time)."""
    for key, sc in cases.items():
        gripwalk_cost(sc, 1, robot=robot, terrain=terrains[key], warm_up=False)
    runs: dict = {key: [] for key in cases}
    walls: dict = {key: [] for key in cases}
    steps: dict = {}
    for _ in range(repeats):
        for key, sc in cases.items():
            one = gripwalk_cost(sc, 1, robot=robot, terrain=terrains[key], warm_up=False)
            runs[key].append(one["us_per_step"])
            walls[key].append(one["wall_us_per_step"])
            steps[key] = one["steps"]
    return {
        key: {
            "us_per_step": min(runs[key]),
            "runs": runs[key],
            "wall_us_per_step": min(walls[key]),
            "steps": steps[key],
        }
        for key in cases
    }


def cycles_scaling(
    cycles: tuple[int, ...] = (1, 2, 4), repeats: int = 3, base: Scenario | None = None
) -> dict:
    """Cost per step [us] for each number of cycles, and the spread max/min - 1."""
    base = base if base is not None else Scenario.paper_comparison_1()
    robot = load_robot(base.urdf)
    terrain = make_terrain(base)
    cases = {n: base.replace(cycles=n) for n in cycles}
    out = _interleaved(cases, repeats, robot, dict.fromkeys(cases, terrain))
    costs = [r["us_per_step"] for r in out.values()]
    steps = [r["steps"] for r in out.values()]
    totals = [cost * n for cost, n in zip(costs, steps, strict=True)]  # [us] per run
    added = [(totals[i + 1] - totals[i]) / (steps[i + 1] - steps[i]) for i in range(len(steps) - 1)]
    fixed_us = totals[0] - added[0] * steps[0] if added else 0.0
    return {
        "by_cycles": out,
        "added_us_per_step": added,
        "fixed_ms": fixed_us / 1e3,
        "spread": max(added) / min(added) - 1.0 if added else 0.0,
        "whole_run_spread": max(costs) / min(costs) - 1.0,
    }


def terrain_scaling(
    resolutions: tuple[int, ...] = (64, 1024),
    repeats: int = 3,
    base: Scenario | None = None,
) -> dict:
    """Cost per step [us] for each terrain resolution (terrain built beforehand)."""
    base = base if base is not None else Scenario.paper_comparison_1().replace(cycles=1)
    robot = load_robot(base.urdf)
    cases = {n: base.replace(terrain_resolution=n) for n in resolutions}
    terrains, built = {}, {}
    for n, sc in cases.items():
        start = time.perf_counter()
        terrains[n] = make_terrain(sc)
        built[n] = time.perf_counter() - start
    out = _interleaved(cases, repeats, robot, terrains)
    for n in out:
        out[n]["terrain_s"] = built[n]
    costs = [r["us_per_step"] for r in out.values()]
    return {"by_resolution": out, "spread": max(costs) / min(costs) - 1.0}


def _peak_rss_mb() -> float:
    """This process's peak resident set [MB].

    On Linux this is ``VmHWM`` from ``/proc/self/status``: ``ru_maxrss`` would also
    count the parent's pages from before ``exec`` (the child is forked from a big
    benchmark process). Elsewhere ``resource.getrusage(RUSAGE_SELF).ru_maxrss``.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return float(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    import resource

    # ru_maxrss is in KiB on Linux, bytes on macOS
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0**2 if sys.platform == "darwin" else 1024.0)


def _memory_child(seconds: float, dt: float) -> None:
    from gripwalk.engine.simulation import simulate

    sc = long_scenario(seconds, dt)
    robot = load_robot(sc.urdf)
    baseline = _peak_rss_mb()
    start, cpu = time.perf_counter(), time.process_time()
    result = simulate(sc, robot=robot)
    cpu = time.process_time() - cpu
    wall = time.perf_counter() - start
    steps = int(result.stats["steps"])
    print(
        json.dumps(
            {
                "peak_mb": _peak_rss_mb(),
                "baseline_mb": baseline,
                "steps": steps,
                "samples": int(result.time.shape[0]),
                "simulated_s": float(result.stats["simulated_time"]),
                "wall_s": wall,
                "us_per_step": cpu / steps * 1e6,
                "wall_us_per_step": wall / steps * 1e6,
                "goal_reached": bool(result.stats["goal_reached"]),
            }
        )
    )


def memory_peak(seconds: float = 60.0, dt: float = 1e-4, timeout: float = 900.0) -> dict:
    """Peak RSS [MB] of a subprocess running a ``seconds`` long walk at ``dt``.

    Also ``children_peak_mb``, ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` in this
    process: an upper bound only (it includes the pages a child inherits from this
    process at fork, and the largest earlier child).
    """
    import resource

    env = dict(os.environ)
    proc = subprocess.run(
        [sys.executable, os.path.abspath(__file__), "--memory-child", str(seconds), str(dt)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"memory run failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out["children_peak_mb"] = children / (1024.0**2 if sys.platform == "darwin" else 1024.0)
    return out


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "--memory-child":
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        secs = float(sys.argv[2]) if len(sys.argv) > 2 else 60.0
        step = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-4
        _memory_child(secs, step)
    else:
        print(json.dumps(memory_peak(), indent=2))
