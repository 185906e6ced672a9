"""Redundancy resolution: inverses, SNS, and a side-by-side with pink's QP-based IK.

The pink comparison solves the same two tasks on the youBot (end-effector pose, then a posture
task) from the same state, under the same joint position and velocity limits: pink as one
weighted QP (daqp), CAROTE with strict priority: SNS on the pose task and the posture task as the
null-space velocity (eq. 2.19 under bounds). Both timings include computing the tasks from the
robot state. The task-1 residual of each is printed under the table.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from carote.kinematics import frame_pose, jacobian, pose_and_jacobian
from carote.redundancy import dls, joint_velocity_bounds, pseudo_inverse, sns, sns_stack
from carote.robots import youbot
from harness import Case

rng = np.random.default_rng(0)
J68 = rng.normal(size=(6, 8))

# SNS with active bounds: a 6 x 8 task whose least-norm solution exceeds the box.
SNS_J = rng.normal(size=(6, 8))
SNS_DX = rng.normal(size=6) * 3.0
SNS_LOWER, SNS_UPPER = -0.5 * np.ones(8), 0.5 * np.ones(8)

robot = youbot()
q = robot.home()
q[robot.n_a :] = (0.3, -0.2, 0.0)  # heading 0: base-frame and world-frame rates coincide
DT = 0.01  # control period [s]
GAIN = 2.0  # task gain [1/s]; pink's gain is the fraction of the error closed per period
target = frame_pose(robot, q, "ee")
target[:3, 3] += (0.15, -0.25, 0.10)
target[:3, :3] = pin.exp3(np.array([0.2, -0.3, 0.4])) @ target[:3, :3]
q_posture = robot.home()
q_posture[robot.n_a :] = q[robot.n_a :]


def carote_tasks(q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """End-effector pose task (world-aligned twist) and a posture task, in command space."""
    pose, J = pose_and_jacobian(robot, q, "ee")
    error = np.concatenate([target[:3, 3] - pose[:3, 3], pin.log3(target[:3, :3] @ pose[:3, :3].T)])
    return [(J, GAIN * error), (robot.command_map(q), GAIN * (q_posture - q))]


def carote_bounds(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = -robot.velocity_limit.copy(), robot.velocity_limit.copy()
    arm = slice(0, robot.n_a)
    lower[arm], upper[arm] = joint_velocity_bounds(
        q[arm],
        robot.position_lower[arm],
        robot.position_upper[arm],
        robot.velocity_limit[arm],
        DT,
    )
    return lower, upper


def carote_step() -> object:
    (J1, dx1), (J2, dx2) = carote_tasks(q)
    lower, upper = carote_bounds(q)
    # Posture as the null-space velocity: J2 is diag(I, G), so its least-norm inverse is J2^T.
    return sns(J1, dx1, lower, upper, dq_null=J2.T @ dx2)


def _carote_note() -> str:
    result = carote_step()
    J1, dx1 = carote_tasks(q)[0]
    residual = np.linalg.norm(J1 @ result.dq - dx1)  # type: ignore[attr-defined]
    return (
        f"task-1 residual {residual:.3e} (of |dx1| = {np.linalg.norm(dx1):.3f}), "
        f"scale {result.scale:.4f}"  # type: ignore[attr-defined]
    )


CASES = [
    Case("pseudo_inverse 6 x 8 (SVD)", lambda: pseudo_inverse(J68), target_us=15.0),
    Case("numpy.linalg.pinv 6 x 8 (peer)", lambda: np.linalg.pinv(J68)),
    Case("dls 6 x 8", lambda: dls(J68, 0.05), target_us=15.0),
    Case(
        "sns 6 x 8, active bounds (basic)",
        lambda: sns(SNS_J, SNS_DX, SNS_LOWER, SNS_UPPER),
        target_us=60.0,
    ),
    Case(
        "sns 6 x 8, active bounds (optimal)",
        lambda: sns(SNS_J, SNS_DX, SNS_LOWER, SNS_UPPER, variant="optimal"),
    ),
    Case(
        "youBot pose + posture: CAROTE priority + SNS",
        carote_step,
        peer="youBot pose + posture: pink solve_ik (daqp)",
        note=_carote_note,
    ),
]


HEADING_ROW = np.zeros((1, robot.n_u))
HEADING_ROW[0, -1] = 1.0  # yaw-rate command of the base


def _three_tasks() -> object:
    """End-effector position, then two orientation rows, then the base heading (6 of 8 rows)."""
    pose = frame_pose(robot, q, "ee")
    J = jacobian(robot, q, "ee")
    position = (J[:3], GAIN * (target[:3, 3] - pose[:3, 3]))
    axis = (J[3:5], GAIN * pin.log3(target[:3, :3] @ pose[:3, :3].T)[:2])
    heading = (HEADING_ROW, np.array([GAIN * (0.3 - q[-1])]))
    lower, upper = carote_bounds(q)
    return sns_stack([position, axis, heading], lower, upper)


def _three_task_stack() -> list[tuple[np.ndarray, np.ndarray]]:
    pose, J = pose_and_jacobian(robot, q, "ee")
    return [
        (J[:3], GAIN * (target[:3, 3] - pose[:3, 3])),
        (J[3:5], GAIN * pin.log3(target[:3, :3] @ pose[:3, :3].T)[:2]),
        (HEADING_ROW, np.array([GAIN * (0.3 - q[-1])])),
    ]


STACK = _three_task_stack()
STACK_BOUNDS = carote_bounds(q)
CASES.append(
    Case(
        "youBot three-task sns_stack (tasks given)",
        lambda: sns_stack(STACK, *STACK_BOUNDS),
        target_us=150.0,
    )
)
CASES.append(Case("youBot three-task sns_stack incl. kinematics + bounds", _three_tasks))

try:
    import pink
    from pink.tasks import FrameTask, PostureTask
except ImportError:  # pragma: no cover - pink is a bench extra
    pink = None

if pink is not None:
    pink_model = pin.Model(robot.pinocchio_model)
    pink_model.velocityLimit[: robot.n_b] = robot.velocity_limit[robot.n_a :]
    pink_data = pink_model.createData()
    q_pin = robot.to_pinocchio(q)
    configuration = pink.Configuration(pink_model, pink_data, q_pin)
    frame_task = FrameTask("ee", position_cost=1.0, orientation_cost=1.0, gain=GAIN * DT)
    frame_task.set_target(pin.SE3(target[:3, :3].copy(), target[:3, 3].copy()))
    posture_task = PostureTask(cost=1e-3, gain=GAIN * DT)
    posture_task.set_target(robot.to_pinocchio(q_posture))
    pink_tasks = [frame_task, posture_task]

    def pink_step() -> np.ndarray:
        configuration.update(q_pin)
        return pink.solve_ik(configuration, pink_tasks, DT, solver="daqp")

    def _pink_note() -> str:
        v = pink_step()
        # Pink's own task-1 objective: J dq + gain e, with dq = v dt.
        J1 = frame_task.compute_jacobian(configuration)
        e1 = frame_task.compute_error(configuration)
        residual_own = np.linalg.norm(J1 @ v * DT + GAIN * DT * e1) / DT
        # And on CAROTE's task definition (world-aligned twist of the same target).
        J_c, dx_c = carote_tasks(q)[0]
        u = np.concatenate([v[robot.velocity_columns][: robot.n_a], v[: robot.n_b]])
        residual_carote = np.linalg.norm(J_c @ u - dx_c)
        return (
            f"task-1 residual {residual_own:.3e} on pink's own task, {residual_carote:.3e} on "
            "CAROTE's (same target, same gain)"
        )

    CASES.append(Case("youBot pose + posture: pink solve_ik (daqp)", pink_step, note=_pink_note))
