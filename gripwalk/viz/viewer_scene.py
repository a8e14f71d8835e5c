"""The static scene of the meshcat viewer: the markers, arrows and polygon set up
once, the camera, the terrain, the graspable ground, the plan, the goal and the trail.

:class:`SceneDrawing` holds these methods of
:class:`~gripwalk.viz.meshcat_viewer.Viewer` (a base of it); their colours and sizes are
:mod:`gripwalk.viz.viewer_style`'s.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable

import numpy as np

from gripwalk.model.robot import N_LEGS
from gripwalk.viz.viewer_style import (
    ARROW_HEAD_LENGTH,
    ARROW_HEAD_RADIUS,
    ARROW_SHAFT_RADIUS,
    BACKGROUND,
    BASE_PATH_COLOR,
    FORCE_COLOR,
    GOAL_COLOR,
    GRASP_LIFT,
    GRASP_RAMP,
    MARGIN_LEVELS,
    MARKER_RADIUS,
    STATE_COLORS,
    STATE_NAMES,
    SUPPORT_COLOR,
    SWING_PATH_COLOR,
    TERRAIN_RAMP,
    TRAIL_COLOR,
    WEAKEST_RADIUS,
    hex_color,
)

with warnings.catch_warnings():
    # meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated since pyzmq 17
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat.geometry as mg
    import meshcat.transformations as tf


class SceneDrawing:
    """The static scene's methods of :class:`~gripwalk.viz.meshcat_viewer.Viewer` (a base
    of it: they draw on its ``vis``, its ``meshcat.Visualizer``)."""

    def _setup_scene(self) -> None:
        vis = self.vis
        vis["/Background"].set_property("top_color", list(BACKGROUND))
        vis["/Background"].set_property("bottom_color", list(BACKGROUND))
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        for k in range(N_LEGS):
            marker = vis[f"grippers/{k + 1}"]
            for state, name in STATE_NAMES.items():
                material = mg.MeshLambertMaterial(color=hex_color(STATE_COLORS[state]))
                marker[name].set_object(mg.Sphere(MARKER_RADIUS), material)
            arrow = vis[f"forces/{k + 1}"]
            # drawn over everything: a gripper's force often points into the ground
            material = mg.MeshLambertMaterial(
                color=hex_color(FORCE_COLOR), opacity=0.9, transparent=True, depthTest=False
            )
            arrow["shaft"].set_object(mg.Cylinder(1.0, ARROW_SHAFT_RADIUS), material)
            arrow["head"].set_object(
                mg.Cylinder(ARROW_HEAD_LENGTH, radiusTop=0.0, radiusBottom=ARROW_HEAD_RADIUS),
                material,
            )
            # edge k + 1 of the support polygon: a unit line along y, posed per frame
            # (over the scene: no depth test, and "transparent" so that three.js draws
            # it after the opaque robot and terrain)
            unit = mg.PointsGeometry(np.array([[0.0, 0.0], [-0.5, 0.5], [0.0, 0.0]], np.float32))
            material = mg.LineBasicMaterial(
                color=hex_color(SUPPORT_COLOR), transparent=True, depthTest=False
            )
            self.vis[f"support/edges/{k + 1}"].set_object(mg.Line(unit, material))
        weakest = vis["support/weakest"]
        for name, _, color in MARGIN_LEVELS:
            material = mg.MeshLambertMaterial(
                color=hex_color(color), transparent=True, depthTest=False
            )
            weakest[name].set_object(mg.Cylinder(1.0, WEAKEST_RADIUS), material)
        self.set_camera()

    def set_camera(
        self,
        target: Iterable[float] = (0.0, 0.0, 0.0),
        offset: Iterable[float] = (-0.32, -0.52, 0.34),
    ) -> None:
        """Point the camera at ``target`` from ``target + offset`` (world frame [m])."""
        target = np.asarray(list(target), dtype=float)
        dx, dy, dz = (float(c) for c in offset)
        self.vis["/Cameras/default"].set_transform(tf.translation_matrix(target))
        # the camera's parent is rotated (three.js is y-up): world (x, y, z) -> (x, z, -y)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])

    def show_terrain(self, terrain, step: int = 1) -> None:
        """The terrain as a mesh, coloured by height (:data:`TERRAIN_RAMP`)."""
        vertices, faces = terrain.mesh(step)
        z = vertices[:, 2]
        span = float(z.max() - z.min())
        u = (z - z.min()) / span if span > 0 else np.full_like(z, 0.5)
        ramp = np.asarray(TERRAIN_RAMP)
        knots = np.linspace(0.0, 1.0, len(ramp))
        colors = np.column_stack([np.interp(u, knots, ramp[:, c]) for c in range(3)])
        geometry = mg.TriangularMeshGeometry(vertices, faces, color=colors)
        self.vis["terrain"].set_object(
            geometry, mg.MeshLambertMaterial(color=0xFFFFFF, vertexColors=True)
        )

    def show_graspability(self, grasp_map, size: float | None = None) -> int:
        """The graspable nodes of a :class:`~gripwalk.world.graspability.GraspMap` as one
        points object (``graspability``), coloured by score (:data:`GRASP_RAMP`),
        :data:`GRASP_LIFT` above the ground; an empty map hides it.

        Args:
            grasp_map: the map.
            size: the points' size [m] (default: 0.8 grid cells).

        Returns:
            the number of points drawn.
        """
        xyz, score = grasp_map.points(lift=GRASP_LIFT)
        node = self.vis["graspability"]
        node.delete()
        if xyz.shape[0] == 0:
            return 0
        if size is None:
            size = 0.8 * float(grasp_map.x[1] - grasp_map.x[0])
        low, high = (np.asarray(c, dtype=float) for c in GRASP_RAMP)
        colors = low + np.clip(score, 0.0, 1.0)[:, None] * (high - low)
        geometry = mg.PointsGeometry(
            np.ascontiguousarray(xyz.T, dtype=np.float32),
            color=np.ascontiguousarray(colors.T, dtype=np.float32),
        )
        node.set_object(mg.Points(geometry, mg.PointsMaterial(size=float(size))))
        return int(xyz.shape[0])

    def show_plan(self, plan, samples_per_swing: int = 40) -> None:
        """The planned swing paths and base path (lines)."""
        self.vis["plan"].delete()
        for i, swing in enumerate(plan.swings):
            t = np.linspace(swing.t_start, swing.t_end, samples_per_swing)
            points = swing.path.evaluate(t)[0]
            self._line(f"plan/swings/{i}", points, SWING_PATH_COLOR)
        t = np.linspace(plan.base.t0, plan.base.tf, max(2, int(40 * plan.gait.cycles) + 1))
        self._line("plan/base", plan.base.evaluate(t)[0], BASE_PATH_COLOR)

    def show_goal(self, distance: float, start=(0.0, 0.0), terrain=None, width: float = 0.40):
        """The goal marker: a flag and a line across the terrain at x = start_x + distance [m]."""
        x = float(start[0]) + float(distance)
        y0 = float(start[1])
        ys = np.linspace(y0 - width / 2, y0 + width / 2, 41)
        if terrain is not None:
            zs = np.asarray(terrain.height(np.full_like(ys, x), ys), dtype=float) + 1e-3
            ground = float(terrain.height(x, y0))
        else:
            zs = np.full_like(ys, 1e-3)
            ground = 0.0
        goal = self.vis["goal"]
        goal.delete()
        material = mg.MeshLambertMaterial(color=hex_color(GOAL_COLOR))
        post_height = 0.16
        post = tf.translation_matrix([x, y0 + width / 2, ground + post_height / 2])
        goal["post"].set_object(mg.Cylinder(post_height, 0.002), material)
        goal["post"].set_transform(post @ tf.rotation_matrix(np.pi / 2, [1, 0, 0]))
        goal["flag"].set_object(mg.Box([0.002, 0.05, 0.03]), material)
        goal["flag"].set_transform(
            tf.translation_matrix([x, y0 + width / 2 - 0.025, ground + post_height - 0.015])
        )
        self._line("goal/line", np.column_stack([np.full_like(ys, x), ys, zs]), GOAL_COLOR)

    def show_trail(self, positions: np.ndarray, path: str = "trail/base") -> None:
        """A line through ``positions`` (N, 3) [m] (the base's actual path)."""
        self._line(path, np.asarray(positions, dtype=float), TRAIL_COLOR)

    def _line(self, path: str, points: np.ndarray, color) -> None:
        points = np.asarray(points, dtype=np.float32)
        geometry = mg.PointsGeometry(np.ascontiguousarray(points.T))
        self.vis[path].set_object(mg.Line(geometry, mg.LineBasicMaterial(color=hex_color(color))))

    def show_scenario(self, scenario, terrain=None, plan=None) -> tuple:
        """Terrain, plan and goal of a scenario (made from it when not given).

        Returns:
            ``(terrain, plan)``.
        """
        if terrain is None or plan is None:
            from gripwalk.engine.assembly import scene

            _, terrain, plan = scene(scenario, self.robot, terrain)
        self.title = f"gripwalk: {scenario.name}"
        self.show_terrain(terrain)
        self.show_plan(plan)
        start = plan.stance.base_position_world
        self.show_goal(scenario.goal, start[:2], terrain)
        self.set_camera(target=(start[0] + scenario.goal / 2, start[1], start[2] - 0.05))
        self.display(plan.stance.q)
        return terrain, plan
