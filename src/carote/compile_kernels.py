"""Compile CAROTE's numba kernels ahead of their first use.

The SNS loops (:mod:`carote.redundancy._sns_kernel`: the stack, and its levels on the normal
equations and by SVD; the smallest singular value of a task), the manipulability gradient
(:mod:`carote.kinematics._manipulability_kernel`) and the link-obstacle distance bounds
(:mod:`carote.control._clearance_kernel`), the robust pair estimator's loops
(:mod:`carote.vision.robust_pair`) and the tracked vehicle's step loops
(:mod:`carote.vehicles.kernels`) are compiled by numba on their first
call, which takes seconds, and the machine code is cached on disk (``cache=True``). Running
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
from carote.robots import youbot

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
    return time.perf_counter() - started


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
