"""The command line: exit codes, one-line errors without traceback, result files."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from gripwalk.analysis.results import SimulationResult
from gripwalk.cli import main

SHORT = ["--cycles", "1", "--period", "1", "--dt", "5e-4", "--settle-time", "0"]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gripwalk", *args], capture_output=True, text=True, timeout=600
    )


def test_help_lists_the_commands():
    out = run_cli("--help")
    assert out.returncode == 0
    for command in ("simulate", "info"):
        assert command in out.stdout


def test_info_prints_the_robot():
    out = run_cli("info")
    assert out.returncode == 0
    assert "total mass   1.6000 kg" in out.stdout
    # the calibrated joints (robot_description/README.md): URDF damping, legs.toml armature
    assert "joints       viscous damping 0.049945 N m s/rad, rotor armature 0.0029587" in out.stdout
    # the default walk's period, the scenario's: the paper robot's motion pulls 1 %
    assert (
        "period       T = 4 s for the default walk, the scenario's (its motion pulls 0.0555 N"
        in (out.stdout)
    )


def test_simulate_writes_a_result_that_matches_the_summary(tmp_path, capsys):
    path = tmp_path / "run.npz"
    assert main(["simulate", *SHORT, "--out", str(path)]) == 0
    printed = capsys.readouterr().out
    result = SimulationResult.load(path)
    summary = result.summary()
    assert f"{summary['max_force'][0]:11.4f}" in printed
    assert result.scenario["period"] == 1.0 and result.scenario["cycles"] == 1
    assert np.all(np.isfinite(result.q))


def test_simulate_no_ground_contact_flag(tmp_path, capsys):
    path = tmp_path / "through.npz"
    assert main(["simulate", *SHORT, "--no-ground-contact", "--out", str(path)]) == 0
    assert SimulationResult.load(path).scenario["ground_contact"] is False
    assert main(["simulate", *SHORT, "--out", str(path)]) == 0
    assert SimulationResult.load(path).scenario["ground_contact"] is True


def test_configuration_error_exits_2_with_one_line():
    out = run_cli("simulate", "--duty-ratio", "0.5")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "duty_ratio must be in [0.75, 1)" in lines[0]
    assert "Traceback" not in out.stderr


def test_unknown_scenario_file_exits_2(tmp_path):
    out = run_cli("simulate", str(tmp_path / "missing.toml"))
    assert out.returncode == 2
    assert "missing.toml: no such file" in out.stderr
    assert "Traceback" not in out.stderr


def test_toml_scenario_with_unknown_key_exits_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("period = 2.0\nspeeed = 3\n")
    out = run_cli("simulate", str(path))
    assert out.returncode == 2
    assert "unknown key 'speeed'" in out.stderr and "bad.toml" in out.stderr


def test_usage_error_exits_2():
    out = run_cli("simulate", "--period", "fast")
    assert out.returncode == 2
    assert "invalid float value" in out.stderr


def test_divergence_exits_1_in_one_line_and_keeps_the_partial_result(tmp_path):
    path = tmp_path / "x.npz"
    out = run_cli("simulate", *SHORT, "--kp", "1e5", "--dt", "2e-3", "--out", str(path))
    assert out.returncode == 1, out.stderr
    assert "diverged" in out.stderr and "smaller time step" in out.stderr
    assert "Traceback" not in out.stderr and "np.float64" not in out.stderr
    assert out.stderr.count("\n") == 1  # one line
    # the steps before the divergence, in the result file the line names
    assert f"the result up to here is written to {path}" in out.stderr
    partial = SimulationResult.load(path)
    assert 0 < partial.time[-1] < 1.0


def test_a_negative_number_is_read_as_the_options_value_and_refused():
    out = run_cli("simulate", "--dt", "-1e-4")
    assert out.returncode == 2
    assert out.stderr == "gripwalk: error: dt must be a finite number > 0 [s], got -0.0001\n"


def test_a_broken_urdf_is_one_line_without_the_parsers_own(tmp_path):
    urdf = tmp_path / "broken.urdf"
    urdf.write_text(
        '<robot name="x"><link name="a"/><joint name="j" type="revolute">'
        '<parent link="a"/><child link="b"/></joint></robot>'
    )
    out = run_cli("simulate", "--urdf", str(urdf))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1, out.stderr
    assert out.stderr.startswith(f"gripwalk: error: robot description {urdf}: not a valid URDF")
    assert "does not specify limits" in out.stderr  # urdfdom's reason, in gripwalk's line


def test_every_warning_is_one_line(capsys):
    import warnings

    from gripwalk.cli import _one_line_warning
    from gripwalk.errors import GripwalkWarning

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = _one_line_warning
        warnings.warn("the joints are limp", GripwalkWarning, stacklevel=1)
        warnings.warn("invalid value\nencountered in divide", RuntimeWarning, stacklevel=1)
    assert capsys.readouterr().err.splitlines() == [
        "gripwalk: warning: the joints are limp",
        "gripwalk: warning: RuntimeWarning: invalid value encountered in divide",
    ]


def test_backends_give_the_same_summary(tmp_path, capsys):
    printed = {}
    for backend in ("python", "auto"):
        assert (
            main(["simulate", *SHORT, "--backend", backend, "--out", str(tmp_path / "r.npz")]) == 0
        )
        printed[backend] = capsys.readouterr().out
        (tmp_path / "r.npz").unlink()  # a replaced file would add a notice to the output
    assert printed["python"] == printed["auto"]


def test_a_typo_in_a_flag_is_one_line_with_the_nearest_flag():
    out = run_cli("simulate", "--perod", "2", "--cyles", "1")
    assert out.returncode == 2
    assert out.stderr == (
        "gripwalk: error: unrecognized arguments: --perod --cyles 1 (--perod: did you mean "
        "--period?; --cyles: did you mean --cycles?); 'gripwalk simulate --help' lists them\n"
    )
    out = run_cli("simulat")
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "invalid choice: 'simulat'" in out.stderr
