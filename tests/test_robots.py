"""Building models from URDFs, the youBot's parameters, limits and base kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from carote.kinematics import frame_pose, jacobian
from carote.robots import BASE_FRAME, MobileManipulator, youbot, youbot_urdf_path
from carote.robots.youbot_description import ARM_JOINTS, CANDLE, EE_OFFSET

from .conftest import example_robot_data_dir, get_robot


def test_sizes_and_ordering(robot: MobileManipulator) -> None:
    assert robot.n == robot.n_a + robot.n_b
    assert robot.n_u == robot.n_a + robot.n_ub
    assert robot.joint_names[: robot.n_a] == robot.arm_joint_names
    assert robot.joint_names[robot.n_a :] == robot.base.coordinate_names
    assert robot.command_names[robot.n_a :] == robot.base.command_names
    assert len(robot.velocity_limit) == robot.n_u
    assert np.all(robot.velocity_limit > 0)
    assert robot.ee_frame in robot.frame_names
    assert BASE_FRAME in robot.frame_names


def test_youbot_matches_published_parameters() -> None:
    robot = youbot()
    assert robot.arm_joint_names == tuple(f"arm_joint_{i}" for i in range(1, 6))
    assert (robot.n_a, robot.n_b, robot.n_u) == (5, 3, 8)
    np.testing.assert_allclose(robot.position_lower[:5], [0, 0, -5.1836, 0, 0])
    np.testing.assert_allclose(robot.position_upper[:5], [5.8992, 2.7053, 0, 3.5779, 5.8469])
    np.testing.assert_allclose(robot.velocity_limit[:5], np.pi / 2)
    assert robot.within_limits(robot.home())
    # The candle pose stretches the arm straight up: every joint frame's rotation is the identity,
    # and the end effector sits at the sum of the link offsets above the arm mount.
    q = np.concatenate([CANDLE, np.zeros(3)])
    pose = frame_pose(robot, q, "ee")
    np.testing.assert_allclose(pose[:3, :3], np.eye(3), atol=1e-12)
    height = 0.0815 + 0.046 + sum(j.origin[2] for j in ARM_JOINTS) + EE_OFFSET
    forward = 0.143 + sum(j.origin[0] for j in ARM_JOINTS)
    np.testing.assert_allclose(pose[:3, 3], [forward, 0.0, height], atol=1e-12)
    # Joints 2-4 are parallel (about y) at any configuration: their angular columns coincide.
    J = jacobian(robot, robot.random_configuration(np.random.default_rng(1)), "ee")
    np.testing.assert_allclose(J[3:, 1], J[3:, 2], atol=1e-12)
    np.testing.assert_allclose(J[3:, 2], J[3:, 3], atol=1e-12)


def test_youbot_ee_z_axis_is_the_gripper_axis() -> None:
    robot = youbot()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = robot.random_configuration(rng)
        wrist = frame_pose(robot, q, "arm_link_5")
        ee = frame_pose(robot, q, "ee")
        np.testing.assert_allclose(ee[:3, 3] - wrist[:3, 3], EE_OFFSET * ee[:3, 2], atol=1e-12)


def test_urdf_from_string_equals_urdf_from_path() -> None:
    with open(youbot_urdf_path()) as handle:
        xml = handle.read()
    from_string = MobileManipulator.from_urdf(xml, base="unicycle", ee_frame="ee")
    from_path = MobileManipulator.from_urdf(youbot_urdf_path(), base="unicycle", ee_frame="ee")
    q = from_path.random_configuration(np.random.default_rng(0))
    np.testing.assert_allclose(frame_pose(from_string, q, "ee"), frame_pose(from_path, q, "ee"))


def test_mount_places_the_arm_root_in_the_base_frame() -> None:
    robot = get_robot("ur5-holonomic")
    q = robot.neutral()
    q[robot.n_a :] = (1.0, -2.0, 0.5)  # base at (1, -2), heading 0.5 rad
    base_pose = frame_pose(robot, q, BASE_FRAME)
    root = frame_pose(robot, q, "base_link")
    c, s = math.cos(0.5), math.sin(0.5)
    np.testing.assert_allclose(base_pose[:3, 3], [1.0, -2.0, 0.0], atol=1e-15)
    expected_root = np.array([1.0, -2.0, 0.5]) + np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ [
        0.3,
        0.0,
        0.0,
    ]
    np.testing.assert_allclose(root[:3, 3], expected_root, atol=1e-12)
    yaw = math.atan2(root[1, 0], root[0, 0])
    assert yaw == pytest.approx(0.5 + math.pi / 6)


def test_locked_joints_are_held_at_their_values() -> None:
    robot = get_robot("tiago-unicycle")
    assert "head_2_joint" not in robot.joint_names
    assert "wheel_left_joint" not in robot.joint_names
    other = MobileManipulator.from_urdf(
        example_robot_data_dir() / "tiago_description/robots/tiago_no_hand.urdf",
        base="unicycle",
        ee_frame="head_2_link",
        arm_joints=["head_1_joint"],
        locked={"head_2_joint": 0.4},
    )
    pose = frame_pose(other, other.neutral(), "head_2_link")
    zero = MobileManipulator.from_urdf(
        example_robot_data_dir() / "tiago_description/robots/tiago_no_hand.urdf",
        base="unicycle",
        ee_frame="head_2_link",
        arm_joints=["head_1_joint"],
    )
    assert not np.allclose(pose[:3, :3], frame_pose(zero, zero.neutral(), "head_2_link")[:3, :3])


def test_continuous_joints_are_plain_angles() -> None:
    robot = get_robot("kinova-unicycle")
    unbounded = ~np.isfinite(robot.position_lower[: robot.n_a])
    assert unbounded.sum() == 3
    q = robot.random_configuration(np.random.default_rng(5))
    q_turned = q.copy()
    q_turned[: robot.n_a][unbounded] += 2 * np.pi
    np.testing.assert_allclose(
        frame_pose(robot, q, robot.ee_frame),
        frame_pose(robot, q_turned, robot.ee_frame),
        atol=1e-12,
    )
    np.testing.assert_allclose(robot.from_pinocchio(robot.to_pinocchio(q)), q, atol=1e-12)


def test_base_velocity_limits_are_configurable() -> None:
    robot = youbot(base_velocity_limits=(0.8, 0.6, 1.5))
    np.testing.assert_allclose(robot.velocity_limit[5:], [0.8, 0.6, 1.5])
    assert youbot("unicycle").velocity_limit.shape == (7,)


def test_integrate_base_exactly() -> None:
    """Holonomic: constant body twist traces an arc; unicycle: constant (v, omega) likewise."""
    robot = youbot()
    q = robot.home()
    q[5:] = (0.5, 0.2, 0.3)
    u = np.zeros(8)
    u[5:] = (0.4, 0.0, 0.5)  # forward at 0.4 m/s while turning at 0.5 rad/s: radius 0.8 m
    end = robot.integrate(q, u, math.pi / 0.5)  # half a turn
    assert end[7] == pytest.approx(0.3 + math.pi)
    heading = np.array([math.cos(0.3), math.sin(0.3)])
    left = np.array([-math.sin(0.3), math.cos(0.3)])
    np.testing.assert_allclose(end[5:7], q[5:7] + 2 * 0.8 * left, atol=1e-12)
    sideways = np.zeros(8)
    sideways[6] = 0.25
    moved = robot.integrate(q, sideways, 2.0)
    np.testing.assert_allclose(moved[5:7], q[5:7] + 0.5 * left, atol=1e-15)
    assert heading @ (moved[5:7] - q[5:7]) == pytest.approx(0.0, abs=1e-15)
    uni = youbot("unicycle")
    qu = uni.home()
    qu[5:] = q[5:]
    uu = np.zeros(7)
    uu[5:] = (0.4, 0.5)
    np.testing.assert_allclose(uni.integrate(qu, uu, math.pi / 0.5)[5:], end[5:], atol=1e-12)


def test_fixed_base_has_no_base_coordinates() -> None:
    robot = youbot("fixed")
    assert (robot.n_b, robot.n_u, robot.n) == (0, 5, 5)
    assert robot.command_map(robot.home()).shape == (5, 5)
    assert robot.pfaffian(robot.home()).shape == (5, 0)


def test_default_arm_joints_are_all_one_dof_joints() -> None:
    robot = MobileManipulator.from_urdf(
        example_robot_data_dir() / "panda_description/urdf/panda.urdf",
        base="fixed",
        ee_frame="panda_hand_tcp",
    )
    assert robot.n_a == 9  # seven arm joints and two finger joints
