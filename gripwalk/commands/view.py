"""``gripwalk view``: the robot in the browser (meshcat), live or replayed, or as one HTML file.

- ``gripwalk view [SCENARIO] [scenario flags]``: simulate and stream the run live
  to the viewer, paced by ``--realtime`` (1: real time, 0: as fast as it runs).
- ``gripwalk view result.npz``: replay a result file, from any folder (it holds its
  robot's and terrain's files absolute); a file that moved since the run is given
  its new place with ``--urdf``, ``--legs`` or ``--terrain``, and a missing one is
  one line naming it.
- ``--html out.html``: write one standalone HTML file that plays the run's
  animation offline (no server is started).
- ``gripwalk view run.npz --beside other.npz``: a second run of the same robot beside
  the replayed one, as a translucent ghost with its planned swings (an optimised
  gait beside the spline; :mod:`gripwalk.viz.beside`).

The server listens on 127.0.0.1 only; open the printed URL in a browser on
this machine (or forward the port, e.g. ``ssh -L 7000:127.0.0.1:7000``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

NAME = "view"
HELP = "show a walk in the browser (meshcat): live, replayed, or as one HTML file"
ORDER = 30


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gripwalk.commands.options import add_scenario_arguments, add_viewer_arguments

    add_scenario_arguments(parser)
    for action in parser._actions:
        if action.dest == "scenario":
            action.help = "a result file (.npz) to replay, or a scenario as for `simulate`"
        elif action.dest in ("urdf", "legs", "terrain"):
            action.help = (action.help or "") + "; with a result file: its new place, if it moved"
    add_viewer_arguments(parser)
    parser.add_argument(
        "--html", default=None, metavar="FILE", help="write a standalone HTML file and exit"
    )
    parser.add_argument(
        "--beside",
        default=None,
        metavar="OTHER",
        help="with a result file: a second result of the same robot, shown beside it as a "
        "translucent ghost",
    )
    parser.add_argument("--out", "-o", default=None, help="also save the simulated result (.npz)")
    parser.add_argument("--fps", type=float, default=30.0, help="frames per simulated second")
    parser.add_argument(
        "--force-scale",
        type=float,
        default=0.1,
        metavar="M_PER_N",
        help="force arrow length per newton [m/N] (default 0.1: 10 cm per N)",
    )
    parser.add_argument("--open", action="store_true", help="open the page in a web browser")
    parser.add_argument(
        "--wait", action="store_true", help="wait for a browser to open the page before playing"
    )
    parser.add_argument(
        "--hold",
        type=float,
        default=None,
        metavar="SECONDS",
        help="keep serving the page this long afterwards (default: until Ctrl-C; 0: exit)",
    )


def run(args: argparse.Namespace) -> int:
    from gripwalk.analysis.outputs import check_output
    from gripwalk.commands.options import written
    from gripwalk.errors import ConfigurationError
    from gripwalk.viz import live
    from gripwalk.viz import meshcat_viewer as mv

    source = args.scenario
    replaying = source is not None and source.endswith(".npz")
    html = out = None
    if replaying and args.out is not None:
        raise ConfigurationError(
            f"--out saves a simulated result; a replay of {source!r} simulates nothing"
        )
    if args.beside is not None and not replaying:
        raise ConfigurationError(
            "--beside shows a second result beside a replayed one; give a result file "
            "(.npz) first: gripwalk view RUN.npz --beside OTHER.npz"
        )
    beside = beside_scenario = None
    if replaying:  # a bad result file is reported before the outputs are
        from gripwalk.analysis.results import SimulationResult
        from gripwalk.engine.assembly import result_scenario

        result = SimulationResult.load(source)
        moved = {name: getattr(args, name) for name in ("urdf", "legs", "terrain")}
        scenario = result_scenario(result, source, **moved)
        if args.beside is not None:
            beside = SimulationResult.load(args.beside)
            beside_scenario = result_scenario(beside, args.beside, **moved)
            _note_other_terrain(scenario, beside_scenario, args.beside)
    else:
        from gripwalk.commands.options import scenario_from_args

        scenario = scenario_from_args(args)
    if args.html is not None:
        html = check_output(args.html, (".html",), "--html", "standalone HTML file")
    if args.out is not None:
        out = check_output(args.out, (".npz",), "--out", "result file")

    # what the page shows of the run's scenario and of a run beside it
    shown = {"scenario": scenario, "beside": beside, "beside_scenario": beside_scenario}

    def export(result, robot=None):
        def write(path):
            live.export_html(
                result, path, fps=args.fps, force_scale=args.force_scale, robot=robot, **shown
            )

        return written(write, html, "--html", "standalone HTML")

    if replaying:
        if html is not None:
            print(export(result))
            return 0
        viewer = mv.Viewer(live.load_result_robot(result, scenario), force_scale=args.force_scale)
        _announce(viewer, args)
        live.replay(result, realtime=args.realtime, fps=args.fps, viewer=viewer, **shown)
        print(f"replayed {Path(source).name}: {result.time[-1]:.3f} s simulated")
        _hold(viewer, args.hold)
        return 0

    if html is not None:
        from gripwalk.engine.simulation import simulate

        robot = live.load_scenario_robot(scenario)
        result = simulate(scenario, robot=robot)
        print(result.format_summary())
        if out is not None:
            print(written(result.save, out, "--out", "result"))
        print(export(result, robot))
        return 0
    viewer = mv.Viewer(live.load_scenario_robot(scenario), force_scale=args.force_scale)
    _announce(viewer, args)
    result, _ = live.simulate_live(scenario, viewer=viewer, realtime=args.realtime, fps=args.fps)
    print(result.format_summary())
    if out is not None:
        print(written(result.save, out, "--out", "result"))
    _hold(viewer, args.hold)
    return 0


def _note_other_terrain(scenario, other, source: str) -> None:
    """One line when the run beside walked another terrain than the one shown."""
    import dataclasses

    keys = ["seed"] + [f.name for f in dataclasses.fields(scenario) if f.name.startswith("terrain")]
    differ = [k for k in keys if getattr(scenario, k) != getattr(other, k)]
    if differ:
        print(
            f"note: {source} walked another terrain ({', '.join(differ)} "
            f"{'differs' if len(differ) == 1 else 'differ'}); its "
            "ghost is shown on this run's terrain"
        )


def _announce(viewer, args: argparse.Namespace) -> None:
    print(f"meshcat viewer at {viewer.url}")
    if args.open:
        viewer.open()
    if args.wait:
        print("waiting for a browser to open the page ...", flush=True)
        viewer.wait()


def _hold(viewer, seconds: float | None) -> None:
    """Keep the server up for ``seconds`` (None: until Ctrl-C), then stop it."""
    try:
        if seconds is None:
            print(f"serving {viewer.url}; Ctrl-C to stop", flush=True)
            while viewer.server is not None and viewer.server.running():
                time.sleep(0.5)
        elif seconds > 0:
            time.sleep(seconds)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
