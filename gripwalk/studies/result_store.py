"""A sweep's results file: :class:`ResultStore`, the rows by run id mirrored to a CSV
or Parquet file, written run by run under the file's lock, so that several sweeps
may share one file and every run is in it once.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from gripwalk.errors import ConfigurationError

#: Suffixes of the results files.
RESULT_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


class ResultStore:
    """The rows of a sweep by run id, mirrored to a CSV or Parquet file when given a path.

    CSV rows are appended one line per finished run; a Parquet file is rewritten
    (to a temporary file, then renamed) after each run, which costs more as the
    table grows: prefer CSV for sweeps of many thousand runs. A last CSV line cut short
    by an interruption is dropped when the file is opened again.

    Several sweeps (processes, machines sharing a folder with working locks) may
    write to one file at once: every write holds a lock on the file (a hidden
    ``.NAME.lock`` file beside it, :mod:`filelock`), first reads the rows the
    others added since, writes nothing for a run already there, and rewrites the
    file through a temporary file of a unique name. The file ends with the union
    of the rows, each run once.
    """

    def __init__(self, path: str | Path | None = None) -> None:
        self.path = Path(path) if path is not None else None
        self.format = None
        self.records: dict[str, dict[str, Any]] = {}
        self.columns: list[str] = []
        self._seen: tuple[int, int, int] | None = None  # the file as last read or written
        self._stale = False  # the file's header has old column names: rewrite, not append
        if self.path is not None:
            self.format = RESULT_FORMATS.get(self.path.suffix.lower())
            if self.format is None:
                raise ConfigurationError(
                    f"results_path must end in {', '.join(RESULT_FORMATS)}, got {str(path)!r}"
                )
            from gripwalk.analysis.outputs import check_output

            check_output(self.path, tuple(RESULT_FORMATS), "results_path", "results table")
            if self.path.exists():
                with self._locked(create=False):
                    self._sync()

    def __contains__(self, rid: str) -> bool:
        return rid in self.records

    def __len__(self) -> int:
        return len(self.records)

    def add(self, record: dict[str, Any]) -> None:
        """Store one row (it must have a ``run_id``) and write it to the file.

        A row whose run is already in the file (another sweep on the same file
        wrote it meanwhile) is not written again; the stored row is kept. Columns
        of the names from before the units were in them (``peak_force``) are
        stored under their names of now (``peak_force_N``).
        """
        from gripwalk.studies.columns import upgrade_column

        record = {upgrade_column(key): value for key, value in record.items()}
        if self.path is None:
            self.records[record["run_id"]] = record
            self.columns += [key for key in record if key not in self.columns]
            return
        with self._locked():
            self._sync()
            if record["run_id"] in self.records:
                return
            self.records[record["run_id"]] = record
            new = [key for key in record if key not in self.columns]
            if self.format == "csv" and not new and self._seen is not None and not self._stale:
                with self.path.open("a", newline="", encoding="utf-8") as handle:
                    handle.write(_csv_line([record.get(c) for c in self.columns]))
                    handle.flush()
            else:
                self.columns += new
                self._rewrite()
                self._stale = False
            self._seen = _identity(self.path)

    @contextlib.contextmanager
    def _locked(self, create: bool = True) -> Iterator[None]:
        """Hold the file's lock (a folder where no lock file can be made is read unlocked)."""
        from filelock import FileLock

        if create:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(self.path.with_name(f".{self.path.name}.lock")))
        try:
            lock.acquire()
        except OSError:
            if create:
                raise
            yield  # a read-only folder: nobody can write there either
            return
        try:
            yield
        finally:
            lock.release()

    def _sync(self) -> None:
        """Take in the rows that other writers added to the file since it was last seen."""
        seen = _identity(self.path)
        if seen is None or seen == self._seen:
            return
        if self.format == "csv":
            before = self._seen
            data = _whole_lines(self.path)
            if before is not None and seen[0] == before[0] and before[1] <= len(data):
                tail = data[before[1] :]  # only rows were appended since
                if tail:
                    self._take(_csv_line(self.columns).encode("utf-8") + tail)
            elif data.strip():
                self._take(data, replace_columns=True)
        else:
            self._take(None, replace_columns=True)
        self._seen = _identity(self.path)

    def _take(self, data: bytes | None, replace_columns: bool = False) -> None:
        """Add the rows of CSV ``data`` (or of the Parquet file when None) to the records."""
        pd = require_pandas()
        if data is not None:
            # pandas 3 parses floats exactly by default (and deprecates the option)
            exact = (
                {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
            )
            frame = pd.read_csv(
                io.BytesIO(data), dtype={"run_id": str, "status": str, "error": str}, **exact
            )
        else:
            try:
                frame = pd.read_parquet(self.path)
            except Exception as exc:  # pyarrow raises many kinds
                raise ConfigurationError(
                    f"results file {self.path}: cannot be read as Parquet ({exc})"
                ) from None
        if "run_id" not in frame.columns:
            raise ConfigurationError(f"results file {self.path}: no run_id column")
        from gripwalk.studies.columns import upgrade_column

        upgraded = {c: upgrade_column(c) for c in frame.columns}
        if any(old != new for old, new in upgraded.items()):
            # a file from before the units were in the names: rewrite it at the next add
            frame = frame.rename(columns=upgraded)
            self._stale = True
        if replace_columns:
            self.columns = list(frame.columns) + [c for c in self.columns if c not in frame.columns]
        for record in frame.to_dict("records"):
            record = {k: math.nan if v is None else v for k, v in record.items()}
            if isinstance(record["run_id"], str) and record.get("status") in ("ok", "error"):
                if not isinstance(record.get("error"), str):
                    record["error"] = ""
                self.records[record["run_id"]] = record

    def _rewrite(self) -> None:
        fd, name = tempfile.mkstemp(
            prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent
        )
        tmp = Path(name)
        try:
            if self.format == "csv":
                with os.fdopen(fd, "w", newline="", encoding="utf-8") as handle:
                    handle.write(_csv_line(self.columns))
                    for record in self.records.values():
                        handle.write(_csv_line([record.get(c) for c in self.columns]))
            else:
                os.close(fd)
                pd = require_pandas()
                frame = pd.DataFrame(list(self.records.values()), columns=self.columns)
                frame.to_parquet(tmp, index=False)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
            os.replace(tmp, self.path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def _identity(path: Path) -> tuple[int, int, int] | None:
    """(inode, size, mtime) of a file, None when there is none: whether it changed."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def _whole_lines(path: Path) -> bytes:
    """A CSV file's bytes up to its last newline; a line cut short is cut off the file."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):  # a line cut short by an interruption
        data = data[: data.rfind(b"\n") + 1]
        with path.open("r+b") as handle:
            handle.truncate(len(data))
    return data


def _csv_line(values: Sequence[Any]) -> str:
    cells = []
    for value in values:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            cells.append("")
        elif isinstance(value, float):
            cells.append(repr(value))
        else:
            cells.append(str(value))
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerow(cells)
    return out.getvalue()


def require_pandas():
    """The pandas module; a one-line error naming the extra to install without it."""
    try:
        import pandas
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigurationError("sweeps need pandas: pip install gripwalk[dask]") from None
    return pandas
