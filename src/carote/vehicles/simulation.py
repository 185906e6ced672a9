"""The vehicle on a terrain course in MuJoCo: commands in, the applied flipper torques and state out.

:func:`build_vehicle_scene` compiles the vehicle's MJCF with a course's heightfield and riser boxes;
:class:`VehicleSimulation` steps it at :data:`~carote.vehicles.mjcf.PHYSICS_DT_S`: each step it
turns the track speeds into pseudo-wheel velocity targets (omega = v / r per rim), advances the
flipper references under the rate limit, computes the flipper servo torques and applies them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote.errors import ModelError
from carote.terrain.course import Course
from carote.terrain.heightfield import TerrainGrid, add_terrain_to_spec, build_terrain_grid
from carote.vehicles._control_kernel import flipper_control_kernel
from carote.vehicles.body_tree import flipper_names, vehicle_body_tree
from carote.vehicles.commands import FlipperRateLimiter, VehicleCommand
from carote.vehicles.flipper_servo import FlipperServo
from carote.vehicles.mjcf import TERRAIN_CONAFFINITY, TERRAIN_CONTYPE, vehicle_mjcf
from carote.vehicles.parameters import ABSOLEM, VehicleParameters

__all__ = ["VehicleScene", "VehicleSimulation", "build_vehicle_scene"]

FloatArray = npt.NDArray[np.float64]

#: Gap [m] between the lowest rim and the ground at the start.
START_GAP_M = 0.003


@dataclass(frozen=True)
class VehicleScene:
    """A compiled scene and the indices the simulation needs.

    Attributes:
        model: The ``mujoco.MjModel``.
        grid: The terrain grid it was built from.
        params: The vehicle parameters.
        flipper_qpos: qpos addresses of the four flippers.
        flipper_dof: qvel addresses of the four flippers.
        flipper_actuators: Actuator ids of the four flipper motors.
        wheel_actuators: Actuator ids of the pseudo-wheel servos.
        wheel_side: For each wheel servo, 0 (left) or 1 (right).
        wheel_radius_m: For each wheel servo, the rim radius [m].
        track_wheel_dof: qvel addresses of the track wheels, (2, n) left then right.
        flipper_geoms: For each flipper, the geom ids of its rims.
        rim_geoms: Geom ids of all rims (tracks and flippers).
        terrain_geoms: Geom ids of the heightfield and the riser boxes.
    """

    model: object
    grid: TerrainGrid
    params: VehicleParameters
    flipper_qpos: tuple[int, ...]
    flipper_dof: tuple[int, ...]
    flipper_actuators: tuple[int, ...]
    wheel_actuators: tuple[int, ...]
    wheel_side: tuple[int, ...]
    wheel_radius_m: tuple[float, ...]
    track_wheel_dof: tuple[tuple[int, ...], tuple[int, ...]]
    flipper_geoms: tuple[tuple[int, ...], ...]
    rim_geoms: tuple[int, ...]
    terrain_geoms: tuple[int, ...]


def build_vehicle_scene(
    course: Course, seed: int = 0, params: VehicleParameters = ABSOLEM, start_x_m: float = 0.0
) -> VehicleScene:
    """Compile the vehicle on ``course`` (terrain seeded by ``seed``), base frame over ``start_x_m``.

    Args:
        course: The course.
        seed: Seed of the course's random parts.
        params: The vehicle.
        start_x_m: Start position [m] of the base along the course.
    """
    import mujoco

    grid = build_terrain_grid(course, seed)
    spec = mujoco.MjSpec.from_string(vehicle_mjcf(params))
    spec.bodies[1].pos[0] = start_x_m
    add_terrain_to_spec(spec, grid, TERRAIN_CONTYPE, TERRAIN_CONAFFINITY)
    model = spec.compile()
    bodies = {body.name: body for body in vehicle_body_tree(params)}
    flippers = flipper_names()
    wheel_actuators, sides, radii = [], [], []
    for body in bodies.values():
        if body.role in ("track_wheel", "flipper_wheel"):
            wheel_actuators.append(model.actuator(f"wheel_{body.name}").id)
            sides.append(0 if body.side == "left" else 1)
            radii.append(body.geoms[0].size[0])
    track_dof = tuple(
        tuple(
            int(model.joint(b.name).dofadr[0])
            for b in bodies.values()
            if b.role == "track_wheel" and b.side == side
        )
        for side in ("left", "right")
    )
    flipper_geoms = tuple(
        tuple(
            int(model.geom(b.name).id)
            for b in bodies.values()
            if b.role == "flipper_wheel" and b.parent == name
        )
        for name in flippers
    )
    terrain = [model.geom("terrain").id] + [
        model.geom(f"riser_{k}").id for k in range(len(grid.risers))
    ]
    return VehicleScene(
        model=model,
        grid=grid,
        params=params,
        flipper_qpos=tuple(int(model.joint(n).qposadr[0]) for n in flippers),
        flipper_dof=tuple(int(model.joint(n).dofadr[0]) for n in flippers),
        flipper_actuators=tuple(int(model.actuator(n).id) for n in flippers),
        wheel_actuators=tuple(int(a) for a in wheel_actuators),
        wheel_side=tuple(sides),
        wheel_radius_m=tuple(float(r) for r in radii),
        track_wheel_dof=(track_dof[0], track_dof[1]),
        flipper_geoms=flipper_geoms,
        rim_geoms=tuple(
            int(model.geom(b.name).id)
            for b in bodies.values()
            if b.role in ("track_wheel", "flipper_wheel")
        ),
        terrain_geoms=tuple(int(g) for g in terrain),
    )


class VehicleSimulation:
    """Steps a :class:`VehicleScene` under :class:`VehicleCommand` s.

    Attributes:
        scene: The scene.
        data: The ``mujoco.MjData``.
        limiter: The flipper reference rate limiter.
        servo: The flipper servo.
        flipper_torque_nm: Torques [N m] applied to the flippers in the last step, shape (4,).
        flipper_saturated: Which flipper torques hit the effort limit in the last step.
    """

    def __init__(
        self, scene: VehicleScene, initial_flippers_rad: npt.ArrayLike = (0.0,) * 4
    ) -> None:
        """Place the flippers at ``initial_flippers_rad`` [rad] and settle nothing (t = 0)."""
        import mujoco

        self._mujoco = mujoco
        self.scene = scene
        model = scene.model
        self.data = mujoco.MjData(model)
        start = np.asarray(initial_flippers_rad, dtype=np.float64)
        self.limiter = FlipperRateLimiter(start, scene.params)
        for address, angle in zip(scene.flipper_qpos, self.limiter.reference_rad, strict=True):
            self.data.qpos[address] = angle
        mujoco.mj_forward(model, self.data)
        self.data.qpos[2] -= self.lowest_rim_clearance_m() - START_GAP_M
        mujoco.mj_forward(model, self.data)
        self.servo = FlipperServo(scene.params)
        self.flipper_torque_nm: FloatArray = np.zeros(4)
        self.flipper_saturated = np.zeros(4, dtype=bool)
        self._radius = np.asarray(scene.wheel_radius_m)
        self._side = np.asarray(scene.wheel_side)
        self._wheel_act = np.asarray(scene.wheel_actuators)
        # index arrays built once (the accessors run every step)
        self._flipper_qpos = np.asarray(scene.flipper_qpos, dtype=np.intp)
        self._flipper_dof = np.asarray(scene.flipper_dof, dtype=np.intp)
        self._flipper_act = np.asarray(scene.flipper_actuators, dtype=np.intp)
        self._track_dof = np.asarray(scene.track_wheel_dof, dtype=np.intp)  # (2, n)
        self._is_left = self._side == 0
        self._model = model
        self._dt_s = float(model.opt.timestep)  # type: ignore[attr-defined]
        # per actuator (all of them, flipper motors included): left wheel or not, rim radius
        nu = int(model.nu)  # type: ignore[attr-defined]
        if sorted(scene.wheel_actuators + scene.flipper_actuators) != list(range(nu)):
            raise ModelError(
                f"the scene's {nu} actuators are not its {len(scene.wheel_actuators)} wheel "
                f"servos and {len(scene.flipper_actuators)} flipper motors"
            )
        self._actuator_is_left = np.zeros(nu, dtype=bool)
        self._actuator_is_left[self._wheel_act] = self._is_left
        self._actuator_radius = np.ones(nu)
        self._actuator_radius[self._wheel_act] = self._radius
        # the limiter's and the servo's constants as they compute them (range, rate limit times
        # the step, gains, effort limit), for the compiled step
        params = scene.params
        low, high = params.flipper_range_rad
        self._control_constants = tuple(
            float(value)
            for value in (
                low,
                high,
                params.flipper_rate_limit_radps * self._dt_s,
                params.flipper_kp_nm_per_rad,
                params.flipper_kd_nms_per_rad,
                params.flipper_effort_limit_nm,
            )
        )
        self._control = flipper_control_kernel()
        # the constants above are those of this servo and limiter: a replaced one takes the
        # Python path, which asks it
        self._compiled_for = (self.servo, self.limiter)

    def lowest_rim_clearance_m(self) -> float:
        """Smallest height [m] of a rim's lowest point above the terrain below it (level rims).

        Used to set the vehicle down; on a tilted vehicle it is approximate (it takes each rim's
        lowest point straight below its axis).
        """
        model, grid = self.scene.model, self.scene.grid
        clearance = np.inf
        for geom in self.scene.rim_geoms:
            x, y, z = self.data.geom_xpos[geom]
            radius = model.geom_size[geom][0]  # type: ignore[attr-defined]
            clearance = min(clearance, z - radius - grid.height_at(float(x), float(y)))
        return float(clearance)

    @property
    def dt_s(self) -> float:
        """Physics step [s]."""
        return float(self.scene.model.opt.timestep)  # type: ignore[attr-defined]

    def flipper_angles_rad(self) -> FloatArray:
        """Flipper angles [rad], shape (4,)."""
        return np.asarray(self.data.qpos[self._flipper_qpos], dtype=np.float64)

    def flipper_rates_radps(self) -> FloatArray:
        """Flipper rates [rad/s], shape (4,)."""
        return np.asarray(self.data.qvel[self._flipper_dof], dtype=np.float64)

    def track_speeds_mps(self) -> FloatArray:
        """Measured belt speeds [m/s] (left, right): mean track-wheel rate times the rim radius."""
        r = self.scene.params.track_wheel_radius_m
        speeds: FloatArray = r * self.data.qvel[self._track_dof].mean(axis=1)
        return speeds

    def _step_compiled(
        self, t0: float, t1: float, t2: float, t3: float, left_mps: float, right_mps: float
    ) -> None:
        """:meth:`step` for finite float targets: the control in one compiled loop."""
        data, limiter = self.data, self.limiter
        low, high, largest, kp, kd, limit = self._control_constants
        references, rates, torques, saturated = self._control(
            t0, t1, t2, t3, limiter.reference_rad, low, high, largest, self._dt_s, kp, kd, limit,
            data.qpos, data.qvel, self._flipper_qpos, self._flipper_dof, self._flipper_act,
            left_mps, right_mps, self._actuator_is_left, self._actuator_radius, data.ctrl,
        )  # fmt: skip
        limiter.reference_rad, limiter.rate_radps = references, rates
        self.flipper_torque_nm, self.flipper_saturated = torques, saturated
        self._mujoco.mj_step(self._model, data)

    def step(self, command: VehicleCommand) -> None:
        """Apply ``command`` for one physics step and advance the simulation."""
        data = self.data
        tracks = command.tracks
        ctrl = data.ctrl
        targets = command.flipper_targets_rad
        own = self._compiled_for[0] is self.servo and self._compiled_for[1] is self.limiter
        if own and type(targets) is tuple and len(targets) == 4:
            try:  # the operator's four floats: float() gives what float64 conversion gives
                t0, t1, t2, t3 = (float(value) for value in targets)
                lean = math.isfinite(t0 + t1 + t2 + t3)
            except (TypeError, ValueError):
                lean = False
            if lean:
                self._step_compiled(t0, t1, t2, t3, float(tracks.left_mps), float(tracks.right_mps))
                return
        # every actuator's wheel target omega = v / r in one division written into ctrl; the
        # flipper motors' entries (radius 1) are overwritten by their torques below
        np.divide(
            np.where(self._actuator_is_left, tracks.left_mps, tracks.right_mps),
            self._actuator_radius,
            out=ctrl,
        )
        references, rates = self.limiter.advance(command.flipper_targets_rad, self._dt_s)
        torques, saturated = self.servo.torque_values(
            references,
            rates,
            data.qpos[self._flipper_qpos].tolist(),
            data.qvel[self._flipper_dof].tolist(),
        )
        self.flipper_torque_nm = np.array(torques)
        self.flipper_saturated = np.array(saturated)
        ctrl[self._flipper_act] = self.flipper_torque_nm
        self._mujoco.mj_step(self._model, data)
