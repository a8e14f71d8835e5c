"""The meshcat viewer's colours and sizes (:class:`~gripwalk.viz.meshcat_viewer.Viewer`):
its grippers' markers, force arrows, support polygon and weakest edge, its terrain,
plan, trail, goal and graspable ground, and the levels of the acceleration margin.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from gripwalk.world.contact import GripperState

#: Length of a force arrow per newton of ground reaction force [m/N] (10 cm per N).
FORCE_SCALE = 0.1
#: Colour of a gripper's marker in each state (RGB in [0, 1]).
STATE_COLORS: dict[GripperState, tuple[float, float, float]] = {
    GripperState.ATTACHED: (0.10, 0.72, 0.22),
    GripperState.SWING: (0.98, 0.84, 0.08),
    GripperState.DETACHED: (0.90, 0.08, 0.08),
}
#: Uniform background colour of the page (RGB in [0, 1]).
BACKGROUND = (0.96, 0.96, 0.97)
#: Terrain colour ramp from the lowest to the highest point (regolith greys and browns).
TERRAIN_RAMP = ((0.33, 0.29, 0.25), (0.58, 0.51, 0.43), (0.84, 0.77, 0.65))
FORCE_COLOR = (0.80, 0.10, 0.65)
SWING_PATH_COLOR = (0.80, 0.55, 0.00)
BASE_PATH_COLOR = (0.00, 0.55, 0.70)
TRAIL_COLOR = (0.10, 0.10, 0.10)
GOAL_COLOR = (0.50, 0.20, 0.85)
#: Colours of graspable nodes from score 0 to 1 (mint to emerald green: unlit points,
#: a hue no other part of the scene has).
GRASP_RAMP = ((0.55, 1.00, 0.75), (0.00, 0.85, 0.45))
#: Height of the graspability points above the ground [m] (world z).
GRASP_LIFT = 0.002
#: Radius of the gripper state markers [m] (the URDF's gripper sphere is 0.012 m).
MARKER_RADIUS = 0.015
#: Arrow dimensions [m]: shaft radius, head length, head radius.
ARROW_SHAFT_RADIUS = 0.002
ARROW_HEAD_LENGTH = 0.012
ARROW_HEAD_RADIUS = 0.005
#: Forces below this [N] draw no arrow.
FORCE_EPSILON = 1e-9
#: Colour of the support polygon (cyan: no other part of the scene has it).
SUPPORT_COLOR = (0.00, 0.80, 0.90)
#: Height of the support polygon above the grippers [m] (world z).
SUPPORT_LIFT = 0.01
#: Radius of the weakest edge's bar [m].
WEAKEST_RADIUS = 0.003
#: The weakest edge's colour by the acceleration margin a [m/s^2]: ``(name, lowest a,
#: colour)``, the first level whose lowest a the margin reaches (red: a <= 0, the
#: stance tips or pulls its grips off; green: a >= 1 m/s^2).
MARGIN_LEVELS: tuple[tuple[str, float, tuple[float, float, float]], ...] = (
    ("green", 1.0, (0.10, 0.72, 0.22)),
    ("yellow", 0.5, (0.95, 0.80, 0.05)),
    ("orange", 0.0, (1.00, 0.50, 0.00)),
    ("red", -np.inf, (0.90, 0.08, 0.08)),
)

#: The name of each gripper state's marker in the scene (``grippers/<k>/<name>``).
STATE_NAMES = {
    GripperState.ATTACHED: "attached",
    GripperState.SWING: "swing",
    GripperState.DETACHED: "detached",
}


def margin_level(margin: float) -> str:
    """The name of the :data:`MARGIN_LEVELS` level of an acceleration margin [m/s^2]:
    the first whose lowest margin it reaches, ``orange`` only above 0 (``red`` at or
    below 0, and for NaN)."""
    if not margin > 0.0:
        return MARGIN_LEVELS[-1][0]
    return next(name for name, lowest, _ in MARGIN_LEVELS if margin >= lowest)


def hex_color(rgb: Iterable[float]) -> int:
    """An RGB colour in [0, 1] as meshcat's 0xRRGGBB integer."""
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb)
    return (r << 16) + (g << 8) + b
