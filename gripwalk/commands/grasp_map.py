"""``gripwalk grasp-map``: where a gripper can hold on a scenario's terrain, as an image.

Example::

    gripwalk grasp-map --seed 3 -o map.png
    gripwalk grasp-map --grip-kind palm --palm-diameter 0.05 --flatness 0.003 -o palm.pdf

The terrain and the gravity direction are the scenario's (a preset, a TOML file
and the scenario flags, as for ``simulate``); the gripper's shape comes from the
``--grip-*`` flags on top of the paper-class spine gripper
(:class:`gripwalk.world.graspability.GripperShape`). It prints the count of nodes per
reason; ``--html FILE`` also writes the map in the meshcat viewer as one HTML file.
"""

from __future__ import annotations

import argparse
import dataclasses

NAME = "grasp-map"
HELP = "draw where a gripper can hold on the terrain (graspability map) as an image"
ORDER = 35

#: The gripper shape's flags: field, metavar, help.
SHAPE_FLAGS = (
    ("palm_diameter", "M", "palm footprint diameter [m]"),
    ("spine_length", "M", "spine finger length [m] (spine kind)"),
    ("spine_depth", "M", "least bump height the spines hook [m] (spine kind)"),
    ("opening_angle", "DEG", "angle between opposite open fingers [deg] (spine kind)"),
    ("max_slope", "DEG", "steepest ground held, from 'up' against gravity [deg]"),
    ("flatness", "M", "largest relief under the palm [m] (palm kind)"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gripwalk.commands.options import add_scenario_arguments
    from gripwalk.world.graspability import GRIPPER_KINDS

    add_scenario_arguments(parser)
    parser.add_argument(
        "--out", "-o", default="grasp_map.png", help="the figure: .png, .svg or .pdf"
    )
    parser.add_argument("--html", default=None, metavar="FILE", help="also the map in meshcat")
    parser.add_argument(
        "--grip-kind",
        default="spine",
        choices=GRIPPER_KINDS,
        help="spine (holds convex bumps; default) or palm (holds flat ground)",
    )
    for name, metavar, text in SHAPE_FLAGS:
        parser.add_argument(
            f"--{name.replace('_', '-')}", type=float, default=None, metavar=metavar, help=text
        )
    parser.add_argument("--title", default=None, help="the figure's title")


def shape_from_args(args: argparse.Namespace):
    """The :class:`~gripwalk.world.graspability.GripperShape` of the flags."""
    from gripwalk.world.graspability import GripperShape

    base = GripperShape() if args.grip_kind == "spine" else GripperShape.palm()
    changes = {n: getattr(args, n) for n, _, _ in SHAPE_FLAGS if getattr(args, n) is not None}
    return dataclasses.replace(base, **changes)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from gripwalk.analysis.outputs import check_output
    from gripwalk.commands.options import scenario_from_args, written
    from gripwalk.commands.plot import PLOT_FORMATS
    from gripwalk.engine.assembly import walk_terrain
    from gripwalk.world.graspability import graspability

    shape = shape_from_args(args)
    scenario = scenario_from_args(args)
    out = check_output(args.out, PLOT_FORMATS, "--out", "figure")
    html = None if args.html is None else check_output(args.html, (".html",), "--html", "page")
    gravity = np.asarray(scenario.gravity, dtype=float)
    if not np.linalg.norm(gravity) > 0:  # no gravity: "up" is the terrain's z
        gravity = np.array([0.0, 0.0, -1.0])
    terrain = walk_terrain(scenario)  # (the run's: grown to fit the robot's walk)
    grasp_map = graspability(terrain, shape, gravity)
    print(f"{scenario.name}: {grasp_map!r}")
    print("  " + ", ".join(f"{k} {n}" for k, n in grasp_map.counts().items() if n))
    print(written(lambda p: grasp_map.figure(p, args.title), out, "--out", "figure"))
    if html is not None:
        from gripwalk.viz.meshcat_viewer import Viewer

        viewer = Viewer(server=False)
        viewer.show_terrain(terrain)
        viewer.show_graspability(grasp_map)
        viewer.title = f"gripwalk: graspability on {scenario.name}"
        print(written(viewer.export_html, html, "--html", "page"))
    return 0
