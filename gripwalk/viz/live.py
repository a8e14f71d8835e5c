"""The viewer's entry points: a simulation streamed live, a replay, a standalone file.

- :func:`simulate_live`: simulate a scenario with the run shown as it goes;
- :func:`replay`: play a saved result back in a live viewer;
- :func:`export_html`: write a result as one HTML file that plays offline;
- :func:`scene_for_scenario`, :func:`load_scenario_robot`, :func:`load_result_robot`:
  the robot, terrain and plan a scenario or a result file shows.
"""

from __future__ import annotations

from pathlib import Path

from gripwalk.engine.assembly import make_robot as load_scenario_robot
from gripwalk.engine.assembly import result_scenario
from gripwalk.engine.assembly import scene as scene_for_scenario
from gripwalk.model.robot import Robot
from gripwalk.viz.meshcat_viewer import FPS, Viewer
from gripwalk.viz.pacing import check_realtime
from gripwalk.viz.viewer_style import FORCE_SCALE

__all__ = [
    "export_html",
    "load_result_robot",
    "load_scenario_robot",
    "replay",
    "scene_for_scenario",
    "simulate_live",
]


def simulate_live(
    scenario,
    viewer: Viewer | None = None,
    robot: Robot | None = None,
    realtime: float = 1.0,
    fps: float = FPS,
    animation: bool = True,
):
    """Simulate a scenario with the run streamed to a live viewer.

    The viewer shows the terrain, plan and goal first, then every ``1 / fps`` s
    of simulated time the robot, its forces and gripper states, the support
    polygon and its weakest edge (the quasi-static margin, see
    :class:`~gripwalk.viz.pacing.LiveCallback`), paced at
    ``realtime`` x real time (0: as fast as the simulation runs). Afterwards it
    shows the base's path and, with ``animation``, gets the run's animation to
    scrub in the page.

    Returns:
        ``(result, viewer)``.

    Raises:
        SimulationDivergedError: as :func:`gripwalk.engine.simulation.simulate` (the
            viewer then shows what was simulated).
    """
    from gripwalk.engine.simulation import simulate
    from gripwalk.errors import SimulationDivergedError

    check_realtime(realtime)
    if viewer is None:
        viewer = Viewer(robot)
    robot = robot if robot is not None else viewer.robot
    _, terrain, plan = scene_for_scenario(scenario, robot)
    viewer.show_scenario(scenario, terrain, plan)
    callback = viewer.live_callback(plan, realtime, scenario=scenario)
    try:
        result = simulate(
            scenario, robot=robot, terrain=terrain, callback=callback, callback_interval=1.0 / fps
        )
    except SimulationDivergedError as exc:
        if exc.result is not None:
            viewer.show_trail(exc.result.base_position)
        raise
    viewer.show_trail(result.base_position)
    viewer.show_result_frame(result, -1)
    if animation:
        viewer.set_animation(result, fps=fps, play=False)
    return result, viewer


def load_result_robot(result, scenario=None) -> Robot:
    """The robot a result was simulated with: of ``scenario`` if given (the result's,
    its moved files found: :func:`~gripwalk.engine.assembly.result_scenario`), else of the
    scenario the result carries.

    Raises:
        ResultFileError: a file the result's scenario names is missing (one line
            naming it and what to do).
    """
    return load_scenario_robot(result_scenario(result) if scenario is None else scenario)


def export_html(
    result,
    path: str | Path,
    fps: float = FPS,
    force_scale: float = FORCE_SCALE,
    robot: Robot | None = None,
    scenario=None,
    beside=None,
    beside_scenario=None,
) -> Path:
    """Write a result as one standalone HTML file that plays its animation offline.

    No server is started. ``robot`` and ``scenario``: the result's, if already loaded
    (:func:`load_result_robot`, :func:`~gripwalk.engine.assembly.result_scenario`). ``beside``: a
    second run of the robot shown beside it (:meth:`Viewer.show_beside`; its scenario
    ``beside_scenario``, if already found). Returns the path written.
    """
    scenario = result_scenario(result) if scenario is None else scenario
    robot = robot or load_result_robot(result, scenario)
    viewer = Viewer(robot, server=False, force_scale=force_scale)
    viewer.show_result(result, scenario)
    if beside is not None:
        viewer.show_beside(beside, beside_scenario)
    viewer.set_animation(result, fps=fps)
    return viewer.export_html(path)


def replay(
    result,
    realtime: float = 1.0,
    fps: float = FPS,
    viewer: Viewer | None = None,
    open: bool = False,
    animation: bool = True,
    scenario=None,
    beside=None,
    beside_scenario=None,
) -> Viewer:
    """Play a result back in a live viewer (started if not given), paced at ``realtime``;
    with ``animation``, the page also gets the animation to scrub afterwards.
    ``scenario``: the result's, if already found
    (:func:`~gripwalk.engine.assembly.result_scenario`).
    ``beside``: a second run of the robot shown beside it, as in :func:`export_html`.
    """
    scenario = result_scenario(result) if scenario is None else scenario
    if viewer is None:
        viewer = Viewer(load_result_robot(result, scenario), open=open)
    viewer.show_result(result, scenario)
    if beside is not None:
        viewer.show_beside(beside, beside_scenario)
    viewer.play(result, realtime=realtime, fps=fps)
    if animation:
        viewer.set_animation(result, fps=fps, play=False)
    return viewer
