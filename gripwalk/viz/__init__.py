"""Viewers at the edge of gripwalk: the meshcat viewer (live, replay, standalone HTML) and figures.

Nothing heavy is imported here: ``from gripwalk.viz import Viewer`` imports
meshcat and the viewer module on first use.

- :mod:`gripwalk.viz.meshcat_viewer`: :class:`Viewer` (the scene, frames, animations).
- :mod:`gripwalk.viz.live`: :func:`simulate_live`, :func:`replay`, :func:`export_html`.
- :mod:`gripwalk.viz.scene`: :class:`SceneRecord` (the record of the scene, standalone HTML).
- :mod:`gripwalk.viz.pacing`: :class:`LiveCallback` (a simulation streamed to a viewer).
- :mod:`gripwalk.viz.server`: the meshcat server bound to 127.0.0.1 only.
- :mod:`gripwalk.viz.figures`: matplotlib figures.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "Viewer": "gripwalk.viz.meshcat_viewer",
    "LiveCallback": "gripwalk.viz.pacing",
    "SceneRecord": "gripwalk.viz.scene",
    "simulate_live": "gripwalk.viz.live",
    "replay": "gripwalk.viz.live",
    "export_html": "gripwalk.viz.live",
    "FORCE_SCALE": "gripwalk.viz.viewer_style",
    "start_server": "gripwalk.viz.server",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'gripwalk.viz' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
