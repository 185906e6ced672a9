"""The shape every level of the orbit controller's stack shares, and the context of one period.

A *task* is a small object that, once per control period, reads what it needs from the
period's :class:`OrbitPeriod` (the kinematic state, the goal, the line parameter ...) and
returns its levels of the SNS stack (:class:`TaskLevel`): rows over the columns
``(u, d alpha / dt)``, the rate those rows should have, and how to treat them. A *self-motion
term* returns a velocity to follow in the null space of every level. The controller
(:mod:`carote.teleop.controller`) stacks the levels by priority and solves them; a new
behaviour (e.g. a contact reaction) is one more task or term, added without touching the others.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import NamedTuple

from carote.control.clearance import Obstacle
from carote.kinematics import KinematicState, ManipulabilityEvaluation
from carote.teleop.commands import OrbitCommand
from carote.teleop.sagittal_plane import SagittalPlane
from carote.validation import FloatArray

__all__ = ["ControlTask", "OrbitPeriod", "SelfMotionTerm", "TaskLevel"]


class TaskLevel(NamedTuple):
    """One level of the SNS stack.

    Attributes:
        name: What the level does (reported in the diagnostics, e.g. ``"orbit"``).
        jacobian: Rows ``(m, n_u + 1)`` over the columns ``(u, d alpha / dt)``.
        rate: Desired rate of those rows ``(m,)``.
        damping: DLS damping ``mu >= 0`` of the level (eq. 2.21), 0 for an exact level.
        inequality: Whether the rows are lower bounds ``J (u, d alpha/dt) >= rate`` that join
            the top of the stack only where the solution violates them (an active set, as the
            collision rows of eq. 3.5), instead of equalities.
        keys: For an inequality level, one name per row that stays the same from one period to
            the next while the row stands for the same constraint (a collision row: its link
            and obstacle), so that the solver can keep a row active across periods; empty
            where rows have no such identity.
    """

    name: str
    jacobian: FloatArray
    rate: FloatArray
    damping: float = 0.0
    inequality: bool = False
    keys: tuple[str, ...] = ()


class OrbitPeriod(NamedTuple):
    """What every task of one control period reads: computed once by the controller.

    Attributes:
        state: The kinematic state at the measured configuration.
        goal: Target position in the world [m] ``(3,)``.
        command: The operator's validated command (eq. 3.6).
        dt: Control period [s].
        alpha: The RCM line parameter at the start of the period.
        ee_pose: ``world_T_ee`` (4, 4).
        ee_jacobian: The end effector's command Jacobian ``(6, n_u)``.
        manipulability: The end effector's manipulability evaluation (the rows the self-motion
            maximizes).
        obstacles: Obstacles near the robot.
        sagittal_plane: The end effector's sagittal plane when the orbit task is split
            (``split_task``), else ``None`` (also when its z axis is vertical).
    """

    state: KinematicState
    goal: FloatArray
    command: OrbitCommand
    dt: float
    alpha: float
    ee_pose: FloatArray
    ee_jacobian: FloatArray
    manipulability: ManipulabilityEvaluation
    obstacles: Sequence[Obstacle]
    sagittal_plane: SagittalPlane | None = None


class ControlTask(ABC):
    """A source of levels of the SNS stack (see the module docstring)."""

    @abstractmethod
    def levels(self, period: OrbitPeriod) -> Sequence[TaskLevel]:
        """This period's levels, highest priority first (empty: nothing to do now).

        Args:
            period: The period's shared quantities.
        """


class SelfMotionTerm(ABC):
    """A velocity to follow in the null space of every level (section 3.2.4)."""

    @abstractmethod
    def reference(self, period: OrbitPeriod) -> FloatArray | None:
        """This period's null-space velocity over the commands ``(n_u,)``, or ``None`` (idle).

        Args:
            period: The period's shared quantities.
        """
