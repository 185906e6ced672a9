"""The contact-aware loop (issue 15, section 5): reflex, map, recovery, and no change when off."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carote.aware import ContactAwareParams, ContactEvent, ContactMap, reflex_command
from carote.experiments.carote_run import CONTROL_DT, RunLog, simulate
from carote.experiments.orbit import load_scenario
from carote.observers import ContactDetector, ContactThresholds, joint_child_links
from carote.robots import youbot
from carote.robots.youbot_description import LINK_RADIUS

#: The unseen-pillar scenario with a shorter first hold: the forearm meets the post at ~3.4 s.
PILLAR = """
[operator]
waypoints = [[180.0, 0.0, 0.5, 0.5], [140.0, 0.0, 0.5, 5.0]]
[[unseen_obstacles]]
type = "cylinder"
center = [0.42, 0.36, 0.125]
size = [0.025, 0.125]
name = "pillar"
[controller]
collision_influence_m = 0.05
collision_band_m = 0.03
"""

#: The unseen-bar scenario, shorter: the upper arm rises into the bar, a force in the arm's
#: plane that the pitch joints feel (a force normal to that plane, as the pillar's, only
#: joint 1 feels, and the contact link is not isolated then).
BAR = """
[operator]
waypoints = [[180.0, -10.0, 0.5, 0.5], [180.0, 25.0, 0.5, 4.0]]
[[unseen_obstacles]]
type = "box"
center = [0.19, 0.0, 0.30]
size = [0.01, 0.15, 0.01]
name = "bar"
[controller]
collision_influence_m = 0.05
collision_band_m = 0.03
"""


def _detector() -> ContactDetector:
    """Fixed thresholds [N m], about those calibrated on the chapter-3 free runs."""
    robot = youbot()
    names = robot.arm_joint_names
    values = np.array([0.4, 0.8, 0.4, 0.2, 0.2])
    thresholds = ContactThresholds(robot.name, names, values, 1.0, 1.0, 0.0, 10)
    return ContactDetector(thresholds, joint_child_links(robot))


@pytest.fixture(scope="module")
def pillar_runs() -> dict[str, RunLog]:
    scenario = load_scenario(PILLAR, "pillar")
    runs = {mode: simulate(scenario, mode, _detector()) for mode in ("unaware", "aware")}
    runs["bar"] = simulate(load_scenario(BAR, "bar"), "aware", _detector())
    runs["bar_no_clearance"] = simulate(
        load_scenario(BAR, "bar"), "aware", _detector(), ContactAwareParams(clearance_gain=0.0)
    )
    return runs


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 0.05))
def test_reflex_sets_the_contact_point_velocity_to_the_backoff(seed: int, speed: float) -> None:
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(3, 8))
    u = rng.normal(size=8)
    force = rng.normal(size=3) * 10.0
    result = reflex_command(u, J, force, speed)
    n = force / np.linalg.norm(force)
    np.testing.assert_allclose(J @ result.u, speed * n, atol=1e-9)
    # Least-norm: the change lies in the row space of J (orthogonal to its null space).
    null = np.linalg.svd(J)[2][3:]
    np.testing.assert_allclose(null @ (result.u - u), 0.0, atol=1e-9)
    assert result.removed_speed_m_s == pytest.approx(max(0.0, -float(n @ J @ u)))


def test_a_mapped_sphere_passes_through_the_contact_point() -> None:
    event = ContactEvent(
        1.0,
        "arm_joint_3",
        "arm_link_3",
        np.array([0.4, 0.3, 0.2]),
        np.array([0, -20.0, 0]),
        0,
        np.zeros(5),
    )
    contact_map = ContactMap(ContactAwareParams(remember_s=2.0))
    entry = contact_map.insert(event)
    assert np.linalg.norm(entry.center_m - event.point_world_m) == pytest.approx(entry.radius_m)
    assert entry.center_m[1] > event.point_world_m[1]  # behind the point, against the force
    assert contact_map.insert(replace(event, time_s=1.5)) is not entry  # merged: refreshed
    assert len(contact_map.entries) == 1
    contact_map.forget(3.4)
    assert len(contact_map.entries) == 1
    contact_map.forget(3.6)
    assert contact_map.entries == []


def test_the_reflex_fires_within_two_periods_of_detection(pillar_runs: dict[str, RunLog]) -> None:
    log = pillar_runs["aware"]
    detected = np.flatnonzero(log.detected)
    assert detected.size, "the scripted contact was not detected"
    t_detect = log.physics_t[detected[0]]
    reflex = [k for k, phase in enumerate(log.phase) if phase == 1]
    assert reflex
    started = log.t[reflex[0]] - CONTROL_DT
    assert 0.0 <= started - t_detect <= 2 * CONTROL_DT + 1e-9


def test_the_mapped_obstacle_is_where_the_contact_was(pillar_runs: dict[str, RunLog]) -> None:
    log = pillar_runs["bar"]
    force = np.asarray(log.force_n)
    first = int(np.flatnonzero(force > 0.5)[0])
    points = np.asarray(log.point_m)[first : first + 30]
    touching = force[first : first + 30] > 0.5
    assert log.mapped, "nothing was mapped"
    mapped = log.mapped[0]
    surface = np.abs(
        np.linalg.norm(points[touching] - np.asarray(mapped["center_m"]), axis=1)
        - mapped["radius_m"]
    )
    assert surface.min() <= LINK_RADIUS


def _recovering_clearance(log: RunLog) -> float:
    phase = np.asarray(log.phase)
    recovering = phase == 2
    assert recovering.any()
    return float(np.nanmin(np.asarray(log.mapped_clearance_m)[recovering]))


def test_the_recovered_run_stays_within_a_millimetre_of_the_mapped_obstacle(
    pillar_runs: dict[str, RunLog],
) -> None:
    """The collision level's velocity damper is discrete: it may overshoot by a fraction of a mm."""
    assert _recovering_clearance(pillar_runs["bar"]) > -1e-3


def test_the_recovered_run_keeps_clear_of_the_mapped_obstacle(
    pillar_runs: dict[str, RunLog],
) -> None:
    """Clearance from the controller's (larger than true) link shapes, over the recovery.

    Both with the clearance potentials in the self-motion and without them (the collision
    level alone) it stays positive: 3.4 and 4.6 mm when measured. Before the robot-side guard
    checked its braking plan (issue 13), the collision level alone let the upper arm overshoot
    into the mapped sphere by about half a millimetre and only the potentials kept it clear.
    """
    assert _recovering_clearance(pillar_runs["bar"]) > 0.0
    assert _recovering_clearance(pillar_runs["bar_no_clearance"]) > 0.0


def test_with_the_observer_disabled_the_run_equals_todays_controller(
    pillar_runs: dict[str, RunLog],
) -> None:
    scenario = load_scenario(PILLAR, "pillar")
    off = simulate(scenario, "aware", _detector(), ContactAwareParams(enabled=False))
    today = pillar_runs["unaware"]
    np.testing.assert_array_equal(np.asarray(off.q), np.asarray(today.q))
    assert off.events == []
    assert off.mapped == []


def test_a_recorded_aware_run_carries_its_contact_states_and_is_unchanged(
    pillar_runs: dict[str, RunLog], tmp_path: Any
) -> None:
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Reader

    from carote.recording import RosbagRecorder
    from carote.recording.messages import carote_typestore

    with RosbagRecorder(tmp_path / "aware", youbot()) as recorder:
        log = simulate(load_scenario(PILLAR, "pillar"), "aware", _detector(), recorder=recorder)
    assert np.array_equal(np.asarray(log.q), np.asarray(pillar_runs["aware"].q))  # no effect
    store = carote_typestore()
    with Reader(tmp_path / "aware") as reader:
        wanted = [c for c in reader.connections if c.topic == "/contact/state"]
        states = [
            store.deserialize_cdr(raw, c.msgtype)
            for c, _, raw in reader.messages(connections=wanted)
        ]
    assert recorder.counts["/joint_states"] == len(log.t) == len(states)
    phases = {"free": 0, "reflex": 1, "recovering": 2}
    assert [phases[m.phase] for m in states] == log.phase
    fired = [m for m in states if m.in_contact]
    assert fired, "the pillar was hit but no recorded step says so"
    assert {m.link for m in fired} == {e["link"] for e in log.events}
    assert max(m.mapped_obstacles for m in states) == len(log.mapped)


def test_record_is_refused_with_a_battery(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    from carote.cli import main

    args = ["experiment", "carote", "--random", "2", "--out", str(tmp_path / "o")]
    assert main([*args, "--record", str(tmp_path / "bag")]) == 2
    assert "--record" in capsys.readouterr().err
