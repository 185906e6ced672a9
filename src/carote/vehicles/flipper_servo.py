r"""The flipper position servo: a PD law saturated at the flipper's effort limit.

.. math:: \tau = \mathrm{clip}(K_p (r - q) + K_d (\dot r - \dot q), -\tau_{max}, \tau_{max})

The simulation applies exactly this torque through a MuJoCo motor, so the episode record holds the
true joint torque tau that the momentum observer's residual (thesis eq. 4.1-4.3) needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote.vehicles.parameters import ABSOLEM, VehicleParameters

__all__ = ["FlipperServo", "FlipperServoOutput"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class FlipperServoOutput:
    """The servo's torques [N m] and which of them hit the effort limit."""

    torque_nm: FloatArray
    saturated: npt.NDArray[np.bool_]


@dataclass(frozen=True)
class FlipperServo:
    """PD servo of the four flippers (gains and effort limit from the parameter table)."""

    params: VehicleParameters = ABSOLEM

    def torque(
        self,
        reference_rad: FloatArray,
        reference_rate_radps: FloatArray,
        angle_rad: FloatArray,
        rate_radps: FloatArray,
    ) -> FlipperServoOutput:
        """Torques [N m] for references r, dr [rad, rad/s] at angles q, dq [rad, rad/s] (all (4,))."""
        torques, saturated = self.torque_values(
            np.asarray(reference_rad).tolist(),
            np.asarray(reference_rate_radps).tolist(),
            np.asarray(angle_rad).tolist(),
            np.asarray(rate_radps).tolist(),
        )
        return FlipperServoOutput(np.array(torques), np.array(saturated))

    def torque_values(
        self,
        reference_rad: list[float],
        reference_rate_radps: list[float],
        angle_rad: list[float],
        rate_radps: list[float],
    ) -> tuple[list[float], list[bool]]:
        """:meth:`torque` on plain floats (four each): the torques [N m] and the saturated flags."""
        p = self.params
        kp, kd, limit = p.flipper_kp_nm_per_rad, p.flipper_kd_nms_per_rad, p.flipper_effort_limit_nm
        # four plain floats: numpy's per-call overhead dominates on four entries (every step)
        torques, saturated = [], []
        for r, dr, q, dq in zip(
            reference_rad, reference_rate_radps, angle_rad, rate_radps, strict=True
        ):
            raw = kp * (r - q) + kd * (dr - dq)
            torques.append(min(max(raw, -limit), limit))
            saturated.append(abs(raw) > limit)
        return torques, saturated
