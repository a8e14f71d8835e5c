"""Tests of gripwalk.plan.trajectory: Eq. (3)-(4), swing paths, base paths, concatenation."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gripwalk.errors import ConfigurationError
from gripwalk.plan.swings import SWING_PARAMETERS, SwingShape, base_path, swing_path
from gripwalk.plan.trajectory import (
    TRAJECTORY_SHAPES,
    CubicSegment,
    LinearSegment,
    Path,
    PolynomialSegment,
    Segment,
    concatenate,
    cubic_coefficients,
    quintic_coefficients,
)

X0 = np.array([0.19, 0.02, -0.004])
XF = np.array([0.24, 0.03, 0.006])
T0, TF, H = 3.0, 4.0, 0.03


def random_boundary(rng: np.random.Generator) -> tuple:
    x0, xf, v0, vf = rng.normal(size=(4, 3))
    t0 = rng.uniform(-5.0, 5.0)
    return x0, xf, v0, vf, t0, t0 + rng.uniform(0.1, 5.0)


def hermite_solve(x0, xf, v0, vf, t0, tf) -> np.ndarray:
    """Independent reference: solve the four boundary conditions as a linear system."""
    h = tf - t0
    matrix = np.array(
        [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [1.0, h, h**2, h**3],
            [0.0, 1.0, 2 * h, 3 * h**2],
        ]
    )
    return np.linalg.solve(matrix, np.stack([x0, v0, xf, vf]))


def central_differences(path: Path, t: np.ndarray, step: float = 1e-6) -> tuple:
    p_plus, v_plus, _ = path.evaluate(t + step)
    p_minus, v_minus, _ = path.evaluate(t - step)
    return (p_plus - p_minus) / (2 * step), (v_plus - v_minus) / (2 * step)


@pytest.mark.parametrize("seed", range(5))
def test_cubic_meets_boundary_conditions(seed: int) -> None:
    x0, xf, v0, vf, t0, tf = random_boundary(np.random.default_rng(seed))
    segment = CubicSegment.from_boundary(x0, xf, v0, vf, t0, tf)
    position, velocity, _ = segment.evaluate(np.array([t0, tf]))
    np.testing.assert_allclose(position, [x0, xf], rtol=0, atol=1e-12)
    np.testing.assert_allclose(velocity, [v0, vf], rtol=0, atol=1e-11)


@pytest.mark.parametrize("seed", range(5))
def test_cubic_coefficients_equal_linear_solve(seed: int) -> None:
    boundary = random_boundary(np.random.default_rng(100 + seed))
    a = np.stack(cubic_coefficients(*boundary))
    np.testing.assert_allclose(a, hermite_solve(*boundary), rtol=1e-10, atol=1e-12)
    x0, _, v0, _, _, _ = boundary
    np.testing.assert_array_equal(a[0], x0)  # Eq. (4): a0 = x0, a1 = v0 exactly
    np.testing.assert_array_equal(a[1], v0)


def test_cubic_coefficients_broadcast_scalars_against_vectors() -> None:
    a0, a1, a2, a3 = cubic_coefficients(0.0, [1.0, 2.0, 3.0], 0.0, 0.0, 0.0, 2.0)
    assert a0.shape == a1.shape == a2.shape == a3.shape == (3,)
    np.testing.assert_allclose(a2, 3 * np.array([1.0, 2.0, 3.0]) / 4)
    np.testing.assert_allclose(a3, -2 * np.array([1.0, 2.0, 3.0]) / 8)


def test_segment_shapes_and_common_base() -> None:
    cubic = CubicSegment.from_boundary(X0, XF, 0.0, 0.0, T0, TF)
    line = LinearSegment(T0, TF, X0, XF)
    for segment in (cubic, line):
        assert isinstance(segment, Segment)
        assert segment.dimension == 3
        position, velocity, acceleration = segment.evaluate(np.linspace(T0, TF, 7))
        assert position.shape == velocity.shape == acceleration.shape == (7, 3)
        assert segment.evaluate(T0)[0].shape == (3,)
        np.testing.assert_allclose(segment.start, X0)
        np.testing.assert_allclose(segment.end, XF, atol=1e-15)
    np.testing.assert_allclose(line.velocity, (XF - X0) / (TF - T0))


def test_spline_swing_passes_intermediary_point_smoothly() -> None:
    path = swing_path(X0, XF, T0, TF, H)
    ti = 0.5 * (T0 + TF)
    position, velocity, _ = path.evaluate(np.array([ti]))
    np.testing.assert_allclose(position[0], 0.5 * (X0 + XF) + [0.0, 0.0, H], atol=1e-15)
    np.testing.assert_allclose(velocity[0], (XF - X0) / (TF - T0), atol=1e-14)
    first, second = path.segments
    assert first.tf == second.t0 == ti
    p_left, v_left, _ = first.evaluate(ti)
    p_right, v_right, _ = second.evaluate(ti)
    np.testing.assert_allclose(p_left, p_right, atol=1e-15)
    np.testing.assert_allclose(v_left, v_right, atol=1e-14)
    p_near, _, _ = path.evaluate(np.array([ti - 1e-9, ti + 1e-9]))
    np.testing.assert_allclose(p_near[0], p_near[1], atol=1e-9)


def test_spline_swing_rests_at_both_ends() -> None:
    path = swing_path(X0, XF, T0, TF, H)
    position, velocity, _ = path.evaluate(np.array([T0, TF]))
    np.testing.assert_allclose(position, [X0, XF], atol=1e-15)
    np.testing.assert_allclose(velocity, 0.0, atol=1e-14)


@pytest.mark.parametrize("shape", TRAJECTORY_SHAPES)
def test_derivatives_match_central_differences(shape: str) -> None:
    path = swing_path(X0, XF, T0, TF, H, shape=shape)
    ti = 0.5 * (T0 + TF)
    t = np.linspace(T0 + 0.01, TF - 0.01, 41)
    t = t[np.abs(t - ti) > 1e-3]  # acceleration (linear: velocity) jumps at t_i
    _, velocity, acceleration = path.evaluate(t)
    fd_velocity, fd_acceleration = central_differences(path, t)
    np.testing.assert_allclose(fd_velocity, velocity, rtol=0, atol=1e-7)
    np.testing.assert_allclose(fd_acceleration, acceleration, rtol=0, atol=1e-5)


def test_linear_swing_has_constant_speed_through_the_same_points() -> None:
    path = swing_path(X0, XF, T0, TF, H, shape="linear")
    ti, xi = 0.5 * (T0 + TF), 0.5 * (X0 + XF) + [0.0, 0.0, H]
    position, _, _ = path.evaluate(np.array([T0, ti, TF]))
    np.testing.assert_allclose(position, [X0, xi, XF], atol=1e-15)
    for start, end, a, b in ((T0, ti, X0, xi), (ti, TF, xi, XF)):
        t = np.linspace(start, end, 11)[:-1]
        _, velocity, acceleration = path.evaluate(t)
        np.testing.assert_allclose(velocity, np.tile((b - a) / (end - start), (10, 1)), atol=1e-14)
        np.testing.assert_array_equal(acceleration, 0.0)
    spline = swing_path(X0, XF, T0, TF, H, shape="spline")
    np.testing.assert_allclose(spline.positions([T0, ti, TF]), position, atol=1e-15)


def test_path_uses_later_segment_at_a_boundary() -> None:
    path = swing_path(X0, XF, T0, TF, H, shape="linear")
    ti = 0.5 * (T0 + TF)
    np.testing.assert_allclose(path.velocities([ti])[0], path.segments[1].velocity)


@pytest.mark.parametrize("shape", TRAJECTORY_SHAPES)
def test_path_holds_before_start_and_after_end(shape: str) -> None:
    path = swing_path(X0, XF, T0, TF, H, shape=shape)
    t = np.array([T0 - 10.0, T0 - 1e-12, TF + 1e-12, TF + 10.0])
    position, velocity, acceleration = path.evaluate(t)
    np.testing.assert_array_equal(position[:2], [X0, X0])
    np.testing.assert_allclose(position[2:], [XF, XF], atol=1e-15)
    np.testing.assert_array_equal(position[2:], np.tile(path.end, (2, 1)))
    np.testing.assert_array_equal(velocity, 0.0)
    np.testing.assert_array_equal(acceleration, 0.0)
    assert (path.t0, path.tf) == (T0, TF)
    np.testing.assert_array_equal(path.start, X0)
    np.testing.assert_allclose(path.end, XF, atol=1e-15)


@pytest.mark.parametrize("shape", TRAJECTORY_SHAPES)
def test_times_on_the_path_evaluate_as_among_times_off_it(shape: str) -> None:
    """Times all on the path skip the holds before and after it: the same numbers as
    the same times evaluated with others off the path."""
    path = swing_path(X0, XF, T0, TF, H, shape=shape)
    on = np.linspace(T0, TF, 101)
    alone = path.evaluate(on)
    mixed = path.evaluate(np.concatenate(([T0 - 1.0], on, [TF + 1.0])))
    for values, among in zip(alone, mixed, strict=True):
        np.testing.assert_array_equal(values, among[1:-1])


@pytest.mark.parametrize("shape", TRAJECTORY_SHAPES)
def test_base_path_endpoints(shape: str) -> None:
    x0, xf = np.array([0.0, 0.0, 0.08]), np.array([0.05, 0.0, 0.085])
    path = base_path(x0, xf, 0.0, 4.0, shape=shape)
    position, velocity, _ = path.evaluate(np.array([0.0, 2.0, 4.0]))
    np.testing.assert_allclose(position, [x0, 0.5 * (x0 + xf), xf], atol=1e-15)
    # the mid-way speed over the mean one: 3/2 (cubic), 15/8 (minimum jerk), 1 (linear)
    factor = {"spline": 1.5, "quintic": 1.875, "linear": 1.0}[shape]
    np.testing.assert_allclose(velocity[1], factor * (xf - x0) / 4.0, atol=1e-15)
    if shape != "linear":
        np.testing.assert_allclose(velocity[[0, 2]], 0.0, atol=1e-15)


def test_concatenate_base_paths_over_cycles() -> None:
    targets = np.array([[0.0, 0.0], [0.05, 0.0], [0.10, 0.0]])
    paths = [base_path(targets[c], targets[c + 1], 4.0 * c, 4.0 * (c + 1)) for c in range(2)]
    path = concatenate(paths)
    assert len(path) == 2 and (path.t0, path.tf) == (0.0, 8.0)
    position, velocity, _ = path.evaluate(np.array([0.0, 4.0, 8.0]))
    np.testing.assert_allclose(position, targets, atol=1e-15)
    np.testing.assert_allclose(velocity, 0.0, atol=1e-15)
    t = np.linspace(0.0, 8.0, 81)
    expected = np.where((t < 4.0)[:, None], paths[0].positions(t), paths[1].positions(t))
    np.testing.assert_allclose(path.positions(t), expected, atol=1e-15)


ERROR_CASES = [
    (lambda: swing_path(X0, XF, T0, TF, H, shape="foo"),
     "trajectory must be one of 'spline', 'linear', 'quintic', got 'foo'"),
    (lambda: base_path(0.0, 1.0, 0.0, 1.0, shape="cubic"),
     "trajectory must be one of 'spline', 'linear', 'quintic', got 'cubic'"),
    (lambda: cubic_coefficients(0.0, 1.0, 0.0, 0.0, 1.0, 1.0),
     "tf must be greater than t0, got t0=1.0, tf=1.0"),
    (lambda: swing_path(X0, XF, 2.0, 1.0, H), "tf must be greater than t0, got t0=2.0, tf=1.0"),
    (lambda: base_path(0.0, 1.0, 0.0, -1.0), "tf must be greater than t0, got t0=0.0, tf=-1.0"),
    (lambda: CubicSegment(1.0, 0.0, np.zeros((4, 3))), "tf must be greater than t0"),
    (lambda: LinearSegment(0.0, 0.0, X0, XF), "tf must be greater than t0"),
    (lambda: cubic_coefficients(0.0, 1.0, 0.0, 0.0, 0.0, float("inf")),
     "tf must be a finite number [s]"),
    (lambda: swing_path(X0, XF, T0, TF, -0.01),
     "step_height must be a finite number >= 0 [m], got -0.01"),
    (lambda: swing_path(X0[:2], XF[:2], T0, TF, H), "x0 must be a 3-vector, got shape (2,)"),
    (lambda: swing_path(X0, [0.0, np.nan, 0.0], T0, TF, H), "xf must be finite"),
    (lambda: base_path([0.0, 0.0], [1.0, 0.0, 0.0], 0.0, 1.0), "x0 and xf must have one shape"),
    (lambda: CubicSegment(0.0, 1.0, np.zeros((3, 3))), "coefficients must have shape (4, D)"),
    (lambda: cubic_coefficients([0.0, 1.0], [0.0, 1.0, 2.0], 0.0, 0.0, 0.0, 1.0),
     "x0, xf, v0, vf must broadcast together"),
    (lambda: Path([]), "segments must contain at least one segment, got 0"),
    (lambda: Path([LinearSegment(0.0, 1.0, X0, XF), LinearSegment(1.5, 2.0, XF, X0)]),
     "segments must be contiguous in time: segment 1 starts at t0=1.5 s"),
    (lambda: Path([LinearSegment(0.0, 1.0, X0, XF), LinearSegment(1.0, 2.0, 0.0, 1.0)]),
     "segments must share one dimension, segment 0 has 3 and segment 1 has 1"),
    (lambda: concatenate([]), "paths must contain at least one path, got 0"),
    (lambda: concatenate([base_path(0.0, 1.0, 0.0, 1.0), base_path(1.0, 2.0, 2.0, 3.0)]),
     "paths must be contiguous in time: path 1 starts at t0=2.0 s but path 0 ends at tf=1.0 s"),
]  # fmt: skip


@pytest.mark.parametrize(("make", "message"), ERROR_CASES, ids=[m for _, m in ERROR_CASES])
def test_bad_input_raises_configuration_error(make, message: str) -> None:
    with pytest.raises(ConfigurationError, match=re.escape(message)):
        make()


def test_configuration_error_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="trajectory must be one of"):
        swing_path(X0, XF, T0, TF, H, shape="Spline")


finite = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    x0=finite, xf=finite, v0=finite, vf=finite,
    t0=st.floats(-100.0, 100.0), duration=st.floats(1e-2, 100.0),
)  # fmt: skip
def test_spline_meets_boundary_conditions_property(x0, xf, v0, vf, t0, duration) -> None:
    tf = t0 + duration
    h = tf - t0
    segment = CubicSegment.from_boundary(x0, xf, v0, vf, t0, tf)
    position, velocity, _ = segment.evaluate(np.array([t0, tf]))
    scale = max(abs(x0), abs(xf), abs(v0) * h, abs(vf) * h, 1e-3)
    assert abs(position[0, 0] - x0) <= 1e-9 * scale
    assert abs(position[1, 0] - xf) <= 1e-9 * scale
    assert abs(velocity[0, 0] - v0) <= 1e-9 * scale / h
    assert abs(velocity[1, 0] - vf) <= 1e-9 * scale / h


@pytest.mark.parametrize("seed", range(5))
def test_quintic_coefficients_equal_a_linear_solve_and_meet_their_ends(seed: int) -> None:
    """Independent reference: the six boundary conditions solved as a linear system;
    and the segment evaluated at its ends gives them back."""
    rng = np.random.default_rng(seed)
    x0, xf, v0, vf, acc0, accf = rng.normal(size=(6, 3))
    t0 = rng.uniform(-5.0, 5.0)
    tf = t0 + rng.uniform(0.1, 5.0)
    h = tf - t0
    powers = np.arange(6)

    def row(derivative: int, at: float) -> np.ndarray:
        factor = np.array([np.prod(np.arange(k - derivative + 1, k + 1)) for k in powers])
        exponent = np.maximum(powers - derivative, 0)
        return np.where(powers >= derivative, factor * at**exponent, 0.0)

    matrix = np.array([row(d, at) for at in (0.0, h) for d in range(3)])
    want = np.linalg.solve(matrix, np.stack([x0, v0, acc0, xf, vf, accf]))
    got = np.stack(quintic_coefficients(x0, xf, v0, vf, acc0, accf, t0, tf))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    segment = PolynomialSegment.quintic(x0, xf, v0, vf, t0, tf, acc0, accf)
    assert segment.degree == 5
    position, velocity, acceleration = segment.evaluate(np.array([t0, tf]))
    np.testing.assert_allclose(position, [x0, xf], atol=1e-9)
    np.testing.assert_allclose(velocity, [v0, vf], atol=1e-9)
    np.testing.assert_allclose(acceleration, [acc0, accf], atol=1e-8)


def test_a_polynomial_of_any_degree_evaluates_as_numpy_polyval() -> None:
    rng = np.random.default_rng(7)
    t = np.linspace(0.5, 2.0, 9)
    for degree in (0, 1, 2, 4, 7):
        a = rng.normal(size=(degree + 1, 2))
        segment = PolynomialSegment(0.5, 2.0, a)
        position, velocity, acceleration = segment.evaluate(t)
        for d in range(2):
            c = np.polynomial.Polynomial(a[:, d])
            np.testing.assert_allclose(position[:, d], c(t - 0.5), rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(velocity[:, d], c.deriv()(t - 0.5), rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(
                acceleration[:, d], c.deriv(2)(t - 0.5), rtol=1e-13, atol=1e-13
            )


def test_the_quintic_swing_lands_at_rest_in_acceleration_where_the_spline_does_not() -> None:
    quintic = swing_path(X0, XF, T0, TF, H, shape="quintic")
    spline = swing_path(X0, XF, T0, TF, H, shape="spline")
    ti = 0.5 * (T0 + TF)
    for path in (quintic, spline):
        position, velocity, _ = path.evaluate(np.array([T0, ti, TF]))
        np.testing.assert_allclose(position, [X0, 0.5 * (X0 + XF) + [0, 0, H], XF], atol=1e-15)
        np.testing.assert_allclose(velocity[[0, 2]], 0.0, atol=1e-14)
        np.testing.assert_allclose(velocity[1], (XF - X0) / (TF - T0), atol=1e-14)
    _, _, acceleration = quintic.evaluate(np.array([T0, ti - 1e-12, ti, TF - 1e-12]))
    np.testing.assert_allclose(acceleration, 0.0, atol=1e-9)
    assert np.abs(spline.evaluate(np.array([TF - 1e-12]))[2]).max() > 0.1
    assert quintic.degree == 5 and spline.degree == 3


def test_the_quintic_has_the_least_jerk_of_the_paths_with_its_ends() -> None:
    """Minimum jerk: adding any bump that keeps the ends' position, velocity and
    acceleration (c s^3 (1 - s)^3 and its kin) raises the integrated squared jerk."""
    segment = PolynomialSegment.quintic(X0, XF, 0 * X0, 0 * X0, T0, TF)
    s = np.linspace(0.0, 1.0, 4001)
    t = T0 + s * (TF - T0)

    def squared_jerk(path_position: np.ndarray) -> float:
        jerk = np.gradient(np.gradient(np.gradient(path_position, t), t), t)
        return float(np.sum(jerk[5:-5] ** 2))

    base = squared_jerk(segment.evaluate(t)[0][:, 2])
    for c, m in ((1e-3, 0), (-2e-3, 0), (1e-3, 1), (5e-4, 2)):
        bump = c * s**3 * (1 - s) ** 3 * (s - 0.5) ** m
        assert squared_jerk(segment.evaluate(t)[0][:, 2] + bump) > base


def test_a_path_pads_lower_degrees_and_keeps_the_cubic_numbers() -> None:
    cubic = CubicSegment.from_boundary(X0, XF, 0 * X0, 0 * X0, T0, TF)
    quintic = PolynomialSegment.quintic(XF, X0, 0 * X0, 0 * X0, TF, TF + 1.0)
    mixed = Path([cubic, quintic])
    assert mixed.degree == 5 and mixed.coefficients.shape == (2, 6, 3)
    t = np.linspace(T0, TF - 1e-9, 7)
    np.testing.assert_allclose(mixed.positions(t), cubic.evaluate(t)[0], rtol=0, atol=1e-15)
    alone = Path([cubic])
    assert alone.degree == 3
    np.testing.assert_array_equal(alone.positions(t), cubic.evaluate(t)[0])
    with pytest.raises(ConfigurationError, match="coefficients must have shape"):
        PolynomialSegment(0.0, 1.0, np.zeros((17, 3)))


SWING_X0, SWING_XF = np.array([0.1, 0.2, 0.01]), np.array([0.15, 0.21, -0.005])


@pytest.mark.parametrize("shape", ["spline", "quintic"])
def test_the_swing_shapes_include_the_spline_and_the_quintic(shape: str) -> None:
    """A cubic is the quintic of its own boundary values: the spline's point of the
    parameterisation is the spline to rounding, the quintic's is the quintic."""
    point = getattr(SwingShape, shape)()
    t = np.linspace(1.0, 1.5, 1001)
    ours = point.path(SWING_X0, SWING_XF, 1.0, 1.5, 0.03).evaluate(t)
    theirs = swing_path(SWING_X0, SWING_XF, 1.0, 1.5, 0.03, shape).evaluate(t)
    for got, want, scale in zip(ours, theirs, (1e-15, 1e-14, 1e-12), strict=True):
        assert np.abs(got - want).max() < scale * 100


def test_a_swing_shape_meets_its_boundary_values() -> None:
    """Positions, velocities and accelerations at lift-off, apex (either side) and
    touch-down are the parameters', in the swing's own units."""
    shape = SwingShape(
        apex_time=0.4,
        apex_advance=0.3,
        apex_height=1.5,
        apex_speed=0.7,
        lift_acceleration=(3.0, 10.0),
        apex_acceleration_before=(-1.0, -30.0),
        apex_acceleration_after=(2.0, -20.0),
        land_acceleration=(-5.0, 15.0),
    )
    t0, tf, height = 2.0, 2.5, 0.03
    ts, d, up = tf - t0, SWING_XF - SWING_X0, np.array([0.0, 0.0, height])
    path = shape.path(SWING_X0, SWING_XF, t0, tf, height)
    lift, land = path.segments
    ta = t0 + 0.4 * ts
    x, v, a = lift.evaluate(np.array([t0, ta]))
    np.testing.assert_allclose(x, [SWING_X0, SWING_X0 + 0.3 * d + 1.5 * up], atol=1e-15)
    np.testing.assert_allclose(v, [np.zeros(3), 0.7 * d / ts], atol=1e-13)
    np.testing.assert_allclose(a, [(3 * d + 10 * up) / ts**2, (-d - 30 * up) / ts**2], atol=1e-11)
    x, v, a = land.evaluate(np.array([ta, tf]))
    np.testing.assert_allclose(x, [SWING_X0 + 0.3 * d + 1.5 * up, SWING_XF], atol=1e-15)
    np.testing.assert_allclose(v, [0.7 * d / ts, np.zeros(3)], atol=1e-13)
    np.testing.assert_allclose(
        a, [(2 * d - 20 * up) / ts**2, (-5 * d + 15 * up) / ts**2], atol=1e-11
    )
    assert SwingShape.from_vector(shape.vector) == shape
    assert len(shape.vector) == len(SWING_PARAMETERS) == 13


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"apex_time": 1.0}, r"apex_time must be in \(0, 1\), got 1.0"),
        ({"apex_height": float("nan")}, "apex_height must be"),
        ({"lift_acceleration": (1.0, 2.0, 3.0)}, "lift_acceleration must be an .along, up. pair"),
    ],
)
def test_a_bad_swing_shape_is_named(changes: dict, message: str) -> None:
    with pytest.raises(ConfigurationError, match=message):
        SwingShape(**changes)
    with pytest.raises(ConfigurationError, match="vector must have 13 numbers, got 3"):
        SwingShape.from_vector([1.0, 2.0, 3.0])


def test_a_swing_of_a_shorter_duration_waits_at_rest_over_its_foothold() -> None:
    shape = SwingShape(duration=0.6)
    path = shape.path(SWING_X0, SWING_XF, 1.0, 1.5, 0.03)
    assert len(path.segments) == 3 and path.segments[1].tf == pytest.approx(1.3)
    x, v, a = path.evaluate(np.linspace(1.3, 1.5, 11))
    np.testing.assert_allclose(x, np.tile(SWING_XF, (11, 1)), atol=1e-15)
    assert not v.any() and not a.any()
    # the path itself is the whole-swing shape compressed into 0.3 s
    # (before its end: at 1.3 s the wait's acceleration, 0, is the path's)
    times = np.linspace(1.0, 1.3, 7)[:-1]
    whole = SwingShape().path(SWING_X0, SWING_XF, 1.0, 1.3, 0.03).evaluate(times)
    ours = path.evaluate(times)
    for got, want in zip(ours, whole, strict=True):
        np.testing.assert_allclose(got, want, atol=1e-12)
    with pytest.raises(ConfigurationError, match=r"duration must be in \(0, 1\], got 0.0"):
        SwingShape(duration=0.0)


def test_a_swing_shapes_lowest_point_is_its_own_in_step_heights() -> None:
    from gripwalk.plan.swings import SwingShape

    assert SwingShape.spline().lowest() == (0.0, 0.0)  # never under the line
    dips = dataclasses.replace(SwingShape.spline(), apex_acceleration_after=(0.0, -150.0))
    height, phase = dips.lowest()
    assert height < -0.01 and 0.0 < phase < 1.0
    # the same fraction of H at the same phase whatever the step, height and time
    for d, tau, h in ((0.05, 0.25, 0.03), (0.2, 2.0, 0.01)):
        t = np.linspace(0.0, tau, 20001)
        z = dips.path(np.zeros(3), np.array([d, 0.0, 0.0]), 0.0, tau, h).positions(t)[:, 2]
        assert z.min() / h == pytest.approx(height, abs=1e-5)
        assert t[np.argmin(z)] / tau == pytest.approx(phase, abs=1e-3)
