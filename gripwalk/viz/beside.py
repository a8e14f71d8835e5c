"""A second run of the same robot beside the one shown: ``gripwalk view RUN.npz --beside
OTHER.npz``, an optimised gait beside the spline.

The second run is drawn as a translucent ghost of the robot (its own copy of the
URDF's visuals, in :data:`GHOST_COLOR`), with its planned swing paths and its
base's actual path in :data:`GHOST_PATH_COLOR`, on the first run's terrain. In
every frame (live replay, animation, standalone file) the ghost stands where its
run was at the same simulated time (its last sample once it ended; a ghost that
walks longer goes on, the first run held at its last sample).

The scene's paths (under ``/meshcat``): ``beside/visuals/<geometry>`` the ghost,
``beside_plan/swings/<i>`` its planned swings, ``beside_trail/base`` its base path.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gripwalk.errors import ConfigurationError

#: The ghost's colour (RGBA in [0, 1]: a translucent slate blue).
GHOST_COLOR = (0.35, 0.45, 0.85, 0.35)
#: The colour of the ghost's swing paths and base path.
GHOST_PATH_COLOR = (0.35, 0.45, 0.85)
#: The ghost's root in the scene.
GHOST_ROOT = "beside"


class Ghost:
    """The second run's robot in a :class:`~gripwalk.viz.meshcat_viewer.Viewer`.

    Args:
        viewer: the viewer (its model, visuals and scene are shared).
        result: the second run (of the viewer's robot: as many joints).
        label: what the legend calls it.

    Raises:
        ConfigurationError: a run of another robot.
    """

    def __init__(self, viewer, result, label: str) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        q = np.asarray(result.q, dtype=float)
        if q.ndim != 2 or q.shape[1] != viewer.model.nq:
            raise ConfigurationError(
                f"{label} is a run of another robot ({q.shape[-1]} configuration values, the "
                f"robot shown has {viewer.model.nq}); runs shown beside each other must be "
                "of one robot"
            )
        self.result = result
        self.label = label
        self.time = np.asarray(result.time, dtype=float)
        self.model = viewer.model
        self.visual_model = viewer.visual_model
        self.data = self.model.createData()
        self.visual_data = self.visual_model.createData()
        visualizer = MeshcatVisualizer(
            self.model, None, self.visual_model, data=self.data, visual_data=self.visual_data
        )
        visualizer.initViewer(viewer=viewer.vis)
        visualizer.loadViewerModel(rootNodeName=GHOST_ROOT, visual_color=list(GHOST_COLOR))
        self.paths = [
            visualizer.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            for obj in self.visual_model.geometryObjects
        ]
        self.scales = list(viewer._visual_scales)

    def index_at(self, t: float) -> int:
        """The ghost run's last sample at or before ``t`` [s] (its first before it starts)."""
        return int(np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, len(self.time) - 1))

    def commands(self, t: float) -> list[tuple]:
        """The ghost's visuals posed as its run was at time ``t``: ``("pose", path, T,
        scale)`` items, the same paths in every frame."""
        q = np.asarray(self.result.q[self.index_at(t)], dtype=float)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.visual_data)
        return [
            ("pose", path, self.visual_data.oMg[i].homogeneous, self.scales[i])
            for i, path in enumerate(self.paths)
        ]
