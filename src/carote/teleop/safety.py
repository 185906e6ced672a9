"""Robot-side safety filter: joint limits enforced where the state is fresh.

Under network delay the controller builds its velocity box from a configuration that is already
old when the command arrives, so a joint near its limit can overshoot. The robot itself knows its
current configuration; :func:`limit_command` clips every received command into the box of
:func:`carote.redundancy.joint_velocity_bounds` at that configuration, so position and velocity
limits hold whatever the link does.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from carote import _validation as check
from carote._validation import FloatArray
from carote.redundancy import joint_velocity_bounds
from carote.robots.mobile_manipulator import MobileManipulator

__all__ = ["limit_command"]


def limit_command(
    robot: MobileManipulator, q: npt.ArrayLike, u: npt.ArrayLike, dt: float
) -> tuple[FloatArray, bool]:
    """``u`` clipped so that one period ``dt`` at the current ``q`` stays within every limit.

    Returns:
        ``(u_safe, clipped)``; ``clipped`` tells whether any command changed.

    Raises:
        CaroteError: wrong shapes, NaN/inf, or ``dt <= 0``.
    """
    q = robot.check_configuration(q)
    command = robot.check_command(u)
    period = check.scalar("dt", dt, minimum=0.0, strict=True)
    upper = np.asarray(robot.velocity_limit, dtype=np.float64).copy()
    lower = -upper
    arm = slice(0, robot.n_a)
    inside = np.clip(q[arm], robot.position_lower[arm], robot.position_upper[arm])
    finite_speed = np.where(np.isfinite(upper[arm]), upper[arm], 10.0)
    lower[arm], upper[arm] = joint_velocity_bounds(
        inside, robot.position_lower[arm], robot.position_upper[arm], finite_speed, period
    )
    safe = np.clip(command, lower, upper)
    return safe, bool(np.any(safe != command))
