"""What a part of one's own costs in the native kernel's loop (issue 32).

Comparison II (T = 2 s, one cycle) with the built-in parts, and with each part of
:mod:`gripwalk.engine.own_parts` in turn (a copy of Eq. (2), a stiffening spring, a wrapped
PD with a damping term, the spring and the PD compiled by numba), and with the
quintic swing instead of the paper's spline. Each case is ``simulate`` with the robot
and terrain given (the plan and the loop), timed round-robin with the others (one
repetition of each in turn) as CPU time per step, the least of the repetitions (this
machine's speed comes in two levels about 1.5x apart from one run to the next; the
least is each case's undisturbed cost, and the ratios compare like with like).

A Python part's cost is split three ways: the built-in native cost, the part's own
Python time, and what is left, the engine's share per call (taking the GIL, the
argument tuple, the copy of the result). The part's own time is given twice: its
method timed alone in a warm loop on arrays of the run's shapes ("alone"), and the
time the kernel measured inside the method during the run ("in run",
``result.stats["part_time"]``), which is longer: in the run the method meets caches
the compiled step has just filled with its own data. The engine's share is what is
left after the in-run time (the run's per-step cost less the built-in cost less the
in-run time of the same run, the least over the repetitions). Targets: the copy and
the wrapped PD at most 3x the built-in cost, every Python part's engine share at
most 2 us a call, a compiled part at most 1.3x, the quintic swing at most 1.1x the
spline.
"""

from __future__ import annotations

import time
from dataclasses import fields

import numpy as np

from gripwalk.engine.assembly import make_controller, make_gripper
from gripwalk.engine.own_parts import (
    CompiledDampedPD,
    CompiledStiffening,
    CopyOfEq2,
    DampedPD,
    StiffeningSpring,
)
from gripwalk.engine.simulation import make_terrain, simulate
from gripwalk.model.robot import load_robot
from gripwalk.scenario import Scenario

#: The targets of issue 32 (ratios to the built-in native cost; us per call).
COPY_TARGET, COMPILED_TARGET, QUINTIC_TARGET, ENGINE_TARGET_US = 3.0, 1.3, 1.1, 2.0


def _gripper(cls, scenario):
    base = make_gripper(scenario)
    return cls(**{f.name: getattr(base, f.name) for f in fields(base)})


def _cases(scenario: Scenario) -> dict:
    """name -> (scenario, a function making the run's parts, the Python part timed
    alone or None)."""
    pd = make_controller(scenario)
    return {
        "built-in": (scenario, dict, None),
        "copy of Eq. (2)": (
            scenario,
            lambda: {"gripper": _gripper(CopyOfEq2, scenario)},
            ("grip_force", _gripper(CopyOfEq2, scenario)),
        ),
        "stiffening spring": (
            scenario,
            lambda: {"gripper": _gripper(StiffeningSpring, scenario)},
            ("grip_force", _gripper(StiffeningSpring, scenario)),
        ),
        "wrapped PD + damping": (
            scenario,
            lambda: {"controller": DampedPD(pd, 0.01)},
            ("torques", DampedPD(pd, 0.01)),
        ),
        "stiffening spring, compiled": (
            scenario,
            lambda: {"gripper": _gripper(CompiledStiffening, scenario)},
            None,
        ),
        "wrapped PD + damping, compiled": (
            scenario,
            lambda: {"controller": CompiledDampedPD.wrapping(pd, 0.01)},
            None,
        ),
        "quintic swing (built-in parts)": (scenario.replace(trajectory="quintic"), dict, None),
    }


def own_time_us(method: str, part, robot, calls: int = 4000, batches: int = 1) -> float:
    """The part's method alone [us a call]: ``batches`` of ``calls`` calls on arrays of
    the run's shapes (4 grippers, or the actuated joints), CPU time, the least batch."""
    rng = np.random.default_rng(0)
    if method == "grip_force":
        p, v, a = rng.normal(scale=1e-3, size=(3, 4, 3))
        call = part.grip_force
        args = (p, v, a)
    else:
        n = len(robot.joint_v_index)
        q, w, qd, wd = rng.normal(size=(4, n))
        call = part.torques
        args = (0.1, q, w, qd, wd, np.zeros(4, dtype=np.int8))
    for _ in range(200):
        call(*args)
    best = np.inf
    for _ in range(batches):
        start = time.process_time()
        for _ in range(calls):
            call(*args)
        best = min(best, (time.process_time() - start) / calls * 1e6)
    return best


def parts_costs(repeats: int = 9, scenario: Scenario | None = None) -> dict:
    """Each case's CPU time per step [us] (the least of ``repeats``, round-robin), its
    ratio to the built-in parts', the Python part's own time and the engine's share
    per call, and the targets' verdicts. ``scenario``: Comparison II, T = 2 s, one
    cycle, unless given (a test's shorter walk)."""
    if scenario is None:
        scenario = Scenario.paper_comparison_2(period=2.0, cycles=1)
    robot = load_robot(scenario.urdf)
    terrain = make_terrain(scenario)
    cases = _cases(scenario)
    runs: dict[str, list[float]] = {name: [] for name in cases}
    steps: dict[str, int] = {}
    backends: dict[str, str] = {}
    for sc, parts, _ in cases.values():  # warm-up: numba compiles, caches fill
        simulate(sc, robot=robot, terrain=terrain, backend="native", **parts())
    own: dict[str, list[float]] = {name: [] for name, case in cases.items() if case[2]}
    # the run's cost per step less the time inside the part's method, per repetition
    rest: dict[str, list[float]] = {name: [] for name in own}
    in_run: dict[str, list[float]] = {name: [] for name in own}
    for _ in range(max(1, repeats)):
        for name, (sc, parts, timed) in cases.items():
            made = parts()
            cpu = time.process_time()
            result = simulate(sc, robot=robot, terrain=terrain, backend="native", **made)
            cpu = time.process_time() - cpu
            steps[name] = int(result.stats["steps"])
            backends[name] = result.backend
            runs[name].append(cpu / steps[name] * 1e6)
            if timed is not None:  # in the same round: the machine at the same speed
                own[name].append(own_time_us(*timed, robot))
                inside = result.stats["part_time"]
                seconds = sum(t["seconds"] for t in inside.values())
                calls = sum(t["calls"] for t in inside.values())
                in_run[name].append(seconds / calls * 1e6)
                rest[name].append(runs[name][-1] - seconds / steps[name] * 1e6)
    built_in = min(runs["built-in"])
    spline = built_in
    out = {"scenario": scenario.name, "built_in_us": built_in, "rows": []}
    for name, (_, _, timed) in cases.items():
        us = min(runs[name])
        row = {
            "case": name,
            "us_per_step": us,
            "ratio": us / built_in,
            "steps": steps[name],
            "backend": backends[name],
            "runs": runs[name],
            "own_us": None,
            "own_in_run_us": None,
            "engine_us": None,
        }
        if timed is not None:
            row["own_us"] = min(own[name])
            row["own_in_run_us"] = min(in_run[name])
            row["engine_us"] = min(rest[name]) - built_in  # one call a step
        if name == "built-in":
            row["target"], row["met"] = "-", None
        elif "compiled" in name:
            row["target"], row["met"] = f"<= {COMPILED_TARGET}x", row["ratio"] <= COMPILED_TARGET
        elif name.startswith("quintic"):
            ratio = us / spline
            row["target"], row["met"] = f"<= {QUINTIC_TARGET}x", ratio <= QUINTIC_TARGET
        elif name in ("copy of Eq. (2)", "wrapped PD + damping"):
            row["target"], row["met"] = f"<= {COPY_TARGET}x", row["ratio"] <= COPY_TARGET
        else:  # the stiffening spring: its own numpy plus the engine's share
            row["target"], row["met"] = "-", None
        if row["engine_us"] is not None:
            row["engine_met"] = row["engine_us"] <= ENGINE_TARGET_US
        out["rows"].append(row)
    return out


def aba_costs(robots: tuple[str, ...] = ("paper", "solo12")) -> list[dict]:
    """What one ABA costs on each robot's kernel model, timed inside the kernel: its
    own (aba.hpp, as the step runs it) against ``pinocchio::aba`` on the same model
    (issue 32's choice), at a random state far from the origin with external forces
    on every joint; and the two accelerations' largest difference."""
    import pinocchio as pin

    from gripwalk.engine import native

    rows = []
    for name in robots:
        robot = load_robot(robot=name)
        model = robot.model
        kernel = native.NativeModel(model, robot.gripper_frame_ids, np.zeros(3))
        rng = np.random.default_rng(0)
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        q[:3] = (3.0, -2.0, 1.0)  # the base 3.7 m from the origin
        v, tau = rng.normal(size=(2, model.nv))
        fext = rng.normal(size=(model.njoints - 1, 6))
        own, theirs, gap = kernel.time_aba(q, v, tau, fext)
        rows.append(
            {
                "robot": name,
                "own_us": own * 1e6,
                "pinocchio_us": theirs * 1e6,
                "nv": model.nv,
                "gap": gap,
            }
        )
    return rows


def print_aba(rows: list[dict]) -> None:
    """The table of :func:`aba_costs`."""
    print()
    print("  ABA in the kernel: its own (aba.hpp) against pinocchio::aba on the same model")
    print(
        f"  {'robot':<8} {'nv':>3} {'own us':>7} {'pinocchio us':>12} {'own faster':>10} "
        f"{'|a - a_pin|':>11}"
    )
    for row in rows:
        print(
            f"  {row['robot']:<8} {row['nv']:>3} {row['own_us']:>7.2f} "
            f"{row['pinocchio_us']:>12.2f} {row['pinocchio_us'] / row['own_us']:>9.2f}x "
            f"{row['gap']:>11.1e}"
        )


def print_parts(out: dict) -> None:
    """The table of :func:`parts_costs`."""
    print()
    print(
        f"  parts of one's own in the kernel's loop ({out['scenario']}, 1 cycle, "
        f"built-in {out['built_in_us']:.2f} us/step; own = the part's method alone "
        f"and inside the run, engine = the rest, per call)"
    )
    print(
        f"  {'case':<34} {'us/step':>8} {'ratio':>7} {'target':>7} {'verdict':<8} "
        f"{'own us':>7} {'in run':>7} {'engine us':>9} {'(<= 2 us)':<8}"
    )

    def verdict(ok) -> str:
        return "-" if ok is None else ("MET" if ok else "NOT MET")

    for row in out["rows"]:
        own = "-" if row["own_us"] is None else f"{row['own_us']:.2f}"
        inside = "-" if row["own_in_run_us"] is None else f"{row['own_in_run_us']:.2f}"
        engine = "-" if row["engine_us"] is None else f"{row['engine_us']:.2f}"
        print(
            f"  {row['case']:<34} {row['us_per_step']:>8.2f} {row['ratio']:>6.2f}x "
            f"{row['target']:>7} {verdict(row['met']):<8} {own:>7} {inside:>7} {engine:>9} "
            f"{verdict(row.get('engine_met'))}"
        )


if __name__ == "__main__":
    print_parts(parts_costs())
    print_aba(aba_costs())
