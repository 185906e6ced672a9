"""Nominal rigid-body models on Pinocchio: a mobile manipulator, or any (floating-base) model.

Both evaluate the mass matrix by CRBA and the bias force by RNEA at zero acceleration
(``pin.nonLinearEffects``), or ``C^T v - g`` from ``pin.computeCoriolisMatrix`` (which satisfies
``dM/dt = C + C^T``, eq. 2.38). Pinocchio's algorithms already include ``model.armature``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote.dynamics.model import RigidBodyModel, RowInverseDynamics, RowTerms
from carote.dynamics.observed_subtree import ObservedSubtree
from carote.robots.mobile_manipulator import MobileManipulator
from carote.validation import FloatArray

__all__ = ["FloatingBaseDynamics", "MobileManipulatorDynamics"]


def _upper_triangle_index(
    columns: npt.NDArray[np.intp], size: int, rows: npt.NDArray[np.intp] | None = None
) -> npt.NDArray[np.intp]:
    """Flat indices into CRBA's upper triangle of ``M[rows][:, columns]``, ``(n_rows * n,)``.

    CRBA fills only the upper triangle; entry ``(i, j)`` of the reordered symmetric matrix is
    Pinocchio's ``(a, b) = (rows[i], columns[j])`` read as ``(min, max)``, so one ``take``
    both symmetrizes and reorders. ``rows`` (Pinocchio's indices) defaults to ``columns``.
    """
    a = (columns if rows is None else rows)[:, None]
    b = columns[None, :]
    index: npt.NDArray[np.intp] = (np.minimum(a, b) * size + np.maximum(a, b)).ravel()
    return index


class MobileManipulatorDynamics(RigidBodyModel):
    """The nominal model of a :class:`MobileManipulator`, in CAROTE's order of ``q`` and ``dq``.

    ``q`` is the robot's configuration ``(n,)`` and ``v = dq`` its coordinate rates ``(n,)``:
    arm joints first, then the base coordinates ``(x, y, theta)``. Friction and armature are the
    robot's (:attr:`MobileManipulator.joint_friction`, :attr:`MobileManipulator.armature`).
    The model keeps its own Pinocchio ``Data`` so it does not disturb the robot's buffer.
    """

    def __init__(self, robot: MobileManipulator) -> None:
        """Wrap ``robot`` (its Pinocchio model is shared, not copied)."""
        self.robot = robot
        self.name = robot.name
        self.nq = robot.n
        self.coordinate_names = robot.joint_names
        self.actuated_names = robot.arm_joint_names
        self._model = robot.pinocchio_model
        self._data = self._model.createData()
        self._columns = robot.velocity_columns
        self._v_pin = np.zeros(robot.n)
        self._n = robot.n
        # Without continuous joints (stored as cos, sin) Pinocchio's q is a permutation of ours.
        self._q_order: npt.NDArray[np.intp] | None = None
        if robot.pinocchio_model.nq == robot.n:
            order = robot.to_pinocchio(np.arange(robot.n, dtype=np.float64))
            self._q_order = np.rint(order).astype(np.intp)
        self._mass_index = _upper_triangle_index(self._columns, robot.n)
        friction = robot.joint_friction
        self._viscous = friction.viscous
        self._coulomb = friction.coulomb

    def _pinocchio_state(self, q: FloatArray, v: FloatArray) -> FloatArray:
        self._v_pin[self._columns] = v
        if self._q_order is not None:
            return q.take(self._q_order)
        return self.robot.to_pinocchio(q)

    def mass_and_bias(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``M`` ``(n, n)`` and ``C dq + g`` ``(n,)`` in CAROTE's order (CRBA + RNEA)."""
        q_pin = self._pinocchio_state(q, v)
        upper = pin.crba(self._model, self._data, q_pin)
        bias = pin.nonLinearEffects(self._model, self._data, q_pin, self._v_pin)
        mass = upper.take(self._mass_index).reshape(self._n, self._n)
        return mass, bias.take(self._columns)

    def mass_and_momentum_bias(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``M`` ``(n, n)`` and ``C^T dq - g`` ``(n,)`` in CAROTE's order."""
        q_pin = self._pinocchio_state(q, v)
        upper = pin.crba(self._model, self._data, q_pin)
        coriolis = pin.computeCoriolisMatrix(self._model, self._data, q_pin, self._v_pin)
        gravity = pin.computeGeneralizedGravity(self._model, self._data, q_pin)
        beta = coriolis.T @ self._v_pin - gravity
        mass = upper.take(self._mass_index).reshape(self._n, self._n)
        return mass, beta.take(self._columns)

    def row_terms(self, rows: Sequence[int], momentum: bool = False) -> RowTerms:
        """The observed rows of ``M`` and ``C dq + g + tau_f`` from one CRBA and one RNEA.

        Bit for bit the rows of :meth:`mass_and_bias` plus :meth:`friction`, without building the
        whole reordered matrix each sample. ``momentum`` (and a subclass with its own friction)
        takes the generic path of :meth:`RigidBodyModel.row_terms`.
        """
        if momentum or type(self).friction is not MobileManipulatorDynamics.friction:
            return super().row_terms(rows, momentum)
        index = np.asarray(rows, dtype=np.intp)
        pin_rows = self._columns.take(index)
        mass_index = _upper_triangle_index(self._columns, self._n, pin_rows)
        shape = (index.size, self._n)
        viscous, coulomb = self._viscous.take(index), self._coulomb.take(index)
        model, data, v_pin = self._model, self._data, self._v_pin
        prepare, crba, effects, sign = (
            self._pinocchio_state,
            pin.crba,
            pin.nonLinearEffects,
            np.sign,
        )

        def evaluate(q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
            q_pin = prepare(q, v)
            upper = crba(model, data, q_pin)
            bias = effects(model, data, q_pin, v_pin)
            rates = v.take(index)
            mass: FloatArray = upper.take(mass_index).reshape(shape)
            rows_bias: FloatArray = bias.take(pin_rows) + (viscous * rates + coulomb * sign(rates))
            return mass, rows_bias

        return evaluate

    def friction(self, v: FloatArray) -> FloatArray:
        """``F_v dq + F_s sgn(dq)`` ``(n,)`` from the robot's joint friction."""
        result: FloatArray = self._viscous * v + self._coulomb * np.sign(v)
        return result


class FloatingBaseDynamics(RigidBodyModel):
    """Any Pinocchio model in Pinocchio's own order, e.g. a tracked vehicle on a free-flyer root.

    ``q`` ``(nq,)`` and ``v`` ``(nv,)`` are Pinocchio's vectors: for a free-flyer root, the base
    pose (position, quaternion x y z w) and the base twist in the base frame (linear; angular),
    then the joints. The base coordinates are named ``<root>_0 .. <root>_5``.
    """

    def __init__(
        self, model: pin.Model, actuated: Sequence[str] | None = None, name: str | None = None
    ) -> None:
        """Wrap ``model``; ``actuated`` names the measured joints (default: one-dof joints)."""
        self._model = model
        self._data = model.createData()
        self.name = name or str(model.name)
        self.nq = model.nq
        names: list[str] = []
        one_dof: list[str] = []
        for jid in range(1, model.njoints):
            joint_name = str(model.names[jid])
            width = model.joints[jid].nv
            if width == 1:
                names.append(joint_name)
                one_dof.append(joint_name)
            else:
                names.extend(f"{joint_name}_{k}" for k in range(width))
        self.coordinate_names = tuple(names)
        self.actuated_names = tuple(actuated) if actuated is not None else tuple(one_dof)
        self.coordinate_index(self.actuated_names)
        self._viscous = np.array(model.damping)
        self._coulomb = np.array(model.friction)
        self._mass_index = _upper_triangle_index(np.arange(model.nv, dtype=np.intp), model.nv)

    def mass_and_bias(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``M`` ``(nv, nv)`` and ``C v + g`` ``(nv,)`` (CRBA + RNEA)."""
        upper = pin.crba(self._model, self._data, q)
        bias = pin.nonLinearEffects(self._model, self._data, q, v)
        mass = upper.take(self._mass_index).reshape(self.nv, self.nv)
        return mass, np.array(bias)

    def mass_and_momentum_bias(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``M`` ``(nv, nv)`` and ``C^T v - g`` ``(nv,)``."""
        upper = pin.crba(self._model, self._data, q)
        coriolis = pin.computeCoriolisMatrix(self._model, self._data, q, v)
        gravity = pin.computeGeneralizedGravity(self._model, self._data, q)
        beta: FloatArray = coriolis.T @ v - gravity
        return upper.take(self._mass_index).reshape(self.nv, self.nv), beta

    def row_terms(self, rows: Sequence[int], momentum: bool = False) -> RowTerms:
        """The observed rows of ``M`` and ``C v + g + tau_f`` from one CRBA and one RNEA.

        Bit for bit the rows of :meth:`mass_and_bias` plus :meth:`friction`, without building the
        whole ``(nv, nv)`` matrix each sample (the vehicle's observer reads 4 of 42 rows).
        ``momentum`` (and a subclass with its own friction) takes the generic path of
        :meth:`RigidBodyModel.row_terms`.
        """
        if momentum or type(self).friction is not FloatingBaseDynamics.friction:
            return super().row_terms(rows, momentum)
        index = np.asarray(rows, dtype=np.intp)
        mass_index = _upper_triangle_index(np.arange(self.nv, dtype=np.intp), self.nv, index)
        shape = (index.size, self.nv)
        viscous, coulomb = self._viscous.take(index), self._coulomb.take(index)
        model, data = self._model, self._data
        crba, effects, sign = pin.crba, pin.nonLinearEffects, np.sign

        def evaluate(q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
            upper = crba(model, data, q)
            bias = effects(model, data, q, v)
            rates = v.take(index)
            mass: FloatArray = upper.take(mass_index).reshape(shape)
            rows_bias: FloatArray = bias.take(index) + (viscous * rates + coulomb * sign(rates))
            return mass, rows_bias

        return evaluate

    def row_inverse_dynamics(self, rows: Sequence[int]) -> RowInverseDynamics | None:
        """``S (M a + C v + g + tau_f)`` from one RNEA on the joints the rows depend on.

        The RNEA runs on the :class:`ObservedSubtree` of ``rows`` (for the vehicle's flippers:
        the chassis, the flippers and their wheels, 21 of 37 joints), whose observed rows equal
        the full model's. A subclass with its own friction gets None (the generic path).
        """
        if type(self).friction is not FloatingBaseDynamics.friction:
            return None
        index = np.asarray(rows, dtype=np.intp)
        subtree = ObservedSubtree(self._model, [int(i) for i in index])
        model, data = subtree.model, subtree.model.createData()
        q_index, v_index, sub_rows = subtree.q_index, subtree.v_index, subtree.rows
        viscous, coulomb = self._viscous.take(index), self._coulomb.take(index)
        rnea, sign = pin.rnea, np.sign

        def evaluate(q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
            tau = rnea(model, data, q.take(q_index), v.take(v_index), a.take(v_index))
            rates = v.take(index)
            result: FloatArray = tau.take(sub_rows) + (viscous * rates + coulomb * sign(rates))
            return result

        def frictionless(q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
            tau = rnea(model, data, q.take(q_index), v.take(v_index), a.take(v_index))
            result: FloatArray = tau.take(sub_rows)
            return result

        # the vehicle's joints carry no friction in the model: adding zeros would only cost time
        return evaluate if viscous.any() or coulomb.any() else frictionless

    def friction(self, v: FloatArray) -> FloatArray:
        """``F_v v + F_s sgn(v)`` ``(nv,)`` from the model's ``damping`` and ``friction``."""
        result: FloatArray = self._viscous * v + self._coulomb * np.sign(v)
        return result
