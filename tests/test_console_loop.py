"""The console's control loop, headless: the robot moves only when the gate allows it.

Driven with a fake wall clock (no sleeping, no timing assertions): each test steps the loop and
looks at the applied command ``u`` and the plant's configuration.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

pytest.importorskip("mujoco")

from carote.console.loop import ConsoleLoop
from carote.console.safety import OrbitRates
from carote.experiments.orbit import builtin_scenario
from carote.teleop import OrbitCommand


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds


@pytest.fixture(scope="module")
def loop() -> ConsoleLoop:
    return ConsoleLoop(builtin_scenario("fig3.3"), clock=FakeClock())


def _steps(loop: ConsoleLoop, n: int) -> list[np.ndarray]:
    clock = loop.clock
    assert isinstance(clock, FakeClock)
    us = []
    for _ in range(n):
        clock.now += loop.control_dt
        loop.gate.heartbeat(clock.now)
        us.append(loop.step().u)
    return us


def test_nothing_moves_unless_enabled(loop: ConsoleLoop) -> None:
    loop.reset()
    q0 = loop.snapshot.q
    loop.gate.set_command(OrbitCommand(160.0, 10.0, 0.6), loop.clock())
    us = _steps(loop, 20)
    assert all(not u.any() for u in us)
    assert loop.snapshot.decision.reason in {"STOP", "not enabled"}
    np.testing.assert_allclose(loop.snapshot.q, q0, atol=1e-6)


def test_enabled_the_end_effector_follows_then_stop_zeroes(loop: ConsoleLoop) -> None:
    from carote.kinematics import frame_pose
    from carote.teleop import orbit_position

    loop.reset()
    command = OrbitCommand(170.0, 5.0, 0.5)
    loop.gate.set_command(command, loop.clock())
    loop.gate.set_enabled(True, loop.clock())
    goal = orbit_position(loop.snapshot.target, command)
    before = np.linalg.norm(frame_pose(loop.robot, loop.snapshot.q, "ee")[:3, 3] - goal)
    us = _steps(loop, 150)
    after = np.linalg.norm(frame_pose(loop.robot, loop.snapshot.q, "ee")[:3, 3] - goal)
    assert any(u.any() for u in us)
    assert after < 0.5 * before
    loop.gate.press_stop()
    (u,) = _steps(loop, 1)
    assert not u.any()
    assert loop.snapshot.decision.reason == "STOP"


def test_stale_input_zeroes_the_command(loop: ConsoleLoop) -> None:
    loop.reset()
    clock = loop.clock
    assert isinstance(clock, FakeClock)
    loop.gate.set_command(OrbitCommand(160.0, 0.0, 0.5), clock.now)
    loop.gate.set_enabled(True, clock.now)
    loop.gate.set_rates(OrbitRates(longitude_deg_s=5.0), clock.now)
    assert loop.step().u.any()
    clock.now += 1.01 * loop.gate.timeout_s  # no input, no heartbeat
    snapshot = loop.step()
    assert not snapshot.u.any()
    assert snapshot.decision.reason == "stale command"
    assert loop.gate.rates.is_zero()


def test_out_of_range_commands_reach_the_controller_clamped(loop: ConsoleLoop) -> None:
    loop.reset()
    limits = loop.params.limits
    loop.gate.set_command(OrbitCommand(180.0, 89.0, 9.0), loop.clock())
    loop.gate.set_enabled(True, loop.clock())
    (u,) = _steps(loop, 1)
    decision = loop.snapshot.decision
    assert decision.clamped
    assert decision.command.radius_m == limits.radius_max_m
    assert decision.command.latitude_deg == limits.latitude_max_deg
    assert np.all(np.abs(u) <= loop.robot.velocity_limit + 1e-9)


def test_run_keeps_to_its_deadlines_on_a_fake_clock() -> None:
    clock = FakeClock()
    loop = ConsoleLoop(builtin_scenario("fig3.3"), clock=clock)
    original = loop.step

    # Every step takes 3 ms of "wall" time: the loop sleeps the rest of each 10 ms period.
    def slow_step() -> object:
        clock.now += 0.003
        return original()

    loop.step = slow_step  # type: ignore[method-assign]
    loop.run(threading.Event(), duration_s=0.5, sleep=clock.sleep)
    stats = loop.meter.stats()
    assert stats.count == pytest.approx(50, abs=1)
    assert stats.max_s == pytest.approx(loop.control_dt, abs=1e-9)
    assert stats.missed == 0


def test_recording_from_the_loop(tmp_path: object, loop: ConsoleLoop) -> None:
    from pathlib import Path

    from carote.recording import RosbagRecorder, read_topic_counts

    pytest.importorskip("rosbags")
    path = Path(str(tmp_path)) / "bag"
    loop.reset()
    loop.set_recorder(RosbagRecorder(path, loop.robot))
    _steps(loop, 7)
    loop.set_recorder(None).close()
    counts = read_topic_counts(path)
    assert counts["/joint_states"] == counts["/orbit/command"] == 7
    assert counts["/orbit/diagnostics"] == 0  # never enabled: the controller never ran


def test_benchmark_prints_the_figures_and_refuses_a_bad_duration(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from carote.cli import main

    assert main(["console", "--benchmark", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "p99" in out
    assert "longest period" in out
    assert "frames/s" in out
    assert "stall probe" in out
    assert main(["console", "--benchmark", "-1"]) == 2
    assert capsys.readouterr().err.startswith("carote: error: --benchmark")


def test_realtime_scheduling_is_requested_and_reported() -> None:
    import os

    from carote.console.realtime import elevate_threads, request_realtime, reset_scheduling

    got: list[str] = []
    policies: list[int] = []

    def worker() -> None:
        got.append(request_realtime())
        policies.append(os.sched_getscheduler(0))
        reset_scheduling()
        policies.append(os.sched_getscheduler(0))

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    (what,) = got
    if what.startswith("SCHED_FIFO"):
        assert policies == [os.SCHED_FIFO, os.SCHED_OTHER]
    else:  # no privilege here: normal scheduling, and the console says why
        assert what.startswith("normal (")
        assert policies == [os.SCHED_OTHER, os.SCHED_OTHER]
    assert elevate_threads([2**22 + 12345]) == 0  # no such thread: nothing elevated, no error


def test_a_late_loop_still_pauses_between_steps() -> None:
    from carote.console.loop import MIN_SLEEP_S

    clock = FakeClock()
    loop = ConsoleLoop(builtin_scenario("fig3.3"), clock=clock)
    original = loop.step
    pauses: list[float] = []

    def slow_step() -> object:  # 15 ms a step: always late
        clock.now += 0.015
        return original()

    def sleep(seconds: float) -> None:
        pauses.append(seconds)
        clock.sleep(seconds)

    loop.step = slow_step  # type: ignore[method-assign]
    loop.run(threading.Event(), duration_s=0.3, sleep=sleep)
    assert pauses
    assert min(pauses) >= MIN_SLEEP_S
    assert len(pauses) == loop.meter.stats().count + 1  # a pause after every step


def test_a_camera_process_that_never_started_stops_cleanly(loop: ConsoleLoop) -> None:
    # a session whose start failed part-way still closes its camera (it raised AssertionError)
    from carote.console.camera_process import CameraProcess

    camera = CameraProcess(loop)
    camera.stop()
    assert camera.error == ""
