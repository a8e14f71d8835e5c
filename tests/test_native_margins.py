"""The native backend's stability margins (gripwalk/engine/native/margins.cpp) equal the
Python reference ``gripwalk.analysis.stability.margin_series``: on random stances of 0 to 6
grasping grippers, on degenerate ones, and on the logged samples of real runs.

margins.cpp mirrors margin_series operation by operation, in numpy's order (its
einsum's three-term dot products included), so on x86-64 the two agree bit for bit,
signed zeros included; where numpy's einsum adds in another order (another
platform's SIMD, a fused multiply-add) they are held to 1e-12 instead.
"""

from __future__ import annotations

import platform

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.analysis.stability import margin_series
from gripwalk.engine import native
from gripwalk.engine.native import margins as kernel_margins
from gripwalk.engine.native.stepper import NativeStepper
from gripwalk.errors import ConfigurationError
from gripwalk.model.robot import load_robot

MASS = 2.25
L, HEIGHT = 0.14, 0.11
#: The paper robot's square stance, in leg order.
SQUARE = np.array([(L, L, 0.0), (-L, L, 0.0), (-L, -L, 0.0), (L, -L, 0.0)])
#: Where numpy does not add as margins.cpp does: the largest difference allowed.
ATOL = RTOL = 1e-12


def _einsum_adds_as_the_kernel() -> bool:
    """Whether numpy's einsum "...i,...i->..." adds a 3-vector's products as
    margins.cpp's dot does: (x0 y0 + x2 y2) + x1 y1, each lane from +0."""
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(2, 1000, 3)) * 10.0 ** rng.uniform(-3, 3, size=(2, 1000, 3))
    p = x * y
    mirrored = ((p[:, 0] + 0.0) + p[:, 2]) + (p[:, 1] + 0.0)
    return np.array_equal(np.einsum("...i,...i->...", x, y), mirrored)


#: Whether the compiled margins must equal numpy's bit for bit (x86-64's numpy).
BIT_EQUAL = _einsum_adds_as_the_kernel()


def assert_margins_equal(case: str, got, want) -> None:
    """The compiled margins ``got`` are numpy's ``want``: the same dtypes and shapes, and
    bit for bit (signed zeros included) where :data:`BIT_EQUAL`, else to 1e-12 (the
    weakest edges then not compared: a tie may break either way)."""
    assert got is not None, f"{case}: the kernel did not take the arguments"
    for name, a, b in zip(("tumble", "margin", "edge"), got, want, strict=True):
        where = f"{case}: {name}"
        assert a.dtype == b.dtype and a.shape == b.shape, where
        if BIT_EQUAL:
            np.testing.assert_array_equal(a, b, err_msg=where)
            numbers = ~np.isnan(b)  # a NaN's sign is not numpy's to keep
            np.testing.assert_array_equal(np.signbit(a[numbers]), np.signbit(b[numbers]), where)
        elif name != "edge":
            np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL, err_msg=where)


def both(*arguments):
    """The compiled margins and numpy's of the same arguments."""
    with np.errstate(all="ignore"):  # numpy's warnings on NaN stances
        return native.margin_series(*arguments), margin_series(*arguments)


def stances(rng, samples: int, n: int, counts, scale: float = 1.0):
    """Random stances on ``n`` grippers (a noisy square for four, a noisy circle
    otherwise) with ``counts`` (a choice per sample) of them grasping."""
    if n == 4:
        feet = SQUARE * scale + rng.normal(scale=0.02 * scale, size=(samples, 4, 3))
    else:
        angles = 2 * np.pi * np.arange(n) / max(n, 1)
        ring = np.stack((np.cos(angles), np.sin(angles), np.zeros(n)), axis=-1) * L * scale
        feet = ring + rng.normal(scale=0.02 * scale, size=(samples, n, 3))
    com = np.array([0.0, 0.0, HEIGHT * scale]) + rng.normal(scale=0.05 * scale, size=(samples, 3))
    grasping = np.zeros((samples, n), dtype=bool)
    for s, k in enumerate(rng.choice(counts, size=samples)):
        grasping[s, rng.choice(n, size=k, replace=False)] = True
    return feet, com, grasping


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64's numpy only")
def test_on_x86_64_numpy_adds_as_the_kernel():
    """margins.cpp's dot products add in the order of numpy's SSE2 einsum loop: on
    x86-64 the margins must be bit-equal (a numpy that adds otherwise fails here)."""
    assert BIT_EQUAL


def test_the_kernel_is_built_with_the_margins(kernel):
    assert native.MARGINS_SOURCE in native.SOURCES
    assert str(native.MARGINS_SOURCE) in kernel.command
    assert native.load().gw_margins_version() == native.MARGINS_VERSION


@pytest.mark.parametrize("k", [0, 1, 2, 3, 4])
def test_random_stances_on_k_of_four_grippers(kernel, k):
    """Segments (2), triangles (3), quadrilaterals (4) and free tumbling (0, 1): random
    stances, CoMs, gravities and accelerations, holding forces per gripper, one for
    all, or 0; every tenth trial a weightless stance (the acceleration is gravity)."""
    rng = np.random.default_rng(k)
    for trial in range(40):
        samples = int(rng.integers(1, 300))
        scale = 10.0 ** rng.uniform(-2, 1)
        feet, com, grasping = stances(rng, samples, 4, [k], scale)
        gravity = rng.normal(size=3) * 10.0 ** rng.uniform(-4, 1)
        acceleration = rng.normal(scale=0.3, size=(samples, 3)) * 10.0 ** rng.uniform(-4, 0)
        if trial % 10 == 0:
            acceleration[::2] = gravity
        holding = [rng.uniform(0.0, 10.0, 4), 5.9, 0.0][trial % 3]
        arguments = (com, feet, grasping, MASS, gravity, holding, acceleration)
        assert_margins_equal(f"{k} grippers, trial {trial}", *both(*arguments))


@pytest.mark.parametrize("n", [0, 2, 5, 6])
def test_random_stances_on_other_numbers_of_grippers(kernel, n):
    """Five or six grasping grippers take _grip_all's masked sum, as two do."""
    rng = np.random.default_rng(10 + n)
    for trial in range(20):
        samples = int(rng.integers(0, 200))
        feet, com, grasping = stances(rng, samples, n, list(range(n + 1)))
        gravity = (0.0, 0.0, -1.62) if trial % 2 else rng.normal(size=3)
        acceleration = rng.normal(scale=0.5, size=(samples, 3))
        holding = [rng.uniform(0.0, 10.0, n), 5.9, 0.0][trial % 3]
        arguments = (com, feet, grasping, MASS, gravity, holding, acceleration)
        assert_margins_equal(f"{n} grippers, trial {trial}", *both(*arguments))


def _degenerate(case: str):
    """Arguments of stances where margin_series takes its special branches."""
    rng = np.random.default_rng(len(case))
    feet = np.repeat(SQUARE[None], 8, axis=0)
    com = np.repeat([[0.0, 0.0, HEIGHT]], 8, axis=0)
    grasping = np.array([[1, 1, 1, 1], [1, 1, 1, 0], [1, 0, 1, 0], [1, 1, 0, 0]] * 2, dtype=bool)
    gravity, acceleration = np.array([0.0, 0.0, -1.62]), np.zeros((8, 3))
    holding = 5.9
    if case == "com on an edge":  # exactly (the square's edges) and to rounding
        com[:4] = 0.5 * (feet[:4, 0] + feet[:4, 1])
        feet[4:] += rng.normal(scale=0.01, size=(4, 4, 3))
        t = rng.uniform(size=(4, 1))
        com[4:] = feet[4:, 0] + t * (feet[4:, 1] - feet[4:, 0])
    elif case == "com at a gripper":
        com = feet[:, 1].copy()
    elif case == "com on the segment's line":
        com = 0.25 * feet[:, 0] + 0.75 * feet[:, 2]
    elif case == "weightless":  # g - a = 0 to the last bit, with and without grip
        acceleration[:] = gravity
        holding = np.array([5.9, 0.0, 5.9, 0.0])
    elif case == "weightless without grip":
        acceleration[:] = gravity
        holding = 0.0
    elif case == "no gravity":
        gravity = np.zeros(3)
    elif case == "holding force 0":
        holding = 0.0
    elif case == "coincident grippers":  # a degenerate edge
        feet[:, 1] = feet[:, 0]
    elif case == "collinear grippers":
        feet[:, 1] = 0.5 * (feet[:, 0] + feet[:, 2])
    elif case == "one point":
        feet[:] = com[:, None] - [0.0, 0.0, HEIGHT]
    elif case == "all zeros":
        feet[:], com[:], gravity = 0.0, 0.0, np.zeros(3)
    elif case == "signed zeros":
        feet = np.where(feet == 0.0, -0.0, feet)
        com = np.where(com == 0.0, -0.0, com)
        gravity, acceleration = np.array([-0.0, -0.0, -1.62]), np.full((8, 3), -0.0)
    elif case == "gravity along an edge":
        gravity = np.array([-1.62, 0.0, 0.0])
    elif case == "not finite":  # a diverged run's last samples
        com[1, 0], feet[2, 1, 2], acceleration[3, 1] = np.nan, np.inf, -np.inf
        acceleration[5] = np.nan
    else:  # pragma: no cover
        raise ValueError(case)
    return com, feet, grasping, MASS, gravity, holding, acceleration


DEGENERATE = [
    "com on an edge",
    "com at a gripper",
    "com on the segment's line",
    "weightless",
    "weightless without grip",
    "no gravity",
    "holding force 0",
    "coincident grippers",
    "collinear grippers",
    "one point",
    "all zeros",
    "signed zeros",
    "gravity along an edge",
    "not finite",
]


@pytest.mark.parametrize("case", DEGENERATE)
def test_degenerate_stances(kernel, case):
    got, want = both(*_degenerate(case))
    assert_margins_equal(case, got, want)
    if case == "weightless":  # the branches of a vanishing g - a are taken
        assert np.isinf(want[0]).any() and (want[0] == 0.0).any()
    if case == "com on an edge":
        assert (want[0] == 0.0).any()


@pytest.fixture
def recorded(monkeypatch):
    """The native stepper's margins calls of the runs in a test: (arguments, result)."""
    calls = []
    compiled = NativeStepper.margins

    def margins(self, *arguments):
        out = compiled(self, *arguments)
        calls.append((arguments, out))
        return out

    monkeypatch.setattr(NativeStepper, "margins", margins)
    return calls


RUNS = {
    "comparison I": (gw.Scenario.paper_comparison_1(), None),
    "comparison II T=1": (gw.Scenario.paper_comparison_2(period=1.0), None),
    "comparison II T=2 rough": (
        gw.Scenario.paper_comparison_2(period=2.0).replace(terrain_roughness=0.01, seed=3),
        None,
    ),
    "Solo12": (
        gw.Scenario.paper_comparison_1("spline").replace(robot="solo12", dt=5e-4, cycles=1),
        "solo12",
    ),
}


@pytest.mark.parametrize("case", list(RUNS))
def test_a_runs_logged_samples(kernel, robot, recorded, case):
    """The margins of a native run are the kernel's, and those equal numpy's on the
    run's logged samples (the driver's arguments)."""
    scenario, name = RUNS[case]
    result = gw.simulate(scenario, robot=robot if name is None else load_robot(robot=name))
    assert result.backend == "native" and len(recorded) == 1
    arguments, got = recorded[0]
    assert_margins_equal(case, got, margin_series(*arguments))
    np.testing.assert_array_equal(result.tumble_margin, got[0])
    np.testing.assert_array_equal(result.acceleration_margin, got[1])
    np.testing.assert_array_equal(result.weakest_edge, got[2].astype(np.int8))
    assert len(result.time) == len(got[0]) > 1000
    print(f"\n{case}: {len(got[0])} samples, grasping", np.unique(arguments[2].sum(axis=1)), end="")


def test_without_the_kernels_margins_the_driver_asks_numpy(kernel, robot, monkeypatch):
    """A stepper whose margins say None (or that has none, as the Python stepper) gets
    margin_series's: the same numbers as the kernel's."""
    import gripwalk.engine.driver as driver

    scenario = gw.Scenario.paper_comparison_2(period=1.0).replace(cycles=1)
    nat = gw.simulate(scenario, robot=robot, backend="native")
    asked = []

    def numpy_margins(*arguments):
        asked.append(arguments)
        return margin_series(*arguments)

    monkeypatch.setattr(driver, "margin_series", numpy_margins)
    monkeypatch.setattr(NativeStepper, "margins", lambda self, *arguments: None)
    fallback = gw.simulate(scenario, robot=robot, backend="native")
    assert len(asked) == 1
    for key in ("tumble_margin", "acceleration_margin", "weakest_edge"):
        np.testing.assert_array_equal(getattr(fallback, key), getattr(nat, key), err_msg=key)
    monkeypatch.delattr(NativeStepper, "margins")
    assert gw.simulate(scenario, robot=robot, backend="native").backend == "native"
    assert len(asked) == 2


def test_other_shapes_are_left_to_numpy(kernel):
    """Arguments margin_series broadcasts (or rejects as numpy does) are not the
    kernel's: it says None."""
    rng = np.random.default_rng(3)
    feet, com, grasping = stances(rng, 5, 4, [3, 4])
    acceleration = np.zeros((5, 3))
    good = (com, feet, grasping, MASS, (0.0, 0.0, -1.62), 5.9, acceleration)
    assert native.margin_series(*good) is not None
    for index, value in (
        (0, np.vstack((com, com))),  # more CoMs than samples
        (1, feet[:1]),  # one stance's grippers for five
        (4, [[0.0, 0.0, -1.62]]),  # gravity (1, 3)
        (6, np.zeros(3)),  # one acceleration for all
        (3, np.array([MASS])),  # a mass of shape (1,)
    ):
        changed = list(good)
        changed[index] = value
        assert native.margin_series(*changed) is None, index


@pytest.mark.parametrize(
    ("change", "error"),
    [
        ({"mass": 0.0}, ConfigurationError),
        ({"mass": float("nan")}, ConfigurationError),
        ({"mass": -MASS}, ConfigurationError),
        ({"holding_force": -1.0}, ConfigurationError),
        ({"holding_force": [5.9, 5.9, float("inf"), 5.9]}, ConfigurationError),
        ({"holding_force": [5.9, 5.9]}, ValueError),
        ({"grasping": [True] * 4}, ValueError),
    ],
)
def test_bad_arguments_raise_numpys_error_before_any_work(kernel, monkeypatch, change, error):
    rng = np.random.default_rng(4)
    feet, com, grasping = stances(rng, 6, 4, [3, 4])
    arguments = {
        "com": com,
        "grippers": feet,
        "grasping": grasping,
        "mass": MASS,
        "gravity": (0.0, 0.0, -1.62),
        "holding_force": 5.9,
        "acceleration": np.zeros((6, 3)),
        **change,
    }
    with pytest.raises(error) as want:
        margin_series(**arguments)

    def no_kernel():
        raise AssertionError("the kernel was asked")

    monkeypatch.setattr(kernel_margins, "load", no_kernel)  # margin_series's load
    with pytest.raises(error) as got:
        native.margin_series(**arguments)
    assert str(got.value) == str(want.value)


@pytest.mark.parametrize("kind", ["concave", "crossed", "collinear"])
def test_stances_whose_leg_order_is_not_their_hull(kernel, kind):
    """The compiled support polygon is the reference's convex hull: stances with a
    gripper inside the triangle of the others, stances whose leg order crosses itself,
    and stances with three grippers on one line (a corner that the hull drops)."""
    rng = np.random.default_rng(len(kind))
    for trial in range(30):
        samples = int(rng.integers(1, 200))
        feet = SQUARE + rng.normal(scale=0.02, size=(samples, 4, 3))
        if kind == "concave":  # one gripper well inside the others' triangle
            i = rng.integers(4, size=samples)
            rows = np.arange(samples)
            others = feet.sum(axis=1) - feet[rows, i]
            feet[rows, i] = 0.9 * others / 3.0 + 0.1 * feet[rows, i]
        elif kind == "crossed":
            feet[:, [1, 2]] = feet[:, [2, 1]]
        else:  # gripper 2 halfway between 1 and 3 (seen from above), z apart
            feet[:, 1, :2] = 0.5 * (feet[:, 0, :2] + feet[:, 2, :2])
        com = np.array([0.0, 0.0, HEIGHT]) + rng.normal(scale=0.05, size=(samples, 3))
        grasping = rng.uniform(size=(samples, 4)) > 0.1
        gravity = rng.normal(size=3) * 10.0 ** rng.uniform(-4, 1)
        acceleration = rng.normal(scale=0.3, size=(samples, 3))
        holding = [rng.uniform(0.0, 10.0, 4), 5.9, 0.0][trial % 3]
        arguments = (com, feet, grasping, MASS, gravity, holding, acceleration)
        assert_margins_equal(f"{kind}, trial {trial}", *both(*arguments))


def test_stances_whose_hull_cannot_be_taken(kernel):
    """Grippers at coordinates that are not numbers, or so large that the hull's turns
    overflow: leg order in both (no hull of repeated corners), the same numbers."""
    rng = np.random.default_rng(3)
    feet = SQUARE + rng.normal(scale=0.02, size=(12, 4, 3))
    feet[:, [1, 2]] = feet[:, [2, 1]]  # crossed: the hull would be taken
    feet[0:4, 0, 0] = np.nan
    feet[4:8, 1, 1] = np.inf
    feet[8:12, :, :2] *= 1e200  # every turn overflows
    com = np.array([0.0, 0.0, HEIGHT]) + rng.normal(scale=0.05, size=(12, 3))
    grasping = np.ones((12, 4), dtype=bool)
    arguments = (com, feet, grasping, MASS, np.array([0.0, 0.0, -1.62]), 5.9, np.zeros((12, 3)))
    assert_margins_equal("not finite", *both(*arguments))
