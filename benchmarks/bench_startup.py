"""Start-up of the package and of the command line (issue 36, goal 3): the wall time
of ``import gripwalk``, ``gripwalk --help`` and refused flags, each a new process,
against ``python -c pass``; target 0.5 s wall each."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

#: Issue 36's target [s], wall clock, for each command.
STARTUP_TARGET_S = 0.5

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "import gripwalk": [sys.executable, "-c", "import gripwalk"],
    "gripwalk --help": [sys.executable, "-m", "gripwalk", "--help"],
    "gripwalk --no-such-flag (refused)": [sys.executable, "-m", "gripwalk", "--no-such-flag"],
    # a typo'd flag of a command: its options (the scenario's fields) are built
    "gripwalk simulate --perod 2 (refused)": [
        sys.executable,
        "-m",
        "gripwalk",
        "simulate",
        "--perod",
        "2",
    ],
}


def startup_times(repeats: int = 7) -> dict:
    """Each command's median wall time [s] over ``repeats`` new processes (round-robin),
    its ratio to ``python -c pass`` and the target's verdict."""
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(max(1, repeats)):
        for name, command in COMMANDS.items():
            start = time.perf_counter()
            subprocess.run(command, capture_output=True, check=False)
            times[name].append(time.perf_counter() - start)
    bare = statistics.median(times["python -c pass"])
    rows = []
    for name, runs in times.items():
        wall = statistics.median(runs)
        rows.append(
            {
                "command": name,
                "wall_s": wall,
                "ratio": wall / bare,
                "met": None if name == "python -c pass" else wall <= STARTUP_TARGET_S,
            }
        )
    return {"rows": rows, "target_s": STARTUP_TARGET_S}


def print_startup(out: dict) -> None:
    print()
    print(f"  start-up, a new process each (median wall time; target <= {out['target_s']} s)")
    for row in out["rows"]:
        verdict = "" if row["met"] is None else ("MET" if row["met"] else "NOT MET")
        print(f"  {row['command']:<40} {row['wall_s']:>6.2f} s {row['ratio']:>6.1f}x   {verdict}")


if __name__ == "__main__":
    print_startup(startup_times())
