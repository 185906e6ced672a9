"""Compiled control of one physics step: wheel targets, flipper rate limiter and servo torques.

The arithmetic of :meth:`carote.vehicles.commands.FlipperRateLimiter.advance`,
:meth:`carote.vehicles.flipper_servo.FlipperServo.torque_values` and the wheel targets of
:meth:`carote.vehicles.simulation.VehicleSimulation.step`, operation for operation, in one loop
compiled with numba on first use (cached on disk next to this file when the folder is writable):
on four flippers and 32 wheels numpy's and Python's per-call overheads cost more than the
arithmetic. ``min`` and ``max`` are Python's (the first argument unless the second is strictly
smaller or larger), so even the sign of a zero is the same.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.numba_kernels import jit_in_place

__all__ = ["flipper_control_kernel"]

FloatArray = npt.NDArray[np.float64]


def _py_max(a: float, b: float) -> float:
    """Python's ``max(a, b)``: ``b`` only if ``b > a``."""
    return b if b > a else a


def _py_min(a: float, b: float) -> float:
    """Python's ``min(a, b)``: ``b`` only if ``b < a``."""
    return b if b < a else a


def _flipper_control(
    target_0_rad: float,
    target_1_rad: float,
    target_2_rad: float,
    target_3_rad: float,
    reference_rad: FloatArray,
    low_rad: float,
    high_rad: float,
    largest_change_rad: float,
    dt_s: float,
    kp: float,
    kd: float,
    limit_nm: float,
    qpos: FloatArray,
    qvel: FloatArray,
    flipper_qpos: npt.NDArray[np.intp],
    flipper_dof: npt.NDArray[np.intp],
    flipper_actuators: npt.NDArray[np.intp],
    left_mps: float,
    right_mps: float,
    actuator_is_left: npt.NDArray[np.bool_],
    actuator_radius_m: FloatArray,
    ctrl: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """Write every actuator's control; the new references, rates, torques and saturated flags.

    Args:
        target_0_rad: First flipper target [rad], finite (and so the next three).
        target_1_rad: Second flipper target [rad].
        target_2_rad: Third flipper target [rad].
        target_3_rad: Fourth flipper target [rad].
        reference_rad: The limiter's current references [rad] (4,).
        low_rad: Lower end of the flipper range [rad].
        high_rad: Upper end of the flipper range [rad].
        largest_change_rad: Rate limit times the step [rad].
        dt_s: Physics step [s].
        kp: Servo stiffness [N m / rad].
        kd: Servo damping [N m s / rad].
        limit_nm: Servo effort limit [N m].
        qpos: ``data.qpos``.
        qvel: ``data.qvel``.
        flipper_qpos: qpos addresses of the flippers (4,).
        flipper_dof: qvel addresses of the flippers (4,).
        flipper_actuators: Actuator ids of the flipper motors (4,).
        left_mps: Left belt speed [m/s].
        right_mps: Right belt speed [m/s].
        actuator_is_left: Per actuator, whether it is a left wheel (nu,).
        actuator_radius_m: Per actuator, its rim radius [m] (1 for the flipper motors) (nu,).
        ctrl: ``data.ctrl`` (nu,), overwritten.
    """
    for i in range(ctrl.size):
        ctrl[i] = (left_mps if actuator_is_left[i] else right_mps) / actuator_radius_m[i]
    targets = (target_0_rad, target_1_rad, target_2_rad, target_3_rad)
    references = np.empty(4)
    rates = np.empty(4)
    torques = np.empty(4)
    saturated = np.empty(4, dtype=np.bool_)
    for i in range(4):
        reference = reference_rad[i]
        clipped = _py_min(_py_max(targets[i], low_rad), high_rad)
        change = _py_min(_py_max(clipped - reference, -largest_change_rad), largest_change_rad)
        references[i] = reference + change
        rates[i] = change / dt_s
        raw = kp * (references[i] - qpos[flipper_qpos[i]]) + kd * (rates[i] - qvel[flipper_dof[i]])
        torques[i] = _py_min(_py_max(raw, -limit_nm), limit_nm)
        saturated[i] = abs(raw) > limit_nm
        ctrl[flipper_actuators[i]] = torques[i]
    return references, rates, torques, saturated


_COMPILED: dict[str, Callable[..., Any]] = {}


def flipper_control_kernel() -> Callable[..., Any]:
    """The compiled :func:`_flipper_control` (compiled, or loaded from numba's cache, once).

    Call it with the arguments of :func:`_flipper_control` (C-contiguous arrays, floats).
    """
    names = ("_py_max", "_py_min", "_flipper_control")
    return jit_in_place(globals(), names, _COMPILED)["_flipper_control"]
