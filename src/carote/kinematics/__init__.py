"""Kinematics of mobile manipulators: poses, Jacobians, RCM and manipulability (section 2.1)."""

from carote.kinematics.forward import (
    JacobianSplit,
    coordinate_jacobian,
    frame_bias_acceleration,
    frame_pose,
    jacobian,
    jacobian_split,
    point_jacobian,
    point_position,
    pose_and_jacobian,
    skew,
)
from carote.kinematics.manipulability import (
    ManipulabilityEllipsoid,
    ManipulabilityEvaluation,
    command_gradient,
    evaluate_manipulability,
    inverse_condition,
    manipulability,
    manipulability_ellipsoid,
    manipulability_gradient,
    task_rows,
)
from carote.kinematics.rcm import (
    RCMState,
    alpha_for_distance,
    closest_line_parameter,
    rcm_between,
    rcm_beyond,
)

__all__ = [
    "JacobianSplit",
    "ManipulabilityEllipsoid",
    "ManipulabilityEvaluation",
    "RCMState",
    "alpha_for_distance",
    "closest_line_parameter",
    "command_gradient",
    "coordinate_jacobian",
    "evaluate_manipulability",
    "frame_bias_acceleration",
    "frame_pose",
    "inverse_condition",
    "jacobian",
    "jacobian_split",
    "manipulability",
    "manipulability_ellipsoid",
    "manipulability_gradient",
    "point_jacobian",
    "point_position",
    "pose_and_jacobian",
    "rcm_between",
    "rcm_beyond",
    "skew",
    "task_rows",
]
