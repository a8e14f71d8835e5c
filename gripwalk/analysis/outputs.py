"""Output files: checked before any work, written with a way out when the write still fails.

A command that will write files checks every one of them with
:func:`check_output` (or :func:`check_folder`) before it simulates anything, so a
mistyped path costs a one-line error, not a finished run::

    out = check_output(args.out, (".npz",), "--out", what="result file")
    ...  # the simulation
    path, note = write_output(result.save, out, "--out")

:func:`write_output` writes through the given function and, if that still fails
(the disk filled up, the folder went away), writes the same thing to the
temporary folder and raises :class:`~gripwalk.errors.OutputError` saying where.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from gripwalk.errors import ConfigurationError, OutputError


def check_output(path: str | Path, suffixes: Sequence[str], flag: str, what: str = "file") -> Path:
    """An output file's path, once it is sure that the file can be written there.

    Args:
        path: where the command will write.
        suffixes: the allowed suffixes, lower case with their dot (".npz").
        flag: the option that gave the path, for the message ("--out").
        what: what the file holds, for the message ("result file").

    Returns:
        The path (folders that do not exist yet are made when it is written).

    Raises:
        ConfigurationError: the suffix does not fit the format, the path is a
            folder, a part of it is a file, or nothing can be written there.
    """
    target = Path(path)
    allowed = _one_of(suffixes)
    if target.is_dir():
        raise ConfigurationError(
            f"{flag} {str(path)!r} is a folder; give a {what} name ending in {allowed}"
        )
    if target.suffix.lower() not in suffixes:
        raise ConfigurationError(
            f"{flag} {str(path)!r}: a {what} must end in {allowed}, got "
            f"{target.suffix or 'no suffix'!r}"
        )
    if target.exists() and not target.is_file():
        raise ConfigurationError(f"{flag} {str(path)!r} exists and is not a regular file")
    _check_writable_folder(target.parent, flag, str(path))
    return target


def _one_of(words: Sequence[str]) -> str:
    """ "a", "a or b", "a, b or c"."""
    words = list(words)
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def check_folder(path: str | Path, flag: str) -> Path:
    """An output folder's path, once it is sure that files can be written in it.

    Raises:
        ConfigurationError: the path is a file, a part of it is a file, or nothing
            can be written there.
    """
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise ConfigurationError(f"{flag} {str(path)!r} is a file, not a folder")
    _check_writable_folder(target, flag, str(path))
    return target


def _check_writable_folder(folder: Path, flag: str, given: str) -> None:
    """The first existing folder on the way to ``folder`` is a folder and takes a file."""
    existing = folder if str(folder) else Path(".")
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigurationError(f"{flag} {given!r}: {str(existing)!r} is a file, not a folder")
    try:  # the only sure test: make a file there (permissions, read-only disks, quotas)
        fd, probe = tempfile.mkstemp(prefix=".gripwalk-probe-", dir=existing)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigurationError(
            f"{flag} {given!r}: cannot write in {str(existing)!r} ({reason.lower()})"
        ) from None
    os.close(fd)
    os.unlink(probe)


def write_output(write: Callable[[Path], object], path: Path, flag: str) -> tuple[Path, str]:
    """Write ``path`` with ``write(path)``; on failure, write a copy to the temporary folder.

    Args:
        write: writes the file at the path it is given.
        path: the path checked by :func:`check_output`.
        flag: the option that gave the path, for the message.

    Returns:
        The path written and a note for the user: "" or "(replaced an older file)".

    Raises:
        OutputError: ``path`` could not be written; the message says where the copy
            was saved (or that it could not be saved at all).
    """
    replaced = path.exists()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(path)
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        fd, name = tempfile.mkstemp(prefix=f"gripwalk-{path.stem}-", suffix=path.suffix)
        os.close(fd)
        fallback = Path(name)
        try:
            write(fallback)
        except OSError as again:
            fallback.unlink(missing_ok=True)
            raise OutputError(
                f"{flag} {str(path)!r}: cannot write it ({reason.lower()}), nor a copy in "
                f"{tempfile.gettempdir()} ({(again.strerror or str(again)).lower()})"
            ) from None
        raise OutputError(
            f"{flag} {str(path)!r}: cannot write it ({reason.lower()}); saved to {fallback} instead"
        ) from None
    return path, "(replaced an older file)" if replaced else ""
