r"""Operator-side delay compensation: the robot's state predicted over the round trip.

When the controller runs next to the operator, the state it receives is ``d_up`` old and the
command it computes acts ``d_down`` later. Controlling the stale state closes the loop around a
round-trip delay, which turns a stable proportional law into an oscillation once the gain times
the round trip nears one (thesis section 3.3). Like a Smith predictor, :class:`DelayPredictor`
replaces the stale state by the state the robot will be in when the new command arrives: the
received configuration ``q(t_s)`` (stamped at ``t_s`` by the robot) integrated forward, with the
robot's own kinematics (:meth:`carote.robots.MobileManipulator.integrate`, exact for the base),
through every command the operator sent that has not yet acted on ``q(t_s)`` or will act before
the new one:

.. math:: \hat q = q(t_s) \oplus \sum_{t_k \ge t_s - \hat d_{down}} u_k\,T

with ``T`` the control period and ``t_k`` the send times. The downlink delay is not observable
from one message; unless it is given, it is taken equal to the uplink delay just measured,
``t - t_s`` (a symmetric link); with the robot's command playout
(:mod:`carote.teleop.command_playout`) it is known exactly. The robot-side guard stops a joint
at its position limit whatever it was sent; ``clamp_to_limits`` holds each predicted arm joint
within its limits after every command, as the guard would. It is off by default: on the
operator-side runs of batteries 2026 and 7 (first 40 each, with the command playout) it
changed the median chatter by less than 0.01 and left more joint-limit steps on the plant (78
against 55 and 275 against 231 without it), since the guard brakes a joint before its limit,
not at it. The prediction
ignores the servo lag, the robot-side clip and lost commands, so its error grows with them; it
is exact for a kinematic plant on a lossless link of known delay.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.robots.bases import FixedBase, HolonomicBase, MobileBase, UnicycleBase
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop._robust_additions_kernel import (
    BASE_FIXED,
    BASE_HOLONOMIC,
    BASE_OTHER,
    BASE_UNICYCLE,
    STEP_COLUMNS,
    robust_kernels,
)
from carote.validation import FloatArray

__all__ = ["DelayPredictor", "Prediction"]


@dataclass(frozen=True)
class Prediction:
    """A predicted configuration and what went into it.

    Attributes:
        q: Predicted configuration ``(n,)`` [rad, m].
        horizon_s: Time the received state was carried forward [s].
        commands_used: Number of sent commands integrated.
        state_age_s: Age of the received state (``t - t_s``) [s].
    """

    q: FloatArray
    horizon_s: float
    commands_used: int
    state_age_s: float


#: Commands the history holds before it first grows (it doubles when full of live commands).
_INITIAL_CAPACITY = 256


def _base_kind(base: MobileBase) -> int:
    """Which base the compiled prediction integrates (exact types: a subclass may differ)."""
    kinds = {FixedBase: BASE_FIXED, HolonomicBase: BASE_HOLONOMIC, UnicycleBase: BASE_UNICYCLE}
    return kinds.get(type(base), BASE_OTHER)


def _float_vector(value: npt.ArrayLike, size: int) -> bool:
    """Whether ``value`` is already a float64 vector of length ``size`` (finiteness aside)."""
    return isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == (size,)


@dataclass
class DelayPredictor:
    """Forward integration of the delayed state through the commands sent since.

    The history is kept in arrays (send times, commands, and each command's base step in the
    base frame, computed once when it is recorded), whose live entries are
    ``front <= k < end``: recording appends at ``end`` and forgets from ``front``, and the
    prediction is one compiled loop over them (:mod:`carote.teleop._robust_additions_kernel`),
    with the arithmetic of :meth:`carote.robots.MobileManipulator.integrate`, bit for bit.

    Attributes:
        robot: The robot whose kinematics integrate the commands.
        control_dt: Control period ``T``: each sent command is held that long [s].
        downlink_delay_s: Known delay of the command link [s]; ``None``: taken equal to the
            measured age of each received state.
        history_s: Commands older than this are forgotten [s].
        clamp_to_limits: Hold each predicted arm joint within its position limits after
            every command (``False``, the default: sum the commands).
    """

    robot: MobileManipulator
    control_dt: float
    downlink_delay_s: float | None = None
    history_s: float = 2.0
    clamp_to_limits: bool = False
    _times: FloatArray = field(init=False, repr=False)
    _commands: FloatArray = field(init=False, repr=False)
    _steps: FloatArray = field(init=False, repr=False)
    _front: int = field(init=False, repr=False, default=0)
    _end: int = field(init=False, repr=False, default=0)
    _base_kind: int = field(init=False, repr=False, default=BASE_OTHER)
    _arm_lower: FloatArray = field(init=False, repr=False)
    _arm_upper: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the periods and empty the history.

        Raises:
            InputError: A non-positive period or history, or a negative delay.
        """
        check.scalar("control_dt", self.control_dt, minimum=0.0, strict=True)
        check.scalar("history_s", self.history_s, minimum=0.0, strict=True)
        if self.downlink_delay_s is not None:
            check.scalar("downlink_delay_s", self.downlink_delay_s, minimum=0.0)
        self._times = np.zeros(_INITIAL_CAPACITY)
        self._commands = np.zeros((_INITIAL_CAPACITY, self.robot.n_u))
        self._steps = np.zeros((_INITIAL_CAPACITY, STEP_COLUMNS))
        self._base_kind = _base_kind(self.robot.base)
        n_a = self.robot.n_a
        self._arm_lower = np.ascontiguousarray(self.robot.position_lower[:n_a], dtype=np.float64)
        self._arm_upper = np.ascontiguousarray(self.robot.position_upper[:n_a], dtype=np.float64)

    def record(self, time_s: float, u: npt.ArrayLike) -> None:
        """Remember the command ``u`` ``(n_u,)`` sent at ``time_s`` [s]."""
        robot = self.robot
        command = u if _float_vector(u, robot.n_u) else robot.check_command(u)
        if self._end == self._times.shape[0]:
            self._make_room()
        front = robust_kernels()["_record"](
            self._times,
            self._commands,
            self._steps,
            self._front,
            self._end,
            float(time_s),
            float(time_s - self.history_s),
            command,
            float(self.control_dt),
            robot.n_a,
            self._base_kind,
        )
        if front < 0:  # not finite: the check names the entries
            robot.check_command(u)
            raise AssertionError("unreachable: the kernel found a non-finite command")
        self._front, self._end = front, self._end + 1

    def _make_room(self) -> None:
        """Move the live entries to the front of the arrays, doubling them if half full or more."""
        live = slice(self._front, self._end)
        count = self._end - self._front
        capacity = self._times.shape[0] * (2 if 2 * count >= self._times.shape[0] else 1)
        times = np.zeros(capacity)
        commands = np.zeros((capacity, self._commands.shape[1]))
        steps = np.zeros((capacity, STEP_COLUMNS))
        times[:count] = self._times[live]
        commands[:count] = self._commands[live]
        steps[:count] = self._steps[live]
        self._times, self._commands, self._steps = times, commands, steps
        self._front, self._end = 0, count

    def predict(self, time_s: float, stamp_s: float, q: npt.ArrayLike) -> Prediction:
        """The configuration the robot will have when a command sent at ``time_s`` arrives.

        Args:
            time_s: Now, on the operator's clock [s].
            stamp_s: Time the robot measured ``q`` [s] (the message's stamp; same clock).
            q: The received configuration ``(n,)``.

        Returns:
            The prediction (``q`` itself when no command is pending).
        """
        robot = self.robot
        configuration = q if _float_vector(q, robot.n) else robot.check_configuration(q)
        age = max(float(time_s) - float(stamp_s), 0.0)
        downlink = age if self.downlink_delay_s is None else self.downlink_delay_s
        start = float(float(stamp_s) - downlink - 1e-9)
        predicted = np.empty(robot.n)
        used = robust_kernels()["_predict"](
            configuration,
            self._times,
            self._commands,
            self._steps,
            self._front,
            self._end,
            start,
            float(self.control_dt),
            robot.n_a,
            self._base_kind,
            predicted,
            self._arm_lower,
            self._arm_upper,
            self.clamp_to_limits,
        )
        if used < 0:  # not finite: the check names the entries
            robot.check_configuration(q)
            raise AssertionError("unreachable: the kernel found a non-finite configuration")
        if used and self._base_kind == BASE_OTHER:
            # A base the kernel does not know: its own integrate, one held command after another.
            base = predicted[robot.n_a :].copy()
            live = slice(self._front, self._end)
            for sent, command in zip(self._times[live], self._commands[live], strict=True):
                if sent >= start:
                    base = robot.base.integrate(base, command[robot.n_a :], self.control_dt)
            predicted[robot.n_a :] = base
        return Prediction(predicted, used * self.control_dt, used, age)
