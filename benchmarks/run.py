"""gripwalk benchmarks (``make bench``): a step against MuJoCo and the Pinocchio floor.

Prints one table from one run on one core:

1. gripwalk: the cost per simulated step of ``simulate(Scenario.paper_comparison_1())``
   and of a Comparison II run (T = 2 s), as a user calls it (default logging), with
   the Python loop (``backend="python"``) and with the compiled Euler step
   (``backend="native"``, ``gripwalk.engine.native``; "not built" when it is not); and
   Comparison I with the bodies' contact with the rock on (``body_contact=True``),
   with each backend;
2. the same robot in MuJoCo, compiled from the same URDF (``bench_mujoco.py``),
   ``mj_step`` in a Python loop with the controls set every step;
3. the floor: a bare Pinocchio loop of forward kinematics, four frame Jacobians,
   ABA and integration on the same model (``bench_step.py``);
4. the ratios gripwalk / MuJoCo and gripwalk / floor (medians of the repetitions);
5. scaling (``bench_scaling.py``): 1, 2, 4 cycles; a 64^2 and a 1024^2 terrain; the
   peak memory of a 60 s walk at dt = 1e-4 s in a subprocess;
6. the speed-up of ``benchmarks/sweep_speedup.py`` when that file exists;
7. the throughput of ``gripwalk.simulate_many`` on 2 threads against serial
   (``benchmarks/threads_speedup.py``, target >= 1.8x);
8. parts of one's own in the kernel's loop (``bench_parts.py``, issue 32): a copy of
   Eq. (2), a stiffening spring, a wrapped PD, the spring and the PD compiled, the
   quintic swing; each one's ratio to the built-in parts, its own Python time and
   the engine's share per call, MET / NOT MET; and one ABA, the kernel's own against
   ``pinocchio::aba`` on the same model, timed inside the kernel;
9. start-up (``bench_startup.py``, issue 36): ``import gripwalk``, ``gripwalk --help``
   and a refused flag, new processes, against ``python -c pass``.

Usage::

    python benchmarks/run.py                 # everything (about 4-5 minutes)
    python benchmarks/run.py --quick         # one repetition, no 60 s memory run
    python benchmarks/run.py --json out.json # also save the numbers

Benchmarks measure; they assert nothing (``tests/test_benchmarks.py`` runs a tiny
version and checks the costs are positive and finite).
"""

from __future__ import annotations

import os

# One thread for every BLAS / OpenMP pool, before numpy is imported (the
# platform's OPENBLAS_CORETYPE, if set, is left as it is).
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from bench_parts import aba_costs, parts_costs, print_aba, print_parts  # noqa: E402
from bench_scaling import cycles_scaling, memory_peak, terrain_scaling  # noqa: E402
from bench_startup import print_startup, startup_times  # noqa: E402
from bench_step import floor_cost, gripwalk_cost  # noqa: E402

from gripwalk.engine import native  # noqa: E402
from gripwalk.scenario import Scenario  # noqa: E402

#: Issue 20, goal 1: a native gripwalk step at most this many MuJoCo mj_step loop steps.
TARGET_MUJOCO = 0.8
#: Issue 20, goal 2: Solo12's cost per step at most this many of the paper robot's.
TARGET_SOLO12 = 1.5
#: Issue 20, goal 5: the backends' gripper forces agree to this [N].
TARGET_AGREEMENT_N = 1e-12
#: Linear scaling: cost per step within this fraction across cycles and terrain sizes.
SCALING_TOLERANCE = 0.10
#: Peak memory limit of the 60 s run [MB].
MEMORY_LIMIT_MB = 300.0


@contextmanager
def one_core():
    """Pin this process to one CPU (Linux) while timing; restore the mask after."""
    if not hasattr(os, "sched_getaffinity"):
        yield None
        return
    before = os.sched_getaffinity(0)
    cpu = min(before)
    try:
        os.sched_setaffinity(0, {cpu})
        yield cpu
    finally:
        os.sched_setaffinity(0, before)


def _runs(values) -> str:
    return f"{min(values):.1f}..{max(values):.1f}" if len(values) > 1 else "-"


def _seconds(values) -> str:
    return ", ".join(f"{v:.1f}" for v in values) + " s"


def _row(name: str, steps, us: float, wall, runs: str = "-", note: str = "") -> str:
    steps_text = f"{steps:>9,d}" if isinstance(steps, int) else f"{steps:>9}"
    wall_text = f"{wall:>9.2f}" if wall is not None else f"{'-':>9}"
    return f"  {name:<52} {steps_text} {us:>9.2f} {wall_text} {runs:>14}  {note}".rstrip()


def _mujoco(n_steps, repeats):
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return None
    from bench_mujoco import mujoco_cost

    return mujoco_cost(Scenario.paper_comparison_1(), n_steps=n_steps, repeats=repeats)


def _native_case(scenario: Scenario, backend: str = "native"):
    """A case of :func:`round_robin`: ``simulate(scenario)`` on ``backend``, an untimed
    warm-up call before the first repetition."""
    return lambda repeats, first: gripwalk_cost(scenario, repeats, backend=backend, warm_up=first)


def round_robin(cases: dict, repeats: int) -> dict:
    """Time the cases one repetition each in turn, ``repeats`` rounds, so that drift of
    the machine's speed affects them alike (their ratios are the targets).

    ``cases`` maps a name to ``f(repeats, first)`` that returns a cost dict of
    ``repeats`` repetitions (``first``: its first call, which may warm up). The
    rounds' dicts are merged: ``runs`` concatenated and ``us_per_step`` their median,
    the other per-repetition figures (``wall_us_per_step``, ``wall_s``,
    ``bulk_us``) their medians, ``finite`` all of them, the rest the first round's."""
    rounds: dict[str, list[dict]] = {name: [] for name in cases}
    for i in range(max(1, repeats)):
        for name, case in cases.items():
            rounds[name].append(case(1, i == 0))
    merged = {}
    for name, results in rounds.items():
        one = dict(results[0])
        one["runs"] = [run for result in results for run in result["runs"]]
        one["us_per_step"] = statistics.median(one["runs"])
        for key in ("wall_us_per_step", "wall_s", "bulk_us"):
            if key in one:
                one[key] = statistics.median(result[key] for result in results)
        if "finite" in one:
            one["finite"] = all(result["finite"] for result in results)
        merged[name] = one
    return merged


def _agreement() -> dict:
    """The largest difference [N] between the native and the Python backends'
    gripper forces (every logged sample) on both paper comparisons."""
    from gripwalk.engine.simulation import simulate

    out = {}
    for name, scenario in (
        ("comparison_1", Scenario.paper_comparison_1()),
        ("comparison_2", Scenario.paper_comparison_2(period=2.0)),
    ):
        python = simulate(scenario, backend="python")
        nat = simulate(scenario, backend="native")
        same_shape = python.gripper_force.shape == nat.gripper_force.shape
        diff = np.abs(python.gripper_force - nat.gripper_force).max() if same_shape else np.inf
        out[name] = float(diff)
    return out


def _verdict(ok: bool) -> str:
    return "MET" if ok else "NOT MET"


def _sweep(n_runs: int):
    try:
        from sweep_speedup import sweep_speedup
    except ImportError:
        return None
    try:
        return sweep_speedup(n_runs=n_runs, workers=2)
    except Exception as exc:  # report, do not lose the rest of the table
        return {"error": f"{type(exc).__name__}: {exc}"}


def _threads(n_runs: int, repeats: int):
    if not native.available():
        return None
    from threads_speedup import threads_speedup

    try:
        return threads_speedup(n_runs=n_runs, workers=2, repeats=repeats)
    except Exception as exc:  # report, do not lose the rest of the table
        return {"error": f"{type(exc).__name__}: {exc}"}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repetitions of the main timings")
    parser.add_argument(
        "--scaling-repeats", type=int, default=7, help="repetitions of each scaling point"
    )
    parser.add_argument(
        "--thread-repeats", type=int, default=7, help="repetitions of the threads' speed-up"
    )
    parser.add_argument("--quick", action="store_true", help="one repetition, no memory run")
    parser.add_argument("--no-memory", action="store_true", help="skip the 60 s memory run")
    parser.add_argument(
        "--sweep-runs", type=int, default=32, help="n_runs for sweep_speedup (if present)"
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    scaling_repeats = 1 if args.quick else args.scaling_repeats
    t0 = time.perf_counter()
    out: dict = {}

    with one_core() as cpu:
        sc1 = Scenario.paper_comparison_1()
        sc2 = Scenario.paper_comparison_2(period=2.0)
        sc1b = Scenario.paper_comparison_1(trajectory="spline").replace(body_contact=True)
        few = max(1, min(repeats, 3))
        # the Python loop's runs (10 s each) need no warm-up run
        out["comparison_1"] = gripwalk_cost(sc1, repeats, backend="python", warm_up=False)
        out["comparison_2"] = gripwalk_cost(sc2, few, backend="python", warm_up=False)
        out["bodies_1"] = gripwalk_cost(sc1b, few, backend="python", warm_up=False)
        # the rows whose ratios are targets, round-robin (one repetition of each in
        # turn, so that a slow spell of the machine hits them alike): the native
        # comparisons against MuJoCo; Solo12 (numeric IK) against the paper robot
        # (analytic IK), the same default scenario otherwise, the default backend, as
        # `gripwalk simulate [--robot solo12]`
        cases = {}
        if native.available():
            cases["native_1"] = _native_case(sc1)
            cases["native_2"] = _native_case(sc2)
            cases["native_bodies_1"] = _native_case(sc1b)
        cases["paper_default"] = _native_case(Scenario(), backend="auto")
        cases["solo12"] = _native_case(Scenario(robot="solo12"), backend="auto")
        if _mujoco(100, 1) is not None:  # installed (a short warm-up call)
            n_mujoco = out["comparison_1"]["steps"]
            cases["mujoco"] = lambda r, first: _mujoco(n_mujoco, r)
        out.update(round_robin(cases, repeats if native.available() else few))
        out.setdefault("mujoco", None)
        out["floor"] = floor_cost(n_steps=20000, repeats=repeats)
        out["cycles"] = cycles_scaling(repeats=scaling_repeats)
        out["terrain"] = terrain_scaling(repeats=scaling_repeats)
        if not (args.quick or args.no_memory):
            out["memory"] = memory_peak()
        if native.available():
            out["parts"] = parts_costs(repeats=3 if args.quick else 9)
            out["aba"] = aba_costs()
    out["startup"] = startup_times(repeats=3 if args.quick else 7)
    if native.available():
        out["agreement"] = _agreement()
    out["sweep"] = _sweep(args.sweep_runs)
    out["threads"] = _threads(args.sweep_runs, 1 if args.quick else args.thread_repeats)
    out["elapsed_s"] = time.perf_counter() - t0

    # --- the table ---------------------------------------------------------------
    g1, g2, fl, mj = out["comparison_1"], out["comparison_2"], out["floor"], out["mujoco"]
    print()
    print(
        f"gripwalk step benchmark: one core (cpu {cpu}), OMP/MKL/OPENBLAS threads = 1, "
        f"median of {repeats}; us/step = CPU time per step, wall = wall clock"
    )
    print(
        f"  python {platform.python_version()}, numpy {np.__version__}, "
        f"pinocchio {pin.__version__}, mujoco {mj['mujoco'] if mj else 'not installed'}, "
        f"{platform.machine()} {platform.processor() or ''}".rstrip()
    )
    print()
    print(f"  {'case':<52} {'steps':>9} {'us/step':>9} {'wall':>9} {'runs (us)':>14}")
    print(
        _row(
            "gripwalk simulate(paper_comparison_1()), python",
            g1["steps"],
            g1["us_per_step"],
            g1["wall_us_per_step"],
            _runs(g1["runs"]),
            f"setup {g1['setup_s']:.2f} s of {g1['wall_s']:.2f} s",
        )
    )
    print(
        _row(
            "gripwalk simulate(paper_comparison_2(T=2)), python",
            g2["steps"],
            g2["us_per_step"],
            g2["wall_us_per_step"],
            _runs(g2["runs"]),
            f"setup {g2['setup_s']:.2f} s of {g2['wall_s']:.2f} s",
        )
    )
    b1 = out["bodies_1"]
    print(
        _row(
            "gripwalk simulate(comparison_1, bodies), python",
            b1["steps"],
            b1["us_per_step"],
            b1["wall_us_per_step"],
            _runs(b1["runs"]),
            f"body_contact=True; setup {b1['setup_s']:.2f} s of {b1['wall_s']:.2f} s",
        )
    )
    n1, n2, nb = out.get("native_1"), out.get("native_2"), out.get("native_bodies_1")
    for label, r in (
        ("paper_comparison_1()", n1),
        ("paper_comparison_2(T=2)", n2),
        ("comparison_1, bodies", nb),
    ):
        if r is None:
            continue
        print(
            _row(
                f"gripwalk simulate({label}), native",
                r["steps"],
                r["us_per_step"],
                r["wall_us_per_step"],
                _runs(r["runs"]),
                f"setup {r['setup_s']:.2f} s of {r['wall_s']:.2f} s",
            )
        )
    if n1 is None:
        print(f"  gripwalk native backend: not built ({native.BUILD_COMMAND})")
    if mj:
        print(
            _row(
                "MuJoCo mj_step loop, ctrl set each step",
                mj["steps"],
                mj["us_per_step"],
                mj["wall_us_per_step"],
                _runs(mj["runs"]),
            )
        )
        print(
            _row(
                "MuJoCo mj_step(nstep=N), constant ctrl",
                mj["steps"],
                mj["bulk_us"],
                None,
                "-",
                "native, no Python",
            )
        )
    else:
        print("  MuJoCo: not installed (pip install -e '.[bench]')")
    defaults = (("Scenario()", "paper_default"), ("Scenario(robot='solo12')", "solo12"))
    for label, r in ((label, out[key]) for label, key in defaults):
        print(
            _row(
                f"gripwalk simulate({label})",
                r["steps"],
                r["us_per_step"],
                r["wall_us_per_step"],
                _runs(r["runs"]),
                f"setup {r['setup_s']:.2f} s of {r['wall_s']:.2f} s",
            )
        )
    print(
        _row(
            "floor: Pinocchio FK + 4 J + ABA + integrate",
            fl["steps"],
            fl["us_per_step"],
            fl["wall_us_per_step"],
            _runs(fl["runs"]),
        )
    )
    print()
    ratios = {"gripwalk python/floor": g1["us_per_step"] / fl["us_per_step"]}
    if n1:
        ratios["gripwalk native/floor"] = n1["us_per_step"] / fl["us_per_step"]
        ratios["gripwalk python/native"] = g1["us_per_step"] / n1["us_per_step"]
    if nb:
        ratios["gripwalk python/native, bodies"] = b1["us_per_step"] / nb["us_per_step"]
        ratios["gripwalk native bodies/native"] = nb["us_per_step"] / n1["us_per_step"]
    if mj:
        ratios["gripwalk python/MuJoCo"] = g1["us_per_step"] / mj["us_per_step"]
        if n1:
            ratios["gripwalk native/MuJoCo"] = n1["us_per_step"] / mj["us_per_step"]
            ratios["gripwalk native/MuJoCo(nstep=N)"] = n1["us_per_step"] / mj["bulk_us"]
        ratios["floor/MuJoCo"] = fl["us_per_step"] / mj["us_per_step"]
    ratios["Solo12 / paper robot per step"] = (
        out["solo12"]["us_per_step"] / out["paper_default"]["us_per_step"]
    )
    out["ratios"] = ratios
    if mj and n2:
        ratios["gripwalk native/MuJoCo, Comparison II"] = n2["us_per_step"] / mj["us_per_step"]
    for name, value in ratios.items():
        print(f"  ratio {name:<48} {value:>8.2f}x")
    print()
    cy, te = out["cycles"], out["terrain"]
    print(
        f"  scaling (fastest of {scaling_repeats} after a warm-up, round-robin; "
        f"limit +/-{SCALING_TOLERANCE:.0%})"
    )
    for n, r in cy["by_cycles"].items():
        print(
            _row(
                f"  Comparison I, {n} cycle(s)",
                r["steps"],
                r["us_per_step"],
                r["wall_us_per_step"],
                _runs(r["runs"]),
            )
        )
    ok = "OK" if cy["spread"] <= SCALING_TOLERANCE else "NOT OK"
    points = list(cy["by_cycles"])
    pairs = ", ".join(
        f"{points[i]}->{points[i + 1]} cycles {cost:.2f} us"
        for i, cost in enumerate(cy["added_us_per_step"])
    )
    print(f"    cost per added step across cycles ({pairs}): spread {cy['spread']:.1%} [{ok}]")
    print(
        f"    (a run's fixed cost, its world, plan and result: {cy['fixed_ms']:.1f} ms; the "
        f"whole runs' cost per step: spread {cy['whole_run_spread']:.1%})"
    )
    for n, r in te["by_resolution"].items():
        print(
            _row(
                f"  terrain {n}^2 (1 cycle, built beforehand)",
                r["steps"],
                r["us_per_step"],
                r["wall_us_per_step"],
                _runs(r["runs"]),
                f"terrain built in {r['terrain_s']:.2f} s",
            )
        )
    ok = "OK" if te["spread"] <= SCALING_TOLERANCE else "NOT OK"
    print(f"    cost per step across terrain resolutions: spread {te['spread']:.1%} [{ok}]")
    mem = out.get("memory")
    if mem:
        ok = "OK" if mem["peak_mb"] <= MEMORY_LIMIT_MB else "NOT OK"
        print(
            _row(
                "  60 s walk, dt = 1e-4 s (30 cycles, subprocess)",
                mem["steps"],
                mem["us_per_step"],
                mem["wall_us_per_step"],
                "-",
                f"{mem['samples']:,d} samples logged",
            )
        )
        print(
            f"    memory: peak {mem['peak_mb']:.0f} MB = {mem['baseline_mb']:.0f} MB after imports "
            f"+ {mem['peak_mb'] - mem['baseline_mb']:.0f} MB for the run "
            f"(limit {MEMORY_LIMIT_MB:g} MB) [{ok}]"
        )
    else:
        print("    memory: skipped (--quick or --no-memory)")
    sweep = out["sweep"]
    if sweep is None:
        print("  sweep speed-up: benchmarks/sweep_speedup.py not present")
    elif "error" in sweep:
        print(f"  sweep speed-up: failed ({sweep['error']})")
    else:
        value = sweep.get("speedup", sweep.get("speed_up"))
        if isinstance(value, (int, float)) and "serial_s" in sweep:
            text = (
                f"{value:.2f}x (serial {sweep['serial_s']:.2f} s, default executor "
                f"{sweep['parallel_s']:.2f} s on {sweep.get('cpu_count')} CPUs; target "
                f"{sweep.get('target')}x: {'met' if sweep.get('meets_target') else 'NOT met'}; "
                f"tables identical: {sweep.get('identical')})"
            )
            if "processes_s" in sweep:
                text += (
                    f"; on 2 processes {sweep['processes_speedup']:.2f}x "
                    f"({sweep['processes_s']:.2f} s, their start-up included)"
                )
        elif isinstance(value, (int, float)):
            text = f"{value:.2f}x"
        else:
            text = json.dumps(sweep)
        print(
            f"  sweep speed-up (benchmarks/sweep_speedup.py, n_runs={args.sweep_runs}, "
            f"workers=2): {text}"
        )
    th = out["threads"]
    if th is None:
        print(f"  threads speed-up: native backend not built ({native.BUILD_COMMAND})")
    elif "error" in th:
        print(f"  threads speed-up: failed ({th['error']})")
    else:
        verdict = "MET" if th["meets_target"] else "NOT MET"
        print(
            f"  ratio {'simulate_many(workers=2)/serial':<48} {th['speedup']:>8.2f}x   "
            f"target >= {th['target']:g}x: {verdict}"
        )
        print(
            f"    {th['n_runs']} native runs, serial {_seconds(th['serial_s'])}, 2 threads "
            f"{_seconds(th['threads_s'])} (each of {len(th['speedups'])} repetitions: "
            f"{', '.join(f'{x:.2f}x' for x in th['speedups'])}); results identical: "
            f"{th['identical']}; load average {', '.join(map(str, th['load_average']))} "
            f"on {th['cpu_count']} CPUs"
        )
        print(
            f"    a run spends {th['gil_share']:.0%} of its CPU time outside the kernel (Python, "
            f"which holds the GIL, and numpy, which lets go of it in its larger loops) and the "
            f"rest in the kernel: at most {th['bound']:.2f}x on 2 threads"
        )
    out["targets"] = _targets_table(out, ratios)
    if out.get("parts"):
        print_parts(out["parts"])
    if out.get("aba"):
        print_aba(out["aba"])
    print_startup(out["startup"])
    print(f"\n  total {out['elapsed_s']:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2, default=float))
    return out


def _targets_table(out: dict, ratios: dict) -> list[dict]:
    """Print issue 20's targets, each measured in this run, with MET / NOT MET."""
    rows = []

    def add(name, value, text, target, ok):
        rows.append({"goal": name, "value": value, "target": target, "met": bool(ok)})
        print(f"  {name:<58} {text:>12}   {target:<12} {_verdict(ok)}")

    print()
    print(f"  issue 20's targets (this run){'':<30} {'value':>12}   {'target':<12} verdict")
    for label, key in (
        ("I", "gripwalk native/MuJoCo"),
        ("II", "gripwalk native/MuJoCo, Comparison II"),
    ):
        if key in ratios:
            value = ratios[key]
            add(
                f"1. native / MuJoCo mj_step loop, Comparison {label}",
                value,
                f"{value:.2f}x",
                f"<= {TARGET_MUJOCO:g}x",
                value <= TARGET_MUJOCO,
            )
    value = ratios["Solo12 / paper robot per step"]
    add(
        "2. Solo12 / paper robot, per step",
        value,
        f"{value:.2f}x",
        f"<= {TARGET_SOLO12:g}x",
        value <= TARGET_SOLO12,
    )
    th = out.get("threads")
    if th and "error" not in th:
        add(
            "3. simulate_many(workers=2) / serial, 32 runs",
            th["speedup"],
            f"{th['speedup']:.2f}x",
            f">= {th['target']:g}x",
            th["meets_target"],
        )
    mem = out.get("memory")
    if mem:
        add(
            "5. peak memory, 60 s walk at dt = 1e-4 s",
            mem["peak_mb"],
            f"{mem['peak_mb']:.0f} MB",
            f"<= {MEMORY_LIMIT_MB:g} MB",
            mem["peak_mb"] <= MEMORY_LIMIT_MB,
        )
    agreement = out.get("agreement")
    if agreement:
        worst = max(agreement.values())
        add(
            "5. native vs python gripper forces, both comparisons",
            worst,
            f"{worst:.1e} N",
            f"<= {TARGET_AGREEMENT_N:g} N",
            worst <= TARGET_AGREEMENT_N,
        )
    names = (("added step across cycles", "cycles"), ("step across terrain resolutions", "terrain"))
    for name, key in names:
        spread = out[key]["spread"]
        add(
            f"5. cost per {name}",
            spread,
            f"{spread:.1%}",
            f"<= {SCALING_TOLERANCE:.0%}",
            spread <= SCALING_TOLERANCE,
        )
    return rows


if __name__ == "__main__":
    main()
