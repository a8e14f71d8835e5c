"""Every quadruped of example-robot-data walks from its URDF alone (issue 34).

``make robots``: each robot loaded by its URDF path only (its legs found from its
kinematic tree, its stance and gains derived: :mod:`gripwalk.model.sizing`) and walked as
``gripwalk simulate --urdf ROBOT.urdf`` walks it with nothing else given: the
command's default scenario (Comparison I: two cycles of the paper's crawl gait at
T = 4 s, the grippers grasping their planned footholds) under the paper's
microgravity with the paper's gripper, and the same under the Moon's gravity with
the spine gripper, its physical ground and the rock's friction (mu = 0.8, the
scenario's default, which the paper's comparisons turn off to reproduce its
microgravity numbers: ``--gravity moon --gripper spine --ground-friction 0.8``); the
terrain grows to fit the larger
robots' walks (:func:`gripwalk.engine.assembly.fit_terrain`); where a robot's weight
exceeds its gripper's pull-off force (Go1 and the heavier robots on the Moon), the crawl
sways to keep its centre of pressure over the holding grippers, as the command derives it
(:mod:`gripwalk.plan.sway`). Then Comparison II at T = 2 s (one cycle), the faster
walk; a robot whose grippers alone carry its planned motion walks slower where that
motion pulls more than they hold (:mod:`gripwalk.plan.pace`: B1, ANYmal, ANYmal C and
HyQ under the paper's microgravity). A row: the grips that held to the end, floating
or not, the goal reached, the
peak grip use, the CPU time per step of the whole ``simulate`` call (the world built,
the plan checked, the walk run; the least of :data:`REPEATS` runs of the loaded robot,
as ``timeit`` takes it) and its ratio to the paper robot's, timed in turns with it
(the median of the runs' ratios; target: at most 1.5x),
the period walked, and the stance's and gains' sources.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path

#: example-robot-data's quadrupeds, by their loaders' names.
LOADERS = {
    "go1": "Go1Loader",
    "go2": "Go2Loader",
    "a1": "A1Loader",
    "b1": "B1Loader",
    "anymal": "ANYmalLoader",
    "anymal_c": "ANYmalCLoader",
    "hyq": "HyQLoader",
    "laikago": "LaikagoLoader",
    "solo8": "Solo8Loader",
    "solo12": "Solo12Loader",
}
#: The cost target: CPU time per step at most this many times the paper robot's.
COST_TARGET = 1.5
#: The runs of each walk, each in turn with one of the paper robot's: the least CPU
#: time is its cost, the median of the pairs' ratios its ratio.
REPEATS = 5
#: The rock's friction on the Moon (the scenario's default; the paper presets' is 0).
MOON_FRICTION = 0.8


def urdf_of(name: str) -> Path:
    """The URDF of example-robot-data's robot ``name`` (a key of :data:`LOADERS`)."""
    import example_robot_data as erd
    from example_robot_data import robots_loader

    loader = getattr(robots_loader, LOADERS[name])
    sub = f"{loader.path}/{loader.urdf_subpath}/{loader.urdf_filename}"
    return (Path(erd.getModelPath(sub)) / sub).resolve()


#: The walks of the tables: the command line's default scenario, and the faster one.
WALKS = {
    "comparison I (T = 4 s, 2 cycles): gripwalk simulate --urdf ROBOT.urdf": (
        "paper_comparison_1",
        {},
    ),
    "comparison II (T = 2 s, 1 cycle)": ("paper_comparison_2", {"period": 2.0, "cycles": 1}),
}


def scenario_of(urdf: Path | None, gravity: str, preset: str, changes: dict):
    """The walk's scenario: ``preset`` with ``changes`` for the robot of ``urdf`` (the
    paper robot if None) under ``gravity`` ("paper": the paper's microgravity and
    gripper; "moon": the Moon's, with the spine gripper, its ground and the rock's
    friction)."""
    import gripwalk as gw

    scenario = getattr(gw.Scenario, preset)().replace(**changes)
    if urdf is not None:
        scenario = scenario.replace(urdf=str(urdf))
    if gravity == "moon":
        scenario = scenario.replace(gravity="moon").with_gripper("spine")
        scenario = scenario.replace(ground_friction=MOON_FRICTION)
    return scenario


def walk(urdf: Path | None, gravity: str, preset: str = "paper_comparison_1", **changes) -> dict:
    """The walk of the robot of ``urdf`` in the scenario of :func:`scenario_of`: the
    row of the table, or the one line that refused it. Its cost is timed in turns with
    the paper robot's walk of the same scenario (:data:`REPEATS` of each): its cost the
    least of its runs, its ratio the median of each run's against the paper robot's
    next to it, so that a slower spell of the machine moves neither."""
    import gripwalk as gw

    scenario = scenario_of(urdf, gravity, preset, changes)
    paper = scenario_of(None, gravity, preset, changes)
    row = {"gravity": gravity}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot, paper_robot = gw.load_robot(scenario.urdf), gw.load_robot(paper.urdf)
            cpu, ratios = float("inf"), []
            for _ in range(REPEATS):
                start = time.process_time()
                result = gw.simulate(scenario, robot=robot)
                own = time.process_time() - start
                start = time.process_time()
                base = gw.simulate(paper, robot=paper_robot)
                theirs = time.process_time() - start
                cpu = min(cpu, own)
                ratios.append((own / result.stats["steps"]) / (theirs / base.stats["steps"]))
    except gw.GripwalkError as exc:
        return {**row, "refused": str(exc).splitlines()[0]}
    s = result.summary()
    # the grips that never let go nor missed a grasp
    holding = sum(not (s["detached"][k] or s["missed"][k]) for k in range(4))
    us = cpu / result.stats["steps"] * 1e6
    return {
        **row,
        "robot": robot.name,
        "held": holding,
        "floating": bool(s["floating"]),
        "goal": bool(s["goal_reached"]),
        "use": float(max(result.stats["max_grip_use"])),
        "us_per_step": us,
        "ratio": float(statistics.median(ratios)),
        "kp": float(result.scenario["kp"]),
        "stance": _source(robot.sizing.stance_source.split(" (")[0]),
        "gains": _source(robot.sizing.gains_source.split(":")[0]),
        "period": float(result.scenario["period"]),
    }


def _source(text: str) -> str:
    """A stance's or gains' source, a leg mapping by its file's name (not its path)."""
    head, _, path = text.partition("leg mapping ")
    return f"{head}leg mapping {Path(path).name}" if path else text


def table(names: list[str], preset: str = "paper_comparison_1", **changes) -> list[dict]:
    """The rows of :func:`walk` for the paper robot and each robot of ``names``,
    under both gravities."""
    rows = []
    walk(None, "paper", preset, **changes)  # warm-up: the kernel loaded, the caches filled
    for gravity in ("paper", "moon"):
        for name in ["paper", *names]:
            row = walk(None if name == "paper" else urdf_of(name), gravity, preset, **changes)
            rows.append({**row, "name": name})
    return rows


def print_table(rows: list[dict]) -> None:
    print(
        f"  {'robot':<9} {'gravity':<7} {'held':>4} {'float':>5} {'goal':>5} {'use':>5} "
        f"{'us/step':>8} {'ratio':>6} {'(<=1.5)':<7} {'kp':>7} {'T [s]':>5}  stance, gains"
    )
    for row in rows:
        if "refused" in row:
            print(f"  {row['name']:<9} {row['gravity']:<7} refused: {row['refused']}")
            continue
        met = "MET" if row["ratio"] <= COST_TARGET else "NOT MET"
        print(
            f"  {row['name']:<9} {row['gravity']:<7} {row['held']:>2}/4 "
            f"{'yes' if row['floating'] else 'no':>5} {'yes' if row['goal'] else 'no':>5} "
            f"{row['use']:>5.2f} {row['us_per_step']:>8.2f} {row['ratio']:>5.2f}x {met:<7} "
            f"{row['kp']:>7.3g} {row['period']:>5.2f}  {row['stance']}, {row['gains']}"
        )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=list(LOADERS), help="robot names")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.robots) - set(LOADERS))
    if unknown:
        parser.error(f"unknown robot {unknown[0]!r}; known: {', '.join(LOADERS)}")
    for title, (preset, changes) in WALKS.items():
        print(f"  {title}")
        print_table(table(args.robots, preset, **changes))


if __name__ == "__main__":
    main()
