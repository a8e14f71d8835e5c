"""The meshcat viewer: loopback server, scene contents, live streaming, replay, standalone HTML.

The tests marked ``browser`` open the live page and an exported file in headless
Chromium and check the screenshots' pixels (see ``tests/browser.py``); with
``CI=true`` they fail when Chromium is missing, elsewhere they skip.
"""

from __future__ import annotations

import base64
import copy
import json
import re
import socket
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from browser import classify, live_screenshot, load_rgb, require_chromium, screenshot

from gripwalk.analysis.stability import Margins, support_margins
from gripwalk.cli import main
from gripwalk.engine.simulation import simulate
from gripwalk.errors import ConfigurationError
from gripwalk.scenario import Scenario
from gripwalk.viz import live as entry
from gripwalk.viz import meshcat_viewer as mv
from gripwalk.viz import pacing
from gripwalk.viz import viewer_style as vs
from gripwalk.viz.server import LOOPBACK
from gripwalk.world.contact import GripperState

ATTACHED, SWING, DETACHED = GripperState.ATTACHED, GripperState.SWING, GripperState.DETACHED
SHORT = Scenario.paper_comparison_1("spline").replace(
    cycles=1, period=1.0, dt=5e-4, settle_time=0.0, log_interval=0.02
)
#: Four seconds of the paper's first comparison, one cycle: leg 1 swings in [0, 1) s,
#: leg 3 in [1, 2) s, leg 4 in [2, 3) s, leg 2 in [3, 4) s.
ONE_CYCLE = Scenario.paper_comparison_1("spline").replace(cycles=1, log_interval=0.02)


@pytest.fixture(scope="module")
def scene(robot):
    return entry.scene_for_scenario(ONE_CYCLE, robot)


@pytest.fixture(scope="module")
def result(robot, scene):
    return simulate(ONE_CYCLE, robot=robot, terrain=scene[1])


@pytest.fixture(scope="module")
def result_file(result, tmp_path_factory):
    return result.save(tmp_path_factory.mktemp("viewer") / "one_cycle.npz")


@pytest.fixture(scope="module")
def live(robot, scene):
    """A viewer with a loopback server, showing the one-cycle scenario."""
    viewer = mv.Viewer(robot)
    viewer.show_scenario(ONE_CYCLE, scene[1], scene[2])
    yield viewer
    viewer.close()


def expected_object_paths(viewer, plan) -> list[str]:
    paths = [f"/meshcat/{p}" for p in viewer._visual_paths]
    paths += ["/meshcat/terrain", "/meshcat/plan/base", "/meshcat/goal/line"]
    paths += [f"/meshcat/plan/swings/{i}" for i in range(len(plan.swings))]
    for k in range(1, 5):
        paths += [f"/meshcat/grippers/{k}/{s}" for s in ("attached", "swing", "detached")]
        paths += [f"/meshcat/forces/{k}/shaft", f"/meshcat/forces/{k}/head"]
        paths += [f"/meshcat/support/edges/{k}"]
    paths += [f"/meshcat/support/weakest/{name}" for name, _, _ in vs.MARGIN_LEVELS]
    return paths


def embedded_commands(page: str) -> list[dict]:
    match = re.search(r"var gripwalkCommands = (\[.*?\]);", page, re.S)
    assert match, "the page embeds no scene commands"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(match.group(1))]


# --- the server --------------------------------------------------------------------------
def _listening(port: int) -> dict[str, list[str]]:
    """Local addresses of the LISTEN sockets on ``port``, from /proc/net/tcp{,6}."""
    found: dict[str, list[str]] = {"tcp": [], "tcp6": []}
    for table in found:
        path = Path("/proc/net") / table
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, port_hex = fields[1].split(":")
            if fields[3] == "0A" and int(port_hex, 16) == port:
                if table == "tcp":
                    found[table].append(socket.inet_ntoa(bytes.fromhex(address)[::-1]))
                else:
                    found[table].append(address)
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net")
def test_server_listens_on_loopback_only(live):
    server = live.server
    assert server.web_url.startswith(f"http://{LOOPBACK}:")
    assert server.zmq_url.startswith(f"tcp://{LOOPBACK}:")
    for port in (server.web_port, server.zmq_port):
        sockets = _listening(port)
        assert sockets["tcp"] == [LOOPBACK], f"port {port}: {sockets}"
        assert sockets["tcp6"] == [], f"port {port} also listens on IPv6: {sockets}"
    with urllib.request.urlopen(live.url, timeout=10) as page:
        assert page.status == 200
        assert "MeshCat" in page.read().decode("utf-8")


def test_server_is_not_reachable_on_other_addresses(live):
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect(("192.0.2.1", 9))  # no packet is sent: this only picks a route
        address = probe.getsockname()[0]
    except OSError:
        pytest.skip("no network interface besides loopback")
    finally:
        probe.close()
    if address.startswith("127."):
        pytest.skip("no network interface besides loopback")
    for port in (live.server.web_port, live.server.zmq_port):
        with pytest.raises(OSError), socket.create_connection((address, port), timeout=2):
            pass


def test_the_server_holds_the_robot_and_the_terrain(live, scene):
    held = set(live.server_object_paths())
    missing = [p for p in expected_object_paths(live, scene[2]) if p not in held]
    assert not missing, f"the server's scene lacks {missing[:5]}"


# --- the scene -----------------------------------------------------------------------------
def test_scene_holds_every_part(robot, scene):
    viewer = mv.Viewer(robot, server=False)
    viewer.show_scenario(ONE_CYCLE, scene[1], scene[2])
    paths = viewer.record.object_paths
    assert len(viewer._visual_paths) == len(viewer.visual_model.geometryObjects) == 29
    missing = [p for p in expected_object_paths(viewer, scene[2]) if p not in paths]
    assert not missing, missing
    assert viewer.url is None and viewer.server is None


def test_terrain_is_coloured_by_height(robot, scene):
    viewer = mv.Viewer(robot, server=False)
    viewer.show_terrain(scene[1])
    node = viewer.record._nodes[("meshcat", "terrain")]
    command = umsgpack.unpackb(node.object)
    geometry = command["object"]["geometries"][0]["data"]["attributes"]
    colors = np.frombuffer(geometry["color"]["array"].data, dtype=np.float32).reshape(-1, 3)
    heights = np.frombuffer(geometry["position"]["array"].data, dtype=np.float32).reshape(-1, 3)
    brightness = colors.sum(axis=1)
    assert command["object"]["materials"][0]["vertexColors"]
    assert brightness[np.argmax(heights[:, 2])] > brightness[np.argmin(heights[:, 2])] + 0.5
    assert np.corrcoef(heights[:, 2], brightness)[0, 1] > 0.99


def test_force_arrow_is_scaled_and_points_along_the_force(robot):
    viewer = mv.Viewer(robot, server=False, force_scale=0.05)
    q = robot.stance().q
    forces = np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, -0.5, 0.0]])
    commands = {(c[0], c[1]): c[2:] for c in viewer.frame_commands(q, forces)}
    grippers = robot.gripper_positions(q)
    for k, force in enumerate(forces):
        path = f"forces/{k + 1}"
        norm = np.linalg.norm(force)
        assert commands[("visible", path)] == (norm > 0,), path
        if norm == 0:
            continue
        placement = commands[("pose", path)][0]
        np.testing.assert_allclose(placement[:3, 3], grippers[k], atol=1e-9)
        np.testing.assert_allclose(placement[:3, 1], force / norm, atol=1e-9)  # local y
        shaft_scale = commands[("pose", f"{path}/shaft")][1][1]
        head_top = commands[("pose", f"{path}/head")][0][1, 3] + vs.ARROW_HEAD_LENGTH / 2
        assert head_top == pytest.approx(0.05 * norm)  # 5 cm per N here
        assert shaft_scale == pytest.approx(0.05 * norm - vs.ARROW_HEAD_LENGTH)


def test_gripper_markers_show_the_state(robot):
    viewer = mv.Viewer(robot, server=False)
    states = [ATTACHED, SWING, DETACHED, ATTACHED]
    commands = {(c[0], c[1]): c[2:] for c in viewer.frame_commands(robot.stance().q, None, states)}
    for k, state in enumerate(states):
        for other, name in ((ATTACHED, "attached"), (SWING, "swing"), (DETACHED, "detached")):
            assert commands[("visible", f"grippers/{k + 1}/{name}")] == (state == other,)
    assert vs.STATE_COLORS[ATTACHED][1] > 0.5 > vs.STATE_COLORS[ATTACHED][0]  # green
    assert vs.STATE_COLORS[DETACHED][0] > 0.5 > vs.STATE_COLORS[DETACHED][1]  # red


def test_goal_marker_is_at_the_goal_distance(robot, scene):
    viewer = mv.Viewer(robot, server=False)
    viewer.show_goal(0.1, (0.0, 0.0), scene[1])
    line = umsgpack.unpackb(viewer.record._nodes[("meshcat", "goal", "line")].object)
    points = line["object"]["geometries"][0]["data"]["attributes"]["position"]
    xyz = np.frombuffer(points["array"].data, dtype=np.float32).reshape(-1, 3)
    np.testing.assert_allclose(xyz[:, 0], 0.1, atol=1e-6)
    assert np.ptp(xyz[:, 1]) == pytest.approx(0.4)
    assert viewer.record.has("/meshcat/goal/flag")


# --- the support polygon and its weakest edge -----------------------------------------------
LIFT = np.array([0.0, 0.0, vs.SUPPORT_LIFT])


def segment_ends(command) -> np.ndarray:
    """The two ends (2, 3) of a unit segment along local y posed by a ("pose", path, T,
    scale) command, as the viewer applies it (T @ diag(scale))."""
    _, _, matrix, scale = command
    applied = matrix @ np.diag([*scale, 1.0])
    return np.array([(applied @ [0.0, y, 0.0, 1.0])[:3] for y in (-0.5, 0.5)])


def support(commands) -> dict:
    """What a frame's commands show of the support polygon: the visible edges' ends (in
    order), the weakest edge's ends and its level (None when hidden)."""
    by = {(c[0], c[1]): c for c in commands}
    edges = []
    for i in range(1, 5):
        path = f"support/edges/{i}"
        if by[("visible", path)][2]:
            edges.append(segment_ends(by[("pose", path)]))
    weakest, level = None, None
    if by[("visible", "support/weakest")][2]:
        weakest = segment_ends(by[("pose", "support/weakest")])
        shown = [n for n, _, _ in vs.MARGIN_LEVELS if by[("visible", f"support/weakest/{n}")][2]]
        assert len(shown) == 1, shown
        level = shown[0]
    return {"edges": edges, "weakest": weakest, "level": level}


def assert_same_segment(ends, a, b) -> None:
    np.testing.assert_allclose(ends, [a, b], atol=1e-9)


def test_margin_levels_go_from_green_through_orange_to_red():
    level = vs.margin_level
    assert [level(a) for a in (5.0, 1.0, 0.99, 0.5, 0.49, 1e-9, 0.0, -0.1, -np.inf)] == [
        "green", "green", "yellow", "yellow", "orange", "orange", "red", "red", "red",
    ]  # fmt: skip
    colors = {name: rgb for name, _, rgb in vs.MARGIN_LEVELS}
    assert colors["green"][1] > 0.5 > colors["green"][0]
    assert colors["orange"][0] > 0.9 and 0.3 < colors["orange"][1] < 0.7 > colors["orange"][2]
    assert colors["red"][0] > 0.5 > colors["red"][1]
    legend = mv.Viewer(server=False).legend()
    assert "cyan" in legend and "green a >= 1 m/s^2" in legend and "red a <= 0" in legend


def test_frame_draws_the_support_polygon_and_its_weakest_edge(robot):
    viewer = mv.Viewer(robot, server=False)
    q = robot.stance().q
    p = robot.gripper_positions(q) + LIFT
    # grippers 1, 3 and 4 hold: the triangle 1-3-4 in leg order, closed
    states = [ATTACHED, SWING, ATTACHED, ATTACHED]
    shown = support(viewer.frame_commands(q, None, states, Margins(0.1, 0.7, (3, 4))))
    assert len(shown["edges"]) == 3
    for ends, (a, b) in zip(shown["edges"], ((0, 2), (2, 3), (3, 0)), strict=True):
        assert_same_segment(ends, p[a], p[b])
    assert_same_segment(shown["weakest"], p[2], p[3])
    assert shown["level"] == "yellow"
    # four: the quadrilateral; the colour follows the margin
    for margin, level in ((3.0, "green"), (0.2, "orange"), (0.0, "red"), (-1.0, "red")):
        shown = support(viewer.frame_commands(q, None, None, Margins(0.0, margin, (4, 1))))
        assert len(shown["edges"]) == 4
        for k, ends in enumerate(shown["edges"]):
            assert_same_segment(ends, p[k], p[(k + 1) % 4])
        assert_same_segment(shown["weakest"], p[3], p[0])
        assert shown["level"] == level, margin
    # two: one edge, still a weakest edge
    states = [DETACHED, ATTACHED, SWING, ATTACHED]
    shown = support(viewer.frame_commands(q, None, states, Margins(0.0, -0.5, (2, 4))))
    assert len(shown["edges"]) == 1
    assert_same_segment(shown["edges"][0], p[1], p[3])
    assert_same_segment(shown["weakest"], p[1], p[3])
    assert shown["level"] == "red"
    # fewer than two: nothing, whatever the margins say
    for states in ([SWING, ATTACHED, SWING, DETACHED], [SWING] * 4):
        margins = Margins(-np.inf, -np.inf, (0, 0))
        shown = support(viewer.frame_commands(q, None, states, margins))
        assert shown == {"edges": [], "weakest": None, "level": None}
    # no margins (or NaN ones, from an old file): the polygon, no weakest edge
    for margins in (None, Margins(np.nan, np.nan, (0, 0))):
        shown = support(viewer.frame_commands(q, None, None, margins))
        assert len(shown["edges"]) == 4 and shown["weakest"] is None


def test_every_frame_has_the_same_commands(robot):
    viewer = mv.Viewer(robot, server=False)
    q = robot.stance().q
    keys = {
        tuple((c[0], c[1]) for c in viewer.frame_commands(q, None, states, margins))
        for states, margins in (
            (None, Margins(0.1, 2.0, (1, 2))),
            ([SWING, ATTACHED, SWING, DETACHED], Margins(-np.inf, -np.inf, (0, 0))),
            ([SWING, ATTACHED, ATTACHED, ATTACHED], None),
        )
    }
    assert len(keys) == 1  # the animations key the same tracks every frame


def test_a_result_frame_shows_its_logged_margins(robot, result):
    viewer = mv.Viewer(robot, server=False)
    i = int(np.searchsorted(result.time, 1.5))  # gripper 3 swings in [1, 2) s
    assert result.gripper_state[i].tolist() == [ATTACHED, ATTACHED, SWING, ATTACHED]
    p = result.gripper_position[i] + LIFT
    shown = support(viewer.result_frame_commands(result, i))
    for ends, (a, b) in zip(shown["edges"], ((0, 1), (1, 3), (3, 0)), strict=True):
        assert_same_segment(ends, p[a], p[b])
    first, second = result.weakest_edge[i]
    assert_same_segment(shown["weakest"], p[first - 1], p[second - 1])
    assert result.acceleration_margin[i] > 1.0 and shown["level"] == "green"
    # what show_result_frame sends is that: the edge's pose as the viewer applied it
    viewer.show_result_frame(result, i)
    applied = viewer._sent[("pose", "support/weakest")]
    ends = np.array([(applied @ [0.0, y, 0.0, 1.0])[:3] for y in (-0.5, 0.5)])
    assert_same_segment(ends, p[first - 1], p[second - 1])
    assert viewer._sent[("visible", "support/weakest/green")] is True
    # the same for the sample with a known margin in the frame's own colour
    red = copy.copy(result)
    red.acceleration_margin = np.full_like(result.acceleration_margin, -0.2)
    assert support(viewer.result_frame_commands(red, i))["level"] == "red"


def test_the_animation_keys_the_polygon_and_the_weakest_edge(robot, result):
    viewer = mv.Viewer(robot, server=False)
    clips = {e["path"]: e["clip"] for e in viewer.animation(result, fps=10).lower()}
    for path in ["support/edges/1", "support/edges/4", "support/weakest", "support/weakest/red"]:
        assert f"/meshcat/{path}" in clips, path

    def shown(path: str) -> dict[float, bool]:
        tracks = clips[f"/meshcat/{path}"]["tracks"]
        keys = next(t for t in tracks if t["name"] == ".visible")["keys"]
        return {k["time"] / 10: k["value"] for k in keys}

    # three grasp while a gripper swings (edges 1 to 3), four at the end
    assert shown("support/edges/3")[1.5] is True and shown("support/edges/4")[1.5] is False
    last = shown("support/edges/4")
    assert last[max(last)] is True
    assert shown("support/weakest/green")[1.5] is True


def test_live_margins_are_the_quasi_static_ones_of_the_stance(robot, result):
    _, _, plan = entry.scene_for_scenario(ONE_CYCLE, robot)
    viewer = mv.Viewer(robot, server=False)
    callback = viewer.live_callback(plan, realtime=0, scenario=ONE_CYCLE)
    no_margins = viewer.live_callback(plan, realtime=0)
    from gripwalk.engine.assembly import make_gripper

    pull_off = make_gripper(ONE_CYCLE).limits()[0]
    for i in (25, 75, 125, 175, len(result.time) - 1):
        t, q, forces = result.time[i], result.q[i], result.gripper_force[i]
        states = callback.states(t, forces)
        data = robot.model.createData()
        expected = support_margins(
            pin.centerOfMass(robot.model, data, q),
            robot.gripper_positions(q),
            [s == ATTACHED for s in states],
            robot.mass,
            ONE_CYCLE.gravity,
            pull_off,
            (0.0, 0.0, 0.0),
        )
        callback(t, q, forces)
        got = callback.last_margins
        assert got.edge == expected.edge
        assert got.acceleration == pytest.approx(expected.acceleration, rel=1e-9)
        assert got.tumble == pytest.approx(expected.tumble, rel=1e-9)
        # the run's logged margin has the CoM's acceleration; quasi-static is close here
        assert got.acceleration == pytest.approx(result.acceleration_margin[i], abs=0.5)
        first, second = got.edge
        grippers = robot.gripper_positions(q) + LIFT
        applied = viewer._sent[("pose", "support/weakest")]
        ends = np.array([(applied @ [0.0, y, 0.0, 1.0])[:3] for y in (-0.5, 0.5)])
        assert_same_segment(ends, grippers[first - 1], grippers[second - 1])
        level = vs.margin_level(got.acceleration)
        assert viewer._sent[("visible", f"support/weakest/{level}")] is True
        no_margins(t, q, forces)
        assert no_margins.last_margins is None
        assert viewer._sent[("visible", "support/weakest")] is False


# --- live ------------------------------------------------------------------------------------
def test_live_callback_infers_states_from_the_plan(robot):
    _, _, plan = entry.scene_for_scenario(SHORT, robot)
    callback = pacing.LiveCallback(mv.Viewer(robot, server=False), plan, realtime=0)
    swing = plan.swings[0]
    mid = 0.5 * (swing.t_start + swing.t_end)
    forces = np.full((4, 3), 0.1)
    states = callback.states(mid, forces)
    assert states[swing.leg - 1] == SWING
    assert all(s == ATTACHED for k, s in enumerate(states) if k != swing.leg - 1)
    forces[swing.leg % 4] = 0.0  # an attached gripper without force has let go
    assert callback.states(mid, forces)[swing.leg % 4] == DETACHED


def test_realtime_pacing(monkeypatch):
    sleeps: list[float] = []
    monkeypatch.setattr(pacing.time, "sleep", sleeps.append)
    now = [100.0]
    pace = pacing.Pacer(2.0, clock=lambda: now[0])
    pace(0.0)  # the first frame sets the origin
    now[0] = 100.1
    pace(1.0)  # due at 100.5 (1 s of simulated time at twice real time)
    assert sleeps == [pytest.approx(0.4)]
    now[0] = 101.0
    pace(1.2)  # late: no sleep
    assert len(sleeps) == 1
    fast = pacing.Pacer(0.0, clock=lambda: now[0])
    for t in (0.0, 1.0, 2.0):
        fast(t)
    assert len(sleeps) == 1


def test_realtime_must_be_a_factor(robot):
    viewer = mv.Viewer(robot, server=False)
    with pytest.raises(ConfigurationError, match=r"realtime must be a number >= 0.*got -1"):
        viewer.live_callback(None, realtime=-1)


def test_streaming_does_not_change_the_run_and_no_viewer_is_not_touched(robot):
    viewer = mv.Viewer(robot, server=False)
    _, terrain, plan = entry.scene_for_scenario(SHORT, robot)
    before = viewer.record.commands_sent
    plain = simulate(SHORT, robot=robot, terrain=terrain)
    assert viewer.record.commands_sent == before  # no callback: the viewer is never called
    callback = viewer.live_callback(plan, realtime=0)
    streamed = simulate(SHORT, robot=robot, terrain=terrain, callback=callback)
    assert callback.frames >= SHORT.duration / 0.02
    assert viewer.record.commands_sent > before
    np.testing.assert_array_equal(streamed.q, plain.q)
    np.testing.assert_array_equal(streamed.gripper_force, plain.gripper_force)


def test_simulate_live_streams_to_the_server(robot):
    with mv.Viewer(robot) as viewer:
        result, _ = entry.simulate_live(SHORT, viewer=viewer, realtime=0)
        held = set(viewer.server_object_paths())
    assert result.summary()["simulated_time"] == pytest.approx(SHORT.duration)
    assert "/meshcat/trail/base" in held and "/meshcat/terrain" in held
    assert viewer.record.animation is not None
    assert not viewer.server.running()


# --- replay and files ------------------------------------------------------------------------
def test_replay_of_a_loaded_result(robot, result_file):
    from gripwalk.analysis.results import SimulationResult

    loaded = SimulationResult.load(result_file)
    viewer = mv.Viewer(robot, server=False)
    viewer.show_result(loaded)
    frames = viewer.play(loaded, realtime=0, fps=10)
    assert frames == len(pacing.frame_indices(loaded.time, 10)) >= 10 * loaded.time[-1]
    assert viewer.record.has("/meshcat/trail/base")
    animation = viewer.animation(loaded, fps=10).lower()
    clips = {entry["path"]: entry["clip"] for entry in animation}
    for path in [*viewer._visual_paths, "grippers/1/swing", "forces/3", "forces/3/shaft"]:
        assert f"/meshcat/{path}" in clips, path
    keys = clips["/meshcat/grippers/3/swing"]["tracks"][0]["keys"]
    assert keys[-1]["time"] == round(loaded.time[-1] * 10)
    # gripper 3 swings in [1, 2) s: its swing marker is shown then, hidden before
    shown = {k["time"] / 10: k["value"] for k in keys}
    assert shown[0.5] is False and shown[1.5] is True


def test_export_html_is_standalone_with_the_animation(result_file, tmp_path):
    from gripwalk.analysis.results import SimulationResult

    path = entry.export_html(SimulationResult.load(result_file), tmp_path / "run.html")
    page = path.read_text(encoding="utf-8")
    commands = embedded_commands(page)
    assert commands[-1]["type"] == "set_animation"
    assert {c["path"] for c in commands if c["type"] == "set_object"} >= {
        "/meshcat/terrain",
        "/meshcat/robot/visuals/base_0",
    }
    assert "viewer.connect(" not in page and "<script src=" not in page
    assert "MeshCat.Viewer" in page and "10 cm per N" in page


@pytest.fixture(scope="module")
def other(robot, scene):
    """The same walk with the linear swing: a second run to show beside the first."""
    run = ONE_CYCLE.replace(trajectory="linear", log_interval=0.03)  # (another time grid)
    return simulate(run, robot=robot, terrain=scene[1])


def test_a_run_beside_is_a_ghost_posed_at_each_frames_time(robot, result, other):
    viewer = mv.Viewer(robot, server=False)
    viewer.show_result(result)
    viewer.show_beside(other, label="linear")
    # each ghost visual stands where the robot of the other run stood at the same time
    alone = mv.Viewer(robot, server=False)
    for i in (0, 40, 131, len(result.time) - 1):
        j = int(np.flatnonzero(other.time <= result.time[i] + 1e-12)[-1])
        ghost = {c[1]: c[2] for c in viewer.result_frame_commands(result, i)}
        own = {c[1]: c[2] for c in alone.result_frame_commands(other, j) if c[0] == "pose"}
        for path in alone._visual_paths:
            twin = path.replace("robot/", "beside/", 1)
            np.testing.assert_allclose(ghost[twin], own[path], atol=1e-12)
    assert any(
        not np.allclose(viewer._ghost.commands(1.5)[k][2], c[2])
        for k, c in enumerate(viewer._ghost.commands(0.0))
    ), "the ghost did not move"
    # every frame keys the same tracks, the ghost's among them
    keys = {tuple(c[:2] for c in viewer.result_frame_commands(result, i)) for i in (0, 99)}
    assert len(keys) == 1
    clips = {e["path"] for e in viewer.animation(result, fps=5).lower()}
    assert f"/meshcat/{viewer._ghost.paths[0]}" in clips
    assert "beside (translucent blue robot" in viewer.legend() and "linear" in viewer.legend()


def test_a_longer_run_beside_goes_on_with_the_first_held_at_its_end(robot, result, other):
    half = len(result.time) // 2
    short = copy.copy(result)
    for name in ("time", "q", "gripper_force", "gripper_state", "acceleration_margin"):
        setattr(short, name, np.asarray(getattr(result, name))[:half])
    short.weakest_edge = np.asarray(result.weakest_edge)[:half]
    viewer = mv.Viewer(robot, server=False)
    viewer.show_beside(other, label="linear")
    frames = viewer._frames(short, 10.0)
    assert frames[-1][1] == pytest.approx(other.time[-1], abs=0.05)
    later = [(i, t) for i, t in frames if t > short.time[-1] + 1e-9]
    assert later and all(i == half - 1 for i, _ in later)  # the first run held
    # the ghost keeps walking in those frames, to within a frame of its end
    ghost = viewer._ghost
    t_last = frames[-1][1]
    assert ghost.index_at(t_last) >= len(other.time) - 1 - round(0.1 / 0.03)
    assert ghost.index_at(t_last) > ghost.index_at(float(short.time[-1])) + 10
    last = {c[1]: c[2] for c in viewer.result_frame_commands(short, *frames[-1])}
    q = np.asarray(other.q[ghost.index_at(t_last)])
    alone = mv.Viewer(robot, server=False)
    own = {c[1]: c[2] for c in alone.frame_commands(q) if c[0] == "pose"}
    for path in alone._visual_paths:
        np.testing.assert_allclose(last[path.replace("robot/", "beside/", 1)], own[path])
    clips = {e["path"]: e["clip"] for e in viewer.animation(short, fps=10).lower()}
    ghost = clips[f"/meshcat/{viewer._ghost.paths[0]}"]["tracks"]
    times = [k["time"] for t in ghost for k in t["keys"]]
    assert max(times) / 10 == pytest.approx(other.time[-1] - short.time[0], abs=0.1)


def test_a_run_of_another_robot_is_refused_beside(robot, other):
    viewer = mv.Viewer(robot, server=False)
    wrong = copy.copy(other)
    wrong.q = np.asarray(other.q)[:, :-1]
    with pytest.raises(ConfigurationError, match="another robot"):
        viewer.show_beside(wrong, label="wrong")


def test_cli_view_shows_a_run_beside_a_replayed_one(result_file, other, tmp_path, capsys):
    beside = other.save(tmp_path / "linear.npz")
    out = tmp_path / "both.html"
    assert main(["view", str(result_file), "--beside", str(beside), "--html", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "standalone HTML written" in printed and "another terrain" not in printed
    commands = embedded_commands(out.read_text(encoding="utf-8"))
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert "/meshcat/beside/visuals/base_0" in objects
    assert "/meshcat/beside_plan/swings/0" in objects and "/meshcat/beside_trail/base" in objects
    moved = copy.copy(other)
    moved.scenario = {**other.scenario, "seed": 7}
    elsewhere = moved.save(tmp_path / "elsewhere.npz")
    assert main(["view", str(result_file), "--beside", str(elsewhere), "--html", str(out)]) == 0
    assert "walked another terrain (seed differs)" in capsys.readouterr().out
    assert main(["view", "--cycles", "1", "--beside", str(beside), "--html", str(out)]) == 2
    assert "--beside shows a second result" in capsys.readouterr().err


def test_jupyter_cell(robot, live):
    offline = mv.Viewer(robot, server=False)
    assert "srcdoc=" in offline.jupyter_cell().data
    assert live.url in live.jupyter_cell().data


def test_cli_view_writes_html_from_a_result_file(result_file, tmp_path, capsys):
    out = tmp_path / "view.html"
    assert main(["view", str(result_file), "--html", str(out), "--fps", "10"]) == 0
    assert out.is_file() and "standalone HTML written" in capsys.readouterr().out
    assert embedded_commands(out.read_text(encoding="utf-8"))[-1]["type"] == "set_animation"


def test_cli_view_replays_a_result_file(result_file, capsys):
    assert main(["view", str(result_file), "--realtime", "0", "--fps", "10", "--hold", "0"]) == 0
    out = capsys.readouterr().out
    assert "meshcat viewer at http://127.0.0.1:" in out and "replayed one_cycle.npz" in out


def test_cli_view_and_simulate_stream_live(tmp_path, capsys):
    flags = ["--cycles", "1", "--period", "1", "--dt", "5e-4", "--settle-time", "0"]
    out = tmp_path / "live.npz"
    assert main(["view", *flags, "--realtime", "0", "--hold", "0", "--out", str(out)]) == 0
    assert out.is_file()
    assert "meshcat viewer at http://127.0.0.1:" in capsys.readouterr().out
    out2 = tmp_path / "sim.npz"
    assert main(["simulate", *flags, "--viewer", "--realtime", "0", "--out", str(out2)]) == 0
    assert "meshcat viewer at http://127.0.0.1:" in capsys.readouterr().out
    assert out2.is_file()


def test_classifier_sees_a_blank_page_as_blank():
    blank = np.zeros((60, 80, 3), dtype=int) + np.round(np.asarray(vs.BACKGROUND) * 255).astype(int)
    pixels = classify(blank, vs.BACKGROUND)
    assert pixels.not_background == pixels.terrain == pixels.robot_blue == pixels.cyan == 0


# --- in a real browser -------------------------------------------------------------------------
def assert_robot_on_terrain(pixels, where: str) -> None:
    assert pixels.not_background_fraction > 0.2, f"{where}: almost blank ({pixels})"
    assert pixels.terrain_fraction > 0.15, f"{where}: no terrain ({pixels})"
    assert pixels.terrain_shades >= 5, f"{where}: terrain of one colour ({pixels})"
    assert pixels.robot_blue > 300 and pixels.robot_orange > 300, f"{where}: no robot ({pixels})"


def live_shot(chromium: str, url: str, out: Path):
    """The live page's screenshot, classified. The page gets its scene over a websocket,
    so it is captured on the clock (:func:`browser.live_screenshot`) until the terrain
    is drawn (the first captures come before the scene: a close-up of the robot), for
    up to a minute on a loaded machine; the callers then check the last capture."""

    def drawn(png: Path) -> bool:
        return classify(load_rgb(png), vs.BACKGROUND).terrain_fraction > 0.15

    shot = live_screenshot(chromium, url, out, until=drawn)
    pixels = classify(load_rgb(shot), vs.BACKGROUND)
    print(f"screenshot {shot}: {pixels}")
    return pixels


@pytest.mark.browser
def test_live_page_draws_robot_terrain_states_and_forces(live, robot, tmp_path):
    chromium = require_chromium()
    q = robot.stance().q
    # gripper 4 holds on: its force points into the ground, and the arrow still shows
    forces = np.array([[0.0, 0.0, 1.0], [0.3, 0.0, 0.8], [0.0, 0.0, 0.0], [0.0, 0.0, -1.2]])
    live.display(q, forces, [ATTACHED, SWING, DETACHED, ATTACHED])
    pixels = live_shot(chromium, live.url, tmp_path / "live.png")
    assert_robot_on_terrain(pixels, "live page")
    assert pixels.green > 30, f"no attached (green) gripper: {pixels}"
    assert pixels.yellow > 30, f"no swinging (yellow) gripper: {pixels}"
    assert pixels.red > 30, f"no detached (red) gripper: {pixels}"
    assert pixels.magenta > 30, f"no force arrows: {pixels}"
    # grippers 1 and 4 hold: the support polygon is the cyan segment between them
    assert pixels.cyan > 30, f"no support polygon (cyan): {pixels}"
    live.display(q, forces, [SWING, SWING, DETACHED, ATTACHED])  # one holds: no polygon
    alone = live_shot(chromium, live.url, tmp_path / "live_one.png")
    assert alone.cyan < 5 and alone.robot_blue > 300, f"a polygon on one gripper: {alone}"


@pytest.mark.browser
def test_exported_html_draws_and_plays_offline(result_file, tmp_path):
    from gripwalk.analysis.results import SimulationResult

    chromium = require_chromium()
    page = entry.export_html(SimulationResult.load(result_file), tmp_path / "run.html")
    seen = {}
    for t in (1.5, 2.5):  # gripper 3 swings at 1.5 s, gripper 4 at 2.5 s
        shot = screenshot(
            chromium, f"{page.as_uri()}#t={t}", tmp_path / f"html_{t}.png", budget_ms=1500
        )
        seen[t] = classify(load_rgb(shot), vs.BACKGROUND)
        print(f"screenshot {shot}: {seen[t]}")
        assert_robot_on_terrain(seen[t], f"{page.name} at t = {t} s")
        assert seen[t].yellow > 30, f"no swinging gripper at t = {t} s: {seen[t]}"
        assert seen[t].cyan > 30, f"no support polygon (cyan) at t = {t} s: {seen[t]}"
        # three grippers' markers make ~200 green pixels; the weakest edge's bar (margin
        # ~6 m/s^2 in this run: green) makes several hundred more
        assert seen[t].green > 400, f"no green weakest edge at t = {t} s: {seen[t]}"
    (x1, y1), (x2, y2) = seen[1.5].yellow_centroid, seen[2.5].yellow_centroid
    assert np.hypot(x2 - x1, y2 - y1) > 20, "the animation did not move the swinging gripper"
