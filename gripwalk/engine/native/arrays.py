"""The numpy arrays that go into the kernel's calls: as ctypes pointers, converted, checked.

:func:`ptr` passes an array's data as a pointer of one of the kernel's pointer types
(:data:`~gripwalk.engine.native.library.DOUBLE_P` and the others); :func:`doubles` and
:func:`ints` make the contiguous float64 and C int arrays the kernel reads;
:func:`check` raises :class:`~gripwalk.engine.native.library.NativeError` unless an
array the kernel reads or writes in place has its dtype, shape and layout.
"""

from __future__ import annotations

import numpy as np

from gripwalk.engine.native.library import DOUBLE_P, NativeError


def ptr(array: np.ndarray, kind=DOUBLE_P):
    """``array``'s data as a ctypes pointer of type ``kind`` (float64 by default)."""
    return array.ctypes.data_as(kind)


def doubles(values) -> np.ndarray:
    """``values`` as a C-contiguous float64 array (no copy when it is one)."""
    return np.ascontiguousarray(values, dtype=np.float64)


def ints(values) -> np.ndarray:
    """``values`` as a C-contiguous C int (``np.intc``) array (no copy when it is one)."""
    return np.ascontiguousarray(values, dtype=np.intc)


def check(name, array, shape, dtype=np.float64, rows=None) -> None:
    """Raise NativeError unless ``array`` is C-contiguous ``dtype`` of this shape
    (with at least ``rows`` leading rows when given)."""
    ok = isinstance(array, np.ndarray) and array.dtype == dtype and array.flags.c_contiguous
    if ok and rows is None:
        ok = array.shape == shape
    elif ok:
        ok = array.ndim == len(shape) + 1 and array.shape[0] >= rows and array.shape[1:] == shape
    if not ok:
        want = shape if rows is None else (f">= {rows}", *shape)
        got = getattr(array, "shape", type(array).__name__)
        raise NativeError(
            f"{name} must be a C-contiguous {np.dtype(dtype)} array {want}, got {got}"
        )
