"""The meshcat viewer: the robot live in the browser, replays and standalone HTML files.

The scene, under meshcat's root ``/meshcat``:

==================================  ==========================================================
path                                what
==================================  ==========================================================
``robot/visuals/<geometry>``        the robot's URDF visuals (Pinocchio ``MeshcatVisualizer``)
``terrain``                         the terrain mesh, vertex colours by height
``grippers/<k>/<state>``            a sphere on gripper k (1..4), shown in its state's colour:
                                    ``attached`` green, ``swing`` yellow, ``detached`` red
``forces/<k>``                      gripper k's ground reaction force as an arrow (shaft and
                                    head) from the gripper along the force, of length
                                    ``force_scale * |F|`` (:data:`FORCE_SCALE`, 0.1 m per N),
                                    drawn over the scene (the force of a gripper that
                                    holds on points into the ground)
``support/edges/<i>``               edge i (1..4) of the support polygon: a line through the
                                    grasping (attached) grippers in leg order, closed,
                                    :data:`SUPPORT_LIFT` above them, in
                                    :data:`SUPPORT_COLOR`, drawn over the scene; an edge the
                                    stance lacks is hidden (two grippers: one edge; fewer:
                                    none)
``support/weakest/<level>``         the weakest edge of the gravito-inertial acceleration
                                    margin (:mod:`gripwalk.analysis.stability`), a thicker bar,
                                    shown in its level's colour (:data:`MARGIN_LEVELS`:
                                    ``green`` >= 1 m/s^2, ``yellow``, ``orange``, ``red`` at
                                    or below 0); hidden with fewer than two grasping
                                    grippers or without a margin
``plan/swings/<i>``                 the planned swing paths (lines)
``plan/base``                       the planned base path (line)
``trail/base``                      the base's actual path (line; after a run and in replays)
``goal``                            the goal: a flag and a line across the terrain, at
                                    ``goal_distance`` ahead of the start
``beside``, ``beside_plan``,        a second run of the robot as a translucent ghost, its
``beside_trail``                    planned swings and its base path
                                    (:meth:`Viewer.show_beside`, :mod:`gripwalk.viz.beside`)
``graspability``                    the graspable nodes of a
                                    :class:`~gripwalk.world.graspability.GraspMap`: one points
                                    object, :data:`GRASP_LIFT` above the ground, coloured
                                    by score from :data:`GRASP_RAMP`'s first colour (0) to
                                    its last (1) (:meth:`Viewer.show_graspability`)
==================================  ==========================================================

meshcat puts the object of ``set_object(path)`` at ``path/<object>`` and keeps
``path`` a plain group; every moving part here is posed (``set_transform``) and
shown or hidden (``visible``) at such a group. Animations bind to these groups,
so they survive the order in which a page receives the scene.

Every moving part is a fixed object posed per frame, never re-created: a force
arrow is a unit shaft and head, a polygon edge a unit line and the weakest edge a
unit bar, each scaled to its length by its group's transform. A frame thus costs
a few ``set_transform`` and ``visible`` commands (those that changed), and the
same commands key the animations of replays and HTML files (meshcat animates
transforms and properties, not geometry).

The margins come with the frame: a result's logged ``acceleration_margin`` and
``weakest_edge`` in replays and animations (:meth:`Viewer.show_result_frame`,
:meth:`Viewer.animation`); computed live by
:class:`~gripwalk.viz.pacing.LiveCallback` from the stance (see there).

Live, the viewer is touched only in :class:`~gripwalk.viz.pacing.LiveCallback`,
the ``callback`` of :func:`gripwalk.engine.simulation.simulate`; a simulation without a
viewer never sees it. The server is :mod:`gripwalk.viz.server` (loopback only);
:mod:`gripwalk.viz.live` has the entry points (:func:`~gripwalk.viz.live.simulate_live`,
:func:`~gripwalk.viz.live.replay`, :func:`~gripwalk.viz.live.export_html`).

Every command the viewer sends is also kept in its
:class:`~gripwalk.viz.scene.SceneRecord`; the
record gives the standalone HTML file (:meth:`Viewer.static_html`) with the
meshcat page, the scene and the animation inlined, and works with no server
(``Viewer(server=False)``). The file plays the animation when opened; ``run.html#t=1.5``
opens it paused at t = 1.5 s of simulated time.

This module holds :class:`Viewer`'s life, frames, replays and animations; the static
scene's methods are :class:`~gripwalk.viz.viewer_scene.SceneDrawing`'s, the standalone
page's and the notebook cell's :class:`~gripwalk.viz.viewer_pages.ViewerPages`' (both
bases of it), and the colours and sizes are :mod:`gripwalk.viz.viewer_style`'s
(:data:`FORCE_SCALE`, :data:`STATE_COLORS`, :data:`BACKGROUND` and :data:`MARGIN_LEVELS`
import from here too).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pinocchio as pin

from gripwalk import moved
from gripwalk.analysis.stability import Margins
from gripwalk.errors import ModelError
from gripwalk.model.frames import frame_id
from gripwalk.model.robot import N_LEGS, Robot, mesh_package_dirs
from gripwalk.viz.pacing import LiveCallback, Pacer, check_realtime, frame_indices
from gripwalk.viz.scene import SceneRecord, Window
from gripwalk.viz.server import ServerProcess, ViewerError, start_server
from gripwalk.viz.viewer_pages import ViewerPages
from gripwalk.viz.viewer_scene import SceneDrawing
from gripwalk.viz.viewer_style import (
    ARROW_HEAD_LENGTH,
    BACKGROUND,
    FORCE_EPSILON,
    FORCE_SCALE,
    MARGIN_LEVELS,
    STATE_COLORS,
    STATE_NAMES,
    SUPPORT_LIFT,
    margin_level,
)
from gripwalk.world.contact import GripperState

with warnings.catch_warnings():
    # meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated since pyzmq 17
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.transformations as tf
    from meshcat.animation import Animation
    from meshcat.commands import SetAnimation
    from pinocchio.visualize import MeshcatVisualizer

__all__ = [
    "BACKGROUND",
    "FORCE_SCALE",
    "MARGIN_LEVELS",
    "STATE_COLORS",
    "Viewer",
    "ViewerError",
]

#: Default frame rate of animations and replays [frames/s].
FPS = 30.0


def _segment(path: str, a: np.ndarray | None, b: np.ndarray | None) -> list[tuple]:
    """The commands posing a unit segment along local y (centred at the origin) from
    a to b; hidden (and shrunk) when a or b is None or they coincide."""
    length = 0.0 if a is None or b is None else float(np.linalg.norm(b - a))
    if length <= 1e-9:
        tiny = 1e-6
        return [("visible", path, False), ("pose", path, np.eye(4), (tiny, tiny, tiny))]
    placement = tf.translation_matrix(0.5 * (a + b))
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), (b - a) / length)
    placement[:3, :3] = rotation.matrix()
    return [("visible", path, True), ("pose", path, placement, (1.0, length, 1.0))]


def result_margins(result, index: int) -> Margins | None:
    """The logged margins of a result's sample (None in a result without them)."""
    acceleration = getattr(result, "acceleration_margin", None)
    edge = getattr(result, "weakest_edge", None)
    if acceleration is None or edge is None:
        return None
    tumble = getattr(result, "tumble_margin", None)
    return Margins(
        float("nan") if tumble is None else float(tumble[index]),
        float(acceleration[index]),
        (int(edge[index][0]), int(edge[index][1])),
    )


# --- the viewer ----------------------------------------------------------------------------
class Viewer(SceneDrawing, ViewerPages):
    """The robot, its terrain, plan and forces in meshcat.

    Args:
        robot: the robot (its URDF gives the visuals); the paper's quadruped if None.
        server: start a loopback meshcat server (:mod:`gripwalk.viz.server`) to
            watch live in a browser; with False, the scene is only recorded (for
            :meth:`static_html` and :meth:`export_html`).
        open: open the page in the default web browser.
        force_scale: force arrow length per newton [m/N].

    Attributes:
        robot: the robot.
        record: the :class:`SceneRecord` of everything sent.
        visualizer: the Pinocchio ``MeshcatVisualizer`` of the robot.
        vis: the ``meshcat.Visualizer``.
        model, collision_model, visual_model: the Pinocchio models built from the URDF
            (``pin.buildModelsFromUrdf`` with a free-flyer root).
    """

    def __init__(
        self,
        robot: Robot | None = None,
        *,
        server: bool = True,
        open: bool = False,
        force_scale: float = FORCE_SCALE,
    ) -> None:
        from gripwalk.errors import require

        require(
            np.isfinite(force_scale) and force_scale > 0,
            f"force_scale must be a number > 0 [m/N], got {force_scale!r}",
        )
        if robot is None:
            from gripwalk.model.robot import load_robot

            robot = load_robot()
        self.robot = robot
        self.force_scale = float(force_scale)
        self.record = SceneRecord()
        self._server = start_server() if server else None
        self._window = Window(self.record, self._server)
        self.vis = meshcat.Visualizer(window=self._window)
        urdf = Path(robot.urdf_path)
        try:
            self.model, self.collision_model, self.visual_model = pin.buildModelsFromUrdf(
                str(urdf), mesh_package_dirs(urdf), pin.JointModelFreeFlyer()
            )
        except ValueError as exc:  # a mesh that is nowhere to be found
            raise ModelError(
                f"robot description {urdf}: cannot load its visuals ({exc}); put the "
                "package its package:// paths name in a folder above the URDF or in "
                "ROS_PACKAGE_PATH"
            ) from None
        self.data = self.model.createData()
        self.visual_data = self.visual_model.createData()
        self.visualizer = MeshcatVisualizer(
            self.model, None, self.visual_model, data=self.data, visual_data=self.visual_data
        )
        self.visualizer.initViewer(viewer=self.vis)
        self.visualizer.loadViewerModel(rootNodeName="robot")
        # (by frames.frame_id: a name that a joint's frame shares, as ANYmal C's, is
        # the link's)
        self._gripper_frames = [frame_id(self.model, leg.gripper_frame) for leg in robot.legs]
        self._visual_paths = [
            self.visualizer.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            for obj in self.visual_model.geometryObjects
        ]
        self._visual_scales = [
            None if np.allclose(obj.meshScale, 1.0) else tuple(float(s) for s in obj.meshScale)
            for obj in self.visual_model.geometryObjects
        ]
        self._sent: dict[tuple[str, str], object] = {}
        self._shared: set[str] = set()
        self._ghost = None  # a second run beside this one (show_beside)
        self.title = "gripwalk"
        self._setup_scene()
        self.display(robot.stance().q)
        if open:
            self.open()

    # --- lifetime ---------------------------------------------------------------------
    @property
    def url(self) -> str | None:
        """The page to open (``http://127.0.0.1:PORT/static/``), None without a server."""
        return self._window.web_url

    @property
    def server(self) -> ServerProcess | None:
        """The loopback server process, if any."""
        return self._server

    def open(self) -> Viewer:
        """Open the page in the default web browser."""
        self._window.open()
        return self

    def wait(self, timeout: float | None = None) -> None:
        """Block until a browser has the page open (needs a server)."""
        self._window.wait(timeout)

    def close(self) -> None:
        """Disconnect and stop the server (idempotent)."""
        self._window.close()
        if self._server is not None:
            self._server.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        where = self.url if self.url is not None else "no server"
        return f"Viewer({self.robot.name or 'robot'}, {where}, {len(self.record.paths)} paths)"

    # --- one frame ---------------------------------------------------------------------
    def frame_commands(
        self,
        q: np.ndarray,
        gripper_force: np.ndarray | None = None,
        gripper_state: Iterable[int] | None = None,
        margins: Margins | None = None,
    ) -> list[tuple]:
        """What one frame changes: ``("pose", path, T (4, 4), scale or None)`` and
        ``("visible", path, bool)`` items, paths relative to ``/meshcat``. Every frame
        has the same items (paths and kinds), whatever it shows.

        Args:
            q: configuration (nq,).
            gripper_force: (4, 3) ground reaction forces, world frame [N] (no arrows if None).
            gripper_state: 4 :class:`~gripwalk.world.contact.GripperState` values (all
                attached if None); the attached ones make the support polygon.
            margins: the stance's :class:`~gripwalk.analysis.stability.Margins` (only
                ``acceleration`` and ``edge`` are read): the weakest edge and its
                colour; no weakest edge if None, NaN or ``edge == (0, 0)``.
        """
        q = np.asarray(q, dtype=float)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.visual_data)
        out: list[tuple] = []
        for i, path in enumerate(self._visual_paths):
            out.append(("pose", path, self.visual_data.oMg[i].homogeneous, self._visual_scales[i]))
        states = (
            [GripperState.ATTACHED] * N_LEGS
            if gripper_state is None
            else [GripperState(int(s)) for s in gripper_state]
        )
        forces = None if gripper_force is None else np.asarray(gripper_force, dtype=float)
        positions = []
        for k, frame in enumerate(self._gripper_frames):
            position = self.data.oMf[frame].translation.copy()
            positions.append(position)
            out.append(("pose", f"grippers/{k + 1}", tf.translation_matrix(position), None))
            for state, name in STATE_NAMES.items():
                out.append(("visible", f"grippers/{k + 1}/{name}", states[k] == state))
            out.extend(self._arrow(k, position, None if forces is None else forces[k]))
        out.extend(self._support(positions, states, margins))
        return out

    def _support(self, positions, states, margins: Margins | None) -> list[tuple]:
        """The support polygon's edges and the weakest edge (module doc)."""
        lift = np.array([0.0, 0.0, SUPPORT_LIFT])
        held = [k for k in range(N_LEGS) if states[k] == GripperState.ATTACHED]
        corners = [positions[k] + lift for k in held]
        if len(corners) > 2:
            edges = list(zip(corners, corners[1:] + corners[:1], strict=True))
        else:  # two grippers: one edge (the polygon is a segment); fewer: none
            edges = [(corners[0], corners[1])] if len(corners) == 2 else []
        out: list[tuple] = []
        for i in range(N_LEGS):
            a, b = edges[i] if i < len(edges) else (None, None)
            out.extend(_segment(f"support/edges/{i + 1}", a, b))
        a = b = None
        level = None
        if margins is not None and len(held) >= 2 and np.isfinite(margins.acceleration):
            first, second = (int(g) for g in margins.edge)
            if 1 <= first <= N_LEGS and 1 <= second <= N_LEGS:
                a, b = positions[first - 1] + lift, positions[second - 1] + lift
                level = margin_level(float(margins.acceleration))
        out.extend(_segment("support/weakest", a, b))
        for name, _, _ in MARGIN_LEVELS:
            out.append(("visible", f"support/weakest/{name}", name == level))
        return out

    def _arrow(self, k: int, position: np.ndarray, force: np.ndarray | None) -> list[tuple]:
        """Gripper k's force arrow: hidden (and shrunk) when there is no force."""
        path = f"forces/{k + 1}"
        norm = 0.0 if force is None else float(np.linalg.norm(force))
        placement = tf.translation_matrix(position)
        if norm <= FORCE_EPSILON:
            tiny = 1e-6
            return [
                ("visible", path, False),
                ("pose", path, placement, None),
                ("pose", f"{path}/shaft", np.eye(4), (1.0, tiny, 1.0)),
                ("pose", f"{path}/head", np.eye(4), (tiny, tiny, tiny)),
            ]
        length = self.force_scale * norm
        head = min(ARROW_HEAD_LENGTH, length)
        shaft = max(length - head, 1e-6)
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), force / norm)
        placement[:3, :3] = rotation.matrix()  # the arrow's local y axis along the force
        head_scale = head / ARROW_HEAD_LENGTH
        return [
            ("visible", path, True),
            ("pose", path, placement, None),
            ("pose", f"{path}/shaft", tf.translation_matrix([0, shaft / 2, 0]), (1.0, shaft, 1.0)),
            (
                "pose",
                f"{path}/head",
                tf.translation_matrix([0, shaft + head / 2, 0]),
                (head_scale, head_scale, head_scale),
            ),
        ]

    def apply(self, commands: Iterable[tuple], force: bool = False) -> int:
        """Send frame commands to the scene, skipping values already there.

        Returns:
            how many commands were sent.
        """
        sent = 0
        for kind, path, *value in commands:
            key = (kind, path)
            if kind == "pose":
                matrix, scale = value
                if scale is not None:
                    matrix = matrix @ np.diag([*scale, 1.0])
                last = self._sent.get(key)
                if not force and last is not None and np.array_equal(last, matrix):
                    continue
                self.vis[path].set_transform(matrix)
                self._sent[key] = matrix
            else:
                (visible,) = value
                if not force and self._sent.get(key) == bool(visible):
                    continue
                self.vis[path].set_property("visible", bool(visible))
                self._sent[key] = bool(visible)
            sent += 1
        self._window.flush()
        return sent

    def display(self, q, gripper_force=None, gripper_state=None, margins=None) -> None:
        """Show the robot at ``q`` with its gripper forces (4, 3) [N], states and the
        support polygon (its weakest edge from ``margins``, see :meth:`frame_commands`)."""
        self.apply(self.frame_commands(q, gripper_force, gripper_state, margins))

    def result_frame_commands(self, result, index: int, t: float | None = None) -> list[tuple]:
        """:meth:`frame_commands` of one logged sample of a result, with its logged
        margins, and the run beside it (:meth:`show_beside`) at time ``t`` [s] (the
        sample's time if None)."""
        out = self.frame_commands(
            result.q[index],
            result.gripper_force[index],
            result.gripper_state[index],
            result_margins(result, index),
        )
        if self._ghost is not None:
            out.extend(self._ghost.commands(float(result.time[index] if t is None else t)))
        return out

    def _frames(self, result, fps: float) -> list[tuple[int, float]]:
        """``(sample index, time [s])`` of each frame: the result's samples nearest a
        1 / fps grid, then, while a run beside it goes on longer, its last sample at
        the later times of the grid."""
        time = np.asarray(result.time, dtype=float)
        frames = [(int(i), float(time[i])) for i in frame_indices(time, fps)]
        if self._ghost is not None and len(time):
            end, last = float(self._ghost.time[-1]), len(time) - 1
            later = np.arange(time[-1] + 1.0 / fps, end + 0.5 / fps, 1.0 / fps)
            frames += [(last, float(t)) for t in later]
        return frames

    def show_beside(self, result, scenario=None, label: str | None = None) -> None:
        """Show a second run of this robot beside the one shown: a translucent ghost
        posed at each frame's time, its planned swings and its base path
        (:mod:`gripwalk.viz.beside`). ``scenario``: the run's, if already found
        (:func:`~gripwalk.engine.assembly.result_scenario`).

        Raises:
            ConfigurationError: a run of another robot.
        """
        from gripwalk.engine.assembly import result_scenario, scene
        from gripwalk.viz.beside import GHOST_PATH_COLOR, Ghost

        scenario = result_scenario(result) if scenario is None else scenario
        ghost = Ghost(self, result, label or scenario.name)
        _, _, plan = scene(scenario, self.robot)
        self.vis["beside_plan"].delete()
        for i, swing in enumerate(plan.swings):
            t = np.linspace(swing.t_start, swing.t_end, 40)
            self._line(f"beside_plan/swings/{i}", swing.path.evaluate(t)[0], GHOST_PATH_COLOR)
        self._line("beside_trail/base", np.asarray(result.base_position), GHOST_PATH_COLOR)
        self._ghost = ghost
        self.apply(ghost.commands(float(ghost.time[-1])))

    def show_result_frame(self, result, index: int = -1) -> None:
        """Show one logged sample of a :class:`~gripwalk.analysis.results.SimulationResult`, with
        the support polygon and the weakest edge of its logged margins."""
        self.apply(self.result_frame_commands(result, index))

    # --- live and replay ---------------------------------------------------------------
    def live_callback(
        self, plan=None, realtime: float = 1.0, scenario=None, gripper=None
    ) -> LiveCallback:
        """A ``callback(t, q, gripper_force)`` for :func:`gripwalk.engine.simulation.simulate`
        (with ``scenario``, it computes the stability margins it shows; see
        :class:`~gripwalk.viz.pacing.LiveCallback`)."""
        return LiveCallback(self, plan, realtime, scenario=scenario, gripper=gripper)

    def show_result(self, result, scenario=None) -> None:
        """Terrain, plan and goal of a result's scenario (``scenario`` if given: the
        result's with its moved files, :func:`~gripwalk.engine.assembly.result_scenario`), its
        base path and last frame."""
        from gripwalk.engine.assembly import result_scenario

        scenario = result_scenario(result) if scenario is None else scenario
        self.show_scenario(scenario)
        self.show_trail(result.base_position)
        self.show_result_frame(result, -1)

    def play(self, result, realtime: float = 1.0, fps: float = FPS) -> int:
        """Stream a result's frames to the viewer, paced at ``realtime`` x real time
        (0: as fast as they go), and on while a run beside it goes on longer. Returns
        the number of frames shown."""
        check_realtime(realtime)
        frames = self._frames(result, fps)
        pace = Pacer(realtime)
        for i, t in frames:
            self.apply(self.result_frame_commands(result, i, t))
            pace(t)
        return len(frames)

    def animation(self, result, fps: float = FPS) -> Animation:
        """A meshcat animation of a result, one keyframe every 1 / fps s of simulated time."""
        anim = Animation(default_framerate=fps)
        start = float(result.time[0])
        for i, t in self._frames(result, fps):
            frame = int(round((t - start) * fps))
            cmds = self.result_frame_commands(result, i, t)
            at = anim.at_frame(self.vis, frame)
            for kind, path, *value in cmds:  # every frame keys the same tracks
                node = at[path]
                if kind == "pose":
                    matrix, scale = value
                    node.set_transform(matrix)
                    if scale is not None:
                        node.set_property("scale", "vector3", [float(c) for c in scale])
                else:
                    node.set_property("visible", "boolean", bool(value[0]))
        return anim

    def set_animation(self, result, fps: float = FPS, play: bool = True, repetitions: int = 1):
        """Send a result's animation to the viewer (play, pause and scrub it in the page)."""
        anim = self.animation(result, fps)
        self._window.send(SetAnimation(anim, play=play, repetitions=repetitions))
        return anim


def __getattr__(name: str) -> object:
    # the viewer's colours and sizes, in gripwalk.viz.viewer_style since 0.2 (gripwalk.moved)
    return moved.moved_name(__name__, name)
