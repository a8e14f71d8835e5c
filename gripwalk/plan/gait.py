"""The periodic crawl gait of the paper's Sec. 3.1: who swings when, and where to.

Legs (and their grippers) are numbered as in the paper's Fig. 4, counter-clockwise
seen from above: 1 left-front, 2 left-rear, 3 right-rear, 4 right-front. Arrays
over legs have index 0 for leg 1. The default sequence 1-3-4-2 swings the
left-front, right-rear, right-front, then left-rear leg.

Within cycle ``c`` (0-based) the ``j``-th leg of the sequence (0-based) swings
during ``[c T + j T / 4, c T + j T / 4 + (1 - beta) T)``: one leg at a time, and
with ``beta > 0.75`` all four legs support for the rest of each quarter period.
Times are in [s] and lengths in [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gripwalk.errors import ConfigurationError, check_integer, check_number, is_integer, require

LEGS: tuple[int, ...] = (1, 2, 3, 4)
"""Leg numbers; index 0 of an array over legs is leg 1."""

LEG_NAMES: tuple[str, ...] = ("left-front", "left-rear", "right-rear", "right-front")
"""Names of legs 1 to 4."""

DEFAULT_SEQUENCE: tuple[int, int, int, int] = (1, 3, 4, 2)
"""The paper's crawl sequence: left-front, right-rear, right-front, left-rear."""

MIN_DUTY_RATIO = 0.75
"""The smallest duty ratio of a crawl gait: one leg in swing at a time."""


@dataclass(frozen=True)
class CrawlGait:
    """A periodic crawl gait (paper Sec. 3.1, Fig. 4 and Fig. 5).

    The defaults are the paper's Comparison I (Sec. 5.2).

    Attributes:
        period: cycle period T [s], > 0.
        duty_ratio: duty ratio beta, the stance fraction of each leg, in [0.75, 1).
        stride: range R [m] the base and each leg advance per cycle, >= 0.
        step_height: height H [m] of the swing's intermediary point, >= 0.
        cycles: number of gait cycles, an integer >= 1.
        sequence: order in which the legs swing, a permutation of (1, 2, 3, 4).
        direction: unit 2-vector (x, y) of travel in the horizontal plane of the world.

    Raises:
        ConfigurationError: if a parameter is out of range; the message names it.
    """

    period: float = 4.0
    duty_ratio: float = 0.75
    stride: float = 0.05
    step_height: float = 0.03
    cycles: int = 2
    sequence: tuple[int, int, int, int] = DEFAULT_SEQUENCE
    direction: tuple[float, float] = (1.0, 0.0)

    def __post_init__(self) -> None:
        period = check_number("period", self.period, "s", minimum=0.0, strict=True)
        beta = check_number("duty_ratio", self.duty_ratio)
        require(
            MIN_DUTY_RATIO <= beta < 1.0,
            f"duty_ratio must be in [0.75, 1) for a crawl gait, got {self.duty_ratio!r}",
        )
        stride = check_number("stride", self.stride, "m", minimum=0.0)
        height = check_number("step_height", self.step_height, "m", minimum=0.0)
        cycles = check_integer("cycles", self.cycles, minimum=1)
        for name, value in (
            ("period", period),
            ("duty_ratio", beta),
            ("stride", stride),
            ("step_height", height),
            ("cycles", cycles),
            ("sequence", self._check_sequence(self.sequence)),
            ("direction", self._check_direction(self.direction)),
        ):
            object.__setattr__(self, name, value)

    @staticmethod
    def _check_sequence(sequence: object) -> tuple[int, int, int, int]:
        message = f"sequence must be a permutation of (1, 2, 3, 4), got {sequence!r}"
        try:
            legs = tuple(sequence)  # type: ignore[call-overload]
        except TypeError:
            raise ConfigurationError(message) from None
        require(all(is_integer(leg) for leg in legs) and sorted(legs) == list(LEGS), message)
        return tuple(int(leg) for leg in legs)  # type: ignore[return-value]

    @staticmethod
    def _check_direction(direction: object) -> tuple[float, float]:
        message = f"direction must be a unit 2-vector (x, y), got {direction!r}"
        try:
            vector = np.array(direction, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(message) from None
        require(vector.shape == (2,) and bool(np.all(np.isfinite(vector))), message)
        norm = float(np.hypot(*vector))
        require(abs(norm - 1.0) <= 1e-6, f"{message} (norm {norm:.6g})")
        return float(vector[0] / norm), float(vector[1] / norm)

    @property
    def swing_time(self) -> float:
        """Duration ``(1 - beta) T`` of each swing [s]."""
        return (1.0 - self.duty_ratio) * self.period

    @property
    def duration(self) -> float:
        """Duration ``cycles T`` of the whole gait [s]."""
        return self.cycles * self.period

    @property
    def speed(self) -> float:
        """Mean travelling speed ``R / T`` [m/s]."""
        return self.stride / self.period

    def _check_leg(self, leg: int) -> int:
        require(is_integer(leg) and leg in LEGS, f"leg must be one of 1, 2, 3, 4, got {leg!r}")
        return int(leg)

    def _swing_table(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Swing start and end times [s], each of shape (4, cycles), leg index first.

        The j-th swing of cycle c fills quarter slot ``n = 4 c + j``; it starts at
        ``n q`` and ends at ``(n + 4 (1 - beta)) q`` with ``q = T / 4``. Written this
        way, a swing never ends after the next one starts, even in floating point,
        and with beta = 0.75 one ends exactly when the next starts.
        """
        quarter = self.period / 4.0
        fraction = 4.0 * (1.0 - self.duty_ratio)
        slot_in_cycle = np.array([self.sequence.index(leg) for leg in LEGS], dtype=float)
        slots = 4.0 * np.arange(self.cycles)[None, :] + slot_in_cycle[:, None]
        return slots * quarter, (slots + fraction) * quarter

    def swing_interval(self, leg: int, cycle: int) -> tuple[float, float]:
        """The swing ``[t_start, t_end)`` [s] of a leg (1 to 4) in a cycle (0-based)."""
        leg = self._check_leg(leg)
        require(
            is_integer(cycle) and 0 <= cycle < self.cycles,
            f"cycle must be an integer in [0, {self.cycles}), got {cycle!r}",
        )
        starts, ends = self._swing_table()
        return float(starts[leg - 1, cycle]), float(ends[leg - 1, cycle])

    def swing_intervals(self) -> list[tuple[int, int, float, float]]:
        """Every swing as ``(leg, cycle, t_start, t_end)`` [s], sorted by time."""
        starts, ends = self._swing_table()
        return [
            (leg, cycle, float(starts[leg - 1, cycle]), float(ends[leg - 1, cycle]))
            for cycle in range(self.cycles)
            for leg in self.sequence
        ]

    def swinging(self, t: ArrayLike) -> NDArray[np.bool_]:
        """Which legs swing at times ``t`` [s] of shape S (typically (N,)).

        Swings are half-open intervals ``[t_start, t_end)``; outside
        ``[0, duration)`` no leg swings.

        Returns:
            Boolean array of shape S + (4,), index 0 for leg 1.
        """
        t = np.asarray(t, dtype=float)
        starts, ends = self._swing_table()
        result = np.zeros(t.shape + (4,), dtype=bool)
        for i in range(4):
            k = np.searchsorted(starts[i], t, side="right") - 1
            result[..., i] = (k >= 0) & (t < ends[i][np.maximum(k, 0)])
        return result

    def stance_count(self, t: ArrayLike) -> NDArray[np.int_]:
        """Number of legs in stance (not swinging) at times ``t`` [s]; shape S."""
        return 4 - np.count_nonzero(self.swinging(t), axis=-1)

    def footholds(self, initial_xy: ArrayLike) -> NDArray[np.float64]:
        """Horizontal footholds of every leg: the initial ones and those after each swing.

        Each swing moves a leg's foothold by ``stride * direction``; heights come
        from the terrain.

        Args:
            initial_xy: (4, 2) initial horizontal gripper positions in the world [m].

        Returns:
            Array (cycles + 1, 4, 2) [m]: row k holds the footholds after each leg's
            k-th swing (row 0 the initial ones).
        """
        initial = self._check_xy("initial_xy", initial_xy, (4, 2))
        return initial[None, :, :] + self._advances()[:, None, :]

    def base_targets(self, initial_xy: ArrayLike) -> NDArray[np.float64]:
        """Horizontal base position at the start of each cycle, and at the end.

        Args:
            initial_xy: (2,) initial horizontal base position in the world [m].

        Returns:
            Array (cycles + 1, 2) [m]; row c is the target at ``t = c T``.
        """
        return self._check_xy("initial_xy", initial_xy, (2,))[None, :] + self._advances()

    def _advances(self) -> NDArray[np.float64]:
        steps = self.stride * np.arange(self.cycles + 1, dtype=float)
        return steps[:, None] * np.asarray(self.direction)[None, :]

    @staticmethod
    def _check_xy(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
        try:
            array = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{name} must be real numbers [m], got {value!r}") from None
        require(array.shape == shape, f"{name} must have shape {shape} [m], got {array.shape}")
        require(
            bool(np.all(np.isfinite(array))), f"{name} must be finite [m], got {array.tolist()}"
        )
        return array
