"""The collision task (eq. 3.5, top priority): link-obstacle distances that may not shrink too fast.

For every pair of a robot link and an obstacle nearer than ``d0 + delta`` the task offers one
lower bound on the rate of their distance ``d`` (row ``dd/du = n^T J_p``, from
:func:`carote.control.link_clearances`):

* inside the influence distance ``d0``, the separation speed the repulsive field of eq. 2.69
  asks, ``k / d^2 (1/d - 1/d0)`` [m/s];
* in the band ``d0 <= d < d0 + delta`` outside it, a velocity damper: the pair may approach at
  most at ``xi (d - d0) / delta``, a speed that falls continuously to zero at ``d0``, so a row
  never switches on abruptly.

The rows are inequalities: the controller adds to the top of the stack only those the solution
would violate (an active set), so the orbit is disturbed only where safety needs it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from carote.control import LinkShape, link_clearances, repulsive_push
from carote.teleop.levels import ControlTask, OrbitPeriod, TaskLevel
from carote.teleop.params import OrbitParams

__all__ = ["CollisionTask", "CollisionTaskResult"]


class CollisionTaskResult(NamedTuple):
    """The collision rows of one period.

    Attributes:
        levels: Empty, or one inequality level ``"collision"``.
        min_clearance_m: Smallest link-obstacle distance [m], or ``None`` without obstacles.
    """

    levels: tuple[TaskLevel, ...]
    min_clearance_m: float | None


class CollisionTask(ControlTask):
    """Repulsive rows and the velocity-damper band for the robot's link shapes.

    Args:
        params: The controller parameters (``collision_*``).
        links: Primitives on the robot; none disables the task.
    """

    def __init__(self, params: OrbitParams, links: Sequence[LinkShape]) -> None:
        """Keep the parameters and the link shapes."""
        self.params = params
        self.links = tuple(links)

    def levels(self, period: OrbitPeriod) -> tuple[TaskLevel, ...]:
        """The collision level of this period, if any pair is near (see :meth:`evaluate`)."""
        return self.evaluate(period).levels

    def evaluate(self, period: OrbitPeriod) -> CollisionTaskResult:
        """Rows and rates of the pairs inside ``d0 + delta``, and the smallest clearance.

        Args:
            period: The period's shared quantities.
        """
        if not self.links or not period.obstacles:
            return CollisionTaskResult((), None)
        params = self.params
        d0, band = params.collision_influence_m, params.collision_band_m
        pairs = link_clearances(period.state, self.links, period.obstacles, d0 + band)
        min_clearance = min(c.distance for c in pairs)
        near = [pair for pair in pairs if pair.distance < d0 + band]
        if not near:
            return CollisionTaskResult((), min_clearance)
        gain = float(max(params.collision_gain, 1e-12))
        rates = []
        for pair in near:
            if pair.distance < d0:  # the field's push along +d (eq. 2.69), on checked values
                rates.append(repulsive_push(max(pair.distance, 1e-3), gain, float(d0)))
            else:  # the velocity damper: approach slower the nearer d0
                rates.append(-params.collision_approach_speed * (pair.distance - d0) / band)
        # One row per pair over (u, d alpha / dt); the last column, d alpha / dt, is 0.
        rows = np.array([[*pair.jacobian.tolist(), 0.0] for pair in near])
        keys = tuple(f"{pair.link}|{pair.obstacle}" for pair in near)
        level = TaskLevel("collision", rows, np.array(rates), inequality=True, keys=keys)
        return CollisionTaskResult((level,), min_clearance)
