r"""The flipper identification experiment: the vehicle on its tracks, flippers swinging in the air.

Protocol (what a user can do with the real robot and no extra equipment):

- The vehicle stands on its tracks on flat ground, tracks commanded to zero speed. A stand under
  the chassis would hold the base still, but it is equipment a field robot's user seldom has, and
  on the tracks the chassis rocks as the flippers swing: the recording then carries the base
  motion the observer sees in the episodes (its pose and twist are recorded, as an IMU and
  odometry give them).
- The four flippers follow finite Fourier series (Swevers et al. 1997,
  :class:`~carote.identification.FourierTrajectory`) within :data:`EXCITATION_RANGE_RAD`, where
  no rim reaches the ground (the belt tapers from 89 mm at the pivot to 29 mm at the tip, so a
  level flipper, the lower bound, clears the ground: its tip rim is 6 cm above it), at rates
  below 90 % of the rate limit. The flipper servos (PD, :class:`FlipperServo`) track them; the
  torque they apply is what a motor-current reading measures.
- Coefficients: the best-conditioned of :data:`EXCITATION_DRAWS` seeded random draws, each scaled
  into the limits by the trajectory's amplitude bounds (a cheap stand-in for the arm's optimized
  excitation, which is written for a :class:`~carote.robots.MobileManipulator`).

Sensors (:class:`~carote.identification.MeasurementNoise`): quantized flipper encoders and noisy
flipper torque readings; the base pose and twist and the wheel rates are MuJoCo's, as the
episodes give them to the observer. :func:`flipper_samples` filters the recording as the arm
experiment does (:mod:`carote.identification.samples`): zero-phase low-pass and
Savitzky-Golay derivatives of the states, then *parallel filtering* (the regressor evaluated at
the physics rate and low-passed with the very filter the torques get), decimation, and the start-up
transient dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import CaroteError, ConfigurationError
from carote.identification.fourier_trajectory import FourierTrajectory
from carote.identification.mujoco_experiment import MeasurementNoise
from carote.identification.signal_processing import differentiate, zero_phase_lowpass
from carote.terrain.course import parse_course
from carote.vehicles.commands import TrackSpeeds, VehicleCommand
from carote.vehicles.flipper_base_parameters import (
    EXCITATION_RANGE_RAD,
    flipper_base_parameters,
    stacked_at_rest,
)
from carote.vehicles.flipper_regressor import FlipperRegressor
from carote.vehicles.parameters import ABSOLEM, VehicleParameters
from carote.vehicles.pinocchio_model import mujoco_to_pinocchio_state
from carote.vehicles.simulation import VehicleSimulation, build_vehicle_scene

__all__ = [
    "EXCITATION_DRAWS",
    "EXCITATION_PERIOD_S",
    "EXCITATION_RANGE_RAD",
    "EXTERNAL_TORQUE_FLOOR_NM",
    "NOISE_LEVELS",
    "SATURATED_SHARE_LIMIT",
    "ExperimentViolationError",
    "FlipperRecording",
    "FlipperSamples",
    "check_flipper_recording",
    "flipper_excitation",
    "flipper_noise",
    "flipper_samples",
    "record_flipper_experiment",
]

FloatArray = npt.NDArray[np.float64]

#: Period [s] of the excitation (fundamental 0.1 Hz) and its number of harmonics.
EXCITATION_PERIOD_S = 5.0
EXCITATION_HARMONICS = 4
#: Share of the flipper rate limit the excitation may use (the rate limiter must not clip it).
RATE_SHARE = 0.9
#: Seeded coefficient draws the excitation picks the best-conditioned one from.
EXCITATION_DRAWS = 8
#: Start-up transient [s] dropped from a recording (the vehicle settling on its tracks).
SETTLE_S = 2.0
#: Largest external flipper torque [N m] a valid run may show: above it a flipper touched the
#: terrain, and the contact torque, which the regressor does not model, would enter the fit.
#: (Contact-free runs show exactly 0; the floor is far below the 0.25 N m sensor noise.)
EXTERNAL_TORQUE_FLOOR_NM = 1e-3
#: Largest share of samples with some flipper torque at its effort limit a valid run may show:
#: a saturated servo applies less than it commands, and the excitation is no longer tracked.
SATURATED_SHARE_LIMIT = 0.01
#: Named sensor qualities of ``carote contact identify --noise``.
NOISE_LEVELS = ("none", "default", "high")

#: A flat pad large enough for the vehicle standing still.
_PAD = parse_course(
    '[[segment]]\ntype = "flat"\nlength_m = 3.0\n[drive]\nspeed_mps = [0.0, 0.0]\n'
    'flipper_profile = "stretched"\nduration_s = 1.0\n',
    "identification_pad",
)


def flipper_noise(level: str, params: VehicleParameters = ABSOLEM) -> MeasurementNoise:
    """Sensor noise of a named quality (``"none"``, ``"default"``, ``"high"``).

    ``"default"``: one count of a 4096-count motor encoder behind a 1:100 gear
    (``2 pi / 409600`` = 1.5e-5 rad) and torque readings noisy at 1 % of the effort limit
    (0.25 N m for the default table; an assumption, as for the arm). ``"high"``: ten times the
    encoder step and 3 % of the effort limit.

    Raises:
        ConfigurationError: An unknown level (names the valid ones).
    """
    if level not in NOISE_LEVELS:
        raise ConfigurationError(f"--noise must be one of {', '.join(NOISE_LEVELS)}, got {level!r}")
    step = 2.0 * math.pi / (4096 * 100)
    effort = params.flipper_effort_limit_nm
    if level == "none":
        return MeasurementNoise(0.0, np.zeros(4))
    if level == "default":
        return MeasurementNoise(step, np.full(4, 0.01 * effort))
    return MeasurementNoise(10.0 * step, np.full(4, 0.03 * effort))


def _scaled_draw(rng: np.random.Generator, params: VehicleParameters) -> FourierTrajectory:
    low, high = EXCITATION_RANGE_RAD
    half_span = 0.5 * (high - low)
    sine = rng.standard_normal((4, EXCITATION_HARMONICS))
    cosine = rng.standard_normal((4, EXCITATION_HARMONICS))
    raw = FourierTrajectory(EXCITATION_PERIOD_S, np.full(4, 0.5 * (low + high)), sine, cosine)
    position, rate, _ = raw.amplitude_bounds()
    scale = np.minimum(half_span / position, RATE_SHARE * params.flipper_rate_limit_radps / rate)
    return FourierTrajectory(
        EXCITATION_PERIOD_S, raw.offset, sine * scale[:, None], cosine * scale[:, None]
    )


def flipper_excitation(
    regressor: FlipperRegressor, seed: int, params: VehicleParameters = ABSOLEM
) -> FourierTrajectory:
    """The excitation of the module docstring: the best-conditioned of the seeded draws.

    A draw's condition number is that of the base regressor (the columns the flipper motion
    reveals, :func:`~carote.vehicles.flipper_base_parameters.flipper_base_parameters`) over one period,
    the base held level and still.

    Args:
        regressor: The flippers' regressor.
        seed: Seed of the draws (>= 0).
        params: The vehicle (rate limit).
    """
    rng = np.random.default_rng(seed)
    base = flipper_base_parameters(regressor)
    time = np.linspace(0.0, EXCITATION_PERIOD_S, 200, endpoint=False)
    best: tuple[float, FourierTrajectory] | None = None
    for _ in range(EXCITATION_DRAWS):
        trajectory = _scaled_draw(rng, params)
        Y = base.reduce(stacked_at_rest(regressor, *trajectory.evaluate(time)))
        sigma = np.linalg.svd(Y, compute_uv=False)
        cond = float(sigma[0] / max(sigma[-1], 1e-300))
        if best is None or cond < best[0]:
            best = (cond, trajectory)
    assert best is not None  # EXCITATION_DRAWS >= 1
    return best[1]


@dataclass(frozen=True)
class FlipperRecording:
    """One run of the experiment at the physics rate (row ``k`` at ``t = k dt``).

    Attributes:
        dt_s: Sample period (the physics step) [s].
        q: Pinocchio configuration at the start of each step ``(N, nq)``, flipper angles exact.
        v: Pinocchio velocity at the start of each step ``(N, nv)`` (exact).
        flipper_angle_measured_rad: Encoder readings of the flipper angles ``(N, 4)`` [rad].
        torque_measured_nm: Torque readings of the flippers ``(N, 4)`` [N m].
        torque_applied_nm: Torques the servos applied ``(N, 4)`` [N m].
        flipper_reference_rad: The trajectory ``(N, 4)`` [rad].
        external_torque_max_nm: Largest true external flipper torque (a terrain contact) [N m];
            0 when the flippers stayed clear.
        base_pitch_rate_rms_radps: RMS base pitch rate [rad/s] (how much the chassis rocked).
        saturated: Share of samples with some flipper torque at its effort limit.
    """

    dt_s: float
    q: FloatArray
    v: FloatArray
    flipper_angle_measured_rad: FloatArray
    torque_measured_nm: FloatArray
    torque_applied_nm: FloatArray
    flipper_reference_rad: FloatArray
    external_torque_max_nm: float
    base_pitch_rate_rms_radps: float
    saturated: float


def record_flipper_experiment(
    trajectory: FourierTrajectory,
    duration_s: float,
    noise: MeasurementNoise,
    seed: int,
    params: VehicleParameters = ABSOLEM,
) -> FlipperRecording:
    """Run the protocol of the module docstring in MuJoCo for ``duration_s`` [s].

    Args:
        trajectory: Flipper trajectories (4 joints, in :func:`flipper_names` order).
        duration_s: Simulated time [s] (> the settling time plus a second).
        noise: Sensor noise (4 torque levels).
        seed: Seed of the sensor noise.
        params: The vehicle (the plant).

    Raises:
        ConfigurationError: A trajectory not of 4 joints, a noise of another size, or a duration
            too short.
    """
    from carote.vehicles.contact_truth import NORMAL_FORCE_FLOOR_N, write_flipper_contact

    if trajectory.n_joints != 4 or noise.torque_std.size != 4:
        raise ConfigurationError(
            f"the flipper experiment needs 4 joints and 4 torque noise levels, got "
            f"{trajectory.n_joints} and {noise.torque_std.size}"
        )
    duration = check.scalar("duration_s", duration_s, minimum=0.0, strict=True)
    if duration < SETTLE_S + 1.0:
        raise ConfigurationError(
            f"--duration must be at least {SETTLE_S + 1.0} s (settling plus one second), "
            f"got {duration}"
        )
    scene = build_vehicle_scene(_PAD, seed=0, params=params, start_x_m=1.5)
    dt = float(scene.model.opt.timestep)  # type: ignore[attr-defined]
    steps = round(duration / dt)
    reference, _, _ = trajectory.evaluate(np.arange(steps) * dt)
    sim = VehicleSimulation(scene, initial_flippers_rad=reference[0])
    model, data = scene.model, sim.data
    flipper_of_geom = np.full(model.ngeom, -1, dtype=np.intp)  # type: ignore[attr-defined]
    for index, geoms in enumerate(scene.flipper_geoms):
        flipper_of_geom[list(geoms)] = index
    pin_q0, pin_v0 = mujoco_to_pinocchio_state(data.qpos, data.qvel)
    q = np.empty((steps, pin_q0.size))
    v = np.empty((steps, pin_v0.size))
    applied = np.empty((steps, 4))
    force, normal, external = np.zeros((4, 3)), np.zeros(4), np.zeros(4)
    raw = np.zeros(4, dtype=bool)
    external_max, saturated = 0.0, 0
    still = TrackSpeeds(0.0, 0.0)
    for k in range(steps):
        q[k], v[k] = mujoco_to_pinocchio_state(data.qpos, data.qvel)
        target = reference[k]
        sim.step(VehicleCommand(still, (target[0], target[1], target[2], target[3])))
        applied[k] = sim.flipper_torque_nm
        saturated += bool(sim.flipper_saturated.any())
        write_flipper_contact(
            model, data, flipper_of_geom, list(scene.flipper_dof), NORMAL_FORCE_FLOOR_N,
            force, normal, external, raw,
        )  # fmt: skip
        external_max = max(external_max, float(np.max(np.abs(external))))
    rng = np.random.default_rng(seed)
    angles = q[:, list(scene.flipper_qpos)]  # Pinocchio's q keeps MuJoCo's joint addresses
    if noise.encoder_resolution > 0.0:
        angles = np.round(angles / noise.encoder_resolution) * noise.encoder_resolution
    measured = applied + rng.standard_normal(applied.shape) * noise.torque_std
    return FlipperRecording(
        dt_s=dt,
        q=q,
        v=v,
        flipper_angle_measured_rad=angles,
        torque_measured_nm=measured,
        torque_applied_nm=applied,
        flipper_reference_rad=reference,
        external_torque_max_nm=external_max,
        base_pitch_rate_rms_radps=float(np.sqrt(np.mean(v[:, 4] ** 2))),
        saturated=saturated / max(steps, 1),
    )


class ExperimentViolationError(CaroteError):
    """A recording broke the protocol (a flipper touched the terrain, or the motors saturated)."""


def check_flipper_recording(recording: FlipperRecording, run: str = "identification") -> None:
    """Refuse a recording outside the protocol of the module docstring.

    Args:
        recording: The run.
        run: Its name in the message (``"identification"`` or ``"validation"``).

    Raises:
        ExperimentViolationError: The largest external flipper torque is above
            :data:`EXTERNAL_TORQUE_FLOOR_NM`, or the saturated share above
            :data:`SATURATED_SHARE_LIMIT` (the message names the value and the bound).
    """
    if not recording.external_torque_max_nm <= EXTERNAL_TORQUE_FLOOR_NM:
        raise ExperimentViolationError(
            f"the {run} run's flippers touched the terrain: largest external flipper torque "
            f"{recording.external_torque_max_nm:.4g} N m, above the floor of "
            f"{EXTERNAL_TORQUE_FLOOR_NM:g} N m; keep the excitation clear of the ground"
        )
    if not recording.saturated <= SATURATED_SHARE_LIMIT:
        raise ExperimentViolationError(
            f"the {run} run's flipper motors saturated on {recording.saturated:.2%} of the "
            f"samples, above the limit of {SATURATED_SHARE_LIMIT:.0%}; excite less hard"
        )


@dataclass(frozen=True)
class FlipperSamples:
    """Filtered, decimated samples of a recording, ready for a regression.

    Attributes:
        Y: Parallel-filtered regressor ``(N, 4, n_parameters)``.
        tau: Filtered torque readings ``(N, 4)`` [N m].
        dt_s: Sample period after decimation [s].
    """

    Y: FloatArray
    tau: FloatArray
    dt_s: float

    @property
    def count(self) -> int:
        """Number of samples ``N``."""
        return int(self.tau.shape[0])


def flipper_samples(
    recording: FlipperRecording,
    regressor: FlipperRegressor,
    cutoff_hz: float = 2.0,
    state_cutoff_hz: float = 20.0,
    derivative_window_s: float = 0.05,
    decimation: int = 10,
) -> FlipperSamples:
    """Samples of the module docstring's processing.

    Args:
        recording: The raw recording.
        regressor: The flippers' regressor.
        cutoff_hz: Low-pass cut-off of the torques and the regressor's columns [Hz] (the
            excitation's highest harmonic is 0.3 Hz).
        state_cutoff_hz: Low-pass cut-off of the states before differentiation [Hz].
        derivative_window_s: Savitzky-Golay window [s].
        decimation: Keep one sample in ``decimation``.

    Raises:
        ConfigurationError: A bad decimation or filter setting (from the filters).
    """
    if decimation < 1:
        raise ConfigurationError(f"decimation must be >= 1, got {decimation}")
    dt = recording.dt_s
    q = recording.q.copy()
    v = recording.v.copy()
    columns_q = regressor.flipper_q_index
    columns_v = regressor.flipper_columns
    angles = zero_phase_lowpass(recording.flipper_angle_measured_rad, dt, state_cutoff_hz)
    q[:, columns_q] = angles
    v_smooth = zero_phase_lowpass(v, dt, state_cutoff_hz)
    a = differentiate(v_smooth, dt, 1, derivative_window_s)
    v[:, columns_v] = differentiate(angles, dt, 1, derivative_window_s)
    a[:, columns_v] = differentiate(angles, dt, 2, derivative_window_s)
    count = q.shape[0]
    p = regressor.per_flipper
    blocks = np.empty((count, 4, p))
    for k in range(count):
        Y = regressor.evaluate(q[k], v[k], a[k])
        for i in range(4):
            blocks[k, i] = Y[i, i * p : (i + 1) * p]
    filtered = zero_phase_lowpass(blocks.reshape(count, -1), dt, cutoff_hz).reshape(count, 4, p)
    tau = zero_phase_lowpass(recording.torque_measured_nm, dt, cutoff_hz)
    start = round(SETTLE_S / dt)
    end = count - round(0.5 / dt)  # the filters' end effects
    keep = slice(start, end, decimation)
    Y_full = np.zeros((filtered[keep].shape[0], 4, regressor.n_parameters))
    for i in range(4):
        Y_full[:, i, i * p : (i + 1) * p] = filtered[keep][:, i]
    return FlipperSamples(Y_full, tau[keep], dt * decimation)
