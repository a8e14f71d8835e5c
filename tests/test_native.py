"""The compiled Euler step (gripwalk.engine.native) against the Python loop.

The kernel is built once for the session (``kernel`` in conftest.py: about 1.5
minutes on 2 cores the first time, cached afterwards). Without a compiler the
tests skip, and the run's summary lists them; under ``CI=true`` a failed build
fails them.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from oracle import check_run

from gripwalk.engine import native
from gripwalk.engine.assembly import make_controller
from gripwalk.engine.simulation import make_terrain, simulate
from gripwalk.errors import ConfigurationError, SimulationDivergedError
from gripwalk.model.robot import load_robot
from gripwalk.scenario import Scenario
from gripwalk.world.gripper_presets import PHYSICAL_GROUND
from gripwalk.world.terrain import Terrain

#: Tolerances of native against python (rounding differences only).
Q_ATOL = 1e-10
V_ATOL = 1e-8
FORCE_RTOL = 1e-9
FORCE_ATOL = 1e-8
#: Joint targets [rad]: compiled against numpy (tests/test_native_targets.py).
TARGETS_ATOL = 1e-12


def _events(result, dt):
    return [(e.kind, e.gripper, round(e.time / dt), e.detail) for e in result.events]


def assert_same(case: str, python, nat, dt: float) -> None:
    """The two backends' results agree to rounding (``case`` names the failure)."""
    assert python.stats["steps"] == nat.stats["steps"], case
    assert _events(python, dt) == _events(nat, dt), case
    for a, b in zip(python.events, nat.events, strict=True):
        assert a.time == b.time, (case, a, b)
        if a.force is not None:
            assert b.force == pytest.approx(a.force, rel=FORCE_RTOL), (case, a, b)
    sp, sn = python.summary(), nat.summary()
    for key in ("detached", "floating", "goal_reached"):
        assert sp[key] == sn[key], (case, key)
    np.testing.assert_allclose(sn["max_force"], sp["max_force"], rtol=FORCE_RTOL, err_msg=case)
    np.testing.assert_allclose(sn["mean_force"], sp["mean_force"], rtol=FORCE_RTOL, err_msg=case)
    np.testing.assert_array_equal(nat.stats["max_force_time"], python.stats["max_force_time"])
    assert python.q.shape == nat.q.shape, case
    np.testing.assert_array_equal(nat.time, python.time, err_msg=case)
    np.testing.assert_array_equal(nat.gripper_state, python.gripper_state, err_msg=case)
    # the native backend's joint targets come from compiled code (targets.cpp), the
    # Python stepper's from numpy: equal to rounding, not bit for bit
    np.testing.assert_allclose(
        nat.q_desired, python.q_desired, rtol=0, atol=TARGETS_ATOL, err_msg=case
    )
    np.testing.assert_allclose(nat.q, python.q, rtol=0, atol=Q_ATOL, err_msg=case)
    np.testing.assert_allclose(nat.v, python.v, rtol=0, atol=V_ATOL, err_msg=case)
    for key in ("gripper_force", "torque", "body_force"):
        np.testing.assert_allclose(
            getattr(nat, key), getattr(python, key), rtol=0, atol=FORCE_ATOL, err_msg=case
        )
    # the record (the kernel's, record.hpp): the grip use and its statistics
    np.testing.assert_allclose(nat.grip_use, python.grip_use, rtol=FORCE_RTOL, atol=1e-12)
    np.testing.assert_allclose(
        nat.stats["max_grip_use"], python.stats["max_grip_use"], rtol=FORCE_RTOL, err_msg=case
    )
    for key in ("max_grip_use_time", "grip_use_direction"):
        assert list(nat.stats[key]) == list(python.stats[key]), (case, key)
    for key in ("body_contacts", "max_depth_part"):
        assert sp[key] == sn[key], (case, key)
    for key in ("max_depth", "max_depth_time"):
        np.testing.assert_allclose(sn[key], sp[key], rtol=FORCE_RTOL, err_msg=f"{case}: {key}")
    assert_same_margins(case, python, nat)


def assert_same_margins(case: str, python, nat) -> None:
    """The two backends' stability margins (the native's compiled, margins.cpp; each
    from its own run's states and forces) agree to the forces' tolerances: the weakest
    edges equal, the acceleration margins [m/s^2] as forces. The tumble margin is a
    moment divided by the net external force ``m |g - a|``, tiny in microgravity (it
    then reaches 1e5 m, and the forces' rounding differences make relative differences
    of up to 6e-9): its moment, the margin times that force [N m], is held to them.
    Where that force is 0 to the last bit in one run (an infinite margin, as at the
    start of Solo12's run), it must be within the forces' tolerance of 0 in the other."""
    np.testing.assert_array_equal(nat.weakest_edge, python.weakest_edge, err_msg=case)
    np.testing.assert_allclose(
        nat.acceleration_margin,
        python.acceleration_margin,
        rtol=FORCE_RTOL,
        atol=FORCE_ATOL,
        err_msg=f"{case}: acceleration margin",
    )
    tumble = [result.tumble_margin for result in (python, nat)]
    weights = [
        np.linalg.norm(result.gripper_force.sum(axis=1) + result.body_force, axis=1)
        for result in (python, nat)
    ]
    finite = np.isfinite(tumble[0]) & np.isfinite(tumble[1])
    weightless = np.isinf(tumble[0]) != np.isinf(tumble[1])
    assert np.all(np.maximum(*weights)[weightless] <= FORCE_ATOL), case
    np.testing.assert_array_equal(
        tumble[1][~finite & ~weightless], tumble[0][~finite & ~weightless]
    )
    np.testing.assert_allclose(
        tumble[1][finite] * weights[1][finite],
        tumble[0][finite] * weights[0][finite],
        rtol=FORCE_RTOL,
        atol=FORCE_ATOL,
        err_msg=f"{case}: tumble margin",
    )


CASES = {
    "comparison_1_spline": Scenario.paper_comparison_1(trajectory="spline"),
    "comparison_1_linear": Scenario.paper_comparison_1(trajectory="linear"),
    "comparison_2_T2": Scenario.paper_comparison_2(period=2.0),
    "comparison_2_T1": Scenario.paper_comparison_2(period=1.0),
    # torque clipping, pulling detachment, regrasp (after a detachment and while the
    # robot floats), anchor at the gripper, every step logged: each branch runs
    # (test_native_matches_python asserts it through the oracle)
    "comparison_2_T1_variants": Scenario.paper_comparison_2(period=1.0).replace(
        torque_limit=0.3,
        holding_force=4.0,
        regrasp=True,
        detachment="pulling",
        anchor="gripper",
        grasp_tolerance=0.1,
        log_interval=0.0,
        cycles=3,
    ),
    "comparison_2_T1_stop_on_floating": Scenario.paper_comparison_2(period=1.0).replace(
        stop_on_floating=True
    ),
    # every grip lets go at once: the robot falls onto the rough ground (ground contact)
    "falling_on_the_ground": Scenario.paper_comparison_2(period=2.0).replace(
        gravity=(0.0, 0.0, -1.62), holding_force=1e-6, cycles=1, settle_time=0.5, sway=0.0
    ),
    "no_ground_contact": Scenario.paper_comparison_1(trajectory="spline").replace(
        ground_contact=False
    ),
    # gravity along +y breaks the grips and slides the robot off the side of a narrow
    # patch: the base leaves the terrain along y alone (its x within the extent, its z
    # within the extent's y range), every step logged (the oracle checks the end)
    "leaves_the_terrain_sideways": Scenario.paper_comparison_1(trajectory="spline").replace(
        gravity=(0.0, 6.0, -9.8),
        sway=0.0,  # (the plain crawl, whose grips break)
        cycles=1,
        body_contact=False,
        log_interval=0.0,
        terrain_size=(1.2, 0.5),
    ),
    # servo-like joints: viscous damping beside Eq. (5) and rotor armature
    "joint_damping_and_armature": Scenario.paper_comparison_2(period=2.0).replace(
        joint_damping=0.02, armature=1e-3, cycles=1, torque_limit=0.2
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_native_matches_python(kernel, robot, case):
    scenario = CASES[case]
    terrain = make_terrain(scenario)
    python = simulate(scenario, robot=robot, terrain=terrain, backend="python")
    nat = simulate(scenario, robot=robot, terrain=terrain, backend="native")
    assert_same(case, python, nat, scenario.dt)
    if case == "comparison_2_T1_variants":
        for result in (python, nat):
            assert_variants_ran(check_run(case, result, scenario, robot, terrain), result)
    if case == "leaves_the_terrain_sideways":
        x0, x1, y0, y1 = terrain.extent
        x, y, z = nat.q[-1, :3]
        assert nat.summary()["left_terrain"] and x0 < x < x1 and y > y1 and y0 < z < y1
        for result in (python, nat):
            check_run(case, result, scenario, robot, terrain)


def assert_variants_ran(replay, result) -> None:
    """Every branch that the variants case is there for ran in it."""
    assert np.abs(result.torque).max() == pytest.approx(0.3) and replay.clipped > 0  # clipping
    assert replay.pulled_off > 0 and replay.held_pushing > 0  # pulling: breaks and holds
    detach = [(k, g) for k, kind, g in replay.events if kind == "detach"]
    floating = next(k for k, kind, _ in replay.events if kind == "floating")
    regrasped = [
        (k, g)
        for k, kind, g in replay.events
        if kind == "touchdown" and any(g == gd and k > kd for kd, gd in detach)
    ]
    assert regrasped, "regrasp: no gripper grasped again after its detachment"
    assert any(k > floating for k, _ in regrasped), "regrasp: nothing grasped while floating"
    # anchor "gripper" (the oracle checks each grasp's force with the anchor where the
    # gripper is): touch-downs that arrive off their foothold
    assert max(distance for _, _, distance in replay.grasps) > 1e-3


#: The bodies' contact with the rock (body_contact) and the ground's push under held
#: grippers (ground_under_grip), in the kernel since ABI 6.
BODY_CASES = {
    # the spine envelope (its physical ground pushes held grippers too) on Earth
    "spine_earth": Scenario.paper_comparison_1(cycles=1)
    .with_gripper("spine")
    .replace(gravity="earth", kp=10.0, body_contact=True, sway=0.0),
    # a low stance on Earth: the grips break, the robot falls and its links land on
    # the rock (about 15 body contacts from 0.11 s on), sticking and sliding
    "bodies_land_earth": Scenario.paper_comparison_2(
        period=1.0, cycles=1, body_contact=True, gravity="earth", base_height=0.05
    ),
    # the same without friction (the law's frictionless branch), with the presets'
    # physical ground (held grippers pushed too)
    "bodies_land_frictionless": Scenario.paper_comparison_2(
        period=1.0, cycles=1, body_contact=True, gravity="earth", base_height=0.05
    ).replace(body_friction=0.0, **PHYSICAL_GROUND),
    # the rock's friction on the free grippers too (the fallen robot's feet stick and slide)
    "bodies_and_feet_land_earth": Scenario.paper_comparison_2(
        period=1.0, cycles=1, body_contact=True, gravity="earth", base_height=0.05
    ).replace(ground_friction=0.8, sway=0.0),
}


@pytest.mark.filterwarnings("ignore:under gravity .* sagging")  # kp = 3 on Earth, on purpose
@pytest.mark.filterwarnings("ignore:under this gravity .* sinks")  # the paper's soft ground
@pytest.mark.parametrize("case", list(BODY_CASES))
def test_native_matches_python_with_body_contact(kernel, robot, case):
    scenario = BODY_CASES[case]
    terrain = make_terrain(scenario)
    python = simulate(scenario, robot=robot, terrain=terrain, backend="python")
    nat = simulate(scenario, robot=robot, terrain=terrain)
    assert nat.backend == "native" and python.backend == "python"
    assert_same(case, python, nat, scenario.dt)
    if case != "spine_earth":
        assert python.summary()["body_contacts"] > 0
        assert np.abs(python.body_force).max() > 1.0
        assert python.time[-1] > 0.5


def test_the_kernel_keeps_the_body_anchors_as_python_does(kernel, robot):
    """Segment by segment, from a stance whose links touch the rock at once: the
    BodyTouch's anchors and sticking, and the block's body rows, equal the Python
    stepper's after each segment (the kernel's early stops included)."""
    from gripwalk.engine import driver
    from gripwalk.engine.assembly import build_world
    from gripwalk.engine.driver_state import Run
    from gripwalk.engine.native.stepper import NativeStepper
    from gripwalk.engine.simulation import native_kernel
    from gripwalk.engine.steppers import PythonStepper

    scenario = Scenario.paper_comparison_2(
        period=1.0, cycles=1, body_contact=True, gravity="moon", base_height=0.02
    )
    world = build_world(scenario, robot, make_terrain(scenario))
    runs = {}
    for name, stepper in (
        ("python", PythonStepper()),
        ("native", NativeStepper(native_kernel("native", world))),
    ):
        run = Run(world, np.zeros(robot.model.nv), stepper)
        stepper.start(run)
        run.phi_des, run.rate_des = driver._targets(run, 0, stepper)
        runs[name] = (run, stepper)
    touched, near, k = 0, 0, 0
    data = robot.model.createData()
    while k < 2000:
        done = {}
        for name, (run, stepper) in runs.items():
            done[name] = stepper.advance(run, k, min(300, 2000 - k), k)
        assert done["python"] == done["native"], k
        (p, _), (n, _) = runs["python"], runs["native"]
        rows = slice(k, k + done["python"][0])
        np.testing.assert_array_equal(n.touch.sticking, p.touch.sticking, err_msg=str(k))
        np.testing.assert_allclose(n.touch.anchors, p.touch.anchors, rtol=0, atol=Q_ATOL)
        # the free grippers' stick state on the rock (the ground's friction)
        np.testing.assert_array_equal(n.feet.sticking, p.feet.sticking, err_msg=str(k))
        np.testing.assert_allclose(n.feet.anchors, p.feet.anchors, rtol=0, atol=Q_ATOL)
        np.testing.assert_allclose(n.q, p.q, rtol=0, atol=Q_ATOL)
        np.testing.assert_array_equal(n.block_deep[rows], p.block_deep[rows])
        np.testing.assert_array_equal(n.block_touch[rows], p.block_touch[rows])
        np.testing.assert_allclose(n.block_depth[rows], p.block_depth[rows], rtol=FORCE_RTOL)
        np.testing.assert_allclose(n.block_body[rows], p.block_body[rows], atol=FORCE_ATOL)
        # the kernel's own rows: the grippers' depths below the ground and the CoM, as
        # the terrain (Terrain.depth_below) and Pinocchio compute them
        points = n.block[2][rows]
        gaps = world.terrain.depth_below(points[..., 0], points[..., 1], points[..., 2])
        np.testing.assert_allclose(n.block_gap[rows], gaps, rtol=0, atol=1e-15)
        com = [pin.centerOfMass(robot.model, data, q) for q in n.block[0][rows]]
        np.testing.assert_allclose(n.block_com[rows], com, rtol=0, atol=1e-15)
        near += int(np.isfinite(gaps).sum())
        touched += int(p.touch.sticking.sum())
        k += done["python"][0]
    assert touched > 0 and near > 0


@pytest.mark.parametrize("anchor", ["foothold", "gripper"])
def test_detachment_stops_the_kernel_early(kernel, robot, anchor):
    """A weak grip: every touch-down or swing breaks some grip, the kernel stops at
    each break and Python detaches the gripper, as in the Python loop."""
    scenario = Scenario.paper_comparison_2(period=1.0).replace(
        holding_force=0.5, cycles=1, anchor=anchor
    )
    terrain = make_terrain(scenario)
    python = simulate(scenario, robot=robot, terrain=terrain, backend="python")
    nat = simulate(scenario, robot=robot, terrain=terrain, backend="native")
    assert_same(f"detachment, anchor {anchor}", python, nat, scenario.dt)
    assert any(e.kind == "detach" for e in nat.events)


def test_auto_uses_native_and_agrees(kernel, robot):
    scenario = Scenario.paper_comparison_1().replace(cycles=1)
    terrain = make_terrain(scenario)
    auto = simulate(scenario, robot=robot, terrain=terrain)
    python = simulate(scenario, robot=robot, terrain=terrain, backend="python")
    assert_same("auto", python, auto, scenario.dt)


def test_kernel_stops_at_the_first_step_over_the_holding_force(kernel, robot):
    from gripwalk.model.dynamics import gravity_vector

    scenario = Scenario.paper_comparison_1()
    model = native.NativeModel(
        robot.model, robot.gripper_frame_ids, gravity_vector(scenario.gravity)
    )
    q = np.array(robot.stance().q, dtype=float)
    v = np.zeros(robot.model.nv)
    pos, _ = model.kinematics(q, v)
    anchor = pos.copy()
    anchor[2] += [0.0, 0.0, 0.004]  # spring of gripper 3 stretched: |F| = 4 N at step 0
    n, n_act = 50, len(robot.joint_v_index)
    phi = np.tile(q[robot.joint_q_index], (n, 1))
    rate = np.zeros((n, n_act))
    jq = np.ascontiguousarray(robot.joint_q_index, dtype=np.intc)
    jv = np.ascontiguousarray(robot.joint_v_index, dtype=np.intc)
    held = np.ones(4)
    out = (np.zeros((n, 19)), np.zeros((n, 18)), np.zeros((n, 4, 3)), np.zeros((n, 4, 3)))
    out += (np.zeros((n, n_act)),)
    gaps, com = np.zeros((n, 4)), np.zeros((n, 3))
    K, D, dt = scenario.stiffness, scenario.damping, scenario.dt

    def run(holding, divergence=1e6, held=held):
        qq, vv = q.copy(), v.copy()
        pd = make_controller(scenario)
        gains = (K, D, pd.kp, pd.kd, 0.0, dt, holding**2, divergence)
        done = model.run(n, qq, vv, phi, rate, jq, jv, anchor, held, gains, out, gaps, com)
        return (*done, qq, vv)

    done, why, q1, _ = run(holding=3.9)
    assert (done, why) == (1, 1)
    np.testing.assert_allclose(np.linalg.norm(out[3][0], axis=1)[2], 4.0, rtol=1e-6)
    np.testing.assert_array_equal(out[0][0], q)  # the state before the step
    assert not np.array_equal(q1, q)  # the step itself was done
    done, why, *_ = run(holding=4.1)
    assert (done, why) == (n, 0)
    done, why, *_ = run(holding=3.9, held=np.array([1.0, 1.0, 0.0, 1.0]))  # masked by held
    assert (done, why) == (n, 0)
    assert np.all(out[3][:, 2] == 0.0)
    done, why, _, v1 = run(holding=4.1, divergence=1e-12)
    assert (done, why) == (1, 2) and v1.dot(v1) >= 1e-12


def test_divergence_raises_the_same_error(kernel, robot):
    scenario = Scenario.paper_comparison_1().replace(cycles=1)
    terrain = make_terrain(scenario)
    v0 = np.zeros(robot.model.nv)
    v0[8] = 2e3  # above the bound: the first step diverges
    errors = []
    for backend in ("python", "native"):
        with pytest.raises(SimulationDivergedError) as info:
            simulate(scenario, robot, terrain, initial_velocity=v0, backend=backend)
        errors.append(info.value)
    assert str(errors[0]).split(": velocity")[0] == str(errors[1]).split(": velocity")[0]
    assert errors[0].result.stats["steps"] == errors[1].result.stats["steps"]
    np.testing.assert_allclose(errors[1].result.q, errors[0].result.q, atol=Q_ATOL)


def test_callback_with_the_native_backend(kernel, robot):
    scenario = Scenario.paper_comparison_2(period=1.0).replace(cycles=1)
    terrain = make_terrain(scenario)
    calls: dict[str, list] = {"python": [], "native": []}
    results = {}
    for backend, log in calls.items():
        results[backend] = simulate(
            scenario,
            robot,
            terrain,
            callback=lambda t, q, f, log=log: log.append((t, q.copy(), f.copy())),
            callback_interval=0.05,
            backend=backend,
        )
    assert_same("callback", results["python"], results["native"], scenario.dt)
    assert [c[0] for c in calls["python"]] == [c[0] for c in calls["native"]]
    for a, b in zip(calls["python"], calls["native"], strict=True):
        np.testing.assert_allclose(b[1], a[1], atol=Q_ATOL)
        np.testing.assert_allclose(b[2], a[2], atol=FORCE_ATOL)


def test_solo12_runs_native_and_agrees(kernel):
    solo = load_robot(robot="solo12")
    scenario = Scenario.paper_comparison_1("spline").replace(robot="solo12", dt=5e-4, cycles=1)
    terrain = make_terrain(scenario)
    # the Python loop with the sequential numeric IK, which the compiled one mirrors
    # (the vectorised one agrees with both to about 1e-11 rad only: both stop within
    # 1e-12 m of each target; tests/test_native_targets.py)
    sequential = load_robot(robot="solo12")
    for leg in sequential.legs:
        leg.ik.vectorised = False
    python = simulate(scenario, robot=sequential, terrain=terrain, backend="python")
    nat = simulate(scenario, robot=solo, terrain=terrain, backend="native")
    assert_same("solo12", python, nat, scenario.dt)


def test_backend_errors(kernel, robot, tmp_path, monkeypatch):
    scenario = Scenario.paper_comparison_1().replace(cycles=1)
    with pytest.raises(ConfigurationError, match="backend must be one of 'auto', 'python', "):
        simulate(scenario, robot, backend="fortran")
    with pytest.raises(ConfigurationError, match="runs the 'euler' integrator only"):
        simulate(scenario.replace(integrator="rk4"), robot, backend="native")
    monkeypatch.setenv("GRIPWALK_NATIVE_CACHE", str(tmp_path))  # nothing built there
    monkeypatch.setenv("GRIPWALK_NATIVE_BUILD", "0")  # and nothing compiled on first use
    assert not native.available()
    with pytest.raises(ConfigurationError, match="python -m gripwalk.engine.native build"):
        simulate(scenario, robot, backend="native")


@pytest.mark.parametrize("why", ["opted out", "no compiler"])
def test_auto_without_a_kernel_says_once_that_it_runs_the_python_loop(
    kernel, robot, tmp_path, monkeypatch, why
):
    import warnings

    from gripwalk.engine import simulation
    from gripwalk.errors import GripwalkWarning

    monkeypatch.setenv("GRIPWALK_NATIVE_CACHE", str(tmp_path))  # nothing built there
    if why == "opted out":
        monkeypatch.setenv("GRIPWALK_NATIVE_BUILD", "0")
        reason = "GRIPWALK_NATIVE_BUILD=0 keeps it from being compiled on first use"
    else:
        monkeypatch.setenv("PATH", str(tmp_path))
        monkeypatch.setenv("CXX", "")
        reason = "no C++ compiler found"
    monkeypatch.setattr(simulation, "_FALLBACKS_SAID", set())
    scenario = Scenario.paper_comparison_1().replace(cycles=1, dt=1e-3, settle_time=0.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = simulate(scenario, robot)
        second = simulate(scenario, robot)
    said = [w for w in caught if issubclass(w.category, GripwalkWarning)]
    assert first.backend == second.backend == "python"
    assert len(said) == 1, [str(w.message) for w in said]
    message = str(said[0].message)
    assert reason in message and "backend 'auto' runs the Python stepper" in message
    assert "\n" not in message
    assert not list(tmp_path.glob("native-*.so"))
    with pytest.raises(native.NativeError, match=re.escape(reason)):
        native.ensure()


def test_ensure_loads_the_cached_kernel_without_a_word(kernel, capfd):
    assert native.ensure() is native.load()
    assert capfd.readouterr().err == ""


def test_build_command_reports_the_cached_kernel(kernel):
    out = subprocess.run(
        [sys.executable, "-m", "gripwalk.engine.native", "build"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "already built" in out.stdout and str(kernel.path) in out.stdout


def test_auto_falls_back_to_python_where_the_kernel_cannot_run(kernel, robot):
    from types import SimpleNamespace

    import pinocchio as pin

    from gripwalk.engine.assembly import make_controller, make_gripper
    from gripwalk.engine.simulation import native_kernel

    def world(scenario, model, frames):
        return SimpleNamespace(
            scenario=scenario,
            dynamics=SimpleNamespace(model=model),
            robot=SimpleNamespace(gripper_frame_ids=frames),
            gripper=make_gripper(scenario),
            controller=make_controller(scenario),
            body_contact=None,
        )

    scenario = Scenario.paper_comparison_1()
    frames = robot.gripper_frame_ids
    assert native_kernel("auto", world(scenario, robot.model, frames)) is not None
    rk4 = world(scenario.replace(integrator="rk4"), robot.model, frames)
    assert native_kernel("auto", rk4) is None
    assert native_kernel("python", world(scenario, robot.model, frames)) is None
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    slider = model.addJoint(root, pin.JointModelSpherical(), pin.SE3.Identity(), "slider")
    model.appendBodyToJoint(slider, pin.Inertia.Random(), pin.SE3.Identity())
    frame = model.addFrame(pin.Frame("tip", slider, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(native.NativeError, match="'slider' \\(JointModelSpherical\\)"):
        native.check_model(model)
    assert native_kernel("auto", world(scenario, model, [frame])) is None
    with pytest.raises(
        ConfigurationError, match="backend 'native' cannot run this robot: .*'slider'"
    ):
        native_kernel("native", world(scenario, model, [frame]))


@pytest.mark.parametrize("ci", ["", "true"])
def test_a_kernel_that_does_not_build_is_reported_not_silently_skipped(tmp_path, ci):
    """Without a compiler (an empty cache, no C++ compiler on PATH), the native tests
    are listed in the run's summary as not run, with the reason; under CI=true they
    fail."""
    env = {
        **os.environ,
        "GRIPWALK_NATIVE_CACHE": str(tmp_path / "cache"),
        "PATH": str(tmp_path),  # no compiler there
        "CXX": "",
        "CI": ci,
    }
    test = "tests/test_native.py::test_build_command_reports_the_cached_kernel"
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", test],
        capture_output=True,
        text=True,
        env=env,
        cwd=Path(__file__).resolve().parent.parent,
    )
    if ci:
        assert out.returncode == 1, out.stdout
        assert "CI=true: the native kernel must build: no C++ compiler found" in out.stdout
    else:
        assert out.returncode == 0, out.stdout
        assert "native kernel NOT tested" in out.stdout
        assert "1 tests did not run because the native kernel does not build or load" in (
            out.stdout
        )
        assert test in out.stdout.split("native kernel NOT tested")[1]


def _tree_model() -> tuple[pin.Model, list[int]]:
    """A free flyer with three chains of every 1-dof kind the kernel knows (revolute
    RX, RY, RZ, unaligned; prismatic PX, PY, PZ, unaligned), random placements,
    inertias and armature: nothing aligned."""
    rng = np.random.default_rng(7)
    model = pin.Model()
    revolute = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ, "R"]
    mixed = [pin.JointModelPX, "R", pin.JointModelPY, "P", pin.JointModelPZ, pin.JointModelRY]
    chains = [revolute, mixed, ["P", pin.JointModelRZ, "P"]]

    def joint_of(kind):
        if kind in ("R", "P"):
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            unaligned = pin.JointModelRevoluteUnaligned if kind == "R" else None
            return unaligned(axis) if unaligned else pin.JointModelPrismaticUnaligned(axis)
        return kind()

    def placement():
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.2)

    def body():
        a = rng.normal(size=(3, 3))
        return pin.Inertia(rng.uniform(0.1, 2.0), rng.normal(size=3) * 0.1, a @ a.T + np.eye(3))

    root = model.addJoint(0, pin.JointModelFreeFlyer(), placement(), "root")
    model.appendBodyToJoint(root, body(), pin.SE3.Identity())
    frames = []
    for chain, kinds in enumerate(chains):
        parent = root
        for k, kind in enumerate(kinds):
            parent = model.addJoint(parent, joint_of(kind), placement(), f"j{chain}{k}")
            model.appendBodyToJoint(parent, body(), pin.SE3.Identity())
        frames.append(
            model.addFrame(pin.Frame(f"tip{chain}", parent, placement(), pin.FrameType.OP_FRAME))
        )
    model.armature[6:] = rng.uniform(0.0, 0.05, model.nv - 6)
    return model, frames


def _random_state(model, rng):
    q = pin.neutral(model)
    q[:3] = rng.normal(size=3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(-3.0, 3.0, model.nq - 7)
    return q, rng.normal(size=model.nv), rng.normal(size=model.nv)


@pytest.mark.parametrize("which", ["paper", "solo12", "tree"])
def test_the_kernels_aba_is_pinocchios(kernel, robot, which):
    """The kernel's own articulated-body algorithm (aba.hpp) against pinocchio.aba
    with external forces, at random states, forces and torques."""
    if which == "tree":
        model, frames = _tree_model()
    else:
        r = robot if which == "paper" else load_robot(robot="solo12")
        model, frames = pin.Model(r.model), list(r.gripper_frame_ids)
    gravity = np.array([0.3, -0.2, -1.62])
    model.gravity = pin.Motion(np.concatenate((gravity, np.zeros(3))))
    kernel_model = native.NativeModel(model, frames, gravity)
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, v, tau = _random_state(model, rng)
        fext = rng.normal(size=(model.njoints - 1, 6))
        forces = [pin.Force.Zero()] + [pin.Force(f) for f in fext]
        expected = pin.aba(model, data, q, v, tau, forces)
        got = kernel_model.aba(q, v, tau, fext)
        scale = np.abs(expected).max()
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * scale)
        # without external forces, and at rest under gravity alone
        np.testing.assert_allclose(
            kernel_model.aba(q, v, tau), pin.aba(model, data, q, v, tau), rtol=0, atol=1e-13 * scale
        )
    # far from the world's origin: the kernel's spatial quantities are taken about
    # the root, so no lever arm grows with the distance walked
    q, v, tau = _random_state(model, rng)
    q[:3] += [250.0, -120.0, 40.0]
    expected = pin.aba(model, data, q, v, tau)
    scale = np.abs(expected).max()
    np.testing.assert_allclose(kernel_model.aba(q, v, tau), expected, rtol=0, atol=1e-13 * scale)
    zero = np.zeros(model.nv)
    q, _, _ = _random_state(model, rng)
    np.testing.assert_allclose(
        kernel_model.aba(q, zero, zero), pin.aba(model, data, q, zero, zero), rtol=0, atol=1e-14
    )


def test_the_kernels_aba_checks_its_arguments(kernel, robot):
    kernel_model = native.NativeModel(robot.model, robot.gripper_frame_ids, np.zeros(3))
    nq, nv = robot.model.nq, robot.model.nv
    with pytest.raises(native.NativeError, match="fext must have shape"):
        kernel_model.aba(np.zeros(nq), np.zeros(nv), np.zeros(nv), np.zeros((2, 6)))
    with pytest.raises(native.NativeError, match="q, v, tau must have"):
        kernel_model.aba(np.zeros(nq - 1), np.zeros(nv), np.zeros(nv))


def test_the_kernel_checks_the_terrains_pyramid(kernel, robot):
    from types import SimpleNamespace

    terrain = Terrain.fractal(seed=3, resolution=40)
    kernel_model = native.NativeModel(robot.model, robot.gripper_frame_ids, np.zeros(3))
    kernel_model.set_ground(terrain, 1e4, 10.0)  # the terrain's own pyramid passes
    fields = ("spline", "extent", "hull_top", "top")
    for levels, why in [
        (terrain.hull_levels[:-1], "does not match"),  # no 1 x 1 level
        (terrain.hull_levels[1:], "does not match"),  # a level left out
        (terrain.hull_levels + (terrain.hull_levels[-1],), "past 1 x 1"),
    ]:
        fake = SimpleNamespace(**{f: getattr(terrain, f) for f in fields}, hull_levels=levels)
        with pytest.raises(native.NativeError, match=why):
            kernel_model.set_ground(fake, 1e4, 10.0)


def _segment(robot, gravity, n: int = 20):
    """A kernel of the paper robot and the arrays of a segment of ``n`` steps from its
    stance: (model, q, v, phi, rate, jq, jv, anchor (the grippers' positions), out,
    gaps, com)."""
    model = native.NativeModel(robot.model, robot.gripper_frame_ids, np.asarray(gravity))
    q = np.array(robot.stance().q, dtype=float)
    v = np.zeros(robot.model.nv)
    n_act = len(robot.joint_v_index)
    phi, rate = np.tile(q[robot.joint_q_index], (n, 1)), np.zeros((n, n_act))
    jq = np.ascontiguousarray(robot.joint_q_index, dtype=np.intc)
    jv = np.ascontiguousarray(robot.joint_v_index, dtype=np.intc)
    anchor, _ = model.kinematics(q, v)
    out = (np.zeros((n, 19)), np.zeros((n, 18)), np.zeros((n, 4, 3)), np.zeros((n, 4, 3)))
    out += (np.zeros((n, n_act)),)
    return model, q, v, phi, rate, jq, jv, anchor, out, np.zeros((n, 4)), np.zeros((n, 3))


def test_the_kernels_run_checks_its_arrays_at_every_call(kernel, robot):
    """run() keeps the arrays it checked (a run passes the same ones at every segment),
    yet a short array, a row past the end or an array reshaped in place since is
    still refused, and a segment from a row writes that row on."""
    n = 20
    model, q, v, phi, rate, jq, jv, anchor, out, gaps, com = _segment(robot, np.zeros(3), n)
    held = np.ones(4)
    gains = (1e3, 10.0, 3.0, 0.1, 0.0, 1e-3, 1e6, 1e6)

    def run(steps, row=0, **arrays):
        a = dict(phi=phi, rate=rate, out=out, gaps=gaps, com=com) | arrays
        qq, vv = q.copy(), v.copy()
        return model.run(
            steps, qq, vv, a["phi"], a["rate"], jq, jv, anchor, held, gains,
            a["out"], a["gaps"], a["com"], row=row,
        )  # fmt: skip

    assert run(5, row=15) == (5, 0)
    assert np.all(out[0][:15] == 0.0) and np.all(out[0][15:, 6] != 0.0)  # rows 15..19 only
    np.testing.assert_array_equal(out[0][15], q)  # the state before the segment's first step
    with pytest.raises(native.NativeError, match=r"phi must be .*>= 21"):
        run(6, row=15)  # one row past the end
    with pytest.raises(native.NativeError, match=r"gaps must be .*\('>= 1', 4\), got \(20, 3\)"):
        run(1, gaps=np.zeros((n, 3)))
    with pytest.raises(native.NativeError, match="com must be a C-contiguous float64"):
        run(1, com=np.zeros((n, 3), dtype=np.float32))
    with pytest.raises(native.NativeError, match="n and row must be >= 0"):
        run(1, row=-1)
    assert run(n) == (n, 0)
    gaps.shape = (n, 2, 2)  # the same array object, reshaped in place
    with pytest.raises(native.NativeError, match="gaps must be"):
        run(1)


def test_the_kernels_record_logs_every_nth_step_and_keeps_the_statistics(kernel, robot):
    """NativeModel.set_record: a segment from step 7 with a log every 3 steps logs
    steps 9, 12, ..., and the statistics are those of the segment's rows (numpy's);
    the record's arrays and the states are checked, naming what is wrong."""
    from gripwalk.engine.driver_state import _Log

    n, n_act = 20, len(robot.joint_v_index)
    model, q, v, phi, rate, jq, jv, anchor, out, gaps, com = _segment(robot, [0, 0, -1.62], n)
    anchor = anchor + [0.0, 0.0, 0.002]  # the springs stretched: forces from step 0
    held = np.array([1.0, 1.0, 0.0, 1.0])
    gains = (1e3, 10.0, 3.0, 0.1, 0.0, 1e-3, 1e6, 1e6)
    log = _Log(10, robot.model.nq, robot.model.nv, n_act)
    grips = np.zeros(4, dtype=native.GRIP_STATS)
    grips["force_step"] = grips["use_step"] = -1
    depth = np.zeros((), dtype=native.DEPTH_STATS)
    model.set_grip("norm", (0.0, 0.0, None), None, holding_force=2.0)
    arrays = {**log.data, "com": log.com}
    with pytest.raises(native.NativeError, match=r"log\['grip_use'\] must be"):
        model.set_record(3, log.count, grips, depth, {**arrays, "grip_use": np.zeros((10, 3))})
    with pytest.raises(native.NativeError, match="grips must be"):
        model.set_record(3, log.count, grips[:3], depth, arrays)
    with pytest.raises(native.NativeError, match="log must have the arrays time, q, v"):
        model.set_record(3, log.count, grips, depth, {**arrays, "margin": np.zeros(10)})
    with pytest.raises(native.NativeError, match="every must be >= 1"):
        model.set_record(0, log.count, grips, depth, arrays)
    model.set_record(3, log.count, grips, depth, arrays)
    states = np.array([0, 0, 1, 0], dtype=np.int8)
    args = (q.copy(), v.copy(), phi, rate, jq, jv, anchor, held, gains, out, gaps, com)
    with pytest.raises(native.NativeError, match="states must be"):
        model.run(n, *args, step=7)
    assert model.run(n, *args, step=7, states=states) == (n, 0)
    logged = np.flatnonzero((7 + np.arange(n)) % 3 == 0)  # rows of steps 9, 12, .., 24
    assert log.n == logged.size == 6
    data = log.arrays()
    np.testing.assert_array_equal(data["time"], (7 + logged) * 1e-3)
    np.testing.assert_array_equal(data["q"], out[0][logged])
    np.testing.assert_array_equal(data["gripper_force"], out[3][logged])
    np.testing.assert_array_equal(data["torque"], out[4][logged])
    np.testing.assert_array_equal(data["q_desired"], phi[logged])
    np.testing.assert_array_equal(log.com[: log.n], com[logged])
    np.testing.assert_array_equal(data["gripper_state"], np.tile(states, (6, 1)))
    norms = np.linalg.norm(out[3], axis=2)
    np.testing.assert_allclose(data["grip_use"], norms[logged] / 2.0 * held, rtol=1e-15)
    np.testing.assert_allclose(grips["force_sum"], norms.sum(axis=0), rtol=1e-13)
    np.testing.assert_array_equal(grips["force_max"], norms.max(axis=0))
    assert list(grips["force_step"][[0, 1, 3]]) == list(7 + norms[:, [0, 1, 3]].argmax(axis=0))
    assert grips["use_max"][2] == 0.0 and grips["use_step"][2] == -1  # gripper 3 holds nothing
    np.testing.assert_array_equal(grips["use_force"][0], out[3][grips["use_step"][0] - 7, 0])
    # a log that is full takes no more rows, and the statistics go on
    before = grips["force_sum"].copy()
    model.run(n, *args, step=27, states=states)
    assert log.n == 10 and np.all(grips["force_sum"][held == 1.0] > before[held == 1.0])
