"""How well a loop holds its period: the measured periods and their statistics."""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["LATE_FACTOR", "PeriodMeter", "PeriodStats"]

#: A period longer than this many nominal periods is a missed one.
LATE_FACTOR = 1.5


@dataclass(frozen=True)
class PeriodStats:
    """Statistics of the measured periods of a loop.

    Attributes:
        nominal_s: The period the loop aims at [s].
        count: Periods measured.
        median_s: Median period [s].
        p99_s: 99th percentile of the periods [s].
        max_s: Longest period [s] (the longest missed period when above ``nominal_s``).
        missed: Periods longer than 1.5 nominal periods.
        total_s: Sum of the periods [s] (first to last iteration).
    """

    nominal_s: float
    count: int
    median_s: float
    p99_s: float
    max_s: float
    missed: int
    total_s: float


class PeriodMeter:
    """Collects the time between consecutive starts of a loop's iterations (thread-safe)."""

    def __init__(self, nominal_s: float, window: int | None = None) -> None:
        """No period yet.

        Args:
            nominal_s: The period the loop aims at [s].
            window: Periods kept, the latest (``None``: every one).
        """
        self.nominal_s = nominal_s
        self._lock = threading.Lock()
        self._last: float | None = None
        self._periods: deque[float] = deque(maxlen=window)
        self._late: deque[tuple[float, float]] = deque(maxlen=window)

    def tick(self, now_s: float) -> None:
        """An iteration started at ``now_s`` [s]."""
        with self._lock:
            if self._last is not None:
                period = now_s - self._last
                self._periods.append(period)
                if period > LATE_FACTOR * self.nominal_s:
                    self._late.append((self._last, now_s))
            self._last = now_s

    def late_periods(self) -> tuple[tuple[float, float], ...]:
        """``(start_s, end_s)`` of each period longer than ``LATE_FACTOR`` nominal periods."""
        with self._lock:
            return tuple(self._late)

    @property
    def rate_hz(self) -> float:
        """Iterations per second from the first to the last iteration [1/s] (0 before two)."""
        stats = self.stats()
        return stats.count / stats.total_s if stats.total_s > 0 else 0.0

    def stats(self) -> PeriodStats:
        """The statistics so far (NaN without a period)."""
        with self._lock:
            periods = np.asarray(self._periods, dtype=np.float64)
        if periods.size == 0:
            nan = float("nan")
            return PeriodStats(self.nominal_s, 0, nan, nan, nan, 0, 0.0)
        return PeriodStats(
            self.nominal_s,
            int(periods.size),
            float(np.median(periods)),
            float(np.percentile(periods, 99)),
            float(periods.max()),
            int(np.count_nonzero(periods > LATE_FACTOR * self.nominal_s)),
            float(periods.sum()),
        )
