"""Kinematics of the youBot: pose, Jacobian, manipulability, and a self-motion that raises it.

Holds the end-effector position fixed (null-space projection of the position task) while the
gradient of H0 = w^2 drives the arm and the base; prints how w grows and how little the gripper
moves. Run: ``python examples/01_youbot_kinematics.py``.
"""

from __future__ import annotations

import numpy as np

from carote.kinematics import command_gradient, evaluate_manipulability, frame_pose
from carote.robots import youbot


def main() -> None:
    robot = youbot()
    q = robot.home()
    start = frame_pose(robot, q, "ee")[:3, 3]
    dt, gain = 0.01, 2.0
    for step in range(301):
        evaluation = evaluate_manipulability(robot, q, "ee", rows="position")
        J = evaluation.jacobian[:3]  # (3, n_u) position rows
        J_pinv = np.linalg.pinv(J)
        null_space = np.eye(robot.n_u) - J_pinv @ J
        error = start - evaluation.pose[:3, 3]
        u = J_pinv @ (10.0 * error) + null_space @ (
            gain * command_gradient(robot, q, evaluation.gradient)
        )
        u = np.clip(u, -robot.velocity_limit, robot.velocity_limit)
        if step % 50 == 0:
            drift = np.linalg.norm(evaluation.pose[:3, 3] - start)
            print(
                f"t = {step * dt:4.2f} s   w = {evaluation.w:.4f}   gripper drift = {drift:.2e} m"
            )
        q = robot.integrate(q, u, dt)
        q[: robot.n_a] = np.clip(
            q[: robot.n_a], robot.position_lower[: robot.n_a], robot.position_upper[: robot.n_a]
        )


if __name__ == "__main__":
    main()
