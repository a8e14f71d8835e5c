"""``gripwalk plot RESULT.npz``: one figure of a run's forces, torques, base, tracking and margin.

Example::

    gripwalk simulate --period 1 -o run.npz
    gripwalk plot run.npz -o run.pdf --panels forces,margin --grippers 1,3

``--beside OTHER.npz`` draws a second run in a second column, each row on one
scale: an optimised gait beside the spline::

    gripwalk simulate --preset comparison-2-T1 --gait gait.toml -o optimised.npz
    gripwalk simulate --preset comparison-2-T1 -o spline.npz
    gripwalk plot optimised.npz --beside spline.npz --panels forces,swing

The format follows the suffix of ``--out`` (.png, .svg or .pdf; default: the
result's name with .png). :mod:`gripwalk.viz.run_plot` draws it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "plot"
HELP = "draw one figure of a result file: gripper forces, torques, base, tracking, margin, events"
ORDER = 30

#: The suffixes of a figure file (formats matplotlib writes without extra packages).
PLOT_FORMATS = (".png", ".svg", ".pdf")


def add_plot_arguments(parser: argparse.ArgumentParser, prefix: str = "") -> None:
    """``--panels`` and ``--grippers`` (``--plot-panels`` ... with ``prefix="plot-"``)."""
    from gripwalk.viz.panels import PANELS

    parser.add_argument(
        f"--{prefix}panels",
        default=",".join(PANELS),
        metavar="LIST",
        help=f"the panels, top to bottom, from {','.join(PANELS)} (default: all)",
    )
    parser.add_argument(
        f"--{prefix}grippers",
        default=None,
        metavar="LIST",
        help="the grippers to draw, e.g. 1,3 (default: all)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "result", metavar="RESULT", help="a result file (.npz) of `gripwalk simulate`"
    )
    parser.add_argument(
        "--out",
        "-o",
        default=None,
        help="the figure file: .png, .svg or .pdf (default: RESULT with .png)",
    )
    add_plot_arguments(parser)
    parser.add_argument("--title", default=None, help="the title (default: the run's name)")
    parser.add_argument(
        "--beside",
        default=None,
        metavar="OTHER",
        help="a second result file (.npz), drawn in a second column on the same scales",
    )


def checked_plot_options(panels: str, grippers: str | None, prefix: str = ""):
    """The panels and grippers of the command line, checked (before any work)."""
    from gripwalk.viz.panels import parse_grippers, parse_panels

    chosen = parse_panels(panels, f"--{prefix}panels")
    numbers = None if grippers is None else parse_grippers(grippers, 4, f"--{prefix}grippers")
    return chosen, numbers


def run(args: argparse.Namespace) -> int:
    from gripwalk.analysis.outputs import check_output
    from gripwalk.analysis.results import SimulationResult
    from gripwalk.commands.options import written

    panels, grippers = checked_plot_options(args.panels, args.grippers)
    out = Path(args.result).with_suffix(".png") if args.out is None else args.out
    out = check_output(out, PLOT_FORMATS, "--out", "figure")
    result = SimulationResult.load(args.result)
    beside = None if args.beside is None else SimulationResult.load(args.beside)

    def write(path):
        draw(result, panels, grippers, path, args.title, beside)

    print(written(write, out, "--out", "figure"))
    return 0


def draw(result, panels, grippers, path, title=None, beside=None) -> None:
    """Write the figure of ``result`` (and ``beside`` in a second column) to ``path``
    (and free it)."""
    from gripwalk.viz.run_plot import run_figure

    fig = run_figure(result, panels, grippers, title=title, path=path, beside=beside)
    fig.clear()
