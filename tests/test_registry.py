"""Parts by name (gripwalk.registry): a user's integrator, swing, gripper preset, robot
and controller, registered from a script, run from a scenario, a TOML file, a sweep and
the command line; and what is refused."""

from __future__ import annotations

import dataclasses
import importlib
import os
import re
from pathlib import Path

import numpy as np
import pytest
from commandline import run_cli

import gripwalk as gw
from gripwalk import registry
from gripwalk.errors import ConfigurationError

GUIDE = Path(__file__).resolve().parent.parent / "docs" / "guide" / "registries.md"
#: one short cycle, coarse steps: each run takes about a second natively
SHORT = {"cycles": 1, "dt": 5e-4, "settle_time": 0.0}


def guide_block(language: str, index: int = 0) -> str:
    return re.findall(rf"```{language}\n(.*?)```", GUIDE.read_text(), flags=re.S)[index]


@pytest.fixture
def clean_registry(monkeypatch):
    """Every table as gripwalk ships it after the test, whatever the test registered."""
    tables = {kind: dict(registry._table(kind)) for kind in registry.KINDS}
    origins, loaded = dict(registry._ORIGINS), dict(registry._LOADED)
    monkeypatch.setenv(registry.PLUGINS_VARIABLE, "")  # (and as it was after the test)
    yield
    for kind, saved in tables.items():
        table = registry._table(kind)
        table.clear()
        table.update(saved)
    registry._ORIGINS.clear()
    registry._ORIGINS.update(origins)
    registry._LOADED.clear()
    registry._LOADED.update(loaded)


@pytest.fixture
def plugin(tmp_path, clean_registry) -> Path:
    """The guide's plugin (an integrator, a swing, a gripper preset), as parts.py."""
    path = tmp_path / "parts.py"
    path.write_text(guide_block("python"))
    return path


def test_the_guides_plugin_is_short():
    """Each part in under 20 lines, the file included."""
    assert len(guide_block("python").strip().splitlines()) < 30


def test_the_plugin_registers_three_names(plugin):
    registry.load_plugin(plugin)
    assert registry.names("integrator")[-1] == "heun"
    assert registry.names("swing")[-1] == "box"
    assert registry.names("gripper")[-1] == "microspine-12"
    assert registry.origin("swing", "box") == str(plugin)
    assert registry.origin("swing", "spline") == "gripwalk"
    assert registry.registered()["swing"] == ("box",)


def test_a_registered_swing_is_the_plans_and_runs_compiled(plugin, kernel, robot):
    """trajectory = "box" in a TOML file: the swings are the box's (up H, across,
    down), the base the spline's, and the compiled loop runs it."""
    registry.load_plugin(plugin)
    toml = plugin.parent / "walk.toml"
    toml.write_text('trajectory = "box"\nperiod = 2.0\ncycles = 1\ndt = 5e-4\nsettle_time = 0\n')
    sc = gw.Scenario.from_toml(toml)
    result = gw.simulate(sc, robot=robot)
    assert result.backend == "native"
    from gripwalk.engine.assembly import build_world

    plan = build_world(sc, robot).plan
    swing = plan.swings[0]
    x0, xf, t0, tf = swing.path.start, swing.path.end, swing.t_start, swing.t_end
    quarter = t0 + 0.25 * (tf - t0)
    above = np.array([0.0, 0.0, sc.step_height])
    assert np.allclose(swing.path.positions(np.array([quarter]))[0], x0 + above, atol=1e-12)
    assert np.allclose(swing.path.positions(np.array([t0 + 0.75 * (tf - t0)]))[0], xf + above)
    spline = build_world(sc.replace(trajectory="spline"), robot).plan
    assert np.array_equal(plan.base.coefficients, spline.base.coefficients)


def test_a_registered_integrator_is_the_one_that_runs(clean_registry, tmp_path, robot):
    """Semi-implicit Euler written out again and registered: the Python stepper runs
    it, to the bit of the built-in one. The guide's Heun step (second order) lands
    within 0.4 % of RK4's peak forces at dt = 0.5 ms, closer than Euler (first order)."""

    def copy_of_euler(model, q, v, accel, dt):
        import pinocchio as pin

        v_next = v + accel(q, v) * dt
        return pin.integrate(model, q, v_next * dt), v_next

    gw.register("integrator", "euler-copy", copy_of_euler)
    sc = gw.Scenario.paper_comparison_2(period=2.0).replace(**SHORT)
    mine = gw.simulate(sc.replace(integrator="euler-copy"), robot=robot)
    built_in = gw.simulate(sc, robot=robot, backend="python")
    assert mine.backend == "python"
    assert np.array_equal(mine.gripper_force, built_in.gripper_force)
    assert np.array_equal(mine.q, built_in.q)
    path = tmp_path / "parts.py"
    path.write_text(guide_block("python"))
    registry.load_plugin(path)
    heun = gw.simulate(sc.replace(integrator="heun"), robot=robot)
    rk4 = gw.simulate(sc.replace(integrator="rk4"), robot=robot)
    peaks = [np.array(r.summary()["max_force"]) for r in (heun, rk4, built_in)]
    assert np.allclose(peaks[0], peaks[1], rtol=0.004), peaks
    assert np.abs(peaks[0] - peaks[1]).max() < 0.5 * np.abs(peaks[2] - peaks[1]).max(), peaks


def test_a_gripper_preset_by_name_in_toml_and_on_the_command_line(plugin):
    registry.load_plugin(plugin)
    toml = plugin.parent / "grip.toml"
    toml.write_text('gripper = "microspine-12"\nshear = 10.0\n')
    sc = gw.Scenario.from_toml(toml)
    assert (sc.holding_force, sc.detachment, sc.pull_off) == (12.0, "envelope", 6.0)
    assert sc.shear == 10.0  # the file's own key wins over the preset
    assert sc == gw.Scenario().with_gripper("microspine-12").replace(shear=10.0)


def test_the_command_line_runs_the_plugins_parts(plugin):
    """gripwalk --plugin parts.py: the names in flags and in the scenario file."""
    toml = plugin.parent / "walk.toml"
    toml.write_text(guide_block("toml").replace("cycles = 1", "cycles = 1\ndt = 5e-4"))
    out = plugin.parent / "run.npz"
    done = run_cli(
        "--plugin", str(plugin), "simulate", str(toml), "--settle-time", "0", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr
    result = gw.SimulationResult.load(out)
    assert result.scenario["trajectory"] == "box"
    assert result.scenario["integrator"] == "heun"
    assert result.scenario["holding_force"] == 12.0
    shown = run_cli("info", "--parts", "--plugin", str(plugin))
    assert shown.returncode == 0, shown.stderr
    assert f"heun (from {plugin})" in shown.stdout
    refused = run_cli("simulate", "--trajectory", "box", "--cycles", "1")  # no plugin
    assert refused.returncode == 2
    assert refused.stderr.count("\n") == 1 and "trajectory must be one of" in refused.stderr
    assert "box" in refused.stderr and "Traceback" not in refused.stderr


def test_a_registered_robot_and_controller(clean_registry, robot, tmp_path):
    """A robot by name (its URDF and leg file) and a controller made from the scenario:
    the same walk as the objects given by hand."""
    from gripwalk.engine.assembly import make_controller
    from gripwalk.engine.control import PDController
    from gripwalk.engine.own_parts import DampedPD
    from gripwalk.model.robot import default_urdf_path

    urdf = default_urdf_path()
    gw.register("robot", "paper-again", (urdf, urdf.parent / "legs.toml"))
    gw.register("controller", "damped", lambda sc, robot: DampedPD(sc.part(PDController), 0.01))
    sc = gw.Scenario.paper_comparison_2(period=2.0).replace(**SHORT)
    named = gw.simulate(sc.replace(robot="paper-again", controller="damped"))
    by_hand = gw.simulate(sc, robot=robot, controller=DampedPD(make_controller(sc), 0.01))
    assert np.array_equal(named.gripper_force, by_hand.gripper_force)
    assert named.scenario["controller"] == "damped"
    toml = tmp_path / "robot.toml"
    toml.write_text('robot = "paper-again"\ncontroller = "damped"\n')
    assert gw.Scenario.from_toml(toml).controller == "damped"


def test_a_sweep_on_worker_processes_knows_the_plugins_names(plugin, kernel):
    """use_plugins puts the plugin in GRIPWALK_PLUGINS (for processes started from
    this one), and the sweep's worker processes load every plugin this one ran."""
    from gripwalk.studies.sweeps import sweep

    registry.load_plugin(plugin)
    assert os.environ[registry.PLUGINS_VARIABLE] == str(plugin)  # (for Dask's workers)
    base = gw.Scenario.paper_comparison_2(period=2.0).replace(**SHORT)
    table = sweep(base, {"trajectory": ["spline", "box"]}, executor="processes", workers=2)
    assert list(table["trajectory"]) == ["spline", "box"]
    assert list(table["status"]) == ["ok", "ok"], list(table["error"])
    assert table["peak_force_N"].iloc[0] != table["peak_force_N"].iloc[1]
    registry.use_plugins([str(plugin)])  # (once)
    assert os.environ[registry.PLUGINS_VARIABLE] == str(plugin)


def test_bad_registrations_are_refused_before_anything_is_registered(clean_registry):
    def path(x0, xf, t0, tf, h):
        from gripwalk.plan.trajectory import LinearSegment, Path

        return Path([LinearSegment(t0, tf, x0, x0 + [0.0, 0.0, h])])  # ends above xf

    cases = [
        (("wheel", "x", print), "kind must be one of"),
        (("swing", "spline", path), "gripwalk's own swing"),
        (("swing", "bad name", path), "name must be"),
        (("swing", "up", path), "must go from x0 at t0 to xf at tf"),
        (("swing", "one", lambda x0: x0), "must take 5 arguments"),
        (("swing", "none", lambda *a: None), "must return a gripwalk.plan.trajectory.Path"),
        (("gripper", "g", {"grip": 3.0}), "'grip' is not a gripper preset's parameter"),
        (("gripper", "g", {"stiffness": 3.0}), "'stiffness' is not a gripper preset's"),
        (("gripper", "g", {"holding_force": -1.0}), "holding_force"),
        (("gripper", "g", [1.0]), "must be a dict"),
        (("robot", "r", "/no/such.urdf"), "no such URDF file"),
        (("integrator", "i", 3.0), "must be a function"),
        (("controller", "c", lambda sc: None), "must take 2 arguments"),
    ]
    for args, words in cases:
        with pytest.raises(ConfigurationError, match=re.escape(words)):
            gw.register(*args)
    assert registry.registered() == {kind: () for kind in registry.KINDS}
    gw.register("gripper", "g", {"holding_force": 4.0})
    with pytest.raises(ConfigurationError, match="already registered"):
        gw.register("gripper", "g", {"holding_force": 5.0})
    gw.register("gripper", "g", {"holding_force": 5.0}, replace=True)
    assert gw.Scenario().with_gripper("g").holding_force == 5.0


def test_an_unknown_name_lists_every_known_one(clean_registry):
    gw.register("swing", "quintic2", registry.lookup("swing", "quintic"))
    with pytest.raises(ConfigurationError) as caught:
        gw.Scenario(trajectory="quintc")
    message = str(caught.value)
    assert "trajectory must be one of 'spline', 'linear', 'quintic', 'quintic2', got" in message
    for field, value in (("integrator", "rk5"), ("controller", "lqr"), ("robot", "go1")):
        with pytest.raises(ConfigurationError, match=f"{field} must be one of"):
            gw.Scenario(**{field: value})


def test_a_plugin_that_fails_is_one_line(tmp_path, clean_registry):
    broken = tmp_path / "broken.py"
    broken.write_text("import gripwalk\ngripwalk.register('swing', 'spline', print)\n")
    with pytest.raises(ConfigurationError, match=r"plugin .*broken.py: name 'spline' is"):
        registry.load_plugin(broken)
    raising = tmp_path / "raising.py"
    raising.write_text("1 / 0\n")
    done = run_cli("--plugin", str(raising), "info", "--parts")
    assert done.returncode == 2
    assert (
        done.stderr == f"gripwalk: error: plugin {raising}: ZeroDivisionError: division by zero\n"
    )
    missing = run_cli("--plugin", "no_such_module_here", "info")
    assert missing.returncode == 2 and "no such module" in missing.stderr
    # a plugin that fails half way leaves none of its names; mended, it loads
    half = tmp_path / "half.py"
    half.write_text("import gripwalk\ngripwalk.register('gripper', 'half', {})\n1 / 0\n")
    with pytest.raises(ConfigurationError, match="ZeroDivisionError"):
        registry.load_plugin(half)
    assert "half" not in registry.names("gripper")
    half.write_text("import gripwalk\ngripwalk.register('gripper', 'half', {})\n")
    registry.load_plugin(half)
    assert "half" in registry.names("gripper")


def test_a_bad_plugin_in_the_environment_is_one_line(tmp_path):
    import subprocess
    import sys

    env = {**os.environ, registry.PLUGINS_VARIABLE: str(tmp_path / "gone.py")}
    done = subprocess.run(
        [sys.executable, "-m", "gripwalk", "simulate", "--cycles", "1"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr == f"gripwalk: error: plugin {tmp_path / 'gone.py'}: no such file\n"


def test_an_old_result_file_ran_the_pd_controller():
    """Format 3 adds the scenario's controller: a file before it loads with "pd"."""
    data = Path(__file__).resolve().parent / "data" / "result_v1.npz"
    assert gw.SimulationResult.load(data).scenario["controller"] == "pd"


def test_the_registry_tables_are_the_owners():
    """One table a kind, in the module that owns the part."""
    for kind, spec in registry.KINDS.items():
        table = getattr(importlib.import_module(spec.home), spec.table)
        assert registry._table(kind) is table
        assert dataclasses.is_dataclass(gw.Scenario) and spec.field in (
            {f.name for f in dataclasses.fields(gw.Scenario)} | {"gripper"}
        )


def test_a_plugins_dataclass_part(tmp_path, clean_registry, robot):
    """A plugin file may define its parts as dataclasses (string annotations resolve:
    the plugin is a module of sys.modules), made from the scenario by name."""
    path = tmp_path / "softer.py"
    path.write_text(
        "from __future__ import annotations\n"
        "from dataclasses import dataclass\n"
        "import gripwalk as gw\n"
        "from gripwalk.engine.control import PDController\n\n\n"
        "@dataclass(frozen=True)\n"
        "class Softer(PDController):\n"
        "    scale: float = 0.5\n\n"
        "    def torques(self, t, angles, rates, angles_desired, rates_desired, state):\n"
        "        tau = super().torques(t, angles, rates, angles_desired, rates_desired, state)\n"
        "        return self.scale * tau\n\n\n"
        "gw.register('controller', 'softer', lambda sc, robot: sc.part(Softer))\n"
    )
    registry.load_plugin(path)
    from gripwalk.engine.assembly import build_world

    sc = gw.Scenario.paper_comparison_2().replace(controller="softer", kp=3.0, kd=0.02)
    controller = build_world(sc, robot).controller
    assert type(controller).__name__ == "Softer" and controller.scale == 0.5
    assert (controller.kp, controller.kd) == (3.0, 0.02)
    assert registry.origin("controller", "softer") == str(path)


def test_the_flags_help_names_every_built_in_part():
    """--robot and --gripper name gripwalk's own parts in their help (written out, so
    that building the parser loads neither the robots nor installed plugins)."""
    from gripwalk.cli import build_parser
    from gripwalk.model.robot import ROBOTS
    from gripwalk.world.gripper_presets import GRIPPER_PRESETS

    parser = build_parser(only="simulate")
    sub = next(a for a in parser._actions if a.dest == "command").choices["simulate"]
    helps = {a.dest: a.help for a in sub._actions}
    assert all(name in helps["gripper"] for name in GRIPPER_PRESETS)
    assert all(name in helps["robot"] for name in ROBOTS)
