"""Cost per simulated step: gripwalk's ``simulate`` and the bare Pinocchio floor.

``gripwalk_cost`` times ``simulate(scenario)`` exactly as a user calls it (the
robot loaded, the terrain generated, the walk planned, default logging) and
divides by ``result.stats["steps"]``; ``setup_s`` reports the part of that which is
not the loop (load, terrain, plan), measured apart.

``floor_cost`` is what no Python loop over this model can beat by much: per step
``forwardKinematics``, ``computeJointJacobians`` + four ``getFrameJacobian``
(what the gripper springs need), ``aba``, ``v += a dt`` and ``integrate``, on the
same model with the same gravity and time step, constant torques.

Every cost is the CPU time of this process (``time.process_time``) per step, so
other processes on a shared machine do not inflate it; the wall-clock figure is
kept as ``wall_us_per_step``.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import pinocchio as pin

from gripwalk.engine.simulation import make_terrain, plan_walk, simulate
from gripwalk.model.dynamics import gravity_vector
from gripwalk.model.robot import Robot, load_robot
from gripwalk.scenario import Scenario


def gripwalk_cost(
    scenario: Scenario,
    repeats: int = 5,
    robot: Robot | None = None,
    terrain=None,
    backend: str = "auto",
    warm_up: bool = True,
) -> dict:
    """Cost per step [us] of ``simulate(scenario, robot, terrain)``, median of ``repeats``.

    With ``robot`` and ``terrain`` None this is the user's call ``simulate(scenario)``,
    setup included; pass them to time the plan and the loop alone. ``backend`` is
    simulate's ("auto": the native kernel when it is built, else the Python loop).
    ``warm_up``: one untimed call first, which fills what a process computes once for
    all its runs (the URDF's model, a robot's contact spheres from its meshes, the
    scenario's terrain); ``first_s`` is that call's CPU time.

    Returns:
        dict with ``us_per_step`` (median CPU time), ``runs`` (each run's), ``steps``,
        ``wall_s`` (median wall time of one call) and ``setup_s`` (load, terrain and
        plan, timed once apart; included in ``wall_s``).
    """
    runs, wall_runs, walls, steps = [], [], [], 0
    first = None
    if warm_up:
        cpu = time.process_time()
        simulate(scenario, robot=robot, terrain=terrain, backend=backend)
        first = time.process_time() - cpu
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        result = simulate(scenario, robot=robot, terrain=terrain, backend=backend)
        cpu = time.process_time() - cpu
        wall = time.perf_counter() - start
        steps = int(result.stats["steps"])
        walls.append(wall)
        runs.append(cpu / steps * 1e6)
        wall_runs.append(wall / steps * 1e6)
    start = time.perf_counter()
    r = robot if robot is not None else load_robot(scenario.urdf)
    ter = terrain if terrain is not None else make_terrain(scenario)
    plan_walk(scenario, r, ter)
    setup = time.perf_counter() - start
    return {
        "us_per_step": statistics.median(runs),
        "runs": runs,
        "wall_us_per_step": statistics.median(wall_runs),
        "steps": steps,
        "wall_s": statistics.median(walls),
        "setup_s": setup,
        "finite": bool(np.isfinite(result.q).all()),
        "backend": backend,
        "first_s": first,
    }


def floor_cost(
    n_steps: int = 20000,
    repeats: int = 5,
    scenario: Scenario | None = None,
    robot: Robot | None = None,
) -> dict:
    """Cost per step [us] of the bare Pinocchio loop on gripwalk's model (median).

    Returns:
        dict with ``us_per_step``, ``runs`` and ``steps``.
    """
    scenario = scenario if scenario is not None else Scenario.paper_comparison_1()
    robot = robot if robot is not None else load_robot(scenario.urdf)
    model = pin.Model(robot.model)
    model.gravity = pin.Motion(np.concatenate((gravity_vector(scenario.gravity), np.zeros(3))))
    data = model.createData()
    frames = list(robot.gripper_frame_ids)
    dt = scenario.dt
    q0 = robot.stance().q.copy()
    tau = np.zeros(model.nv)
    fk, jac, frame_jac, aba, integrate = (
        pin.forwardKinematics,
        pin.computeJointJacobians,
        pin.getFrameJacobian,
        pin.aba,
        pin.integrate,
    )
    lwa = pin.LOCAL_WORLD_ALIGNED
    runs, wall_runs = [], []
    for _ in range(repeats):
        q, v = q0.copy(), np.zeros(model.nv)
        start, cpu = time.perf_counter(), time.process_time()
        for _k in range(n_steps):
            fk(model, data, q, v)
            jac(model, data, q)
            for f in frames:
                frame_jac(model, data, f, lwa)
            a = aba(model, data, q, v, tau)
            v += a * dt
            q = integrate(model, q, v * dt)
        runs.append((time.process_time() - cpu) / n_steps * 1e6)
        wall_runs.append((time.perf_counter() - start) / n_steps * 1e6)
    return {
        "us_per_step": statistics.median(runs),
        "runs": runs,
        "wall_us_per_step": statistics.median(wall_runs),
        "steps": n_steps,
        "finite": bool(np.isfinite(q).all() and np.isfinite(v).all()),
    }
