"""The box of commands that keeps one control period within every joint limit.

:func:`command_box` is the robot-side box (position, velocity and, optionally, braking
acceleration limits, from :func:`carote.redundancy.velocity_box`); :class:`CommandBox` adds what
the orbit controller needs on top: the locked joints held at zero and a bound on the RCM line
parameter's rate, over the columns ``(u, d alpha / dt)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from carote.kinematics import KinematicState
from carote.redundancy import velocity_box
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop.params import OrbitParams
from carote.validation import FloatArray

__all__ = ["CommandBox", "RobotLimits", "command_box"]

#: Speed [rad/s or m/s] assumed for arm joints without a velocity limit when sizing the box.
_UNLIMITED_SPEED = 10.0


def command_box(
    robot: MobileManipulator,
    q: FloatArray,
    dt: float,
    ddq_max: FloatArray | None = None,
    dq_current: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Command bounds ``(lower, upper)`` ``(n_u,)`` that keep one period ``dt`` within limits.

    Arm joints get the box of :func:`carote.redundancy.joint_velocity_bounds` (with the
    acceleration terms when ``ddq_max`` is given); base commands get their velocity limits. A
    measured configuration a hair outside a limit (servo overshoot, sensor noise) is clamped
    first, so the box only allows moving back in.

    For control loops, on checked inputs: ``q`` checked, ``dt > 0``, ``ddq_max`` ``(n_a,)``
    positive and ``dq_current`` ``(n_a,)`` finite. The robot's arm speeds are positive by
    construction (an unlimited joint is sized at ``_UNLIMITED_SPEED``).
    """
    return RobotLimits(robot).box(q, dt, ddq_max, dq_current)


class RobotLimits:
    """The parts of :func:`command_box` fixed by the robot, computed once.

    :meth:`box` is :func:`command_box` on checked inputs, for loops that call it every period.
    """

    __slots__ = ("arm", "finite_speed", "q_max", "q_min", "speed")

    def __init__(self, robot: MobileManipulator) -> None:
        """Keep the robot's arm position limits and speeds."""
        self.speed = np.asarray(robot.velocity_limit, dtype=np.float64)
        self.arm = slice(0, robot.n_a)
        self.q_min, self.q_max = robot.position_lower[self.arm], robot.position_upper[self.arm]
        arm_speed = self.speed[self.arm]
        self.finite_speed = np.where(np.isfinite(arm_speed), arm_speed, _UNLIMITED_SPEED)

    def box(
        self,
        q: FloatArray,
        dt: float,
        ddq_max: FloatArray | None,
        dq_current: FloatArray | None,
    ) -> tuple[FloatArray, FloatArray]:
        """The box of :func:`command_box` (same arguments, checked by the caller)."""
        upper = self.speed.copy()
        lower = -upper
        arm = self.arm
        # np.clip's values (q is finite), for less call overhead.
        inside = np.minimum(np.maximum(q[arm], self.q_min), self.q_max)
        acceleration = None if ddq_max is None else np.asarray(ddq_max, dtype=np.float64)
        velocity = (
            None if ddq_max is None or dq_current is None else np.asarray(dq_current, np.float64)
        )
        lower[arm], upper[arm] = velocity_box(
            self.q_max - inside, inside - self.q_min, self.finite_speed, dt, acceleration, velocity
        )
        return lower, upper


class CommandBox:
    """Bounds ``(lower, upper)`` over ``(u, d alpha / dt)`` for one period of the controller.

    Args:
        robot: The robot.
        params: The controller parameters (``acceleration_limits``, ``limit_velocity_change``,
            ``axis_length_m``).
        locked: Indices of the arm joints that never move.
    """

    def __init__(
        self, robot: MobileManipulator, params: OrbitParams, locked: Sequence[int]
    ) -> None:
        """Keep the robot, the acceleration bounds and the locked joints."""
        self.robot = robot
        self.params = params
        self._locked = tuple(locked)
        limits = params.acceleration_limits
        self._acceleration = None if limits is None else np.asarray(limits, dtype=np.float64)
        #: The line parameter's rate bound [1/s]: 20 m/s of RCM motion along the axis.
        self.alpha_rate = 20.0 / params.axis_length_m
        self._limits = RobotLimits(robot)
        self._track_velocity = self._acceleration is not None and params.limit_velocity_change

    def bounds(
        self, state: KinematicState, dt: float, previous_u: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The box ``(n_u + 1,)`` at the state's configuration for a period ``dt`` [s].

        Args:
            state: The kinematic state (its configuration).
            dt: Control period [s], ``> 0``.
            previous_u: The previous command ``(n_u,)``, for the per-period change bound.
        """
        n_a = self.robot.n_a
        lower, upper = self._limits.box(
            state.q,
            dt,
            self._acceleration,
            previous_u[:n_a] if self._track_velocity else None,
        )
        for index in self._locked:
            lower[index] = upper[index] = 0.0
        n_u = self.robot.n_u
        box = np.empty((2, n_u + 1))
        box[0, :n_u], box[1, :n_u] = lower, upper
        box[0, n_u], box[1, n_u] = -self.alpha_rate, self.alpha_rate
        return box[0], box[1]
