"""Free-floating dynamics (paper Eq. (1)) and the integrators, against independent physics.

Every reference is computed without ``gripwalk.model.dynamics``: the mass matrix and
bias forces by Pinocchio's CRBA and RNEA, the gripper Jacobians by Pinocchio's
frame Jacobians, the momenta by the centroidal momentum, the energy by the mass
matrix, the group's ``dexp^-1`` by ``pin.Jlog6``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gripwalk.model.dynamics as dynamics
from gripwalk.errors import ConfigurationError
from gripwalk.model.dynamics import (
    GRAVITY_PRESETS,
    FloatingDynamics,
    euler_step,
    gravity_vector,
    rk4_step,
)
from gripwalk.world.contact import spring_damper_force

EARTH_G = np.array([0.0, 0.0, -9.80665])  # [m/s^2], standard gravity (CGPM 1901)
NO_FORCES = np.zeros((4, 3))


def random_configuration(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    """A base anywhere near the origin with a random attitude, joints within their limits."""
    q = pin.neutral(model)
    q[:3] = rng.uniform(-0.5, 0.5, 3)
    quaternion = rng.normal(size=4)
    q[3:7] = quaternion / np.linalg.norm(quaternion)
    q[7:] = rng.uniform(model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
    return q


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """H(q) from CRBA (Pinocchio fills the upper triangle only)."""
    upper = np.triu(pin.crba(model, data, q))
    return upper + np.triu(upper, 1).T


def gripper_jacobians(model: pin.Model, data: pin.Data, q: np.ndarray, frame_ids) -> np.ndarray:
    """The grippers' linear Jacobians (4, 3, nv), world-aligned, at the gripper points."""
    return np.array(
        [
            pin.computeFrameJacobian(model, data, q, f, pin.LOCAL_WORLD_ALIGNED)[:3]
            for f in frame_ids
        ]
    )


def spinning_state(robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The nominal stance with a tumbling, drifting base and moving joints."""
    q = robot.stance().q.copy()
    v = np.zeros(robot.model.nv)
    v[:6] = [0.05, -0.02, 0.03, 0.8, -0.5, 1.2]  # base twist, body frame [m/s, rad/s]
    v[6:] = rng.uniform(-1.0, 1.0, robot.model.nv - 6)
    return q, v


def free_accel(dyn: FloatingDynamics, nv: int):
    """Acceleration callback with no torques and no gripper forces."""
    tau = np.zeros(nv)

    def accel(q, v):
        positions, _ = dyn.gripper_kinematics(q, v)
        return dyn.acceleration(q, v, tau, NO_FORCES)

    return accel


# --- Eq. (1) ---------------------------------------------------------------------------


@pytest.mark.parametrize("gravity", ["zero", "earth", "paper", "moon"])
def test_acceleration_satisfies_eq1(robot, gravity):
    model = robot.model
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity=gravity)
    reference = pin.Model(model)  # gravity set by hand, not through gripwalk
    reference.gravity = pin.Motion(np.array(GRAVITY_PRESETS[gravity]), np.zeros(3))
    data = reference.createData()
    rng = np.random.default_rng(11)
    for case in range(8):
        q = random_configuration(model, rng)
        v = rng.normal(scale=0.5, size=model.nv)
        tau = np.zeros(model.nv)
        tau[6:] = rng.normal(scale=0.2, size=model.nv - 6)  # [N m]; free flyer F_b = 0
        forces = rng.normal(scale=2.0, size=(4, 3))  # [N], world frame

        positions, velocities = dyn.gripper_kinematics(q, v)
        a = dyn.acceleration(q, v, tau, forces)

        jacobians = gripper_jacobians(reference, data, q, robot.gripper_frame_ids)
        pin.framesForwardKinematics(reference, data, q)
        np.testing.assert_allclose(
            positions,
            [data.oMf[f].translation for f in robot.gripper_frame_ids],
            atol=1e-12,
            err_msg=f"gripper positions, case {case}",
        )
        np.testing.assert_allclose(
            velocities, jacobians @ v, atol=1e-12, err_msg=f"gripper velocities, case {case}"
        )
        h = mass_matrix(reference, data, q)
        c = pin.nonLinearEffects(reference, data, q, v)
        lhs = h @ a + c  # h: CRBA, with the model's rotor armature on its diagonal
        # the joints' viscous damping (the URDF's <dynamics damping>) acts beside tau
        rhs = tau - reference.damping * v + np.einsum("kin,ki->n", jacobians, forces)
        scale = np.linalg.norm(h @ a) + np.linalg.norm(c) + np.linalg.norm(rhs)
        np.testing.assert_allclose(
            lhs, rhs, rtol=0, atol=1e-9 * scale, err_msg=f"{gravity}, case {case}"
        )
        # The forces matter (a test of Eq. (1) with J^T F dropped would fail here).
        a_without = dyn.acceleration(q, v, tau, NO_FORCES)
        assert np.linalg.norm(a - a_without) > 1e-3 * np.linalg.norm(a)


def test_single_gripper_force_is_jacobian_transpose(robot):
    """One gripper at a time, so a force applied to the wrong gripper cannot cancel out."""
    model = robot.model
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity="zero")
    data = model.createData()
    rng = np.random.default_rng(5)
    q = random_configuration(model, rng)
    v = np.zeros(model.nv)
    tau = np.zeros(model.nv)
    h = mass_matrix(model, data, q)
    jacobians = gripper_jacobians(model, data, q, robot.gripper_frame_ids)
    positions, _ = dyn.gripper_kinematics(q, v)
    for k in range(4):
        forces = np.zeros((4, 3))
        forces[k] = [0.3, -1.1, 0.7]
        a = dyn.acceleration(q, v, tau, forces)
        np.testing.assert_allclose(
            h @ a, jacobians[k].T @ forces[k], atol=1e-12, err_msg=f"gripper {k + 1}"
        )


# --- conservation laws -------------------------------------------------------------------


def momentum_about_origin(model, data, q, v) -> np.ndarray:
    """Total linear momentum and angular momentum about the world origin (6,)."""
    h_g = pin.computeCentroidalMomentum(model, data, q, v)  # about the CoM, world axes
    com = data.com[0]
    return np.concatenate((h_g.linear, h_g.angular + np.cross(com, h_g.linear)))


def test_momentum_is_conserved_under_joint_torques(robot):
    """Zero gravity, no gripper attached: joint torques are internal forces."""
    model = robot.model
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity="zero")
    data = model.createData()
    q, v = spinning_state(robot, np.random.default_rng(2))
    q_nominal = q[7:].copy()
    # Soft gains: with the paper's kp = 3 N m/rad the light legs have a ~220 rad/s mode
    # and RK4's truncation error (not the physics) would dominate the drift at this dt.
    kp, kd = 0.05, 1e-3  # [N m/rad], [N m s/rad]
    amplitude, omega = 0.3, 2.0 * np.pi  # [rad], [rad/s]
    phase = np.arange(12) * 0.7
    dt, duration = 1e-3, 5.0  # [s]

    h0 = momentum_about_origin(model, data, q, v)
    com0 = pin.centerOfMass(model, data, q).copy()
    com_velocity0 = h0[:3] / robot.mass
    worst = 0.0
    for n in range(int(round(duration / dt))):
        t = n * dt
        q_des = q_nominal + amplitude * np.sin(omega * t + phase)
        v_des = amplitude * omega * np.cos(omega * t + phase)

        def accel(q, v, q_des=q_des, v_des=v_des):
            tau = np.zeros(model.nv)
            tau[6:] = kp * (q_des - q[7:]) + kd * (v_des - v[6:])
            positions, _ = dyn.gripper_kinematics(q, v)
            return dyn.acceleration(q, v, tau, NO_FORCES)

        q, v = rk4_step(model, q, v, accel, dt)
        worst = max(worst, np.linalg.norm(momentum_about_origin(model, data, q, v) - h0))
    drift = worst / np.linalg.norm(h0)
    assert drift < 1e-8, f"momentum drift {drift:.2e} relative over {duration} s"
    # The CoM moves uniformly (linear momentum / total mass).
    com = pin.centerOfMass(model, data, q)
    np.testing.assert_allclose(com, com0 + duration * com_velocity0, atol=1e-8)
    # The joints did move (internal motion was not trivially zero).
    assert np.ptp(q[7:] - q_nominal) > 0.05


def mechanical_energy(model, data, q, v, anchors, stiffness, dyn) -> float:
    """0.5 v^T M v plus the attached springs' potential 0.5 K |x - x_c|^2 [J]."""
    kinetic = 0.5 * v @ mass_matrix(model, data, q) @ v
    pin.framesForwardKinematics(model, data, q)
    potential = 0.0
    for k, anchor in anchors.items():
        x = data.oMf[dyn.frame_ids[k]].translation
        potential += 0.5 * stiffness * np.sum((x - anchor) ** 2)
    return kinetic + potential


# The springs (the paper's K_s) on the light legs make a ~270 rad/s mode: the step
# resolves it; without them the motion is slow and a coarser step is enough.
@pytest.mark.parametrize(
    ("attached", "dt"), [((), 2e-3), ((0, 2), 2e-4)], ids=["free", "two-springs"]
)
def test_energy_is_conserved_without_damping(robot, attached, dt):
    model = robot.model  # its armature is conservative: H(q) carries it
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity="zero", joint_damping=0.0)
    data = model.createData()
    q, v = spinning_state(robot, np.random.default_rng(4))
    stiffness = 1000.0  # [N/m], the paper's K_s; no damping
    start = robot.gripper_positions(q)
    offsets = np.array([[0.002, -0.001, 0.003], [0.0, 0.0, 0.0], [-0.001, 0.002, -0.002]])
    anchors = {k: start[k] + offsets[k] for k in attached}  # springs start stretched
    tau = np.zeros(model.nv)

    def accel(q, v):
        positions, velocities = dyn.gripper_kinematics(q, v)
        forces = np.zeros((4, 3))
        for k, anchor in anchors.items():
            forces[k] = spring_damper_force(positions[k], velocities[k], anchor, stiffness, 0.0)
        return dyn.acceleration(q, v, tau, forces)

    duration = 2.0  # [s]
    e0 = mechanical_energy(model, data, q, v, anchors, stiffness, dyn)
    worst = 0.0
    spring_energy = 0.0
    for n in range(1, int(round(duration / dt)) + 1):
        q, v = rk4_step(model, q, v, accel, dt)
        if n % 10:
            continue  # the drift is secular: every 10th step is enough to see it
        energy = mechanical_energy(model, data, q, v, anchors, stiffness, dyn)
        worst = max(worst, abs(energy - e0))
        spring_energy = max(
            spring_energy, energy - mechanical_energy(model, data, q, v, {}, stiffness, dyn)
        )
    assert worst / e0 < 1e-6, f"energy drift {worst / e0:.2e} relative over {duration} s"
    if anchors:
        assert spring_energy > 0.1 * e0  # the springs did exchange energy


# --- integrator order --------------------------------------------------------------------

ORDER_HORIZON = 0.2  # [s]
ORDER_STEPS = (20, 40, 80)
REFERENCE_STEPS = 1600


def observed_orders(robot, step, reference_step=rk4_step) -> list[float]:
    """log2 of the error ratio when dt halves, against a very small step reference."""
    model = robot.model
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity="zero")
    accel = free_accel(dyn, model.nv)
    q0, v0 = spinning_state(robot, np.random.default_rng(0))

    def run(stepper, n):
        q, v = q0.copy(), v0.copy()
        for _ in range(n):
            q, v = stepper(model, q, v, accel, ORDER_HORIZON / n)
        return q, v

    q_ref, v_ref = run(reference_step, REFERENCE_STEPS)
    errors = []
    for n in ORDER_STEPS:
        q, v = run(step, n)
        errors.append(np.linalg.norm(np.concatenate((pin.difference(model, q_ref, q), v - v_ref))))
    return [float(np.log2(a / b)) for a, b in zip(errors[:-1], errors[1:], strict=True)]


def test_rk4_is_fourth_order(robot):
    orders = observed_orders(robot, rk4_step)
    assert min(orders) > 3.5, f"RK4 observed orders {orders}"


def test_euler_is_first_order(robot):
    orders = observed_orders(robot, euler_step)
    assert all(0.8 < order < 1.3 for order in orders), f"Euler observed orders {orders}"


def test_rk4_with_left_composition_dexpinv_is_only_second_order(robot, monkeypatch):
    """The order test detects the wrong sign of the dexp^-1 series' first bracket."""
    right = dynamics._dexpinv

    def flipped(model, u, w):
        out = right(model, u, w)
        out[:6] -= pin.Motion(u[:6]).cross(pin.Motion(w[:6])).vector  # +1/2 -> -1/2
        return out

    monkeypatch.setattr(dynamics, "_dexpinv", flipped)
    orders = observed_orders(robot, rk4_step)
    assert max(orders) < 2.5, f"RK4 with the flipped series: observed orders {orders}"


def test_dexpinv_matches_jlog6(robot):
    """u' for q0 exp(u(t)) with body velocity w is Jlog6(exp(u)) w; the series is O(|u|^4)."""
    model = robot.model
    direction = np.array([0.3, -0.5, 0.2, 0.7, -0.4, 0.5])
    w = np.concatenate(([0.4, 1.0, -0.6, 0.9, 0.2, -0.8], np.linspace(-1.0, 1.0, 12)))
    errors = []
    for scale in (0.2, 0.1):
        u = np.concatenate((scale * direction, np.full(12, 0.3)))
        exact = pin.Jlog6(pin.exp6(u[:6])) @ w[:6]
        out = dynamics._dexpinv(model, u, w)
        np.testing.assert_array_equal(out[6:], w[6:])  # Euclidean joints
        errors.append(np.linalg.norm(out[:6] - exact))
    assert errors[0] < 1e-4 * np.linalg.norm(w[:6])
    assert errors[0] / errors[1] > 12.0, f"dexp^-1 series errors {errors} are not O(|u|^4)"


# --- gravity -----------------------------------------------------------------------------


def test_gravity_presets():
    np.testing.assert_array_equal(gravity_vector("paper"), [0.0, 0.0, -9.81e-4])
    np.testing.assert_array_equal(gravity_vector("earth"), EARTH_G)
    np.testing.assert_array_equal(gravity_vector("zero"), np.zeros(3))
    np.testing.assert_array_equal(gravity_vector((0.0, 0.1, -2.0)), [0.0, 0.1, -2.0])
    for name, vector in GRAVITY_PRESETS.items():
        g = gravity_vector(name)
        assert g.shape == (3,) and np.all(np.isfinite(g)), name
        np.testing.assert_array_equal(g, vector)


@pytest.mark.parametrize(
    "bad",
    ["jupiter", "", (0.0, 0.0, np.nan), (0.0, np.inf, 0.0), (0.0, -9.8), "Paper", [[0, 0, 1]]],
)
def test_bad_gravity_raises(robot, bad):
    with pytest.raises(ConfigurationError, match="gravity"):
        gravity_vector(bad)
    with pytest.raises(ConfigurationError, match="gravity"):
        FloatingDynamics(robot.model, robot.gripper_frame_ids, gravity=bad)


def test_free_fall_com_acceleration_is_g(robot):
    model = robot.model
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity="earth")
    data = model.createData()
    rng = np.random.default_rng(8)
    for case in range(5):
        q = random_configuration(model, rng)
        v = rng.normal(scale=0.5, size=model.nv)
        positions, _ = dyn.gripper_kinematics(q, v)
        a = dyn.acceleration(q, v, np.zeros(model.nv), NO_FORCES)
        pin.centerOfMass(model, data, q, v, a)  # fills data.acom by kinematics
        com_acceleration = data.acom[0]
        np.testing.assert_allclose(
            com_acceleration, EARTH_G, rtol=0, atol=1e-9, err_msg=f"case {case}"
        )


# --- joint damping and armature -------------------------------------------------------


def test_joint_damping_dissipates_power_b_phidot_squared(robot):
    """With zero gravity, torques and forces, dT/dt = -b |phidot|^2 (the free flyer undamped).

    The rate of the kinetic energy (from CRBA's mass matrix) is a central difference
    of RK4 steps; its error is O(h^2), far below the dissipated power.
    """
    model = robot.model
    b = 0.01  # [N m s/rad]
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity="zero", joint_damping=b)
    assert dyn.damped and np.all(dyn.damping[:6] == 0.0) and np.all(dyn.damping[6:] == b)
    data = model.createData()
    accel = free_accel(dyn, model.nv)
    q, v = spinning_state(robot, np.random.default_rng(5))

    def kinetic(q, v):
        return 0.5 * v @ mass_matrix(model, data, q) @ v

    h = 1e-5
    qf, vf = rk4_step(model, q, v, accel, h)
    qb, vb = rk4_step(model, q, -v, lambda q_, v_: accel(q_, -v_), h)  # time reversed
    rate = (kinetic(qf, vf) - kinetic(qb, -vb)) / (2 * h)
    dissipated = -b * np.sum(v[6:] ** 2)
    assert rate == pytest.approx(dissipated, rel=1e-5)
    # undamped, the same state keeps its energy: the rate above is the damping's
    undamped = FloatingDynamics(model, robot.gripper_frame_ids, gravity="zero", joint_damping=0.0)
    still = free_accel(undamped, model.nv)
    qf, vf = rk4_step(model, q, v, still, h)
    qb, vb = rk4_step(model, q, -v, lambda q_, v_: still(q_, -v_), h)
    assert abs((kinetic(qf, vf) - kinetic(qb, -vb)) / (2 * h)) < 1e-6 * abs(dissipated)


def test_armature_adds_rotor_inertia_to_the_mass_matrix_diagonal(robot):
    """H(q) + diag(armature) a + c = tau, with H from CRBA of the model *without* armature."""
    model = robot.model
    rotor = 2e-3  # [kg m^2]
    dyn = FloatingDynamics(
        model, robot.gripper_frame_ids, gravity="zero", joint_damping=0.0, armature=rotor
    )
    reference = pin.Model(model)
    reference.gravity = pin.Motion(np.zeros(6))
    reference.armature = np.zeros(model.nv)
    data = reference.createData()
    rng = np.random.default_rng(6)
    for case in range(4):
        q = random_configuration(model, rng)
        v = rng.normal(scale=0.5, size=model.nv)
        tau = np.zeros(model.nv)
        tau[6:] = rng.normal(scale=0.2, size=model.nv - 6)
        dyn.update(q, v)
        a = dyn.acceleration(q, v, tau, NO_FORCES)
        h = mass_matrix(reference, data, q)
        h[6:, 6:] += rotor * np.eye(model.nv - 6)
        c = pin.nonLinearEffects(reference, data, q, v)
        np.testing.assert_allclose(h @ a + c, tau, rtol=0, atol=1e-10, err_msg=f"case {case}")
        plain = FloatingDynamics(
            model, robot.gripper_frame_ids, gravity="zero", joint_damping=0.0, armature=0.0
        )
        plain.update(q, v)
        assert np.linalg.norm(plain.acceleration(q, v, tau, NO_FORCES) - a) > 1e-2 * np.linalg.norm(
            a
        )


def test_the_urdf_joint_damping_is_the_default(robot, tmp_path):
    """``<dynamics damping>`` in the URDF reaches the loop as ``joint_damping`` would."""
    from gripwalk.engine.simulation import simulate
    from gripwalk.scenario import Scenario

    source = Path(robot.urdf_path)
    ideal = "".join(
        line for line in source.read_text().splitlines(keepends=True) if "<dynamics" not in line
    )
    damped = ideal.replace('type="revolute">', 'type="revolute">\n    <dynamics damping="0.015"/>')
    assert damped.count("<dynamics damping") == 12
    for name, text in (("ideal", ideal), ("damped", damped)):
        (tmp_path / f"{name}.urdf").write_text(text)
        (tmp_path / f"{name}.legs.toml").write_text(source.with_name("legs.toml").read_text())
    base = Scenario.paper_comparison_2(period=2.0).replace(cycles=1, dt=1e-3)
    from_urdf = simulate(base.replace(urdf=str(tmp_path / "damped.urdf")), backend="python")
    given = simulate(
        base.replace(urdf=str(tmp_path / "ideal.urdf"), joint_damping=0.015), backend="python"
    )
    plain = simulate(base.replace(urdf=str(tmp_path / "ideal.urdf")), backend="python")
    np.testing.assert_allclose(from_urdf.gripper_force, given.gripper_force, rtol=0, atol=1e-12)
    assert np.abs(plain.gripper_force - given.gripper_force).max() > 1e-3
    # joint_damping replaces the URDF's: 0 undoes it
    undone = simulate(
        base.replace(urdf=str(tmp_path / "damped.urdf"), joint_damping=0.0), backend="python"
    )
    np.testing.assert_allclose(undone.gripper_force, plain.gripper_force, rtol=0, atol=1e-12)
