"""Every output path of every command is checked before any work: exit 2, one line.

The commands run for real, in a subprocess; a path that passes the checks but
still cannot be written at the end is saved in the temporary folder instead.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from commandline import run_cli

from gripwalk.analysis.results import SimulationResult
from gripwalk.cli import main

SHORT = ["--cycles", "1", "--period", "1", "--dt", "1e-3", "--settle-time", "0"]


#: (command line, the one line it must print); in a folder holding the file ``notes.txt``.
BAD_OUTPUTS = [
    (
        ["simulate", *SHORT, "-o", "."],
        "gripwalk: error: --out '.' is a folder; give a result file name ending in .npz",
    ),
    (
        ["simulate", *SHORT, "-o", "notes.txt/x.npz"],
        "gripwalk: error: --out 'notes.txt/x.npz': 'notes.txt' is a file, not a folder",
    ),
    (
        ["simulate", *SHORT, "-o", "x.csv"],
        "gripwalk: error: --out 'x.csv': a result file must end in .npz, got '.csv'",
    ),
    (
        ["simulate", *SHORT, "-o", "/proc/gripwalk/x.npz"],
        "gripwalk: error: --out '/proc/gripwalk/x.npz': cannot write in '/proc' "
        "(no such file or directory)",
    ),
    (
        ["sweep", *SHORT, "--grid", "seed=0,1", "--out", "table.npz"],
        "gripwalk: error: --out 'table.npz': a results table must end in .csv, .parquet or "
        ".pq, got '.npz'",
    ),
    (
        ["sweep", *SHORT, "--grid", "seed=0,1", "--out", "notes.txt/t.csv"],
        "gripwalk: error: --out 'notes.txt/t.csv': 'notes.txt' is a file, not a folder",
    ),
    (
        ["view", *SHORT, "--html", "page.htm"],
        "gripwalk: error: --html 'page.htm': a standalone HTML file must end in .html, got '.htm'",
    ),
    (
        ["view", *SHORT, "--html", "notes.txt/p.html"],
        "gripwalk: error: --html 'notes.txt/p.html': 'notes.txt' is a file, not a folder",
    ),
    (
        ["view", *SHORT, "--html", "p.html", "--out", "."],
        "gripwalk: error: --out '.' is a folder; give a result file name ending in .npz",
    ),
    (
        ["safe-speed", *SHORT[:2], "--seeds", "0", "--plot", "safe.jpg"],
        "gripwalk: error: --plot 'safe.jpg': a plot must end in .png, .pdf or .svg, got '.jpg'",
    ),
    (
        ["safe-speed", *SHORT[:2], "--seeds", "0", "--out", "."],
        "gripwalk: error: --out '.' is a folder; give a results table name ending in "
        ".csv, .parquet or .pq",
    ),
    (
        ["reproduce", "--out", "notes.txt"],
        "gripwalk: error: --out 'notes.txt' is a file, not a folder",
    ),
]


@pytest.mark.parametrize(
    ("argv", "line"), BAD_OUTPUTS, ids=[" ".join(a[:1] + a[-2:]) for a, _ in BAD_OUTPUTS]
)
def test_a_bad_output_path_is_refused_before_any_work(tmp_path, argv, line):
    (tmp_path / "notes.txt").write_text("a file, not a folder\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    out = run_cli(*argv, cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert out.stderr.splitlines() == [line]
    assert out.stdout == ""  # nothing was simulated (a run prints its summary)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nor written


def test_replacing_a_result_file_says_so(tmp_path):
    first = run_cli("simulate", *SHORT, "-o", "run.npz", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert first.stdout.splitlines()[-1] == "result written to run.npz"
    again = run_cli("simulate", *SHORT, "-o", "run.npz", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert again.stdout.splitlines()[-1] == "result written to run.npz (replaced an older file)"
    assert SimulationResult.load(tmp_path / "run.npz").scenario["cycles"] == 1


def test_a_write_that_fails_at_the_end_saves_the_result_in_the_temporary_folder(
    tmp_path, monkeypatch, capsys
):
    """The check passed, then the write fails (a full disk, say): the run is not lost."""
    target = tmp_path / "run.npz"
    save = SimulationResult.save

    def full_disk(self, path):
        if Path(path) == target:
            raise OSError(28, "No space left on device")
        return save(self, path)

    monkeypatch.setattr(SimulationResult, "save", full_disk)
    assert main(["simulate", *SHORT, "-o", str(target)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"gripwalk: error: --out '{target}': cannot write it (no space left ")
    copy = Path(err.split("saved to ")[1].split(" instead")[0])
    assert copy.parent == Path(tempfile.gettempdir()) and copy.suffix == ".npz"
    try:
        assert SimulationResult.load(copy).scenario["cycles"] == 1
    finally:
        copy.unlink()
    assert not target.exists()


def test_a_replay_checks_its_html_path_and_refuses_an_out_path(tmp_path):
    assert main(["simulate", *SHORT, "-o", str(tmp_path / "run.npz")]) == 0
    bad_html = run_cli("view", "run.npz", "--html", "replay.txt", cwd=tmp_path)
    assert bad_html.returncode == 2
    assert bad_html.stderr.splitlines() == [
        "gripwalk: error: --html 'replay.txt': a standalone HTML file must end in .html, got '.txt'"
    ]
    with_out = run_cli("view", "run.npz", "--out", "copy.npz", "--hold", "0", cwd=tmp_path)
    assert with_out.returncode == 2
    assert with_out.stderr.splitlines() == [
        "gripwalk: error: --out saves a simulated result; a replay of 'run.npz' simulates nothing"
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]
