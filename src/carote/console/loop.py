"""The console's control loop: the orbit controller on the MuJoCo youBot, paced to the wall clock.

One :meth:`ConsoleLoop.step` is one control period (100 Hz by default): ask the
:class:`~carote.console.safety.CommandGate` for the command, run
:class:`carote.teleop.OrbitController` when the gate allows motion (``u = 0`` otherwise), pass
the command through the robot-side guard (:class:`carote.teleop.ServoGuard`, as the orbit
experiment does) and step :class:`carote.sim.YoubotPlant`. :meth:`ConsoleLoop.run` paces the
steps to absolute deadlines ``t_0 + k dt`` (a late step does not shift the ones after it) and
measures the periods.

After the plant's step, the contact alarm (:class:`~carote.console.contact_alarm.ContactAlarm`:
the momentum observer and the calibrated detector) observes the period's physics steps, as
``carote experiment carote`` does, and only reports: the console does not react to a contact.
The plant holds the scenario's unseen obstacles too (the controller is not told of them) and its
arm links collide with the obstacles, as in ``carote experiment carote``.

The page and the camera read the newest :class:`LoopSnapshot` (:attr:`ConsoleLoop.snapshot`);
they never touch the plant, so rendering and serving cannot stall the loop for longer than
copying a few arrays.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.console.contact_alarm import ContactAlarm
from carote.console.safety import CommandGate, GateDecision
from carote.console.timing import PeriodMeter

if TYPE_CHECKING:
    from carote.experiments.orbit import Scenario
    from carote.observers import ContactDetector
    from carote.recording.sample import CameraFrame
    from carote.teleop import OrbitCommand, OrbitDiagnostics
    from carote.validation import FloatArray

__all__ = ["MIN_SLEEP_S", "ConsoleLoop", "LoopSnapshot"]

#: Shortest pause between two steps [s], also when the loop is late.
MIN_SLEEP_S = 0.0005


@dataclass(frozen=True)
class LoopSnapshot:
    """The loop's state after one step, for the page, the camera and the recorder.

    Attributes:
        time_s: Simulated time [s].
        step: Steps taken.
        q: Configuration (CAROTE order).
        qpos: MuJoCo's full ``qpos`` (for a renderer's own ``MjData``).
        target: Target position in the world [m].
        u: Command applied during the step (arm rates [rad/s], base twist), as the robot-side
            guard's box holds it (the servos get the guard's reference for it).
        decision: The gate's decision of the step.
        diagnostics: The controller's diagnostics (``None`` when the robot was held).
        clipped: Whether the robot-side guard clipped the command.
    """

    time_s: float
    step: int
    q: FloatArray
    qpos: FloatArray
    target: FloatArray
    u: FloatArray
    decision: GateDecision
    diagnostics: OrbitDiagnostics | None
    clipped: bool


class ConsoleLoop:
    """The plant, the controller and the gate of one console session.

    Attributes:
        scenario: The scenario (scene, target, initial configuration, controller overrides).
        gate: The operator's command gate.
        control_dt: Control period [s].
        recorder: A :class:`carote.recording.RosbagRecorder`, or ``None``.
        meter: Periods measured by :meth:`run`.
        scheduling: The scheduling :meth:`run` got (``"SCHED_FIFO 50"``, ``"normal ..."``).
        contact_alarm: The contact alarm, or ``None``.
        contact_status: The contact monitor's state for the status line, or ``None``.
    """

    def __init__(
        self,
        scenario: Scenario,
        control_dt: float = 0.01,
        physics_dt: float = 0.002,
        clock: Callable[[], float] = time.perf_counter,
        meter_window: int | None = None,
        realtime: bool = False,
        monitor_contacts: bool = True,
        contact_detector: ContactDetector | None = None,
    ) -> None:
        """Build the scene of ``scenario`` and start disabled at its first waypoint.

        Args:
            scenario: The scenario.
            control_dt: Control period [s].
            physics_dt: Physics time step [s].
            clock: Wall clock [s] (inputs and staleness are timed with it).
            meter_window: Periods the meter keeps (``None``: all; a long session keeps the
                latest).
            realtime: Ask for real-time scheduling of the thread that calls :meth:`run`
                (:func:`carote.console.realtime.request_realtime`).
            monitor_contacts: Run the contact alarm (off: :attr:`contact_status` is ``None``).
            contact_detector: The alarm's detector (``None``: the detector of
                ``carote experiment carote``,
                :func:`carote.experiments.carote_calibration.calibrated_detector`, computed
                once per process from contact-free runs, about 25 s).
        """
        from carote.control.link_shapes import link_shapes
        from carote.experiments.orbit import experiment_params
        from carote.experiments.scenario_schema import control_obstacles
        from carote.robots.youbot_description import LINK_SHAPES
        from carote.sim import YoubotPlant, build_youbot_scene
        from carote.teleop import (
            OrbitCommand,
            OrbitController,
            ServoGuard,
            orbit_params_from_mapping,
        )

        self.scenario = scenario
        self.control_dt = control_dt
        self.clock = clock
        scene = build_youbot_scene(
            scenario.obstacles + scenario.unseen_obstacles,
            scenario.target,
            physics_dt,
            arm_collisions=True,
        )
        self.plant = YoubotPlant(scene, control_dt)
        self.robot = self.plant.robot
        self.params = orbit_params_from_mapping(scenario.controller, experiment_params())
        #: The robot-side guard (the orbit experiment's): the plant itself keeps its limits.
        self.guard = ServoGuard(
            self.robot,
            control_dt,
            self.plant.physics_dt,
            self.plant.servo_bandwidth,
            self.params.acceleration_limits,
            effort_limits=self.plant.effort_limits,
        )
        self.obstacles = control_obstacles(scenario.obstacles)
        links = link_shapes(LINK_SHAPES)
        self.controller = OrbitController(
            self.robot, self.params, links=links if self.obstacles else ()
        )
        first = scenario.waypoints[0]
        self.gate = CommandGate(
            OrbitCommand(*first[:3]), self.params.limits, self.params.command_timeout_s, clock()
        )
        self.recorder: Any = None
        #: The contact alarm (``None``: contacts are not monitored).
        self.contact_alarm: ContactAlarm | None = None
        #: The contact monitor's state for the status line (``None``: no monitor runs).
        self.contact_status: Callable[[], str] | None = None
        if monitor_contacts:
            if contact_detector is None:
                from carote.experiments.carote_calibration import calibrated_detector

                contact_detector = calibrated_detector()
            self.contact_alarm = ContactAlarm(self.robot, contact_detector, physics_dt)
            self.contact_status = self.contact_alarm.status
        self.meter = PeriodMeter(control_dt, window=meter_window)
        self.realtime = realtime
        self.scheduling = "not started"
        self._lock = threading.Lock()
        self._step = 0
        self._snapshot = self._take(self._reset_plant(), None, None, False)

    def _reset_plant(self) -> Any:
        state = self.plant.reset(self._initial_q())
        if self.contact_alarm is not None:
            self.contact_alarm.reset(state.q, state.dq, state.time)
        return state

    def _initial_q(self) -> FloatArray:
        q0 = self.scenario.initial_q
        return self.robot.home() if q0 is None else np.asarray(q0, dtype=np.float64)

    def reset(self) -> None:
        """Back to the initial configuration, disabled (the scenario's first waypoint)."""
        from carote.teleop import OrbitCommand

        with self._lock:
            self.gate.press_stop()
            self.gate.set_command(OrbitCommand(*self.scenario.waypoints[0][:3]), self.clock())
            state = self._reset_plant()
            self._snapshot = self._take(state, None, None, False)

    def show(self, q: FloatArray, time_s: float, command: OrbitCommand) -> LoopSnapshot:
        """Put the plant at ``q`` without simulating (a replay): the page and camera show it.

        Args:
            q: Configuration (CAROTE order).
            time_s: The recorded time [s].
            command: The recorded orbit command.

        Returns:
            The snapshot shown (held, reason ``"replay"``).
        """
        from carote.console.safety import GateDecision

        with self._lock:
            state = replace(self.plant.reset(q), time=time_s)
            decision = GateDecision(command, False, "replay", False, "", 0.0)
            self._step += 1
            self._snapshot = self._take(state, None, decision, False)
            return self._snapshot

    def record_frame(self, frame: CameraFrame) -> None:
        """Write a camera frame to the recorder, if one is set (from any thread)."""
        with self._lock:
            if self.recorder is not None:
                self.recorder.write_frame(frame)

    def set_recorder(self, recorder: Any) -> Any:
        """Start writing to ``recorder`` (``None``: stop); returns the one it replaces."""
        with self._lock:
            previous, self.recorder = self.recorder, recorder
        return previous

    def warm_up(self) -> None:
        """Run the controller once (compiling its kernels) without moving the plant."""
        state = self.plant.state()
        self.controller.step(
            state.q, self.gate.decide(self.clock(), 0.0).command, state.target, self.control_dt
        )

    @property
    def snapshot(self) -> LoopSnapshot:
        """The newest state (immutable; safe to read from any thread)."""
        return self._snapshot

    def _take(
        self,
        state: Any,
        u: FloatArray | None,
        decision: GateDecision | None,
        clipped: bool,
        diagnostics: OrbitDiagnostics | None = None,
    ) -> LoopSnapshot:
        return LoopSnapshot(
            state.time,
            self._step,
            state.q,
            np.array(self.plant.data.qpos),
            state.target,
            np.zeros(self.robot.n_u) if u is None else u,
            self.gate.decide(self.clock(), 0.0) if decision is None else decision,
            diagnostics,
            clipped,
        )

    def step(self) -> LoopSnapshot:
        """One control period: gate, controller (when moving), robot-side guard, plant.

        Returns:
            The state after the period.
        """
        robot, dt = self.robot, self.control_dt
        with self._lock:
            decision = self.gate.decide(self.clock(), dt)
            state = self.plant.state()
            diagnostics = None
            u = np.zeros(robot.n_u)
            if decision.moving:
                out = self.controller.step(
                    state.q, decision.command, state.target, dt, obstacles=self.obstacles
                )
                u, diagnostics = out.u, out.diagnostics
            reference, clipped = self.guard.limit(state.q, state.dq, u)
            u = self.guard.last_command
            state = self.plant.step(reference)
            self._step += 1
            snapshot = self._take(state, u, decision, clipped, diagnostics)
            self._snapshot = snapshot
            alarm = None
            if self.contact_alarm is not None:  # detection only: the console does not react
                alarm = self.contact_alarm.update(self.plant.last_period)
            recorder = self.recorder
            if recorder is not None:
                recorder.write_plant_step(
                    state.time, state, u, decision.command, diagnostics, decision.moving
                )
                if alarm is not None:
                    recorder.write_contact_state(state.time, alarm.in_contact, alarm.event)
        return snapshot

    def run(
        self,
        stop: threading.Event,
        duration_s: float | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        """Step at absolute wall-clock deadlines until ``stop`` is set (or ``duration_s`` passes).

        Args:
            stop: Set it to end the loop (from any thread).
            duration_s: Wall-clock time to run [s] (``None``: until ``stop``).
            sleep: How to wait [s] (tests pass a fake).
        """
        from carote.console.realtime import request_realtime

        self.scheduling = request_realtime() if self.realtime else "normal"
        dt = self.control_dt
        start = self.clock()
        k = 0
        while not stop.is_set():
            begun = self.clock()
            if duration_s is not None and begun - start >= duration_s:
                break
            self.meter.tick(begun)
            self.step()
            k += 1
            deadline = start + k * dt
            now = self.clock()
            if now < deadline:
                sleep(deadline - now)
            else:
                if now - deadline > dt:  # more than a period behind: skip, do not catch up
                    k = int((now - start) / dt)
                # Never run back to back: a real-time thread that is behind would otherwise
                # hold its core against every normal process.
                sleep(MIN_SLEEP_S)
