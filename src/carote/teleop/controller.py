"""The orbit-mode controller of thesis section 3.2 (eqs. 3.2-3.5) on any mobile manipulator.

Each control period, from the measured configuration and the operator's spherical command:

1. one :class:`~carote.kinematics.KinematicState` answers every kinematic question of the
   period (poses, Jacobians, the manipulability gradient, link clearances);
2. the tasks build their levels of the stack (:mod:`carote.teleop.levels`), highest priority
   first: the collision rows (:mod:`~carote.teleop.collision_task`, eq. 3.5), the orbit task
   (:mod:`~carote.teleop.orbit_task`, eqs. 3.2-3.4, one level or two with ``split_task``), then
   the optional camera-level and base-alignment levels (:mod:`~carote.teleop.secondary_tasks`);
3. the self-motion terms (:mod:`~carote.teleop.self_motion`) give the velocity to follow in the
   null space of every level;
4. the command box (:mod:`~carote.teleop.command_box`) bounds the commands by the joint
   position, velocity (and braking-acceleration) limits;
5. the prioritized SNS (:mod:`~carote.teleop.stack_solver`) solves the stack within the box,
   in the metric of ``command_weights``; collision rows join the top of the stack only where
   the solution would violate them (an active set).

Limits hold by construction and a task the box cannot fit is scaled, never distorted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.control.clearance import LinkShape, Obstacle
from carote.kinematics import KinematicBuffer, KinematicState
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop.collision_task import CollisionTask
from carote.teleop.command_box import CommandBox
from carote.teleop.commands import OrbitCommand
from carote.teleop.diagnostics import TARGET_LOST, ControlOutput, OrbitDiagnostics
from carote.teleop.levels import OrbitPeriod, SelfMotionTerm
from carote.teleop.orbit_task import OrbitTask
from carote.teleop.params import OrbitParams
from carote.teleop.reachability import ReachMonitor
from carote.teleop.robot_checks import fit_to_robot
from carote.teleop.sagittal_plane import sagittal_plane
from carote.teleop.secondary_tasks import BaseAlignmentTask, CameraLevelTask
from carote.teleop.self_motion import (
    ClearanceMotion,
    JointLimitMotion,
    ManipulabilityMotion,
    SelfCollisionMotion,
    radius_motion,
)
from carote.teleop.stack_solver import StackSolver
from carote.validation import FloatArray

__all__ = ["ControlOutput", "OrbitController", "OrbitDiagnostics", "OrbitParams"]


class OrbitController:
    """Orbit-mode teleoperation (section 3.2) for any :class:`MobileManipulator`.

    The controller keeps the RCM line parameter ``alpha``, integrated from its own rate at
    every step, the previous command and the previous orbit point (for the feed-forward);
    :meth:`reset` forgets them.

    Args:
        robot: The robot.
        params: The parameters (default :class:`OrbitParams`).
        links: Primitives on the robot for collision avoidance (none: no collision task).

    Raises:
        UnknownJointError: a locked joint that is not an arm joint.
        UnknownFrameError: an unknown shoulder frame with the self-collision term on.
        ConfigurationError: acceleration limits not positive, one per arm joint; the base
            alignment on a robot without a planar base.
    """

    def __init__(
        self,
        robot: MobileManipulator,
        params: OrbitParams | None = None,
        links: Sequence[LinkShape] = (),
    ) -> None:
        """Check the parameters against the robot and build the tasks."""
        self.robot = robot
        self.links = tuple(links)
        self.alpha: float | None = None
        self._buffer = KinematicBuffer(robot)
        self._previous_u = np.zeros(robot.n_u)
        self._command_names = robot.command_names
        self._reach = ReachMonitor(robot, robot.command_names)
        self._configure(params or OrbitParams())

    @property
    def params(self) -> OrbitParams:
        """The parameters; assigning new ones (e.g. a swept gain) rebuilds the tasks."""
        return self._params

    @params.setter
    def params(self, params: OrbitParams) -> None:
        self._configure(params)

    def _configure(self, params: OrbitParams) -> None:
        fit = fit_to_robot(self.robot, params)  # the checks that need the robot
        self._params = params
        self._box = CommandBox(self.robot, params, fit.locked)
        previous_solver = getattr(self, "_solver", None)
        self._solver = StackSolver(
            fit.metric,
            params.scale_motion_weight,
            params.collision_release_rate,
            params.scale_continuity_weight,
        )
        if previous_solver is not None:  # new parameters keep the active set and last solution
            self._solver.inherit(previous_solver)
        previous = getattr(self, "_orbit", None)
        self._orbit = OrbitTask(params, fit.moving, fit.metric)
        if previous is not None:  # new parameters keep the feed-forward's memory
            self._orbit.inherit(previous)
        self._collision = CollisionTask(params, self.links)
        self._camera_level = CameraLevelTask(params, fit.moving)
        self._alignment = BaseAlignmentTask(params)
        self._self_collision = SelfCollisionMotion(params)
        self._gradient_terms: tuple[SelfMotionTerm, ...] = (
            ManipulabilityMotion(params),
            JointLimitMotion(params),
            ClearanceMotion(params, self.links),
        )
        #: The terms that only improve the pose (not safety): left out while a command is held
        #: as unreachable, so that the robot then holds still.
        self._optimizing_terms = self._gradient_terms[:2]
        #: Whether a held command stops those terms (a contact-aware caller recovering around a
        #: mapped contact turns it off: its self-motion is what carries the arm clear).
        self.hold_self_motion = True

    def forget_solution(self) -> None:
        """Forget the last solved command: call it when the robot was sent another one.

        The trade's continuity term (``scale_continuity_weight``) stays near the last solution;
        a caller that overrides the command (a reflex, a stop of its own) tells the controller
        so, and the next period starts afresh.
        """
        self._solver.forget_solution()

    def reset(self) -> None:
        """Forget the line parameter, the previous command and the previous orbit point."""
        self.alpha = None
        self._previous_u = np.zeros(self.robot.n_u)
        self._orbit.reset()
        self._reach.reset()
        self._solver.reset()

    def step(
        self,
        q: npt.ArrayLike,
        command: OrbitCommand,
        target: npt.ArrayLike | None,
        dt: float,
        command_age_s: float = 0.0,
        obstacles: Sequence[Obstacle] = (),
    ) -> ControlOutput:
        """One control period.

        Args:
            q: Configuration ``(n,)``.
            command: The operator's spherical command (eq. 3.6).
            target: Target position in the world [m] (as localized); ``None`` when the target is
                lost, which holds the robot still (``u = 0``) until it is seen again.
            dt: Control period [s].
            command_age_s: Age [s] of ``command``; older than the timeout stops the robot.
            obstacles: Obstacles near the robot (with ``links`` given at construction).

        Raises:
            CommandError: A malformed or (without clamping) out-of-range command.
        """
        state = KinematicState(self.robot, q, buffer=self._buffer)
        if target is None:
            return self._hold()
        params = self._params
        goal = check.vector("target", target, 3)
        dt = check.scalar("dt", dt, minimum=0.0, strict=True)
        age = check.scalar("command_age_s", command_age_s, minimum=0.0)
        command, clamped = command.validated(params.limits, params.clamp_commands)
        period = self._period(state, goal, command, dt, obstacles)
        self._reach.watch(command)
        self._orbit.hold_tip = self._reach.holding  # an unreachable command: settle, not chatter
        orbit = self._orbit.evaluate(period)
        collision = self._collision.evaluate(period)
        camera_level = self._camera_level.evaluate(period)
        alignment = self._alignment.evaluate(period)
        self_collision = self._self_collision.evaluate(period)
        holding = self._reach.holding and self.hold_self_motion
        dq_null = self._null_space_motion(period, self_collision.motion, holding)
        lower, upper = self._box.bounds(state, dt, self._previous_u)
        n_u = self.robot.n_u
        u = np.zeros(n_u)
        scales: tuple[float, ...] = ()
        saturated: tuple[str, ...] = ()
        names: tuple[str, ...] = ()
        paths: tuple[str, ...] = ()
        stopped = age > params.command_timeout_s
        if stopped:  # u = 0 is sent: the trade's continuity must not pull back to an old one
            self._solver.forget_solution()
        else:
            equalities = [*orbit.levels, *camera_level.levels, *alignment.levels]
            solution, solved = self._solver.solve(
                collision.levels, equalities, lower, upper, dq_null
            )
            u = solution.dq[:n_u]
            self.alpha = period.alpha + float(solution.dq[-1]) * dt
            scales, paths = solution.scales, tuple(path.value for path in solution.paths)
            names = tuple(level.name for level in solved)
            command_names = self._command_names
            saturated = tuple(
                name
                for name, held in zip(command_names, solution.saturated[:n_u].tolist(), strict=True)
                if held
            )
        self._previous_u = u
        orbit_scales = [s for s, name in zip(scales, names, strict=True) if name[:5] == "orbit"]
        tip_scaled = any(
            s < 1.0 - 1e-9 for s, name in zip(scales, names, strict=True) if name[-4:] == "-tip"
        )
        damping = tuple(level.damping for level in orbit.levels)
        reach = (
            self._reach.state
            if stopped
            else self._reach.update(
                dt, orbit.tip_error_m, state.q, clamped, names, saturated, damping, u, tip_scaled
            )
        )
        diagnostics = OrbitDiagnostics(
            rcm_error_m=orbit.rcm_error_m,
            tip_error_m=orbit.tip_error_m,
            radius_m=orbit.radius_m,
            manipulability=period.manipulability.w,
            task_scales=scales,
            saturated=saturated,
            min_clearance_m=collision.min_clearance_m,
            alpha=float(self.alpha if self.alpha is not None else period.alpha),
            stopped=stopped,
            command_clamped=clamped,
            orbit_scale=min(orbit_scales) if orbit_scales else float("nan"),
            base_alignment_rad=alignment.error,
            self_distance_m=self_collision.distance_m,
            damping=damping,
            level_error=camera_level.error,
            levels=names,
            sns_paths=paths,
            unreachable=reach.unreachable,
            unreachable_reason=reach.reason,
        )
        return ControlOutput(u, diagnostics)

    # ----------------------------------------------------------------------------------------------
    # The named steps of a period
    def _period(
        self,
        state: KinematicState,
        goal: FloatArray,
        command: OrbitCommand,
        dt: float,
        obstacles: Sequence[Obstacle],
    ) -> OrbitPeriod:
        """The shared quantities of the period (with the sagittal plane of a split task)."""
        ee = self.robot.ee_frame
        plane = sagittal_plane(state.frame_pose(ee)[:3, 2]) if self._params.split_task else None
        rows = "position" if plane is None else plane.manipulability_rows
        evaluation = state.manipulability(ee, rows)
        pose = evaluation.pose
        if self.alpha is None:  # the point of the sagittal line closest to the target
            p, z = pose[:3, 3], pose[:3, 2]
            self.alpha = max(float(z @ (goal - p)) / self._params.axis_length_m, 0.0)
        return OrbitPeriod(
            state,
            goal,
            command,
            dt,
            self.alpha,
            pose,
            evaluation.jacobian,
            evaluation,
            obstacles,
            plane,
        )

    def _null_space_motion(
        self, period: OrbitPeriod, self_collision: FloatArray | None, holding: bool = False
    ) -> FloatArray:
        """The self-motion terms' sum over the commands, and the line parameter's rate.

        While ``holding`` (the command found unreachable) the terms that only improve the pose
        (manipulability, distance from the joint limits) are left out: a held robot that went on
        climbing the manipulability gradient would drift in its null space (issue 13's battery:
        85 % of the unreachable runs that did not hold still drifted so, at 2-3 % of the joint
        rate limits). The safety terms (self-collision, clearance) stay.
        """
        motion: FloatArray | None = None
        for term in self._gradient_terms:
            if holding and term in self._optimizing_terms:
                continue
            reference = term.reference(period)
            if reference is not None:
                motion = reference if motion is None else motion + reference
        if self_collision is not None:
            motion = self_collision if motion is None else motion + self_collision
        n_u = self.robot.n_u
        dq_null = np.empty(n_u + 1)
        dq_null[:n_u] = 0.0 if motion is None else motion
        dq_null[n_u] = radius_motion(self._params, period)
        return dq_null

    def _hold(self) -> ControlOutput:
        """Target lost: stand still, and restart the RCM line from geometry once it is seen."""
        self.reset()
        return ControlOutput(np.zeros(self.robot.n_u), TARGET_LOST)
