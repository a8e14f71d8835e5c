"""Tests of gripwalk.plan.gait: the crawl gait's schedule, footholds and validation."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from gripwalk.errors import ConfigurationError
from gripwalk.plan.gait import DEFAULT_SEQUENCE, LEG_NAMES, CrawlGait


def swing_order(gait: CrawlGait, t: np.ndarray) -> list[int]:
    """Legs in the order their swings start, from samples of ``swinging``."""
    swinging = gait.swinging(t)
    starts = swinging & ~np.vstack([np.zeros((1, 4), dtype=bool), swinging[:-1]])
    rows, columns = np.nonzero(starts)
    return [int(leg) + 1 for leg in columns[np.argsort(rows, kind="stable")]]


def test_default_sequence_is_left_front_right_rear_right_front_left_rear() -> None:
    assert DEFAULT_SEQUENCE == (1, 3, 4, 2)
    names = [LEG_NAMES[leg - 1] for leg in DEFAULT_SEQUENCE]
    assert names == ["left-front", "right-rear", "right-front", "left-rear"]
    assert CrawlGait().sequence == DEFAULT_SEQUENCE


@pytest.mark.parametrize("period", [4.0, 1.3, 2.0 / 3.0])
def test_one_leg_swings_at_a_time_with_duty_ratio_075(period: float) -> None:
    gait = CrawlGait(period=period, duty_ratio=0.75, cycles=3)
    t = np.linspace(0.0, gait.duration, 4 * 3 * 1000, endpoint=False)
    boundaries = np.array([start for _, _, start, _ in gait.swing_intervals()])
    t = np.sort(np.concatenate([t, boundaries, np.nextafter(boundaries, -np.inf)[1:]]))
    swinging = gait.swinging(t)
    assert swinging.shape == (t.size, 4)
    np.testing.assert_array_equal(swinging.sum(axis=1), 1)
    np.testing.assert_array_equal(gait.stance_count(t), 3)
    assert swing_order(gait, t) == [1, 3, 4, 2] * 3


def test_sequence_order_follows_the_parameter() -> None:
    gait = CrawlGait(period=2.0, cycles=2, sequence=(4, 2, 1, 3))
    assert swing_order(gait, np.linspace(0.0, 4.0, 4001)[:-1]) == [4, 2, 1, 3] * 2


def test_duty_ratio_085_gives_four_leg_support_for_a_tenth_of_the_period() -> None:
    period, cycles = 2.0, 2
    gait = CrawlGait(period=period, duty_ratio=0.85, cycles=cycles)
    assert gait.swing_time == pytest.approx(0.15 * period)
    for n in range(4 * cycles):  # each quarter: a swing of 0.15 T, then 0.1 T of support
        cycle, j = divmod(n, 4)
        quarter_start = n * period / 4
        in_swing = quarter_start + np.linspace(0.0, 0.15 * period, 50, endpoint=False)[1:]
        in_support = quarter_start + np.linspace(0.15 * period, 0.25 * period, 50)[1:-1]
        expected = np.zeros(4, dtype=bool)
        expected[gait.sequence[j] - 1] = True
        np.testing.assert_array_equal(gait.swinging(in_swing), np.tile(expected, (49, 1)))
        np.testing.assert_array_equal(gait.stance_count(in_support), 4)
    t = np.linspace(0.0, gait.duration, 80001)[:-1]
    support_time = np.mean(gait.stance_count(t) == 4) * gait.duration
    assert support_time == pytest.approx(4 * cycles * 0.1 * period, abs=1e-3)


@pytest.mark.parametrize("beta", [0.75, 0.8, 0.9, 0.99])
def test_swing_time_and_intervals(beta: float) -> None:
    period = 3.0
    gait = CrawlGait(period=period, duty_ratio=beta, cycles=2)
    assert gait.swing_time == pytest.approx((1 - beta) * period, rel=1e-12)
    intervals = gait.swing_intervals()
    assert len(intervals) == 8
    assert [start for *_, start, _ in intervals] == sorted(start for *_, start, _ in intervals)
    for k, (leg, cycle, start, end) in enumerate(intervals):
        assert (leg, cycle) == (DEFAULT_SEQUENCE[k % 4], k // 4)
        assert start == pytest.approx(cycle * period + (k % 4) * period / 4, abs=1e-12)
        assert end - start == pytest.approx(gait.swing_time, abs=1e-12)
        assert gait.swing_interval(leg, cycle) == (start, end)


def test_swing_interval_of_leg_3_in_cycle_1() -> None:
    gait = CrawlGait(period=4.0, duty_ratio=0.75, cycles=2)
    assert gait.swing_interval(3, 1) == (5.0, 6.0)
    assert gait.swinging(np.array([5.0, 5.999, 6.0]))[:, 2].tolist() == [True, True, False]


def test_no_swing_outside_the_gait() -> None:
    gait = CrawlGait(period=1.0, cycles=2)
    t = np.array([-1.0, -1e-12, gait.duration, gait.duration + 5.0])
    assert not gait.swinging(t).any()
    np.testing.assert_array_equal(gait.stance_count(t), 4)
    assert gait.swinging(0.0).shape == (4,)


def test_duration_and_speed() -> None:
    gait = CrawlGait(period=2.0, stride=0.05, cycles=4)
    assert gait.duration == 8.0
    assert gait.speed == pytest.approx(0.025)  # the paper's 2.5 cm/s (Sec. 5.3)


def test_footholds_advance_by_the_stride_each_cycle() -> None:
    angle = 0.3
    direction = (np.cos(angle), np.sin(angle))
    gait = CrawlGait(stride=0.05, cycles=3, direction=direction)
    initial = np.array([[0.13, 0.13], [-0.13, 0.13], [-0.13, -0.13], [0.13, -0.13]])
    footholds = gait.footholds(initial)
    assert footholds.shape == (4, 4, 2)
    np.testing.assert_array_equal(footholds[0], initial)
    steps = np.diff(footholds, axis=0)
    np.testing.assert_allclose(steps, np.broadcast_to(0.05 * np.array(direction), steps.shape))
    np.testing.assert_allclose(np.linalg.norm(steps, axis=-1), 0.05)


def test_base_targets_advance_by_the_stride_each_cycle() -> None:
    gait = CrawlGait(stride=0.05, cycles=2)
    np.testing.assert_allclose(
        gait.base_targets([0.01, 0.0]), [[0.01, 0.0], [0.06, 0.0], [0.11, 0.0]]
    )


def test_gait_is_frozen_and_normalises_types() -> None:
    gait = CrawlGait(period=1, cycles=np.int64(2), sequence=[1, 3, 4, 2], direction=[0.0, 1.0])
    assert (gait.period, gait.cycles, gait.sequence) == (1.0, 2, (1, 3, 4, 2))
    assert gait.direction == (0.0, 1.0)
    assert hash(gait) == hash(CrawlGait(period=1.0, direction=(0.0, 1.0)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        gait.period = 2.0  # type: ignore[misc]


PERMUTATION = "sequence must be a permutation of (1, 2, 3, 4), got "
UNIT = "direction must be a unit 2-vector (x, y), got "

INVALID = [
    ({"period": 0.0}, "period must be a finite number > 0 [s], got 0.0"),
    ({"period": -1.0}, "period must be a finite number > 0 [s], got -1.0"),
    ({"period": float("inf")}, "period must be a finite number > 0 [s], got inf"),
    ({"period": "fast"}, "period must be a finite number > 0 [s], got 'fast'"),
    ({"duty_ratio": 0.6}, "duty_ratio must be in [0.75, 1) for a crawl gait, got 0.6"),
    ({"duty_ratio": 1.0}, "duty_ratio must be in [0.75, 1) for a crawl gait, got 1.0"),
    ({"duty_ratio": float("nan")}, "duty_ratio must be a finite number, got nan"),
    ({"stride": -0.01}, "stride must be a finite number >= 0 [m], got -0.01"),
    ({"step_height": -0.03}, "step_height must be a finite number >= 0 [m], got -0.03"),
    ({"step_height": float("nan")}, "step_height must be a finite number >= 0 [m], got nan"),
    ({"cycles": 0}, "cycles must be an integer >= 1, got 0"),
    ({"cycles": 1.5}, "cycles must be an integer >= 1, got 1.5"),
    ({"cycles": True}, "cycles must be an integer >= 1, got True"),
    ({"sequence": (1, 2, 3)}, PERMUTATION + "(1, 2, 3)"),
    ({"sequence": (1, 1, 3, 4)}, PERMUTATION + "(1, 1, 3, 4)"),
    ({"sequence": (0, 1, 2, 3)}, PERMUTATION + "(0, 1, 2, 3)"),
    ({"sequence": 1342}, PERMUTATION + "1342"),
    ({"direction": (1.0, 1.0)}, UNIT + "(1.0, 1.0)"),
    ({"direction": (1.0, 0.0, 0.0)}, UNIT + "(1.0, 0.0, 0.0)"),
    ({"direction": (float("nan"), 0.0)}, UNIT + "(nan, 0.0)"),
]  # fmt: skip


@pytest.mark.parametrize(("kwargs", "message"), INVALID, ids=[m for _, m in INVALID])
def test_invalid_parameter_raises_configuration_error_naming_it(kwargs, message: str) -> None:
    with pytest.raises(ConfigurationError, match=re.escape(message)):
        CrawlGait(**kwargs)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda g: g.swing_interval(5, 0), "leg must be one of 1, 2, 3, 4, got 5"),
        (lambda g: g.swing_interval(1, 2), "cycle must be an integer in [0, 2), got 2"),
        (lambda g: g.swing_interval(1, -1), "cycle must be an integer in [0, 2), got -1"),
        (lambda g: g.footholds(np.zeros((3, 2))), "initial_xy must have shape (4, 2) [m]"),
        (lambda g: g.base_targets([0.0, 0.0, 0.0]), "initial_xy must have shape (2,) [m]"),
        (lambda g: g.base_targets([0.0, np.inf]), "initial_xy must be finite [m]"),
    ],
)  # fmt: skip
def test_invalid_query_raises_configuration_error(call, message: str) -> None:
    with pytest.raises(ConfigurationError, match=re.escape(message)):
        call(CrawlGait(cycles=2))
