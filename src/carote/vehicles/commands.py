r"""Operator commands of the tracked vehicle: track speeds, body twist, flipper angle references.

A skid-steered vehicle turns by running its tracks at different speeds. With the tracks' mid-planes
b apart, a body twist (v, omega) asks for

.. math:: v_{l} = v - \omega b / 2, \qquad v_{r} = v + \omega b / 2,

which :func:`track_speeds_from_twist` scales down together (keeping the curvature) when either exceeds
the top speed. Tracks slip sideways while turning, so the yaw rate reached is below omega.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.vehicles.parameters import ABSOLEM, VehicleParameters

__all__ = ["FlipperRateLimiter", "TrackSpeeds", "VehicleCommand", "track_speeds_from_twist"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TrackSpeeds:
    """Belt speeds of the two tracks [m/s], positive forward, and the scale applied to reach them.

    Attributes:
        left_mps: Left track speed [m/s].
        right_mps: Right track speed [m/s].
        scale: Factor (0, 1] applied to the requested pair to respect the top speed (1: none).
    """

    left_mps: float
    right_mps: float
    scale: float = 1.0


@dataclass(frozen=True)
class VehicleCommand:
    """One control period's command.

    Attributes:
        tracks: Track speeds.
        flipper_targets_rad: Flipper angle targets [rad], in the order of
            :func:`carote.vehicles.body_tree.flipper_names` (front-left, rear-left, front-right,
            rear-right); the rate limiter turns them into servo references.
    """

    tracks: TrackSpeeds
    flipper_targets_rad: tuple[float, float, float, float]


def track_speeds_from_twist(
    forward_mps: float, yaw_rate_radps: float, params: VehicleParameters = ABSOLEM
) -> TrackSpeeds:
    """Track speeds for a body twist, scaled within the top speed (see the module docstring).

    Args:
        forward_mps: Forward speed v [m/s].
        yaw_rate_radps: Yaw rate omega [rad/s], positive to the left.
        params: The vehicle (track separation, top speed).
    """
    # the operator's plain floats skip the checks' call (the same values: float() of a float)
    if (
        type(forward_mps) is float
        and type(yaw_rate_radps) is float
        and math.isfinite(forward_mps + yaw_rate_radps)
    ):
        v, omega = forward_mps, yaw_rate_radps
    else:
        v = check.scalar("forward_mps", forward_mps)
        omega = check.scalar("yaw_rate_radps", yaw_rate_radps)
    half = 0.5 * params.track_separation_m
    left, right = v - omega * half, v + omega * half
    largest = max(abs(left), abs(right))
    scale = 1.0 if largest <= params.top_speed_mps else params.top_speed_mps / largest
    return TrackSpeeds(left * scale, right * scale, scale)


class FlipperRateLimiter:
    r"""Moves the four flipper references toward their targets at most at the rate limit.

    .. math:: r_{k+1} = r_k + \mathrm{clip}(\mathrm{clip}(t, q_{min}, q_{max}) - r_k,
              -\dot q_{max} h, \dot q_{max} h)

    Attributes:
        reference_rad: Current references [rad], shape (4,).
        rate_radps: Reference rates [rad/s] of the last update, shape (4,).
    """

    def __init__(self, initial_rad: npt.ArrayLike, params: VehicleParameters = ABSOLEM) -> None:
        """Start at ``initial_rad`` [rad] (clipped to the flipper range)."""
        low, high = params.flipper_range_rad
        self._low, self._high = low, high
        self._rate = params.flipper_rate_limit_radps
        self.reference_rad: FloatArray = np.clip(
            check.vector("initial_rad", initial_rad, 4), low, high
        )
        self.rate_radps: FloatArray = np.zeros(4)

    def update(self, targets_rad: npt.ArrayLike, dt_s: float) -> FloatArray:
        """Advance the references by one period ``dt_s`` [s] toward ``targets_rad`` [rad]."""
        self.advance(targets_rad, dt_s)
        return self.reference_rad

    def advance(self, targets_rad: npt.ArrayLike, dt_s: float) -> tuple[list[float], list[float]]:
        """:meth:`update`, returning the new references [rad] and rates [rad/s] as plain floats.

        The simulation's step reads them as floats (the servo law); :attr:`reference_rad` and
        :attr:`rate_radps` hold the same values as arrays.
        """
        lean = False
        if isinstance(targets_rad, tuple) and len(targets_rad) == 4:
            try:  # the operator's four floats: float() gives what float64 conversion gives
                targets = [float(value) for value in targets_rad]
                lean = math.isfinite(targets[0] + targets[1] + targets[2] + targets[3])
            except (TypeError, ValueError):
                lean = False
        else:
            try:
                targets = np.asarray(targets_rad, dtype=np.float64).tolist()
                lean = (
                    isinstance(targets, list) and len(targets) == 4 and math.isfinite(sum(targets))
                )
            except (TypeError, ValueError):
                lean = False
        if not lean:  # the full check raises, naming the argument and what is valid
            targets = check.vector("targets_rad", targets_rad, 4).tolist()
        # four plain floats: numpy's per-call overhead dominates on four entries (every step);
        # min / max give exactly np.clip's values
        low, high, largest = self._low, self._high, self._rate * dt_s
        references, rates = [], []
        for reference, target in zip(self.reference_rad.tolist(), targets, strict=True):
            change = min(max(min(max(target, low), high) - reference, -largest), largest)
            references.append(reference + change)
            rates.append(change / dt_s)
        self.reference_rad = np.array(references)
        self.rate_radps = np.array(rates)
        return references, rates
