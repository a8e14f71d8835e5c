"""Words that agree: one list of presets for every command, the command line's spellings
legal in TOML files, --version, info --robot, names that say what changed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest
import tomllib
from commandline import SAFE_SPEED_SHORT, run_cli

import gripwalk as gw
from gripwalk.cli import build_parser
from gripwalk.commands.options import scenario_from_args
from gripwalk.scenario import Scenario
from gripwalk.scenario_fields import PRESET_ALIASES, PRESET_NAMES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def parsed(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


#: Every spelling of every preset, and the preset it names.
SPELLINGS = [
    *((name, name) for name in PRESET_NAMES),
    *PRESET_ALIASES.items(),
    ("comparison_2_T1", "comparison-2-T1"),  # a preset scenario's own name
    ("COMPARISON-1-LINEAR", "comparison-1-linear"),
]


@pytest.mark.parametrize("command", ["simulate", "view", "sweep", "safe-speed"])
@pytest.mark.parametrize(("spelling", "preset"), SPELLINGS)
def test_every_command_takes_every_preset_name_positionally_and_by_flag(command, spelling, preset):
    expected = Scenario.preset(preset)
    assert scenario_from_args(parsed(command, spelling)) == expected
    assert scenario_from_args(parsed(command, "--preset", spelling)) == expected


def test_presets_are_the_papers_scenarios():
    assert Scenario.preset("comparison-1-linear") == Scenario.paper_comparison_1("linear")
    assert Scenario.preset("comparison-2") == Scenario.paper_comparison_2(2.0)
    assert Scenario.preset("comparison-2-T1") == Scenario.paper_comparison_2(1.0)
    with pytest.raises(gw.ConfigurationError) as info:
        Scenario.preset("comparison-3")
    assert str(info.value) == (
        "preset must be one of comparison-1-spline, comparison-1-linear, comparison-2-T2, "
        "comparison-2-T1, comparison-1 (= comparison-1-spline), comparison-2 (= "
        "comparison-2-T2), got 'comparison-3'"
    )


def test_an_unknown_preset_is_one_line_naming_the_presets():
    out = run_cli("sweep", "--preset", "comparison-3", "--out", "unused.csv")
    assert out.returncode == 2
    lines = out.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "gripwalk: error: --preset must be one of comparison-1-spline, comparison-1-linear, "
    )


def test_command_line_spellings_are_legal_in_toml_files(tmp_path):
    path = tmp_path / "moon.toml"
    path.write_text(
        'gravity = "moon"\nsequence = "1,4,3,2"\nterrain-size = "1.0, 0.8"\nduty-ratio = 0.8\n'
    )
    from_file = Scenario.from_toml(path)
    assert from_file.gravity == (0.0, 0.0, -1.62)
    assert from_file.sequence == (1, 4, 3, 2)
    assert from_file.terrain_size == (1.0, 0.8)
    assert from_file.duty_ratio == 0.8
    # the same words on the command line give the same scenario
    flags = ("--gravity", "moon", "--sequence", "1,4,3,2", "--duty-ratio", "0.8")
    from_flags = scenario_from_args(parsed("simulate", *flags))
    assert from_flags.gravity == from_file.gravity and from_flags.sequence == from_file.sequence
    # and TOML's array spelling on the command line
    array = scenario_from_args(parsed("simulate", "--gravity", "[0, 0, -1.62]"))
    assert array.gravity == (0.0, 0.0, -1.62)
    bad = tmp_path / "bad.toml"
    bad.write_text('gravity = "jupiter"\n')
    with pytest.raises(gw.ConfigurationError) as info:
        Scenario.from_toml(bad)
    assert str(info.value) == (
        f"scenario file {bad}: gravity must be one of 'paper', 'earth', 'moon', 'mars', "
        "'ceres', 'ryugu', 'zero' or three numbers [m/s^2], got 'jupiter'"
    )


def test_the_name_says_what_the_flags_changed():
    changed = scenario_from_args(
        parsed("simulate", "--period", "2", "--cycles", "1", "--trajectory", "linear")
    )
    assert changed.name == "comparison_1_spline with period=2, cycles=1, trajectory=linear"
    same = scenario_from_args(parsed("simulate", "comparison-2", "--period", "2"))
    assert same.name == "comparison_2_T2"  # the preset's own value: nothing changed
    named = scenario_from_args(parsed("simulate", "--period", "2", "--name", "mine"))
    assert named.name == "mine" and named.period == 2.0


def test_the_run_header_and_the_safe_speed_title_carry_the_new_name(tmp_path):
    out = run_cli(
        "simulate",
        "--period",
        "2",
        "--cycles",
        "1",
        "--trajectory",
        "linear",
        "-o",
        "r.npz",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[0].startswith(
        "run comparison_1_spline with period=2, cycles=1, trajectory=linear: simulated"
    )
    assert (
        gw.SimulationResult.load(tmp_path / "r.npz").scenario["name"].endswith("trajectory=linear")
    )
    found = run_cli("safe-speed", *SAFE_SPEED_SHORT, "--holding-force", "100")
    assert found.returncode == 0, found.stderr
    assert found.stdout.startswith(
        "fastest safe period of comparison_2_T2 with cycles=1, holding_force=100, dt=0.001, "
        "settle_time=0 on "
    )


def test_version_is_the_package_version():
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    out = run_cli("--version")
    assert out.returncode == 0
    assert out.stdout.strip() == f"gripwalk {version}" == f"gripwalk {gw.__version__}"


def test_info_shows_a_named_robot():
    out = run_cli("info", "--robot", "solo12")
    assert out.returncode == 0, out.stderr
    assert "solo12.urdf" in out.stdout and "12 leg joints" in out.stdout
    assert "total mass   1.6000 kg" not in out.stdout  # not the paper's robot


@pytest.mark.parametrize("command", ["simulate", "info"])
def test_robot_and_urdf_exclude_each_other_and_an_unknown_robot_lists_the_robots(command, tmp_path):
    both = run_cli(command, "--robot", "solo12", "--urdf", "X.urdf", cwd=tmp_path)
    assert both.returncode == 2
    assert both.stderr.splitlines() == [
        "gripwalk: error: --robot and --urdf exclude each other: --robot solo12 is a robot "
        "whose URDF gripwalk knows, --urdf X.urdf another one; give one of them"
    ]
    unknown = run_cli(command, "--robot", "unknownbot", cwd=tmp_path)
    assert unknown.returncode == 2
    assert unknown.stderr.splitlines() == [
        "gripwalk: error: --robot must be one of 'paper', 'solo12', got 'unknownbot' (or a "
        "robot registered with gripwalk.register('robot', name, ...)); or give a URDF file "
        "with --urdf"
    ]
    assert "None" not in unknown.stderr


def test_every_scenario_field_has_a_command_line_flag():
    from dataclasses import fields

    options = {
        option
        for action in build_parser()._subparsers._group_actions[0].choices["simulate"]._actions
        for option in action.option_strings
    }
    for field in fields(Scenario):
        flag = f"--{field.name.replace('_', '-')}"
        assert flag in options or f"--no-{flag[2:]}" in options, field.name
    flags = ["--terrain-size", "1.0,0.9", "--regrasp", "--stop-on-floating", "--grasp-tolerance"]
    changed = scenario_from_args(parsed("simulate", *flags, "0.02", "--terrain-resolution", "64"))
    assert changed.terrain_size == (1.0, 0.9) and changed.terrain_resolution == 64
    assert changed.regrasp is True and changed.stop_on_floating is True
    assert changed.grasp_tolerance == 0.02
    assert scenario_from_args(parsed("simulate", "--no-regrasp")).regrasp is False


def test_a_new_scenario_field_gets_its_flag_from_the_docstring():
    """A parameter added to a subclass of the scenario (and its part) needs no edit of the
    command line: its flag and help come from the field and the class docstring (the
    scenario's own fields take theirs from gripwalk.scenario_fields.FIELDS)."""
    from dataclasses import dataclass

    from gripwalk.commands.options import scenario_flags, scenario_switches
    from gripwalk.scenario_file import attribute_docs

    @dataclass(frozen=True)
    class Extended(Scenario):
        """A scenario with two more parameters.

        Attributes:
            spine_wear: the spines' wear limit [N], beside
                their holding force.
            shear_only: whether only the shear limit counts.
        """

        spine_wear: float = 2.0
        shear_only: bool = False

    assert (
        attribute_docs(Extended)["spine_wear"]
        == "the spines' wear limit [N], beside their holding force."
    )
    assert scenario_flags(Extended)["spine_wear"] == (
        float,
        "N",
        attribute_docs(Extended)["spine_wear"],
    )
    assert scenario_switches(Extended)["shear_only"] == "whether only the shear limit counts."
    # the real scenario: every plain field has its flag, with the curated help where given
    flags = scenario_flags()
    assert flags["period"][2] == "gait period [s]"
    assert {"sequence", "gravity", "name"}.isdisjoint(flags)


def test_every_command_writes_its_table_or_result_with_out():
    """--out names the output of simulate, sweep, safe-speed (its former --results still
    reads) and reproduce."""
    parser = build_parser()
    assert parser.parse_args(["simulate", "--out", "r.npz"]).out == "r.npz"
    assert parser.parse_args(["sweep", "--out", "s.csv"]).out == "s.csv"
    assert parser.parse_args(["safe-speed", "--out", "t.csv"]).out == "t.csv"
    assert parser.parse_args(["safe-speed", "--results", "t.csv"]).out == "t.csv"
    assert parser.parse_args(["reproduce", "--out", "folder"]).out == "folder"


def test_a_gripper_preset_on_the_command_line_then_the_flags_on_top():
    hubrobo = scenario_from_args(parsed("simulate", "--gripper", "hubrobo-v2.2"))
    assert (hubrobo.holding_force, hubrobo.detachment) == (3.2, "pulling")
    assert "holding_force=3.2, detachment=pulling" in hubrobo.name
    stronger = scenario_from_args(
        parsed("simulate", "--gripper", "hubrobo-v2.2", "--holding-force", "4")
    )
    assert (stronger.holding_force, stronger.detachment) == (4.0, "pulling")
    sources = run_cli("info", "--grippers")
    assert sources.returncode == 0 and "hubrobo-v2.2   holding_force = 3.2" in sources.stdout
    unknown = run_cli("simulate", "--gripper", "velcro", "--cycles", "1")
    assert unknown.returncode == 2 and unknown.stderr.startswith("gripwalk: error: gripper must be")
