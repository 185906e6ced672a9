"""Reproduction of the chapter-3 experiments: scripted orbit-mode teleoperation in MuJoCo.

A scenario (TOML, see :mod:`carote.experiments.orbit_scenarios`) gives the operator's waypoints
``[longitude_deg, latitude_deg, radius_m, duration_s]``, the target, optional obstacles, an optional
initial configuration, disturbances and controller overrides. :func:`run_orbit` closes the loop
(:class:`~carote.teleop.OrbitController` on :class:`~carote.sim.YoubotPlant`) and writes a PNG with
the thesis's rows (joint velocities, base twist, RCM error, tip error, manipulability), the raw time
series (``timeseries.npz``) and ``summary.json``.

A scenario file is checked in full before any work, against its declaration in
:mod:`carote.experiments.scenario_schema` (reference: ``docs/scenarios.md``); Ctrl-C or SIGTERM
stops a run at the end of the step under way and writes what was simulated
(:mod:`carote.experiments.interrupts`).
"""

from __future__ import annotations

import contextlib
import difflib
import math
import time
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.errors import ScenarioError, SchemaError
from carote.experiments._io import save_figure, save_npz, write_json
from carote.experiments.interrupts import StopRequest, interruption_marks
from carote.experiments.orbit_measures import LimitMonitor, chatter_measure, convergence_measure
from carote.experiments.orbit_scenarios import SCENARIOS
from carote.experiments.outputs import prepare_output_folder
from carote.experiments.scenario_schema import (
    FiltersTable,
    NetworkTable,
    ScenarioFile,
    check_scenario_file,
    check_timing,
    control_obstacles,
)
from carote.schema import read_table

if TYPE_CHECKING:
    from carote.control import LinkShape, Obstacle
    from carote.robots import MobileManipulator
    from carote.sim import DelayedChannel, LocalizationNoise, PlantState, YoubotPlant
    from carote.sim.camera_localization import CameraLocalizer
    from carote.teleop import OrbitCommand, OrbitController, OrbitParams
    from carote.teleop.command_playout import CommandPlayout
    from carote.teleop.delay_predictor import DelayPredictor
    from carote.teleop.reference_playout import ReferencePlayout
    from carote.teleop.reference_shaping import ReferenceShaper
    from carote.teleop.target_estimator import TargetEstimator
    from carote.validation import FloatArray

__all__ = [
    "Scenario",
    "builtin_scenario",
    "load_scenario",
    "parse_scenario",
    "run_orbit",
    "scenario_from_data",
    "scenario_from_file",
    "scripted_command",
]


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file.

    Attributes:
        name: Scenario name (a built-in's name or the file's stem).
        waypoints: ``(longitude [deg], latitude [deg], radius [m], duration [s])`` per waypoint.
        target: Target position in the world [m].
        initial_q: Initial configuration (default: the robot's home pose).
        obstacles: The scene's obstacles (:class:`carote.sim.SceneObstacle`).
        disturbances: Localization noise and channel disturbances, by name.
        controller: Controller parameters that override the experiment's.
        sweep: ``(parameter, times [s], values)`` of a parameter varied piecewise linearly.
        frames: Number of snapshots of the image strip (0: none).
        claim: What the thesis reports for the scenario ("" if nothing).
        source: The file (or text) it was read from, for error messages.
        network: Where the controller runs (``[network]``:
            :class:`~carote.experiments.scenario_schema.NetworkTable` fields; empty: defaults).
        filters: Target estimator and reference shaping (``[filters]``:
            :class:`~carote.experiments.scenario_schema.FiltersTable` fields; empty: none).
        localization: The ``[localization]`` table by key (source ``ground_truth`` or
            ``camera``, the camera's rate and resolution, the gates of its fixes).
        unseen_obstacles: Obstacles of the simulation that collide with the arm and that the
            controller is not given (:class:`carote.sim.SceneObstacle`).
    """

    name: str
    waypoints: tuple[tuple[float, float, float, float], ...]
    target: tuple[float, float, float] = (1.1, 0.0, 0.30)
    initial_q: tuple[float, ...] | None = None
    obstacles: tuple[Any, ...] = ()
    disturbances: dict[str, float] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    sweep: tuple[str, tuple[float, ...], tuple[float, ...]] | None = None
    frames: int = 0
    claim: str = ""
    source: str = ""
    network: dict[str, Any] = field(default_factory=dict)
    filters: dict[str, Any] = field(default_factory=dict)
    localization: dict[str, Any] = field(default_factory=dict)
    unseen_obstacles: tuple[Any, ...] = ()

    @property
    def duration_s(self) -> float:
        """Total scripted time [s]."""
        return float(sum(w[3] for w in self.waypoints))


def builtin_scenario(name: str) -> Scenario:
    """The built-in scenario ``name`` (:data:`~carote.experiments.orbit_scenarios.SCENARIOS`).

    Raises:
        ScenarioError: ``name`` is not a built-in scenario; the message suggests the closest
            name and lists them all.
    """
    if name not in SCENARIOS:
        close = difflib.get_close_matches(name, list(SCENARIOS), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ScenarioError(
            "--scenario",
            "",
            f"unknown built-in scenario {name!r}; {hint}built-in: {', '.join(SCENARIOS)}",
        )
    return load_scenario(name)


def scenario_from_file(path: str | Path, control_dt: float = 0.01) -> Scenario:
    """The scenario in the TOML file ``path`` (its suffix ``.toml``, any case), named by its stem.

    Raises:
        ScenarioError: The path does not end in ``.toml``, the file cannot be read, is not TOML
            or holds an invalid entry (see :func:`load_scenario`).
    """
    source = Path(path)
    if source.suffix.lower() != ".toml":
        raise ScenarioError(
            str(path),
            "",
            "a scenario file must end in .toml (built-in scenarios are named with --scenario: "
            f"{', '.join(SCENARIOS)})",
        )
    try:
        text = source.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise ScenarioError(str(path), "", f"cannot read the scenario file: {reason}") from exc
    return parse_scenario(text, source.stem, source.name, control_dt)


def load_scenario(source: str, name: str = "scenario", control_dt: float = 0.01) -> Scenario:
    """Parse a scenario: ``source`` is a built-in name, a path to a TOML file, or TOML text.

    Args:
        source: A name of :data:`~carote.experiments.orbit_scenarios.SCENARIOS`, a path ending
            in ``.toml`` (any case) or the TOML text itself.
        name: Name of a scenario given as text (built-ins and files are named after themselves).
        control_dt: The control period the scenario will run at [s] (waypoints last at least
            one).

    Returns:
        The parsed scenario, checked in full (:mod:`carote.experiments.scenario_schema`).

    Raises:
        ScenarioError: The file cannot be read, is not TOML, or holds an unknown table or key,
            a value of the wrong kind or out of range, or entries that contradict each other;
            the message names the file, the table, the index and the key.
    """
    if source in SCENARIOS:
        return parse_scenario(SCENARIOS[source], source, f"{source}.toml", control_dt)
    if source.lower().endswith(".toml"):
        return scenario_from_file(source, control_dt)
    return parse_scenario(source, name, name, control_dt)


def parse_scenario(text: str, name: str, source: str, control_dt: float = 0.01) -> Scenario:
    """The scenario in the TOML ``text``, checked in full before any work.

    Args:
        text: The TOML text.
        name: The scenario's name (output folder ``orbit_<name>``).
        source: What the text came from (a file name), first in every error message.
        control_dt: The control period [s].

    Returns:
        The scenario.

    Raises:
        ScenarioError: See :func:`load_scenario`.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"not valid TOML: {exc}") from exc
    return scenario_from_data(data, name, source, control_dt)


def scenario_from_data(data: object, name: str, source: str, control_dt: float = 0.01) -> Scenario:
    """The scenario in ``data``, a parsed scenario file (tables as mappings), checked in full.

    Args:
        data: The parsed file, e.g. what :func:`tomllib.loads` returns.
        name: The scenario's name (output folder ``orbit_<name>``).
        source: What the data came from (a file name), first in every error message.
        control_dt: The control period [s].

    Returns:
        The scenario.

    Raises:
        ScenarioError: See :func:`load_scenario`.
    """
    from carote.robots import youbot
    from carote.sim.scene import SceneObstacle

    try:
        file = read_table(ScenarioFile, data, source)
    except SchemaError as exc:
        raise ScenarioError(exc.source, exc.path, exc.problem) from None
    check_scenario_file(source, file, youbot(), control_dt)
    # The table as the file gives it (checked above); the run applies it to its own parameters.
    data_controller = data.get("controller", {}) if isinstance(data, dict) else {}
    sweep = file.sweep
    return Scenario(
        name,
        tuple(
            (w.longitude_deg, w.latitude_deg, w.radius_m, w.duration_s)
            for w in file.operator.waypoints
        ),
        file.target.position,
        file.robot.initial_q,
        tuple(SceneObstacle(o.type, o.center, o.size, o.name) for o in file.obstacles),
        asdict(file.disturbances),
        dict(data_controller),
        None if sweep is None else (sweep.parameter, sweep.times, sweep.values),
        file.render.frames,
        file.scenario.claim,
        source,
        asdict(file.network),
        asdict(file.filters),
        localization=asdict(file.localization),
        unseen_obstacles=tuple(
            SceneObstacle(o.type, o.center, o.size, o.name) for o in file.unseen_obstacles
        ),
    )


def scripted_command(scenario: Scenario, t: float) -> Any:
    """The scripted operator: hold the first waypoint, then ease (cosine) from one to the next."""
    from carote.teleop import OrbitCommand

    waypoints = scenario.waypoints
    elapsed = waypoints[0][3]
    previous = waypoints[0]
    if t <= elapsed:
        return OrbitCommand(*previous[:3])
    for waypoint in waypoints[1:]:
        if t <= elapsed + waypoint[3]:
            s = 0.5 - 0.5 * math.cos(math.pi * (t - elapsed) / waypoint[3])
            values = [a + s * (b - a) for a, b in zip(previous[:3], waypoint[:3], strict=True)]
            return OrbitCommand(*values)
        elapsed += waypoint[3]
        previous = waypoint
    return OrbitCommand(*previous[:3])


def experiment_params() -> OrbitParams:
    """Controller parameters of the chapter-3 experiments on the simulated youBot.

    The thesis's defaults and, as in its experiments, the wrist roll ``arm_joint_5`` not
    actuated and the orbit task split into the end effector's sagittal and transverse planes
    (``split_task``, section 3.2.4). Arm joints brake for their position limits as if their
    accelerations were bounded at 10 rad/s^2: the joint servos lag their commands (a 60 rad/s
    bandwidth against a 100 Hz controller), and a box from position and velocity limits alone
    lets a joint run into its limit at full speed and overshoot it by the servo's lag.
    """
    from carote.teleop import OrbitParams

    return OrbitParams(
        locked_joints=("arm_joint_5",), acceleration_limits=(10.0,) * 5, split_task=True
    )


def run_orbit(
    scenario: Scenario,
    out: str | Path,
    control_dt: float = 0.01,
    physics_dt: float = 0.002,
    progress: bool = True,
    frame_size: tuple[int, int] = (320, 240),
    robot_side_limits: bool = True,
    params: OrbitParams | None = None,
    record: str | Path | None = None,
    plot: bool = True,
) -> dict[str, Any]:
    """Run ``scenario`` and write its outputs under ``out/orbit_<name>/``; returns the summary.

    The folder gets ``orbit.png``, ``timeseries.npz``, ``summary.json``,
    ``controller_params.json`` (the parameters used) and, for image-strip scenarios,
    ``frames.png``. The folder is created (and checked writable) before the run starts.

    SIGINT (Ctrl-C) or SIGTERM stops the run at the end of the control step under way: what
    was simulated so far is written as usual and the summary says ``"interrupted": true`` and
    ``"interrupted_by"`` (the signal's name). A second SIGINT interrupts at once
    (:class:`KeyboardInterrupt`), writing nothing.

    Args:
        scenario: The scenario to run.
        out: Folder under which ``orbit_<name>/`` is written.
        control_dt: Control period [s].
        physics_dt: Physics time step of the MuJoCo plant [s].
        progress: Show a progress bar.
        frame_size: ``(width, height)`` of each image-strip snapshot [px].
        robot_side_limits: Pass each received command through the robot's own guard
            (:class:`carote.teleop.ServoGuard`): clipped at the plant's current state and turned
            into servo references that account for the servos' coupling and effort limits, so
            neither delayed commands nor the servos carry a joint past a limit.
        params: Controller parameters that the scenario's ``[controller]`` table starts from
            (default: :func:`experiment_params`).
        record: A folder to create with a rosbag2 (MCAP) recording of every step
            (:class:`carote.recording.RosbagRecorder`, extra ``record``); ``None``: none.
        plot: Draw ``orbit.png`` (a battery of runs leaves it out: it costs more than a short
            run).

    Returns:
        The summary (also written to ``summary.json``).

    Raises:
        ScenarioError: A waypoint shorter than ``control_dt``.
        OutputError: The output folder cannot be created or written to.
    """
    check_timing(scenario.source or scenario.name, [w[3] for w in scenario.waypoints], control_dt)
    folder = prepare_output_folder(Path(out) / f"orbit_{scenario.name}")
    with StopRequest() as stop:
        rig = _set_up(scenario, control_dt, physics_dt, params)
        recorder = None if record is None else _open_recorder(record, rig)
        with recorder or contextlib.nullcontext():
            log, counts, wall = _control_loop(
                rig, scenario, control_dt, progress, robot_side_limits, stop, recorder
            )
    arrays = log.arrays()
    summary = _summary(scenario, rig.plant.robot, arrays, counts, wall, stop.signal)
    if rig.camera is not None:
        rig.camera.close()
        summary["localization"] = rig.camera.summary()
        summary["camera_timing"] = rig.camera.timing()
    _write_outputs(folder, rig, scenario, arrays, summary, frame_size, plot)
    return summary


@dataclass(frozen=True)
class _Rig:
    """What one run needs besides the scenario: the plant, the controller and the channels.

    Attributes:
        plant: The MuJoCo youBot, reset to the scenario's initial configuration.
        params: The controller parameters (the scenario's overrides applied).
        controller: The orbit controller.
        links: Link shapes of the collision-avoidance and clearance terms.
        obstacles: The controller's model of the scene's obstacles.
        noise: Localization noise on the target's position.
        feedback: Channel of the plant's state to the controller (robot-side control with a
            remote camera: of the target fixes).
        commands: Channel of the controller's commands to the plant (robot-side control: of
            the operator's orbit references).
        network: The scenario's ``[network]`` table.
        predictor: Operator-side delay compensation (``None``: none).
        playout: Robot-side playout of the operator's references (``None``: operator-side).
        command_playout: Robot-side playout of an operator-side controller's commands
            (``None``: each command acts as it arrives).
        estimator: Target estimator (``None``: raw fixes).
        shaper: Rate limiter of the operator's reference (``None``: none).
        camera: The eye-in-hand localization of the target (``None``: ground truth + noise).
    """

    plant: YoubotPlant
    params: OrbitParams
    controller: OrbitController
    links: tuple[LinkShape, ...]
    obstacles: list[Obstacle]
    noise: LocalizationNoise
    feedback: DelayedChannel[Any]
    commands: DelayedChannel[Any]
    network: NetworkTable
    predictor: DelayPredictor | None
    playout: ReferencePlayout | None
    command_playout: CommandPlayout | None = None
    estimator: TargetEstimator | None = None
    shaper: ReferenceShaper | None = None
    camera: CameraLocalizer | None = None


def _set_up(
    scenario: Scenario, control_dt: float, physics_dt: float, params: OrbitParams | None
) -> _Rig:
    """Build the plant, the controller and the disturbance channels of ``scenario``."""
    from carote.control.link_shapes import link_shapes
    from carote.robots.youbot_description import LINK_SHAPES
    from carote.sim import DelayedChannel, LocalizationNoise, YoubotPlant, build_youbot_scene
    from carote.teleop import OrbitController, orbit_params_from_mapping
    from carote.teleop.command_playout import CommandPlayout, playout_latency
    from carote.teleop.delay_predictor import DelayPredictor
    from carote.teleop.reference_playout import DEFAULT_EXTRAPOLATION_S, ReferencePlayout
    from carote.teleop.reference_shaping import ReferenceShaper
    from carote.teleop.target_estimator import TargetEstimator

    # Unseen obstacles must collide with the arm (the controller does not know them); the
    # arm's capsules then collide with every obstacle of the scene, seen ones too.
    scene = build_youbot_scene(
        scenario.obstacles + scenario.unseen_obstacles,
        scenario.target,
        physics_dt,
        arm_collisions=bool(scenario.unseen_obstacles),
    )
    plant = YoubotPlant(scene, control_dt)
    robot = plant.robot
    plant.reset(robot.home() if scenario.initial_q is None else np.asarray(scenario.initial_q))
    merged = orbit_params_from_mapping(
        scenario.controller,
        experiment_params() if params is None else params,
    )
    links = link_shapes(LINK_SHAPES)
    obstacles = control_obstacles(scenario.obstacles)
    controller = OrbitController(robot, merged, links=links if obstacles else ())
    d = scenario.disturbances
    seed = int(d.get("seed", 0))
    noise = LocalizationNoise(
        d.get("localization_noise_m", 0.0), d.get("outlier_rate", 0.0), 0.05, 0.0, seed
    )
    delay, jitter, drop = d.get("delay_s", 0.0), d.get("jitter_s", 0.0), d.get("drop_rate", 0.0)
    network = NetworkTable(**scenario.network)
    command_playout = None
    if network.command_playout:
        latency = network.playout_delay_s
        command_playout = CommandPlayout(
            playout_latency(delay + jitter if latency is None else latency, 0.0, control_dt),
            control_dt,
        )
    predictor = None
    if network.compensation == "predictor":
        known = None if command_playout is None else command_playout.latency_s
        # Commands are needed back to the received state's stamp minus the downlink delay.
        history = max(2.0, 2.0 * (delay + jitter) + 2.0 * control_dt + (known or 0.0))
        predictor = DelayPredictor(robot, control_dt, downlink_delay_s=known, history_s=history)
    playout = None
    if network.architecture == "robot-side":
        latency = network.playout_delay_s
        playout = ReferencePlayout(
            delay + jitter + control_dt if latency is None else latency,
            extrapolation_s=(
                DEFAULT_EXTRAPOLATION_S
                if network.playout_extrapolation_s is None
                else network.playout_extrapolation_s
            ),
            limits=merged.limits,
        )
    filters = FiltersTable(**scenario.filters)
    estimator = None
    if filters.target == "kalman":
        sigma = filters.fix_sigma_m
        noise_sigma = max(float(d.get("localization_noise_m", 0.0)), 1e-3)
        estimator = TargetEstimator(noise_sigma if sigma is None else sigma)
    rates = filters.reference_rates
    shaper = None if rates is None else ReferenceShaper(*rates)
    return _Rig(
        plant,
        merged,
        controller,
        links,
        obstacles,
        noise,
        DelayedChannel(delay, jitter, drop, seed + 1),
        DelayedChannel(delay, jitter, drop, seed + 2),
        network,
        predictor,
        playout,
        command_playout,
        estimator,
        shaper,
        _camera(plant, scenario, control_dt),
    )


def _camera(plant: YoubotPlant, scenario: Scenario, control_dt: float) -> CameraLocalizer | None:
    """The eye-in-hand localization of ``[localization] source = "camera"`` (else ``None``)."""
    settings = dict(scenario.localization)
    if settings.pop("source", "ground_truth") != "camera":
        return None
    from carote.sim.camera_localization import CameraLocalizer, CameraSettings

    return CameraLocalizer(plant, CameraSettings(**settings), scenario.target, control_dt)


def _open_recorder(path: str | Path, rig: _Rig) -> Any:
    """A :class:`carote.recording.RosbagRecorder` of ``rig``'s robot writing ``path``."""
    from carote.recording import RosbagRecorder

    return RosbagRecorder(path, rig.plant.robot)


@dataclass
class _Counts:
    """The plant's limits at every physics step, and the steps the robot-side guard clipped."""

    limits: LimitMonitor
    robot_side_clips: int = 0


#: Cut-off of the logged clearance's pair search [m]: only the closest pair is wanted.
_NEAREST_M = 1e-9
#: Slack on a message's arrival time when the robot's playout buffer reads the channel [s]: a
#: command that arrives exactly at its slot (no jitter, a delay that is a multiple of the
#: period) must not miss it through the clock's rounding.
_ARRIVAL_TOLERANCE_S = 1e-9


class _Log:
    """The time series of one run, one entry per control step."""

    KEYS = ("t", "q", "u", "rcm", "tip", "w", "clearance", "scale", "swept", "self_distance")

    def __init__(self) -> None:
        from carote.control import nearest_distance
        from carote.kinematics import KinematicState
        from carote.teleop import orbit_position

        self.series: dict[str, list[Any]] = {k: [] for k in self.KEYS}
        self._state_type = KinematicState
        self._nearest_distance = nearest_distance
        self._orbit_position = orbit_position

    def record(
        self,
        rig: _Rig,
        t: float,
        state: PlantState,
        u: FloatArray,
        command: OrbitCommand,
        diagnostics: tuple[float, float, float],
    ) -> None:
        """Log the plant's state after a step that ended at time ``t`` [s].

        Args:
            rig: The run's plant, links and obstacles.
            t: Time at the end of the step [s].
            state: The plant's state at ``t``.
            u: The command applied during the step.
            command: The operator's command of the step.
            diagnostics: The controller's ``(manipulability, orbit scale, self distance [m])``
                (NaN where the controller did not run at that step).
        """
        robot = rig.plant.robot
        w, scale, self_distance = diagnostics
        kinematics = self._state_type(robot, state.q)  # one forward kinematics for both
        pose = kinematics.frame_pose("ee")
        offset = state.target - pose[:3, 3]
        z = pose[:3, 2]
        log = self.series
        log["t"].append(t)
        log["q"].append(state.q)
        log["u"].append(u)
        # np.linalg.norm of a vector is sqrt(v.dot(v)): the same dot, one call instead of five.
        line = offset - z * (z @ offset)
        log["rcm"].append(math.sqrt(line.dot(line)))
        tip = self._orbit_position(state.target, command) - pose[:3, 3]
        log["tip"].append(math.sqrt(tip.dot(tip)))
        log["w"].append(w)
        log["scale"].append(scale)
        log["self_distance"].append(self_distance)  # NaN unless the self-collision term is on
        if rig.obstacles:
            # The closest pair's exact distance (the others pruned by their lower bounds; no
            # witness points, no Jacobian): the minimum over every pair.
            log["clearance"].append(
                self._nearest_distance(kinematics, rig.links, rig.obstacles, _NEAREST_M)
            )

    def arrays(self) -> dict[str, FloatArray]:
        """The logged series as float arrays, less empty ones and an all-NaN ``self_distance``."""
        return {
            k: np.asarray(v, dtype=np.float64)
            for k, v in self.series.items()
            if v and not (k == "self_distance" and np.isnan(v).all())
        }


@dataclass(frozen=True)
class _RobotSideInputs:
    """What a robot-side controller has at one step: the operator's reference and a fix.

    Attributes:
        command: The newest orbit reference received from the operator.
        fix: The target's localized position [m] (``None``: not seen at this step).
    """

    command: OrbitCommand
    fix: FloatArray | None


def _estimated_target(rig: _Rig, stamp: float, q: FloatArray, fix_world: FloatArray) -> FloatArray:
    """The estimator's target after fusing a fix captured at ``stamp`` [s] in configuration ``q``.

    The simulated fix is given in the world; it is expressed in the camera (end-effector) frame
    of ``q``, as the detector would report it, and the estimator maps it back with the same
    kinematics.
    """
    from carote.kinematics import frame_pose

    assert rig.estimator is not None  # the caller checked
    pose = frame_pose(rig.plant.robot, q, "ee")
    fix_camera = pose[:3, :3].T @ (fix_world - pose[:3, 3])
    estimate: FloatArray = rig.estimator.update(stamp, fix_camera, pose).position
    return estimate


def _observed(rig: _Rig, target: FloatArray) -> FloatArray | None:
    """The target as the controller sees it (``None``: a dropout).

    The camera's estimate is already a measurement and passes as it is; the true target goes
    through the synthetic localization noise.
    """
    return target if rig.camera is not None else rig.noise.observe(target)


def _robot_side_inputs(
    rig: _Rig, t: float, state: PlantState, command: OrbitCommand
) -> tuple[float, _RobotSideInputs] | None:
    """Send the operator's reference (and, with a remote camera, the fix) and read what arrived.

    Returns:
        ``(send time of the reference [s], inputs)``, or ``None`` before the first reference
        arrives.
    """
    rig.commands.send(t, command)
    assert rig.playout is not None  # robot-side rigs have one
    for stamp, sent in rig.commands.arrivals(t):  # all of them: the playout buffer reorders
        rig.playout.push(stamp, sent)
    reference = rig.playout.sample(t)
    if rig.network.remote_camera:
        rig.feedback.send(t, state)
        arrived = rig.feedback.receive(t)
        fix = None if arrived is None else _observed(rig, arrived[1].target)
        if fix is not None and arrived is not None and rig.estimator is not None:
            fix = _estimated_target(rig, arrived[0], arrived[1].q, fix)
    else:
        fix = _observed(rig, state.target)
        if fix is not None and rig.estimator is not None:
            fix = _estimated_target(rig, t, state.q, fix)
    if reference is None:
        return None
    return reference[0], _RobotSideInputs(reference[1], fix)


def _control_loop(
    rig: _Rig,
    scenario: Scenario,
    control_dt: float,
    progress: bool,
    robot_side_limits: bool,
    stop: StopRequest,
    recorder: Any = None,
) -> tuple[_Log, _Counts, float]:
    """Close the loop for the scenario's duration, or until ``stop`` is requested.

    A ``recorder`` (:class:`carote.recording.RosbagRecorder`) is given every step's state and,
    when the run renders the eye-in-hand camera (``[localization] source = "camera"``), every
    frame it rendered (``/camera/image/compressed``, ``/camera/camera_info``).

    Returns:
        The log, the counts and the wall-clock time of the loop [s].
    """
    from carote.teleop import ServoGuard

    plant, controller, params = rig.plant, rig.controller, rig.params
    robot = plant.robot
    guard = ServoGuard(
        robot,
        control_dt,
        plant.physics_dt,
        plant.servo_bandwidth,
        params.acceleration_limits,
        effort_limits=plant.effort_limits,
    )
    steps = round(scenario.duration_s / control_dt)
    log = _Log()
    counts = _Counts(LimitMonitor(robot))
    started = time.perf_counter()
    iterator: Any = range(steps)
    if progress:
        from rich.progress import track

        iterator = track(iterator, description=f"orbit {scenario.name}")
    last_target = np.asarray(scenario.target, dtype=np.float64)
    for k in iterator:
        if stop.signal:
            break
        t = k * control_dt
        state = plant.state()
        if rig.camera is not None:  # the robot reports the target its camera localized
            state = rig.camera.localize(k, state)
            if recorder is not None and k % rig.camera.steps_per_frame == 0:
                recorder.write_image(t, rig.camera.last_image, rig.camera.K)
        command = scripted_command(scenario, t)
        if rig.shaper is not None:
            command = rig.shaper.step(command, control_dt)
        robot_side = rig.network.architecture == "robot-side"
        inputs, received = None, None
        if robot_side:  # fresh state here; the operator's reference (and fixes) come over
            inputs = _robot_side_inputs(rig, t, state, command)
        else:
            rig.feedback.send(t, state)
            received = rig.feedback.receive(t)
        scale = float("nan")
        w = float("nan")
        self_distance = float("nan")
        diagnostics = None
        if scenario.sweep is not None:
            parameter, times, values = scenario.sweep
            swept = float(np.interp(t, times, values))
            overrides: dict[str, Any] = {parameter: swept}
            controller.params = replace(params, **overrides)
            log.series["swept"].append(swept)
        if inputs is not None:
            seen = inputs[1].fix
            last_target = last_target if seen is None else seen
            out_step = controller.step(
                state.q, inputs[1].command, last_target, control_dt, t - inputs[0], rig.obstacles
            )
        elif received is not None:
            seen = _observed(rig, received[1].target)
            if seen is not None and rig.estimator is not None:
                seen = _estimated_target(rig, received[0], received[1].q, seen)
            # A dropout keeps the last fix here (the thesis noise study); a caller that
            # prefers to stop passes ``None`` on to the controller, which then holds still.
            last_target = last_target if seen is None else seen
            q_seen = received[1].q
            if rig.predictor is not None:  # where the robot will be when this command lands
                q_seen = rig.predictor.predict(t, received[0], q_seen).q
            out_step = controller.step(
                q_seen, command, last_target, control_dt, obstacles=rig.obstacles
            )
            rig.commands.send(t, out_step.u)
            if rig.predictor is not None:
                rig.predictor.record(t, out_step.u)
        if inputs is not None or received is not None:
            orbit_scale = out_step.diagnostics.orbit_scale
            scale = orbit_scale if math.isfinite(orbit_scale) else 0.0
            w = out_step.diagnostics.manipulability
            self_distance = out_step.diagnostics.self_distance_m
            diagnostics = out_step.diagnostics
        if robot_side:
            latest = (t, out_step.u) if inputs is not None else None
        elif rig.command_playout is None:
            latest = rig.commands.receive(t)
        else:  # every arrival buffered; the command whose slot this period is
            for stamp, sent in rig.commands.arrivals(t + _ARRIVAL_TOLERANCE_S):
                rig.command_playout.push(stamp, sent)
            latest = rig.command_playout.sample(t)
        u = (
            np.zeros(robot.n_u)
            if latest is None or t - latest[0] > params.command_timeout_s
            else latest[1]
        )
        if robot_side_limits:
            u, clipped = guard.limit(state.q, state.dq, u)
            counts.robot_side_clips += int(clipped)
        state = plant.step(u)
        counts.limits.check_period(plant.last_period)
        log.record(rig, t + control_dt, state, u, command, (w, scale, self_distance))
        if recorder is not None:
            recorder.write_plant_step(t + control_dt, state, u, command, diagnostics)
    return log, counts, time.perf_counter() - started


def _summary(
    scenario: Scenario,
    robot: MobileManipulator,
    arrays: dict[str, FloatArray],
    counts: _Counts,
    wall: float,
    interrupted_by: str = "",
) -> dict[str, Any]:
    """Errors after convergence, limit counts, clearance and manipulability of one run.

    Args:
        scenario: The scenario that ran.
        robot: The robot that ran it (its velocity limits scale the chatter threshold).
        arrays: Its time series (:meth:`_Log.arrays`).
        counts: Its limit violations and robot-side clips.
        wall: Wall-clock time of the control loop [s].
        interrupted_by: Name of the signal that stopped the run early ("" if it ran through).

    Returns:
        The summary (:mod:`carote.experiments.orbit_measures`): the RCM error from the start of
        the first second spent on the manifold (RCM and tip error below 5 mm) on, or over the
        whole run with ``converged = false``; limits checked on the plant's state at every
        physics step; the chatter of the applied commands.
    """
    marks = interruption_marks(interrupted_by)
    if interrupted_by:
        marks["planned_time_s"] = scenario.duration_s
    if "t" not in arrays:  # stopped before the first step
        return {
            "scenario": scenario.name,
            "thesis_claim": scenario.claim,
            "sim_time_s": 0.0,
            "wall_time_s": wall,
            **marks,
        }
    convergence = convergence_measure(arrays["t"], arrays["rcm"], arrays["tip"])
    chatter = chatter_measure(
        arrays["u"], robot.velocity_limit, robot.command_names, float(arrays["t"][-1])
    )
    w_valid = arrays["w"][np.isfinite(arrays["w"])]
    summary = {
        "scenario": scenario.name,
        "thesis_claim": scenario.claim,
        "converged": convergence.converged,
        "rcm_error_max_m": convergence.rcm_error_max_m,
        "rcm_error_rms_m": convergence.rcm_error_rms_m,
        "tip_error_final_m": float(arrays["tip"][-1]),
        "convergence_time_s": convergence.convergence_time_s,
        **counts.limits.summary(),
        "robot_side_clips": counts.robot_side_clips,
        **_network_marks(scenario),
        **(
            {"filters": scenario.filters}
            if FiltersTable(**scenario.filters) != FiltersTable()
            else {}
        ),
        "chatter_fraction": chatter.chatter_fraction,
        "rate_sign_changes_per_s": chatter.rate_sign_changes_per_s,
        "min_clearance_m": float(arrays["clearance"].min()) if "clearance" in arrays else None,
        "manipulability_start": float(w_valid[0]) if w_valid.size else None,
        "manipulability_end": float(w_valid[-1]) if w_valid.size else None,
        "sim_time_s": float(arrays["t"][-1]),
        "wall_time_s": wall,
        **marks,
    }
    if "swept" in arrays:
        summary.update(_sweep_summary(scenario, arrays))
    return summary


def _network_marks(scenario: Scenario) -> dict[str, Any]:
    """The ``[network]`` set-up of a run, for its summary (nothing for the default one)."""
    network = NetworkTable(**scenario.network)
    if network == NetworkTable():
        return {}
    return {
        "architecture": network.architecture,
        "compensation": network.compensation,
        "command_playout": network.command_playout,
    }


def _write_outputs(
    folder: Path,
    rig: _Rig,
    scenario: Scenario,
    arrays: dict[str, FloatArray],
    summary: dict[str, Any],
    frame_size: tuple[int, int],
    plot: bool = True,
) -> None:
    """Write the series, the plot (unless ``plot`` is false), the image strip and the JSONs.

    The image strip's times go into ``summary``.

    A run stopped before its first step writes only the JSONs.
    """
    if "t" not in arrays:
        write_json(folder / "summary.json", summary)
        write_json(folder / "controller_params.json", asdict(rig.params))
        return
    save_npz(folder / "timeseries.npz", arrays)
    if plot:
        _plot(arrays, rig.plant.robot, folder / "orbit.png", scenario.name)
    if scenario.frames:
        summary["frame_times_s"] = _image_strip(
            rig.plant, arrays, scenario, folder / "frames.png", frame_size
        )
    write_json(folder / "summary.json", summary)
    # The parameters the controller ran with (a swept field at its last value is in the series).
    write_json(folder / "controller_params.json", asdict(rig.params))


def _sweep_summary(scenario: Scenario, arrays: dict[str, Any]) -> dict[str, Any]:
    """Manipulability and tip-shoulder distance at the start and end of the swept interval."""
    assert scenario.sweep is not None
    parameter, times, values = scenario.sweep
    t = arrays["t"]
    # A run stopped early (interrupted) may end before the sweep does, or even starts.
    start = min(int(np.searchsorted(t, times[0])), len(t) - 1)
    end = min(int(np.searchsorted(t, times[-1])), len(t) - 1)
    w = arrays["w"]
    result: dict[str, Any] = {
        "swept_parameter": parameter,
        "swept_from": values[0],
        "swept_to": values[-1],
        "manipulability_sweep_start": float(w[start]),
        "manipulability_sweep_end": float(w[end]),
        "rcm_error_max_during_sweep_m": float(arrays["rcm"][start : end + 1].max()),
    }
    if "self_distance" in arrays:
        d = arrays["self_distance"]
        result["self_distance_sweep_start_m"] = float(d[start])
        result["self_distance_sweep_end_m"] = float(d[end])
    return result


def _image_strip(
    plant: Any, arrays: dict[str, Any], scenario: Scenario, path: Path, size: tuple[int, int]
) -> list[float]:
    """Snapshots at evenly spaced times, in columns (a), (b), ... as in figs. 3.11-3.13."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from carote.sim import render_configurations

    count = scenario.frames
    indices = np.linspace(0, len(arrays["t"]) - 1, count).round().astype(int)
    images = render_configurations(
        plant, [arrays["q"][i] for i in indices], scenario.target, width=size[0], height=size[1]
    )
    columns = min(count, 3)
    rows = -(-count // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.6 * rows), squeeze=False)
    for k, axis in enumerate(axes.flat):
        axis.axis("off")
        if k < count:
            axis.imshow(images[k])
            axis.set_title(f"({chr(97 + k)}) t = {arrays['t'][indices[k]]:.1f} s", fontsize=8)
    figure.suptitle(f"Orbit scenario {scenario.name}")
    save_figure(figure, path)
    plt.close(figure)
    return [float(arrays["t"][i]) for i in indices]


def _plot(arrays: dict[str, Any], robot: Any, path: Path, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, u = arrays["t"], arrays["u"]
    rows = 6 if "self_distance" in arrays else 5
    figure, axes = plt.subplots(rows, 1, figsize=(9, 2.2 * rows), sharex=True)
    for j in range(robot.n_a):
        axes[0].plot(t, u[:, j], label=robot.command_names[j])
    axes[0].set_ylabel("joint rates [rad/s]")
    for j in range(robot.n_a, robot.n_u):
        axes[1].plot(t, u[:, j], label=robot.command_names[j])
    axes[1].set_ylabel("base twist")
    axes[2].semilogy(t, np.maximum(arrays["rcm"], 1e-7))
    axes[2].set_ylabel("RCM error [m]")
    axes[3].semilogy(t, np.maximum(arrays["tip"], 1e-7))
    axes[3].set_ylabel("tip error [m]")
    axes[4].plot(t, arrays["w"])
    axes[4].set_ylabel("manipulability")
    axes[-1].set_xlabel("time [s]")
    if rows == 6:
        axes[5].plot(t, arrays["self_distance"], label="tip-shoulder distance")
        if "swept" in arrays:
            axes[5].plot(t, arrays["swept"], "--", label="threshold")
        axes[5].set_ylabel("self-collision [m]")
        axes[5].legend(fontsize=7)
    for axis in axes[:2]:
        axis.legend(fontsize=7, ncol=4)
    figure.suptitle(f"Orbit scenario {name}")
    save_figure(figure, path)
    plt.close(figure)
