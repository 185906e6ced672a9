"""The operator's command as the console's control loop may use it: the safety gate.

Every input from the page (sliders, rate keys, the gamepad, the enable switch, STOP) goes
through :class:`CommandGate`, which the 100 Hz loop asks once per period for a
:class:`GateDecision`. The rules:

- **No motion unless enabled.** The dead-man enable must be held; releasing it stops the robot.
- **STOP** latches: the robot stops, the rates are zeroed and the enable is dropped; motion
  needs the enable again (a fresh press), so a stuck key cannot restart the robot.
- **Stale input zeroes the command.** Without any input for ``command_timeout_s`` (the page's
  input script sends its state about 20 times a second while the page is visible) the rates
  are zeroed and the robot stops: a closed, hidden or frozen page stops the robot within the
  timeout. A page that says it was hidden (Page Visibility API) or that disconnects drops the
  enable at once (:meth:`CommandGate.connection_lost`).
- **Validation.** Malformed values (NaN, a radius <= 0, |latitude| >= 90 deg) are refused and
  the previous command kept; values outside :class:`carote.teleop.OrbitLimits` are clamped
  (:meth:`carote.teleop.OrbitCommand.validated`); the decision says which (the page shows it).

Zeroing an orbit command means holding the robot still (``u = 0``), not driving it to
longitude 0: the command itself is an absolute position on the sphere (eq. 3.6).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

from carote.errors import CaroteError
from carote.teleop import CommandError, OrbitCommand, OrbitLimits

__all__ = ["CommandGate", "GateDecision", "OrbitRates"]


@dataclass(frozen=True)
class OrbitRates:
    """Rates of the orbit command (keys and gamepad axes, after the dead zone).

    Attributes:
        longitude_deg_s: Longitude rate [deg/s].
        latitude_deg_s: Latitude rate [deg/s].
        radius_m_s: Radius rate [m/s].
    """

    longitude_deg_s: float = 0.0
    latitude_deg_s: float = 0.0
    radius_m_s: float = 0.0

    def is_zero(self) -> bool:
        """Whether every rate is 0."""
        return self.longitude_deg_s == 0.0 and self.latitude_deg_s == 0.0 and self.radius_m_s == 0.0


@dataclass(frozen=True)
class GateDecision:
    """What the loop may do this period.

    Attributes:
        command: The (validated, clamped) orbit command.
        moving: Whether the robot may move; ``False``: the loop applies ``u = 0``.
        reason: Why it may not move ("" when it may): ``"not enabled"``, ``"STOP"`` or
            ``"stale command"``.
        clamped: Whether the last input was clamped into the limits.
        refused: The last refused input's problem ("" if none since the last accepted one).
        input_age_s: Time since the last input [s].
        notice: Why the enable was last dropped by the console itself (``"page hidden"``,
            ``"page lost"``; "" once the operator enables again).
    """

    command: OrbitCommand
    moving: bool
    reason: str
    clamped: bool
    refused: str
    input_age_s: float
    notice: str = ""


class CommandGate:
    """Thread-safe holder of the operator's command, enable, STOP and input times.

    Page callbacks (a thread pool) call the ``set_*``/``press_*`` methods with the wall-clock
    time ``now_s`` [s] of the input; the loop calls :meth:`decide` once per period.
    """

    def __init__(
        self,
        initial: OrbitCommand,
        limits: OrbitLimits,
        command_timeout_s: float,
        now_s: float = 0.0,
    ) -> None:
        """Start disabled, at ``initial`` (clamped), with no rates.

        Args:
            initial: The command to start from.
            limits: Bounds of the command.
            command_timeout_s: Longest time without input before the command is zeroed [s].
            now_s: Wall-clock time of the start [s].

        Raises:
            CaroteError: ``command_timeout_s`` is not positive and finite.
        """
        if not (math.isfinite(command_timeout_s) and command_timeout_s > 0.0):
            raise CaroteError(
                f"command_timeout_s must be positive and finite [s], got {command_timeout_s}"
            )
        self._lock = threading.Lock()
        self._limits = limits
        self.timeout_s = float(command_timeout_s)
        self._command, self._clamped = initial.validated(limits, clamp=True)
        self._rates = OrbitRates()
        self._enabled = False
        self._stopped = False
        self._refused = ""
        self._notice = ""
        self._last_input_s = now_s

    # ------------------------------------------------------------------------------ inputs
    def set_command(self, command: OrbitCommand, now_s: float) -> None:
        """An absolute command (the sliders): validated, clamped into the limits."""
        with self._lock:
            self._last_input_s = now_s
            self._accept(command)

    def _accept(self, command: OrbitCommand) -> None:
        try:
            self._command, self._clamped = command.validated(self._limits, clamp=True)
        except CommandError as exc:  # NaN, radius <= 0, |latitude| >= 90 deg: kept as it was
            self._refused = str(exc)
            return
        self._refused = ""

    def set_rates(self, rates: OrbitRates, now_s: float) -> None:
        """Rates from keys or the gamepad (refused when not finite)."""
        with self._lock:
            self._last_input_s = now_s
            values = (rates.longitude_deg_s, rates.latitude_deg_s, rates.radius_m_s)
            if not all(math.isfinite(v) for v in values):
                self._refused = f"non-finite rates {values} refused"
                self._rates = OrbitRates()
                return
            self._rates = rates

    def refuse(self, problem: str) -> None:
        """A malformed input: zero the rates and show ``problem`` on the page."""
        with self._lock:
            self._refused = problem
            self._rates = OrbitRates()

    def set_enabled(self, enabled: bool, now_s: float) -> None:
        """The dead-man enable; pressing it also clears a latched STOP."""
        with self._lock:
            self._last_input_s = now_s
            self._enabled = bool(enabled)
            if enabled:
                self._stopped = False
                self._notice = ""
            else:
                self._rates = OrbitRates()

    def heartbeat(self, now_s: float) -> None:
        """The page is alive and visible (keeps the command from going stale)."""
        with self._lock:
            self._last_input_s = now_s

    def press_stop(self) -> None:
        """STOP: latch a stop, zero the rates and drop the enable."""
        with self._lock:
            self._stopped = True
            self._enabled = False
            self._rates = OrbitRates()

    def connection_lost(self, notice: str = "page lost") -> None:
        """The page closed or was hidden: drop the enable and zero the rates.

        Args:
            notice: What happened (shown on the page until the next enable).
        """
        with self._lock:
            if self._enabled:
                self._notice = notice
            self._enabled = False
            self._rates = OrbitRates()

    # ------------------------------------------------------------------------------ output
    def decide(self, now_s: float, dt_s: float) -> GateDecision:
        """The command for the period starting at ``now_s``, advanced by the rates over ``dt_s``.

        Args:
            now_s: Wall-clock time [s].
            dt_s: Control period [s].

        Returns:
            The decision; a stale input zeroes the rates (and stops the robot).
        """
        with self._lock:
            age = max(0.0, now_s - self._last_input_s)
            reason = ""
            if self._stopped:
                reason = "STOP"
            elif not self._enabled:
                reason = "not enabled"
            elif age > self.timeout_s:
                reason = "stale command"
            if reason:
                self._rates = OrbitRates()
            elif not self._rates.is_zero():
                c, r = self._command, self._rates
                self._accept(
                    OrbitCommand(
                        c.longitude_deg + r.longitude_deg_s * dt_s,
                        c.latitude_deg + r.latitude_deg_s * dt_s,
                        c.radius_m + r.radius_m_s * dt_s,
                    )
                )
            return GateDecision(
                self._command,
                not reason,
                reason,
                self._clamped,
                self._refused,
                age,
                self._notice,
            )

    @property
    def rates(self) -> OrbitRates:
        """The current rates."""
        with self._lock:
            return self._rates
