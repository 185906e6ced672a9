"""The compiled robust additions repeat their NumPy arithmetic bit for bit (issue 13, section 5).

The delay predictor and the target estimator run as compiled loops
(``carote.teleop._robust_additions_kernel``); the reference shaping is written out. Each is
compared here, byte for byte, with the NumPy code it replaced, written out below as the
reference: one ``MobileBase.integrate`` per pending command, and the filter's 3x3 NumPy
products around ``np.linalg.inv``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from carote.errors import NonFiniteError, ShapeError
from carote.kinematics import frame_pose
from carote.robots import youbot
from carote.robots.bases import HolonomicBase
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop import OrbitCommand
from carote.teleop import _robust_additions_kernel as kernel
from carote.teleop.delay_predictor import DelayPredictor, Prediction
from carote.teleop.reference_shaping import ReferenceShaper
from carote.teleop.target_estimator import TargetEstimate, TargetEstimator

Array = np.ndarray[Any, np.dtype[np.float64]]


def _reference_prediction(
    robot: MobileManipulator,
    history: list[tuple[float, Array]],
    period: float,
    downlink: float | None,
    time_s: float,
    stamp_s: float,
    q: Array,
    clamp: bool = False,
) -> tuple[Array, int]:
    """The predictor's NumPy arithmetic: the pending commands' sum (with ``clamp``: each
    command in turn, clipped to the arm's limits), and the base integrated."""
    age = max(time_s - stamp_s, 0.0)
    start = stamp_s - (age if downlink is None else downlink) - 1e-9
    pending = [command for sent, command in history if sent >= start]
    predicted = q.copy()
    n_a = robot.n_a
    if pending and clamp:
        for command in pending:
            stepped = predicted[:n_a] + period * command[:n_a]
            lower, upper = robot.position_lower[:n_a], robot.position_upper[:n_a]
            stepped = np.where(stepped > upper, upper, stepped)
            predicted[:n_a] = np.where(stepped < lower, lower, stepped)
    elif pending:
        predicted[: robot.n_a] += period * np.sum(pending, axis=0)[: robot.n_a]
    if pending:
        base = q[robot.n_a :]
        for command in pending:
            base = robot.base.integrate(base, command[robot.n_a :], period)
        predicted[robot.n_a :] = base
    return predicted, len(pending)


class _OtherBase(HolonomicBase):
    """A base type the compiled prediction does not know (its own ``integrate`` runs)."""

    kind = "other"


def _other_base_robot() -> MobileManipulator:
    robot = youbot()
    robot.base = _OtherBase()
    return robot


ROBOTS = {
    "holonomic": youbot,
    "unicycle": lambda: youbot("unicycle"),
    "fixed": lambda: youbot("fixed"),
    "other": _other_base_robot,
}


def _commands(rng: np.random.Generator, robot: MobileManipulator) -> Iterator[Array]:
    """Commands at all scales, with zero and tiny yaw rates (the arc's series) and signed zeros."""
    while True:
        u = rng.uniform(-1.0, 1.0, robot.n_u) * robot.velocity_limit
        u *= 10.0 ** float(rng.integers(-6, 1))
        if robot.n_u > robot.n_a and rng.random() < 0.2:
            u[-1] = 0.0 if rng.random() < 0.5 else 1e-3 * u[-1]
        if rng.random() < 0.03:
            u[:] = -0.0
        yield u


@pytest.mark.parametrize("clamp", [False, True])
@pytest.mark.parametrize("base", sorted(ROBOTS))
@pytest.mark.parametrize("downlink", [None, 0.0, 0.05])
def test_the_prediction_repeats_the_numpy_arithmetic_bit_for_bit(
    base: str, downlink: float | None, clamp: bool
) -> None:
    robot = ROBOTS[base]()
    rng = np.random.default_rng(13)
    period, history_s = 0.01, 0.5
    predictor = DelayPredictor(robot, period, downlink, history_s, clamp_to_limits=clamp)
    history: list[tuple[float, Array]] = []
    commands = _commands(rng, robot)
    now = 0.0
    for k in range(700):  # the history fills, is forgotten from the front and compacted
        now += period if rng.random() > 0.1 else 0.0  # now and then two sends at one time
        u = next(commands)
        predictor.record(now, u)
        history.append((now, u.copy()))
        history = [(sent, c) for sent, c in history if sent >= now - history_s]
        stamp = now - float(rng.choice([0.0, period, 0.05, 0.1, 0.3, 1.0]))
        q = robot.random_configuration(rng)
        if k % 50 == 0:
            q[:] = -0.0
        elif k % 50 == 25:  # a strided view
            q = np.repeat(q, 2)[::2]
        prediction = predictor.predict(now + period * (k % 2), stamp, q)
        expected, used = _reference_prediction(
            robot, history, period, downlink, now + period * (k % 2), stamp, q, clamp
        )
        assert prediction.q.tobytes() == expected.tobytes()
        assert prediction.commands_used == used
        assert prediction.horizon_s == used * period


def test_a_long_history_at_one_time_grows_and_keeps_every_command() -> None:
    robot = youbot()
    rng = np.random.default_rng(3)
    predictor = DelayPredictor(robot, 0.01)
    history = []
    for u in (rng.uniform(-0.1, 0.1, robot.n_u) for _ in range(1000)):
        predictor.record(1.0, u)
        history.append((1.0, u))
    q = robot.home()
    prediction = predictor.predict(1.0, 0.5, q)
    expected, used = _reference_prediction(robot, history, 0.01, None, 1.0, 0.5, q)
    assert prediction.commands_used == used == 1000
    assert prediction.q.tobytes() == expected.tobytes()


def test_the_predictor_still_refuses_bad_commands_and_states() -> None:
    robot = youbot()
    predictor = DelayPredictor(robot, 0.01)
    bad = np.zeros(robot.n_u)
    bad[2] = np.nan
    with pytest.raises(NonFiniteError):
        predictor.record(0.0, bad)
    with pytest.raises(ShapeError):
        predictor.record(0.0, np.zeros(robot.n_u + 1))
    predictor.record(0.0, [0.1] * robot.n_u)  # a list is checked and converted
    q = robot.home()
    q[0] = np.inf
    with pytest.raises(NonFiniteError):
        predictor.predict(0.1, 0.0, q)
    as_list = predictor.predict(0.1, 0.0, robot.home().tolist())
    assert isinstance(as_list, Prediction)
    assert as_list.q.tobytes() == predictor.predict(0.1, 0.0, robot.home()).q.tobytes()
    assert as_list.commands_used == 1


class _ReferenceEstimator:
    """The estimator's NumPy arithmetic (gated constant-position Kalman filter)."""

    def __init__(self, sigma: float, process_noise: float, gate: float, patience: int) -> None:
        self.sigma, self.process_noise, self.gate, self.patience = (
            sigma,
            process_noise,
            gate,
            patience,
        )
        self.x: Array | None = None
        self.P = np.zeros((3, 3))
        self.time = self.fix_time = 0.0
        self.in_a_row = self.rejected = self.restarts = 0
        self.last = (True, 0.0)

    def update(self, time_s: float, fix: Array, pose: Array) -> tuple[Any, ...]:
        rotation = pose[:3, :3]
        fix_world = rotation @ fix + pose[:3, 3]
        noise = rotation @ (self.sigma**2 * np.eye(3)) @ rotation.T
        if self.x is None:
            self._restart(time_s, fix_world, noise)
            return self.state(time_s)
        dt = max(time_s - self.time, 0.0)
        self.time = time_s
        prior = self.P + self.process_noise * dt * np.eye(3)
        innovation = fix_world - self.x
        inverse = np.linalg.inv(prior + noise)
        distance_sq = float(innovation @ inverse @ innovation)
        if distance_sq > self.gate:
            self.P = prior
            self.rejected += 1
            self.in_a_row += 1
            self.last = (False, distance_sq)
            if self.in_a_row >= self.patience:
                self.restarts += 1
                self._restart(time_s, fix_world, noise)
                self.last = (True, distance_sq)
            return self.state(time_s)
        gain = prior @ inverse
        self.x = self.x + gain @ innovation
        self.P = (np.eye(3) - gain) @ prior
        self.P = 0.5 * (self.P + self.P.T)
        self.fix_time = time_s
        self.in_a_row = 0
        self.last = (True, distance_sq)
        return self.state(time_s)

    def _restart(self, time_s: float, fix_world: Array, noise: Array) -> None:
        self.x, self.P = fix_world, noise
        self.time = self.fix_time = time_s
        self.in_a_row = 0
        self.last = (True, 0.0)

    def state(self, time_s: float) -> tuple[Any, ...]:
        assert self.x is not None
        return (
            self.x.tobytes(),
            self.P.tobytes(),
            max(time_s - self.fix_time, 0.0),
            *self.last,
            self.rejected,
            self.restarts,
        )


def _bits(estimate: TargetEstimate) -> tuple[Any, ...]:
    return (
        estimate.position.tobytes(),
        estimate.covariance.tobytes(),
        estimate.latency_s,
        estimate.accepted,
        estimate.mahalanobis_sq,
        estimate.rejected,
        estimate.restarts,
    )


@pytest.mark.parametrize(
    ("process_noise", "patience"),
    [(1e-6, 25), (0.0, 3), (1e-3, 1)],
    ids=["default", "still", "eager"],
)
@pytest.mark.parametrize("one_call", [True, False], ids=["one-call", "numpy-inverse"])
def test_the_fusion_repeats_the_numpy_arithmetic_bit_for_bit(
    process_noise: float, patience: int, one_call: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """In one compiled call (numba's LAPACK agrees with NumPy's here), and in two compiled
    parts around ``np.linalg.inv`` (where it would not)."""
    assert kernel.lapack_agrees()
    if not one_call:
        monkeypatch.setattr(kernel, "_AGREES", [False])
    robot = youbot()
    rng = np.random.default_rng(29)
    sigma = 0.002
    estimator = TargetEstimator(sigma, process_noise, max_consecutive_rejections=patience)
    reference = _ReferenceEstimator(sigma, process_noise, estimator.gate, patience)
    target = np.array([1.1, 0.0, 0.3])
    now, rejected = 0.0, 0
    for k in range(400):
        now += float(rng.choice([0.0, 0.01, 0.05]))
        pose = frame_pose(robot, robot.random_configuration(rng), "ee")
        if k % 40 == 0:  # a camera on the world axes: exact (and signed) zeros in R
            pose[:3, :3] = np.diag([1.0, -1.0, -1.0])[rng.permutation(3)]
        if k == 200:
            target = target + 0.3  # the target moves: rejections, then a restart
        outlier = 25.0 if rng.random() < 0.05 else 1.0
        seen = target + rng.normal(0.0, sigma, 3) * outlier
        fix = pose[:3, :3].T @ (seen - pose[:3, 3])
        if k % 7 == 3:  # a column-major pose (Eigen's), for which NumPy runs other kernels
            pose = np.asfortranarray(pose)
        elif k % 7 == 5:  # a strided pose and fix
            pose = np.repeat(np.repeat(pose, 2, axis=0), 2, axis=1)[::2, ::2]
            fix = np.repeat(fix, 2)[::2]
        estimate = estimator.update(now, fix, pose)
        assert _bits(estimate) == reference.update(now, fix, pose)
        rejected = estimate.rejected
    assert rejected > 0
    assert estimator.estimate(now + 0.5).latency_s == reference.state(now + 0.5)[2]


def test_the_estimator_still_refuses_bad_fixes_and_poses() -> None:
    estimator = TargetEstimator(0.002)
    pose = np.eye(4)
    with pytest.raises(NonFiniteError):
        estimator.update(0.0, np.array([0.0, np.nan, 1.0]), pose)
    assert not estimator.initialized
    estimator.update(0.0, [0.0, 0.0, 1.0], pose.tolist())  # lists are checked and converted
    bad_pose = pose.copy()
    bad_pose[0, 3] = np.inf
    with pytest.raises(NonFiniteError):
        estimator.update(0.01, np.array([0.0, 0.0, 1.0]), bad_pose)
    with pytest.raises(ShapeError):
        estimator.update(0.01, np.zeros(4), pose)
    assert estimator.estimate(0.01).position.tolist() == [0.0, 0.0, 1.0]


def test_the_shaped_reference_is_the_written_out_rate_limit() -> None:
    rng = np.random.default_rng(8)
    rates = (30.0, 20.0, 0.1)
    shaper = ReferenceShaper(*rates)
    raw = OrbitCommand(180.0, 0.0, 0.5)
    shaped = (raw.longitude_deg, raw.latitude_deg, raw.radius_m)
    shaper.step(raw, 0.01)
    for _ in range(300):
        if rng.random() < 0.1:
            raw = OrbitCommand(rng.uniform(90, 270), rng.uniform(-30, 30), rng.uniform(0.3, 0.7))
        out = shaper.step(raw, 0.01)
        target = (raw.longitude_deg, raw.latitude_deg, raw.radius_m)
        shaped = tuple(
            r + min(max(c - r, -rate * 0.01), rate * 0.01)
            for r, c, rate in zip(shaped, target, rates, strict=True)
        )
        assert (out.longitude_deg, out.latitude_deg, out.radius_m) == shaped


def test_the_c_library_sine_and_cosine_are_numpys() -> None:
    """The compiled base step calls the C library's ``sin``/``cos`` where the NumPy code called
    ``np.sin``/``np.cos`` on float64 scalars: on this build they must give the same bits."""
    angles = np.random.default_rng(1).uniform(-math.pi, math.pi, 20000)
    angles[:5000] *= 1e-2  # the yaw steps of a period
    assert all(math.sin(a) == np.sin(a) and math.cos(a) == np.cos(a) for a in angles)
