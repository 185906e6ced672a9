"""Kinematic quantities against finite differences taken on the configuration manifold.

Every derivative is checked by moving the robot with :meth:`MobileManipulator.integrate` (the exact
base kinematics) for +-h under a random command, and comparing the central difference of the pose
(position and the SO(3) log of the relative rotation) with the analytic Jacobian times the command.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from carote.kinematics import (
    coordinate_jacobian,
    evaluate_manipulability,
    frame_pose,
    jacobian,
    jacobian_split,
    manipulability,
    manipulability_gradient,
    point_jacobian,
    point_position,
    rcm_between,
    rcm_beyond,
)
from carote.robots import MobileManipulator

STEP = 1e-6
N_CONFIGURATIONS = 12


def _pose_rate(robot: MobileManipulator, q: np.ndarray, u: np.ndarray, frame: str) -> np.ndarray:
    plus = frame_pose(robot, robot.integrate(q, u, STEP), frame)
    minus = frame_pose(robot, robot.integrate(q, u, -STEP), frame)
    linear = (plus[:3, 3] - minus[:3, 3]) / (2 * STEP)
    angular = pin.log3(plus[:3, :3] @ minus[:3, :3].T) / (2 * STEP)  # world-frame rotation vector
    return np.concatenate([linear, angular])


def _test_frames(robot: MobileManipulator) -> list[str]:
    """End effector plus a mid-chain frame (the parent frame of the second arm joint)."""
    model = robot.pinocchio_model
    second = model.getJointId(robot.arm_joint_names[min(1, robot.n_a - 1)])
    mid = next(f.name for f in model.frames if f.parentJoint == second)
    return [robot.ee_frame, str(mid)]


def test_jacobian_predicts_pose_motion(robot: MobileManipulator, rng: np.random.Generator) -> None:
    for _ in range(N_CONFIGURATIONS):
        q = robot.random_configuration(rng)
        u = rng.normal(size=robot.n_u)
        for frame in _test_frames(robot):
            expected = _pose_rate(robot, q, u, frame)
            np.testing.assert_allclose(jacobian(robot, q, frame) @ u, expected, atol=1e-7)


def test_jacobian_split_recombines(robot: MobileManipulator, rng: np.random.Generator) -> None:
    q = robot.random_configuration(rng)
    split = jacobian_split(robot, q, robot.ee_frame)
    assert split.arm.shape == (6, robot.n_a)
    assert split.base.shape == (6, robot.n_b)
    np.testing.assert_allclose(split.command, jacobian(robot, q, robot.ee_frame), atol=1e-14)
    np.testing.assert_allclose(
        split.coordinates, coordinate_jacobian(robot, q, robot.ee_frame), atol=1e-14
    )
    np.testing.assert_allclose(split.command, split.coordinates @ robot.command_map(q), atol=1e-14)


def test_coordinate_jacobian_matches_coordinate_perturbation(
    robot: MobileManipulator, rng: np.random.Generator
) -> None:
    for _ in range(N_CONFIGURATIONS):
        q = robot.random_configuration(rng)
        dq = rng.normal(size=robot.n)
        plus = frame_pose(robot, q + STEP * dq, robot.ee_frame)
        minus = frame_pose(robot, q - STEP * dq, robot.ee_frame)
        expected = np.concatenate(
            [
                (plus[:3, 3] - minus[:3, 3]) / (2 * STEP),
                pin.log3(plus[:3, :3] @ minus[:3, :3].T) / (2 * STEP),
            ]
        )
        np.testing.assert_allclose(
            coordinate_jacobian(robot, q, robot.ee_frame) @ dq, expected, atol=1e-7
        )


def test_point_jacobian(robot: MobileManipulator, rng: np.random.Generator) -> None:
    for _ in range(N_CONFIGURATIONS):
        q = robot.random_configuration(rng)
        u = rng.normal(size=robot.n_u)
        offset = rng.uniform(-0.3, 0.3, size=3)
        frame = robot.ee_frame
        plus = point_position(robot, robot.integrate(q, u, STEP), frame, offset)
        minus = point_position(robot, robot.integrate(q, u, -STEP), frame, offset)
        np.testing.assert_allclose(
            point_jacobian(robot, q, frame, offset) @ u, (plus - minus) / (2 * STEP), atol=1e-7
        )


def test_point_jacobian_at_zero_offset_is_linear_rows(
    robot: MobileManipulator, rng: np.random.Generator
) -> None:
    q = robot.random_configuration(rng)
    np.testing.assert_allclose(
        point_jacobian(robot, q, robot.ee_frame, np.zeros(3)),
        jacobian(robot, q, robot.ee_frame)[:3],
        atol=1e-15,
    )


@pytest.mark.parametrize("kind", ["between", "beyond"])
def test_rcm_jacobian(robot: MobileManipulator, rng: np.random.Generator, kind: str) -> None:
    first, second = _test_frames(robot)[1], robot.ee_frame
    for _ in range(N_CONFIGURATIONS):
        q = robot.random_configuration(rng)
        u = rng.normal(size=robot.n_u)
        rate = float(rng.normal())
        parameter = float(rng.uniform(0.1, 0.9)) if kind == "between" else float(rng.uniform(0, 3))
        fn = rcm_between if kind == "between" else rcm_beyond
        state = fn(robot, q, first, second, parameter)
        plus = fn(robot, robot.integrate(q, u, STEP), first, second, parameter + STEP * rate)
        minus = fn(robot, robot.integrate(q, u, -STEP), first, second, parameter - STEP * rate)
        expected = (plus.point - minus.point) / (2 * STEP)
        np.testing.assert_allclose(state.jacobian @ np.append(u, rate), expected, atol=1e-7)


def test_manipulability_gradient_matches_central_differences(
    robot: MobileManipulator, rng: np.random.Generator
) -> None:
    selection = np.array([[1.0, 0, 0, 0, 0, 0], [0, 0, 1.0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0]])
    for rows in ("position", "orientation", "full", selection):
        for _ in range(4):
            q = robot.random_configuration(rng)
            gradient = manipulability_gradient(robot, q, robot.ee_frame, rows)
            numeric = np.zeros(robot.n)
            for k in range(robot.n):
                e = np.zeros(robot.n)
                e[k] = STEP
                h_plus = manipulability(robot, q + e, robot.ee_frame, rows) ** 2
                h_minus = manipulability(robot, q - e, robot.ee_frame, rows) ** 2
                numeric[k] = (h_plus - h_minus) / (2 * STEP)
            scale = max(float(np.abs(numeric).max()), 1e-3)
            assert np.abs(gradient - numeric).max() <= 1e-6 * scale, (rows, gradient, numeric)


def test_evaluation_is_consistent(robot: MobileManipulator, rng: np.random.Generator) -> None:
    q = robot.random_configuration(rng)
    evaluation = evaluate_manipulability(robot, q, robot.ee_frame)
    np.testing.assert_allclose(evaluation.pose, frame_pose(robot, q, robot.ee_frame), atol=1e-15)
    np.testing.assert_allclose(evaluation.jacobian, jacobian(robot, q, robot.ee_frame), atol=1e-15)
    assert evaluation.w == pytest.approx(manipulability(robot, q, robot.ee_frame), rel=1e-9)
    assert evaluation.h0 == pytest.approx(evaluation.w**2, rel=1e-12)


def test_pose_and_jacobian_match_the_separate_calls(
    robot: MobileManipulator, rng: np.random.Generator
) -> None:
    from carote.kinematics import pose_and_jacobian

    q = robot.random_configuration(rng)
    pose, J = pose_and_jacobian(robot, q, robot.ee_frame)
    np.testing.assert_allclose(pose, frame_pose(robot, q, robot.ee_frame), atol=1e-15)
    np.testing.assert_allclose(J, jacobian(robot, q, robot.ee_frame), atol=1e-15)
