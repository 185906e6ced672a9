"""The console loop's contact alarm: an unseen obstacle is reported on the link that hits it.

The loop runs without a page or a browser on a fake clock, commanded along the scenario's
waypoints as ``carote experiment carote`` scripts them; the ground truth is MuJoCo's contact
on the arm bodies (:class:`carote.sim.ExternalTorqueProbe`).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")

from carote.console.contact_alarm import NO_CONTACT_TEXT
from carote.console.loop import ConsoleLoop
from carote.experiments.orbit import builtin_scenario, scripted_command


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _drive(
    name: str, record: Path | None = None
) -> tuple[ConsoleLoop, list[str], Counter[str], list[str]]:
    """Run scenario ``name`` enabled along its waypoints; statuses, links per period, truth."""
    from carote.observers import joint_child_links
    from carote.sim import ExternalTorqueProbe

    scenario = builtin_scenario(name)
    clock = FakeClock()
    loop = ConsoleLoop(scenario, clock=clock)
    probe = ExternalTorqueProbe(loop.plant)
    bodies = joint_child_links(loop.robot)
    if record is not None:
        from carote.recording import RosbagRecorder

        loop.set_recorder(RosbagRecorder(record, loop.robot))
    loop.gate.set_enabled(True, clock())
    statuses: list[str] = []
    detected: Counter[str] = Counter()
    touched: list[str] = []
    assert loop.contact_status is not None
    assert loop.contact_alarm is not None
    for k in range(round(scenario.duration_s / loop.control_dt)):
        clock.now += loop.control_dt
        loop.gate.heartbeat(clock.now)
        loop.gate.set_command(scripted_command(scenario, k * loop.control_dt), clock.now)
        loop.step()
        statuses.append(loop.contact_status())
        state = loop.contact_alarm.state
        if state.in_contact and state.event is not None:
            detected[state.event.link] += 1
        body = probe.contact_reading(bodies).body
        if body is not None:
            touched.append(body)
    recorder = loop.set_recorder(None)
    if recorder is not None:
        recorder.close()
    return loop, statuses, detected, touched


def _contact_states(path: Path) -> list[Any]:
    from rosbags.rosbag2 import Reader

    from carote.recording.messages import carote_typestore

    store = carote_typestore()
    with Reader(path) as reader:
        connections = [c for c in reader.connections if c.topic == "/contact/state"]
        return [
            store.deserialize_cdr(raw, c.msgtype)
            for c, _, raw in reader.messages(connections=connections)
        ]


def test_an_unseen_pillar_raises_a_contact_alarm_on_the_forearm(tmp_path: Path) -> None:
    import importlib.util

    recording = importlib.util.find_spec("rosbags") is not None  # the extra 'record'
    loop, statuses, detected, touched = _drive(
        "unseen-pillar", tmp_path / "bag" if recording else None
    )
    assert set(touched) == {"arm_link_3"}  # the scenario's ground truth: the forearm hits it
    assert statuses[0] == NO_CONTACT_TEXT
    alarms = [s for s in statuses if s != NO_CONTACT_TEXT]
    assert alarms, "the pillar was hit but the status line never showed a contact"
    assert any(s.startswith("**contact: arm_link_3 (") and s.endswith(" N)**") for s in alarms)
    link, periods = detected.most_common(1)[0]
    assert link == "arm_link_3"
    assert periods > sum(detected.values()) / 2  # most detections are isolated to the forearm
    if recording:  # the recording carries the alarm of every period, as the loop saw it
        states = _contact_states(tmp_path / "bag")
        assert len(states) == len(statuses)
        fired = [m for m in states if m.in_contact]
        assert Counter(m.link for m in fired) == detected
        assert all(m.phase == "alarm" and m.force_n > 0.0 for m in fired)
        assert np.isnan(states[0].force_n)  # before the first contact
    loop.reset()
    assert loop.contact_status is not None
    assert loop.contact_status() == NO_CONTACT_TEXT


def test_an_obstacle_free_run_raises_no_alarm() -> None:
    # fig3.3 is not one of the detector's calibration runs (fig3.5, fig3.7).
    _, statuses, detected, touched = _drive("fig3.3")
    assert not touched
    assert not detected
    assert set(statuses) == {NO_CONTACT_TEXT}


def test_the_alarm_can_be_left_off() -> None:
    loop = ConsoleLoop(builtin_scenario("fig3.3"), clock=FakeClock(), monitor_contacts=False)
    assert loop.contact_status is None
    assert loop.contact_alarm is None
    loop.step()
