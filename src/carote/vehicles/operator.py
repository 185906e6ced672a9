r"""An operator-like drive on a course: speed changes, turns, flipper motions (thesis ch. 4 data).

Per episode the operator draws a cruise speed and a turn rate from the course's ``[drive]`` ranges,
and draws new ones every 3-6 s; the commanded speed follows at most at :data:`ACCELERATION_MPS2`.
To stay on the course it adds a heading correction toward the centre line,

.. math:: \omega = \omega_{drawn} - k_y\, y - k_\psi\, \psi,

and stops once the base is past the course's end. Flipper targets come from the course's
:class:`~carote.vehicles.flipper_profiles.FlipperProfile`, revisited at 100 Hz
(:data:`FLIPPER_DECISION_PERIOD_S`) and held in between.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from carote.terrain.heightfield import TerrainGrid
from carote.vehicles.commands import VehicleCommand, track_speeds_from_twist
from carote.vehicles.flipper_profiles import FlipperProfile
from carote.vehicles.parameters import ABSOLEM, VehicleParameters

__all__ = ["ACCELERATION_MPS2", "FLIPPER_DECISION_PERIOD_S", "DrivePlan", "Operator"]

#: Largest change of the commanded forward speed [m/s^2].
ACCELERATION_MPS2 = 0.3
#: Period [s] at which the operator revisits the flipper targets (100 Hz; held in between). The
#: profiles read the terrain ahead, which is the costliest part of a command.
FLIPPER_DECISION_PERIOD_S = 0.01
#: Gains of the heading correction: [rad/s per m] across, [rad/s per rad] of heading.
LATERAL_GAIN = 0.8
HEADING_GAIN = 1.5


@dataclass(frozen=True)
class DrivePlan:
    """The operator's draws for one episode (all seeded).

    Attributes:
        seed: Seed of the draws.
        change_times_s: Times [s] at which new speeds and turn rates take effect (first is 0).
        speeds_mps: Cruise speed [m/s] from each change time.
        turn_rates_radps: Drawn turn rate [rad/s] from each change time.
    """

    seed: int
    change_times_s: tuple[float, ...]
    speeds_mps: tuple[float, ...]
    turn_rates_radps: tuple[float, ...]


class Operator:
    """Turns the course's drive table into a command per physics step.

    Args:
        grid: The course's terrain grid (its ``course.drive`` holds the ranges).
        seed: Seed of the episode's draws (speeds, turns, the ``random`` flipper profile).
        params: The vehicle.
    """

    def __init__(self, grid: TerrainGrid, seed: int, params: VehicleParameters = ABSOLEM) -> None:
        """Draw the plan of the episode."""
        drive = grid.course.drive
        rng = np.random.default_rng([seed, 1])
        times, speeds, turns = [0.0], [], []
        while True:
            speeds.append(float(rng.uniform(*drive.speed_mps)))
            turns.append(float(rng.uniform(*drive.turn_rate_radps)))
            following = times[-1] + float(rng.uniform(3.0, 6.0))
            if following >= drive.duration_s:
                break
            times.append(following)
        self.plan = DrivePlan(seed, tuple(times), tuple(speeds), tuple(turns))
        self.profile = FlipperProfile(drive.flipper_profile, grid, seed=seed, params=params)
        self._stop_x_m = (
            grid.course.length_m + 0.2
        )  # past the end: stop (summed once, not per step)
        self._params = params
        self._speed = 0.0
        self._targets = (0.0, 0.0, 0.0, 0.0)
        self._next_decision_s = -math.inf

    def command(
        self, time_s: float, x_m: float, y_m: float, yaw_rad: float, nose_up_rad: float, dt_s: float
    ) -> VehicleCommand:
        """The command at ``time_s`` [s] for the base at (x, y) [m] with heading ``yaw_rad``.

        Args:
            time_s: Episode time [s].
            x_m: Base position along the course [m].
            y_m: Base position across the course [m].
            yaw_rad: Base heading [rad].
            nose_up_rad: Base pitch [rad], positive nose up.
            dt_s: Time [s] since the last command (for the acceleration limit).
        """
        index = bisect.bisect_right(self.plan.change_times_s, time_s) - 1
        cruise = self.plan.speeds_mps[index]
        if x_m > self._stop_x_m:
            cruise = 0.0
        change = ACCELERATION_MPS2 * dt_s
        self._speed += min(max(cruise - self._speed, -change), change)
        heading = math.atan2(math.sin(yaw_rad), math.cos(yaw_rad))
        turn = self.plan.turn_rates_radps[index] - LATERAL_GAIN * y_m - HEADING_GAIN * heading
        tracks = track_speeds_from_twist(self._speed, turn, self._params)
        if time_s >= self._next_decision_s - 1e-9:
            self._targets = self.profile.targets(time_s, x_m, y_m, yaw_rad, nose_up_rad)
            self._next_decision_s = time_s + FLIPPER_DECISION_PERIOD_S
        return VehicleCommand(tracks, self._targets)
