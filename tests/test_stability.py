"""The stability margins (gripwalk.analysis.stability) against cases computed by hand here,
and their invariances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gripwalk.analysis.stability import margin_series, support_margins
from gripwalk.errors import ConfigurationError

L, HEIGHT, MASS = 0.14, 0.11, 2.25
#: a square stance in leg order (the paper robot's legs go round: +x+y, -x+y, -x-y, +x-y)
SQUARE = [(L, L, 0.0), (-L, L, 0.0), (-L, -L, 0.0), (L, -L, 0.0)]
CENTRE = (0.0, 0.0, HEIGHT)
ALL = [True] * 4


def margins(gravity, holding=0.0, grasping=ALL, com=CENTRE, acceleration=(0, 0, 0), feet=SQUARE):
    return support_margins(
        com=com,
        grippers=feet,
        grasping=grasping,
        mass=MASS,
        gravity=gravity,
        holding_force=holding,
        acceleration=acceleration,
    )


@pytest.mark.parametrize("g", [9.81e-4, 1.62, 9.80665])
def test_a_square_stance_without_grip_is_the_distance_to_its_edge(g):
    m = margins((0.0, 0.0, -g))
    assert m.tumble == pytest.approx(L)
    # the face through the CoM and an edge: its normal makes the angle atan(h / L)
    assert m.acceleration == pytest.approx(g * L / math.hypot(L, HEIGHT))


@pytest.mark.parametrize("g", [9.81e-4, 1.62])
def test_grip_on_four_grippers(g):
    """About each edge the two far grippers, 2 L from it, hold with 5.9 N each."""
    H = 5.9
    m = margins((0.0, 0.0, -g), holding=H)
    assert m.tumble == pytest.approx(L + 2 * H * 2 * L / (MASS * g))
    lever = math.hypot(L, HEIGHT)
    assert m.acceleration == pytest.approx(2 * H * 2 * L / (MASS * lever) + g * L / lever)


@pytest.mark.parametrize("g", [9.81e-4, 1.62])
def test_grip_on_three_grippers_the_diagonal_is_the_weakest(g):
    """Grippers 1, 2, 3 hold: the edge 3-1 is the diagonal under the CoM (no moment of
    the weight about it); gripper 2 resists from sqrt(2) L away."""
    H = 5.9
    m = margins((0.0, 0.0, -g), holding=H, grasping=[True, True, True, False])
    # tumbling: sqrt(2) L H against the side edges' m g L + 2 L H
    assert m.tumble == pytest.approx(math.sqrt(2) * L * H / (MASS * g))
    # the face through the CoM and the diagonal is vertical: gravity has no part along
    # its normal, and the grip holds an acceleration of sqrt(2) L H / (m h); a side
    # edge's face holds 2 L H / (m |r|) plus gravity's g L / |r|
    lever = math.hypot(L, HEIGHT)
    diagonal = math.sqrt(2) * L * H / (MASS * HEIGHT)
    side = 2 * L * H / (MASS * lever) + g * L / lever
    assert m.acceleration == pytest.approx(min(diagonal, side))
    assert m.edge == ((3, 1) if diagonal < side else (1, 2))  # 1-2 and 2-3 tie: the first


@pytest.mark.parametrize("g", [9.81e-4, 1.62])
def test_a_sideways_acceleration_tips_the_robot_where_the_hand_says(g):
    """Accelerating along +x, the inertial force m (-a) tips the robot over the edge
    x = -L: the margin is (g L - a h) / |g - a| and changes sign at a = g L / h."""
    tip = g * L / HEIGHT
    for a in (0.5 * tip, 0.99 * tip, 1.01 * tip, 2.0 * tip):
        m = margins((0.0, 0.0, -g), acceleration=(a, 0.0, 0.0))
        assert m.edge == (2, 3)
        assert m.tumble == pytest.approx((g * L - a * HEIGHT) / math.hypot(a, g))
        assert (m.acceleration > 0) == (a < tip) and (m.tumble > 0) == (a < tip)
        lever = math.hypot(L, HEIGHT)
        assert m.acceleration == pytest.approx((g * L - a * HEIGHT) / lever)


def test_a_com_outside_the_polygon_is_negative():
    m = margins((0.0, 0.0, -1.62), com=(2 * L, 0.0, HEIGHT))
    assert m.tumble == pytest.approx(-L) and m.edge == (4, 1)
    assert m.acceleration < 0


def test_two_grippers_tumble_about_their_line_and_fewer_freely():
    # grippers 1 and 3 on the diagonal, the CoM 1 cm beside it
    m = margins(
        (0.0, 0.0, -1.62),
        holding=5.9,
        grasping=[True, False, True, False],
        com=(0.01, -0.01, HEIGHT),
    )
    assert m.tumble == pytest.approx(-0.01 * math.sqrt(2))
    assert m.acceleration < 0 and set(m.edge) == {1, 3}
    for grasping in ([True, False, False, False], [False] * 4):
        m = margins((0.0, 0.0, -1.62), holding=5.9, grasping=grasping)
        assert m.tumble == -math.inf and m.acceleration == -math.inf and m.edge == (0, 0)


def test_in_microgravity_the_tumble_margin_is_huge_and_the_acceleration_margin_is_not():
    m = margins((0.0, 0.0, -9.81e-4), holding=5.9)
    assert m.tumble > 100.0  # metres: the limitation the module doc states
    assert 1.0 < m.acceleration < 100.0  # m/s^2


def _rotation_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


@pytest.mark.parametrize("seed", range(6))
def test_the_margins_do_not_depend_on_the_frame_nor_the_numbering(seed):
    rng = np.random.default_rng(seed)
    feet = np.array(SQUARE) + rng.normal(scale=[0.02, 0.02, 0.01], size=(4, 3))
    com = np.array(CENTRE) + rng.normal(scale=0.02, size=3)
    gravity = np.array([0.3, -0.2, -1.62]) * rng.uniform(0.5, 2.0)
    acceleration = rng.normal(scale=0.2, size=3)
    holding = rng.uniform(1.0, 6.0, size=4)
    grasping = [True, True, True, bool(seed % 2)]
    base = margins(gravity, holding, grasping, com, acceleration, feet)
    # the world's origin
    shift = rng.normal(size=3)
    moved = margins(gravity, holding, grasping, com + shift, acceleration, feet + shift)
    assert (moved.tumble, moved.acceleration) == pytest.approx((base.tumble, base.acceleration))
    # a rotation about the gravity axis
    rotation = _rotation_about(gravity, rng.uniform(0, 2 * math.pi))
    turned = margins(
        gravity, holding, grasping, rotation @ com, rotation @ acceleration, feet @ rotation.T
    )
    assert (turned.tumble, turned.acceleration) == pytest.approx((base.tumble, base.acceleration))
    assert turned.edge == base.edge
    # the leg numbering's starting point
    s = int(rng.integers(1, 4))
    rolled = margins(
        gravity,
        np.roll(holding, s),
        np.roll(grasping, s),
        com,
        acceleration,
        np.roll(feet, s, axis=0),
    )
    assert (rolled.tumble, rolled.acceleration) == pytest.approx((base.tumble, base.acceleration))
    assert {(g - 1 - s) % 4 for g in rolled.edge} == {g - 1 for g in base.edge}


def test_the_series_is_the_function_stance_by_stance():
    rng = np.random.default_rng(7)
    n = 20
    feet = np.array(SQUARE)[None] + rng.normal(scale=0.01, size=(n, 4, 3))
    com = np.array(CENTRE) + rng.normal(scale=0.03, size=(n, 3))
    grasping = rng.uniform(size=(n, 4)) > 0.3
    acceleration = rng.normal(scale=0.5, size=(n, 3))
    gravity = (0.0, 0.0, -1.62)
    tumble, margin, edges = margin_series(com, feet, grasping, MASS, gravity, 5.9, acceleration)
    for i in range(n):
        m = margins(gravity, 5.9, grasping[i], com[i], acceleration[i], feet[i])
        assert (tumble[i], margin[i]) == pytest.approx((m.tumble, m.acceleration))
        assert tuple(edges[i]) == m.edge


@pytest.mark.parametrize("k", [3, 4])
def test_the_grips_of_three_or_four_grippers_are_the_masked_sum_bit_for_bit(k):
    """Up to four grasping grippers only the distances that count are computed
    (stability._grip): the same numbers, signed zeros included, as the general path
    that masks every gripper's distance from every edge (stability._grip_all)."""
    from gripwalk.analysis.stability import _grip, _grip_all, _unit

    rng = np.random.default_rng(k)
    for trial in range(60):
        samples = int(rng.integers(1, 200))
        points = rng.normal(size=(samples, k, 3)) * 10.0 ** rng.uniform(-3, 1)
        if trial % 5 == 0:
            points[:, 1] = points[:, 0]  # a degenerate edge
        edges = _unit(np.roll(points, -1, axis=1) - points)
        holding = [rng.uniform(0.0, 10.0, k), np.full(k, 5.9), np.zeros(k)][trial % 3]
        fast, general = (
            _grip(points, points, edges, holding),
            _grip_all(points, points, edges, holding),
        )
        np.testing.assert_array_equal(fast, general)
        np.testing.assert_array_equal(np.signbit(fast), np.signbit(general))


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"mass": 0.0}, "mass"),
        ({"holding_force": -1.0}, "holding_force"),
        ({"com": (0.0, 0.0)}, "com"),
        ({"grippers": [(0, 0, 0)] * 3}, "grasping"),
        ({"gravity": (0.0, 0.0, math.nan)}, "gravity"),
    ],
)
def test_bad_input_names_the_parameter(change, words):
    arguments = {
        "com": CENTRE,
        "grippers": SQUARE,
        "grasping": ALL,
        "mass": MASS,
        "gravity": (0, 0, -1.62),
        "holding_force": 5.9,
    }
    with pytest.raises(ConfigurationError, match=words):
        support_margins(**{**arguments, **change})


def test_a_runs_margins_are_the_function_on_its_logged_states(robot):
    """Every logged sample of a paper run: support_margins on the logged gripper
    positions and states, the CoM and its acceleration from Pinocchio
    (centerOfMass with the step's acceleration (v[k+1] - v[k]) / dt, exact for the
    semi-implicit Euler step), the paper's 5.9 N."""
    import pinocchio as pin

    import gripwalk as gw

    scenario = gw.Scenario.paper_comparison_1(cycles=1, log_interval=0.0)
    result = gw.simulate(scenario, robot)
    model, data = robot.model, robot.model.createData()
    dt, gravity = scenario.dt, scenario.gravity
    checked = 0
    for k in range(0, len(result.time) - 1, 97):
        a = (result.v[k + 1] - result.v[k]) / dt
        pin.centerOfMass(model, data, result.q[k], result.v[k], a)
        m = support_margins(
            com=data.com[0],
            grippers=result.gripper_position[k],
            grasping=result.gripper_state[k] == 1,
            mass=robot.mass,
            gravity=gravity,
            holding_force=5.9,
            acceleration=data.acom[0],
        )
        if math.isinf(result.tumble_margin[k]):  # g - a = 0 to the last bit: weightless
            assert m.tumble > 1e12
        else:
            assert result.tumble_margin[k] == pytest.approx(m.tumble, rel=1e-7)
        assert result.acceleration_margin[k] == pytest.approx(m.acceleration, rel=1e-7)
        assert tuple(result.weakest_edge[k]) == m.edge
        checked += 1
    assert checked > 200
    s = result.summary()
    i = int(np.argmin(result.acceleration_margin))
    assert s["min_acceleration_margin"] == result.acceleration_margin[i] > 0
    assert s["min_acceleration_time"] == result.time[i]
    assert s["weakest_edge"] == tuple(result.weakest_edge[i])


@pytest.mark.parametrize(("pull_off", "shear"), [(3.0, 8.0), (8.0, 3.0)])
def test_under_an_envelope_a_runs_margins_hold_with_the_pull_off_limit(robot, pull_off, shear):
    """A run under an envelope whose two limits differ: tumbling pulls the far grippers
    off, so its margins take the pull-off limit as their holding force, not the shear.
    At the first sample (gripper 1 has just lifted off, grippers 2, 3, 4 hold: a
    triangle, whatever the polygon's construction) no gripper pulls yet (F = 0, the
    robot at rest), the CoM's acceleration is g and g - a = 0: the tumble margin is
    +inf and each face holds, by hand, the acceleration H d / (m |r|) (d the third
    gripper's distance from the edge's line, r the CoM's offset from it)."""
    import pinocchio as pin

    import gripwalk as gw

    scenario = gw.Scenario.paper_comparison_1(cycles=1).replace(
        detachment="envelope", pull_off=pull_off, shear=shear
    )
    result = gw.simulate(scenario, robot)
    assert result.gripper_state[0].tolist() == [0, 1, 1, 1]  # gripper 1 swings
    assert not np.any(result.gripper_force[0]) and not np.any(result.v[0])
    feet = result.gripper_position[0]
    com = pin.centerOfMass(robot.model, robot.model.createData(), result.q[0])

    def off_line(point, a, b):
        u = (b - a) / np.linalg.norm(b - a)
        x = point - a
        return np.linalg.norm(x - x.dot(u) * u)

    faces = {}
    for edge in ((1, 2), (2, 3), (3, 1)):
        a, b = feet[edge[0]], feet[edge[1]]
        third = feet[6 - edge[0] - edge[1]]
        faces[edge] = pull_off * off_line(third, a, b) / (robot.mass * off_line(com, a, b))
    weakest = min(faces, key=faces.get)
    assert result.tumble_margin[0] == math.inf
    assert result.acceleration_margin[0] == pytest.approx(faces[weakest], rel=1e-9)
    assert {int(g) - 1 for g in result.weakest_edge[0]} == set(weakest)


def test_the_drivers_external_force_is_numpys_sum_bit_for_bit():
    """The driver adds the grippers' forces one at a time from +0 (driver._external_force):
    the numbers of sum(axis=1), signed zeros and non-finite forces included."""
    from gripwalk.engine.driver import _external_force

    rng = np.random.default_rng(5)
    for n in (1, 2, 4, 6):
        forces = rng.normal(size=(500, n, 3)) * 10.0 ** rng.uniform(-5, 5, size=(500, n, 3))
        forces[rng.uniform(size=forces.shape) < 0.3] = 0.0
        forces[rng.uniform(size=forces.shape) < 0.3] = -0.0
        forces[::37, 0], forces[::41, -1, 2] = np.inf, -np.inf
        forces[::43, 0, 1] = np.nan
        body = np.where(rng.uniform(size=(500, 3)) < 0.5, -0.0, rng.normal(size=(500, 3)))
        with np.errstate(invalid="ignore"):
            got, want = _external_force(forces, body), forces.sum(axis=1) + body
        np.testing.assert_array_equal(got, want)
        numbers = ~np.isnan(want)
        np.testing.assert_array_equal(np.signbit(got[numbers]), np.signbit(want[numbers]))


# --- the support polygon is the convex hull of the grasping grippers ------------------
def _stance(rng, kind: str) -> np.ndarray:
    """Four grippers on flat ground: a convex quadrilateral in leg order ("convex"),
    one gripper inside the triangle of the other three ("concave") or two of them
    swapped so that leg order crosses itself ("crossed")."""
    angles = np.sort(rng.uniform(0, 2 * np.pi, 4))
    feet = np.stack((np.cos(angles), np.sin(angles), np.zeros(4)), axis=1)
    feet[:, :2] *= rng.uniform(0.1, 0.25)  # on a circle: convex in leg order
    if kind == "concave":
        i = int(rng.integers(4))
        others = np.delete(feet, i, axis=0)
        weights = rng.dirichlet(np.ones(3))
        feet[i] = weights @ others  # strictly inside their triangle
    elif kind == "crossed":
        feet[[1, 2]] = feet[[2, 1]]
    return feet


def _signed_distance_inside_hull(feet: np.ndarray, point) -> float:
    """scipy's convex hull of the feet (x, y): the point's distance from the nearest
    edge line, positive inside (its facets' equations are outward unit normals)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(feet[:, :2])
    return float(-np.max(hull.equations @ np.array([point[0], point[1], 1.0])))


@pytest.mark.parametrize("kind", ["convex", "concave", "crossed"])
def test_without_grip_the_tumble_margin_is_the_distance_to_the_convex_hull(kind):
    """On flat ground under plain gravity and no grip, the tumble margin is the CoM's
    horizontal distance from the edge of the grippers' convex hull (scipy), negative
    outside it, whatever the leg order makes of the polygon."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng({"convex": 1, "concave": 2, "crossed": 3}[kind])
    wrong = 0
    for _ in range(200):
        feet = _stance(rng, kind)
        com = np.append(rng.uniform(-0.15, 0.15, 2), HEIGHT)
        m = margins((0.0, 0.0, -1.62), 0.0, ALL, com, (0, 0, 0), feet)
        expected = _signed_distance_inside_hull(feet, com)
        assert m.tumble == pytest.approx(expected, abs=1e-12)
        corners = set(ConvexHull(feet[:, :2]).vertices.tolist())
        assert {g - 1 for g in m.edge} <= corners  # the weakest edge is the hull's
        # what leg order alone gives: the polygon through the grippers in order
        ordered = min(
            _line_distance(feet[e], feet[(e + 1) % 4], com, feet.mean(axis=0)) for e in range(4)
        )
        wrong += (ordered > 0) != (expected > 0)
    if kind == "convex":
        assert wrong == 0
    else:  # the stances leg order calls stable that are not, or the reverse
        assert wrong > 0


def _line_distance(a, b, point, inside) -> float:
    """The 2-D distance of ``point`` from the line a-b, positive on ``inside``'s side."""
    ux, uy = (b[0] - a[0], b[1] - a[1])
    size = math.hypot(ux, uy)
    cross = (ux * (point[1] - a[1]) - uy * (point[0] - a[0])) / size
    side = ux * (inside[1] - a[1]) - uy * (inside[0] - a[0])
    return cross if side > 0 else -cross


def test_a_gripper_inside_the_hull_holds_about_every_edge():
    """A triangle with a fourth gripper inside it (leg order 1-4-2-3 makes a concave
    polygon): each edge of the triangle is resisted by the far corner's and the inner
    gripper's holding force times their distances from it (plane geometry by hand)."""
    a, b, c = (0.2, 0.0, 0.0), (-0.1, 0.18, 0.0), (-0.12, -0.15, 0.0)
    inner = (0.01, 0.02, 0.0)
    feet = np.array([a, inner, b, c])
    holding = np.array([2.0, 3.0, 4.0, 5.0])
    g, com = 1.62, (0.02, -0.01, HEIGHT)
    m = margins((0.0, 0.0, -g), holding, ALL, com, (0, 0, 0), feet)
    corners = {0: a, 2: b, 3: c}
    weight = MASS * g
    expected = []
    for i, j in ((0, 2), (2, 3), (3, 0)):
        (far,) = set(corners) - {i, j}
        p, q = corners[i], corners[j]
        held = holding[far] * abs(_line_distance(p, q, corners[far], inner))
        held += holding[1] * abs(_line_distance(p, q, inner, inner))
        expected.append(_line_distance(p, q, com, inner) + held / weight)
    assert m.tumble == pytest.approx(min(expected), rel=1e-12)
    # leg order's polygon would have taken gripper 2 (inside) as two of its edges' ends
    assert 2 not in m.edge


@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e200])
def test_a_stance_whose_hull_cannot_be_taken_keeps_leg_order(bad):
    """A gripper at a coordinate that is not a number (or so large that the hull's
    turns overflow) gives the leg order's polygon, its margins not numbers (or those of
    leg order), never a hull with repeated corners."""
    from gripwalk.analysis.stability import support_hull

    feet = np.array(SQUARE, dtype=float)
    feet[[1, 2]] = feet[[2, 1]]  # crossed: the hull would be taken
    if bad == 1e200:
        feet[:, :2] *= bad  # every turn overflows: inf - inf
    else:
        feet[0, 0] = bad
    assert support_hull(feet) == ([0, 1, 2, 3], [])
    tumble, margin, edges = margin_series(
        np.array([CENTRE]),
        feet[None],
        np.ones((1, 4), bool),
        MASS,
        (0, 0, -1.62),
        5.9,
        np.zeros((1, 3)),
    )
    assert edges.shape == (1, 2) and set(edges[0]) <= {1, 2, 3, 4}
