"""KinematicState: one validation and kinematics pass, cached answers, independent live states."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from carote.errors import ConfigurationError, ShapeError
from carote.kinematics import (
    KinematicBuffer,
    KinematicState,
    evaluate_manipulability,
    frame_pose,
    jacobian,
    point_jacobian,
    rcm_beyond_points,
    sagittal_rcm,
)
from carote.robots import MobileManipulator, youbot
from carote.teleop import OrbitCommand, OrbitController

from .conftest import get_robot

ROBOTS = ("youbot-holonomic", "youbot-unicycle")


def _fresh(robot: MobileManipulator, q: np.ndarray) -> KinematicState:
    """A state on a buffer of its own: the reference answer."""
    return KinematicState(robot, q, buffer=KinematicBuffer(robot))


@pytest.mark.parametrize("name", ROBOTS)
def test_two_live_states_on_one_buffer_answer_independently(name: str) -> None:
    robot = get_robot(name)
    rng = np.random.default_rng(3)
    buffer = KinematicBuffer(robot)
    q1, q2 = robot.random_configuration(rng), robot.random_configuration(rng)
    first = KinematicState(robot, q1, buffer=buffer)
    pose_1 = first.frame_pose("ee").copy()
    second = KinematicState(robot, q2, buffer=buffer)  # takes the buffer over
    # The older state answers new questions at its own q (it moves to a private buffer) ...
    for frame in ("ee", "arm_link_3"):
        np.testing.assert_array_equal(first.jacobian(frame), _fresh(robot, q1).jacobian(frame))
        np.testing.assert_array_equal(second.jacobian(frame), _fresh(robot, q2).jacobian(frame))
    w1 = first.manipulability("ee").w
    assert w1 == _fresh(robot, q1).manipulability("ee").w
    assert second.manipulability("ee").w == _fresh(robot, q2).manipulability("ee").w
    assert w1 != second.manipulability("ee").w
    # ... and what it had cached is unchanged.
    np.testing.assert_array_equal(first.frame_pose("ee"), pose_1)
    np.testing.assert_array_equal(first.frame_pose("ee"), frame_pose(robot, q1, "ee"))


def test_answers_equal_the_free_functions_and_are_cached_read_only() -> None:
    robot = youbot()
    q = robot.random_configuration(np.random.default_rng(5))
    state = KinematicState(robot, q)
    np.testing.assert_array_equal(state.jacobian("ee"), jacobian(robot, q, "ee"))
    assert state.jacobian("ee") is state.jacobian("ee")  # computed once
    assert state.manipulability("ee") is state.manipulability("ee")
    evaluation = evaluate_manipulability(robot, q, "ee")
    np.testing.assert_array_equal(state.manipulability("ee").gradient, evaluation.gradient)
    with pytest.raises(ValueError, match="read-only"):
        state.jacobian("ee")[0, 0] = 1.0
    returned = jacobian(robot, q, "ee")
    returned[0, 0] = 1.0  # the free functions hand out copies
    assert state.jacobian("ee")[0, 0] != 1.0
    offset = np.array([0.01, -0.02, 0.03])
    np.testing.assert_allclose(
        state.point_jacobian("ee", offset), point_jacobian(robot, q, "ee", offset), atol=0
    )


def test_q_is_validated_once_and_bad_buffers_are_refused() -> None:
    robot = youbot()
    with pytest.raises(ShapeError, match=r"q must have shape \(8,\)"):
        KinematicState(robot, np.zeros(3))
    other = get_robot("youbot-unicycle")
    with pytest.raises(ConfigurationError, match="kinematic buffer belongs to"):
        KinematicState(robot, robot.home(), buffer=KinematicBuffer(other))
    state = KinematicState(robot, robot.home())
    with pytest.raises(ConfigurationError, match="needs the coordinate rates"):
        state.frame_bias_acceleration("ee")


@pytest.mark.parametrize("name", [*ROBOTS, "tiago-unicycle", "panda-fixed"])
def test_kinematic_hessian_is_the_derivative_of_the_coordinate_jacobian(name: str) -> None:
    robot = get_robot(name)
    rng = np.random.default_rng(11)
    q = robot.random_configuration(rng)
    frame = robot.ee_frame
    H = KinematicState(robot, q).kinematic_hessian(frame)  # (n, 6, n)
    h = 1e-6
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = h
        plus = _fresh(robot, q + e).coordinate_jacobian(frame)
        minus = _fresh(robot, q - e).coordinate_jacobian(frame)
        np.testing.assert_allclose(H[k], (plus - minus) / (2 * h), atol=1e-6)


def test_sagittal_rcm_is_eq_3_2_with_the_point_behind_the_end_effector() -> None:
    """The controller's RCM equals the general two-point form and moves as its Jacobian says."""
    robot = youbot()
    rng = np.random.default_rng(2)
    L, alpha, d_alpha = 0.1, 3.7, 0.3
    for _ in range(5):
        q = robot.random_configuration(rng)
        state = KinematicState(robot, q)
        pose, J = state.frame_pose("ee"), state.jacobian("ee")
        p, z = pose[:3, 3], pose[:3, 2]
        point, J_rcm = sagittal_rcm(p, z, J, L, alpha)
        behind = np.array([0.0, 0.0, -L])
        general = rcm_beyond_points(
            state.point_position("ee", behind), p, state.point_jacobian("ee", behind), J[:3], alpha
        )
        np.testing.assert_allclose(point, general.point, atol=1e-12)
        np.testing.assert_allclose(J_rcm, general.jacobian, atol=1e-12)
        u = rng.normal(size=robot.n_u)
        h = 1e-6

        def rcm_at(t: float, q: np.ndarray = q, u: np.ndarray = u) -> np.ndarray:
            pose_t = frame_pose(robot, robot.integrate(q, t * u, 1.0), "ee")
            return pose_t[:3, 3] + (alpha + t * d_alpha) * L * pose_t[:3, 2]

        fd = (rcm_at(h) - rcm_at(-h)) / (2 * h)
        np.testing.assert_allclose(J_rcm @ np.append(u, d_alpha), fd, atol=1e-6)


def test_controller_step_runs_one_kinematics_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    """Per period: one Hessian pass, which also gives the placements and Jacobians, and no other.

    The state runs a pass only when first asked, and the controller's first question (the
    manipulability gradient) needs the Hessians.
    """
    robot = youbot()
    controller = OrbitController(robot)
    counts = {
        "forwardKinematics": 0,
        "computeJointJacobians": 0,
        "computeJointKinematicHessians": 0,
    }
    for name in counts:
        original = getattr(pin, name)

        def counting(*args: object, name: str = name, original: object = original) -> object:
            counts[name] += 1
            return original(*args)  # type: ignore[operator]

        monkeypatch.setattr(pin, name, counting)
    controller.step(robot.home(), OrbitCommand(180.0, 0.0, 0.5), np.array([1.1, 0.0, 0.3]), 0.01)
    assert counts == {
        "forwardKinematics": 0,
        "computeJointJacobians": 0,
        "computeJointKinematicHessians": 1,
    }


def test_frame_placement_after_the_pose_has_pinocchios_bits() -> None:
    """A frame's SE3 copied from its taken pose equals Pinocchio's frame placement bit for bit."""
    robot = youbot()
    rng = np.random.default_rng(17)
    for _ in range(200):
        q = robot.random_configuration(rng)
        posed = KinematicState(robot, q)
        posed.frame_pose("arm_link_3")
        copied = posed.frame_placement("arm_link_3")
        fresh = KinematicState(robot, q).frame_placement("arm_link_3")
        assert copied.rotation.tobytes() == fresh.rotation.tobytes()
        assert copied.translation.tobytes() == fresh.translation.tobytes()
