"""The result file's codec of float64 arrays (format version 2 on): lossless, and a
quarter of the size a plain deflate gives a run's logs.

:func:`pack` turns the logged arrays into one byte-shuffled integer member and the
information to read it back; :func:`unpack` gives back every array bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# A logged float64 array is smooth in time: each column (one scalar over the samples)
# is predicted from its previous samples by polynomial extrapolation of its own order
# k (0..MAX_ORDER; k = 0 predicts 0), and only the prediction's error is stored: the
# difference of the two numbers' bit patterns, mapped to integers in the order of the
# floats, zigzagged so that small errors of either sign have zero high bytes, and
# byte-shuffled (the 8 byte planes one after the other) before the archive's deflate.
# The loader repeats the prediction from the samples it has decoded and adds the error
# back: integers all the way, so every array loads back bit for bit (NaN payloads and
# the sign of zero included). The prediction is the same IEEE 754 multiplications and
# additions, in the same order, when saved and when loaded: numpy's element-wise
# operations, no reduction, no BLAS; a prediction that is not finite is 0.

#: The highest order of the codec's polynomial extrapolation.
MAX_ORDER = 10
_CODEC = "predicted-float64"
_SIGN_OFF = np.int64(0x7FFF_FFFF_FFFF_FFFF)
_SIGN_SHIFT = np.int64(63)


def _ordered(bits: np.ndarray) -> np.ndarray:
    """The bit patterns of float64 (as int64) mapped to integers in the floats' order
    (negative floats have their magnitude bits flipped); its own inverse."""
    return bits ^ ((bits >> _SIGN_SHIFT) & _SIGN_OFF)


def _coefficients(orders: np.ndarray, order: int, window: int) -> np.ndarray:
    """(window, columns) coefficients of each column's extrapolation from its previous
    ``window`` samples, the oldest first, of the column's own order capped at ``order``
    (the samples before the first do not exist); zero for the samples past a column's
    order."""
    out = np.zeros((window, orders.size))
    for j, k in enumerate(np.minimum(orders, order)):
        for i in range(1, int(k) + 1):  # the sample i steps back
            out[window - i, j] = (-1) ** (i + 1) * math.comb(int(k), i)
    return out


def _predict(window: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """The extrapolation from the previous samples ``window`` (window, rows, columns),
    the oldest first: the products added in that order, one after the
    other; 0 where that is not finite. The decoder's loop does the same operations
    row by row."""
    with np.errstate(over="ignore", invalid="ignore"):
        terms = coefficients[:, None, :] * window
        p = terms[0].copy()
        for term in terms[1:]:
            p += term
    p[~np.isfinite(p)] = 0.0
    return p


def _padded(columns: np.ndarray, window: int) -> np.ndarray:
    """The samples (rows) after ``window`` rows of zeros (the samples before the first)."""
    return np.vstack([np.zeros((window, columns.shape[1])), columns])


def _choose_orders(columns: np.ndarray) -> np.ndarray:
    """Each column's order: the one whose errors need the fewest bits, roughly (the
    k-th order's error is the column's k-th difference, counted in units in the last
    place of the sample)."""
    n, m = columns.shape
    costs = np.full((MAX_ORDER + 1, m), np.inf)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        ulp = np.spacing(np.abs(columns))
        difference = columns.copy()
        for k in range(min(MAX_ORDER, n - 1) + 1):
            if k:
                difference = difference[1:] - difference[:-1]
            bits = np.log2(1.0 + np.abs(difference) / ulp[k:])
            bits[~np.isfinite(bits)] = 64.0
            costs[k] = bits.sum(axis=0)
    return np.argmin(costs, axis=0).astype(np.int64)


def _zigzag(error: np.ndarray) -> np.ndarray:
    return ((error << 1) ^ (error >> 63)).view(np.uint64)


def _unzigzag(stored: np.ndarray) -> np.ndarray:
    u = stored.view(np.uint64)
    return ((u >> np.uint64(1)) ^ (np.uint64(0) - (u & np.uint64(1)))).view(np.int64)


def encode(columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(samples, columns) float64 as their stored bytes (8, samples * columns) and the
    columns' orders."""
    columns = np.ascontiguousarray(columns, dtype=np.float64)
    orders = _choose_orders(columns)
    n, k = columns.shape[0], MAX_ORDER
    padded = _padded(columns, k)
    prediction = np.empty_like(columns)
    for t in range(min(n, k)):  # the first rows: fewer samples before them
        prediction[t] = _predict(padded[t : k + t, None], _coefficients(orders, t, k))[0]
    if n > k:  # the others, all at once
        window = np.stack([padded[i : n + i] for i in range(k)])
        prediction[k:] = _predict(window[:, k:], _coefficients(orders, k, k))
    error = _ordered(columns.view(np.int64)) - _ordered(prediction.view(np.int64))
    stored = _zigzag(np.ascontiguousarray(error.T)).view(np.uint8).reshape(-1, 8).T
    return np.ascontiguousarray(stored), orders


def decode(stored: np.ndarray, orders: np.ndarray, n: int, k: int) -> np.ndarray:
    """The (n, columns) float64 that :func:`encode` stored with the window ``k`` (its
    MAX_ORDER): row by row, each predicted as :func:`_predict` does (the same
    operations, written out for speed)."""
    m = orders.size
    if stored.dtype != np.uint8 or stored.shape != (8, n * m):
        raise ValueError("the stored bytes have the wrong shape")
    if m and (orders.min() < 0 or orders.max() > k):
        raise ValueError("an order out of range")
    error = _unzigzag(np.ascontiguousarray(stored.T)).reshape(m, n).T.copy()
    padded = _padded(np.zeros((n, m)), k)
    bits = padded.view(np.int64)
    steady = _coefficients(orders, k, k)
    terms = np.empty((k, m))
    p = np.empty(m)
    o = p.view(np.int64)
    mask = np.empty(m, dtype=np.int64)
    flags = np.empty(m, dtype=bool)
    with np.errstate(over="ignore", invalid="ignore"):
        for t in range(n):
            coefficients = steady if t >= k else _coefficients(orders, t, k)
            np.multiply(coefficients, padded[t : k + t], out=terms)
            p[:] = terms[0]
            for i in range(1, k):
                np.add(p, terms[i], out=p)
            np.isfinite(p, out=flags)
            np.logical_not(flags, out=flags)
            p[flags] = 0.0
            np.right_shift(o, _SIGN_SHIFT, out=mask)  # o = _ordered(o) + error[t]
            np.bitwise_and(mask, _SIGN_OFF, out=mask)
            np.bitwise_xor(o, mask, out=o)
            np.add(o, error[t], out=o)
            np.right_shift(o, _SIGN_SHIFT, out=mask)  # the row = _ordered(o)
            np.bitwise_and(mask, _SIGN_OFF, out=mask)
            np.bitwise_xor(o, mask, out=bits[k + t])
    return padded[k:]


def pack(arrays: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, Any] | None]:
    """The archive's members for ``arrays`` and what the loader needs to unpack them:
    the float64 arrays of one sample per row (the logs) in one member, ``packed``,
    through the codec; every other array as itself. The packed arrays are decoded
    again here and compared bit for bit: should they differ (they never have), every
    array is stored as itself."""
    samples = arrays["time"].shape[0] if arrays["time"].ndim else 0
    names = [
        name
        for name, a in arrays.items()
        if a.dtype == np.float64 and a.ndim >= 1 and a.shape[0] == samples and a.size
    ]
    if not names or samples == 0:
        return dict(arrays), None
    columns = np.hstack([arrays[name].reshape(samples, -1) for name in names])
    stored, orders = encode(columns)
    info = {
        "codec": _CODEC,
        "window": MAX_ORDER,
        "samples": samples,
        "arrays": [[name, list(arrays[name].shape)] for name in names],
        "orders": orders.tolist(),
    }
    unpacked = unpack(stored, info)
    if any(
        not np.array_equal(unpacked[name].view(np.uint64), arrays[name].view(np.uint64))
        for name in names
    ):  # pragma: no cover - IEEE 754 arithmetic gives the same prediction twice
        return dict(arrays), None
    members = {name: a for name, a in arrays.items() if name not in unpacked}
    members["packed"] = stored
    return members, info


def unpack(stored: np.ndarray, info: dict[str, Any]) -> dict[str, np.ndarray]:
    """The arrays :func:`pack` packed.

    Raises:
        ValueError: an unknown codec or data that do not fit.
    """
    if info.get("codec") != _CODEC:
        raise ValueError(f"unknown codec {info.get('codec')!r}")
    samples, window = int(info["samples"]), int(info["window"])
    orders = np.asarray(info["orders"], dtype=np.int64)
    columns = decode(stored, orders, samples, window)
    out, start = {}, 0
    for name, shape in info["arrays"]:
        width = math.prod(shape[1:])
        out[name] = np.ascontiguousarray(columns[:, start : start + width]).reshape(shape)
        start += width
    if start != columns.shape[1]:
        raise ValueError("the packed arrays do not fill the packed columns")
    return out
