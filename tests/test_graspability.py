"""Graspability maps on shapes where the answer is known, their queries, figure and viewer.

A flat plate holds a palm but not a spine gripper (nothing to hook); a sharp ridge
the other way round; a hole and a too-steep slope hold neither. The browser test
screenshots the viewer with the map and finds its green points.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest
import umsgpack
from browser import load_rgb, require_chromium, screenshot
from figure_checks import text_problems

from gripwalk.errors import ConfigurationError
from gripwalk.viz import grasp_plot
from gripwalk.viz import meshcat_viewer as mv
from gripwalk.viz import viewer_style as vs
from gripwalk.world.graspability import REASONS, GraspMap, GripperShape, graspability
from gripwalk.world.terrain import Terrain

#: A 0.4 m square patch of 5 mm cells: the 40 mm palm covers a disc of 4 cells radius.
AXIS = np.linspace(-0.2, 0.2, 81)
X, Y = np.meshgrid(AXIS, AXIS, indexing="ij")
SPINE, PALM = GripperShape(), GripperShape.palm()
CENTRE = (40, 40)


def terrain(heights) -> Terrain:
    return Terrain(AXIS, AXIS, heights)


def HoledTerrain(x, y, heights, holes):  # noqa: N802 (reads as the type it makes)
    """A terrain with a ``holes`` mask, as the terrain readers give (nodes with no data)."""
    return Terrain(x, y, heights, holes=holes)


def reason_at(grasp_map: GraspMap, i: int, j: int) -> str:
    return REASONS[grasp_map.reason[i, j]]


def interior(grasp_map: GraspMap) -> np.ndarray:
    return grasp_map.reason != REASONS.index("edge")


# --- the gripper's shape ---------------------------------------------------------------------
def test_the_default_is_a_spine_gripper_and_the_palm_a_flat_pad():
    assert SPINE.kind == "spine" and PALM.kind == "palm"
    assert SPINE.radius == pytest.approx(0.02)
    assert SPINE.max_relief == pytest.approx(0.015 * np.cos(np.radians(40.0)))
    assert PALM.max_relief == PALM.flatness


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"kind": "claw"}, "kind"),
        ({"palm_diameter": 0.0}, "palm_diameter"),
        ({"spine_length": -0.01}, "spine_length"),
        ({"spine_depth": float("nan")}, "spine_depth"),
        ({"opening_angle": 180.0}, "opening_angle"),
        ({"max_slope": 95.0}, "max_slope"),
        ({"flatness": "2 mm"}, "flatness"),
    ],
)
def test_a_bad_parameter_is_named(changes, named):
    with pytest.raises(ConfigurationError, match=f"^{named} must be"):
        GripperShape(**changes)


def test_a_palm_smaller_than_the_grid_is_refused():
    with pytest.raises(ConfigurationError, match="palm_diameter 0.006 m spans too few"):
        graspability(terrain(np.zeros_like(X)), GripperShape(palm_diameter=0.006))


def test_bad_gravity_and_holes_are_refused():
    flat = terrain(np.zeros_like(X))
    with pytest.raises(ConfigurationError, match="gravity must be"):
        graspability(flat, gravity=(0.0, 0.0, 0.0))
    with pytest.raises(ConfigurationError, match="holes must"):
        graspability(HoledTerrain(AXIS, AXIS, np.zeros_like(X), np.zeros((3, 3), dtype=bool)))


# --- the known shapes ------------------------------------------------------------------------
def test_a_flat_plate_holds_a_palm_and_not_a_spine_gripper():
    flat = terrain(np.full_like(X, 0.03))
    palm, spine = graspability(flat, PALM), graspability(flat, SPINE)
    inside = interior(palm)
    assert palm.graspable[inside].all() and not spine.graspable.any()
    assert (spine.reason[inside] == REASONS.index("not convex")).all()
    assert np.allclose(palm.score[inside], 1.0)  # relief 0 and slope 0: the full margin
    assert np.nanmax(np.abs(palm.relief)) < 1e-12 and np.nanmax(np.abs(palm.convexity)) < 1e-9
    # the palm's footprint leaves the map within its radius (4 cells) of the edge
    assert not palm.graspable[:4].any() and palm.graspable[4, 40]
    assert reason_at(palm, 0, 40) == "edge"


def test_a_sharp_ridge_holds_a_spine_gripper_and_not_a_palm():
    # a tent ridge along y at x = 0: 10 mm tall, 20 mm half-width (flanks of 27 deg)
    ridge = terrain(0.01 * np.maximum(0.0, 1.0 - np.abs(X) / 0.02))
    spine, palm = graspability(ridge, SPINE), graspability(ridge, PALM)
    crest = AXIS.size // 2
    assert spine.graspable[crest, 4:-4].all()
    assert not palm.graspable[crest].any()
    assert (palm.reason[crest, 4:-4] == REASONS.index("rough")).all()
    assert spine.bump[crest, 40] > SPINE.spine_depth
    # its 10 mm relief nearly fills the opened fingers' 11.5 mm: the smallest margin
    assert spine.score[crest, 40] == pytest.approx(1 - 0.01 / SPINE.max_relief, rel=1e-6)
    # away from the ridge the ground is flat again: the answers swap back
    far = 10
    assert palm.graspable[far, 4:-4].all() and not spine.graspable[far].any()
    assert spine.graspable_at(0.0, 0.1) and not spine.graspable_at(-0.15, 0.1)
    assert palm.graspable_at(-0.15, 0.1) and not palm.graspable_at(0.0, 0.1)


def test_a_bump_is_measured_exactly():
    # a paraboloid cap z = -k r^2 / 2 has mean curvature k at its top
    k = 15.0
    cap = graspability(terrain(-0.5 * k * (X**2 + Y**2)), SPINE)
    assert cap.convexity[CENTRE] == pytest.approx(k, rel=1e-9)
    assert cap.bump[CENTRE] == pytest.approx(0.5 * k * 0.02**2, rel=1e-9)  # 3 mm
    assert reason_at(cap, *CENTRE) == "graspable"
    # a bump too tall to fit between the opened fingers
    tall = graspability(terrain(-0.5 * 80.0 * (X**2 + Y**2)), SPINE)
    assert tall.relief[CENTRE] > SPINE.max_relief and reason_at(tall, *CENTRE) == "too tall"
    # a pit is concave: no spine grips it
    pit = graspability(terrain(0.5 * k * (X**2 + Y**2)), SPINE)
    assert pit.convexity[CENTRE] == pytest.approx(-k) and reason_at(pit, *CENTRE) == "not convex"


def test_a_hole_is_never_graspable():
    heights = np.zeros_like(X)
    holes = (np.abs(X) < 0.012) & (np.abs(Y) < 0.012)  # a 2 cm square with no data
    nan_heights = np.where(holes, np.nan, 0.0)
    ridge = 0.01 * np.maximum(0.0, 1.0 - np.abs(X) / 0.02)
    # the nodes whose palm covers a hole node: within the palm's radius of one
    gaps = np.hypot(X[..., None] - X[holes], Y[..., None] - Y[holes]).min(axis=-1)
    near = gaps <= SPINE.radius + 1e-9
    for ground in (
        HoledTerrain(AXIS, AXIS, heights, holes),  # the readers' mask
        SimpleNamespace(x=AXIS, y=AXIS, heights=nan_heights),  # heights with no data
        HoledTerrain(AXIS, AXIS, ridge, holes),  # the spine gripper's ridge, holed
    ):
        for gripper in (PALM, SPINE):
            m = graspability(ground, gripper)
            assert not m.graspable[near].any()
            assert (m.reason[near] == REASONS.index("hole")).all()
            assert reason_at(m, *CENTRE) == "hole"
            assert np.isnan(m.slope[CENTRE])
    # and every other node of the flat plate holds the palm, the hole's rim included
    plate = graspability(HoledTerrain(AXIS, AXIS, heights, holes), PALM)
    assert plate.graspable[~near & interior(plate)].all() and plate.graspable_at(0.1, 0.1)


def test_too_steep_a_slope_is_never_graspable():
    steep = terrain(np.tan(np.radians(60.0)) * X + 0.01 * np.maximum(0, 1 - np.abs(Y) / 0.02))
    for gripper in (PALM, SPINE):
        m = graspability(steep, gripper)
        assert not m.graspable.any()
        assert (m.reason[interior(m)] == REASONS.index("steep")).all()
        assert m.slope[CENTRE] == pytest.approx(60.0)
    # the same plane under a gravity along its normal is level ground (a wall walk)
    tilted = (np.sin(np.radians(60.0)), 0.0, -np.cos(np.radians(60.0)))
    plane = terrain(np.tan(np.radians(60.0)) * X)
    m = graspability(plane, PALM, gravity=tilted)
    assert m.slope[CENTRE] == pytest.approx(0.0, abs=1e-6) and m.graspable[interior(m)].all()
    gentle = graspability(terrain(np.tan(np.radians(20.0)) * X), PALM)
    assert gentle.graspable[interior(gentle)].all()
    assert gentle.score[CENTRE] == pytest.approx(1 - 20.0 / 30.0)


# --- queries ---------------------------------------------------------------------------------
def test_graspable_at_answers_for_the_nearest_node_and_no_outside():
    ridge = graspability(terrain(0.01 * np.maximum(0.0, 1.0 - np.abs(X) / 0.02)), SPINE)
    xs = np.array([0.0, 0.0024, 0.05, 0.5, np.nan])
    got = ridge.graspable_at(xs, 0.0)
    i = np.clip(np.rint((xs[:3] + 0.2) / 0.005).astype(int), 0, 80)
    assert got.tolist() == [*ridge.graspable[i, 40].tolist(), False, False]
    assert isinstance(ridge.graspable_at(0.0, 0.0), bool)
    assert ridge.score_at(0.0, 0.0) == ridge.score[40, 40] > 0 and ridge.score_at(1.0, 0.0) == 0
    counts = ridge.counts()
    assert sum(counts.values()) == ridge.graspable.size
    assert counts["graspable"] == ridge.graspable.sum()
    xyz, score = ridge.points(lift=0.001)
    assert xyz.shape == (counts["graspable"], 3) and np.all(score > 0)
    assert np.allclose(xyz[:, 2] - 0.001, terrain(ridge.heights).height(xyz[:, 0], xyz[:, 1]))
    assert "spine gripper 40 mm" in repr(ridge)


def test_the_paper_terrain_map_is_fast_and_read_only():
    ground = Terrain.fractal(resolution=128)
    graspability(ground)
    start = time.perf_counter()
    m = graspability(ground)
    assert time.perf_counter() - start < 0.5  # ~10 ms here
    assert 0.0 < m.fraction < 0.5 and m.graspable.shape == (128, 128)
    with pytest.raises(ValueError):
        m.graspable[0, 0] = True


# --- figure and viewer -----------------------------------------------------------------------
def test_the_figure_marks_the_graspable_nodes_with_units(tmp_path):
    m = graspability(Terrain.fractal(resolution=96), PALM)
    fig = m.figure(tmp_path / "map.png")
    assert (tmp_path / "map.png").stat().st_size > 10_000
    left, right = fig.axes[:2]
    assert left.get_xlabel() == "x [m]" and left.get_ylabel() == "y [m]"
    labels = {ax.get_ylabel() for ax in fig.axes[2:]}
    assert labels == {"height [mm]", "grasp score [-]"}
    assert left.collections[0].get_offsets().shape[0] == m.graspable.sum()
    legend = [t.get_text() for t in right.get_legend().get_texts()]
    assert f"graspable ({m.graspable.sum()})" in legend
    assert not text_problems(fig)
    assert len(grasp_plot.REASON_COLOURS) == len(REASONS)


def ridge_map() -> tuple[Terrain, GraspMap]:
    ground = Terrain.fractal(resolution=128, roughness=0.005)
    ridge = 0.02 * np.maximum(0.0, 1.0 - np.abs(ground.x[:, None] - 0.25) / 0.03)
    ground = Terrain(ground.x, ground.y, ground.heights + ridge + 0.0 * ground.y[None, :])
    return ground, graspability(ground, SPINE)


def test_the_viewer_draws_the_map_as_one_points_object(robot):
    ground, m = ridge_map()
    viewer = mv.Viewer(robot, server=False)
    viewer.show_terrain(ground)
    assert viewer.show_graspability(m) == m.graspable.sum() > 100
    assert "/meshcat/graspability" in viewer.record.object_paths
    command = umsgpack.unpackb(viewer.record._nodes[("meshcat", "graspability")].object)
    assert command["object"]["object"]["type"] == "Points"
    attributes = command["object"]["geometries"][0]["data"]["attributes"]
    position = np.frombuffer(attributes["position"]["array"].data, np.float32).reshape(-1, 3)
    colour = np.frombuffer(attributes["color"]["array"].data, np.float32).reshape(-1, 3)
    assert position.shape == colour.shape == (m.graspable.sum(), 3)
    assert np.allclose(position, m.points(vs.GRASP_LIFT)[0], atol=1e-6)
    low, high = np.asarray(vs.GRASP_RAMP)
    assert np.all(colour >= np.minimum(low, high) - 1e-6)
    assert np.all(colour <= np.maximum(low, high) + 1e-6)
    assert "graspable ground" in viewer.legend()


def grasp_green(rgb: np.ndarray, tolerance: float = 20.0) -> int:
    """Pixels within ``tolerance`` (RGB, 0..255) of the map's colour ramp: unlit points
    render their colour, and no other part of the scene has it (the antialiased rims
    of the green markers against the cyan polygon come within ~40)."""
    low, high = (255.0 * np.asarray(c) for c in vs.GRASP_RAMP)
    along = high - low
    t = np.clip(((rgb - low) @ along) / (along @ along), 0.0, 1.0)
    return int((np.linalg.norm(rgb - (low + t[..., None] * along), axis=-1) <= tolerance).sum())


@pytest.mark.browser
def test_the_map_shows_in_the_browser(robot, tmp_path):
    chromium = require_chromium()
    ground, m = ridge_map()
    viewer = mv.Viewer(robot, server=False)
    viewer.show_terrain(ground)
    viewer.set_camera(target=(0.1, 0.0, 0.0), offset=(-0.4, -0.65, 0.55))
    before = viewer.export_html(tmp_path / "terrain.html")
    shot = screenshot(chromium, before.as_uri(), tmp_path / "terrain.png", budget_ms=1500)
    without = grasp_green(load_rgb(shot))
    viewer.show_graspability(m)
    after = viewer.export_html(tmp_path / "grasp.html")
    shot = screenshot(chromium, after.as_uri(), tmp_path / "grasp.png", budget_ms=1500)
    seen = grasp_green(load_rgb(shot))
    print(f"graspability pixels: {without} without the map, {seen} with it ({shot})")
    assert without < 10, f"the scene has the map's green without it: {without} pixels"
    assert seen > 300, f"the graspable points do not show: {seen} pixels"


# --- the command line ------------------------------------------------------------------------
def test_cli_grasp_map_writes_the_figure_and_the_page(tmp_path, capsys):
    from gripwalk.cli import main

    out, page = tmp_path / "map.png", tmp_path / "map.html"
    flags = ["--terrain-resolution", "96", "--grip-kind", "palm", "--flatness", "0.003"]
    assert main(["grasp-map", *flags, "-o", str(out), "--html", str(page)]) == 0
    text = capsys.readouterr().out
    assert "GraspMap(96x96 nodes, palm gripper 40 mm" in text and "  graspable " in text
    assert out.stat().st_size > 10_000 and "graspability" in page.read_text()
    assert main(["grasp-map", "--spine-depth", "0", "-o", str(out)]) == 2
    assert "spine_depth must be a finite number > 0 [m], got 0.0" in capsys.readouterr().err


def test_cli_grasp_map_maps_the_terrain_the_run_walks(tmp_path, capsys):
    # 20 cycles do not fit on the default 1.2 m patch: the run's terrain grows, and the
    # map is of that terrain, not of the default one
    from gripwalk.cli import main
    from gripwalk.engine.assembly import build_world, walk_terrain
    from gripwalk.scenario import Scenario

    scenario = Scenario.paper_comparison_1("spline").replace(cycles=20)
    world = build_world(scenario)
    n = world.scenario.terrain_resolution
    assert n > scenario.terrain_resolution
    np.testing.assert_array_equal(walk_terrain(scenario).heights, world.terrain.heights)
    assert main(["grasp-map", "--cycles", "20", "-o", str(tmp_path / "map.png")]) == 0
    assert f"GraspMap({n}x{n} nodes" in capsys.readouterr().out
