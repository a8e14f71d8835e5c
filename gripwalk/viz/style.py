"""The one figure style of gripwalk: sizes that survive a two-column paper.

Every figure gripwalk draws is made at the width it is printed at, so its fonts
are printed at their size: :data:`COLUMN_WIDTH` (one column, 3.5 in) or
:data:`PAGE_WIDTH` (both columns, 7.2 in), 8 pt text (7 pt ticks and legends),
thin lines, and a constrained layout that keeps labels, legends and titles from
running into each other. Every axis label carries its unit in brackets.

Use :func:`styled` on a function that builds a figure, or :func:`new_figure`
for one figure made without pyplot::

    from gripwalk.viz.style import PAGE_WIDTH, new_figure

    fig = new_figure(PAGE_WIDTH, 3.0)
    ax = fig.add_subplot()
    ax.set_xlabel("time [s]")
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

#: One column of a two-column paper [in].
COLUMN_WIDTH = 3.5
#: Both columns of a two-column paper [in].
PAGE_WIDTH = 7.2
#: The body text of a figure [pt]; ticks and legends are one point smaller.
FONT_SIZE = 8.0
#: Resolution of raster files [dots per inch]: 300 makes a 7.2 in figure 2160 px wide.
DPI = 300

#: Matplotlib settings of the style (applied while a figure is built and saved).
RC = {
    "font.size": FONT_SIZE,
    "axes.titlesize": FONT_SIZE,
    "axes.labelsize": FONT_SIZE,
    "figure.titlesize": FONT_SIZE + 1,
    "xtick.labelsize": FONT_SIZE - 1,
    "ytick.labelsize": FONT_SIZE - 1,
    "legend.fontsize": FONT_SIZE - 1,
    "legend.title_fontsize": FONT_SIZE - 1,
    "legend.frameon": False,
    "legend.borderaxespad": 0.3,
    "legend.handlelength": 1.6,
    "lines.linewidth": 1.0,
    "lines.markersize": 4.0,
    "axes.linewidth": 0.6,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 2.5,
    "ytick.major.size": 2.5,
    "axes.titlepad": 4.0,
    "axes.labelpad": 2.0,
    "figure.dpi": 100,
    "savefig.dpi": DPI,
    "savefig.bbox": None,
    "figure.constrained_layout.h_pad": 0.03,
    "figure.constrained_layout.w_pad": 0.03,
    "pdf.fonttype": 42,  # TrueType in PDFs: editable text, accepted by publishers
    "svg.fonttype": "none",
}

F = TypeVar("F", bound=Callable)


def styled(build: F) -> F:
    """Build (and save) a figure under the style: ``build``'s text, ticks and lines
    take :data:`RC`; the figure is drawn once inside the style, so ticks made at
    draw time take it too."""

    @functools.wraps(build)
    def wrapper(*args, **kwargs):
        with plt.rc_context(RC):
            fig = build(*args, **kwargs)
            if kwargs.get("path") is None:
                fig.canvas.draw()
        return fig

    return wrapper  # type: ignore[return-value]


def new_figure(width: float = PAGE_WIDTH, height: float = 3.0, **kwargs) -> Figure:
    """A figure of ``width`` x ``height`` [in] with a constrained layout, on an Agg
    canvas (no pyplot, nothing shown); call it inside :func:`styled` or
    ``plt.rc_context(RC)``."""
    kwargs.setdefault("layout", "constrained")
    fig = Figure(figsize=(width, height), **kwargs)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path) -> None:
    """Write ``fig`` in the format of the path's suffix (.png at :data:`DPI`, .svg, .pdf)."""
    with plt.rc_context(RC):
        fig.savefig(path, dpi=DPI)
