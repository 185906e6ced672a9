"""Orbit teleoperation: the controller's step (issue 9), the robot-side guard, the robust
additions and whole MuJoCo runs (issue 13, section 5)."""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from carote.control import Box, Capsule, LinkShape, Obstacle, Sphere
from carote.experiments.orbit import experiment_params
from carote.kinematics import frame_pose
from carote.robots import youbot
from carote.teleop import OrbitCommand, OrbitController, OrbitParams, ServoGuard
from carote.teleop.delay_predictor import DelayPredictor
from carote.teleop.least_motion import least_motion, least_motion_reference
from carote.teleop.reference_shaping import ReferenceShaper
from carote.teleop.target_estimator import TargetEstimator
from harness import Case
from numpy_robust_additions import NumPyDelayPredictor, NumPyReferenceShaper, NumPyTargetEstimator
from numpy_servo_guard import NumPyServoGuard

robot = youbot()
links = [
    LinkShape("ee", Sphere(0.05)),
    LinkShape("arm_link_4", Capsule(0.04, 0.06), np.array([0.0, 0.0, 0.065])),
    LinkShape("arm_link_3", Capsule(0.04, 0.06), np.array([0.0, 0.0, 0.065])),
]
obstacles = [
    Obstacle(Sphere(0.08), np.array([0.75, 0.30, 0.30]), "ball"),
    Obstacle(Box((0.1, 0.1, 0.3)), np.array([0.9, -0.5, 0.3]), "box"),
    Obstacle(Sphere(0.1), np.array([0.3, 0.6, 0.5]), "lamp"),
    Obstacle(Capsule(0.05, 0.4), np.array([1.5, 0.4, 0.4]), "pole"),
    Obstacle(Box((0.3, 0.3, 0.02)), np.array([1.1, 0.0, 0.1]), "table"),
]
controller = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)), links=links)
target = np.array([1.1, 0.0, 0.30])
q = robot.home()
command = OrbitCommand(180.0, 0.0, 0.5)
for _ in range(50):  # settle on the orbit first
    q = robot.integrate(q, controller.step(q, command, target, 0.01, obstacles=obstacles).u, 0.01)

# The same scene with a ball moved inside the influence distance (0.15 m) of two links, so
# the collision rows and the active-set re-solves of eq. 3.5 are part of the step.
near_obstacles = [
    Obstacle(Sphere(0.05), np.array([0.60, 0.16, 0.32]), "ball"),
    Obstacle(Box((0.1, 0.1, 0.02)), np.array([0.55, 0.0, 0.12]), "shelf"),
    *obstacles[2:],
]
near_controller = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)), links=links)

CASES = [
    Case(
        "teleop: orbit controller step, 5 obstacles x 3 links",
        lambda: controller.step(q, command, target, 0.01, obstacles=obstacles),
        target_us=150.0,
    ),
    Case(
        "teleop: orbit controller step, 5 obstacles, 2 pairs within 0.15 m",
        lambda: near_controller.step(q, command, target, 0.01, obstacles=near_obstacles),
        target_us=400.0,
    ),
    Case(
        "teleop: orbit controller step, no obstacles",
        lambda: controller.step(q, command, target, 0.01),
    ),
]


split_controller = OrbitController(robot, experiment_params(), links=links)
CASES.insert(
    1,
    Case(
        "teleop: orbit step, experiment params (split task), 5 obstacles",
        lambda: split_controller.step(q, command, target, 0.01, obstacles=obstacles),
        target_us=200.0,
    ),
)


# The robot-side guard of every orbit run (issue 13): the servos' coupled response predicted
# from the rigid-body model, at a state where joints 2-4 move and the command steps. Its NumPy
# period as it was before the compiled kernel (numpy_servo_guard.py) is the peer, measured in
# the same run.
GUARD_ARGS = (robot, 0.01, 0.002, 60.0, (10.0,) * 5)
GUARD_EFFORT = (9.5, 9.5, 6.0, 2.0, 1.0, 300.0, 300.0, 100.0)
guard = ServoGuard(*GUARD_ARGS, effort_limits=GUARD_EFFORT)
numpy_guard = NumPyServoGuard(*GUARD_ARGS, effort_limits=GUARD_EFFORT)
guard_rates = np.array([0.1, -0.5, 0.4, 0.6, 0.0, 0.05, 0.0, 0.02])
guard_command = np.array([0.0, -1.5, 1.2, 1.5, 0.0, 0.1, 0.0, 0.1])
# A period of an orbit run without a saturated motor (most of them): the linear path alone.
guard_rates_free = np.array([0.05, -0.2, 0.2, 0.2, 0.0, 0.02, 0.0, 0.01])
guard_command_free = np.array([0.06, -0.25, 0.25, 0.25, 0.0, 0.03, 0.0, 0.01])
_SATURATING = (
    "teleop: robot-side servo guard (ServoGuard.limit), one period, motors 2 and 4 saturating"
)
_FREE = "teleop: robot-side servo guard (ServoGuard.limit), one period, no motor saturating"
_NUMPY = " [NumPy peer, before the kernel]"


def _guard_note() -> str:
    """Whether the compiled guard and its NumPy peer give the same bits, and their CPU times."""
    same = all(
        guard.limit(q, rates, command)[0].tobytes()
        == numpy_guard.limit(q, rates, command)[0].tobytes()
        for rates, command in ((guard_rates, guard_command), (guard_rates_free, guard_command_free))
    )
    compiled = _thread_us(lambda: guard.limit(q, guard_rates_free, guard_command_free))
    reference = _thread_us(lambda: numpy_guard.limit(q, guard_rates_free, guard_command_free))
    return (
        f"same bits as the NumPy peer on both states: {same}; thread CPU per period (no motor "
        f"saturating): {compiled:.1f} us vs {reference:.1f} us ({reference / compiled:.1f}x)"
    )


CASES += [
    Case(_SATURATING + _NUMPY, lambda: numpy_guard.limit(q, guard_rates, guard_command)),
    Case(
        _SATURATING,
        lambda: guard.limit(q, guard_rates, guard_command),
        peer=_SATURATING + _NUMPY,
    ),
    Case(_FREE + _NUMPY, lambda: numpy_guard.limit(q, guard_rates_free, guard_command_free)),
    Case(
        _FREE,
        lambda: guard.limit(q, guard_rates_free, guard_command_free),
        peer=_FREE + _NUMPY,
        note=_guard_note,
    ),
]


def _thread_us(function: Callable[[], object], calls: int = 2000, repeats: int = 5) -> float:
    """Median thread CPU time per call [us] (steadier than the wall clock on a shared machine)."""
    samples = []
    for _ in range(repeats):
        started = time.thread_time()
        for _ in range(calls):
            function()
        samples.append((time.thread_time() - started) / calls * 1e6)
    return statistics.median(samples)


# The robust additions of issue 13, each as the operator-side orbit loop calls it once per
# period (carote.experiments.orbit): the target estimator fusing a fix (its camera pose from the
# forward kinematics, the fix expressed in the camera frame), the delay predictor at 100 ms
# each way (a state 100 ms old, twenty commands pending over the round trip) recording the
# command it sent, and the reference shaping. Their NumPy code of 655d8e7, before the compiled
# kernels (numpy_robust_additions.py), is the peer, measured in the same run on its own copies.
_PEER = " [NumPy peer, 655d8e7]"


class _RobustAdditions:
    """One operator-side loop's estimator, predictor and shaper, each period as the loop calls it."""

    def __init__(self, estimator: Any, predictor: Any, shaper: Any) -> None:
        self.estimator, self.predictor, self.shaper = estimator, predictor, shaper
        self.estimator_clock = 0.0
        self.predictor_clock = 0.0
        for _ in range(200):  # two seconds of history, as the predictor keeps
            self.predictor_clock += 0.01
            self.predictor.record(self.predictor_clock, predictor_command)
        self.shaper.step(command, 0.01)

    def estimator_period(self) -> Any:
        self.estimator_clock += 0.01
        pose = frame_pose(robot, q, "ee")
        fix_camera = pose[:3, :3].T @ (target - pose[:3, 3])
        return self.estimator.update(self.estimator_clock, fix_camera, pose)

    def predictor_period(self) -> Any:
        self.predictor_clock += 0.01
        now = self.predictor_clock
        prediction = self.predictor.predict(now, now - 0.1, q)  # 100 ms each way: 20 pending
        self.predictor.record(now, predictor_command)
        return prediction

    def shaper_period(self) -> Any:
        return self.shaper.step(command, 0.01)

    def period(self) -> None:
        self.estimator_period()
        self.predictor_period()
        self.shaper_period()


predictor_command = np.full(robot.n_u, 0.1)


def _additions_and_peer() -> tuple[_RobustAdditions, _RobustAdditions]:
    """The robust additions and their NumPy peers of 655d8e7, with the same settings."""
    return (
        _RobustAdditions(
            TargetEstimator(0.002),
            DelayPredictor(robot, 0.01),
            ReferenceShaper(30.0, 30.0, 0.1),
        ),
        _RobustAdditions(
            NumPyTargetEstimator(0.002),
            NumPyDelayPredictor(robot, 0.01),
            NumPyReferenceShaper(30.0, 30.0, 0.1),
        ),
    )


robust, robust_peer = _additions_and_peer()


def _same_bits() -> bool:
    """Whether the additions and their NumPy peers give the same bits over 300 periods."""
    mine, peer = _additions_and_peer()
    for _ in range(300):
        a, b = mine.estimator_period(), peer.estimator_period()
        c, d = mine.predictor_period(), peer.predictor_period()
        e, f = mine.shaper_period(), peer.shaper_period()
        if (
            a.position.tobytes() != b.position.tobytes()
            or a.covariance.tobytes() != b.covariance.tobytes()
            or c.q.tobytes() != d.q.tobytes()
            or e != f
        ):
            return False
    return True


def _robust_note() -> str:
    parts = {
        "estimator": (robust.estimator_period, robust_peer.estimator_period),
        "predictor (100 ms each way)": (robust.predictor_period, robust_peer.predictor_period),
        "shaping": (robust.shaper_period, robust_peer.shaper_period),
    }
    times = {name: (_thread_us(new), _thread_us(old)) for name, (new, old) in parts.items()}
    total = sum(new for new, _ in times.values())
    total_peer = sum(old for _, old in times.values())
    in_turn, in_turn_peer = _thread_us(robust.period), _thread_us(robust_peer.period)
    listed = ", ".join(f"{name} {new:.1f} us ({old:.1f})" for name, (new, old) in times.items())
    verdict = "met" if max(total, in_turn) <= 30.0 else "MISSED"
    return (
        f"same bits as the NumPy peer over 300 periods: {_same_bits()}; thread CPU per period "
        f"(peer in brackets): {listed}; summed {total:.1f} us ({total_peer:.1f}), in turn in "
        f"one period {in_turn:.1f} us ({in_turn_peer:.1f}) (target <= 30 us: {verdict})"
    )


_ESTIMATOR = "teleop: target estimator, one fix fused (with its camera pose)"
_PREDICTOR = "teleop: delay predictor, 100 ms each way (20 pending), predict + record"
_SHAPING = "teleop: reference shaping, one period"
_TOGETHER = "teleop: robust additions together (estimator + predictor + shaping), one period"
CASES += [
    Case(_ESTIMATOR + _PEER, robust_peer.estimator_period),
    Case(_ESTIMATOR, robust.estimator_period, peer=_ESTIMATOR + _PEER),
    Case(_PREDICTOR + _PEER, robust_peer.predictor_period),
    Case(_PREDICTOR, robust.predictor_period, peer=_PREDICTOR + _PEER),
    Case(_SHAPING + _PEER, robust_peer.shaper_period),
    Case(_SHAPING, robust.shaper_period, peer=_SHAPING + _PEER),
    Case(_TOGETHER + _PEER, robust_peer.period),
    Case(_TOGETHER, robust.period, target_us=30.0, peer=_TOGETHER + _PEER, note=_robust_note),
]


# The least-motion QP of the trade of scale for motion (issue 13, chatter under task scaling):
# the size a scaled period of the split orbit task builds (9 commands and the line parameter's
# rate in the metric, one scale per orbit level; 4 + 2 rows), from a start on two bounds and a
# reference outside the box, so that the active set blocks and releases a few times. The NumPy
# reference it was written from is the peer.
_qp_rng = np.random.default_rng(2026)
QP_ARGS = (
    _qp_rng.normal(size=(6, 11)),
    np.concatenate([[1.0, -1.0], np.zeros(9)]),
    -np.ones(11),
    np.ones(11),
    _qp_rng.normal(scale=2.0, size=11),
)
_QP = "teleop: least-motion QP of the scale trade, 11 variables x 6 rows"
_QP_PEER = _QP + " [NumPy reference]"
CASES += [
    Case(_QP_PEER, lambda: least_motion_reference(*QP_ARGS)),
    Case(_QP, lambda: least_motion(*QP_ARGS), peer=_QP_PEER),
]


def _simulate_cyclic(seconds: float = 3.0) -> float:
    """The fig. 3.9a operator in MuJoCo, no rendering: controller, robot-side guard and 5
    physics steps per 10 ms, as in ``carote experiment orbit``."""
    from carote.experiments.orbit import load_scenario, scripted_command
    from carote.sim import YoubotPlant, build_youbot_scene

    scenario = load_scenario("fig3.9a")
    plant = YoubotPlant(build_youbot_scene(target_position=scenario.target), control_dt=0.01)
    orbit = OrbitController(plant.robot, experiment_params())
    servo = ServoGuard(
        plant.robot,
        0.01,
        plant.physics_dt,
        plant.servo_bandwidth,
        (10.0,) * 5,
        effort_limits=plant.effort_limits,
    )
    for k in range(round(seconds / 0.01)):
        state = plant.state()
        command = scripted_command(scenario, k * 0.01)
        u = orbit.step(state.q, command, state.target, 0.01).u
        plant.step(servo.limit(state.q, state.dq, u)[0])
    return seconds


def _real_time_note() -> str:
    import time

    from carote.experiments.orbit import load_scenario

    seconds = load_scenario("fig3.9a").duration_s
    started = time.perf_counter()
    simulated = _simulate_cyclic(seconds)
    elapsed = time.perf_counter() - started
    return (
        f"the {simulated:.0f} s cyclic task of fig. 3.9a simulated in {elapsed:.2f} s: "
        f"{simulated / elapsed:.1f}x real time"
    )


CASES.append(
    Case(
        "teleop: 3 s of the fig. 3.9a task in MuJoCo (closed loop, no rendering)",
        _simulate_cyclic,
        note=_real_time_note,
    )
)


# Whole built-in runs (carote experiment orbit without the plot; no rendering): the bar
# is 20x real time, so a run may take at most 1/20 of its simulated time.
RUN_SCENARIOS = ("fig3.3", "obstacle", "combined")
_run_times: dict[str, list[tuple[float, float]]] = {}


def _run(name: str) -> None:
    from carote.experiments.orbit import load_scenario, run_orbit

    scenario = load_scenario(name)
    with tempfile.TemporaryDirectory() as folder:
        started = time.thread_time()
        summary = run_orbit(scenario, Path(folder), progress=False, plot=False)
        cpu = time.thread_time() - started
    _run_times.setdefault(name, []).append((summary["wall_time_s"], cpu))


def _run_note(name: str, seconds: float) -> Callable[[], str]:
    def note() -> str:
        runs = _run_times.get(name, [])
        wall = statistics.median(r[0] for r in runs)
        cpu = statistics.median(r[1] for r in runs)
        return (
            f"{seconds:.0f} s simulated; median of {len(runs)} runs: control loop "
            f"{seconds / wall:.1f}x real time by the wall clock, whole run (set-up, summary, "
            f"series) {seconds / cpu:.1f}x by thread CPU time (bar: 20x)"
        )

    return note


for _name in RUN_SCENARIOS:
    from carote.experiments.orbit import load_scenario as _load

    _seconds = _load(_name).duration_s
    CASES.append(
        Case(
            f"teleop: built-in orbit run {_name} in MuJoCo, {_seconds:.0f} s (no rendering, no plot)",
            lambda name=_name: _run(name),
            target_us=_seconds / 20.0 * 1e6,
            note=_run_note(_name, _seconds),
        )
    )
