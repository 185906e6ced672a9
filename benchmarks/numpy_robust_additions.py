"""The robust additions as they were before their compiled kernels (the bench peers).

:class:`NumPyTargetEstimator`, :class:`NumPyDelayPredictor` and :class:`NumPyReferenceShaper`
are :class:`carote.teleop.target_estimator.TargetEstimator`,
:class:`carote.teleop.delay_predictor.DelayPredictor` and
:class:`carote.teleop.reference_shaping.ReferenceShaper` as of commit 655d8e7: the same
parameters and the same answers bit for bit (``bench_teleop.py`` checks it on its inputs; the
library's tests check the arithmetic on random sequences). The estimator is a dozen 3x3 NumPy
calls per fix, the predictor one ``MobileBase.integrate`` per pending command. They are kept
here, not in the library, as the reference the additions' speed is measured against.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop.commands import OrbitCommand
from carote.teleop.delay_predictor import Prediction
from carote.teleop.target_estimator import CHI2_3DOF_999, TargetEstimate
from carote.validation import FloatArray


@dataclass
class NumPyTargetEstimator:
    """:class:`carote.teleop.target_estimator.TargetEstimator` in NumPy (commit 655d8e7)."""

    fix_sigma_m: float
    process_noise_m2ps: float = 1e-6
    gate: float = CHI2_3DOF_999
    max_consecutive_rejections: int = 25
    _x: FloatArray | None = field(init=False, repr=False, default=None)
    _P: FloatArray = field(init=False, repr=False)
    _time: float = field(init=False, repr=False, default=0.0)
    _fix_time: float = field(init=False, repr=False, default=0.0)
    _in_a_row: int = field(init=False, repr=False, default=0)
    _rejected: int = field(init=False, repr=False, default=0)
    _restarts: int = field(init=False, repr=False, default=0)
    _last: tuple[bool, float] = field(init=False, repr=False, default=(True, 0.0))

    def __post_init__(self) -> None:
        """Check the noise levels and the gate."""
        check.scalar("fix_sigma_m", self.fix_sigma_m, minimum=0.0, strict=True)
        check.scalar("process_noise_m2ps", self.process_noise_m2ps, minimum=0.0)
        check.scalar("gate", self.gate, minimum=0.0, strict=True)
        check.scalar("max_consecutive_rejections", self.max_consecutive_rejections, minimum=1)
        self._P = np.zeros((3, 3))

    def update(
        self, time_s: float, fix_camera: npt.ArrayLike, world_T_camera: npt.ArrayLike
    ) -> TargetEstimate:
        """Fuse one fix, captured at ``time_s`` [s]."""
        fix = check.vector("fix_camera", fix_camera, 3)
        pose = check.matrix("world_T_camera", world_T_camera, 4, 4)
        rotation = pose[:3, :3]
        fix_world = rotation @ fix + pose[:3, 3]
        noise = rotation @ (self.fix_sigma_m**2 * np.eye(3)) @ rotation.T  # (3, 3)
        if self._x is None:
            self._restart(time_s, fix_world, noise)
            return self.estimate(time_s)
        dt = max(float(time_s) - self._time, 0.0)
        self._time = float(time_s)
        prior = self._P + self.process_noise_m2ps * dt * np.eye(3)
        innovation = fix_world - self._x
        innovation_cov = prior + noise
        inverse = np.linalg.inv(innovation_cov)  # (3, 3)
        distance_sq = float(innovation @ inverse @ innovation)
        if distance_sq > self.gate:
            self._P = prior
            self._rejected += 1
            self._in_a_row += 1
            self._last = (False, distance_sq)
            if self._in_a_row >= self.max_consecutive_rejections:
                self._restarts += 1
                self._restart(time_s, fix_world, noise)
                self._last = (True, distance_sq)
            return self.estimate(time_s)
        gain = prior @ inverse  # P^- S^-1
        self._x = self._x + gain @ innovation
        self._P = (np.eye(3) - gain) @ prior
        self._P = 0.5 * (self._P + self._P.T)
        self._fix_time = float(time_s)
        self._in_a_row = 0
        self._last = (True, distance_sq)
        return self.estimate(time_s)

    def _restart(self, time_s: float, fix_world: FloatArray, noise: FloatArray) -> None:
        self._x = fix_world.copy()
        self._P = noise.copy()
        self._time = self._fix_time = float(time_s)
        self._in_a_row = 0
        self._last = (True, 0.0)

    def estimate(self, time_s: float) -> TargetEstimate:
        """The estimate at ``time_s`` [s]."""
        assert self._x is not None
        accepted, distance_sq = self._last
        return TargetEstimate(
            self._x.copy(),
            self._P.copy(),
            max(float(time_s) - self._fix_time, 0.0),
            accepted,
            distance_sq,
            self._rejected,
            self._restarts,
        )


@dataclass
class NumPyDelayPredictor:
    """:class:`carote.teleop.delay_predictor.DelayPredictor` in NumPy (commit 655d8e7)."""

    robot: MobileManipulator
    control_dt: float
    downlink_delay_s: float | None = None
    history_s: float = 2.0
    _sent: deque[tuple[float, FloatArray]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Empty the history."""
        self._sent = deque()

    def record(self, time_s: float, u: npt.ArrayLike) -> None:
        """Remember the command ``u`` sent at ``time_s`` [s]."""
        command = self.robot.check_command(u).copy()
        self._sent.append((float(time_s), command))
        while self._sent and self._sent[0][0] < time_s - self.history_s:
            self._sent.popleft()

    def predict(self, time_s: float, stamp_s: float, q: npt.ArrayLike) -> Prediction:
        """The configuration the robot will have when a command sent at ``time_s`` arrives."""
        configuration = self.robot.check_configuration(q)
        age = max(float(time_s) - float(stamp_s), 0.0)
        downlink = age if self.downlink_delay_s is None else self.downlink_delay_s
        start = float(stamp_s) - downlink - 1e-9
        pending = [command for sent, command in self._sent if sent >= start]
        predicted = configuration.copy()
        robot = self.robot
        if pending:
            predicted[: robot.n_a] += self.control_dt * np.sum(pending, axis=0)[: robot.n_a]
            base = configuration[robot.n_a :]
            for command in pending:
                base = robot.base.integrate(base, command[robot.n_a :], self.control_dt)
            predicted[robot.n_a :] = base
        used = len(pending)
        return Prediction(np.asarray(predicted), used * self.control_dt, used, age)


@dataclass
class NumPyReferenceShaper:
    """:class:`carote.teleop.reference_shaping.ReferenceShaper` (commit 655d8e7)."""

    longitude_rate_dps: float
    latitude_rate_dps: float
    radius_rate_mps: float
    _shaped: tuple[float, float, float] | None = field(init=False, repr=False, default=None)

    def step(self, command: OrbitCommand, dt: float) -> OrbitCommand:
        """The shaped reference after one period ``dt`` [s] toward ``command``."""
        period = check.scalar("dt", dt, minimum=0.0, strict=True)
        raw = (command.longitude_deg, command.latitude_deg, command.radius_m)
        if self._shaped is None:
            self._shaped = raw
            return command
        rates = (self.longitude_rate_dps, self.latitude_rate_dps, self.radius_rate_mps)
        shaped = tuple(
            r + min(max(c - r, -rate * period), rate * period)
            for r, c, rate in zip(self._shaped, raw, rates, strict=True)
        )
        self._shaped = (shaped[0], shaped[1], shaped[2])
        return OrbitCommand(*self._shaped)
