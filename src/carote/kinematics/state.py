"""The kinematic state of one configuration: validated once, forward kinematics run once.

A control period asks many questions of the same configuration ``q``: the end effector's pose
and Jacobian, the manipulability and its gradient, the Jacobians of the links near an obstacle,
the RCM point. :class:`KinematicState` answers all of them from one validation of ``q``, one
conversion to Pinocchio's ordering and one forward-kinematics pass, computing the Jacobians and
kinematic Hessians at most once, when first asked, and caching every answer for that ``q``.

Every Jacobian has rows ``(linear; angular)`` in the world-aligned frame at the frame's origin
(Pinocchio's ``LOCAL_WORLD_ALIGNED``); columns follow the command ordering ``u = (dq_a, u_b)``
unless the name says *coordinate*, then ``dq = (dq_a, dq_b)`` (eqs. 2.1-2.3).

Arrays returned by a state are read-only views of its cache: copy one before changing it.

Pinocchio buffers. Allocating Pinocchio's ``Data`` costs more than a forward-kinematics pass,
so a state borrows one from a :class:`KinematicBuffer`. A buffer serves one state at a time: a
newer state that borrows it takes it over, and an older state that still needs Pinocchio then
moves to a private buffer of its own and recomputes what it had, so two live states never see
each other's numbers. A controller keeps one buffer and builds a state per period from it; the
free functions of :mod:`carote.kinematics` use one buffer per robot.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Hashable
from typing import TypeVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote import validation as check
from carote.errors import ConfigurationError
from carote.kinematics.manipulability import (
    ManipulabilityEvaluation,
    Rows,
    manipulability_from_derivatives,
    task_rows,
)
from carote.kinematics.rcm import RCMState, rcm_between_points, rcm_beyond_points
from carote.kinematics.spatial import skew
from carote.robots.mobile_manipulator import MobileManipulator
from carote.validation import FloatArray

__all__ = ["KinematicBuffer", "KinematicState"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
T = TypeVar("T")
#: Pinocchio passes a state has run on its buffer, each including the ones before.
_NOTHING, _PLACEMENTS, _JACOBIANS, _HESSIANS = 0, 1, 2, 3


def _frozen(array: FloatArray) -> FloatArray:
    array.setflags(write=False)  # cheaper than assigning flags.writeable
    return array


class KinematicBuffer:
    """A Pinocchio ``Data`` for one robot, lent to one :class:`KinematicState` at a time.

    Attributes:
        robot: The robot whose model the data belongs to.
        data: Pinocchio's work buffer.
        lease: Counter of the states that borrowed the buffer; the current borrower holds the
            latest value.
    """

    __slots__ = ("data", "lease", "robot")

    def __init__(self, robot: MobileManipulator) -> None:
        """Allocate a buffer for ``robot``'s Pinocchio model."""
        self.robot = robot
        self.data = robot.pinocchio_model.createData()
        self.lease = 0

    def borrow(self) -> int:
        """Take the buffer over; returns the lease that identifies the new borrower."""
        self.lease += 1
        return self.lease


_SHARED: weakref.WeakKeyDictionary[MobileManipulator, KinematicBuffer] = weakref.WeakKeyDictionary()


def reorder_to_commands(J_pinocchio: FloatArray, base_map: FloatArray) -> FloatArray:
    """A Jacobian ``(k, nv)`` in Pinocchio's order (base first) as ``(J_a, J_b G)`` ``(k, n_u)``.

    Args:
        J_pinocchio: Columns ``(dq_b, dq_a)`` as Pinocchio orders them.
        base_map: ``G(q_b)`` ``(n_b, n_ub)`` of eq. 2.2.
    """
    n_b, n_ub = base_map.shape
    rows, nv = J_pinocchio.shape
    n_a = nv - n_b
    J: FloatArray = np.empty((rows, n_a + n_ub))
    J[:, :n_a] = J_pinocchio[:, n_b:]
    np.matmul(J_pinocchio[:, :n_b], base_map, out=J[:, n_a:])
    return J


def shared_buffer(robot: MobileManipulator) -> KinematicBuffer:
    """The buffer the free kinematics functions use for ``robot`` (one per robot)."""
    buffer = _SHARED.get(robot)
    if buffer is None:
        buffer = _SHARED[robot] = KinematicBuffer(robot)
    return buffer


class KinematicState:
    """Poses, Jacobians, Hessians, manipulability and RCM of ``robot`` at one configuration.

    Args:
        robot: The robot.
        q: Configuration ``(q_a, q_b)``, shape ``(n,)`` [rad, m]; validated here, once.
        dq: Optional coordinate rates ``(n,)`` [rad/s, m/s], needed only by
            :meth:`frame_bias_acceleration`.
        buffer: The Pinocchio buffer to borrow (default: the robot's shared one).

    Raises:
        ShapeError: ``q`` (or ``dq``) of the wrong length.
        NonFiniteError: NaN or inf in ``q`` (or ``dq``).
    """

    __slots__ = (
        "_buffer",
        "_computed",
        "_dq",
        "_has_velocity",
        "_lease",
        "_memo",
        "_pin_jacobians",
        "_placements",
        "_poses",
        "_q",
        "_q_pin",
        "robot",
    )

    def __init__(
        self,
        robot: MobileManipulator,
        q: npt.ArrayLike,
        dq: npt.ArrayLike | None = None,
        buffer: KinematicBuffer | None = None,
    ) -> None:
        """Validate ``q`` and run forward kinematics once."""
        self.robot = robot
        self._q = _frozen(robot.check_configuration(q).copy())
        self._dq = None if dq is None else _frozen(check.vector("dq", dq, robot.n).copy())
        self._q_pin = robot.to_pinocchio(self._q)
        self._buffer = shared_buffer(robot) if buffer is None else buffer
        if self._buffer.robot is not robot:
            raise ConfigurationError(
                f"the kinematic buffer belongs to {self._buffer.robot.name!r}, not {robot.name!r}"
            )
        self._lease = self._buffer.borrow()
        self._computed = _NOTHING  # Pinocchio's passes are run when first needed
        self._has_velocity = False
        self._poses: dict[int, FloatArray] = {}
        self._placements: dict[int, pin.SE3] = {}
        self._pin_jacobians: dict[int, FloatArray] = {}
        self._memo: dict[Hashable, object] = {}

    # ----------------------------------------------------------------------------------------------
    # Configuration and Pinocchio plumbing
    @property
    def q(self) -> FloatArray:
        """The validated configuration ``(n,)`` (read-only)."""
        return self._q

    @property
    def dq(self) -> FloatArray | None:
        """The validated coordinate rates ``(n,)``, if given (read-only)."""
        return self._dq

    @property
    def q_pinocchio(self) -> FloatArray:
        """The configuration in Pinocchio's ordering and coordinates ``(nq,)``."""
        return self._q_pin

    def _data(self, needed: int = _PLACEMENTS) -> pin.Data:
        """The Pinocchio data at this ``q`` with at least the ``needed`` pass run.

        Passes: ``_PLACEMENTS`` (forward kinematics), ``_JACOBIANS`` (also the joint Jacobians),
        ``_HESSIANS`` (also the kinematic Hessians); each includes the ones before. When another
        state took the buffer, this one moves to a private buffer and runs its passes again.
        """
        buffer = self._buffer
        if buffer.lease != self._lease:
            buffer = self._buffer = KinematicBuffer(self.robot)
            self._lease = buffer.borrow()
            needed = max(needed, self._computed)
            self._computed = _NOTHING
            self._has_velocity = False
        if self._computed < needed:
            model, data = self.robot.pinocchio_model, buffer.data
            if needed == _HESSIANS:
                pin.computeJointKinematicHessians(model, data, self._q_pin)
            elif needed == _JACOBIANS:
                pin.computeJointJacobians(model, data, self._q_pin)
            else:
                pin.forwardKinematics(model, data, self._q_pin)
            self._computed = needed
        return buffer.data

    def _joint_jacobians(self) -> pin.Data:
        return self._data(_JACOBIANS)

    def _hessians(self) -> pin.Data:
        return self._data(_HESSIANS)

    def memo(self, key: Hashable, compute: Callable[[], T]) -> T:
        """``compute()`` once per state and ``key``: a cache for quantities of higher layers.

        The control layer keeps, for instance, the link clearances of a period here, so every
        task that asks for them shares one computation.
        """
        try:
            return self._memo[key]  # type: ignore[return-value]
        except KeyError:
            value = self._memo[key] = compute()
            return value

    # ----------------------------------------------------------------------------------------------
    # Poses
    def frame_pose(self, frame: str) -> FloatArray:
        """``world_T_frame``: the frame's world pose as a 4x4 homogeneous matrix [m]."""
        fid = self.robot.frame_id(frame)
        pose = self._poses.get(fid)
        if pose is None:
            placement = self._placements.get(fid)
            if placement is None:  # a fresh array from Pinocchio's data: no SE3 copy needed
                placement = pin.updateFramePlacement(self.robot.pinocchio_model, self._data(), fid)
            pose = self._poses[fid] = _frozen(np.asarray(placement.homogeneous))
        return pose

    def _placement(self, fid: int) -> pin.SE3:
        placement = self._placements.get(fid)
        if placement is None:
            pose = self._poses.get(fid)
            if pose is None:
                updated = pin.updateFramePlacement(self.robot.pinocchio_model, self._data(), fid)
                placement = pin.SE3(updated)  # a copy: the data may move on
            else:  # the same numbers, copied from the pose already taken
                placement = pin.SE3(pose)
            self._placements[fid] = placement
        return placement

    def frame_placement(self, frame: str) -> pin.SE3:
        """``world_T_frame`` as a Pinocchio ``SE3`` (the state's copy: do not modify it)."""
        return self._placement(self.robot.frame_id(frame))

    def frame_position(self, frame: str) -> FloatArray:
        """World position [m] of the frame's origin ``(3,)``."""
        return self.frame_pose(frame)[:3, 3]

    def frame_rotation(self, frame: str) -> FloatArray:
        """``world_R_frame`` ``(3, 3)``: the frame's axes as columns in world coordinates."""
        return self.frame_pose(frame)[:3, :3]

    def point_position(self, frame: str, offset: npt.ArrayLike) -> FloatArray:
        """World position [m] of the point at ``offset`` [m] in ``frame``'s coordinates."""
        local = check.vector("offset", offset, 3)
        pose = self.frame_pose(frame)
        position: FloatArray = pose[:3, :3] @ local + pose[:3, 3]
        return position

    # ----------------------------------------------------------------------------------------------
    # Jacobians
    def pinocchio_jacobian(self, frame: str) -> FloatArray:
        """Pinocchio's frame Jacobian ``(6, nv)``, columns in Pinocchio's order (base first)."""
        fid = self.robot.frame_id(frame)
        J = self._pin_jacobians.get(fid)
        if J is None:
            J = pin.getFrameJacobian(self.robot.pinocchio_model, self._joint_jacobians(), fid, _LWA)
            J = self._pin_jacobians[fid] = _frozen(J)
        return J

    def base_map(self) -> FloatArray:
        """``G(q_b)`` of eq. 2.2, shape ``(n_b, n_ub)``: base coordinate rates per base command."""
        G = self._memo.get("base_map")
        if G is None:
            G = self._memo["base_map"] = _frozen(
                self.robot.base.command_map(self._q[self.robot.n_a :])
            )
        return G  # type: ignore[return-value]

    def command_map(self) -> FloatArray:
        """``diag(I, G(q_b))`` ``(n, n_u)``: coordinate rates per command (eq. 2.2)."""
        return self.memo(("command_map",), self._command_map)

    def _command_map(self) -> FloatArray:
        robot = self.robot
        full = np.zeros((robot.n, robot.n_u))
        full[: robot.n_a, : robot.n_a] = np.eye(robot.n_a)
        if robot.n_b:
            full[robot.n_a :, robot.n_a :] = self.base_map()
        return _frozen(full)

    def command_jacobian(self, J_pinocchio: FloatArray) -> FloatArray:
        """A Pinocchio-ordered Jacobian ``(k, nv)`` in commands: ``(J_a, J_b G)`` ``(k, n_u)``."""
        if not self.robot.n_b:
            return J_pinocchio
        return reorder_to_commands(J_pinocchio, self.base_map())

    def jacobian(self, frame: str) -> FloatArray:
        r"""Mobile-manipulator Jacobian ``J(q) = (J_a, J_b G(q_b))`` ``(6, n_u)`` (eq. 2.3).

        .. math:: \dot r = J(q) \, u, \quad u = (\dot q_a, \hat{\dot q}_b)
        """
        key = ("jacobian", frame)
        J = self._memo.get(key)
        if J is None:
            J = self._memo[key] = _frozen(self.command_jacobian(self.pinocchio_jacobian(frame)))
        return J  # type: ignore[return-value]

    def coordinate_jacobian(self, frame: str) -> FloatArray:
        """``(J_a, J_b)`` ``(6, n)``: the frame's twist per unit rate of each coordinate."""
        return self.memo(
            ("coordinate_jacobian", frame),
            lambda: _frozen(self.pinocchio_jacobian(frame)[:, self.robot.velocity_columns]),
        )

    def point_jacobian(self, frame: str, offset: npt.ArrayLike) -> FloatArray:
        r"""Linear-velocity Jacobian ``(3, n_u)`` of the point at ``offset`` [m] in ``frame``.

        .. math:: J_p = J_v - [R \, o]_\times J_\omega
        """
        local = check.vector("offset", offset, 3)
        J = self.jacobian(frame)
        lever = self.frame_rotation(frame) @ local
        J_point: FloatArray = J[:3] - skew(lever) @ J[3:]
        return J_point

    def kinematic_hessian(self, frame: str) -> FloatArray:
        """``dJ/dq_k`` of the coordinate Jacobian, shape ``(n, 6, n)``: entry ``k`` is ``dJ/dq_k``.

        From Pinocchio's kinematic Hessian, reordered to CAROTE's coordinates ``(q_a, q_b)``.
        """
        return self.memo(("kinematic_hessian", frame), lambda: self._kinematic_hessian(frame))

    def _kinematic_hessian(self, frame: str) -> FloatArray:
        columns = self.robot.velocity_columns
        nv = self.robot.pinocchio_model.nv
        # Pinocchio's tensor is column-major: as a C-ordered (nv, nv, 6) array, [k, j, i] holds
        # d J_ij / d q_k in Pinocchio's order.
        T = self.pinocchio_hessian(frame).reshape(nv, nv, 6)
        return _frozen(np.ascontiguousarray(T[columns][:, columns].transpose(0, 2, 1)))

    def pinocchio_hessian(self, frame: str) -> FloatArray:
        """Pinocchio's frame kinematic Hessian ``(6, nv, nv)`` in Pinocchio's order."""
        key = ("pinocchio_hessian", frame)
        H = self._memo.get(key)
        if H is None:
            fid = self.robot.frame_id(frame)
            data = self._hessians()
            H = pin.getFrameKinematicHessian(self.robot.pinocchio_model, data, fid, _LWA)
            H = self._memo[key] = _frozen(np.asarray(H))
        return H  # type: ignore[return-value]

    def frame_bias_acceleration(self, frame: str) -> FloatArray:
        """``dJ/dt dq``: the frame's acceleration at zero joint acceleration ``(6,)``.

        Linear part: the classical acceleration of the frame's origin, in world-aligned axes;
        ``J`` is the coordinate Jacobian, so ``d/dt (J dq) = J ddq + dJ/dt dq`` (eq. 2.54).

        Raises:
            ConfigurationError: the state was built without ``dq``.
        """
        if self._dq is None:
            raise ConfigurationError(
                "frame_bias_acceleration needs the coordinate rates: KinematicState(robot, q, dq)"
            )
        rates = self._dq

        def compute() -> FloatArray:
            robot = self.robot
            model, data = robot.pinocchio_model, self._data()
            if not self._has_velocity:
                v = np.empty(robot.n)
                v[robot.velocity_columns] = rates
                pin.forwardKinematics(model, data, self._q_pin, v, np.zeros(robot.n))
                self._has_velocity = True
            fid = robot.frame_id(frame)
            acceleration = pin.getFrameClassicalAcceleration(model, data, fid, _LWA)
            return _frozen(np.asarray(acceleration.vector).copy())

        return self.memo(("bias_acceleration", frame), compute)

    # ----------------------------------------------------------------------------------------------
    # Manipulability and gradients
    def manipulability(self, frame: str, rows: Rows = "position") -> ManipulabilityEvaluation:
        """Pose, Jacobian, ``w`` and the analytic gradient of ``H0 = w^2`` (section 2.1.3).

        See :func:`carote.kinematics.evaluate_manipulability` for the mathematics.
        """
        if isinstance(rows, str):  # a named row set: its name is the key
            key: Hashable = ("manipulability", frame, rows)
            evaluation = self._memo.get(key)
            if evaluation is not None:
                return evaluation  # type: ignore[return-value]
            selection = task_rows(rows)
        else:
            selection = task_rows(rows)
            key = ("manipulability", frame, selection.shape, selection.tobytes())  # type: ignore[union-attr]
            evaluation = self._memo.get(key)
        if evaluation is None:
            H = self.pinocchio_hessian(frame)
            evaluation = self._memo[key] = manipulability_from_derivatives(
                self.robot,
                self._q,
                self.frame_pose(frame),
                self.pinocchio_jacobian(frame),
                H,
                self.jacobian(frame),
                selection,
            )
        return evaluation  # type: ignore[return-value]

    def command_gradient(self, gradient: FloatArray) -> FloatArray:
        """A coordinate gradient ``(n,)`` as a command: ``diag(I, G(q_b))^T grad``, ``(n_u,)``."""
        robot = self.robot
        n_a = robot.n_a
        if not robot.n_b:
            return gradient.copy()
        mapped: FloatArray = np.concatenate([gradient[:n_a], self.base_map().T @ gradient[n_a:]])
        return mapped

    # ----------------------------------------------------------------------------------------------
    # Remote centre of motion
    def rcm_between(
        self, first: str, second: str, lam: float, target: npt.ArrayLike | None = None
    ) -> RCMState:
        """RCM point between two frame origins and its Jacobian (eqs. 2.32 and 2.34)."""
        return rcm_between_points(
            self.frame_position(first),
            self.frame_position(second),
            self.jacobian(first)[:3],
            self.jacobian(second)[:3],
            lam,
            target,
            (f"frame {first}", f"frame {second}"),
        )

    def rcm_beyond(
        self, first: str, second: str, alpha: float, target: npt.ArrayLike | None = None
    ) -> RCMState:
        """RCM point beyond the second frame origin and its Jacobian (eq. 3.2)."""
        return rcm_beyond_points(
            self.frame_position(first),
            self.frame_position(second),
            self.jacobian(first)[:3],
            self.jacobian(second)[:3],
            alpha,
            target,
            (f"frame {first}", f"frame {second}"),
        )
