"""Running the real ``gripwalk`` command in a subprocess, for the command-line tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

#: A short safe-speed search: one cycle, a coarse step, one seed, T in [1, 2] s, serially.
SAFE_SPEED_SHORT = [
    "--cycles",
    "1",
    "--dt",
    "1e-3",
    "--settle-time",
    "0",
    "--seeds",
    "0",
    "--t-min",
    "1",
    "--t-max",
    "2",
    "--executor",
    "serial",
]


def run_cli(
    *args: str, cwd: Path | str | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    """``python -m gripwalk ARGS`` in ``cwd``: its exit code and its captured output."""
    return subprocess.run(
        [sys.executable, "-m", "gripwalk", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
    )
