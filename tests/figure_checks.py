"""Checks that a drawn figure reads: no text runs into another, nothing is cut off."""

from __future__ import annotations

import itertools

from matplotlib.figure import Figure
from matplotlib.text import Text


def _tick_labels(fig: Figure) -> tuple[set[int], list[Text]]:
    """Every tick label's id, and those of ticks drawn (inside the view limits)."""
    every: set[int] = set()
    drawn: list[Text] = []
    for ax in fig.get_axes():
        for axis in ax._axis_map.values():  # x, y (and z of a 3-D axes)
            low, high = sorted(axis.get_view_interval())
            pad = 1e-9 * max(1.0, abs(high - low))
            for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
                inside = low - pad <= tick.get_loc() <= high + pad
                for label in (tick.label1, tick.label2):
                    every.add(id(label))
                    if inside and label.get_visible() and label.get_text().strip():
                        drawn.append(label)
    return every, drawn


def drawn_texts(fig: Figure) -> list[Text]:
    """The text artists a reader sees once ``fig`` is drawn."""
    fig.canvas.draw()
    every, texts = _tick_labels(fig)
    for text in fig.findobj(Text):
        if id(text) in every or not text.get_visible() or not text.get_text().strip():
            continue
        if text.axes is not None and not text.axes.get_visible():
            continue
        texts.append(text)
    return texts


def text_problems(fig: Figure) -> list[str]:
    """What is wrong with the text of ``fig``: pairs that overlap, texts cut off."""
    texts = drawn_texts(fig)
    renderer = fig.canvas.get_renderer()
    boxes = [(t, t.get_window_extent(renderer)) for t in texts]
    frame = fig.bbox
    problems = []
    for text, box in boxes:
        if (
            box.x0 < frame.x0 - 0.5
            or box.y0 < frame.y0 - 0.5
            or box.x1 > frame.x1 + 0.5
            or box.y1 > frame.y1 + 0.5
        ):
            problems.append(f"cut off: {text.get_text()!r} at {box.bounds} in {frame.bounds}")
    for (a, box_a), (b, box_b) in itertools.combinations(boxes, 2):
        if box_a.width == 0 or box_b.width == 0:
            continue
        dx = min(box_a.x1, box_b.x1) - max(box_a.x0, box_b.x0)
        dy = min(box_a.y1, box_b.y1) - max(box_a.y0, box_b.y0)
        if dx > 0.5 and dy > 0.5:
            problems.append(f"overlap: {a.get_text()!r} and {b.get_text()!r}")
    return problems
