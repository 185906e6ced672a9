r"""The vehicle as a Pinocchio model with a floating base, for the momentum observer (thesis 4.1).

The model is built from the same body tree as the MJCF (:func:`vehicle_body_tree`), joint for joint
and in the same order, so its mass matrix and bias forces equal MuJoCo's once the two velocity
conventions are reconciled:

- MuJoCo's free joint: ``qpos = [p, quat_wxyz]``, ``qvel = [v_world, omega_body]`` (the base origin's
  velocity in the world frame, the angular velocity in the base frame);
- Pinocchio's free flyer: ``q = [p, quat_xyzw]``, ``v = [v_body, omega_body]`` (both in the base frame).

With R the base orientation, ``qvel = T v`` for ``T = diag(R, I, I)``; power conservation gives the
generalized forces ``tau_pin = T^T tau_mj`` and, from ``M_mj (T dv + dT v) + c_mj = tau_mj``,

.. math:: M = T^T M_{mj} T, \qquad b = T^T (c_{mj} + M_{mj} \dot T v), \qquad
          \dot T v = (R (\omega \times v_b), 0, 0).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote import validation as check
from carote.vehicles._state_kernel import pinocchio_state_kernel
from carote.vehicles.body_tree import vehicle_body_tree
from carote.vehicles.parameters import ABSOLEM, VehicleParameters

__all__ = [
    "generalized_force_to_pinocchio",
    "mujoco_to_pinocchio_state",
    "vehicle_pinocchio_model",
    "velocity_map",
]

FloatArray = npt.NDArray[np.float64]


def vehicle_pinocchio_model(params: VehicleParameters = ABSOLEM) -> pin.Model:
    """The floating-base Pinocchio model of the vehicle, joints named as the MuJoCo joints.

    Welded bodies (the track frames) are merged into their parent joint's inertia; every body gets
    a ``BODY`` frame of its name. Armatures of the hinges go into ``model.armature``, which
    ``pin.crba`` and ``pin.rnea`` include.

    Args:
        params: The parameter table.

    Returns:
        A model with ``nq = 7 + n`` and ``nv = 6 + n`` for the ``n`` hinges (flippers and wheels).
    """
    model = pin.Model()
    model.name = "absolem"
    joint_of: dict[str, int] = {}
    placement_of: dict[str, pin.SE3] = {}  # body frame in its joint's frame
    frame_of_joint: dict[int, int] = {0: 0}  # the universe frame is frame 0
    for body in vehicle_body_tree(params):
        parent_joint = joint_of.get(body.parent, 0)
        in_parent = pin.SE3(np.eye(3), np.asarray(body.pos, dtype=np.float64))
        parent_placement = placement_of.get(body.parent, pin.SE3.Identity())
        placement = parent_placement * in_parent
        if body.joint == "free":
            joint_model: pin.JointModel = pin.JointModelFreeFlyer()
        elif body.joint == "hinge":
            axis = np.asarray(body.axis, dtype=np.float64)
            joint_model = (
                pin.JointModelRY() if np.allclose(axis, (0.0, 1.0, 0.0))
                else pin.JointModelRevoluteUnaligned(axis)
            )  # fmt: skip
        else:
            joint_model = None
        if joint_model is not None:
            index = model.addJoint(parent_joint, joint_model, placement, body.name)
            joint_of[body.name] = index
            placement_of[body.name] = pin.SE3.Identity()
            frame_of_joint[index] = model.addJointFrame(index, frame_of_joint[parent_joint])
            if body.joint == "hinge":
                model.armature[model.joints[index].idx_v] = body.armature
        else:
            index = parent_joint
            joint_of[body.name] = index
            placement_of[body.name] = placement
        inertia = pin.Inertia(
            body.mass, np.asarray(body.com, dtype=np.float64), np.diag(np.asarray(body.inertia))
        )
        model.appendBodyToJoint(index, inertia, placement_of[body.name])
        model.addBodyFrame(body.name, index, placement_of[body.name], frame_of_joint[index])
    return model


def velocity_map(qpos: npt.ArrayLike, nv: int) -> FloatArray:
    """The matrix T with ``qvel_mujoco = T v_pinocchio``: ``diag(R, I_3, I_{nv-6})`` [-].

    Args:
        qpos: MuJoCo configuration (base position, quaternion w x y z, joints).
        nv: Number of velocity coordinates.
    """
    q = np.asarray(qpos, dtype=np.float64)
    R = pin.Quaternion(q[3], q[4], q[5], q[6]).normalized().toRotationMatrix()
    T = np.eye(nv)
    T[:3, :3] = R
    return T


def mujoco_to_pinocchio_state(
    qpos: npt.ArrayLike, qvel: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Pinocchio's ``(q, v)`` from MuJoCo's ``(qpos, qvel)`` of the vehicle.

    Args:
        qpos: MuJoCo configuration, length ``7 + n``.
        qvel: MuJoCo velocity, length ``6 + n``.

    Returns:
        ``q`` with the quaternion reordered to x y z w and normalized, and ``v`` with the base's
        linear velocity expressed in the base frame.
    """
    if (
        type(qpos) is np.ndarray
        and type(qvel) is np.ndarray
        and qpos.dtype == np.float64
        and qvel.dtype == np.float64
        and qpos.ndim == 1
        and qpos.size >= 7
        and qvel.shape == (qpos.size - 1,)
    ):  # MuJoCo's own vectors (every physics step): the same arithmetic, compiled
        q, v, finite = pinocchio_state_kernel()(qpos, qvel)
        if finite:
            return q, v
    q = np.array(qpos, dtype=np.float64)
    v = np.array(qvel, dtype=np.float64)
    if v.shape != (q.size - 1,) or not math.isfinite(v @ v):
        v = check.vector("qvel", qvel, q.size - 1).copy()  # raises, naming the argument
    # plain floats: this runs every physics step, where Pinocchio's quaternion costs microseconds
    w, x, y, z = q[3:7].tolist()
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    q[3:7] = (x, y, z, w)
    a, b, c = v[:3].tolist()  # world-frame velocity; R^T of the unit quaternion rotates it
    v[0] = (1.0 - 2.0 * (y * y + z * z)) * a + 2.0 * (x * y + w * z) * b + 2.0 * (x * z - w * y) * c
    v[1] = 2.0 * (x * y - w * z) * a + (1.0 - 2.0 * (x * x + z * z)) * b + 2.0 * (y * z + w * x) * c
    v[2] = 2.0 * (x * z + w * y) * a + 2.0 * (y * z - w * x) * b + (1.0 - 2.0 * (x * x + y * y)) * c
    return q, v


def generalized_force_to_pinocchio(qpos: npt.ArrayLike, force_mujoco: npt.ArrayLike) -> FloatArray:
    """Generalized force in Pinocchio's coordinates, ``T^T f`` (same power on the same motion).

    Args:
        qpos: MuJoCo configuration.
        force_mujoco: A MuJoCo generalized force (``qfrc_actuator``, ``qfrc_constraint``, ...).
    """
    f = np.asarray(force_mujoco, dtype=np.float64)
    return velocity_map(qpos, f.size).T @ f
