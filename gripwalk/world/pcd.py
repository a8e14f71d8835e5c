"""PCL's point cloud format (``.pcd``, v0.6 and v0.7), read into the points of a
terrain (:func:`gripwalk.world.terrain_files.read_points`): ``ascii``, ``binary``
(packed records) and ``binary_compressed`` (LZF, one array per field) data.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gripwalk.errors import TerrainFileError, short_reason


def _fail(message: str) -> None:
    raise TerrainFileError(message)


_PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4"}
_PCD_TYPES.update({("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("I", 8): "i8"})
_PCD_TYPES.update({("U", 8): "u8"})


def read_pcd(file: Path) -> NDArray[np.float64]:
    """PCL's point cloud format (v0.6, v0.7): the header lines, then ``ascii``,
    ``binary`` (packed records) or ``binary_compressed`` (LZF, one array per field)."""
    raw = file.read_bytes()
    header: dict[str, list[str]] = {}
    offset = 0
    while "DATA" not in header:
        end = raw.find(b"\n", offset)
        if end < 0:
            _fail("not a PCD file (its header has no DATA line)")
        line = raw[offset:end].decode("ascii", errors="replace").strip()
        offset = end + 1
        if line and not line.startswith("#"):
            key, *values = line.split()
            header[key.upper()] = values
    try:
        names = header["FIELDS"]
        sizes = [int(v) for v in header["SIZE"]]
        kinds = header["TYPE"]
        counts = [int(v) for v in header.get("COUNT", ["1"] * len(names))]
        n = (
            int(header["POINTS"][0])
            if "POINTS" in header
            else int(header["WIDTH"][0]) * int(header.get("HEIGHT", ["1"])[0])
        )
        dtype = np.dtype(
            [
                (name, _PCD_TYPES[(kind.upper(), size)], (count,))
                for name, size, kind, count in zip(names, sizes, kinds, counts, strict=True)
            ]
        )
    except (KeyError, ValueError, IndexError) as exc:
        _fail(f"not a PCD file (bad header: {short_reason(exc)})")
    if not {"x", "y", "z"} <= set(names):
        _fail(f"a PCD file needs fields x y z, got {' '.join(names)}")
    mode = header["DATA"][0].lower() if header["DATA"] else ""
    body = raw[offset:]
    if mode == "ascii":
        try:
            table = np.loadtxt(io.StringIO(body.decode("ascii")), ndmin=2)
        except (ValueError, UnicodeDecodeError) as exc:
            _fail(f"not a PCD file (bad ascii data: {short_reason(exc)})")
        columns = np.cumsum([0, *counts])
        if table.shape[1] != columns[-1]:
            _fail(f"PCD rows have {table.shape[1]} numbers, the header says {columns[-1]}")
        return np.column_stack([table[:, columns[names.index(c)]] for c in "xyz"])
    if mode == "binary":
        if len(body) < n * dtype.itemsize:
            _fail(f"PCD data is truncated ({len(body)} bytes for {n} points)")
        records = np.frombuffer(body, dtype=dtype, count=n)
    elif mode == "binary_compressed":
        if len(body) < 8:
            _fail("PCD data is truncated (no compressed sizes)")
        packed, size = np.frombuffer(body[:8], dtype="<u4")
        data = _lzf_decompress(body[8 : 8 + int(packed)], int(size))
        if len(data) < n * dtype.itemsize:
            _fail(f"PCD data is truncated ({len(data)} bytes for {n} points)")
        records = np.zeros(n, dtype=dtype)
        start = 0
        for name in names:  # one field after another, all points each
            field = dtype.fields[name][0]
            records[name] = np.frombuffer(data, field, count=n, offset=start)
            start += n * field.itemsize
    else:
        _fail(f"PCD DATA must be ascii, binary or binary_compressed, got {mode!r}")
    return np.column_stack([records[c][:, 0].astype(float) for c in "xyz"])


def _lzf_decompress(data: bytes, size: int) -> bytes:
    """LZF decompression (liblzf's format, as PCL writes it)."""
    out = bytearray()
    i, n = 0, len(data)
    try:
        while i < n:
            ctrl = data[i]
            i += 1
            if ctrl < 32:  # a literal run of ctrl + 1 bytes
                out += data[i : i + ctrl + 1]
                i += ctrl + 1
                continue
            length = ctrl >> 5
            if length == 7:
                length += data[i]
                i += 1
            ref = len(out) - ((ctrl & 0x1F) << 8) - data[i] - 1
            i += 1
            if ref < 0:
                raise IndexError(ref)
            for k in range(length + 2):  # the copy may overlap what it writes
                out.append(out[ref + k])
    except IndexError:
        _fail("PCD compressed data is corrupt")
    if len(out) != size:
        _fail(f"PCD compressed data gives {len(out)} bytes, the header says {size}")
    return bytes(out)
