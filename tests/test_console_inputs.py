"""The console's keyboard and gamepad input: mapping, dead zone, and the bridge's safety rules.

The mapping is checked as mathematics (the dead zone is continuous, odd, zero inside and full at
the end); the bridge is driven with the messages the page's script sends, directly and over a
real websocket, and the gate's decision is looked at after each.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carote.console.input_bridge import InputBridge
from carote.console.input_mapping import (
    GAMEPAD_DEAD_MAN_BUTTON,
    GAMEPAD_STOP_BUTTON,
    KEY_BINDINGS,
    PageInput,
    PageInputError,
    RateSettings,
    apply_dead_zone,
    parse_page_input,
    rates_from_gamepad,
    rates_from_keys,
    rates_of,
)
from carote.console.input_script import input_frame_html
from carote.console.safety import CommandGate, OrbitRates
from carote.errors import CaroteError
from carote.teleop import OrbitCommand, OrbitLimits

SETTINGS = RateSettings()
DT = 0.01


def _buttons(*pressed: int) -> tuple[bool, ...]:
    return tuple(k in pressed for k in range(17))


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(0.0, 0.9))
def test_dead_zone_is_odd_zero_inside_and_monotone(a: float, dead_zone: float) -> None:
    out = apply_dead_zone(a, dead_zone)
    assert apply_dead_zone(-a, dead_zone) == -out
    assert -1.0 <= out <= 1.0
    if abs(a) <= dead_zone:
        assert out == 0.0
    else:
        assert out == pytest.approx(math.copysign((abs(a) - dead_zone) / (1 - dead_zone), a))
        assert apply_dead_zone(a * 1.01 if abs(a) < 0.99 else a, dead_zone) * out >= out * out


def test_dead_zone_ends_and_bad_values() -> None:
    assert apply_dead_zone(1.0, 0.15) == 1.0
    assert apply_dead_zone(-1.0, 0.15) == -1.0
    assert apply_dead_zone(0.15, 0.15) == 0.0
    assert apply_dead_zone(0.15 + 1e-9, 0.15) == pytest.approx(0.0, abs=1e-8)  # continuous
    assert apply_dead_zone(3.0, 0.15) == 1.0  # clipped
    assert apply_dead_zone(math.nan, 0.15) == 0.0


def test_each_key_drives_its_command_and_opposite_keys_cancel() -> None:
    for code, (command, sign) in KEY_BINDINGS.items():
        rates = rates_from_keys(frozenset({code}), SETTINGS)
        values = {
            "longitude": rates.longitude_deg_s,
            "latitude": rates.latitude_deg_s,
            "radius": rates.radius_m_s,
        }
        assert values.pop(command) == sign * SETTINGS.full(command)
        assert set(values.values()) == {0.0}
    assert rates_from_keys(frozenset({"KeyA", "KeyD"}), SETTINGS).is_zero()
    assert rates_from_keys(frozenset({"KeyZ", "Tab"}), SETTINGS).is_zero()


def test_gamepad_moves_only_with_its_dead_man_and_maps_the_sticks() -> None:
    axes = (0.5, -1.0, 0.0, 0.1)  # right a bit, fully up, radius stick inside the dead zone
    assert rates_from_gamepad(axes, _buttons(), SETTINGS).is_zero()
    rates = rates_from_gamepad(axes, _buttons(GAMEPAD_DEAD_MAN_BUTTON), SETTINGS)
    d = SETTINGS.dead_zone
    assert rates.longitude_deg_s == pytest.approx((0.5 - d) / (1 - d) * SETTINGS.longitude_deg_s)
    assert rates.latitude_deg_s == pytest.approx(SETTINGS.latitude_deg_s)  # stick up: +
    assert rates.radius_m_s == 0.0
    pushed_up = rates_from_gamepad((0, 0, 0, -1.0), _buttons(GAMEPAD_DEAD_MAN_BUTTON), SETTINGS)
    assert pushed_up.radius_m_s == -SETTINGS.radius_m_s  # right stick up: in
    assert rates_from_gamepad((0.3,), _buttons(GAMEPAD_DEAD_MAN_BUTTON), SETTINGS).radius_m_s == 0


def test_keys_and_gamepad_add_up_to_at_most_the_full_rate() -> None:
    both = PageInput(True, frozenset({"KeyD"}), (1.0, 0, 0, 0), _buttons(GAMEPAD_DEAD_MAN_BUTTON))
    assert rates_of(both, SETTINGS).longitude_deg_s == SETTINGS.longitude_deg_s
    hidden = PageInput(False, frozenset({"KeyD"}))
    assert rates_of(hidden, SETTINGS).is_zero()
    stop = PageInput(True, frozenset({"KeyD", "Escape"}))
    assert stop.stop
    assert rates_of(stop, SETTINGS).is_zero()
    assert PageInput(True, buttons=_buttons(GAMEPAD_STOP_BUTTON)).stop


@pytest.mark.parametrize(
    ("message", "match"),
    [
        ([], "JSON object"),
        ({"keys": []}, "visible"),
        ({"visible": 1}, "visible"),
        ({"visible": True, "keys": "KeyD"}, "keys"),
        ({"visible": True, "keys": [3]}, "keys"),
        ({"visible": True, "axes": ["x"]}, "axes"),
        ({"visible": True, "axes": [True]}, "axes"),
        ({"visible": True, "buttons": [1]}, "buttons"),
        ({"visible": True, "keys": ["KeyA"] * 65}, "at most"),
    ],
)
def test_malformed_messages_are_refused(message: object, match: str) -> None:
    with pytest.raises(PageInputError, match=match):
        parse_page_input(message)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(CaroteError, match="dead_zone"):
        RateSettings(dead_zone=1.0)
    with pytest.raises(CaroteError, match="radius_m_s"):
        RateSettings(radius_m_s=-0.1)


class Clock:
    now = 0.0

    def __call__(self) -> float:
        return self.now


Bridge = tuple[InputBridge, CommandGate, Clock, list[str]]


@pytest.fixture
def bridge() -> Iterator[Bridge]:
    clock = Clock()
    gate = CommandGate(OrbitCommand(180.0, 0.0, 0.5), OrbitLimits(), 0.5, 0.0)
    released: list[str] = []
    server = InputBridge(lambda: gate, clock, on_release=released.append)
    yield server, gate, clock, released
    server.close()


def _send(bridge: InputBridge, **fields: object) -> None:
    bridge.handle(json.dumps({"visible": True, **fields}))


def test_held_key_changes_the_command_at_its_rate_and_release_stops(bridge: Bridge) -> None:
    server, gate, clock, _ = bridge
    gate.set_enabled(True, 0.0)
    _send(server, keys=["KeyD"])
    start = gate.decide(0.0, 0.0).command.longitude_deg
    for k in range(1, 11):  # 10 periods held
        clock.now = k * DT
        decision = gate.decide(clock.now, DT)
    assert decision.moving
    moved = (decision.command.longitude_deg - start) % 360.0
    assert moved == pytest.approx(10 * DT * SETTINGS.longitude_deg_s)
    _send(server, keys=[])  # released
    held = gate.decide(clock.now, DT).command
    assert gate.decide(clock.now, DT).command == held  # no more change


def test_hidden_page_drops_the_enable_and_is_no_heartbeat(bridge: Bridge) -> None:
    server, gate, clock, released = bridge
    gate.set_enabled(True, 0.0)
    _send(server, keys=["KeyW"])
    assert gate.decide(0.0, DT).moving
    clock.now = 0.1
    server.handle(json.dumps({"visible": False, "keys": ["KeyW"]}))
    decision = gate.decide(0.1, DT)
    assert (decision.moving, decision.reason, decision.notice) == (
        False,
        "not enabled",
        "page hidden",
    )
    assert gate.rates.is_zero()
    assert released == ["page hidden"]
    clock.now = 0.2
    gate.set_enabled(True, 0.2)
    clock.now = 1.0  # hidden messages keep coming, but they are no heartbeat
    server.handle(json.dumps({"visible": False}))
    assert gate.decide(1.0, DT).reason == "not enabled"


def test_escape_and_gamepad_b_press_stop(bridge: Bridge) -> None:
    server, gate, _, released = bridge
    gate.set_enabled(True, 0.0)
    _send(server, keys=["Escape"])
    assert gate.decide(0.0, DT).reason == "STOP"
    gate.set_enabled(True, 0.0)
    _send(server, buttons=list(_buttons(GAMEPAD_DEAD_MAN_BUTTON, GAMEPAD_STOP_BUTTON)))
    assert gate.decide(0.0, DT).reason == "STOP"
    assert released == ["STOP", "STOP"]


def test_malformed_message_zeroes_the_rates_and_is_shown(bridge: Bridge) -> None:
    server, gate, _, _ = bridge
    gate.set_enabled(True, 0.0)
    _send(server, keys=["KeyD"])
    server.handle("{not json")
    assert gate.rates.is_zero()
    assert "refused" in gate.decide(0.0, DT).refused
    server.handle(json.dumps({"visible": "yes"}))
    assert "visible" in gate.decide(0.0, DT).refused


def test_over_a_websocket_and_closing_it_drops_the_enable(bridge: Bridge) -> None:
    from websockets.sync.client import connect

    server, gate, _, released = bridge
    with connect(f"ws://127.0.0.1:{server.port}") as socket:
        gate.set_enabled(True, 0.0)
        socket.send(json.dumps({"visible": True, "keys": ["KeyE"]}))
        deadline = time.monotonic() + 5.0
        while server.messages < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert gate.rates == OrbitRates(radius_m_s=SETTINGS.radius_m_s)
        assert server.connections == 1
    deadline = time.monotonic() + 5.0
    while not released and time.monotonic() < deadline:
        time.sleep(0.01)
    assert released == ["page lost"]
    decision = gate.decide(0.0, DT)
    assert (decision.reason, decision.notice) == ("not enabled", "page lost")


def test_the_frame_carries_the_port_and_asks_for_the_gamepad() -> None:
    frame = input_frame_html(45678)
    assert 'allow="gamepad"' in frame
    assert "45678" in frame
    assert "<script>" not in frame  # escaped inside srcdoc, run by the frame only


def test_only_the_console_page_may_connect_from_a_browser() -> None:
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    gate = CommandGate(OrbitCommand(180.0, 0.0, 0.5), OrbitLimits(), 0.5, 0.0)
    server = InputBridge(lambda: gate, Clock(), page_port=8765)
    try:
        with pytest.raises(InvalidStatus):
            connect(f"ws://127.0.0.1:{server.port}", origin="http://evil.example:9999")
        assert server.opened == 0
        with connect(f"ws://127.0.0.1:{server.port}", origin="http://127.0.0.1:8765"):
            pass
        # The server's handler counts the connection on its own thread, after the handshake
        # the client has already seen: wait for it (a loaded machine can be late by far).
        deadline = time.monotonic() + 5.0
        while server.opened == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert server.opened == 1
    finally:
        server.close()
