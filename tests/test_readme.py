"""The README's code runs as written: each of its Python blocks on its own (its imports
included), in a fresh namespace and an empty folder, as a reader pastes it."""

from __future__ import annotations

import re
import sys
import types
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_has_its_examples():
    blocks = _blocks()
    assert len(blocks) >= 3, "the README lost its examples"
    tour = README.read_text().split("## A short tour", 1)[1].split("\n## ", 1)[0]
    assert len(re.findall(r"```python\n", tour)) >= 2


@pytest.mark.parametrize("index", range(len(_blocks())))
def test_each_block_runs_on_its_own(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # what a block writes (run.npz, sweep.csv) goes here
    module = types.ModuleType(f"readme_block_{index + 1}")  # a module, as a pasted script
    monkeypatch.setitem(sys.modules, module.__name__, module)  # (dataclasses look it up)
    namespace = module.__dict__
    block = _blocks()[index]
    exec(compile(block, f"{README}, Python block {index + 1}", "exec"), namespace)  # noqa: S102
    from gripwalk.engine import native

    backend = "native" if native.available() else "python"
    if "res.save(" in block:
        assert (tmp_path / "run.npz").is_file()
        assert namespace["robot"].model.nv == 18
    if "FrictionGripper" in block:  # its own parts, in the kernel's loop where there is one
        assert namespace["res"].backend == backend
        # the scenario's values passed on (its anchor is the presets' foothold, not the
        # class's default gripper), none dropped
        sc, made = namespace["sc"], namespace["FrictionGripper"].from_scenario(namespace["sc"])
        from dataclasses import fields

        shared = [f.name for f in fields(made) if hasattr(sc, f.name)]
        assert len(shared) >= 14 and made.anchor == "foothold"
        assert all(getattr(made, name) == getattr(sc, name) for name in shared)
    if "sweep(" in block:
        assert (tmp_path / "sweep.csv").is_file() and len(namespace["table"]) == 9
