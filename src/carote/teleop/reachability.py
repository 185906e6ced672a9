"""Whether the commanded orbit point can be reached, and why not: settling instead of chattering.

A command the robot cannot meet (a radius or latitude beyond its workspace, a point inside an
obstacle, a task that SNS scales toward zero) leaves a tip error that no motion reduces. The
proportional law keeps demanding ``K e`` regardless, and near the workspace's edge, where the
damped Jacobian's direction flips across the stretched pose, the discrete loop alternates at
full joint rate every other period (a period-2 limit cycle).

:class:`ReachMonitor` watches the tip error while the operator's command stays put: when for
:data:`WINDOW_S` it has neither come within :data:`TOLERANCE_M` nor improved on its best by
:data:`PROGRESS_M`, the command is *unreachable*. The controller then stops driving the tip and
holds it where it is, the nearest point it could reach, while the RCM row keeps the camera on
the target, and leaves out the self-motion terms that only improve the pose (manipulability,
joint-limit distance), which would otherwise move it on in its null space. A command that
alternates every other period (for :data:`ALTERNATION_COUNT` of :data:`ALTERNATION_PERIODS`
periods) while the tip error exceeds the tolerance is a stall too: the period-2 cycle is caught
before it lasts. The controller tries again as soon as the command moves (by more than
:data:`RELEASE_DEG` or :data:`RELEASE_M`). The reason is the first that applies of ``"reach"``
(the command was clamped into the orbit limits), ``"obstacle"`` (a collision row was active),
``"joint-limit"`` (a saturated arm joint at its position limit), ``"singularity"`` (an orbit
level was damped) and ``"reach"`` again where a tip level was scaled below the RCM levels
(``rcm_first``: the camera's pointing leaves the tip no freedom toward the point); a stall where
none applies (a delayed loop ringing, say) is the loop's
dynamics, not the workspace, and is not held.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop.commands import OrbitCommand
from carote.validation import FloatArray

__all__ = ["REASONS", "ReachMonitor", "ReachState"]

#: Time the tip error must stall before the command counts as unreachable [s].
WINDOW_S = 0.5
#: Tip error below which a command is never called unreachable [m] (a tracking lag, not a
#: workspace boundary).
TOLERANCE_M = 0.02
#: Improvement of the best tip error that counts as progress over the window [m].
PROGRESS_M = 1e-3
#: Change of the command's angles [deg] or radius [m] that ends a hold.
RELEASE_DEG = 0.5
RELEASE_M = 5e-3
#: Periods over which a command alternating every other period counts as a limit cycle, and
#: how many of them must reverse a command's change (changes above a tenth of its limit).
ALTERNATION_PERIODS = 10
ALTERNATION_COUNT = 3
#: Distance to a position limit [rad] at which a saturated joint counts as held by it.
AT_LIMIT_RAD = 1e-3
#: The reasons :class:`ReachState` can give.
REASONS = ("reach", "obstacle", "joint-limit", "singularity")


@dataclass(frozen=True)
class ReachState:
    """The monitor's verdict in one period.

    Attributes:
        unreachable: Whether the controller holds the tip because the command is unreachable.
        reason: One of :data:`REASONS` while unreachable, ``""`` otherwise.
    """

    unreachable: bool = False
    reason: str = ""


class ReachMonitor:
    """Tip-error stall detection with hysteresis (see the module's docstring).

    Args:
        robot: The robot (its arm's position limits, for the ``"joint-limit"`` reason).
        command_names: Name of each command, to tell the arm joints among the saturated ones.
    """

    def __init__(self, robot: MobileManipulator, command_names: tuple[str, ...]) -> None:
        """Start with nothing seen."""
        self._lower = np.asarray(robot.position_lower[: robot.n_a], dtype=np.float64)
        self._upper = np.asarray(robot.position_upper[: robot.n_a], dtype=np.float64)
        self._arm = {name: i for i, name in enumerate(command_names[: robot.n_a])}
        self._threshold = 0.1 * np.asarray(robot.velocity_limit, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        """Forget the history and any hold."""
        self._errors: deque[float] = deque()
        self._command: OrbitCommand | None = None
        self._best = float("inf")
        self._held: OrbitCommand | None = None
        self._recent: deque[FloatArray] = deque(maxlen=3)
        self._alternations: deque[bool] = deque(maxlen=ALTERNATION_PERIODS)
        self.state = ReachState()

    @property
    def holding(self) -> bool:
        """Whether the tip is held (the command was found unreachable)."""
        return self._held is not None

    def watch(self, command: OrbitCommand) -> None:
        """Take this period's command: one that moved restarts the watch and ends a hold.

        The stall is only judged while the command stays within the release thresholds of the
        one the watch started with; a hold ends when the command leaves those of the held one.
        """
        anchor = self._held if self._held is not None else self._command
        if anchor is None or _moved(anchor, command):
            self._errors.clear()
            self._alternations.clear()
            self._best = float("inf")
            self._held = None
            self.state = ReachState()
            self._command = command

    def update(
        self,
        dt: float,
        tip_error_m: float,
        q: FloatArray,
        clamped: bool,
        levels: tuple[str, ...],
        saturated: tuple[str, ...],
        damping: tuple[float, ...],
        u: FloatArray,
        tip_scaled: bool = False,
    ) -> ReachState:
        """Take one period's outcome; returns the verdict for the next period.

        Args:
            dt: Control period [s].
            tip_error_m: The period's tip error [m].
            q: The configuration ``(n,)``.
            clamped: Whether the command was clamped into the orbit limits.
            levels: Names of the levels solved.
            saturated: Names of the commands held at a bound.
            damping: DLS damping of each orbit level.
            u: The period's command ``(n_u,)``.
            tip_scaled: Whether an orbit tip level (below the RCM levels) was scaled below 1.
        """
        if self._held is not None or not np.isfinite(tip_error_m):
            return self.state
        recent = self._recent
        recent.append(u)
        if len(recent) == 3:
            late, early = recent[2] - recent[1], recent[1] - recent[0]
            flips = (late * early < 0.0) & (
                np.minimum(np.abs(late), np.abs(early)) > self._threshold
            )
            self._alternations.append(bool(np.any(flips)))
        if tip_error_m >= TOLERANCE_M and sum(self._alternations) >= ALTERNATION_COUNT:
            return self._hold(q, clamped, levels, saturated, damping, tip_scaled)
        if tip_error_m < TOLERANCE_M:
            self._errors.clear()
            self._best = float("inf")
            return self.state
        errors = self._errors
        errors.append(tip_error_m)
        if len(errors) <= max(1, round(WINDOW_S / dt)):
            return self.state
        self._best = min(self._best, errors.popleft())  # the best before the window
        if min(errors) < self._best - PROGRESS_M:
            return self.state
        return self._hold(q, clamped, levels, saturated, damping, tip_scaled)

    def _hold(
        self,
        q: FloatArray,
        clamped: bool,
        levels: tuple[str, ...],
        saturated: tuple[str, ...],
        damping: tuple[float, ...],
        tip_scaled: bool,
    ) -> ReachState:
        reason = self._reason(q, clamped, levels, saturated, damping, tip_scaled)
        if not reason:  # a stall with no limit in sight is the loop's dynamics, not the workspace
            return self.state
        self._held = self._command
        self.state = ReachState(True, reason)
        return self.state

    def _reason(
        self,
        q: FloatArray,
        clamped: bool,
        levels: tuple[str, ...],
        saturated: tuple[str, ...],
        damping: tuple[float, ...],
        tip_scaled: bool,
    ) -> str:
        if clamped:
            return "reach"
        if "collision" in levels:
            return "obstacle"
        for name in saturated:
            i = self._arm.get(name)
            if i is not None and (
                q[i] - self._lower[i] < AT_LIMIT_RAD or self._upper[i] - q[i] < AT_LIMIT_RAD
            ):
                return "joint-limit"
        if any(d > 0.0 for d in damping):
            return "singularity"
        if tip_scaled:
            return "reach"
        return ""


def _moved(before: OrbitCommand, after: OrbitCommand) -> bool:
    """Whether the command moved by more than the release thresholds."""
    return (
        abs(after.longitude_deg - before.longitude_deg) > RELEASE_DEG
        or abs(after.latitude_deg - before.latitude_deg) > RELEASE_DEG
        or abs(after.radius_m - before.radius_m) > RELEASE_M
    )
