"""Every bad input raises a CaroteError subclass whose message says what is valid."""

from __future__ import annotations

import numpy as np
import pytest

from carote.errors import (
    BaseTypeError,
    CaroteError,
    ConfigurationError,
    DegenerateGeometryError,
    KinematicChainError,
    NonFiniteError,
    ShapeError,
    UnknownFrameError,
    UnknownJointError,
    URDFError,
)
from carote.kinematics import (
    command_gradient,
    frame_pose,
    jacobian,
    manipulability,
    manipulability_gradient,
    point_jacobian,
    rcm_between,
    rcm_beyond,
)
from carote.robots import MobileManipulator, youbot, youbot_urdf_path

from .conftest import example_robot_data_dir


@pytest.fixture(scope="module")
def bot() -> MobileManipulator:
    return youbot()


@pytest.mark.parametrize(
    "function",
    [
        lambda r, q: frame_pose(r, q, "ee"),
        lambda r, q: jacobian(r, q, "ee"),
        lambda r, q: manipulability(r, q, "ee"),
        lambda r, q: manipulability_gradient(r, q, "ee"),
        lambda r, q: point_jacobian(r, q, "ee", np.zeros(3)),
        lambda r, q: r.integrate(q, np.zeros(r.n_u), 0.1),
        lambda r, q: r.within_limits(q),
    ],
)
def test_bad_configurations(bot: MobileManipulator, function) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ShapeError, match=r"q must have shape \(8,\), got shape \(7,\)"):
        function(bot, np.zeros(7))
    with pytest.raises(ShapeError):
        function(bot, np.zeros((8, 1)))
    with pytest.raises(ShapeError):
        function(bot, "not numbers")
    bad = bot.home()
    bad[3] = np.nan
    with pytest.raises(NonFiniteError, match=r"flat indices \[3\]"):
        function(bot, bad)
    bad[3] = np.inf
    with pytest.raises(NonFiniteError):
        function(bot, bad)


def test_errors_share_one_base_and_are_value_errors(bot: MobileManipulator) -> None:
    with pytest.raises(CaroteError):
        jacobian(bot, np.zeros(3), "ee")
    with pytest.raises(ValueError, match="shape"):
        jacobian(bot, np.zeros(3), "ee")


def test_unknown_frame_lists_the_valid_frames(bot: MobileManipulator) -> None:
    with pytest.raises(UnknownFrameError, match="unknown frame 'gripper'") as info:
        frame_pose(bot, bot.home(), "gripper")
    assert "'ee'" in str(info.value)
    assert "ee" in info.value.valid
    assert info.value.name == "gripper"


def test_bad_commands_and_durations(bot: MobileManipulator) -> None:
    with pytest.raises(ShapeError, match=r"u must have shape \(8,\)"):
        bot.integrate(bot.home(), np.zeros(7), 0.1)
    with pytest.raises(NonFiniteError):
        bot.integrate(bot.home(), np.full(8, np.nan), 0.1)
    with pytest.raises(NonFiniteError):
        bot.integrate(bot.home(), np.zeros(8), float("inf"))


def test_bad_rows_and_offsets(bot: MobileManipulator) -> None:
    with pytest.raises(ConfigurationError, match="'full', 'orientation', 'position'"):
        manipulability(bot, bot.home(), "ee", rows="linear")
    with pytest.raises(ShapeError):
        manipulability(bot, bot.home(), "ee", rows=np.eye(5))
    with pytest.raises(ShapeError):
        point_jacobian(bot, bot.home(), "ee", np.zeros(2))
    with pytest.raises(ShapeError):
        command_gradient(bot, bot.home(), np.zeros(7))


def test_rcm_bad_parameters_and_degenerate_line(bot: MobileManipulator) -> None:
    q = bot.home()
    with pytest.raises(ConfigurationError, match=r"lam must lie in \[0, 1\]"):
        rcm_between(bot, q, "arm_link_5", "ee", 1.5)
    with pytest.raises(ConfigurationError, match="alpha must be >= 0"):
        rcm_beyond(bot, q, "arm_link_5", "ee", -0.1)
    with pytest.raises(DegenerateGeometryError, match="coincident origins"):
        rcm_between(bot, q, "arm_link_5", "arm_joint_5", 0.5)
    with pytest.raises(ShapeError):
        rcm_beyond(bot, q, "arm_link_5", "ee", 1.0, target=np.zeros(2))
    with pytest.raises(UnknownFrameError):
        rcm_beyond(bot, q, "arm_link_5", "nowhere", 1.0)


def test_model_construction_errors() -> None:
    with pytest.raises(BaseTypeError, match="'fixed', 'holonomic', 'unicycle'"):
        youbot("tracked")
    with pytest.raises(BaseTypeError):
        MobileManipulator.from_urdf(youbot_urdf_path(), base="omni")
    with pytest.raises(URDFError, match="cannot read URDF file"):
        MobileManipulator.from_urdf("/no/such/robot.urdf")
    with pytest.raises(URDFError, match="could not parse"):
        MobileManipulator.from_urdf("<robot name='x'><link name='a'></robot>")
    with pytest.raises(URDFError, match="no movable joint"):
        MobileManipulator.from_urdf("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(UnknownJointError, match="unknown joint 'elbow'") as info:
        MobileManipulator.from_urdf(youbot_urdf_path(), arm_joints=["arm_joint_1", "elbow"])
    assert "arm_joint_1" in info.value.valid
    with pytest.raises(UnknownJointError):
        MobileManipulator.from_urdf(youbot_urdf_path(), locked={"wrist": 0.0})
    with pytest.raises(UnknownFrameError):
        MobileManipulator.from_urdf(youbot_urdf_path(), ee_frame="tool")
    with pytest.raises(CaroteError, match="empty"):
        MobileManipulator.from_urdf(youbot_urdf_path(), arm_joints=[])
    with pytest.raises(ConfigurationError, match="rigid transform"):
        MobileManipulator.from_urdf(youbot_urdf_path(), mount=np.ones((4, 4)))
    with pytest.raises(ConfigurationError, match="positive"):
        youbot(base_velocity_limits=(0.5, 0.0, 1.0))
    with pytest.raises(ShapeError):
        youbot(base_velocity_limits=(0.5, 1.0))


def test_frame_not_moved_by_the_arm_joints() -> None:
    """The head of TIAGo is not downstream of its arm: no path from the arm joints to it."""
    with pytest.raises(KinematicChainError, match="not moved by any of the arm joints"):
        MobileManipulator.from_urdf(
            example_robot_data_dir() / "tiago_description/robots/tiago_no_hand.urdf",
            base="unicycle",
            ee_frame="head_2_link",
            arm_joints=[f"arm_{i}_joint" for i in range(1, 8)],
        )
