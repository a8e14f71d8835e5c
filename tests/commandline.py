"""Running the real ``gripwalk`` command in a subprocess, for the command-line tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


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
