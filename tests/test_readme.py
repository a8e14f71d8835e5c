"""The README's tour runs as written (its Python blocks, in order, in one namespace)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def _tour_blocks() -> list[str]:
    text = README.read_text()
    tour = text.split("## A short tour", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", tour, flags=re.S)


def test_the_tour_runs(tmp_path, monkeypatch):
    blocks = _tour_blocks()
    assert len(blocks) >= 2, "the tour lost its examples"
    monkeypatch.chdir(tmp_path)  # it writes run.npz
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102
    assert (tmp_path / "run.npz").is_file()
    # the last block's run: its own parts in the kernel's loop, where there is a kernel
    from gripwalk import native

    assert namespace["res"].backend == ("native" if native.available() else "python")
    assert namespace["robot"].model.nv == 18
