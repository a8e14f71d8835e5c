"""`Scenario`: the paper's presets, validation with exact messages, TOML files.

The preset values are the paper's (Sections 4 and 5, and ``shared/reference.md``).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gripwalk as gw
from gripwalk.engine.assembly import gains_of, stance_of
from gripwalk.engine.control import PDController
from gripwalk.plan.crawl import CrawlPlanner
from gripwalk.plan.gait import CrawlGait
from gripwalk.scenario import Scenario
from gripwalk.scenario_checks import MAX_TIME_STEP
from gripwalk.world.contact import ContactModel

PAPER_COMMON = {
    "gravity": (0.0, 0.0, -9.81e-4),  # Earth's / 10,000 [m/s^2]
    "stiffness": 1000.0,  # K_s [N/m]
    "damping": 1.0,  # D_s [N s/m]
    "holding_force": 5.9,  # [N]
    "duty_ratio": 0.75,
    "stride": 0.05,  # R [m]
    "step_height": 0.03,  # H [m]
    "sequence": (1, 3, 4, 2),
}
#: The paper robot's stance [m] and PD gains, from its leg mapping: the presets leave
#: them to the robot.
PAPER_STANCE = (0.08, 0.19)
PAPER_GAINS = (3.0, 0.02)

FIELD_NAMES = [f.name for f in dataclasses.fields(Scenario)]


@functools.lru_cache(maxsize=1)
def _paper_robot():
    from gripwalk.model.robot import load_robot

    return load_robot()


def assert_paper_common(sc: Scenario) -> None:
    for name, value in PAPER_COMMON.items():
        assert getattr(sc, name) == value, name
    assert sc.base_height is None and sc.gripper_distance is None
    assert stance_of(sc, _paper_robot()) == PAPER_STANCE
    assert sc.kp is None and sc.kd is None
    assert gains_of(sc, _paper_robot()) == PAPER_GAINS


@pytest.mark.parametrize("trajectory", ["spline", "linear"])
def test_comparison_1_preset(trajectory):
    sc = Scenario.paper_comparison_1(trajectory)
    assert_paper_common(sc)
    assert sc.trajectory == trajectory
    assert sc.period == 4.0
    assert sc.cycles == 2
    assert sc.goal == pytest.approx(0.10, abs=1e-15)
    assert sc.duration == 8.0
    assert sc.name == f"comparison_1_{trajectory}"


@pytest.mark.parametrize("period", [2.0, 1.0])
def test_comparison_2_preset(period):
    sc = Scenario.paper_comparison_2(period)
    assert_paper_common(sc)
    assert sc.trajectory == "spline"
    assert sc.period == period
    assert sc.cycles == 4
    assert sc.goal == pytest.approx(0.20, abs=1e-15)
    assert sc.speed == pytest.approx(0.05 / period)
    assert sc.name == f"comparison_2_T{period:g}"


def test_presets_accept_changes_and_validate_them():
    sc = Scenario.paper_comparison_1("linear", seed=7, dt=5e-4)
    assert (sc.seed, sc.dt, sc.trajectory) == (7, 5e-4, "linear")
    with pytest.raises(gw.ConfigurationError, match=r"^period must be .*got -2\.0$"):
        Scenario.paper_comparison_2(-2.0)
    with pytest.raises(
        gw.ConfigurationError, match=r"^trajectory must be .*got 'cubic' \(or a swing registered"
    ):
        Scenario.paper_comparison_1("cubic")


def test_replace_changes_a_copy_and_validates():
    sc = Scenario.paper_comparison_1()
    changed = sc.replace(seed=7, dt=5e-4, gravity=(0.0, 0.0, -9.81e-3))
    assert (changed.seed, changed.dt, changed.gravity) == (7, 5e-4, (0.0, 0.0, -9.81e-3))
    assert (sc.seed, sc.dt) == (0, 2e-4)
    assert changed.replace(seed=0, dt=2e-4, gravity=(0.0, 0.0, -9.81e-4)) == sc
    assert sc.replace(gravity="earth").gravity == (0.0, 0.0, -9.80665)
    with pytest.raises(gw.ConfigurationError, match=r"^holding_force must be .*got -1\.0$"):
        sc.replace(holding_force=-1.0)
    with pytest.raises(gw.ConfigurationError, match=r"^unknown scenario parameter 'speed'"):
        sc.replace(speed=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.period = 1.0  # type: ignore[misc]


def test_derived_quantities():
    sc = Scenario(period=2.0, cycles=3, stride=0.04)
    assert sc.duration == 6.0
    assert sc.goal == pytest.approx(0.12)
    assert sc.speed == pytest.approx(0.02)
    assert sc.replace(goal_distance=0.05).goal == 0.05


BAD_VALUES = [
    ("period", 0.0),
    ("period", -4.0),
    ("period", float("nan")),
    ("duty_ratio", 0.6),
    ("duty_ratio", 1.0),
    ("stride", -0.05),
    ("step_height", -0.03),
    ("cycles", 0),
    ("cycles", 1.5),
    ("cycles", True),
    ("dt", 0.0),
    ("dt", -2e-4),
    ("kp", -3.0),
    ("kd", -0.02),
    ("torque_limit", 0.0),
    ("joint_damping", -0.01),
    ("joint_damping", float("nan")),
    ("armature", -1e-3),
    ("armature", "big"),
    ("stiffness", -1000.0),
    ("damping", -1.0),
    ("holding_force", -5.9),
    ("holding_force", 0.0),  # a gripper that holds nothing lets go at once
    ("holding_force", float("inf")),
    ("gravity", (float("nan"), 0.0, -9.81e-4)),
    ("gravity", (0.0, 0.0, float("-inf"))),
    ("gravity", (0.0, -9.81)),
    ("gravity", "jupiter"),
    ("trajectory", "cubic"),
    ("sequence", (1, 1, 3, 4)),
    ("sequence", (1, 2, 3)),
    ("sequence", (1, 2, 3, 5)),
    ("sequence", (1.5, 2, 3, 4)),
    ("integrator", "rk2"),
    ("detachment", "always"),
    ("seed", -1),
    ("terrain_hurst", 1.0),
    ("terrain_size", (1.2, 0.0)),
    ("terrain_resolution", 4),
    ("goal_tolerance", 0.0),
    ("base_height", 0.0),
    ("settle_time", -1.0),
    ("log_interval", -1e-3),
    ("regrasp", 1),
    ("ground_contact", "no"),
    ("stop_on_floating", "yes"),
]


@pytest.mark.parametrize(("name", "value"), BAD_VALUES, ids=[f"{n}={v!r}" for n, v in BAD_VALUES])
def test_bad_value_names_the_parameter_and_the_value(name, value):
    with pytest.raises(
        gw.ConfigurationError, match=rf"^{name} must .*got {re.escape(repr(value))}"
    ):
        Scenario(**{name: value})
    with pytest.raises(gw.ConfigurationError, match=rf"^{name} must "):
        Scenario.paper_comparison_1().replace(**{name: value})


@pytest.mark.parametrize("dt", [2.5e-3, 1e-2, 1.0])
def test_time_step_above_the_bound_states_the_bound(dt):
    assert MAX_TIME_STEP == 2e-3
    bound = r"^dt must be in \(0, 0\.002\] \[s\] "
    with pytest.raises(gw.ConfigurationError, match=rf"{bound}.*got {re.escape(repr(dt))}$"):
        Scenario(dt=dt)
    assert Scenario(dt=MAX_TIME_STEP).dt == MAX_TIME_STEP  # the bound itself is allowed


def test_a_grip_with_neither_spring_nor_damper_is_refused_naming_both():
    with pytest.raises(gw.ConfigurationError) as info:
        Scenario(stiffness=0.0, damping=0.0)
    assert str(info.value) == (
        "stiffness and damping must not both be 0 (a grip with neither spring nor damper "
        "holds nothing), got stiffness=0.0, damping=0.0"
    )
    with pytest.raises(gw.ConfigurationError, match="^stiffness and damping must not both"):
        Scenario.paper_comparison_2().replace(stiffness=0, damping=0)


@pytest.mark.parametrize(
    ("changes", "warning"),
    [
        ({"stiffness": 0.0}, "stiffness = 0: the grippers hold by their damping alone"),
        ({"kp": 0.0, "kd": 0.0}, "kp = kd = 0: the joints are limp"),
        (
            {"dt": 1e-7},
            "dt = 1e-07 s makes 82,500,000 steps of simulation (more than 10,000,000: "
            "minutes to hours of computing); the presets use dt = 0.0002 s",
        ),
        (  # at the presets' time step the walk's length is the cause, and it says so
            {"cycles": 2000, "period": 10.0},
            "dt = 0.0002 s makes 100,001,250 steps of simulation (more than 10,000,000: "
            "minutes to hours of computing); the walk lasts 20000.25 s (cycles = 2000 of "
            "period = 10 s, settle_time = 0.25 s)",
        ),
    ],
)
def test_legal_values_surely_not_meant_warn_naming_the_parameter(changes, warning):
    with pytest.warns(gw.errors.GripwalkWarning) as record:
        Scenario(**changes)
    assert [str(w.message)[: len(warning)] for w in record] == [warning]


def test_an_ordinary_scenario_does_not_warn():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Scenario.paper_comparison_2(period=1.0).replace(kd=0.0, damping=0.0, dt=1e-5)


def test_cli_prints_a_warning_as_one_line_and_refuses_nonsense_before_work(tmp_path):
    from commandline import run_cli

    def gripwalk(*args):
        return run_cli(*args, cwd=tmp_path)

    zero = gripwalk("simulate", "--holding-force", "0")
    assert zero.returncode == 2 and zero.stdout == ""
    assert zero.stderr.splitlines() == [
        "gripwalk: error: holding_force must be a finite number > 0 [N], got 0.0"
    ]
    neither = gripwalk("simulate", "--stiffness", "0", "--damping", "0")
    assert neither.returncode == 2 and "Traceback" not in neither.stderr
    assert neither.stderr.startswith("gripwalk: error: stiffness and damping must not both be 0")
    limp = gripwalk(
        "simulate", "--kp", "0", "--kd", "0", "--cycles", "1", "--dt", "1e-3", "-o", "x.npz"
    )
    assert limp.returncode == 0, limp.stderr
    assert limp.stderr.splitlines() == [
        "gripwalk: warning: kp = kd = 0: the joints are limp and do not follow the gait"
    ]


def test_configuration_errors_are_value_errors_and_gripwalk_errors():
    with pytest.raises(ValueError):
        Scenario(period=-1.0)
    with pytest.raises(gw.GripwalkError):
        Scenario(period=-1.0)


# --- TOML files ---------------------------------------------------------------------

ROUND_TRIP = [
    Scenario.paper_comparison_1("spline"),
    Scenario.paper_comparison_1("linear"),
    Scenario.paper_comparison_2(1.0),
    Scenario(
        name='odd "name" with \\ and\ttab\nnewline\x7f é',
        torque_limit=1.5,
        joint_damping=0.02,
        armature=1.5e-3,
        goal_distance=0.07,
        urdf="robots/other.urdf",
        gravity="moon",
        sequence=(2, 4, 1, 3),
        regrasp=True,
        ground_contact=False,
        stop_on_floating=True,
        integrator="rk4",
        detachment="pulling",
        terrain_size=(2.0, 1.5),
        dt=1.2345678901234567e-4,
        seed=123456789,
    ),
]


@pytest.mark.parametrize("sc", ROUND_TRIP, ids=[sc.name[:20] for sc in ROUND_TRIP])
def test_toml_round_trip(tmp_path, sc):
    path = tmp_path / "scenario.toml"
    path.write_text(sc.to_toml(), encoding="utf-8")
    loaded = Scenario.from_toml(path)
    assert loaded == sc
    assert loaded.to_toml() == sc.to_toml()


def test_dict_round_trip():
    sc = Scenario.paper_comparison_2(2.0, seed=3)
    values = sc.to_dict()
    assert set(values) == set(FIELD_NAMES)
    assert Scenario.from_dict(values) == sc
    assert json.loads(json.dumps(values)) == values  # plain values only


def test_toml_keys_are_the_field_names(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text('period = 2\ntrajectory = "linear"\ngravity = [0, 0, -1.62]\n')
    sc = Scenario.from_toml(path)
    assert sc == Scenario(period=2.0, trajectory="linear", gravity=(0.0, 0.0, -1.62))
    assert isinstance(sc.period, float)


def test_toml_unknown_key_names_the_key_and_the_file(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text("period = 2.0\nspeed = 0.025\n")
    with pytest.raises(
        gw.ConfigurationError,
        match=rf"^scenario file {re.escape(str(path))}: unknown key 'speed'; known keys: name,",
    ):
        Scenario.from_toml(path)


@pytest.mark.parametrize(
    ("line", "key", "expected"),
    [
        ('period = "fast"', "period", "a number"),
        ("cycles = 2.0", "cycles", "an integer"),
        ("cycles = true", "cycles", "an integer"),
        ("regrasp = 1", "regrasp", "true or false"),
        ("ground_contact = 0", "ground_contact", "true or false"),
        ("trajectory = 3", "trajectory", "a string"),
        ("gravity = 0.0", "gravity", "an array"),
        ('gravity = [0, 0, "down"]', "gravity", "an array of numbers"),
        ("sequence = [1.0, 3, 4, 2]", "sequence", "an array of integers"),
        ("period = 2021-05-27", "period", "a number"),
        ("[period]\nvalue = 2", "period", "a number"),
    ],
)
def test_toml_wrong_type_names_the_key_and_the_file(tmp_path, line, key, expected):
    path = tmp_path / "wrong.toml"
    path.write_text(line + "\n")
    with pytest.raises(
        gw.ConfigurationError,
        match=rf"^scenario file {re.escape(str(path))}: key '{key}' must be {expected}, got ",
    ):
        Scenario.from_toml(path)


def test_toml_bad_value_names_the_file_and_the_parameter(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("duty_ratio = 0.6\n")
    with pytest.raises(
        gw.ConfigurationError,
        match=rf"^scenario file {re.escape(str(path))}: duty_ratio must be in \[0\.75, 1\).*0\.6",
    ):
        Scenario.from_toml(path)


def test_toml_missing_and_malformed_files(tmp_path):
    missing = tmp_path / "missing.toml"
    with pytest.raises(gw.ConfigurationError, match=r"missing\.toml: no such file"):
        Scenario.from_toml(missing)
    broken = tmp_path / "broken.toml"
    broken.write_text("period = = 2\n")
    with pytest.raises(gw.ConfigurationError, match=r"broken\.toml: not valid TOML"):
        Scenario.from_toml(broken)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"period = \xff\xfe\n")
    with pytest.raises(gw.ConfigurationError, match=r"binary\.toml: cannot be read"):
        Scenario.from_toml(binary)


def test_toml_huge_integers_and_deep_arrays_are_configuration_errors(tmp_path):
    path = tmp_path / "huge.toml"
    for text in (
        "period = 1" + "0" * 400,  # too large for a float
        "seed = 1" + "0" * 5000,  # too many digits for Python's int parser
        "gravity = " + "[" * 3000 + "]" * 3000,  # nested too deep for the parser
        "terrain_size = [1" + "0" * 400 + ", 1.0]",
        "gravity = [0, 0, -1" + "0" * 400 + "]",
    ):
        path.write_text(text + "\n")
        with pytest.raises(gw.ConfigurationError, match=r"^scenario file "):
            Scenario.from_toml(path)


# --- property tests -------------------------------------------------------------------

SCALARS = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.integers(min_value=-5, max_value=10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1.0, max_value=5.0),
    st.text(st.characters(exclude_categories=("Cs",)), max_size=12),
    st.sampled_from(["spline", "linear", "euler", "rk4", "norm", "pulling", "paper", "moon"]),
)
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=5), st.lists(st.lists(SCALARS, max_size=3)))
DEFAULTS = Scenario().to_dict()


@st.composite
def scenario_values(draw) -> dict:
    """A random subset of keys (plus maybe an unknown one); defaults or random values."""
    keys = draw(st.lists(st.sampled_from(FIELD_NAMES), unique=True, max_size=8))
    values = {}
    for key in keys:
        default = DEFAULTS[key]
        if default is not None and draw(st.booleans()):
            values[key] = default
        else:
            values[key] = draw(VALUES)
    if draw(st.integers(0, 9)) == 0:
        values[draw(st.text(min_size=1, max_size=8))] = draw(VALUES)
    return values


def toml_value(value) -> str:
    """TOML text of a value (an independent writer: JSON escapes for strings)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return repr(value)


def toml_document(values: dict) -> str:
    return "".join(f"{json.dumps(key)} = {toml_value(value)}\n" for key, value in values.items())


def loads_or_gripwalk_error(load) -> Scenario | None:
    try:
        return load()
    except gw.GripwalkError:
        return None


@pytest.fixture(scope="module")
def toml_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("toml")


PROPERTY_SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)


@PROPERTY_SETTINGS
@given(values=scenario_values())
def test_random_dicts_load_or_raise_gripwalk_errors(values):
    sc = loads_or_gripwalk_error(lambda: Scenario.from_dict(values, source="random dict"))
    if sc is not None:
        assert Scenario.from_dict(sc.to_dict()) == sc


@PROPERTY_SETTINGS
@given(values=scenario_values())
def test_random_toml_documents_load_or_raise_gripwalk_errors(toml_dir, values):
    path = toml_dir / "random.toml"
    path.write_text(toml_document(values), encoding="utf-8")
    sc = loads_or_gripwalk_error(lambda: Scenario.from_toml(path))
    if sc is not None:
        path.write_text(sc.to_toml(), encoding="utf-8")
        assert Scenario.from_toml(path) == sc


SNIPPETS = st.lists(
    st.one_of(
        st.sampled_from(
            [
                "period",
                "cycles",
                "gravity",
                "sequence",
                "name",
                " = ",
                "=",
                "[",
                "]",
                "{",
                "}",
                ",",
                '"',
                "'''",
                "\n",
                "#",
                ".",
                "1.5",
                "-3",
                "1e400",
                "inf",
                "nan",
                "true",
                "0x1F",
                "1979-05-27",
                "[table]",
                "[[array]]",
            ]
        ),
        st.text(max_size=6),
    ),
    max_size=25,
).map("".join)


@PROPERTY_SETTINGS
@given(text=SNIPPETS)
def test_random_text_loads_or_raises_gripwalk_errors(toml_dir, text):
    path = toml_dir / "snippet.toml"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    loads_or_gripwalk_error(lambda: Scenario.from_toml(path))


@PROPERTY_SETTINGS
@given(data=st.binary(max_size=64))
def test_random_bytes_load_or_raise_gripwalk_errors(toml_dir, data):
    path = toml_dir / "bytes.toml"
    path.write_bytes(data)
    loads_or_gripwalk_error(lambda: Scenario.from_toml(path))


AGREEMENT = [
    (CrawlGait, "sequence", (1.0, 3.0, 4.0, 2.0)),
    (CrawlGait, "sequence", np.array([1, 3, 4, 2])),
    (CrawlGait, "cycles", np.int64(3)),
    (CrawlGait, "period", np.float32(2.0)),
    (CrawlGait, "duty_ratio", 0.7),
    (ContactModel, "stiffness", np.float32(1000.0)),
    (ContactModel, "holding_force", 0.0),
    (ContactModel, "regrasp", np.True_),
    (ContactModel, "anchor", "elsewhere"),
    (PDController, "kp", np.float64(2.5)),
    (PDController, "torque_limit", 0.0),
    (CrawlPlanner, "trajectory", "cubic"),
    (CrawlPlanner, "base_height", -0.01),
]


@pytest.mark.parametrize(
    ("part", "name", "value"), AGREEMENT, ids=[f"{n}={v!r}" for _, n, v in AGREEMENT]
)
def test_a_scenario_accepts_what_its_parts_accept_with_their_messages(part, name, value):
    """The scenario delegates its parts' parameters to the parts: one rule each."""
    try:
        made = part(**{name: value})
    except gw.ConfigurationError as error:
        with pytest.raises(gw.ConfigurationError) as info:
            Scenario(**{name: value})
        assert str(info.value) == str(error)
    else:
        scenario = Scenario(**{name: value})
        assert getattr(scenario, name) == getattr(made, name)
        assert type(getattr(scenario, name)) is type(getattr(made, name))
