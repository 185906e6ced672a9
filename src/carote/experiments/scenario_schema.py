"""The scenario file, declared once: every table, key, kind, unit and valid range.

A scenario file (TOML) is read into :class:`ScenarioFile` by
:func:`carote.schema.read_table`, the reader of controller parameter files too: unknown
tables and keys are refused with the closest valid name suggested, values are checked exactly by
kind (``true`` is not a number, ``1.5`` not a seed) and range, and each message names the file,
the table, the index and the key, e.g. ``mine.toml: operator.waypoints[2][3]: duration_s must
be positive, got nan``. The checks that involve several fields of one table (an obstacle's
number of size values, a sweep's times and values, jitter against delay) are those tables'
``__post_init__``; the checks across tables and against the robot (durations of at least one
control period, a target within reach, obstacles clear of the robot's start pose, an initial
configuration within the joint limits) are :func:`check_scenario_file`, which
:func:`carote.experiments.orbit.load_scenario` runs before any work.

``docs/scenarios.md`` holds the reference table that :func:`scenario_reference` generates from
these declarations (``tests/test_scenario_schema.py`` checks that it is current).
"""

# nested() and overrides() return dataclasses.field()s with default factories: no shared instance.
# ruff: noqa: RUF009

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.errors import CaroteError, ConfigurationError, ScenarioError
from carote.schema import (
    NON_NEGATIVE,
    Bounds,
    Kind,
    check_value,
    markdown_table,
    nested,
    overrides,
    param,
    parameters,
    required,
    rows,
    tables,
)
from carote.teleop.params import OrbitParams, numeric_fields

if TYPE_CHECKING:
    from collections.abc import Sequence

    from carote.control import Obstacle
    from carote.robots import MobileManipulator

__all__ = [
    "DisturbancesTable",
    "FiltersTable",
    "LocalizationTable",
    "NetworkTable",
    "ObstacleTable",
    "OperatorTable",
    "RenderTable",
    "RobotTable",
    "ScenarioFile",
    "ScenarioTable",
    "SweepTable",
    "TargetTable",
    "Waypoint",
    "arm_reach_m",
    "check_scenario_file",
    "check_timing",
    "control_obstacles",
    "scenario_reference",
]

#: Half the side of the simulated floor [m] (:func:`carote.sim.build_youbot_scene`): positions
#: beyond it are off the scene.
SCENE_HALF_SIDE_M = 10.0
#: Bounds of a position on the scene [m].
ON_SCENE = Bounds(-SCENE_HALF_SIDE_M, SCENE_HALF_SIDE_M)
#: Number of size values of each obstacle type, and what they are.
OBSTACLE_SIZES = {
    "box": (3, "half-extents [m]"),
    "cylinder": (2, "radius and half-height [m]"),
    "sphere": (1, "radius [m]"),
}


@dataclass(frozen=True)
class ScenarioTable:
    """``[scenario]``: what the scenario reproduces."""

    claim: str = param(
        "", Kind.STRING, "What the thesis reports for the scenario, set beside our numbers."
    )


@dataclass(frozen=True)
class Waypoint:
    """One row ``[longitude_deg, latitude_deg, radius_m, duration_s]`` of ``waypoints``."""

    longitude_deg: float = required(
        Kind.NUMBER,
        "Longitude of the camera about the world z axis from +x (eq. 3.6).",
        unit="deg",
        bounds=Bounds(-360.0, 360.0),
    )
    latitude_deg: float = required(
        Kind.NUMBER,
        "Latitude above the horizontal plane through the target; the poles are singular.",
        unit="deg",
        bounds=Bounds(-90.0, 90.0, low_inclusive=False, high_inclusive=False),
    )
    radius_m: float = required(
        Kind.NUMBER,
        "Distance of the camera from the target.",
        unit="m",
        bounds=Bounds(0.0, SCENE_HALF_SIDE_M, low_inclusive=False),
    )
    duration_s: float = required(
        Kind.NUMBER,
        "Time to ease from the previous waypoint to this one (the first one is held); at least "
        "one control period.",
        unit="s",
        bounds=Bounds(0.0, 3600.0, low_inclusive=False),
    )


@dataclass(frozen=True)
class OperatorTable:
    """``[operator]``: the scripted operator."""

    waypoints: tuple[Waypoint, ...] = rows(
        Waypoint,
        "The operator's commands: hold the first, then ease (cosine) from one to the next.",
        required=True,
    )

    def __post_init__(self) -> None:
        """Refuse an empty list of waypoints.

        Raises:
            ConfigurationError: No waypoint.
        """
        if not self.waypoints:
            raise ConfigurationError("waypoints must hold at least one waypoint")


@dataclass(frozen=True)
class TargetTable:
    """``[target]``: what the camera looks at."""

    position: tuple[float, float, float] = param(
        (1.1, 0.0, 0.30),
        Kind.NUMBERS,
        "Target position in the world; within reach of the robot's start pose for some waypoint.",
        unit="m",
        bounds=ON_SCENE,
        length=3,
    )


@dataclass(frozen=True)
class RobotTable:
    """``[robot]``: the simulated youBot's start."""

    initial_q: tuple[float, ...] | None = param(
        None,
        Kind.NUMBERS,
        "Initial configuration `(q_a, x, y, yaw)` within the joint limits (default: home).",
        unit="rad, m",
        bounds=ON_SCENE,
        length=8,
        optional=True,
    )


@dataclass(frozen=True)
class ObstacleTable:
    """One ``[[obstacles]]`` table: an obstacle of the scene, clear of the robot's start pose."""

    type: str = required(
        Kind.STRING, "Shape of the obstacle.", choices=tuple(sorted(OBSTACLE_SIZES))
    )
    center: tuple[float, float, float] = required(
        Kind.NUMBERS, "Centre in the world.", unit="m", bounds=ON_SCENE, length=3
    )
    size: tuple[float, ...] = required(
        Kind.NUMBERS,
        "Box: 3 half-extents; sphere: radius; cylinder: radius and half-height (vertical axis).",
        unit="m",
        bounds=Bounds(0.0, SCENE_HALF_SIDE_M, low_inclusive=False),
    )
    name: str = param("obstacle", Kind.STRING, "Name in diagnostics and plots.")

    def __post_init__(self) -> None:
        """Check that ``size`` holds as many values as the type needs.

        Raises:
            ConfigurationError: A size of the wrong length for the type.
        """
        count, meaning = OBSTACLE_SIZES[self.type]
        if len(self.size) != count:
            plural = "s" if count > 1 else ""
            raise ConfigurationError(
                f"a {self.type} needs {count} size value{plural} ({meaning}), got {list(self.size)}"
            )


@dataclass(frozen=True)
class DisturbancesTable:
    """``[disturbances]``: localization noise and the channel between operator and robot."""

    localization_noise_m: float = param(
        0.0,
        Kind.NUMBER,
        "Standard deviation of the noise on the target's localized position.",
        unit="m",
        bounds=Bounds(0.0, 0.1),
    )
    outlier_rate: float = param(
        0.0,
        Kind.NUMBER,
        "Probability of an outlier (5 cm standard deviation) per fix.",
        bounds=Bounds(0.0, 1.0),
    )
    delay_s: float = param(
        0.0, Kind.NUMBER, "One-way delay of the channel, both ways.", unit="s", bounds=Bounds(0, 1)
    )
    jitter_s: float = param(
        0.0,
        Kind.NUMBER,
        "Jitter of the delay, at most `delay_s`.",
        unit="s",
        bounds=Bounds(0.0, 1.0),
    )
    drop_rate: float = param(
        0.0,
        Kind.NUMBER,
        "Probability that a message is lost.",
        bounds=Bounds(0.0, 1.0, high_inclusive=False),
    )
    seed: int = param(
        0, Kind.INTEGER, "Seed of the noise and of the channels.", bounds=NON_NEGATIVE
    )

    def __post_init__(self) -> None:
        """Refuse a jitter larger than the delay (messages would arrive before being sent).

        Raises:
            ConfigurationError: ``jitter_s > delay_s``.
        """
        if self.jitter_s > self.delay_s:
            raise ConfigurationError(
                f"jitter_s ({self.jitter_s} s) cannot exceed delay_s ({self.delay_s} s)"
            )


#: Where the controller runs (``[network] architecture``).
ARCHITECTURES = ("operator-side", "robot-side")
#: Delay compensation of an operator-side controller (``[network] compensation``).
COMPENSATIONS = ("none", "predictor")


@dataclass(frozen=True)
class NetworkTable:
    """``[network]``: where the controller runs and what crosses the channel of ``[disturbances]``.

    Every message is stamped with its send time; a command (or, robot-side, an operator
    reference) older than the controller's ``command_timeout_s`` stops the robot. With the
    command playout a command's age counts from the start of its slot (its stamp plus the
    playout latency), so the robot stops ``command_timeout_s`` after the last command's slot.
    """

    architecture: str = param(
        "operator-side",
        Kind.STRING,
        "`operator-side`: the robot's state (and the target fix) goes up, the controller runs "
        "at the operator and its joint commands come down. `robot-side`: the controller runs "
        "next to the robot on fresh joint state; only the operator's orbit reference (and, with "
        "`remote_camera`, the target fixes) crosses the channel.",
        choices=ARCHITECTURES,
    )
    compensation: str = param(
        "none",
        Kind.STRING,
        "Operator-side delay compensation: `predictor` carries the received state forward "
        "through the commands sent since (`carote.teleop.delay_predictor`); robot-side: `none`.",
        choices=COMPENSATIONS,
    )
    command_playout: bool = param(
        False,
        Kind.BOOLEAN,
        "Operator-side: the robot plays the stamped joint commands back at a fixed latency, one "
        "a control period (`carote.teleop.command_playout`), instead of applying each as it "
        "arrives; with `predictor`, the predictor is told that latency as the downlink delay, "
        "which makes its prediction exact on a lossless link and a kinematic plant.",
    )
    remote_camera: bool = param(
        False,
        Kind.BOOLEAN,
        "Robot-side: the camera processing is remote, so target fixes cross the channel too.",
    )
    playout_delay_s: float | None = param(
        None,
        Kind.NUMBER,
        "Robot-side: latency at which the operator's stamped references are played back, "
        "interpolated (`carote.teleop.reference_playout`); default: `delay_s + jitter_s` plus "
        "one control period. Operator-side with `command_playout`: the commands' playout "
        "latency, rounded up to a multiple of the control period; default: `delay_s + "
        "jitter_s` rounded up so.",
        unit="s",
        bounds=Bounds(0.0, 1.0),
        optional=True,
    )
    playout_extrapolation_s: float | None = param(
        None,
        Kind.NUMBER,
        "Robot-side: when the playout time passes the newest reference (the next one late or "
        "lost), the reference goes on along its last rate for at most this long past the newest "
        "stamp, then holds; 0 holds at once (`carote.teleop.reference_playout`); default: "
        "0.05 s.",
        unit="s",
        bounds=Bounds(0.0, 1.0),
        optional=True,
    )

    def __post_init__(self) -> None:
        """Refuse combinations that mean nothing.

        Raises:
            ConfigurationError: A compensation or a command playout with robot-side control,
                a playout latency operator-side without the command playout, or a remote
                camera or a reference extrapolation with operator-side control.
        """
        if self.architecture == "robot-side" and self.compensation != "none":
            raise ConfigurationError(
                f"compensation must be 'none' with robot-side control (the controller sees "
                f"fresh state), got {self.compensation!r}"
            )
        if (
            self.architecture == "operator-side"
            and not self.command_playout
            and self.playout_delay_s is not None
        ):
            raise ConfigurationError(
                "playout_delay_s applies to robot-side control or to command_playout (it would "
                "be ignored)"
            )
        if self.architecture == "operator-side" and self.playout_extrapolation_s is not None:
            raise ConfigurationError(
                "playout_extrapolation_s applies to robot-side control only (it continues the "
                "operator's reference, which operator-side never crosses the channel)"
            )
        if self.architecture == "robot-side" and self.command_playout:
            raise ConfigurationError(
                "command_playout applies to operator-side control only (robot-side, the "
                "controller's commands do not cross the channel)"
            )
        if self.architecture == "operator-side" and self.remote_camera:
            raise ConfigurationError(
                "remote_camera applies to robot-side control only (operator-side fixes always "
                "cross the channel)"
            )


#: What the controller takes as the target (``[filters] target``).
TARGET_SOURCES = ("raw", "kalman")


@dataclass(frozen=True)
class FiltersTable:
    """``[filters]``: the target estimator and the shaping of the operator's reference."""

    target: str = param(
        "raw",
        Kind.STRING,
        "`raw`: the controller takes each fix as it comes; `kalman`: fixes mapped into the "
        "world with the robot's kinematics and fused by a gated constant-position Kalman "
        "filter (`carote.teleop.target_estimator`).",
        choices=TARGET_SOURCES,
    )
    fix_sigma_m: float | None = param(
        None,
        Kind.NUMBER,
        "The estimator's fix noise (default: `localization_noise_m`, at least 1 mm).",
        unit="m",
        bounds=Bounds(0.0, 0.1, low_inclusive=False),
        optional=True,
    )
    reference_rates: tuple[float, ...] | None = param(
        None,
        Kind.NUMBERS,
        "Largest rates of the operator's reference `[longitude deg/s, latitude deg/s, radius "
        "m/s]` (`carote.teleop.reference_shaping`); default: not shaped.",
        bounds=Bounds(0.0, 1000.0, low_inclusive=False),
        length=3,
        optional=True,
    )


@dataclass(frozen=True)
class LocalizationTable:
    """``[localization]``: where the controller's estimate of the target comes from."""

    source: str = param(
        "ground_truth",
        Kind.STRING,
        "`ground_truth`: the simulator's target with `[disturbances]` noise; `camera`: the "
        "AprilTag on the target seen by the eye-in-hand camera (section 3.3), placed in the "
        "world with the measured joint state.",
        choices=("camera", "ground_truth"),
    )
    rate_hz: float = param(
        10.0,
        Kind.NUMBER,
        "Camera frames per second; the frame period must be a whole number of control periods.",
        unit="Hz",
        bounds=Bounds(0.0, 100.0, low_inclusive=False),
    )
    width_px: int = param(
        320,
        Kind.INTEGER,
        "Image width (at most the scene's offscreen buffer, 640).",
        unit="px",
        bounds=Bounds(32, 640),
    )
    height_px: int = param(
        240,
        Kind.INTEGER,
        "Image height (at most the scene's offscreen buffer, 480).",
        unit="px",
        bounds=Bounds(24, 480),
    )
    max_reprojection_error_px: float = param(
        1.0,
        Kind.NUMBER,
        "Tag poses with a larger RMS corner reprojection error give no fix.",
        unit="px",
        bounds=Bounds(0.0, 10.0, low_inclusive=False),
    )
    max_jump_m: float = param(
        0.05,
        Kind.NUMBER,
        "Fixes farther than this from the last accepted one give no fix (the target is fixed).",
        unit="m",
        bounds=Bounds(0.0, 1.0, low_inclusive=False),
    )
    max_edge_width_px: float = param(
        3.0,
        Kind.NUMBER,
        "Tags whose edges are wider than this (motion blur) give no fix.",
        unit="px",
        bounds=Bounds(1.0, 20.0),
    )
    ego_motion: bool = param(
        False,
        Kind.BOOLEAN,
        "Also estimate the camera's motion between consecutive frames (pairs, hard triplets) "
        "and report its error against the simulator's camera poses.",
    )
    exposure_s: float = param(
        0.0,
        Kind.NUMBER,
        "Exposure time: each frame averages renders over it as the joints move (motion blur); "
        "0: the instant.",
        unit="s",
        bounds=Bounds(0.0, 0.1),
    )
    min_keyframe_parallax_px: float = param(
        0.0,
        Kind.NUMBER,
        "With `ego_motion`, also estimate the motion between keyframes whose tracked features "
        "moved at least this far (median), reported as `ego_motion_keyframes` beside the "
        "consecutive frames' `ego_motion`; 0: consecutive frames only.",
        unit="px",
        bounds=Bounds(0.0, 100.0),
    )


@dataclass(frozen=True)
class SweepTable:
    """``[sweep]``: a controller parameter varied piecewise linearly in time."""

    parameter: str = required(
        Kind.STRING, "The swept number field of the controller.", choices=numeric_fields()
    )
    times: tuple[float, ...] = required(
        Kind.NUMBERS, "Increasing times, at least two.", unit="s", bounds=NON_NEGATIVE
    )
    values: tuple[float, ...] = required(
        Kind.NUMBERS, "The parameter's value at each time, each in its valid range."
    )

    def __post_init__(self) -> None:
        """Check the times (increasing, at least two) and each value against the parameter.

        Raises:
            ConfigurationError: Fewer than two times, as many values as times, times not
                increasing, or a value the parameter's declaration refuses.
        """
        times, values = self.times, self.values
        if len(times) < 2 or len(values) != len(times):
            raise ConfigurationError(
                f"a sweep needs at least two times and as many values, got {len(times)} times "
                f"and {len(values)} values"
            )
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ConfigurationError(f"times must increase, got {list(times)}")
        spec = dict(parameters(OrbitParams))[self.parameter]
        for index, value in enumerate(values):
            check_value(f"values[{index}] ({self.parameter})", spec, value)


@dataclass(frozen=True)
class RenderTable:
    """``[render]``: the image strip of figs. 3.11-3.13."""

    frames: int = param(
        0, Kind.INTEGER, "Number of snapshots of the image strip; 0: none.", bounds=Bounds(0, 24)
    )


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario file: its tables (only ``[operator]`` is required)."""

    operator: OperatorTable = nested(OperatorTable, "The scripted operator.", required=True)
    scenario: ScenarioTable = nested(ScenarioTable, "What the scenario reproduces.")
    target: TargetTable = nested(TargetTable, "The target.")
    robot: RobotTable = nested(RobotTable, "The robot's start.")
    obstacles: tuple[ObstacleTable, ...] = tables(ObstacleTable, "Obstacles of the scene.")
    unseen_obstacles: tuple[ObstacleTable, ...] = tables(
        ObstacleTable,
        "Obstacles that collide with the arm in the simulation but are not given to the "
        "controller (the contact-aware loop must find them, `carote experiment carote`).",
    )
    disturbances: DisturbancesTable = nested(DisturbancesTable, "Noise and channel.")
    network: NetworkTable = nested(NetworkTable, "Where the controller runs.")
    filters: FiltersTable = nested(FiltersTable, "Target estimator and reference shaping.")
    localization: LocalizationTable = nested(LocalizationTable, "The target's localization.")
    controller: dict[str, Any] = overrides(
        OrbitParams,
        "Controller parameters that override the experiment's (any field of `OrbitParams`, "
        "see docs/orbit_controller.md).",
    )
    sweep: SweepTable | None = nested(SweepTable, "A swept controller parameter.", optional=True)
    render: RenderTable = nested(RenderTable, "The image strip.")


def check_timing(source: str, durations: list[float], control_dt: float) -> None:
    """Refuse a waypoint shorter than one control period (it would never be commanded).

    Args:
        source: The scenario's file or name, for the message.
        durations: The waypoints' durations [s].
        control_dt: The control period [s].

    Raises:
        ScenarioError: Naming the first waypoint at fault and the period.
    """
    for index, duration in enumerate(durations):
        if not duration >= control_dt - 1e-12:
            raise ScenarioError(
                source,
                f"operator.waypoints[{index}][3]",
                f"duration_s must be at least one control period ({control_dt:g} s), "
                f"got {duration!r}",
            )


def arm_reach_m(robot: MobileManipulator) -> float:
    """An upper bound of the distance from the base frame's origin to the end effector [m].

    The sum of the distances between consecutive arm-joint origins (fixed by the links) and
    from the last one to the end effector, plus that of the first one from the base origin: by
    the triangle inequality no configuration reaches farther.
    """
    from carote.kinematics import frame_pose

    model = robot.pinocchio_model
    q = robot.home()
    base = frame_pose(robot, q, "base_link")[:3, 3] if "base_link" in robot.frame_names else None
    points = [] if base is None else [base]
    for name in robot.arm_joint_names:
        joint_frame = model.frames[model.getFrameId(name)]
        if joint_frame.name == name:
            points.append(frame_pose(robot, q, name)[:3, 3])
    points.append(frame_pose(robot, q, robot.ee_frame)[:3, 3])
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))


def check_scenario_file(
    source: str, file: ScenarioFile, robot: MobileManipulator, control_dt: float
) -> None:
    """The checks across tables and against the robot, made before any simulation.

    - every waypoint lasts at least one control period, and a sweep ends within the scenario;
    - ``robot.initial_q`` lies within the joint limits;
    - the target is within reach of the start pose for some waypoint: its distance from the
      start base position is at most that waypoint's radius plus :func:`arm_reach_m`;
    - no obstacle, seen or unseen, overlaps the robot at its start pose (the arm links'
      capsules and the hull);
    - ``[controller]``, applied to the experiment's parameters, fits the robot (locked joints
      and frames that exist, one acceleration limit per arm joint), and every waypoint lies
      within its command limits (radius and latitude), unless it clamps commands.

    Args:
        source: The scenario's file or name, first in every message.
        file: The scenario file as read.
        robot: The simulated robot.
        control_dt: The control period [s].

    Raises:
        ScenarioError: The first check that fails, naming the table, index and key.
    """
    check_timing(source, [w.duration_s for w in file.operator.waypoints], control_dt)
    q = robot.home() if file.robot.initial_q is None else np.asarray(file.robot.initial_q)
    for index, name in enumerate(robot.joint_names):
        low, high = robot.position_lower[index], robot.position_upper[index]
        if not low <= q[index] <= high:
            raise ScenarioError(
                source,
                f"robot.initial_q[{index}]",
                f"{name} must lie in its joint limits [{low:.4g}, {high:.4g}], got "
                f"{float(q[index])!r}",
            )
    duration = sum(w.duration_s for w in file.operator.waypoints)
    if file.sweep is not None and file.sweep.times[-1] > duration:
        raise ScenarioError(
            source,
            "sweep",
            f"times must lie within the scenario's {duration:g} s (the sum of the waypoints' "
            f"durations), got {list(file.sweep.times)}",
        )
    _check_camera_rate(source, file.localization.rate_hz, control_dt)
    _check_command_playout(source, file)
    _check_reach(source, file, robot, q)
    _check_obstacles_clear(source, file, robot, q)
    _check_controller(source, file, robot)


def _check_command_playout(source: str, file: ScenarioFile) -> None:
    """Refuse a command playout latency shorter than the link's largest one-way delay."""
    latency = file.network.playout_delay_s
    if not file.network.command_playout or latency is None:
        return
    worst = file.disturbances.delay_s + file.disturbances.jitter_s
    if latency < worst - 1e-12:
        raise ScenarioError(
            source,
            "network.playout_delay_s",
            f"with command_playout the latency must be at least delay_s + jitter_s = "
            f"{worst:g} s (commands would arrive after their slot), got {latency!r}",
        )


def _check_camera_rate(source: str, rate_hz: float, control_dt: float) -> None:
    """Refuse a camera rate whose frame period is not a whole number of control periods."""
    steps = round(1.0 / (rate_hz * control_dt))
    if steps < 1 or abs(steps * control_dt * rate_hz - 1.0) > 1e-6:
        valid = ", ".join(f"{1.0 / (k * control_dt):g}" for k in (1, 2, 4, 5, 10))
        raise ScenarioError(
            source,
            "localization.rate_hz",
            f"the frame period must be a whole number of control periods ({control_dt:g} s), "
            f"e.g. {valid} Hz; got {rate_hz!r}",
        )


def _base_position(robot: MobileManipulator, q: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
    """Position of the base frame's origin [m] (where :func:`arm_reach_m` is measured from)."""
    from carote.kinematics import frame_pose

    if "base_link" in robot.frame_names:
        return np.asarray(frame_pose(robot, q, "base_link")[:3, 3])
    x, y = (float(q[robot.n_a]), float(q[robot.n_a + 1])) if robot.n_b >= 2 else (0.0, 0.0)
    return np.array([x, y, 0.0])


def _check_reach(
    source: str, file: ScenarioFile, robot: MobileManipulator, q: np.ndarray[Any, Any]
) -> None:
    target = np.asarray(file.target.position)
    distance = float(np.linalg.norm(target - _base_position(robot, q)))
    reach = arm_reach_m(robot)
    if not any(distance <= w.radius_m + reach for w in file.operator.waypoints):
        nearest = max(w.radius_m for w in file.operator.waypoints)
        raise ScenarioError(
            source,
            "target.position",
            f"the target is {distance:.4g} m from the robot's start, out of reach of every "
            f"waypoint: at most radius + arm reach = {nearest:.4g} + {reach:.3g} m",
        )


def _check_obstacles_clear(
    source: str, file: ScenarioFile, robot: MobileManipulator, q: np.ndarray[Any, Any]
) -> None:
    """Refuse an obstacle (seen or unseen) that overlaps an arm link or the hull at the start."""
    for key, entries in (
        ("obstacles", file.obstacles),
        ("unseen_obstacles", file.unseen_obstacles),
    ):
        _check_clear(source, key, entries, robot, q)


def _check_clear(
    source: str,
    key: str,
    entries: tuple[ObstacleTable, ...],
    robot: MobileManipulator,
    q: np.ndarray[Any, Any],
) -> None:
    """Refuse the first of ``entries`` (the table ``key``) that overlaps the robot at ``q``."""
    if not entries:
        return
    from carote.control import clearances
    from carote.control.link_shapes import link_shapes
    from carote.robots.youbot_description import LINK_SHAPES

    links = link_shapes(LINK_SHAPES)
    base = _base_position(robot, q)
    yaw = float(q[robot.n_a + 2]) if robot.n_b >= 3 else 0.0
    for index, (table, obstacle) in enumerate(
        zip(entries, control_obstacles(entries), strict=True)
    ):
        closest = min(c.distance for c in clearances(robot, q, links, [obstacle]))
        if closest <= 0.0 or _overlaps_hull(table, base, yaw):
            part = "an arm link" if closest <= 0.0 else "the base"
            raise ScenarioError(
                source,
                f"{key}[{index}]",
                f"{table.name!r} overlaps {part} at the robot's start pose; move it or the "
                "robot (robot.initial_q)",
            )


def control_obstacles(obstacles: Sequence[Any]) -> list[Obstacle]:
    """The controller's shape model of obstacles that have ``type``, ``center``, ``size``, ``name``.

    Args:
        obstacles: :class:`ObstacleTable` or :class:`carote.sim.SceneObstacle` entries.

    Returns:
        One :class:`carote.control.Obstacle` per entry, in order.
    """
    from carote.control import Box, Cylinder, Obstacle, Shape, Sphere

    converted = []
    for o in obstacles:
        shape: Shape
        if o.type == "box":
            shape = Box((float(o.size[0]), float(o.size[1]), float(o.size[2])))
        elif o.type == "sphere":
            shape = Sphere(float(o.size[0]))
        else:
            shape = Cylinder(float(o.size[0]), float(o.size[1]))
        converted.append(Obstacle(shape, np.asarray(o.center, dtype=np.float64), o.name))
    return converted


def _overlaps_hull(table: ObstacleTable, base: np.ndarray[Any, Any], yaw: float) -> bool:
    """Whether the obstacle overlaps the base's hull (a box the controller does not model).

    A sphere is tested exactly (its centre's distance from the yawed box); a box or a cylinder
    by the overlap of the two world-axis-aligned bounding boxes, which may refuse an obstacle
    that only comes close to a corner.
    """
    from carote.robots.youbot_description import BASE_LINK_HEIGHT, HULL_SIZE

    half = np.asarray(HULL_SIZE, dtype=np.float64) / 2.0
    centre = np.asarray(table.center, dtype=np.float64)
    hull_centre = np.array([base[0], base[1], BASE_LINK_HEIGHT])
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    if table.type == "sphere":
        offset = centre - hull_centre
        cy, sy = math.cos(yaw), math.sin(yaw)
        local = np.array(
            [cy * offset[0] + sy * offset[1], -sy * offset[0] + cy * offset[1], offset[2]]
        )
        return float(np.linalg.norm(np.maximum(np.abs(local) - half, 0.0))) < table.size[0]
    hull_extent = np.array([c * half[0] + s * half[1], s * half[0] + c * half[1], half[2]])
    size = table.size
    extent = np.asarray(size if table.type == "box" else (size[0], size[0], size[1]))
    return bool(np.all(np.abs(centre - hull_centre) < hull_extent + extent))


def _check_controller(source: str, file: ScenarioFile, robot: MobileManipulator) -> None:
    """Apply ``[controller]``, build a controller with it and check the waypoints' limits.

    The waypoints are checked against the parameters' command limits unless those clamp
    commands.
    """
    from dataclasses import replace

    from carote.experiments.orbit import experiment_params
    from carote.teleop import OrbitCommand, OrbitController

    try:
        merged = replace(experiment_params(), **file.controller)
        OrbitController(robot, merged)
    except CaroteError as exc:
        raise ScenarioError(source, "controller", str(exc)) from None
    if merged.clamp_commands:
        return
    for index, w in enumerate(file.operator.waypoints):
        try:
            OrbitCommand(w.longitude_deg, w.latitude_deg, w.radius_m).validated(merged.limits)
        except CaroteError as exc:
            raise ScenarioError(
                source,
                f"operator.waypoints[{index}]",
                f"{exc} (the controller's limits; [controller] limits or clamp_commands change "
                "them)",
            ) from None


def scenario_reference() -> str:
    """The markdown table of every table and key of a scenario file (``docs/scenarios.md``).

    Returns:
        One row per key, sub-tables and rows inline, with kind, unit, default and valid range.
    """
    return markdown_table(ScenarioFile)
