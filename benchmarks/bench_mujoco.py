"""The same robot in MuJoCo, stepped natively: the reference for gripwalk's step cost.

The model is compiled from gripwalk's own URDF (``robot_description/``) through
``mujoco.MjSpec`` and edited to match gripwalk's simulation:

- a free joint on ``base`` (MuJoCo's URDF importer fixes the root to the world);
- ``fusestatic`` off, so the four ``gripper_i`` bodies survive; a site at each;
- gravity ``scenario.gravity`` and time step ``scenario.dt``;
- the four gripper springs of Eq. (2) as zero-rest-length spatial tendons,
  stiffness ``K_s`` and damping ``D_s``, from the gripper site to an anchor site
  in the world body at the gripper's initial position;
- each leg joint driven by a position actuator with ``kp`` and ``kv = kd``. The
  control is ``phi_des + (kd / kp) * rate_des``, so the actuator force
  ``kp (ctrl - q) - kv qdot`` equals gripwalk's Eq. (5),
  ``kp (phi_des - q) + kd (rate_des - qdot)``;
- contacts and joint limits disabled (gripwalk has neither).

Differences that remain (they do not change the cost per step much): MuJoCo's
default Euler integrator treats joint and actuator damping implicitly; a tendon's
damping acts along the tendon only, where Eq. (2) damps the whole gripper
velocity; the springs never release (no swing phases), so the legs push against
them as they follow the walk's joint targets.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from gripwalk.engine.assembly import gains_of
from gripwalk.engine.simulation import make_terrain, plan_walk
from gripwalk.model.robot import N_LEGS, Robot, load_robot
from gripwalk.scenario import Scenario


def _pin_to_mj_qpos(q: np.ndarray) -> np.ndarray:
    """Pinocchio free-flyer q (x y z qx qy qz qw, joints) -> MuJoCo (x y z qw qx qy qz, joints)."""
    out = np.array(q, dtype=float)
    out[3] = q[6]
    out[4:7] = q[3:6]
    return out


def build_model(scenario: Scenario, robot: Robot, q0: np.ndarray):
    """A compiled ``mujoco.MjModel`` of ``robot`` with springs anchored at its grippers at q0.

    Returns:
        (model, data, joint_names) with ``data.qpos`` set to q0 and forward kinematics done.
    """
    import mujoco

    spec = mujoco.MjSpec.from_file(str(robot.urdf_path))
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = True
    spec.option.timestep = scenario.dt
    spec.option.gravity = list(scenario.gravity)
    spec.option.disableflags |= (
        mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
    )
    spec.body("base").add_freejoint(name="root")

    positions = robot.gripper_positions(q0)
    for leg in robot.legs:
        body = spec.body(leg.gripper_frame)
        body.add_site(name=f"{leg.gripper_frame}_site", pos=[0.0, 0.0, 0.0])
        spec.worldbody.add_site(name=f"anchor_{leg.number}", pos=list(positions[leg.number - 1]))
        tendon = spec.add_tendon(
            name=f"spring_{leg.number}",
            stiffness=scenario.stiffness,
            damping=scenario.damping,
            springlength=[0.0, 0.0],
        )
        tendon.wrap_site(f"{leg.gripper_frame}_site")
        tendon.wrap_site(f"anchor_{leg.number}")

    joint_names = [name for leg in robot.legs for name in leg.joint_names]
    kp, kd = gains_of(scenario, robot)  # the scenario's, or the robot's
    for name in joint_names:
        actuator = spec.add_actuator(
            name=f"{name}_act", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        actuator.set_to_position(kp=kp, kv=kd)
    model = spec.compile()
    data = mujoco.MjData(model)

    # joint order: set qpos by name so the layouts need not agree
    qpos = _pin_to_mj_qpos(q0)
    data.qpos[:7] = qpos[:7]
    for name in joint_names:
        pin_idx = robot.model.joints[robot.model.getJointId(name)].idx_q
        data.qpos[model.joint(name).qposadr[0]] = q0[pin_idx]
    mujoco.mj_forward(model, data)
    return model, data, joint_names


def controls(scenario: Scenario, robot: Robot, n_steps: int, plan) -> np.ndarray:
    """Position-actuator controls (n_steps, 12) from the walk plan's joint targets."""
    times = np.arange(n_steps) * scenario.dt
    times = np.minimum(times, plan.duration)
    phi, rate = plan.joint_targets(robot, times)
    kp, kd = gains_of(scenario, robot)
    return phi + (kd / kp) * rate if kp > 0 else phi


def setup(scenario: Scenario | None = None, n_steps: int | None = None):
    """Model, data, controls and step count for ``scenario`` (Comparison I by default)."""
    scenario = scenario if scenario is not None else Scenario.paper_comparison_1()
    robot = load_robot(scenario.urdf)
    terrain = make_terrain(scenario)
    plan = plan_walk(scenario, robot, terrain)
    if n_steps is None:
        n_steps = int(np.ceil((plan.duration + scenario.settle_time) / scenario.dt - 1e-9))
    model, data, _ = build_model(scenario, robot, plan.stance.q)
    ctrl = np.ascontiguousarray(controls(scenario, robot, n_steps, plan))
    return model, data, ctrl, n_steps


def mujoco_cost(
    scenario: Scenario | None = None, n_steps: int | None = None, repeats: int = 5
) -> dict:
    """Cost per step [us] of ``mj_step`` in a Python loop, controls set every step.

    Also ``bulk_us``: ``mj_step(model, data, nstep=n)`` with constant controls (no
    Python in the loop at all), the native cost alone.

    Returns:
        dict with ``us_per_step`` (median), ``runs`` (all), ``bulk_us``, ``steps``,
        ``finite`` (the state stayed finite) and ``mujoco`` (its version).
    """
    import mujoco

    model, data0, ctrl, n_steps = setup(scenario, n_steps)
    qpos0, qvel0 = data0.qpos.copy(), data0.qvel.copy()
    step = mujoco.mj_step
    runs, wall_runs = [], []
    finite = True
    for _ in range(repeats):
        data = mujoco.MjData(model)
        data.qpos[:] = qpos0
        data.qvel[:] = qvel0
        mujoco.mj_forward(model, data)
        d_ctrl = data.ctrl
        start, cpu = time.perf_counter(), time.process_time()
        for row in ctrl:
            d_ctrl[:] = row
            step(model, data)
        runs.append((time.process_time() - cpu) / n_steps * 1e6)
        wall_runs.append((time.perf_counter() - start) / n_steps * 1e6)
        finite = finite and bool(np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all())
    bulk = []
    for _ in range(repeats):
        data = mujoco.MjData(model)
        data.qpos[:] = qpos0
        mujoco.mj_forward(model, data)
        data.ctrl[:] = ctrl[0]
        cpu = time.process_time()
        step(model, data, nstep=n_steps)
        bulk.append((time.process_time() - cpu) / n_steps * 1e6)
    return {
        "us_per_step": statistics.median(runs),
        "runs": runs,
        "wall_us_per_step": statistics.median(wall_runs),
        "bulk_us": statistics.median(bulk),
        "steps": n_steps,
        "finite": finite,
        "mujoco": mujoco.__version__,
        "nbody": int(model.nbody),
        "ntendon": int(model.ntendon),
        "nu": int(model.nu),
        "mass": float(sum(model.body_mass)),
        "n_legs": N_LEGS,
    }
