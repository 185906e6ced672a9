r"""Robot-side playout of an operator-side controller's joint commands at a fixed latency.

An operator-side controller's commands reach the robot after the downlink's delay, which
jitters: applied as they arrive, a command acts for a period, for none (overtaken) or for two
(the next one late), so the rates the robot receives jump from one period to the next, and the
operator's delay predictor (:mod:`carote.teleop.delay_predictor`) cannot know when each command
acted. :class:`CommandPlayout` removes both: the command the operator sent at ``t_k`` (on the
control period's grid) acts during ``[t_k + L, t_k + L + T)``, for a latency ``L`` that is a
multiple of the period and at least the link's largest one-way delay. Every command then acts
for exactly one period, in order, and a predictor told ``L`` as the downlink delay integrates
exactly the commands that act before a new one does.

A lost command is bridged by holding the one before. One that arrives after its slot (a
latency shorter than the link's delay) is played only if nothing newer has reached its own
slot by then, for a period, as the newest command there is. The stamp returned with a command
is the start of its slot, ``t_k + L``, so a caller that stops the robot once ``t`` minus that
stamp passes its command timeout stops it that long after the stream's last slot.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from carote import validation as check
from carote.errors import ConfigurationError
from carote.validation import FloatArray

__all__ = ["CommandPlayout", "playout_latency"]


def playout_latency(delay_s: float, jitter_s: float, control_dt: float) -> float:
    """The smallest multiple of ``control_dt`` at least ``delay_s + jitter_s`` [s]."""
    check.scalar("control_dt", control_dt, minimum=0.0, strict=True)
    worst = check.scalar("delay_s", delay_s, minimum=0.0) + check.scalar(
        "jitter_s", jitter_s, minimum=0.0
    )
    return control_dt * math.ceil(worst / control_dt - 1e-9)


@dataclass
class CommandPlayout:
    """Stamped joint commands played back, one a period, at a fixed latency.

    Attributes:
        latency_s: Playout latency ``L`` [s], a multiple of ``control_dt``.
        control_dt: Control period ``T`` [s]: the grid of the send stamps.
    """

    latency_s: float
    control_dt: float
    _pending: deque[tuple[float, FloatArray]] = field(init=False, repr=False)
    _played_stamp: float = field(init=False, repr=False, default=-math.inf)

    def __post_init__(self) -> None:
        """Check the latency and the period and empty the buffer.

        Raises:
            InputError: A negative latency or a non-positive period.
            ConfigurationError: A latency that is not a whole number of periods.
        """
        latency = check.scalar("latency_s", self.latency_s, minimum=0.0)
        period = check.scalar("control_dt", self.control_dt, minimum=0.0, strict=True)
        periods = latency / period
        if abs(periods - round(periods)) > 1e-9:
            raise ConfigurationError(
                f"latency_s must be a whole number of control periods ({period:g} s), got "
                f"{latency!r} (see playout_latency)"
            )
        self._pending = deque()

    def push(self, stamp_s: float, u: FloatArray) -> None:
        """Store the command ``u`` sent at ``stamp_s`` [s].

        A command not newer than the one playing is ignored, and so is a stamp seen before;
        otherwise it is inserted in stamp order.

        Raises:
            NonFiniteError: A stamp that is not finite.
        """
        stamp = check.scalar("stamp_s", stamp_s)
        if stamp <= self._played_stamp or any(s == stamp for s, _ in self._pending):
            return
        command = np.array(u, dtype=np.float64)
        if not self._pending or stamp > self._pending[-1][0]:
            self._pending.append((stamp, command))
            return
        ordered = sorted([*self._pending, (stamp, command)], key=lambda entry: entry[0])
        self._pending = deque(ordered)

    def sample(self, time_s: float) -> tuple[float, FloatArray] | None:
        """``(slot start, command)`` to apply at ``time_s`` [s]; ``None`` before the first one.

        The command is the newest one sent at or before ``time_s - L`` (half a period of
        tolerance for the clock's rounding); its slot start is its stamp plus ``L``.
        """
        play = float(time_s) - self.latency_s + 0.5 * self.control_dt
        pending = self._pending
        while len(pending) > 1 and pending[1][0] <= play:
            pending.popleft()
        if not pending or pending[0][0] > play:  # nothing has reached its slot yet
            return None
        stamp, command = pending[0]  # the one playing: kept until a newer one's slot
        self._played_stamp = stamp
        return stamp + self.latency_s, command
