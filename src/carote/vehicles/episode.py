"""An episode: the vehicle driven by an operator on a course, ground truth recorded every physics step.

Sample ``k`` (time ``t_k = k h``, ``h`` = :data:`~carote.vehicles.mjcf.PHYSICS_DT_S`, 1 kHz) holds
the state at the start of step ``k`` and what acted during it: the commanded and measured track
speeds, the flipper references, angles, rates and applied servo torques, the base pose and twist
(what an IMU and odometry give: position, orientation, body-frame linear and angular velocity), and
per flipper the contact force, the true external joint torque and the contact labels
(:mod:`carote.vehicles.contact_truth`).

The momentum observer's residual has a slot, ``residual_nm`` (NaN when no observer runs): pass any
object with ``reset(q, dq)`` and ``update(q, dq, tau) -> r`` (the interface of the dynamics issue's
``MomentumObserver``), e.g. one built on
``FloatingBaseDynamics(vehicle_pinocchio_model())`` observing :func:`flipper_names`. It receives
Pinocchio's ``(q, v)`` (:func:`mujoco_to_pinocchio_state`) and the four flipper torques;
``residual_nm[k]`` is its output after step ``k``, aligned with ``external_torque_nm[k]``. The
flipper rows of the momentum balance are exact for MuJoCo's ``implicitfast`` step: its implicit
term only touches the wheel rows (velocity servos), so ``S M_hat = S M`` on the flipper rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from carote.terrain.course import Course
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.contact_truth import (
    NORMAL_FORCE_FLOOR_N,
    FlipperContactWriter,
    debounce_labels,
)
from carote.vehicles.operator import DrivePlan, Operator
from carote.vehicles.parameters import ABSOLEM, VehicleParameters
from carote.vehicles.pinocchio_model import mujoco_to_pinocchio_state
from carote.vehicles.simulation import VehicleScene, VehicleSimulation, build_vehicle_scene

__all__ = ["DEBOUNCE_S", "FLIP_TILT_RAD", "EpisodeRecord", "ResidualSource", "run_episode"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Hold time [s] of the contact-label debouncer (ten samples at 1 kHz).
DEBOUNCE_S = 0.01
#: Tilt [rad] of the base's z axis beyond which the vehicle counts as flipped over (80 deg).
FLIP_TILT_RAD = math.radians(80.0)


class ResidualSource(Protocol):
    """What an episode needs of a residual generator (the momentum observer's interface)."""

    def reset(self, q: npt.ArrayLike, dq: npt.ArrayLike) -> None:
        """Start at the measured state (Pinocchio's q, v)."""

    def update(self, q: npt.ArrayLike, dq: npt.ArrayLike, tau: npt.ArrayLike) -> FloatArray:
        """Residual (4,) [N m] after a sample ending in (q, v) with flipper torques tau."""


@dataclass(frozen=True)
class EpisodeRecord:
    """Everything an episode recorded, one row per physics step (n samples).

    Attributes:
        time_s: Sample times [s], (n,).
        track_command_mps: Commanded belt speeds (left, right) [m/s], (n, 2).
        track_speed_mps: Measured belt speeds [m/s], (n, 2).
        flipper_reference_rad: Rate-limited flipper references [rad], (n, 4).
        flipper_angle_rad: Flipper angles [rad], (n, 4).
        flipper_rate_radps: Flipper rates [rad/s], (n, 4).
        flipper_torque_nm: Servo torques applied during the step [N m], (n, 4).
        base_position_m: Base position in the world [m], (n, 3).
        base_quaternion_wxyz: Base orientation, (n, 4).
        base_linear_velocity_mps: Base velocity in the base frame [m/s], (n, 3).
        base_angular_velocity_radps: Base angular velocity in the base frame [rad/s], (n, 3).
        contact_force_n: Contact force on each flipper's rims, world axes [N], (n, 4, 3).
        contact_normal_force_n: Summed normal force on each flipper's rims [N], (n, 4).
        external_torque_nm: True external torque at each flipper joint [N m], (n, 4).
        contact_raw: Raw contact label per flipper, (n, 4).
        contact: Debounced contact label per flipper, (n, 4).
        residual_nm: Observer residual per flipper [N m], (n, 4); NaN without an observer.
        course: Name of the course.
        seed: Episode seed (terrain and operator).
        plan: The operator's draws.
        flipper_profile: The flipper profile.
        dt_s: Physics step [s].
        status: ``"ok"``, ``"diverged"`` or ``"flipped"``.
        reason: What ended the episode early ("" when ``ok``).
        deepest_penetration_m: Deepest vehicle-terrain penetration over the episode [m].
        flipper_names: Column order of the flipper arrays.
    """

    time_s: FloatArray
    track_command_mps: FloatArray
    track_speed_mps: FloatArray
    flipper_reference_rad: FloatArray
    flipper_angle_rad: FloatArray
    flipper_rate_radps: FloatArray
    flipper_torque_nm: FloatArray
    base_position_m: FloatArray
    base_quaternion_wxyz: FloatArray
    base_linear_velocity_mps: FloatArray
    base_angular_velocity_radps: FloatArray
    contact_force_n: FloatArray
    contact_normal_force_n: FloatArray
    external_torque_nm: FloatArray
    contact_raw: BoolArray
    contact: BoolArray
    residual_nm: FloatArray
    course: str = ""
    seed: int = 0
    plan: DrivePlan = field(default_factory=lambda: DrivePlan(0, (0.0,), (0.0,), (0.0,)))
    flipper_profile: str = ""
    dt_s: float = 0.0
    status: str = "ok"
    reason: str = ""
    deepest_penetration_m: float = 0.0
    flipper_names: tuple[str, ...] = ()

    @property
    def samples(self) -> int:
        """Number of samples n."""
        return int(self.time_s.size)


#: Shapes (after the sample axis) of the columns filled step by step; the state columns and the
#: debounced ``contact`` are derived after the loop.
_COLUMN_SHAPES: dict[str, tuple[int, ...]] = {
    "time_s": (),
    "track_command_mps": (2,),
    "flipper_reference_rad": (4,),
    "flipper_torque_nm": (4,),
    "contact_force_n": (4, 3),
    "contact_normal_force_n": (4,),
    "external_torque_nm": (4,),
    "contact_raw": (4,),
    "residual_nm": (4,),
}


def _tilt(quaternion: FloatArray) -> float:
    x, y = float(quaternion[1]), float(quaternion[2])
    return math.acos(min(max(1.0 - 2.0 * (x * x + y * y), -1.0), 1.0))


def _yaw_of(w: float, x: float, y: float, z: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _nose_up_of(w: float, x: float, y: float, z: float) -> float:
    """Pitch [rad], positive nose up: minus the rotation about the base's y axis (Z-Y-X angles)."""
    return -math.asin(min(max(2.0 * (w * y - z * x), -1.0), 1.0))


def _state_columns(
    scene: VehicleScene, params: VehicleParameters, qpos: FloatArray, qvel: FloatArray
) -> dict[str, FloatArray]:
    """The recorded state columns from MuJoCo's (qpos, qvel) rows at the samples' starts.

    The base's linear velocity goes into the base frame as
    :func:`~carote.vehicles.pinocchio_model.mujoco_to_pinocchio_state` does it (the same
    arithmetic, row by row), the belt speed is the mean track-wheel rate times the rim radius.
    """
    norm = np.sqrt(np.sum(qpos[:, 3:7] * qpos[:, 3:7], axis=1))
    w, x, y, z = (qpos[:, 3 + i] / norm for i in range(4))
    a, b, c = qvel[:, 0], qvel[:, 1], qvel[:, 2]
    linear = np.empty((qpos.shape[0], 3))
    linear[:, 0] = (
        (1.0 - 2.0 * (y * y + z * z)) * a + 2.0 * (x * y + w * z) * b + 2.0 * (x * z - w * y) * c
    )
    linear[:, 1] = (
        2.0 * (x * y - w * z) * a + (1.0 - 2.0 * (x * x + z * z)) * b + 2.0 * (y * z + w * x) * c
    )
    linear[:, 2] = (
        2.0 * (x * z + w * y) * a + 2.0 * (y * z - w * x) * b + (1.0 - 2.0 * (x * x + y * y)) * c
    )
    track_dof = np.asarray(scene.track_wheel_dof, dtype=np.intp)  # (2, wheels per track)
    wheel_scale = params.track_wheel_radius_m / track_dof.shape[1]
    return {
        "track_speed_mps": wheel_scale * qvel[:, track_dof].sum(axis=2),
        "flipper_angle_rad": qpos[:, list(scene.flipper_qpos)],
        "flipper_rate_radps": qvel[:, list(scene.flipper_dof)],
        "base_position_m": qpos[:, :3].copy(),
        "base_quaternion_wxyz": qpos[:, 3:7].copy(),
        "base_linear_velocity_mps": linear,
        "base_angular_velocity_radps": qvel[:, 3:6].copy(),
    }


def run_episode(
    course: Course,
    seed: int,
    duration_s: float | None = None,
    residual: ResidualSource | None = None,
    params: VehicleParameters = ABSOLEM,
    force_floor_n: float = NORMAL_FORCE_FLOOR_N,
    start_x_m: float = 0.0,
) -> EpisodeRecord:
    """Drive ``course`` for ``duration_s`` (default: the course's) and record it.

    Args:
        course: The course (its ``drive`` table sets the operator's ranges and flipper profile).
        seed: Seed of the terrain's random parts and of the operator's draws.
        duration_s: Episode length [s]; None takes ``course.drive.duration_s``.
        residual: Optional residual generator (see the module docstring).
        params: The vehicle.
        force_floor_n: Normal-force floor [N] of the raw contact label.
        start_x_m: Start position [m] of the base along the course (0: its start; the benchmark
            starts ahead of a course's first obstacle).

    Returns:
        The record; an episode that diverges or flips over ends there, with ``status`` and
        ``reason`` saying so and the samples up to that point.
    """
    import mujoco

    scene = build_vehicle_scene(course, seed=seed, params=params, start_x_m=start_x_m)
    sim = VehicleSimulation(scene)
    model, data = scene.model, sim.data
    operator = Operator(scene.grid, seed, params)
    dt = sim.dt_s
    n = round((course.drive.duration_s if duration_s is None else duration_s) / dt)
    flipper_of_geom = np.full(model.ngeom, -1, dtype=np.intp)  # type: ignore[attr-defined]
    for index, geoms in enumerate(scene.flipper_geoms):
        flipper_of_geom[list(geoms)] = index
    # one preallocated buffer per column, filled row by row (no per-step lists or stacking);
    # the state columns come from whole-state logs after the loop
    buffers: dict[str, npt.NDArray[Any]] = {
        name: np.zeros((n, *shape), dtype=np.bool_ if name == "contact_raw" else np.float64)
        for name, shape in _COLUMN_SHAPES.items()
    }
    qpos_log = np.zeros((n, model.nq))  # type: ignore[attr-defined]
    qvel_log = np.zeros((n, model.nv))  # type: ignore[attr-defined]
    time_s, command_mps = buffers["time_s"], buffers["track_command_mps"]
    reference_rad, torque_nm = buffers["flipper_reference_rad"], buffers["flipper_torque_nm"]
    force_n, normal_n = buffers["contact_force_n"], buffers["contact_normal_force_n"]
    external_nm, raw = buffers["external_torque_nm"], buffers["contact_raw"]
    residual_nm = buffers["residual_nm"]
    residual_nm[:] = np.nan
    write_contact = FlipperContactWriter(
        model, flipper_of_geom, scene.flipper_dof, force_floor_n
    ).write

    if residual is not None:
        residual.reset(*mujoco_to_pinocchio_state(data.qpos, data.qvel))
    status, reason, deepest = "ok", "", 0.0
    # MuJoCo resets the state (silently, to the model's qpos0) when the accelerations blow up
    bad_acceleration = data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
    samples = 0
    for k in range(n):
        row = qpos_log[k]
        row[:] = data.qpos
        qvel_log[k] = data.qvel
        # plain floats for the operator (numpy scalars cost more in its scalar arithmetic)
        px, py, _, w, x, y, z = row[:7].tolist()
        now = float(data.time)
        command = operator.command(now, px, py, _yaw_of(w, x, y, z), _nose_up_of(w, x, y, z), dt)
        tracks = command.tracks
        time_s[k] = now
        command_mps[k] = (tracks.left_mps, tracks.right_mps)
        sim.step(command)
        reference_rad[k] = sim.limiter.reference_rad
        torque_nm[k] = sim.flipper_torque_nm
        depth = write_contact(data, force_n[k], normal_n[k], external_nm[k], raw[k])
        deepest = max(deepest, depth)
        samples = k + 1
        qpos, qvel = data.qpos, data.qvel
        if not (math.isfinite(qpos @ qpos) and math.isfinite(qvel @ qvel)):
            status, reason = "diverged", f"non-finite state after t = {data.time:.3f} s"
        elif bad_acceleration.number > 0:
            status, reason = (
                "diverged",
                f"unstable accelerations (reset by MuJoCo) at t = {data.time:.3f} s",
            )
        elif _tilt(qpos[3:7]) > FLIP_TILT_RAD:
            status, reason = "flipped", f"base tilted past 80 deg at t = {data.time:.3f} s"
        if status != "ok":
            break
        if residual is not None:  # Pinocchio's (q, v) of the next sample
            state = mujoco_to_pinocchio_state(qpos, qvel)
            residual_nm[k] = residual.update(*state, sim.flipper_torque_nm)
    arrays = {name: buffer[:samples] for name, buffer in buffers.items()}
    arrays.update(_state_columns(scene, params, qpos_log[:samples], qvel_log[:samples]))
    arrays["contact"] = debounce_labels(arrays["contact_raw"], DEBOUNCE_S, dt)
    return EpisodeRecord(
        **arrays,
        course=course.name,
        seed=seed,
        plan=operator.plan,
        flipper_profile=course.drive.flipper_profile,
        dt_s=dt,
        status=status,
        reason=reason,
        deepest_penetration_m=deepest,
        flipper_names=flipper_names(),
    )
