r"""A playout buffer for the operator's orbit reference on a jittery, lossy link.

A robot-side controller differentiates its reference for the feed-forward of the orbit task
(eq. 3.12): the orbit point's change over one control period. References that arrive
irregularly (jitter, drops, or an arrival a period late through rounding) make that change
alternate between zero and twice its value, and the joint rates follow: chatter. As a voice or
video link does, :class:`ReferencePlayout` plays the stamped references back at a fixed latency
``L``: at time ``t`` it returns the reference the operator sent at ``t - L``, interpolated
linearly between the two received references whose stamps bracket it,

.. math:: r(t - L) = r_i + \frac{t - L - s_i}{s_{i+1} - s_i}\,(r_{i+1} - r_i),
   \quad s_i \le t - L \le s_{i+1},

With ``L`` at least the largest one-way delay, the played-back reference is as smooth as the one
the operator sent; each dropped message is bridged by the interpolation, and a message that
arrives after a newer one (overtaken in flight) still takes its place between its neighbours.

When the playout time has passed the newest reference (the next message is late or lost), the
reference goes on along the line through the two newest references, for at most
``extrapolation_s`` past the newest stamp, and is held there:

.. math:: r(t - L) = r_n + \frac{\min(t - L - s_n,\, E)}{s_n - s_{n-1}}\,(r_n - r_{n-1}),
   \quad t - L > s_n.

Holding instead stopped the reference for a period and made it catch up in the next: its rate
went to zero and back to twice its value, and the joint rates followed (on a battery run with
1.5 % drops, robot-side: chatter 2.8 % without drops, 6.6 % with them and the hold). A stale
link still stops the robot: the returned stamp is the newest reference's, so its age grows. An
extrapolated latitude or radius is clamped to the controller's command limits (the operator's
own references lie within them).
"""

from __future__ import annotations

import bisect
from collections import deque
from dataclasses import dataclass, field

from carote import validation as check
from carote.teleop.commands import OrbitCommand, OrbitLimits

__all__ = ["DEFAULT_EXTRAPOLATION_S", "ReferencePlayout"]

#: Default ``extrapolation_s`` [s]: five periods at 100 Hz, a few consecutive losses.
DEFAULT_EXTRAPOLATION_S = 0.05


@dataclass
class ReferencePlayout:
    """Stamped orbit references played back at a fixed latency.

    Attributes:
        latency_s: Playout latency ``L`` [s]: at least the link's largest one-way delay.
        history_s: References older than this behind the playout time are forgotten [s].
        extrapolation_s: ``E``, how far past the newest stamp the reference is continued
            along its last rate before it is held [s]; 0 holds the newest reference at once.
        limits: Command limits an extrapolated reference is clamped to.
    """

    latency_s: float
    history_s: float = 1.0
    extrapolation_s: float = DEFAULT_EXTRAPOLATION_S
    limits: OrbitLimits = field(default_factory=OrbitLimits)
    _stamps: deque[float] = field(init=False, repr=False)
    _values: deque[tuple[float, float, float]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the latency and empty the buffer.

        Raises:
            InputError: A negative latency or extrapolation, or a non-positive history.
        """
        check.scalar("latency_s", self.latency_s, minimum=0.0)
        check.scalar("history_s", self.history_s, minimum=0.0, strict=True)
        check.scalar("extrapolation_s", self.extrapolation_s, minimum=0.0)
        self._stamps = deque()
        self._values = deque()

    def push(self, stamp_s: float, command: OrbitCommand) -> None:
        """Store ``command`` sent at ``stamp_s`` [s] in stamp order; a stamp seen before is ignored."""
        stamp = float(stamp_s)
        value = (command.longitude_deg, command.latitude_deg, command.radius_m)
        if not self._stamps or stamp > self._stamps[-1]:
            self._stamps.append(stamp)
            self._values.append(value)
            return
        index = bisect.bisect_left(self._stamps, stamp)
        if self._stamps[index] == stamp:
            return
        self._stamps.insert(index, stamp)
        self._values.insert(index, value)

    def sample(self, time_s: float) -> tuple[float, OrbitCommand] | None:
        """``(stamp, reference)`` for playout at ``time_s`` [s]; ``None`` before any reference.

        The stamp is that of the newest reference used (its age tells a stale link).
        """
        if not self._stamps:
            return None
        play = float(time_s) - self.latency_s
        while len(self._stamps) > 2 and self._stamps[1] < play - self.history_s:
            self._stamps.popleft()
            self._values.popleft()
        stamps = self._stamps
        index = bisect.bisect_right(stamps, play)  # stamps[index - 1] <= play < stamps[index]
        if index == 0:
            return stamps[0], OrbitCommand(*self._values[0])
        if index == len(stamps):
            newest = self._values[-1]
            if len(stamps) < 2 or self.extrapolation_s == 0.0:
                return stamps[-1], OrbitCommand(*newest)
            ahead = min(play - stamps[-1], self.extrapolation_s) / (stamps[-1] - stamps[-2])
            before = self._values[-2]
            longitude, latitude, radius = (
                y + ahead * (y - x) for x, y in zip(before, newest, strict=True)
            )
            bound, limits = self.limits.latitude_max_deg, self.limits
            return stamps[-1], OrbitCommand(
                longitude,
                min(max(latitude, -bound), bound),
                min(max(radius, limits.radius_min_m), limits.radius_max_m),
            )
        s0, s1 = stamps[index - 1], stamps[index]
        a, b = self._values[index - 1], self._values[index]
        weight = (play - s0) / (s1 - s0)
        values = [x + weight * (y - x) for x, y in zip(a, b, strict=True)]
        return s1, OrbitCommand(*values)
