"""The stability margins of a run's logged samples in the kernel (``margins.cpp``).

:func:`margin_series` is :func:`gripwalk.analysis.stability.margin_series` in compiled
code, which the driver asks for after the loop (through the native stepper's
``margins``).
"""

from __future__ import annotations

import numpy as np

from gripwalk.analysis.stability import series_arguments
from gripwalk.engine.native.arrays import doubles, ptr
from gripwalk.engine.native.library import LONGLONG_P, UBYTE_P, NativeError, load


def margin_series(
    com, grippers, grasping, mass, gravity, holding_force, acceleration
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`gripwalk.analysis.stability.margin_series` in compiled code (``margins.cpp``): its
    arguments, its checks and errors, its numbers (its operations in its order; bit
    for bit with numpy on x86-64), in arrays of its dtypes.

    Returns:
        ``(tumble (N,) [m], acceleration margin (N,) [m/s^2], weakest edge (N, 2))``,
        or None for arguments of other shapes than com (N, 3), grippers (N, n, 3),
        grasping (N, n), gravity (3,), acceleration (N, 3) and a mass of one number
        (margin_series broadcasts those, or raises, as numpy does).

    Raises:
        ConfigurationError: as margin_series (:func:`gripwalk.analysis.stability.series_arguments`).
        NativeError: the kernel is not built or does not load.
    """
    com, points, held, holding = series_arguments(com, grippers, grasping, mass, holding_force)
    samples, n = held.shape
    gravity = np.asarray(gravity, dtype=float)
    acceleration = np.asarray(acceleration, dtype=float)
    if (
        com.shape != (samples, 3)
        or points.shape != (samples, n, 3)
        or gravity.shape != (3,)
        or acceleration.shape != (samples, 3)
        or np.ndim(mass) != 0
    ):
        return None
    lib = load()
    com, points, gravity, acceleration = map(doubles, (com, points, gravity, acceleration))
    holding, held = doubles(holding), np.ascontiguousarray(held).view(np.uint8)
    tumble, margin = np.empty(samples), np.empty(samples)
    edges = np.empty((samples, 2), dtype=np.int64)  # margin_series's dtype=int
    code = lib.gw_margins(
        samples,
        n,
        ptr(com),
        ptr(points),
        ptr(held, UBYTE_P),
        float(mass),
        ptr(gravity),
        ptr(holding),
        ptr(acceleration),
        ptr(tumble),
        ptr(margin),
        ptr(edges, LONGLONG_P),
    )
    if code != 0:
        raise NativeError("the native margins failed (out of memory)")
    return tumble, margin, edges
