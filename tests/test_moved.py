"""The module paths of gripwalk 0.1's flat folder still import, for one release, with a
warning naming the new path, and give the very same module (so the same classes)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from gripwalk import moved


@pytest.mark.parametrize("old", sorted(moved.MOVED))
def test_an_old_path_is_the_new_module_with_a_warning(old):
    new = moved.MOVED[old]
    module = importlib.import_module(new)
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} is now {new}"):
        assert importlib.import_module(old) is module


def test_every_new_path_exists_and_no_old_one_is_a_file_any_more():
    from pathlib import Path

    package = Path(moved.__file__).parent
    for old, new in moved.MOVED.items():
        assert importlib.util.find_spec(new) is not None, new
        rest = old.split(".")[1:]
        assert not (package.joinpath(*rest).with_suffix(".py")).exists(), old


def test_a_submodule_of_a_moved_package_and_a_name_of_a_module_that_became_a_folder():
    from gripwalk.engine.assembly import build_world
    from gripwalk.engine.native import stepper
    from gripwalk.plan.crawl import CrawlPlanner

    sys.modules.pop("gripwalk.native.stepper", None)
    with pytest.warns(DeprecationWarning, match="gripwalk.native.stepper is now"):
        assert importlib.import_module("gripwalk.native.stepper") is stepper
    with pytest.warns(DeprecationWarning, match="gripwalk.world.build_world is now"):
        from gripwalk.world import build_world as old_build

    assert old_build is build_world
    with pytest.warns(DeprecationWarning, match="gripwalk.plan.CrawlPlanner is now"):
        from gripwalk.plan import CrawlPlanner as OldPlanner
    assert OldPlanner is CrawlPlanner
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        import gripwalk.world

        _ = gripwalk.world.nothing_here


def test_the_warning_points_at_the_users_line():
    """A script of today sees each warning at its own import line, with Python's default
    filters (a DeprecationWarning shows when it is attributed to ``__main__``): a moved
    module, a name of a module that became a folder, a name a split module gave away."""
    code = (
        "import gripwalk.terrain\n"
        "from gripwalk.world import build_world\n"
        "from gripwalk.plan.trajectory import swing_path\n"
        "from gripwalk.scenario import MAX_TIME_STEP\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stderr.splitlines() if "DeprecationWarning" in line]
    assert [line.split(": ")[0] for line in lines] == [f"<string>:{i}" for i in (1, 2, 3, 4)]
    assert "gripwalk.terrain is now gripwalk.world.terrain" in lines[0]
    assert "gripwalk.plan.trajectory.swing_path is now gripwalk.plan.swings" in lines[2]


def test_python_m_of_an_old_package_runs_its_main():
    """``python -m gripwalk.native status`` (0.1's README and Makefile) still runs."""
    out = subprocess.run(
        [sys.executable, "-m", "gripwalk.native", "status"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("gripwalk native kernel"), out.stdout


@pytest.mark.parametrize("module", sorted(moved.MOVED_NAMES))
def test_a_name_that_went_to_a_new_module_when_its_module_was_split(module):
    old = importlib.import_module(module)
    for name, home in moved.MOVED_NAMES[module].items():
        assert name not in vars(old), f"{module}.{name} is still defined there"
        with pytest.warns(DeprecationWarning, match=f"{module}.{name} is now {home}.{name}"):
            assert getattr(old, name) is getattr(importlib.import_module(home), name)
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        _ = old.no_such_name
