"""The console's status line: whether the robot moves, and every reason it does not move as asked.

One markdown line, built from the loop's :class:`~carote.console.loop.LoopSnapshot` only (a pure
function, tested without a page). In order: time; *moving* or *held* and why (not enabled, STOP,
stale command, replay) with what dropped the enable (page hidden, page lost); the command; a
clamped or refused input; an unreachable command (the controller's ``unreachable`` diagnostic,
where the controller has one); limit clips (commands held at a bound, the robot-side guard);
a controller stop; contact alarms; the loop's period; the camera; the page's input link.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from carote.console.loop import LoopSnapshot
    from carote.console.timing import PeriodStats

__all__ = ["StatusContext", "status_line", "unreachable_text"]


@dataclass(frozen=True)
class StatusContext:
    """What the status line shows besides the snapshot.

    Attributes:
        period: The loop's period statistics (``None``: not shown).
        camera_error: Why the camera does not run ("" while it does).
        input_links: Open connections of the page's input script (``None``: not shown).
        contact: The contact monitor's state ("" when there is none to show).
    """

    period: PeriodStats | None = None
    camera_error: str = ""
    input_links: int | None = None
    contact: str = ""


def unreachable_text(diagnostics: object) -> str:
    """What the controller's ``unreachable`` diagnostic says ("" if it has none, or it is off).

    ``carote.teleop.OrbitDiagnostics`` may carry an ``unreachable`` field (a flag, or a text
    saying why); the console reads it by name so that it works with and without it.
    """
    value = getattr(diagnostics, "unreachable", None)
    if value is None or value is False or value == "":
        return ""
    if value is True:
        return "command unreachable"
    return f"command unreachable: {value}"


def status_line(snapshot: LoopSnapshot, context: StatusContext) -> str:
    """The status line of ``snapshot`` (markdown, parts separated by `` · ``)."""
    decision = snapshot.decision
    c = decision.command
    held = decision.reason + (f" ({decision.notice})" if decision.notice else "")
    parts = [
        f"t = {snapshot.time_s:.2f} s",
        "**moving**" if decision.moving else f"**held: {held}**",
        f"command ({c.longitude_deg:.1f} deg, {c.latitude_deg:.1f} deg, {c.radius_m:.3f} m)",
    ]
    if decision.clamped:
        parts.append("**command clamped into the limits**")
    if decision.refused:
        parts.append(f"**refused:** {decision.refused}")
    d = snapshot.diagnostics
    if d is not None:
        unreachable = unreachable_text(d)
        if unreachable:
            parts.append(f"**{unreachable}**")
        if d.saturated:
            parts.append(f"limit clips: {', '.join(d.saturated)}")
        if d.stopped:
            parts.append("controller stopped (stale command or lost target)")
        if d.target_lost:
            parts.append("target lost")
    if snapshot.clipped:
        parts.append("robot-side guard clipped the command")
    if context.contact:
        parts.append(context.contact)
    period = context.period
    if period is not None and period.count:
        parts.append(f"period p99 {period.p99_s * 1e3:.1f} ms")
    if context.camera_error:
        parts.append(context.camera_error)
    if context.input_links is not None and context.input_links <= 0:
        parts.append("**no input link from the page (keys, gamepad, heartbeat)**")
    return " · ".join(parts)
