r"""From the page's raw inputs (held keys, gamepad axes and buttons) to orbit-command rates.

The page's input script (:mod:`carote.console.input_script`) sends what it sees, unmapped: the
``KeyboardEvent.code`` of every key held down, and the axes and buttons of the first gamepad in
the browser's *standard* layout. The mapping lives here, on the server, so that it is tested
without a browser.

Keys (held: the command changes at a constant rate; released: it stops):

=================  =====================================  =======================
key                command                                rate (default)
=================  =====================================  =======================
``D`` / ``A``      longitude + / -                        20 deg/s
``W`` / ``S``      latitude + (up) / - (down)             15 deg/s
``E`` / ``Q``      radius + (out) / - (in)                0.10 m/s
``Escape``         STOP                                   --
=================  =====================================  =======================

Gamepad (standard mapping; motion only while the left shoulder button, the gamepad's own
dead-man, is held):

=====================  ================================
input                  command
=====================  ================================
left stick x (axis 0)  longitude rate (right: +)
left stick y (axis 1)  latitude rate (up: +)
right stick y (axis 3) radius rate (up: in, -)
button 4 (LB)          dead-man: rates count only while held
button 1 (B)           STOP
=====================  ================================

Each axis passes a dead zone :math:`d` and is rescaled so that the rate starts from 0 at its
edge and reaches the full rate at full deflection:

.. math:: \tilde a = \operatorname{sign}(a)\,\frac{\max(0, |a| - d)}{1 - d},
          \qquad a \in [-1, 1]

Keys and gamepad add up; the sum is clamped to the full rates.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from carote.console.safety import OrbitRates
from carote.errors import CaroteError

__all__ = [
    "GAMEPAD_DEAD_MAN_BUTTON",
    "GAMEPAD_STOP_BUTTON",
    "KEY_BINDINGS",
    "STOP_KEY",
    "PageInput",
    "PageInputError",
    "RateSettings",
    "apply_dead_zone",
    "parse_page_input",
    "rates_from_gamepad",
    "rates_from_keys",
    "rates_of",
]

#: ``{KeyboardEvent.code: (command, sign)}``; the command is ``"longitude"``, ``"latitude"``
#: or ``"radius"``.
KEY_BINDINGS: Mapping[str, tuple[str, float]] = {
    "KeyD": ("longitude", 1.0),
    "KeyA": ("longitude", -1.0),
    "KeyW": ("latitude", 1.0),
    "KeyS": ("latitude", -1.0),
    "KeyE": ("radius", 1.0),
    "KeyQ": ("radius", -1.0),
}

#: The key that presses STOP.
STOP_KEY = "Escape"

#: ``(command, axis index, sign)`` of the gamepad's sticks (standard mapping; stick y is + down).
GAMEPAD_AXES: tuple[tuple[str, int, float], ...] = (
    ("longitude", 0, 1.0),
    ("latitude", 1, -1.0),
    ("radius", 3, 1.0),
)

#: Button held for gamepad motion (LB in the standard mapping).
GAMEPAD_DEAD_MAN_BUTTON = 4

#: Button that presses STOP (B in the standard mapping).
GAMEPAD_STOP_BUTTON = 1

#: Most keys, axes and buttons one message may carry (larger messages are refused).
MAX_ITEMS = 64


class PageInputError(CaroteError):
    """A message of the page's input script that is not what the script sends."""


@dataclass(frozen=True)
class RateSettings:
    """Full rates of the keys and of a fully deflected stick, and the sticks' dead zone.

    Attributes:
        longitude_deg_s: Longitude rate [deg/s].
        latitude_deg_s: Latitude rate [deg/s].
        radius_m_s: Radius rate [m/s].
        dead_zone: Stick deflection ignored about the centre, in [0, 1).
    """

    longitude_deg_s: float = 20.0
    latitude_deg_s: float = 15.0
    radius_m_s: float = 0.10
    dead_zone: float = 0.15

    def __post_init__(self) -> None:
        """Check the rates are positive and finite and the dead zone in [0, 1)."""
        for name in ("longitude_deg_s", "latitude_deg_s", "radius_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise CaroteError(f"RateSettings.{name} must be positive and finite, got {value}")
        if not 0.0 <= self.dead_zone < 1.0:
            raise CaroteError(f"RateSettings.dead_zone must be in [0, 1), got {self.dead_zone}")

    def full(self, command: str) -> float:
        """The full rate of ``command`` (``"longitude"``, ``"latitude"`` or ``"radius"``)."""
        return float(
            {
                "longitude": self.longitude_deg_s,
                "latitude": self.latitude_deg_s,
                "radius": self.radius_m_s,
            }[command]
        )


@dataclass(frozen=True)
class PageInput:
    """One message of the page's input script.

    Attributes:
        visible: Whether the page is visible (Page Visibility API).
        keys: ``KeyboardEvent.code`` of each key held down.
        axes: The first gamepad's axes in [-1, 1] (empty: no gamepad).
        buttons: Whether each of its buttons is pressed.
    """

    visible: bool
    keys: frozenset[str] = frozenset()
    axes: tuple[float, ...] = ()
    buttons: tuple[bool, ...] = ()

    @property
    def stop(self) -> bool:
        """Whether the message presses STOP (the Escape key or the gamepad's B button)."""
        return STOP_KEY in self.keys or _pressed(self.buttons, GAMEPAD_STOP_BUTTON)


def _pressed(buttons: Sequence[bool], index: int) -> bool:
    return len(buttons) > index and bool(buttons[index])


def apply_dead_zone(value: float, dead_zone: float) -> float:
    """A stick axis after the dead zone, rescaled to [-1, 1] (the module's equation).

    Args:
        value: Axis deflection (clipped into [-1, 1]; NaN counts as 0).
        dead_zone: Deflection ignored about the centre, in [0, 1).

    Returns:
        The rescaled deflection; 0 inside the dead zone.
    """
    if not math.isfinite(value):
        return 0.0
    a = min(1.0, max(-1.0, value))
    excess = abs(a) - dead_zone
    if excess <= 0.0:
        return 0.0
    return math.copysign(excess / (1.0 - dead_zone), a)


def rates_from_keys(keys: frozenset[str], settings: RateSettings) -> OrbitRates:
    """The rates of the held keys (:data:`KEY_BINDINGS`; opposite keys cancel)."""
    totals = {"longitude": 0.0, "latitude": 0.0, "radius": 0.0}
    for key in keys:
        binding = KEY_BINDINGS.get(key)
        if binding is not None:
            command, sign = binding
            totals[command] += sign * settings.full(command)
    return OrbitRates(totals["longitude"], totals["latitude"], totals["radius"])


def rates_from_gamepad(
    axes: Sequence[float], buttons: Sequence[bool], settings: RateSettings
) -> OrbitRates:
    """The rates of the gamepad's sticks (zero unless the dead-man button is held)."""
    if not _pressed(buttons, GAMEPAD_DEAD_MAN_BUTTON) or _pressed(buttons, GAMEPAD_STOP_BUTTON):
        return OrbitRates()
    totals = {"longitude": 0.0, "latitude": 0.0, "radius": 0.0}
    for command, index, sign in GAMEPAD_AXES:
        if index < len(axes):
            deflection = apply_dead_zone(float(axes[index]), settings.dead_zone)
            totals[command] = sign * deflection * settings.full(command)
    return OrbitRates(totals["longitude"], totals["latitude"], totals["radius"])


def rates_of(page_input: PageInput, settings: RateSettings) -> OrbitRates:
    """Keys plus gamepad, each clamped to its full rate; zero when hidden or STOP is pressed."""
    if not page_input.visible or page_input.stop:
        return OrbitRates()
    keys = rates_from_keys(page_input.keys, settings)
    pad = rates_from_gamepad(page_input.axes, page_input.buttons, settings)

    def clamp(value: float, command: str) -> float:
        full = settings.full(command)
        return min(full, max(-full, value))

    return OrbitRates(
        clamp(keys.longitude_deg_s + pad.longitude_deg_s, "longitude"),
        clamp(keys.latitude_deg_s + pad.latitude_deg_s, "latitude"),
        clamp(keys.radius_m_s + pad.radius_m_s, "radius"),
    )


def parse_page_input(message: object) -> PageInput:
    """Check a decoded JSON message of the input script and build its :class:`PageInput`.

    The script sends ``{"visible": bool, "keys": [str], "axes": [number], "buttons": [bool]}``.

    Raises:
        PageInputError: A missing or mistyped field, or more than :data:`MAX_ITEMS` items.
    """
    if not isinstance(message, dict):
        raise PageInputError(f"input message must be a JSON object, got {type(message).__name__}")
    visible = message.get("visible")
    if not isinstance(visible, bool):
        raise PageInputError(f"input message: 'visible' must be true or false, got {visible!r}")
    keys = message.get("keys", [])
    axes = message.get("axes", [])
    buttons = message.get("buttons", [])
    for name, values in (("keys", keys), ("axes", axes), ("buttons", buttons)):
        if not isinstance(values, list) or len(values) > MAX_ITEMS:
            raise PageInputError(
                f"input message: {name!r} must be a list of at most {MAX_ITEMS} items"
            )
    if not all(isinstance(k, str) for k in keys):
        raise PageInputError("input message: 'keys' must hold KeyboardEvent.code strings")
    if not all(isinstance(a, int | float) and not isinstance(a, bool) for a in axes):
        raise PageInputError("input message: 'axes' must hold numbers in [-1, 1]")
    if not all(isinstance(b, bool) for b in buttons):
        raise PageInputError("input message: 'buttons' must hold true or false")
    return PageInput(visible, frozenset(keys), tuple(float(a) for a in axes), tuple(buttons))
