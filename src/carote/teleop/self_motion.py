"""The self-motion of the orbit controller (section 3.2.4): what it does with the freedom left.

Each term is a velocity followed in the null space of every level:

* :class:`ManipulabilityMotion`: ``eta_m`` times the gradient of ``w^2`` (section 2.1.3),
  mapped to the commands (``G^T`` for the base);
* :class:`JointLimitMotion`: away from the arm's joint limits, the gradient of
  ``-sum ((q - q_mid) / (q_max - q_min))^2``;
* :class:`SelfCollisionMotion`: the repulsive field of eq. 2.69 on the distance between the end
  effector and the shoulder, below a threshold (fig. 3.10);
* :class:`ClearanceMotion`: the repulsive fields of eq. 2.69 on the link-obstacle distances, so
  that the self-motion follows a linear combination of the manipulability and the clearance
  potentials (CAROTE's control block after a contact, chapter 1);

and the line parameter follows ``eta_rho (alpha_bar(rho) - alpha)`` (:func:`radius_motion`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from carote.control import LinkShape, link_clearances, repulsive_potential, repulsive_push
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop.levels import OrbitPeriod, SelfMotionTerm
from carote.teleop.params import OrbitParams
from carote.validation import FloatArray

__all__ = [
    "ClearanceMotion",
    "JointLimitMotion",
    "ManipulabilityMotion",
    "SelfCollisionMotion",
    "SelfCollisionResult",
    "radius_motion",
]


class ManipulabilityMotion(SelfMotionTerm):
    """``eta_m G^T grad(w^2)``: the steepest ascent of the manipulability among the commands.

    Args:
        params: The controller parameters (``manipulability_gain``).
    """

    def __init__(self, params: OrbitParams) -> None:
        """Keep the gain."""
        self.params = params

    def reference(self, period: OrbitPeriod) -> FloatArray:
        """The manipulability gradient of the period's rows, as a command ``(n_u,)``."""
        gradient = period.state.command_gradient(period.manipulability.gradient)
        motion: FloatArray = self.params.manipulability_gain * gradient
        return motion


class JointLimitMotion(SelfMotionTerm):
    """``k_l`` times ``-d/dq sum ((q - q_mid)/range)^2`` over arm joints with finite limits.

    Args:
        params: The controller parameters (``joint_limit_gain``).
    """

    def __init__(self, params: OrbitParams) -> None:
        """Keep the gain."""
        self.params = params
        self._cache: tuple[MobileManipulator, list[tuple[bool, float, float]]] | None = None

    def reference(self, period: OrbitPeriod) -> FloatArray | None:
        """The push toward mid-range on the arm's commands, or ``None`` when disabled."""
        gain = self.params.joint_limit_gain
        if gain <= 0.0:
            return None
        robot = period.state.robot
        n_a = robot.n_a
        motion = np.zeros(robot.n_u)
        # Per joint in Python floats (the same operations as on arrays, without the calls).
        motion[:n_a] = [
            gain * (-2.0 * (q - middle) / span2) if finite else 0.0
            for q, (finite, span2, middle) in zip(
                period.state.q[:n_a].tolist(), self._limits(robot), strict=True
            )
        ]
        return motion

    def _limits(self, robot: MobileManipulator) -> list[tuple[bool, float, float]]:
        """``(finite, range^2, mid-range)`` per arm joint (computed once per robot)."""
        if self._cache is None or self._cache[0] is not robot:
            n_a = robot.n_a
            lower, upper = robot.position_lower[:n_a], robot.position_upper[:n_a]
            finite = np.isfinite(lower) & np.isfinite(upper)
            span = np.where(finite, upper - lower, 1.0)
            middle = np.where(finite, 0.5 * (lower + upper), 0.0)  # unused where not finite
            limits = list(zip(finite.tolist(), (span**2).tolist(), middle.tolist(), strict=True))
            self._cache = (robot, limits)
        return self._cache[1]


class SelfCollisionMotion(SelfMotionTerm):
    """``-grad U_r`` (eq. 2.69) of the end-effector/shoulder distance below a threshold.

    Args:
        params: The controller parameters (``self_collision_*``, ``shoulder_frame``).
    """

    def __init__(self, params: OrbitParams) -> None:
        """Keep the threshold, the gain and the shoulder frame."""
        self.params = params

    def reference(self, period: OrbitPeriod) -> FloatArray | None:
        """The repulsion ``(n_u,)``, or ``None`` when disabled or beyond the threshold."""
        return self.evaluate(period).motion

    def evaluate(self, period: OrbitPeriod) -> SelfCollisionResult:
        """The repulsion and the end-effector/shoulder distance of this period.

        Args:
            period: The period's shared quantities.
        """
        params = self.params
        threshold = params.self_collision_threshold_m
        if threshold <= 0.0:
            return SelfCollisionResult(None, float("nan"))
        state = period.state
        shoulder = state.frame_position(params.shoulder_frame)
        J_shoulder = state.jacobian(params.shoulder_frame)
        offset = period.ee_pose[:3, 3] - shoulder
        distance = float(np.linalg.norm(offset))
        if distance >= threshold or distance < 1e-6:
            return SelfCollisionResult(None, distance)
        distance_gradient = (period.ee_jacobian[:3] - J_shoulder[:3]).T @ (offset / distance)
        field = repulsive_potential(
            distance, distance_gradient, max(params.self_collision_gain, 1e-12), threshold
        )
        motion: FloatArray = -field.gradient
        return SelfCollisionResult(motion, distance)


class ClearanceMotion(SelfMotionTerm):
    r"""``-sum_i grad U_r,i`` (eq. 2.69, ``r = 2``) over the link-obstacle pairs within ``d0``.

    For a pair at distance ``d < d0`` with ``dd/du = n^T J_p`` (the witness point's Jacobian
    along the separating normal, :func:`carote.control.link_clearances`), the field's action
    over the commands is

    .. math:: -\nabla_u U_r = \frac{k}{d^2} \Big(\frac{1}{d} - \frac{1}{d_0}\Big)
              \frac{\partial d}{\partial u}

    and the term sums it over the pairs, scaled down where needed so that no command exceeds
    ``clearance_max_speed_fraction`` of its velocity limit (a bounded field action, as the
    conic part of eq. 2.68 bounds the attractive field: a self-motion that saturated the
    command box would leave the tasks no room, and the SNS would scale them down). Added to
    :class:`ManipulabilityMotion`, the self-motion ascends ``eta_m w^2 - sum_i U_r,i``: the
    thesis's linear combination of the manipulability and the clearance potentials, weighted
    by ``manipulability_gain`` and ``clearance_gain``.
    Unlike the collision level (eq. 3.5), which only bounds the rate of approach where the
    solution would violate it, this term moves the arm away from the obstacles with the
    freedom the tasks leave, before the bound is reached.

    Args:
        params: The controller parameters (``clearance_gain``, ``clearance_influence_m``).
        links: Primitives on the robot (the collision task's); none disables the term.
    """

    def __init__(self, params: OrbitParams, links: Sequence[LinkShape]) -> None:
        """Keep the gain, the influence distance and the link shapes."""
        self.params = params
        self.links = tuple(links)

    def reference(self, period: OrbitPeriod) -> FloatArray | None:
        """The repulsion ``(n_u,)``, or ``None`` when disabled or no pair is within ``d0``."""
        gain = float(self.params.clearance_gain)
        if gain <= 0.0 or not self.links or not period.obstacles:
            return None
        d0 = float(self.params.clearance_influence_m)
        pairs = link_clearances(period.state, self.links, period.obstacles, d0)
        motion: FloatArray | None = None
        for pair in pairs:
            if pair.distance >= d0:
                continue
            # Below a millimetre (or overlapping) the field is held at its 1 mm value.
            push = repulsive_push(max(pair.distance, 1e-3), gain, d0)
            term = push * pair.jacobian
            motion = term if motion is None else motion + term
        if motion is None:
            return None
        # Bounded field action (as eq. 2.68 bounds the attractive one): a self-motion that
        # saturated the command box would leave the tasks no room and scale them down.
        ratio = float(np.max(np.abs(motion) / period.state.robot.velocity_limit))
        cap = float(self.params.clearance_max_speed_fraction)
        if ratio > cap:
            motion = motion * (cap / ratio)
        return motion


class SelfCollisionResult(NamedTuple):
    """The self-collision term of one period.

    Attributes:
        motion: The repulsion over the commands ``(n_u,)``, or ``None`` (disabled, or the end
            effector beyond the threshold).
        distance_m: End-effector to shoulder distance [m]; NaN when the term is disabled.
    """

    motion: FloatArray | None
    distance_m: float


def radius_motion(params: OrbitParams, period: OrbitPeriod) -> float:
    """``eta_rho (alpha_bar - alpha)``: the line parameter drawn to the commanded radius.

    ``alpha_bar = rho / L`` places the RCM point at the commanded radius ``rho`` [m] beyond
    the end effector (eq. 3.2).

    Args:
        params: The controller parameters (``radius_gain``, ``axis_length_m``).
        period: The period's shared quantities.
    """
    alpha_bar = period.command.radius_m / params.axis_length_m
    return params.radius_gain * (alpha_bar - period.alpha)
