"""Compile CAROTE's numba kernels ahead of their first use.

The SNS loops (:mod:`carote.redundancy._sns_kernel`: the stack, and its levels on the normal
equations and by SVD; the smallest singular value of a task), the manipulability gradient
(:mod:`carote.kinematics._manipulability_kernel`) and the link-obstacle distance bounds
(:mod:`carote.control._clearance_kernel`), the robust pair estimator's loops
(:mod:`carote.vision.robust_pair`), the tracked vehicle's step loops
(:mod:`carote.vehicles.kernels`) and the orbit run's robot-side guard, plant servos and limit
monitor (:mod:`carote.teleop._servo_guard_kernel`, :mod:`carote.sim._plant_kernel`,
:mod:`carote.experiments._measures_kernel`) and its robust additions' delay predictor and
target estimator (:mod:`carote.teleop._robust_additions_kernel`) and the orbit controller's
least-motion QP (:mod:`carote.teleop._least_motion_kernel`) are compiled by numba on their
first call, which takes seconds, and the machine code is cached on disk (``cache=True``). Running
``python -m carote.compile_kernels`` once after installing, as ``make run`` and
``make test`` do, moves that cost out of the first controller step: later processes load the
cached code in milliseconds.
"""

from __future__ import annotations

import time

import numpy as np

from carote.kinematics import evaluate_manipulability
from carote.redundancy.damped import smallest_singular_value
from carote.redundancy.sns import sns_stack
from carote.robots import MobileManipulator, youbot

__all__ = ["compile_kernels", "main"]


def compile_kernels() -> float:
    """Compile every numba kernel, or load it from numba's disk cache, by solving a tiny problem.

    Returns:
        Wall time spent [s]: seconds when the kernels are compiled, milliseconds when they are
        loaded from the cache.
    """
    started = time.perf_counter()
    J = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    box = np.ones(3)
    # Two prioritized levels; the first task saturates a joint, so the loop runs more than once.
    sns_stack([(J[:1], np.array([3.0])), (J[1:], np.array([0.5]))], -box, box)
    # A second level that repeats the first one's row: the stack is rank deficient, so that
    # level runs the SVD loop.
    sns_stack([(J[:1], np.array([3.0])), (J[:1], np.array([0.5]))], -box, box)
    # The smallest singular value that sizes a task's adaptive damping.
    smallest_singular_value(J)
    # The manipulability gradient, on a robot with an omnidirectional base: the named rows
    # and a selection matrix.
    robot = youbot()
    evaluate_manipulability(robot, robot.home(), robot.ee_frame)
    evaluate_manipulability(robot, robot.home(), robot.ee_frame, np.eye(6)[:2])
    # The link-obstacle lower bounds. The control layer builds on this one, so it is imported
    # here, when the kernels are warmed, not when redundancy is.
    from carote.control import LinkShape, Obstacle, Sphere, clearances

    links = [LinkShape(robot.ee_frame, Sphere(0.05))]
    clearances(robot, robot.home(), links, [Obstacle(Sphere(0.1), np.ones(3))], within_m=0.5)
    _compile_vision_kernels()
    _compile_vehicle_kernels()
    _compile_orbit_kernels()
    _compile_robust_additions(robot)
    _compile_least_motion()
    return time.perf_counter() - started


def _compile_least_motion() -> None:
    """Warm the least-motion QP on a problem that releases a bound and blocks at another."""
    from carote.teleop.least_motion import least_motion

    box = np.ones(3)
    least_motion(np.array([[1.0, 1.0, 0.0]]), np.array([1.0, 0.0, 0.0]), -box, box, -2.0 * box)


def _compile_robust_additions(robot: MobileManipulator) -> None:
    """Warm the delay predictor's and the target estimator's loops on a short history."""
    from carote.kinematics import frame_pose
    from carote.teleop.delay_predictor import DelayPredictor
    from carote.teleop.target_estimator import TargetEstimator

    predictor = DelayPredictor(robot, 0.01)
    predictor.record(0.0, np.full(robot.n_u, 0.1))
    predictor.predict(0.01, 0.0, robot.home())
    estimator = TargetEstimator(0.002)
    pose = frame_pose(robot, robot.home(), robot.ee_frame)
    for time_s in (0.0, 0.01):  # the first fix starts the filter; the second is fused
        estimator.update(time_s, np.array([0.0, 0.0, 0.5]), pose)


def _compile_orbit_kernels() -> None:
    """Warm the orbit run's loops: the robot-side guard, the plant's servos, the limit monitor.

    One guarded period of the youBot in MuJoCo, with a motor saturating so that the guard's
    effort path runs too; skipped without the ``sim`` extra (MuJoCo).
    """
    try:
        import mujoco  # noqa: F401
    except ImportError:  # pragma: no cover - the sim extra is not installed
        return
    from carote.experiments.orbit_measures import LimitMonitor
    from carote.sim import YoubotPlant, build_youbot_scene
    from carote.teleop import ServoGuard

    plant = YoubotPlant(build_youbot_scene())
    state = plant.state()
    guard = ServoGuard(
        plant.robot,
        plant.control_dt,
        plant.physics_dt,
        plant.servo_bandwidth,
        (10.0,) * plant.robot.n_a,
        effort_limits=plant.effort_limits,
    )
    rates = np.array([0.1, -0.5, 0.4, 0.6, 0.0, 0.05, 0.0, 0.02])[: plant.robot.n]
    command = np.array([0.0, -1.5, 1.2, 1.5, 0.0, 0.1, 0.0, 0.1])[: plant.robot.n_u]
    guard.limit(state.q, rates, command)  # motors 2 and 4 saturate
    plant.step(guard.limit(state.q, state.dq, np.zeros(plant.robot.n_u))[0])
    LimitMonitor(plant.robot).check_period(plant.last_period)


def _compile_vehicle_kernels() -> None:
    """Warm the tracked vehicle's step loops (contact truth, control, state).

    Skipped without the ``sim`` extra (MuJoCo).
    """
    try:
        import mujoco  # noqa: F401
    except ImportError:  # pragma: no cover - the sim extra is not installed
        return
    from carote.vehicles.kernels import compile_vehicle_kernels

    compile_vehicle_kernels()


def _compile_vision_kernels() -> None:
    """Warm the robust pair estimator's Sampson and homography loops.

    One estimate on a small noisy scene, general and then planar; skipped without the
    ``vision`` extra (OpenCV).
    """
    try:
        from carote.vision.robust_pair import estimate_pair
    except ImportError:  # pragma: no cover - the vision extra is not installed
        return
    rng = np.random.default_rng(0)
    for depth_spread in (1.0, 0.0):  # a general scene, then a plane (the homography search)
        points = np.column_stack(
            [
                rng.uniform(-1, 1, 40),
                rng.uniform(-1, 1, 40),
                4.0 + depth_spread * rng.uniform(0, 1, 40),
            ]
        )
        moved = points + np.array([0.3, 0.0, 0.05])
        x_i = points[:, :2] / points[:, 2:]
        x_j = moved[:, :2] / moved[:, 2:] + rng.normal(0.0, 1e-3, (40, 2))
        estimate_pair(x_i, x_j)
    # The five-point solver's public entry (with its root polish), which the estimator's sampler
    # calls without the polish: the LO-RANSAC kernel above compiled only that variant's callers.
    from carote.vision.kernels import warm_five_point_solver

    warm_five_point_solver(x_i, x_j)


def main() -> int:
    """Command-line entry point: compile the kernels and print the time spent.

    Returns:
        The exit status (0).
    """
    seconds = compile_kernels()
    print(f"carote: numba kernels ready in {seconds:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
