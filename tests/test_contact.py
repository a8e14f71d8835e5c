"""Gripper contact: Eq. (2), detachment, validation, and contact forces in the dynamics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from gripwalk.errors import ConfigurationError
from gripwalk.model.dynamics import FloatingDynamics, rk4_step
from gripwalk.world.contact import (
    DETACHMENT_RULES,
    ContactModel,
    GripperState,
    ground_force,
    spring_damper_force,
)

UP = np.array([0.0, 0.0, 1.0])


# --- Eq. (2) -----------------------------------------------------------------------------

# (displacement x_e - x_c [m], velocity [m/s], K_s [N/m], D_s [N s/m], F_e by hand [N])
EQ2_CASES = {
    "brief": ((1e-3, 0.0, -2e-3), (0.0, 0.01, 0.0), 1000.0, 1.0, (-1.0, -0.01, 2.0)),
    "at rest": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1000.0, 1.0, (0.0, 0.0, 0.0)),
    "spring only": ((0.5e-3, -0.25e-3, 4e-3), (0.0, 0.0, 0.0), 200.0, 3.0, (-0.1, 0.05, -0.8)),
    "damper only": ((0.0, 0.0, 0.0), (0.02, -0.04, 0.5), 1000.0, 2.0, (-0.04, 0.08, -1.0)),
    "opposing": ((0.0, 0.0, 1e-3), (0.0, 0.0, -0.5), 1000.0, 1.0, (0.0, 0.0, -0.5)),
}


@pytest.mark.parametrize("case", EQ2_CASES)
def test_spring_damper_force_is_eq2(case):
    displacement, velocity, stiffness, damping, expected = EQ2_CASES[case]
    anchor = np.array([0.12, -0.07, 0.013])  # x_c [m]; only the displacement matters
    position = anchor + np.array(displacement)
    force = spring_damper_force(position, np.array(velocity), anchor, stiffness, damping)
    np.testing.assert_allclose(force, expected, rtol=1e-12, atol=1e-12, err_msg=case)


def test_spring_damper_force_broadcasts_over_grippers():
    anchors = np.zeros((4, 3))
    positions = np.array([[1e-3, 0, 0], [0, 1e-3, 0], [0, 0, 1e-3], [0, 0, 0]])
    velocities = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0.1], [0.1, 0, 0]])
    forces = spring_damper_force(positions, velocities, anchors, 1000.0, 1.0)
    expected = [[-1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.1], [-0.1, 0, 0]]
    np.testing.assert_allclose(forces, expected, atol=1e-12)


# --- detachment --------------------------------------------------------------------------


#: The rules that compare |F| itself with the holding force (the envelope compares its
#: use of the ellipse with 1: tested below on its own forces).
NORM_RULES = [rule for rule in DETACHMENT_RULES if rule != "envelope"]


@pytest.mark.parametrize("rule", NORM_RULES)
def test_detachment_over_a_ramp(rule):
    """A pulling force ramping 0 -> 9.9 N by 0.1 N against the paper's 5.9 N holding force."""
    model = ContactModel(holding_force=5.9, detachment=rule)
    magnitudes = np.arange(100) / 10.0  # exact: magnitudes[59] == 5.9
    assert magnitudes[59] == 5.9
    forces = magnitudes[:, None] * -UP  # pulling the gripper off the ground, |F| exact
    over = model.breaks(forces, UP)
    assert over.shape == (100,)
    assert not over[:60].any(), f"detached at or below the holding force: {np.flatnonzero(over)}"
    assert over[60:].all()
    assert int(np.argmax(over)) == 60
    # One force at a time gives the same answers as the vectorised call.
    assert [bool(model.breaks(f, UP)) for f in forces] == over.tolist()


@pytest.mark.parametrize("rule", NORM_RULES)
def test_exactly_at_holding_force_holds(rule):
    """Strict >: a force whose norm is the holding force holds; one ulp less detaches."""
    for force in ([0.0, 0.0, -5.9], [3.0, 0.0, -4.0], [1.3, -2.2, -4.7], [-0.1, 0.2, -9.0]):
        force = np.array(force)  # all pulling (F . n < 0), so both rules apply the norm
        limit = float(np.linalg.norm(force))
        at_limit = ContactModel(holding_force=limit, detachment=rule)
        assert not at_limit.breaks(force, UP), force
        just_below = ContactModel(holding_force=float(np.nextafter(limit, 0.0)), detachment=rule)
        assert just_below.breaks(force, UP), force


def test_pulling_rule_only_detaches_when_pulling():
    normal = np.array([0.6, 0.0, 0.8])  # tilted terrain, upward unit normal
    tangent = np.array([0.0, 1.0, 0.0])
    pushing = 6.0 * normal + 2.0 * tangent  # |F| = 6.32 N > 5.9 N, F . n = 6 > 0
    pulling = -pushing  # F . n = -6 < 0
    assert np.linalg.norm(pushing) > 5.9
    assert pushing @ normal > 0 > pulling @ normal
    forces = np.array([pushing, pulling])
    normals = np.array([normal, normal])

    pull_rule = ContactModel(holding_force=5.9, detachment="pulling")
    np.testing.assert_array_equal(pull_rule.breaks(forces, normals), [False, True])
    norm_rule = ContactModel(holding_force=5.9, detachment="norm")
    np.testing.assert_array_equal(norm_rule.breaks(forces, normals), [True, True])
    # Under either rule a pulling force below the limit holds.
    small = 0.5 * pulling  # |F| = 3.16 N
    assert not pull_rule.breaks(small, normal)
    assert not norm_rule.breaks(small, normal)


def test_pulling_rule_uses_each_grippers_normal():
    """Four grippers on differently tilted ground: the same force pulls on some, not others."""
    force = np.tile([0.0, 0.0, -7.0], (4, 1))  # straight down, |F| = 7 N
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.8, 0.0, 0.6], [0.0, -0.6, -0.8]])
    model = ContactModel(holding_force=5.9, detachment="pulling")
    np.testing.assert_array_equal(model.breaks(force, normals), [True, False, True, False])


def test_gripper_states_are_distinct():
    assert {s.name for s in GripperState} == {"SWING", "ATTACHED", "DETACHED"}
    assert len({int(s) for s in GripperState}) == 3


# --- validation --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "value", "shown"),
    [
        ("stiffness", -1.0, r"-1\.0"),
        ("damping", -0.5, r"-0\.5"),
        ("holding_force", -5.9, r"-5\.9"),
        ("stiffness", float("nan"), "nan"),
        ("damping", float("inf"), "inf"),
        ("holding_force", float("-inf"), "-inf"),
        ("holding_force", "5.9", "'5.9'"),
        ("stiffness", None, "None"),
        ("stiffness", True, "True"),
    ],
)
def test_contact_model_rejects_bad_numbers(name, value, shown):
    with pytest.raises(ConfigurationError, match=rf"^{name} must be .* got {shown}$"):
        ContactModel(**{name: value})


@pytest.mark.parametrize("rule", ["Norm", "pull", "", None])
def test_contact_model_rejects_unknown_detachment_rule(rule):
    with pytest.raises(ConfigurationError, match=rf"^detachment must be .*'norm'.*got {rule!r}$"):
        ContactModel(detachment=rule)


def test_contact_model_rejects_non_bool_regrasp():
    with pytest.raises(ConfigurationError, match="^regrasp .* got 'yes'$"):
        ContactModel(regrasp="yes")


# --- the ground's push on grippers that hold nothing ------------------------------------


@pytest.mark.parametrize(
    ("z", "vz", "expected_fz"),
    [
        (0.001, 0.0, 0.0),  # above the ground: nothing
        (-0.002, 0.0, 2.0),  # 2 mm deep: K d = 1000 x 0.002
        (-0.002, -0.5, 2.5),  # sinking at 0.5 m/s adds D v = 0.5 N
        (-0.002, 1.0, 1.0),  # rising at 1 m/s: 2 - 1
        (-0.002, 3.0, 0.0),  # rising faster than the spring pushes: one-sided, never pulls
    ],
)
def test_ground_force_on_flat_ground_by_hand(z, vz, expected_fz):
    force = ground_force([0.3, -0.1, z], [0.2, 0.1, vz], 0.0, UP, 1000.0, 1.0)
    np.testing.assert_allclose(force, [0.0, 0.0, expected_fz], atol=1e-15)


def test_ground_force_on_a_slope_is_the_distance_to_the_plane_along_its_normal():
    """A plane z = 0.3 x: the depth (h - z) n_z is the Euclidean distance to the plane,
    computed here independently by projecting the point onto it."""
    slope = 0.3
    normal = np.array([-slope, 0.0, 1.0]) / np.hypot(slope, 1.0)
    point = np.array([0.2, 0.05, slope * 0.2 - 0.004])  # 4 mm below the surface, vertically
    foot = point - np.dot(point - [0.0, 0.0, 0.0], normal) * normal  # projection on the plane
    distance = np.linalg.norm(point - foot)
    velocity = np.array([0.1, -0.2, 0.05])
    force = ground_force(point, velocity, slope * point[0], normal, 800.0, 2.0)
    expected = (800.0 * distance - 2.0 * velocity @ normal) * normal
    np.testing.assert_allclose(force, expected, rtol=1e-12)
    assert np.isclose(distance, 0.004 / np.hypot(slope, 1.0))


def test_ground_force_broadcasts_and_treats_no_ground_as_above():
    positions = np.array([[0.0, 0.0, -0.001], [0.0, 0.0, 0.5], [0.0, 0.0, -0.003]])
    heights = np.array([0.0, 0.0, -np.inf])  # the last one is off the terrain
    force = ground_force(positions, np.zeros((3, 3)), heights, np.tile(UP, (3, 1)), 1000.0, 1.0)
    np.testing.assert_allclose(force, [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def test_contact_model_rejects_non_bool_ground_contact():
    with pytest.raises(ConfigurationError, match="^ground_contact .* got 1$"):
        ContactModel(ground_contact=1)


def test_contact_model_accepts_valid_numbers():
    model = ContactModel(stiffness=np.float64(500.0), damping=0, holding_force=np.int64(3))
    assert (model.stiffness, model.damping, model.holding_force) == (500.0, 0, 3)
    assert ContactModel(np.float32(1000.0), 1.0, 5.9, "pulling", True).detachment == "pulling"
    paper = ContactModel()
    assert (paper.stiffness, paper.damping, paper.holding_force) == (1000.0, 1.0, 5.9)
    assert paper.detachment == "norm" and paper.regrasp is False


# --- contact forces in the dynamics ------------------------------------------------------


# Initial base twists (body frame, [m/s] and [rad/s]); the base starts level.
BASE_TWISTS = {
    "vertical": (0.0, 0.0, 0.01, 0.0, 0.0, 0.0),
    # Breaks the stance's symmetry, so that the moments of the forces do not cancel.
    "tumbling": (0.003, -0.002, 0.01, 0.05, -0.03, 0.02),
}


@pytest.mark.parametrize("twist", BASE_TWISTS)
def test_newton_second_law_with_four_attached_grippers(robot, twist):
    """Zero gravity, all four grippers on Eq. (2) springs, the base set moving.

    The only external forces are the grippers' reactions, so at every step
    M_total a_com = sum_k F_k and dL_com/dt = sum_k (x_k - c) x F_k, with a_com and
    dL_com/dt computed by kinematics from the acceleration the dynamics returned.
    """
    model = robot.model
    mass = robot.mass
    dyn = FloatingDynamics(model, robot.gripper_frame_ids, gravity="zero")
    data = model.createData()
    contact = ContactModel()  # the paper's K_s = 1000 N/m, D_s = 1 N s/m
    kp, kd = 3.0, 0.02  # [N m/rad], [N m s/rad]
    stance = robot.stance()
    q = stance.q.copy()
    q_nominal = q[7:].copy()
    anchors = robot.gripper_positions(q)  # x_c: where the grippers are at attachment
    v = np.zeros(model.nv)
    v[:6] = BASE_TWISTS[twist]  # "vertical": 1 cm/s upwards (level base: body z is world z)

    last = {}

    def accel(q, v):
        tau = np.zeros(model.nv)
        tau[6:] = kp * (q_nominal - q[7:]) - kd * v[6:]
        positions, velocities = dyn.gripper_kinematics(q, v)
        forces = spring_damper_force(
            positions, velocities, anchors, contact.stiffness, contact.damping
        )
        a = dyn.acceleration(q, v, tau, forces)
        last.update(forces=forces, positions=positions, a=a)
        return a

    dt, steps = 5e-4, 400  # 0.2 s, over a period of the ~50 rad/s bobbing
    largest_fz = largest_torque = 0.0
    for n in range(steps):
        a = accel(q, v)
        forces, positions = last["forces"], last["positions"]
        total = forces.sum(axis=0)
        pin.centerOfMass(model, data, q, v, a)
        com, com_acceleration = data.com[0].copy(), data.acom[0].copy()
        scale = np.abs(forces).sum()
        np.testing.assert_allclose(
            total[2], mass * com_acceleration[2], rtol=0, atol=1e-8 * scale, err_msg=f"step {n}"
        )
        np.testing.assert_allclose(
            total, mass * com_acceleration, rtol=0, atol=1e-8 * scale, err_msg=f"step {n}"
        )
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
        torque = np.cross(positions - com, forces).sum(axis=0)
        lever = np.linalg.norm(positions - com, axis=1).max()
        np.testing.assert_allclose(
            data.dhg.angular, torque, rtol=0, atol=1e-8 * scale * lever, err_msg=f"step {n}"
        )
        largest_fz = max(largest_fz, abs(total[2]))
        largest_torque = max(largest_torque, np.linalg.norm(torque))
        q, v = rk4_step(model, q, v, accel, dt)
    # The springs were loaded: the base's motion reached the grippers.
    assert largest_fz > 0.05, f"total vertical force stayed at {largest_fz:.3g} N"
    if twist == "tumbling":
        assert largest_torque > 1e-3, f"total moment stayed at {largest_torque:.3g} N m"


# --- the holding envelope (detachment="envelope") ------------------------------------
SPINE = ContactModel(detachment="envelope", pull_off=2.0, shear=6.0, ground_friction=0.0)
TILTED = np.array([0.0, np.sin(0.3), np.cos(0.3)])  # a slope's upward normal


@pytest.mark.parametrize(
    ("force", "use"),
    [
        ([0.0, 0.0, -2.0], 1.0),  # pulled straight off at the pull-off limit
        ([0.0, 0.0, -1.0], 0.5),
        ([6.0, 0.0, 0.0], 1.0),  # dragged along the surface at the shear limit
        ([3.0, 0.0, 0.0], 0.5),
        ([0.0, 0.0, 100.0], 0.0),  # pressed into the rock: never breaks without F_c
        ([3.0, 0.0, -np.sqrt(3.0)], 1.0),  # on the ellipse: (3/6)^2 + (sqrt3/2)^2 = 1
        ([3.0, 4.0, 50.0], 5.0 / 6.0),  # shear 5 N while pressed in
    ],
)
def test_envelope_use_on_hand_computed_forces(force, use):
    assert SPINE.grip_use(np.array(force), UP) == pytest.approx(use, rel=1e-12)
    # the same in the frame of a tilted normal: rotate the force with the frame
    c, s = np.cos(0.3), np.sin(0.3)
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])  # z -> TILTED
    tilted = rotation @ np.array(force)
    assert rotation @ UP == pytest.approx(TILTED)
    assert SPINE.grip_use(tilted, TILTED) == pytest.approx(use, rel=1e-12, abs=1e-12)


def test_envelope_breaks_strictly_outside_and_names_the_direction():
    inside = np.array([[0.0, 0.0, -1.999], [5.999, 0.0, 0.0], [0.0, 0.0, 1e3]])
    outside = np.array([[0.0, 0.0, -2.001], [6.001, 0.0, 0.0], [3.0, 0.0, -1.8]])
    assert not SPINE.breaks(inside, UP).any()
    on_the_edge = np.array([[0.0, 0.0, -2.0], [6.0, 0.0, 0.0]])  # use exactly 1: holds
    assert not SPINE.breaks(on_the_edge, UP).any()
    assert SPINE.breaks(outside, UP).all()
    assert not SPINE.breaks(outside, UP, held=np.array([1.0, 0.0, 0.0]))[1:].any()
    assert [SPINE.use_direction(f, UP) for f in outside] == ["pull-off", "shear", "pull-off"]
    assert SPINE.use_direction(np.array([0.0, 0.0, 5.0]), UP) == "none"
    assert SPINE.describe_break(outside[0], UP).startswith("pull-off 2.001 N, shear 0.000 N")


#: An envelope whose held grippers the rock pushes, with its friction mu = 0.5.
RUBBING = ContactModel(
    detachment="envelope", pull_off=2.0, shear=6.0, ground_friction=0.5, ground_under_grip=True
)


@pytest.mark.parametrize(
    ("force", "use"),
    [
        ([3.0, 4.0, 50.0], 0.0),  # shear 5 N, pressed in with 50 N: friction holds 25 N
        ([3.0, 4.0, 4.0], 3.0 / 6.0),  # friction holds 2 N of 5: the spines 3 N
        ([6.0, 8.0, 10.0], 5.0 / 6.0),  # 10 N of shear, 5 N by friction
        ([3.0, 0.0, -np.sqrt(3.0)], 1.0),  # pulled: no push, no friction (the ellipse)
    ],
)
def test_a_grip_pressed_into_the_rock_holds_by_friction(force, use):
    """The envelope's shear is what mu C of the push C does not hold (mu = 0.5 here):
    hand-computed, and the same in a tilted frame."""
    rubbing = RUBBING
    assert rubbing.grip_use(np.array(force), UP) == pytest.approx(use, rel=1e-12, abs=1e-15)
    c, s = np.cos(0.3), np.sin(0.3)
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    tilted = rubbing.grip_use(rotation @ np.array(force), TILTED)
    assert tilted == pytest.approx(use, rel=1e-12, abs=1e-12)


def test_friction_moves_the_break_to_the_shear_plus_mu_times_the_push():
    """Pressed in with 10 N (mu = 0.5): a shear of 6 + 5 N is the envelope's edge; the
    grip breaks just past it, holds just inside, and the break's detail names the
    friction's share."""
    rubbing = RUBBING
    inside, outside = np.array([10.999, 0.0, 10.0]), np.array([11.001, 0.0, 10.0])
    assert not rubbing.breaks(inside, UP) and rubbing.breaks(outside, UP)
    assert rubbing.use_direction(outside, UP) == "shear"
    assert "(5.000 N of it held by friction)" in rubbing.describe_break(outside, UP)
    # the paper's rule (the sphere of |F|) takes no friction, nor an envelope whose
    # held grippers the rock does not push (Eq. 2 alone: no friction acts on them)
    assert ContactModel(ground_friction=0.5).grip_use(outside, UP) == pytest.approx(
        np.linalg.norm(outside) / 5.9
    )
    alone = dataclasses.replace(RUBBING, ground_under_grip=False)
    assert alone.grip_use(outside, UP) == pytest.approx(11.001 / 6.0)
    assert alone.grip_friction() == 0.0 and RUBBING.grip_friction() == 0.5


def test_a_compression_limit_counts_the_push():
    pressed = ContactModel(detachment="envelope", pull_off=2.0, shear=6.0, compression=10.0)
    assert pressed.grip_use(np.array([0.0, 0.0, 10.0]), UP) == pytest.approx(1.0)
    assert pressed.breaks(np.array([0.0, 0.0, 10.5]), UP)
    assert pressed.use_direction(np.array([0.0, 0.0, 10.5]), UP) == "compression"
    assert pressed.safe_radius() == 2.0 and SPINE.safe_radius() == 2.0


def test_the_papers_rule_is_the_sphere_of_the_holding_force():
    """ "norm" = the envelope F_n = F_t = F_c = 5.9 N: the same use of every force."""
    paper = ContactModel(holding_force=5.9)
    sphere = ContactModel(
        detachment="envelope", pull_off=5.9, shear=5.9, compression=5.9, ground_friction=0.0
    )
    forces = np.random.default_rng(3).normal(scale=4.0, size=(200, 3))
    normals = np.random.default_rng(4).normal(size=(200, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    np.testing.assert_allclose(
        paper.grip_use(forces, normals), sphere.grip_use(forces, normals), rtol=1e-12
    )
    np.testing.assert_array_equal(paper.breaks(forces, normals), sphere.breaks(forces, normals))
    assert paper.use_direction(forces[0], normals[0]) == "any"
    assert paper.safe_radius() == 5.9


@pytest.mark.parametrize(
    ("name", "value"), [("pull_off", 0.0), ("shear", -1.0), ("compression", float("nan"))]
)
def test_envelope_limits_must_be_positive(name, value):
    with pytest.raises(
        ConfigurationError, match=rf"^{name} must be a finite number > 0 \[N\] or None"
    ):
        ContactModel(detachment="envelope", **{name: value})


def test_the_ground_push_has_its_own_gains_or_the_grasp_springs():
    """ground_stiffness / ground_damping set the push on free grippers; None: K_s, D_s."""
    position, velocity = np.array([[0.0, 0.0, -0.001]]), np.array([[0.0, 0.0, -0.01]])
    height, normal = np.array([0.0]), UP[None]
    default = ContactModel(stiffness=1000.0, damping=1.0)
    stiff = ContactModel(stiffness=1000.0, damping=1.0, ground_stiffness=2e4, ground_damping=20.0)
    assert default.ground_gains() == (1000.0, 1.0) and stiff.ground_gains() == (2e4, 20.0)
    # 1 mm deep, sinking at 1 cm/s: K d + D v
    np.testing.assert_allclose(default.free_force(position, velocity, height, normal)[0, 2], 1.01)
    np.testing.assert_allclose(stiff.free_force(position, velocity, height, normal)[0, 2], 20.2)
    with pytest.raises(ConfigurationError, match="^ground_stiffness must be a finite number >= 0"):
        ContactModel(ground_stiffness=-1.0)


def test_gripper_presets_are_valid_parts_with_their_sources():
    from gripwalk.world.gripper_presets import GRIPPER_PRESETS, gripper_preset

    for name, (values, source) in GRIPPER_PRESETS.items():
        model = ContactModel(**gripper_preset(name))
        assert model.holding_force == values["holding_force"] and len(source) > 40, name
    # the paper's is the paper presets' rule; ClimbLab's grippers use its pulling rule
    assert gripper_preset("paper") == {"holding_force": 5.9, "detachment": "norm"}
    assert gripper_preset("hubrobo-v2.2")["holding_force"] == 3.2  # reference.md (ClimbLab)
    with pytest.raises(ConfigurationError, match="^gripper must be one of 'paper', 'climblab'"):
        gripper_preset("velcro")


def test_a_break_rule_of_ones_own_is_named_in_the_detach_detail():
    """Its own ``breaks`` without its own ``describe_break``: the event does not claim
    the built-in limit (a 1 N force is not above 5.9 N)."""
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Brittle(ContactModel):
        grip_use = ContactModel.grip_use_from_breaks

        def breaks(self, forces_world, normals_world, held=None):
            return np.ones(np.shape(forces_world)[:-1], dtype=bool)

    detail = Brittle().describe_break(np.array([0.0, 0.6, 0.8]), np.array([0.0, 0.0, 1.0]))
    assert detail == "Brittle.breaks: |F| = 1.000 N"
    assert ContactModel().describe_break(np.array([0.0, 0.0, 7.0]), np.array([0.0, 0.0, 1.0])) == (
        "|F| = 7.000 N > 5.9 N"
    )
