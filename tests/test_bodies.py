"""Bodies that touch the rock (gripwalk.world.bodies): the sampling of the collision
geometry, and the contact law against first principles.

- a block resting on the terrain under Earth gravity: the contact carries m g, the
  block sinks less than 1 mm and does not drift;
- on a slope: below the friction angle (atan mu) it stays, above it slides with
  Newton's acceleration g (sin a - mu cos a);
- the whole robot collapsing onto the rock: Pinocchio's centroidal momentum changes by
  the logged gripper and body forces plus the weight (momentum balance), and no part
  ends below the rock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
import pytest

import gripwalk as gw
from gripwalk.engine.assembly import make_terrain
from gripwalk.errors import ConfigurationError, GripwalkWarning
from gripwalk.world.bodies import BodyContact, BodyTouch, contact_spheres, robot_spheres
from gripwalk.world.contact import ContactModel, ground_force
from gripwalk.world.terrain import Terrain

G = 9.80665
SIZE, MASS = (0.1, 0.08, 0.04), 1.5


def block(size=SIZE, mass=MASS, gravity=(0.0, 0.0, -G)):
    """A free-flying box: its model and collision geometry."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(joint, pin.Inertia.FromBox(mass, *size), pin.SE3.Identity())
    model.gravity = pin.Motion(np.concatenate((gravity, np.zeros(3))))
    geometry = pin.GeometryModel()
    geometry.addGeometryObject(
        pin.GeometryObject("block", joint, pin.SE3.Identity(), coal.Box(*size))
    )
    return model, geometry


def plane(slope_deg: float = 0.0) -> Terrain:
    """A plane rising along x at ``slope_deg`` (a bicubic spline of a plane is exact)."""
    xs = ys = np.linspace(-1.0, 1.0, 21)
    return Terrain(xs, ys, math.tan(math.radians(slope_deg)) * xs[:, None] + 0.0 * ys)


def settle(slope_deg: float, seconds: float, law: BodyContact | None = None, dt=2e-4):
    """Put the block on the plane (its face parallel to it, 0.2 mm above), integrate by
    semi-implicit Euler; the positions (n, 3) and the last step's total contact force."""
    model, geometry = block()
    law = BodyContact() if law is None else law
    touch = BodyTouch(law, contact_spheres(model, geometry), plane(slope_deg))
    data = model.createData()
    a = math.radians(slope_deg)
    q = pin.neutral(model)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, -a, 0.0)).coeffs()
    q[2] = (SIZE[2] / 2 + 2e-4) / math.cos(a)
    v = np.zeros(model.nv)
    positions = []
    for _ in range(round(seconds / dt)):
        pin.computeJointJacobians(model, data, q)
        force = touch.generalised(model, data, v)
        acceleration = pin.aba(model, data, q, v, np.zeros(model.nv) if force is None else force)
        touch.commit(touch.touching, touch.new_anchors)
        v = v + acceleration * dt
        q = pin.integrate(model, q, v * dt)
        positions.append(q[:3].copy())
    return np.array(positions), touch


def test_a_block_at_rest_carries_its_weight_sinks_under_a_millimetre_and_stays():
    positions, touch = settle(0.0, 2.0)
    assert touch.total == pytest.approx([0.0, 0.0, MASS * G], abs=0.01 * MASS * G)
    assert 0.0 < touch.deepest < 1e-3  # measured 0.03 mm
    rest = positions[positions.shape[0] // 4 :]  # after the landing's first 0.5 s
    assert np.ptp(rest, axis=0).max() < 1e-5  # no drift, no creep
    assert positions[-1, 2] == pytest.approx(SIZE[2] / 2 - touch.deepest, abs=2e-5)


@pytest.mark.parametrize("slope", [20.0, 35.0])
def test_below_the_friction_angle_a_block_on_a_slope_stays(slope):
    """mu = 0.8: the friction angle is atan 0.8 = 38.7 degrees."""
    assert slope < math.degrees(math.atan(BodyContact().body_friction))
    positions, _ = settle(slope, 1.5)
    moved = np.linalg.norm(positions[-1] - positions[len(positions) // 3])
    assert moved < 2e-5  # sticks: the stick spring's deflection only, no creep


@pytest.mark.parametrize(("slope", "friction"), [(45.0, 0.8), (60.0, 0.8), (10.0, 0.0)])
def test_above_the_friction_angle_a_block_slides_as_newton_says(slope, friction):
    """Sliding: the acceleration down the slope is g (sin a - mu cos a); frictionless
    blocks slide at any slope."""
    law = BodyContact(body_friction=friction)
    positions, touch = settle(slope, 0.4, law)
    a = math.radians(slope)
    expected = G * (math.sin(a) - friction * math.cos(a))
    # the distance down the slope after the landing (0.1 s), fitted by s0 + v0 t + a t^2 / 2
    down = np.array([-math.cos(a), 0.0, -math.sin(a)])
    t = np.arange(positions.shape[0]) * 2e-4
    late = t > 0.1
    fitted = np.polyfit(t[late], positions[late] @ down, 2)[0] * 2.0
    assert fitted == pytest.approx(expected, rel=0.03)
    assert touch.touching.any()  # still on the slope, sliding


def test_the_samples_of_each_shape():
    model, _ = block()
    geometry = pin.GeometryModel()
    shapes = {
        "ball": coal.Sphere(0.02),
        "capsule": coal.Capsule(0.01, 0.06),  # radius, length
        "cylinder": coal.Cylinder(0.01, 0.06),
        "box": coal.Box(0.1, 0.2, 0.3),
    }
    for name, shape in shapes.items():
        geometry.addGeometryObject(pin.GeometryObject(name, 1, pin.SE3.Identity(), shape))
    spheres = contact_spheres(model, geometry)
    by = {name: spheres.bodies == i for i, name in enumerate(spheres.names)}
    assert spheres.radii[by["ball"]].tolist() == [0.02]
    capsule = spheres.centers[by["capsule"]]
    # along z, from end to end, at most a radius apart
    assert capsule[:, 2].min() == pytest.approx(-0.03) and capsule[:, 2].max() == pytest.approx(
        0.03
    )
    assert np.diff(capsule[:, 2]).max() <= 0.01 + 1e-12
    cylinder = spheres.centers[by["cylinder"]]
    # the inscribed capsule: its end spheres touch the cylinder's flat ends
    assert cylinder[:, 2].max() + 0.01 == pytest.approx(0.03)
    box = spheres.centers[by["box"]]
    assert len(box) == 26 and np.all(spheres.radii[by["box"]] == 0.0)
    assert np.abs(box).max(axis=0) == pytest.approx([0.05, 0.1, 0.15])


def test_the_paper_robot_leaves_its_grippers_to_the_gripper_model(robot):
    spheres = robot_spheres(robot)
    assert not any(name.startswith("gripper") for name in spheres.names)
    assert "base_0" in spheres.names and len(spheres.names) == 13
    # at the stance, no sphere is within its radius of the ground (nothing touches)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.stance().q)
    centers = spheres.world(data)
    assert (centers[:, 2] - spheres.radii).min() > 0.0
    # every sphere of a gripper's own link keeps the gripper's radius clear of its tip
    pin.framesForwardKinematics(robot.model, data, robot.stance().q)
    for frame in robot.gripper_frame_ids:
        tip = data.oMf[frame].translation
        gap = np.linalg.norm(centers - tip, axis=1) - spheres.radii
        assert gap.min() >= 0.012 - 1e-12


def test_a_robot_of_meshes_touches_by_their_vertices():
    """Solo12 (example-robot-data) has only meshes: its contact points are their
    vertices (at most MAX_MESH_POINTS a mesh, read through coal), its feet (in the lower
    legs' meshes) are left to the gripper model, and nothing touches at its stance."""
    from gripwalk.engine.assembly import make_robot
    from gripwalk.world.bodies import FOOT_CLEARANCE, MAX_MESH_POINTS

    robot = make_robot(gw.Scenario(robot="solo12"))
    spheres = robot_spheres(robot)
    assert len(spheres.names) == 13 and np.all(spheres.radii == 0.0)
    assert np.bincount(spheres.bodies).max() <= MAX_MESH_POINTS
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.stance().q)
    points = spheres.world(data)
    assert points[:, 2].min() > 0.0
    for frame in robot.gripper_frame_ids:
        gap = np.linalg.norm(points - data.oMf[frame].translation, axis=1)
        assert gap.min() >= FOOT_CLEARANCE - 1e-12


def test_bad_body_contact_parameters_name_themselves():
    with pytest.raises(ConfigurationError, match="body_stiffness"):
        BodyContact(body_stiffness=0.0)
    with pytest.raises(ConfigurationError, match="body_friction"):
        gw.Scenario(body_friction=-0.1)
    with pytest.raises(ConfigurationError, match="body_contact"):
        gw.Scenario(body_contact="yes")


# --- the whole robot --------------------------------------------------------------
#: Limp joints and grips that let go at once under Earth gravity: the robot collapses
#: onto its base and links.
COLLAPSE = (
    gw.Scenario.paper_comparison_1(
        cycles=1,
        period=1.0,
        gravity="earth",
        kp=0.3,
        kd=0.01,
        body_contact=True,
        settle_time=0.0,
        log_interval=0.0,
    )
    .with_gripper("spine")
    .replace(holding_force=0.5, pull_off=0.5, shear=0.5)
)


@pytest.fixture(scope="module")
def collapsed():
    with pytest.warns(GripwalkWarning, match="sagging"):
        return gw.simulate(COLLAPSE, backend="python")


def test_a_collapsing_robot_lands_on_the_rock(collapsed):
    s = collapsed.summary()
    assert s["floating"] and s["body_contacts"] > 0
    assert s["max_depth_part"] == "base_0"
    assert s["max_depth"] < 0.005  # the landing at Earth gravity: measured 2.4 mm
    assert collapsed.q[-1, 2] > SIZE[2] / 2 - 0.01  # on the rock, not through it
    kinds = {e.detail.split()[0] for e in collapsed.events if e.kind == "body_contact"}
    assert "base_0" in kinds
    # at rest at the end, the rock (grippers and bodies) carries the weight
    robot = gw.load_robot()
    late = collapsed.time > collapsed.time[-1] - 0.2
    lift = (collapsed.body_force[late, 2] + collapsed.gripper_force[late, :, 2].sum(axis=1)).mean()
    assert lift == pytest.approx(robot.mass * G, rel=0.02)
    assert collapsed.body_force[late, 2].mean() > 0.3 * robot.mass * G  # the bodies carry it


def _touch_starts(result, robot, terrain) -> tuple[list, np.ndarray]:
    """The (step, body) at which each body starts touching the rock, from a run's
    states logged at every step: at each step's state, Pinocchio's forward kinematics
    put the contact spheres in the world, and a body touches where one of its spheres
    is below the tangent plane (d = r - (c_z - h) n_z > 0); also which bodies touch
    at the last step."""
    model, data = robot.model, robot.model.createData()
    spheres = robot_spheres(robot)
    steps = result.summary()["steps"]
    assert result.time[steps - 1] == pytest.approx((steps - 1) * COLLAPSE.dt)
    joints = np.unique(spheres.joints).tolist()
    rotations = np.empty((steps, len(joints), 3, 3))
    origins = np.empty((steps, len(joints), 3))
    for k in range(steps):  # row k: the state before step k
        pin.forwardKinematics(model, data, result.q[k])
        for j, joint in enumerate(joints):
            rotations[k, j], origins[k, j] = data.oMi[joint].rotation, data.oMi[joint].translation
    which = np.searchsorted(joints, spheres.joints)
    centres = np.einsum("knij,nj->kni", rotations[:, which], spheres.centers) + origins[:, which]
    x, y = centres[..., 0].ravel(), centres[..., 1].ravel()
    height = terrain.height(x, y).reshape(steps, -1)
    normal_z = terrain.normal(x, y)[:, 2].reshape(steps, -1)
    inside = spheres.radii - (centres[..., 2] - height) * normal_z > 0.0
    touching = np.zeros((steps + 1, len(spheres.names)), dtype=bool)  # row 0: before
    for body in range(len(spheres.names)):
        touching[1:, body] = inside[:, spheres.bodies == body].any(axis=1)
    starts = touching[1:] & ~touching[:-1]
    found = [(int(k), spheres.names[b]) for k, b in zip(*np.nonzero(starts), strict=True)]
    return found, touching[-1]


@pytest.mark.parametrize("segments", ["the plan's", "one step each"])
def test_each_body_contact_event_is_a_body_starting_to_touch(collapsed, robot, segments):
    """The "body_contact" events are the steps at which a body starts touching the
    rock (:func:`_touch_starts`, from the logged states), however the loop cuts the
    run into segments: at the plan's lift-offs and touch-downs and the end of a plan
    block (step 4096), or, with a callback at every step, one step each (natively):
    a body resting on the rock across a cut starts no new contact, and one that left
    it during a segment and touches again at the next one's first step does."""
    if segments == "one step each":
        with pytest.warns(GripwalkWarning, match="sagging"):
            result = gw.simulate(
                COLLAPSE,
                robot,
                backend="native",
                callback=lambda *_: None,
                callback_interval=COLLAPSE.dt,
            )
    else:
        result = collapsed
        assert result.summary()["steps"] > 4096  # the run crosses a plan block's end
    expected, last = _touch_starts(result, robot, make_terrain(COLLAPSE))
    events = [
        (round(e.time / COLLAPSE.dt), e.detail.split()[0])
        for e in result.events
        if e.kind == "body_contact"
    ]
    assert len(expected) > 5 and last[robot_spheres(robot).names.index("base_0")]  # it rests
    assert events == expected


def test_body_forces_balance_the_momentum_of_the_whole_robot(collapsed):
    """Newton for the whole robot at each step: the rate of Pinocchio's centroidal
    momentum (computeCentroidalMomentumTimeVariation, at the step's state and its
    acceleration (v[k+1] - v[k]) / dt) is the logged gripper forces, body forces and
    the weight. The joints' torques, damping and rotor inertia are internal."""
    robot = gw.load_robot()
    model, data = robot.model, robot.model.createData()
    weight = robot.mass * np.asarray(collapsed.scenario["gravity"])
    dt = COLLAPSE.dt
    q, v = collapsed.q, collapsed.v
    errors, scale = [], 0.0
    for k in range(0, q.shape[0] - 2, 7):
        a = (v[k + 1] - v[k]) / dt
        pin.computeCentroidalMomentumTimeVariation(model, data, q[k], v[k], a)
        external = collapsed.gripper_force[k].sum(axis=0) + collapsed.body_force[k] + weight
        errors.append(np.abs(data.dhg.linear - external).max())
        scale = max(scale, np.abs(collapsed.body_force[k]).max())
    assert scale > 10.0  # the bodies were hit hard
    assert max(errors) < 1e-8 * scale


# --- any gravity --------------------------------------------------------------------
@pytest.mark.parametrize(
    ("gravity", "kp"),
    [("earth", 10.0), ("mars", 3.0), ("moon", 3.0), ("ceres", 3.0), ("paper", 3.0)],
)
def test_the_spine_gripper_walks_under_any_gravity_without_sinking(robot, gravity, kp):
    """The crawl on the 'spine' envelope with the physical ground and body contact:
    every grip holds, the goal is reached, no part of the robot goes more than 1 mm
    below the rock, the base stays above it. Under Earth gravity the paper's kp = 3 N
    m/rad cannot lift the robot (a warning says so, tested in test_simulation); 10
    does."""
    scenario = gw.Scenario.paper_comparison_1(cycles=1, body_contact=True, kp=kp)
    result = gw.simulate(scenario.with_gripper("spine").replace(gravity=gravity), robot)
    s = result.summary()
    assert not any(s["detached"]) and not any(s["missed"]) and not s["floating"]
    assert s["goal_reached"]
    assert 0.0 < s["max_depth"] < 1e-3, s["max_depth_part"]  # measured 0.04 to 0.17 mm
    terrain = make_terrain(scenario)
    base = result.base_position
    assert (base[:, 2] - terrain.height(base[:, 0], base[:, 1])).min() > 0.05
    assert s["body_contacts"] == 0  # it walks on its grippers alone


# --- the whole robot lying on a slope: the grippers' friction on the rock -------------
def slope_run(slope_deg: float, mu: float, backend: str, seconds: float, scenario_only=False):
    """The paper robot, limp (kp = kd = 0) with grips that let go at once, dropped on a
    plane tilted by ``slope_deg`` under Earth gravity, with friction ``mu`` on its
    bodies and its free grippers alike: the base's distance down the slope over time."""
    scenario = (
        gw.Scenario.paper_comparison_1(
            cycles=1,
            period=seconds,
            gravity="earth",
            kp=0.0,
            kd=0.0,
            settle_time=0.0,
            terrain_roughness=0.0,
            terrain_size=(4.0, 4.0),
            terrain_tilt=(0.0, slope_deg),
            body_friction=mu,
            ground_friction=mu,
            log_interval=0.0,
        )
        .with_gripper("spine")
        .replace(holding_force=0.5, pull_off=0.5, shear=0.5)
    )
    if scenario_only:
        return scenario
    result = gw.simulate(scenario, backend=backend)
    return result, result.time, result.q[:, :3] @ _down(scenario)


@dataclass(frozen=True)
class SofterPush(ContactModel):
    """A ground's push of one's own (half the stiffness): ContactModel's forces add the
    rock's friction to it."""

    def free_force(self, position_world, velocity_world, height, normal_world):
        stiffness, damping = self.ground_gains()
        return ground_force(
            position_world, velocity_world, height, normal_world, stiffness / 2, damping
        )


@pytest.mark.filterwarnings("ignore:kp = kd = 0")  # limp joints, on purpose
def test_a_push_of_ones_own_keeps_the_rocks_friction(kernel):
    """A gripper model whose free_force is its own (ContactModel's forces around it):
    the free grippers keep their stick anchors, and the robot stays at 35 deg (without
    them the friction is a clipped damper and it creeps); the Python loop agrees."""
    scenario = slope_run(35.0, 0.8, "native", 2.0, scenario_only=True)
    gripper = SofterPush(**{f: getattr(scenario, f) for f in _gripper_fields()})
    result = gw.simulate(scenario, gripper=gripper, backend="native")
    t = result.time
    x = result.q[:, :3] @ _down(scenario)
    assert np.ptp(x[t > t[-1] - 0.5]) < 1e-3
    short = scenario.replace(period=0.6)
    python, native = (gw.simulate(short, gripper=gripper, backend=b) for b in ("python", "native"))
    assert native.backend == "native"
    np.testing.assert_allclose(native.q, python.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(native.gripper_force, python.gripper_force, rtol=0, atol=1e-7)


def _gripper_fields() -> list[str]:
    import dataclasses

    return [f.name for f in dataclasses.fields(ContactModel)]


def _down(scenario) -> np.ndarray:
    g = np.asarray(scenario.gravity_terrain)
    return g * [1.0, 1.0, 0.0] / np.hypot(g[0], g[1])  # down the slope, in the plane


@pytest.mark.filterwarnings("ignore:kp = kd = 0")  # limp joints, on purpose
@pytest.mark.parametrize(
    ("slope", "mu", "backend"),
    [
        (35.0, 0.8, "native"),  # below the friction angle, atan 0.8 = 38.7 deg: it stays
        (45.0, 0.8, "native"),
        (30.0, 0.3, "native"),
        (45.0, 0.8, "python"),
    ],
)
def test_a_limp_robot_on_a_slope_obeys_coulomb(slope, mu, backend):
    """Lying on its belly and feet, the robot sticks below the friction angle and slides
    at g (sin a - mu cos a) above it, within 2 %: the free grippers feel the bodies'
    friction (without it they slide on the rock and drag the robot: 1.99 m/s^2 at
    45 deg, 2.64 at 30 deg with mu = 0.3, and 0.25 m/s at 35 deg)."""
    a = math.radians(slope)
    expected = G * (math.sin(a) - mu * math.cos(a))
    seconds = 1.2 if backend == "python" else 2.0
    result, t, x = slope_run(slope, mu, backend, seconds)
    feet = result.gripper_force[t > 0.6][:, :, 2].sum(axis=1)
    assert feet.mean() > 0.05 * result.body_force[t > 0.6, 2].mean()  # the feet bear load
    if expected <= 0.0:
        late = t > t[-1] - 0.5
        assert np.ptp(x[late]) < 1e-3  # at rest: under a millimetre in half a second
        return
    window = (t > 0.6) & (t <= seconds)
    acceleration = 2.0 * np.polyfit(t[window], x[window], 2)[0]
    assert acceleration == pytest.approx(expected, rel=0.02)
