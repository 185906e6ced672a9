"""One closed-loop run of a scenario with unseen obstacles: unaware, contact-aware or oracle.

The plant holds the scenario's obstacles and its ``[[unseen_obstacles]]``, all colliding with
the arm's capsules (:func:`carote.sim.build_youbot_scene`, ``arm_collisions``). The three modes
differ only in what the controller is given:

- ``unaware``: today's orbit controller, as :func:`carote.experiments.orbit.run_orbit` builds it
  (link shapes only when the scenario has known obstacles); it keeps pushing;
- ``aware``: :class:`carote.aware.ContactAwareController` around the same controller, with the
  extended link shapes (:data:`AWARE_LINK_SHAPES`), the known obstacles, and what it maps;
- ``oracle``: the same controller and shapes, given the unseen obstacles from the start, and
  the self-motion of a controller that knows them (manipulability plus their clearance
  potentials, the aware reaction's ``clearance_gain``).

Every physics step the true contact on the arm (MuJoCo's contact forces,
:class:`carote.sim.ExternalTorqueProbe`) is logged; so are the residual, the tip and RCM errors
and the clearance from the unseen obstacles. Disturbances (delay, noise) are not simulated here:
the feedback is the plant's state.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.experiments.orbit import experiment_params, scripted_command
from carote.experiments.scenario_schema import control_obstacles
from carote.robots.youbot_description import LINK_SHAPES, LinkShapeSpec

if TYPE_CHECKING:
    from carote.aware import ContactAwareParams
    from carote.experiments.orbit import Scenario
    from carote.observers import ContactDetector
    from carote.validation import FloatArray

__all__ = ["AWARE_LINK_SHAPES", "MODES", "RunLog", "simulate"]

#: The three ways each scenario runs.
MODES = ("unaware", "aware", "oracle")
#: The controller's shapes plus capsules on the upper arm, the wrist and the last link, so that
#: the collision level covers every link a contact can be isolated on (the shipped shapes
#: cover only the forearm, the wrist centre and the end effector).
AWARE_LINK_SHAPES = (
    *LINK_SHAPES,
    LinkShapeSpec("arm_link_2", "capsule", (0.035, 0.075), (0.0, 0.0, 0.0775)),
    LinkShapeSpec("arm_link_4", "capsule", (0.035, 0.06), (0.0, 0.0, 0.065)),
    LinkShapeSpec("arm_link_5", "capsule", (0.035, 0.04), (0.0, 0.0, 0.05)),
)
#: Physics step [s]: the observer runs at this rate (1 kHz, as the observer experiment).
PHYSICS_DT = 0.001
#: Control period [s].
CONTROL_DT = 0.01


@dataclass
class RunLog:
    """The time series of one run.

    Attributes:
        mode: ``unaware``, ``aware`` or ``oracle``.
        physics_t: Time of each physics step [s].
        force_n: True contact force magnitude on the arm per physics step [N].
        body: Arm body in contact per physics step ("" none).
        point_m: True contact point per physics step, world [m] (zeros without contact).
        residual_nm: Norm of the observer's residual per physics step [N m] (aware only).
        detected: Whether the detector fired per physics step (aware only).
        t: Time of each control step's end [s].
        tip_m: Tip error per control step [m].
        rcm_m: RCM error per control step [m].
        clearance_m: Clearance from the unseen obstacles per control step [m].
        mapped_clearance_m: Clearance from the mapped obstacles per control step [m] (NaN none).
        phase: Reaction phase per control step (0 free, 1 reflex, 2 recovering).
        q: Configuration at the end of each control step.
        events: Detected contacts (time, joint, link, point, force).
        mapped: Mapped obstacles at the end (centre, radius, link).
        joint_limit_violations: Physics steps with a joint outside its position limits (the
            plant's state, :class:`carote.experiments.orbit_measures.LimitMonitor`).
        velocity_limit_violations: Physics steps with a measured rate beyond its limit (same).
        max_position_excess_rad: Largest position-limit excess [rad].
        max_velocity_excess_radps: Largest velocity-limit excess [rad/s, m/s].
    """

    mode: str
    physics_t: list[float] = field(default_factory=list)
    force_n: list[float] = field(default_factory=list)
    body: list[str] = field(default_factory=list)
    point_m: list[FloatArray] = field(default_factory=list)
    residual_nm: list[float] = field(default_factory=list)
    detected: list[bool] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    tip_m: list[float] = field(default_factory=list)
    rcm_m: list[float] = field(default_factory=list)
    clearance_m: list[float] = field(default_factory=list)
    mapped_clearance_m: list[float] = field(default_factory=list)
    phase: list[int] = field(default_factory=list)
    q: list[FloatArray] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    mapped: list[dict[str, Any]] = field(default_factory=list)
    joint_limit_violations: int = 0
    velocity_limit_violations: int = 0
    max_position_excess_rad: float = 0.0
    max_velocity_excess_radps: float = 0.0


_PHASES = {"free": 0, "reflex": 1, "recovering": 2}


def simulate(
    scenario: Scenario,
    mode: str,
    detector: ContactDetector | None,
    aware_params: ContactAwareParams | None = None,
    free_residuals: list[FloatArray] | None = None,
    recorder: Any = None,
) -> RunLog:
    """Run ``scenario`` in ``mode``; returns its log.

    Args:
        scenario: The scenario (its unseen obstacles in the plant).
        mode: One of :data:`MODES`.
        detector: The calibrated detector (needed by ``aware``).
        aware_params: The reaction's parameters (default :class:`ContactAwareParams`).
        free_residuals: If given, every period's residuals ``(K, n_a)`` are appended to it (a
            calibration run; an observer runs in every mode then).
        recorder: A :class:`carote.recording.RosbagRecorder` given every step's state,
            commands and diagnostics, and in ``aware`` mode the contact state
            (``/contact/state``); ``None``: nothing is recorded.
    """
    from carote.aware import ContactAwareController, ContactAwareParams, ContactMonitor
    from carote.control import clearances
    from carote.control.link_shapes import link_shapes
    from carote.experiments.orbit_measures import LimitMonitor
    from carote.kinematics import frame_pose
    from carote.observers import ContactDetector, ContactThresholds, joint_child_links
    from carote.sim import ExternalTorqueProbe, YoubotPlant, build_youbot_scene
    from carote.teleop import (
        OrbitController,
        ServoGuard,
        orbit_params_from_mapping,
        orbit_position,
    )

    scene = build_youbot_scene(
        scenario.obstacles + scenario.unseen_obstacles,
        scenario.target,
        PHYSICS_DT,
        arm_collisions=True,
    )
    plant = YoubotPlant(scene, CONTROL_DT)
    robot = plant.robot
    state = plant.reset(
        robot.home() if scenario.initial_q is None else np.asarray(scenario.initial_q)
    )
    params = orbit_params_from_mapping(scenario.controller, experiment_params())
    reaction = aware_params or ContactAwareParams()
    known = control_obstacles(scenario.obstacles)
    unseen = control_obstacles(scenario.unseen_obstacles)
    plain_links = link_shapes(LINK_SHAPES)
    aware_links = link_shapes(AWARE_LINK_SHAPES)
    if mode == "unaware":
        controller = OrbitController(robot, params, links=plain_links if known else ())
        given = known
    else:
        given = known + unseen if mode == "oracle" else known
        if mode == "oracle":  # it knows the obstacles: its self-motion has their clearance
            params = replace(
                params,
                clearance_gain=reaction.clearance_gain,
                clearance_influence_m=reaction.clearance_influence_m,
            )
        controller = OrbitController(robot, params, links=aware_links)
    monitor = None
    if detector is not None or free_residuals is not None:
        if detector is None:  # a calibration run: any thresholds, its residuals are what counts
            names = robot.arm_joint_names
            detector = ContactDetector(
                ContactThresholds(robot.name, names, np.full(len(names), 1e9), 1.0, 1.0, 0.0, 10),
                joint_child_links(robot),
            )
        monitor = ContactMonitor(robot, detector, PHYSICS_DT, model=None)
        monitor.reset(state.q, state.dq)
    aware = ContactAwareController(
        controller, monitor if mode == "aware" else None, reaction if mode == "aware" else None
    )
    probe = ExternalTorqueProbe(plant)
    limits = LimitMonitor(robot)
    guard = ServoGuard(  # the robot-side guard of every run (carote.experiments.orbit's)
        robot,
        CONTROL_DT,
        plant.physics_dt,
        plant.servo_bandwidth,
        params.acceleration_limits,
        effort_limits=plant.effort_limits,
    )
    bodies = joint_child_links(robot)
    log = RunLog(mode)
    target = np.asarray(scenario.target, dtype=np.float64)

    def after(_: object) -> None:
        reading = probe.contact_reading(bodies)
        log.physics_t.append(float(plant.data.time))
        log.force_n.append(float(np.linalg.norm(reading.force)))
        log.body.append(reading.body or "")
        log.point_m.append(reading.point)

    in_contact = False
    steps = round(scenario.duration_s / CONTROL_DT)
    for k in range(steps):
        t = k * CONTROL_DT
        command = scripted_command(scenario, t)
        out = aware.step(state.q, command, target, CONTROL_DT, t, given, in_contact)
        u, _ = guard.limit(state.q, state.dq, out.u)
        state = plant.step(u, after_physics_step=after)
        trace = plant.last_period
        r: FloatArray | None
        if monitor is not None and mode != "aware":
            r = monitor.residuals(trace)
            detected = [False] * r.shape[0]
        else:
            r, in_contact = aware.observe(trace)
            detected = [False] * len(trace.time)
            if r is not None and monitor is not None:
                detected = list(monitor.last_detected)
        if free_residuals is not None and r is not None:
            free_residuals.append(r)
        if recorder is not None:
            recorder.write_plant_step(t + CONTROL_DT, state, u, command, out.control.diagnostics)
            if mode == "aware":
                recorder.write_contact_state(
                    t + CONTROL_DT,
                    in_contact,
                    aware.event,
                    out.reaction.phase,
                    out.reaction.mapped,
                    out.reaction.removed_speed_m_s,
                )
        log.residual_nm.extend(
            [float("nan")] * len(trace.time) if r is None else np.linalg.norm(r, axis=1).tolist()
        )
        log.detected.extend(detected)
        if in_contact and aware.event is not None:
            e = aware.event
            log.events.append(
                {
                    "time_s": e.time_s,
                    "joint": e.joint,
                    "link": e.link,
                    "point_world_m": e.point_world_m.tolist(),
                    "force_world_n": e.force_world_n.tolist(),
                }
            )
        limits.check_period(trace)
        pose = frame_pose(robot, state.q, robot.ee_frame)
        offset = target - pose[:3, 3]
        z = pose[:3, 2]
        log.t.append(t + CONTROL_DT)
        log.rcm_m.append(float(np.linalg.norm(offset - z * (z @ offset))))
        log.tip_m.append(float(np.linalg.norm(orbit_position(target, command) - pose[:3, 3])))
        log.clearance_m.append(
            min(
                (c.distance for c in clearances(robot, state.q, aware_links, unseen)),
                default=np.nan,
            )
        )
        mapped = aware.map.obstacles() if mode == "aware" else []
        log.mapped_clearance_m.append(
            min(
                (c.distance for c in clearances(robot, state.q, aware_links, mapped)),
                default=np.nan,
            )
        )
        log.phase.append(_PHASES[out.reaction.phase])
        log.q.append(state.q)
    log.joint_limit_violations = limits.position_violation_steps
    log.velocity_limit_violations = limits.velocity_violation_steps
    log.max_position_excess_rad = limits.max_position_excess_rad
    log.max_velocity_excess_radps = limits.max_velocity_excess_radps
    log.mapped = [
        {"center_m": m.center_m.tolist(), "radius_m": m.radius_m, "link": m.link}
        for m in aware.map.entries
    ]
    return log
