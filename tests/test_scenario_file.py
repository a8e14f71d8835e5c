"""The scenario in sections (gripwalk.scenario_file): every field in one section,
its unit and bounds as the checks enforce them, sectioned files, and the docs' table."""

from __future__ import annotations

import math
import warnings
from dataclasses import fields
from pathlib import Path

import pytest

import gripwalk as gw
from gripwalk.errors import ConfigurationError
from gripwalk.scenario_fields import FIELDS, SECTION_OF, SECTIONS
from gripwalk.scenario_file import TABLE_MARKERS, sections_table, with_table

PAGE = Path(__file__).resolve().parent.parent / "docs" / "guide" / "scenario-file.md"
NAMES = [f.name for f in fields(gw.Scenario)]


def test_every_field_is_in_one_section_with_its_unit_and_bounds():
    listed = [name for names in SECTIONS.values() for name in names]
    assert sorted(listed) == sorted(NAMES), set(listed) ^ set(NAMES)
    assert len(listed) == len(set(listed))
    assert set(FIELDS) == set(NAMES)
    assert SECTION_OF["kp"] == "control" and SECTION_OF["gravity"] == "site"


def _made(name, value):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (kp = 0 and kd = 0 are legal, and said)
        return gw.Scenario(**{name: value})


def _probes():
    for name, info in FIELDS.items():
        for bound, open_, side in ((info.low, info.open_low, -1), (info.high, info.open_high, 1)):
            if bound is not None:
                yield name, info, bound, open_, side


@pytest.mark.parametrize(
    ("name", "info", "bound", "open_", "side"),
    list(_probes()),
    ids=[f"{p[0]}-{'low' if p[4] < 0 else 'high'}" for p in _probes()],
)
def test_the_tables_bounds_are_the_checks(name, info, bound, open_, side):
    """Each bound of the table, probed: just outside it is refused naming the field
    (and its unit), on it is refused when the bound is open and taken when it is
    closed; None is taken where the table says so."""
    integer = info.allowed.startswith("an integer")
    step = 1 if integer else max(abs(bound), 1.0) * 1e-9
    outside = bound + side * step
    with pytest.raises(ConfigurationError) as caught:
        _made(name, outside)
    assert str(caught.value).startswith(name), str(caught.value)
    if info.unit:
        assert f"[{info.unit}]" in str(caught.value)
    if open_:
        with pytest.raises(ConfigurationError):
            _made(name, bound)
    elif name not in ("stiffness", "damping"):  # (both 0 is refused: neither holds)
        assert math.isclose(getattr(_made(name, type(bound)(bound)), name), bound)
    if info.optional:
        assert getattr(_made(name, None), name) is None or name in ("kp", "kd")


def test_a_sectioned_file_reads_as_the_flat_one(tmp_path):
    sc = gw.Scenario.paper_comparison_2(period=1.0).replace(kp=2.5, terrain_tilt=(0.0, 10.0))
    path = tmp_path / "walk.toml"
    path.write_text(sc.to_toml())
    assert '[control]\ncontroller = "pd"\nkp = 2.5' in sc.to_toml()
    assert gw.Scenario.from_toml(path) == sc
    flat = tmp_path / "flat.toml"
    flat.write_text("".join(f"{k} = {v}\n" for k, v in [("period", 1.0), ("kp", 2.5)]))
    mixed = tmp_path / "mixed.toml"
    mixed.write_text("period = 1.0\n[control]\nkp = 2.5\n")
    assert gw.Scenario.from_toml(flat) == gw.Scenario.from_toml(mixed)
    assert gw.Scenario.from_toml(mixed).section("control") == {
        "controller": "pd",
        "kp": 2.5,
        "kd": None,
        "torque_limit": None,
    }


def test_a_gripper_preset_in_its_section(tmp_path):
    path = tmp_path / "grip.toml"
    path.write_text('[gripper]\npreset = "spine"\nshear = 10.0\n')
    assert gw.Scenario.from_toml(path) == gw.Scenario().with_gripper("spine").replace(shear=10.0)


def test_a_field_in_the_wrong_section_is_named_with_its_own(tmp_path):
    path = tmp_path / "wrong.toml"
    path.write_text("[gait]\nperiod = 1.0\nkp = 3.0\n")
    with pytest.raises(ConfigurationError) as caught:
        gw.Scenario.from_toml(path)
    assert f"{path}: [gait] has no field 'kp'; it is in [control]" in str(caught.value)
    path.write_text("period = 1.0\n[gait]\nperiod = 2.0\n")
    with pytest.raises(ConfigurationError, match="'period' is given twice"):
        gw.Scenario.from_toml(path)
    with pytest.raises(ConfigurationError, match="section must be one of"):
        gw.Scenario().section("gaits")


def test_the_docs_show_every_field_of_every_section():
    page = PAGE.read_text()
    assert with_table(page, gw.Scenario) == page, (
        "docs/guide/scenario-file.md is behind the scenario's fields: run "
        "`python scripts/scenario_table.py`"
    )
    table = page.split(TABLE_MARKERS[0], 1)[1]
    for section in SECTIONS:
        assert f"### [{section}]" in table
    for name in NAMES:
        assert f"| `{name}` |" in table
    assert sections_table(gw.Scenario) in page


def test_the_script_writes_the_table(tmp_path):
    """scripts/scenario_table.py on a page whose table is gone: the page as it is."""
    import subprocess
    import sys

    page = PAGE.read_text()
    begin, end = TABLE_MARKERS
    bare = tmp_path / "page.md"
    bare.write_text(page.split(begin)[0] + begin + "\n" + end + page.split(end)[1])
    script = PAGE.parent.parent.parent / "scripts" / "scenario_table.py"
    done = subprocess.run([sys.executable, str(script), str(bare)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert bare.read_text() == page
    assert f"wrote the table of {len(NAMES)} fields" in done.stdout


def test_every_field_has_its_flag_from_its_line_of_the_table():
    """The commands' scenario flags are made from :data:`FIELDS` alone: one flag per
    field, in its section's group, with the table's metavar and help, and a kind that
    reads the field's type (a float flag for a float field, a switch for a flag...)."""
    import argparse

    from gripwalk.commands.options import add_scenario_arguments
    from gripwalk.scenario_fields import FLAG_KINDS

    parser = argparse.ArgumentParser()
    add_scenario_arguments(parser)
    actions = {a.dest: a for a in parser._actions}
    groups = {a.dest: g.title for g in parser._action_groups for a in g._group_actions}
    types = {f.name: str(f.type) for f in fields(gw.Scenario)}
    for name, info in FIELDS.items():
        assert info.kind in FLAG_KINDS and info.help, name
        action = actions[name]
        assert action.help == info.help, name
        assert groups[name] == f"scenario [{SECTION_OF[name]}]", name
        flag = f"--{name.replace('_', '-')}"
        if info.kind == "bool":
            assert types[name] == "bool", name
            assert flag in action.option_strings or f"--no-{flag[2:]}" in action.option_strings
        elif info.kind in ("numbers", "gravity"):
            assert types[name].startswith("tuple"), name
            assert action.metavar == info.metavar and action.type is None, name
        else:
            assert types[name].split(" ")[0].split("[")[0] == info.kind, name
            assert action.type in (None, float, int, str), name
            if name != "name":
                assert action.type.__name__ == info.kind and action.metavar == info.metavar


def test_a_list_flag_reads_numbers_and_says_which_flag_is_wrong():
    from gripwalk.cli import build_parser
    from gripwalk.commands.options import scenario_from_args

    parser = build_parser()
    sc = scenario_from_args(parser.parse_args(["simulate", "--terrain-size", "1.5,0.9"]))
    assert sc.terrain_size == (1.5, 0.9)
    assert scenario_from_args(parser.parse_args(["simulate", "--gravity", "moon"])).gravity[2] < 0
    with pytest.raises(ConfigurationError, match="--terrain-tilt must be numbers"):
        scenario_from_args(parser.parse_args(["simulate", "--terrain-tilt", "up"]))


def test_the_gravity_flag_names_every_gravity_preset():
    """Written out in the table (the parser loads no numpy), held to the presets."""
    import re

    from gripwalk.model.dynamics import GRAVITY_PRESETS

    named = re.search(r"a preset \(([^)]*)\)", FIELDS["gravity"].help).group(1)
    assert named.split(", ") == list(GRAVITY_PRESETS)


def test_the_scenarios_copies_of_the_parts_fields_have_the_parts_defaults():
    """A field both a part and the scenario have (the scenario's flat copy, issue 35) has
    one default: the part's. kp and kd are None in the scenario on purpose (the robot's
    own gains, gripwalk.model.sizing), and so is sway (derived from the robot's weight
    and its gripper: gripwalk.engine.assembly.sway_of; the planner's default, none)."""
    from gripwalk.engine.control import PDController
    from gripwalk.plan.crawl import CrawlPlanner
    from gripwalk.plan.gait import CrawlGait
    from gripwalk.world.bodies import BodyContact
    from gripwalk.world.contact import ContactModel

    ours = {f.name: f.default for f in fields(gw.Scenario)}
    shared = 0
    for part in (CrawlGait, CrawlPlanner, ContactModel, PDController, BodyContact):
        for f in fields(part):
            if f.init and f.name in ours and f.name not in ("kp", "kd", "sway"):
                assert ours[f.name] == f.default, (part.__name__, f.name)
                shared += 1
    assert shared == 28
    assert (gw.Scenario.kp, gw.Scenario.kd, gw.Scenario.sway) == (None, None, None)
    assert CrawlPlanner().sway == 0.0
