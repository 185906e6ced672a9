r"""Command shaping: the operator's orbit reference followed at bounded rates.

A console slider or a scripted waypoint can step the reference ``(lambda, phi, rho)``; a step
asks the controller for an infinite feed-forward that the joint-rate box then clips, and the
clipped, saturated response is what rings. :class:`ReferenceShaper` follows the raw reference
with each coordinate's rate bounded,

.. math:: r_{k+1} = r_k + \operatorname{clip}(c_k - r_k,\; -\dot r_{max} T,\; \dot r_{max} T),

so a step becomes a ramp the robot can track, and a reference that already moves slower than
the bounds passes unchanged (after the first period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from carote import validation as check
from carote.teleop.commands import OrbitCommand

__all__ = ["ReferenceShaper"]


@dataclass
class ReferenceShaper:
    """Rate limiter of the orbit reference.

    Attributes:
        longitude_rate_dps: Largest longitude rate [deg/s].
        latitude_rate_dps: Largest latitude rate [deg/s].
        radius_rate_mps: Largest radius rate [m/s].
    """

    longitude_rate_dps: float
    latitude_rate_dps: float
    radius_rate_mps: float
    _shaped: tuple[float, float, float] | None = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        """Check the rates.

        Raises:
            InputError: A non-positive rate.
        """
        for name in ("longitude_rate_dps", "latitude_rate_dps", "radius_rate_mps"):
            check.scalar(name, getattr(self, name), minimum=0.0, strict=True)

    def step(self, command: OrbitCommand, dt: float) -> OrbitCommand:
        """The shaped reference after one period ``dt`` [s] toward ``command``.

        The first call returns ``command`` itself (the robot starts there).
        """
        # A positive finite float is what check.scalar would return; anything else it checks.
        fast = type(dt) is float and 0.0 < dt < math.inf
        period = dt if fast else check.scalar("dt", dt, minimum=0.0, strict=True)
        if self._shaped is None:
            self._shaped = (command.longitude_deg, command.latitude_deg, command.radius_m)
            return command
        # Each coordinate written out: r + clip(c - r, -rate T, rate T) (the module's formula).
        longitude, latitude, radius = self._shaped
        step = self.longitude_rate_dps * period
        longitude = longitude + min(max(command.longitude_deg - longitude, -step), step)
        step = self.latitude_rate_dps * period
        latitude = latitude + min(max(command.latitude_deg - latitude, -step), step)
        step = self.radius_rate_mps * period
        radius = radius + min(max(command.radius_m - radius, -step), step)
        self._shaped = (longitude, latitude, radius)
        return OrbitCommand(longitude, latitude, radius)
