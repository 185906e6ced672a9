"""Disturbances of the teleoperation loop: localization noise and a lossy, delayed network.

Both are seeded and deterministic for a given seed, so experiments are reproducible.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Generic, TypeVar

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import ConfigurationError
from carote.validation import FloatArray

__all__ = ["DelayedChannel", "LocalizationNoise"]

Payload = TypeVar("Payload")


@dataclass
class LocalizationNoise:
    """Target localization as an eye-in-hand fiducial detector would give it.

    Gaussian noise of ``sigma_m`` [m] on each coordinate; with probability ``outlier_rate`` a
    detection is an outlier with noise ``outlier_sigma_m``; with probability ``loss_rate`` the
    target is not detected at all (``None``).
    """

    sigma_m: float = 0.0
    outlier_rate: float = 0.0
    outlier_sigma_m: float = 0.1
    loss_rate: float = 0.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the noise parameters and seed the generator.

        Raises:
            ConfigurationError: A standard deviation is negative or a rate lies outside [0, 1].
        """
        for name in ("sigma_m", "outlier_sigma_m"):
            check.scalar(name, getattr(self, name), minimum=0.0)
        for name in ("outlier_rate", "loss_rate"):
            value = check.scalar(name, getattr(self, name), minimum=0.0)
            if value > 1.0:
                raise ConfigurationError(f"{name} must lie in [0, 1], got {value}")
        self._rng = np.random.default_rng(self.seed)

    def observe(self, position: npt.ArrayLike) -> FloatArray | None:
        """A noisy detection of ``position`` [m], or ``None`` when the target is not seen."""
        true = check.vector("position", position, 3)
        if self._rng.random() < self.loss_rate:
            return None
        sigma = self.outlier_sigma_m if self._rng.random() < self.outlier_rate else self.sigma_m
        noisy: FloatArray = true + self._rng.normal(size=3) * sigma
        return noisy


@dataclass
class DelayedChannel(Generic[Payload]):
    """A one-way link with latency ``delay_s`` [s], uniform jitter ``+- jitter_s`` and packet loss.

    :meth:`send` stamps a message at time ``t``; :meth:`receive` returns, at time ``t``, the newest
    message that has arrived by then (with its send time), or the previous one when nothing new
    arrived; messages overtaken by a newer arrival are dropped, as a UDP teleoperation link does.
    :meth:`arrivals` instead returns every message arrived, overtaken ones too, for a receiver
    that buffers and reorders them.
    """

    delay_s: float = 0.0
    jitter_s: float = 0.0
    drop_rate: float = 0.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)
    _queue: list[tuple[float, int, float, Payload]] = field(init=False, repr=False)
    _latest: tuple[float, Payload] | None = field(init=False, repr=False)
    _count: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the link parameters, seed the generator and empty the queue.

        Raises:
            ConfigurationError: A negative delay or jitter, ``jitter_s > delay_s``, or
                ``drop_rate`` outside [0, 1).
        """
        check.scalar("delay_s", self.delay_s, minimum=0.0)
        check.scalar("jitter_s", self.jitter_s, minimum=0.0)
        if self.jitter_s > self.delay_s:
            raise ConfigurationError("jitter_s cannot exceed delay_s (messages would arrive early)")
        rate = check.scalar("drop_rate", self.drop_rate, minimum=0.0)
        if rate >= 1.0:
            raise ConfigurationError(f"drop_rate must lie in [0, 1), got {rate}")
        self._rng = np.random.default_rng(self.seed)
        self._queue = []
        self._latest = None
        self._count = 0

    def send(self, time_s: float, payload: Payload) -> None:
        """Emit ``payload`` at ``time_s`` [s]."""
        if self._rng.random() < self.drop_rate:
            return
        jitter = self._rng.uniform(-self.jitter_s, self.jitter_s) if self.jitter_s else 0.0
        self._count += 1
        heapq.heappush(self._queue, (time_s + self.delay_s + jitter, self._count, time_s, payload))

    def arrivals(self, time_s: float) -> list[tuple[float, Payload]]:
        """Every message arrived by ``time_s`` since the last call, oldest send time first.

        For a receiver that buffers and reorders (a playout buffer) rather than keeping the
        newest message only; a message overtaken in flight is returned too. Use either this or
        :meth:`receive` on one channel: both take the arrived messages off the queue.
        """
        arrived: list[tuple[float, Payload]] = []
        while self._queue and self._queue[0][0] <= time_s:
            _, _, sent, payload = heapq.heappop(self._queue)
            arrived.append((sent, payload))
            if self._latest is None or sent >= self._latest[0]:
                self._latest = (sent, payload)
        arrived.sort(key=lambda message: message[0])
        return arrived

    def receive(self, time_s: float) -> tuple[float, Payload] | None:
        """``(send_time, payload)`` of the newest message arrived by ``time_s``; ``None`` if none yet."""
        self.arrivals(time_s)  # takes the arrived messages off the queue and keeps the newest
        return self._latest
