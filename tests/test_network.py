"""Where the controller runs: the [network] table, the delay predictor and the playout buffer."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from carote.errors import ScenarioError
from carote.experiments.orbit import load_scenario, run_orbit
from carote.robots import youbot
from carote.sim import DelayedChannel
from carote.teleop import OrbitCommand
from carote.teleop.command_playout import CommandPlayout, playout_latency
from carote.teleop.delay_predictor import DelayPredictor
from carote.teleop.reference_playout import ReferencePlayout

BRIEF = "[operator]\nwaypoints = [[180.0, 0.0, 0.5, 0.2]]\n"


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('architecture = "robot-side"\ncompensation = "predictor"', "compensation must be 'none'"),
        ("remote_camera = true", "remote_camera applies to robot-side control only"),
        (
            'architecture = "robot-side"\ncommand_playout = true',
            "command_playout applies to operator-side control only",
        ),
        ("playout_delay_s = 0.2", "playout_delay_s applies to robot-side control or to"),
        ("playout_extrapolation_s = 0.02", "playout_extrapolation_s applies to robot-side"),
        ('architecture = "robot-side"\nplayout_extrapolation_s = 2.0', "playout_extrapolation_s"),
        ('architecture = "robot"', "architecture must be 'operator-side' or 'robot-side'"),
        ("playout_delay_s = -0.1", "playout_delay_s must"),
        ("latency = 1", "unknown key 'latency'"),
    ],
)
def test_bad_network_tables_are_refused(table: str, message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(BRIEF + "[network]\n" + table + "\n", "mine")
    assert info.value.path.startswith("network")
    assert message in info.value.problem


def test_the_default_network_is_todays_operator_side_set_up() -> None:
    assert load_scenario(BRIEF).network == {
        "architecture": "operator-side",
        "compensation": "none",
        "command_playout": False,
        "remote_camera": False,
        "playout_delay_s": None,
        "playout_extrapolation_s": None,
    }


@given(st.integers(1, 6), st.integers(0, 2**31 - 1))
def test_the_predictor_is_exact_for_a_kinematic_plant_on_a_symmetric_link(
    delay_periods: int, seed: int
) -> None:
    """With ``D`` periods each way, the state received at step ``k`` is ``q[k - D]``; the
    prediction must be the state ``q[k + D]`` at which the command sent now will act."""
    robot = youbot()
    period, steps = 0.01, 40
    rng = np.random.default_rng(seed)
    sent = rng.uniform(-1.0, 1.0, (steps, robot.n_u)) * robot.velocity_limit
    q = [robot.home()]
    for k in range(steps + delay_periods):
        applied = sent[k - delay_periods] if k >= delay_periods else np.zeros(robot.n_u)
        q.append(robot.integrate(q[-1], applied, period))
    predictor = DelayPredictor(robot, period)
    for k in range(steps):
        if k >= delay_periods:
            stamp = (k - delay_periods) * period
            prediction = predictor.predict(k * period, stamp, q[k - delay_periods])
            np.testing.assert_allclose(prediction.q, q[k + delay_periods], atol=1e-12)
            assert prediction.state_age_s == pytest.approx(delay_periods * period)
        predictor.record(k * period, sent[k])


def test_playout_interpolates_stamped_references_then_extrapolates_and_holds() -> None:
    playout = ReferencePlayout(latency_s=0.07, extrapolation_s=0.05)
    assert playout.sample(0.0) is None
    rng = np.random.default_rng(3)
    stamps = np.sort(rng.uniform(0.0, 1.0, 60))  # irregular, as after jitter and drops
    for stamp in stamps:
        playout.push(float(stamp), OrbitCommand(180.0 + 10.0 * stamp, -5.0 * stamp, 0.5))
    playout.push(float(stamps[10]), OrbitCommand(0.0, 0.0, 1.0))  # an old one again: ignored
    for time in np.linspace(stamps[0] + 0.07, stamps[-1] + 0.07 + 0.05, 30):
        sampled = playout.sample(float(time))
        assert sampled is not None
        play = time - 0.07
        if play > stamps[-1]:  # continued past the newest: its stamp, so the age still grows
            assert sampled[0] == stamps[-1]
        assert sampled[1].longitude_deg == pytest.approx(180.0 + 10.0 * play)
        assert sampled[1].latitude_deg == pytest.approx(-5.0 * play)
    late = playout.sample(5.0)  # nothing newer: continued for 0.05 s, then held, same stamp
    assert late is not None
    assert late[0] == pytest.approx(stamps[-1])
    assert late[1].longitude_deg == pytest.approx(180.0 + 10.0 * (stamps[-1] + 0.05))


def test_playout_without_extrapolation_holds_the_newest_reference() -> None:
    playout = ReferencePlayout(latency_s=0.0, extrapolation_s=0.0)
    playout.push(0.0, OrbitCommand(180.0, 0.0, 0.5))
    playout.push(0.1, OrbitCommand(181.0, 0.0, 0.5))
    sampled = playout.sample(0.3)
    assert sampled is not None
    assert sampled[1].longitude_deg == pytest.approx(181.0)


def test_an_overtaken_reference_takes_its_place_between_its_neighbours() -> None:
    playout = ReferencePlayout(latency_s=0.0)
    playout.push(0.0, OrbitCommand(180.0, 0.0, 0.5))
    playout.push(0.2, OrbitCommand(182.0, 0.0, 0.5))
    playout.push(0.1, OrbitCommand(185.0, 0.0, 0.5))  # arrived after the newer one
    sampled = playout.sample(0.1)
    assert sampled is not None
    assert sampled[1].longitude_deg == pytest.approx(185.0)
    sampled = playout.sample(0.15)
    assert sampled is not None
    assert sampled[1].longitude_deg == pytest.approx(183.5)


def test_an_extrapolated_reference_stays_within_the_command_limits() -> None:
    from carote.teleop.commands import OrbitLimits

    limits = OrbitLimits(radius_min_m=0.2, radius_max_m=1.0, latitude_max_deg=60.0)
    playout = ReferencePlayout(latency_s=0.0, extrapolation_s=0.5, limits=limits)
    playout.push(0.0, OrbitCommand(180.0, 58.0, 0.95))
    playout.push(0.1, OrbitCommand(180.0, 60.0, 1.0))  # both at the limits, still rising
    sampled = playout.sample(0.6)
    assert sampled is not None
    assert sampled[1].latitude_deg == pytest.approx(60.0)
    assert sampled[1].radius_m == pytest.approx(1.0)


JITTERY = """
[operator]
waypoints = [[180.0, -12.0, 0.5, 3.0], [160.0, -5.0, 0.5, 2.5], [160.0, -5.0, 0.5, 1.5]]
[disturbances]
delay_s = 0.05
jitter_s = 0.01
drop_rate = 0.02
seed = 13
[network]
architecture = "robot-side"
"""


def test_robot_side_playout_removes_the_chatter_of_a_jittery_reference(tmp_path: Path) -> None:
    """Closed loop in MuJoCo: the newest reference as it arrives (no playout latency) makes the
    orbit task's feed-forward switch; the default playout gives the smooth run of a clean link."""
    buffered = load_scenario(JITTERY, "buffered")
    raw = replace(buffered, name="raw", network={**buffered.network, "playout_delay_s": 0.0})
    clean = replace(buffered, name="clean", disturbances={})
    smooth = run_orbit(buffered, tmp_path, progress=False)
    rough = run_orbit(raw, tmp_path, progress=False)
    reference = run_orbit(clean, tmp_path, progress=False)
    assert rough["chatter_fraction"] > 0.1
    assert smooth["chatter_fraction"] <= reference["chatter_fraction"] + 0.01
    assert smooth["converged"]
    assert smooth["rcm_error_rms_m"] < 1.5 * reference["rcm_error_rms_m"] + 1e-4


LOSSY = """
[operator]
waypoints = [[180.0, -12.0, 0.5, 1.5], [150.0, -5.0, 0.5, 2.5], [150.0, -5.0, 0.5, 1.0]]
[disturbances]
delay_s = 0.05
drop_rate = 0.1
seed = 5
[network]
architecture = "robot-side"
"""


def test_robot_side_extrapolation_bridges_lost_references_without_chatter(
    tmp_path: Path,
) -> None:
    """Closed loop in MuJoCo, a link that loses 10 % of the references: holding the newest
    reference until the next arrives stops the orbit point and makes it catch up, and the
    joint rates jump; continuing it along its last rate gives the chatter of a lossless link."""
    lossy = load_scenario(LOSSY, "lossy")
    holding = replace(lossy, name="hold", network={**lossy.network, "playout_extrapolation_s": 0.0})
    lossless = replace(lossy, name="lossless", disturbances={"delay_s": 0.05})
    continued = run_orbit(lossy, tmp_path, progress=False)
    held = run_orbit(holding, tmp_path, progress=False)
    reference = run_orbit(lossless, tmp_path, progress=False)
    added_by_holding = held["chatter_fraction"] - reference["chatter_fraction"]
    assert added_by_holding > 0.005
    assert continued["chatter_fraction"] - reference["chatter_fraction"] < 0.3 * added_by_holding
    assert continued["converged"]
    assert continued["rcm_error_rms_m"] < 1.2 * reference["rcm_error_rms_m"] + 1e-5


def test_playout_latency_is_the_next_multiple_of_the_period() -> None:
    assert playout_latency(0.1, 0.02, 0.01) == pytest.approx(0.12)
    assert playout_latency(0.1, 0.0, 0.01) == pytest.approx(0.1)  # exact: no extra period
    assert playout_latency(0.101, 0.0, 0.01) == pytest.approx(0.11)
    assert playout_latency(0.0, 0.0, 0.01) == 0.0


@given(st.integers(0, 2**31 - 1), st.floats(0.0, 0.2), st.floats(0.0, 1.0))
def test_command_playout_plays_each_command_in_its_slot_and_bridges_losses(
    seed: int, delay_s: float, jitter_share: float
) -> None:
    """Through a jittery, lossy channel, the command applied at ``t`` is the one sent at
    ``t - L`` when it arrived, else the newest one sent before; never a newer one."""
    period, steps = 0.01, 120
    jitter_s = jitter_share * delay_s
    latency = playout_latency(delay_s, jitter_s, period)
    channel: DelayedChannel[np.ndarray] = DelayedChannel(delay_s, jitter_s, 0.1, seed)
    playout = CommandPlayout(latency, period)
    delivered: set[int] = set()
    for k in range(steps + 40):
        t = k * period
        if k < steps:
            channel.send(t, np.array([float(k)]))
        for stamp, command in channel.arrivals(t + 1e-9):
            delivered.add(round(stamp / period))
            playout.push(stamp, command)
        sampled = playout.sample(t)
        slot = k - round(latency / period)
        if slot < 0 or not any(j <= slot for j in delivered):
            assert sampled is None
            continue
        assert sampled is not None
        expected = max(j for j in delivered if j <= min(slot, steps - 1))
        assert sampled[1][0] == expected
        assert sampled[0] == pytest.approx(expected * period + latency)


def test_a_playout_latency_off_the_period_grid_and_a_bad_stamp_are_refused() -> None:
    from carote.errors import ConfigurationError, NonFiniteError

    with pytest.raises(ConfigurationError, match="whole number of control periods"):
        CommandPlayout(0.015, 0.01)
    playout = CommandPlayout(0.02, 0.01)
    with pytest.raises(NonFiniteError):
        playout.push(float("nan"), np.zeros(1))


def test_a_playout_shorter_than_the_link_is_refused_naming_the_key() -> None:
    text = (
        BRIEF
        + "[disturbances]\ndelay_s = 0.1\njitter_s = 0.02\n"
        + '[network]\ncompensation = "predictor"\ncommand_playout = true\n'
        + "playout_delay_s = 0.05\n"
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(text, "short")
    assert info.value.path == "network.playout_delay_s"
    assert "at least delay_s + jitter_s = 0.12 s" in info.value.problem


def test_the_robot_stops_a_command_timeout_after_the_last_slot() -> None:
    """The age a caller compares with ``command_timeout_s`` counts from the slot's start: with
    the stream cut after the command sent at 0.5 s, the held command is ``timeout`` old at
    ``0.5 + L + timeout``."""
    period, latency, timeout = 0.01, 0.1, 0.25
    playout = CommandPlayout(latency, period)
    for k in range(51):
        playout.push(k * period, np.array([float(k)]))
    ages = {}
    for k in range(100):
        t = k * period
        sampled = playout.sample(t)
        if sampled is not None:
            ages[k] = (sampled[1][0], t - sampled[0])
    assert ages[60] == (50.0, pytest.approx(0.0))  # the last command's own slot
    assert ages[85][0] == 50.0
    assert ages[85][1] == pytest.approx(timeout)  # stopped from here on by a 0.25 s timeout
    assert min(k for k, (_, age) in ages.items() if age > timeout + 1e-9) == 86


def test_a_command_arriving_after_its_slot_is_not_played() -> None:
    playout = CommandPlayout(0.02, 0.01)
    playout.push(0.0, np.array([0.0]))
    playout.push(0.02, np.array([2.0]))
    first = playout.sample(0.04)
    assert first is not None
    assert first[1][0] == 2.0
    playout.push(0.01, np.array([1.0]))  # late: the slot of 0.01 has passed
    again = playout.sample(0.05)
    assert again is not None
    assert again[1][0] == 2.0


@given(st.integers(0, 2**31 - 1), st.integers(1, 12), st.floats(0.0, 1.0))
def test_the_predictor_is_exact_through_the_command_playout_on_a_jittery_link(
    seed: int, delay_periods: int, jitter_share: float
) -> None:
    """Jitter on both links and the playout's latency as the known downlink delay: the state
    predicted from the (stamped, late) state equals the one at which the new command acts."""
    robot = youbot()
    period, steps = 0.01, 60
    delay = delay_periods * period
    jitter = jitter_share * delay
    latency = playout_latency(delay, jitter, period)
    rng = np.random.default_rng(seed)
    sent = rng.uniform(-0.3, 0.3, (steps, robot.n_u)) * robot.velocity_limit
    up: DelayedChannel[np.ndarray] = DelayedChannel(delay, jitter, 0.0, seed + 1)
    down: DelayedChannel[np.ndarray] = DelayedChannel(delay, jitter, 0.0, seed + 2)
    playout = CommandPlayout(latency, period)
    predictor = DelayPredictor(robot, period, downlink_delay_s=latency)
    lag = round(latency / period)
    # The plant's path is known in advance: command k acts in period k + lag.
    path = [robot.home()]
    for k in range(steps + lag + 1):
        applied = sent[k - lag] if 0 <= k - lag < steps else np.zeros(robot.n_u)
        path.append(robot.integrate(path[-1], applied, period))
    for k in range(steps):
        t = k * period
        up.send(t, path[k])
        received = up.receive(t)
        if received is not None:
            prediction = predictor.predict(t, received[0], received[1])
            np.testing.assert_allclose(prediction.q, path[k + lag], atol=1e-9)
        down.send(t, sent[k])
        predictor.record(t, sent[k])
        for stamp, command in down.arrivals(t + 1e-9):
            playout.push(stamp, command)
        played = playout.sample(t)
        if k >= lag:
            assert played is not None
            np.testing.assert_array_equal(played[1], sent[k - lag])


def test_the_predictor_holds_a_joint_at_its_limit_as_the_guard_does() -> None:
    robot = youbot()
    period = 0.01
    q = robot.home()
    q[0] = robot.position_upper[0] - 0.005
    push = np.zeros(robot.n_u)
    push[0] = robot.velocity_limit[0]  # 0.157 rad asked for in 10 periods, 0.005 rad left
    clamped = DelayPredictor(robot, period, downlink_delay_s=0.0, clamp_to_limits=True)
    summed = DelayPredictor(robot, period, downlink_delay_s=0.0)
    for k in range(10):
        clamped.record(k * period, push)
        summed.record(k * period, push)
    held = clamped.predict(0.1, 0.0, q).q
    free = summed.predict(0.1, 0.0, q).q
    assert held[0] == robot.position_upper[0]
    assert free[0] == pytest.approx(q[0] + 10 * period * push[0])
    np.testing.assert_array_equal(held[1:], free[1:])


OPERATOR_SIDE = """
[operator]
waypoints = [[180.0, -12.0, 0.5, 3.0], [160.0, -5.0, 0.5, 2.5], [160.0, -5.0, 0.5, 2.5]]
[disturbances]
delay_s = 0.1
jitter_s = 0.02
drop_rate = 0.05
seed = 13
[network]
architecture = "operator-side"
compensation = "predictor"
"""


def test_command_playout_makes_the_operator_side_predictor_smooth(tmp_path: Path) -> None:
    """Closed loop in MuJoCo, the default gains, 100 +- 20 ms each way: uncompensated, the loop
    oscillates and never converges; with the predictor alone, commands applied as they arrive
    leave it guessing when each acted (chatter, a larger RCM error); played back at a fixed
    latency, the same controller converges within its limits with a seventh of the chatter and
    a third of the RMS."""
    arriving = load_scenario(OPERATOR_SIDE, "arriving")
    played = replace(arriving, name="played", network={**arriving.network, "command_playout": True})
    raw = replace(arriving, name="raw", network={**arriving.network, "compensation": "none"})
    rough = run_orbit(arriving, tmp_path, progress=False, plot=False)
    smooth = run_orbit(played, tmp_path, progress=False, plot=False)
    ringing = run_orbit(raw, tmp_path, progress=False, plot=False)
    assert not ringing["converged"]
    assert ringing["rcm_error_rms_m"] > 0.05
    assert rough["converged"]
    assert smooth["converged"]
    assert smooth["joint_limit_violations"] == 0
    assert smooth["velocity_limit_violations"] == 0
    assert smooth["chatter_fraction"] < 0.25 * rough["chatter_fraction"]
    assert smooth["rcm_error_rms_m"] < 0.5 * rough["rcm_error_rms_m"]
