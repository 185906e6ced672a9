r"""The regressor of the vehicle's four flipper torques, linear in the flippers' parameters.

Row ``i`` of the floating-base inverse dynamics (thesis eq. 2.37) is the force joint ``i``
transmits, the sum over the bodies below it of their inertial, velocity-product and gravity forces
(:mod:`carote.dynamics.observed_subtree`). A flipper row therefore depends on the parameters of
the flipper link and of its four pseudo-wheels only, and is linear in them:

.. math:: \tau_i = Y_i(q, v, a)\, \pi_i, \qquad
   Y_i = [\, Y_{rb,i} \;\; a_i \;\; v_i \;\; \operatorname{sgn} v_i \,]

with ``Y_rb,i`` the ten columns per body of ``pinocchio.computeJointTorqueRegressor``
(``m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz`` about the joint frame, as for the
arm in :mod:`carote.identification.regressor`) and the flipper drive's armature, viscous and Coulomb
columns. The stacked regressor of the four flippers is block diagonal: ``4`` rows, ``4 x 53``
columns. It is evaluated on the :class:`~carote.dynamics.observed_subtree.ObservedSubtree` of the
flippers (chassis, flippers, flipper wheels), whose flipper rows equal the full model's.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote.dynamics.observed_subtree import ObservedSubtree
from carote.errors import ShapeError
from carote.identification.regressor import INERTIAL_PARAMETER_NAMES
from carote.vehicles.body_tree import flipper_names

__all__ = ["DRIVE_PARAMETER_KINDS", "FlipperRegressor"]

FloatArray = npt.NDArray[np.float64]

#: The drive columns of each flipper, after its bodies' inertial columns.
DRIVE_PARAMETER_KINDS = ("armature", "viscous", "coulomb")


class FlipperRegressor:
    """``Y(q, v, a)`` ``(4, 4 p_f)`` of the four flipper rows of a vehicle's Pinocchio model.

    Attributes:
        model: The full Pinocchio model (nominal or otherwise; only its kinematics matter here).
        flipper_names: The flipper joints, in model order (the rows).
        body_joints: For each flipper, the joint ids (full model) of its subtree: the flipper and
            its wheels.
        parameter_names: One name per column, e.g. ``"flipper_front_left.mx"``,
            ``"flipper_front_left_wheel_2.Iyy"``, ``"flipper_front_left.armature"``.
        per_flipper: Columns per flipper ``p_f`` (10 per body plus the drive columns).
        flipper_columns: The flipper rows' indices in ``v``.
        flipper_q_index: The flipper angles' indices in ``q``.
    """

    def __init__(self, model: pin.Model) -> None:
        """Lay out the columns of ``model``'s flipper rows (joints named as the MJCF's)."""
        self.model = model
        self.flipper_names = flipper_names()
        rows = [model.joints[model.getJointId(name)].idx_v for name in self.flipper_names]
        self._subtree = ObservedSubtree(model, rows)
        sub = self._subtree.model
        self._sub_data = sub.createData()
        self._rows = self._subtree.rows
        body_joints: list[tuple[int, ...]] = []
        sub_joints: list[tuple[int, ...]] = []
        names: list[str] = []
        for flipper in self.flipper_names:
            top = model.getJointId(flipper)
            below = tuple(jid for jid in range(1, model.njoints) if self._is_below(model, jid, top))
            body_joints.append(below)
            sub_joints.append(tuple(sub.getJointId(str(model.names[j])) for j in below))
            for jid in below:
                names.extend(f"{model.names[jid]}.{p}" for p in INERTIAL_PARAMETER_NAMES)
            names.extend(f"{flipper}.{kind}" for kind in DRIVE_PARAMETER_KINDS)
        self.body_joints = tuple(body_joints)
        self._sub_columns = [
            np.concatenate([np.arange(10 * (j - 1), 10 * j) for j in joints])
            for joints in sub_joints
        ]
        self.parameter_names = tuple(names)
        self.per_flipper = len(names) // len(self.flipper_names)
        self.n_parameters = len(names)
        self.n_rows = len(self.flipper_names)
        self.flipper_columns = np.asarray(rows, dtype=np.intp)
        self.flipper_q_index = np.asarray(
            [model.joints[model.getJointId(name)].idx_q for name in self.flipper_names],
            dtype=np.intp,
        )

    @staticmethod
    def _is_below(model: pin.Model, joint: int, top: int) -> bool:
        while joint:
            if joint == top:
                return True
            joint = model.parents[joint]
        return False

    def evaluate(self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike) -> FloatArray:
        """``Y`` ``(4, n_parameters)`` at one state of the full model (Pinocchio's q, v, a).

        Args:
            q: Configuration ``(nq,)`` (base pose with quaternion x y z w, joints).
            v: Velocity ``(nv,)`` (base twist in the base frame, joint rates).
            a: Acceleration ``(nv,)``.

        Raises:
            ShapeError: A vector of the wrong size.
        """
        q_full = np.asarray(q, dtype=np.float64)
        v_full = np.asarray(v, dtype=np.float64)
        a_full = np.asarray(a, dtype=np.float64)
        nq, nv = self.model.nq, self.model.nv
        for name, value, size in (("q", q_full, nq), ("v", v_full, nv), ("a", a_full, nv)):
            if value.shape != (size,):
                raise ShapeError(name, f"({size},)", value.shape)
        q_sub, v_sub = self._subtree.reduce_state(q_full, v_full)
        a_sub = a_full.take(self._subtree.v_index)
        Y_sub = pin.computeJointTorqueRegressor(
            self._subtree.model, self._sub_data, q_sub, v_sub, a_sub
        )  # (nv_sub, 10 njoints_sub)
        Y = np.zeros((self.n_rows, self.n_parameters))
        p = self.per_flipper
        inertial = p - len(DRIVE_PARAMETER_KINDS)
        for i, (row, columns) in enumerate(zip(self._rows, self._sub_columns, strict=True)):
            Y[i, i * p : i * p + inertial] = Y_sub[row, columns]
            column = int(self.flipper_columns[i])
            Y[i, i * p + inertial] = a_full[column]
            Y[i, i * p + inertial + 1] = v_full[column]
            Y[i, i * p + inertial + 2] = np.sign(v_full[column])
        return Y

    def standard_parameters(self, model: pin.Model | None = None) -> FloatArray:
        """The parameter vector ``pi`` ``(n_parameters,)`` of ``model`` (default: this one's).

        Inertias from ``model.inertias``, armature from ``model.armature``, viscous and Coulomb
        coefficients from ``model.damping`` and ``model.friction``.
        """
        source = self.model if model is None else model
        parts: list[FloatArray] = []
        for flipper, joints in zip(self.flipper_names, self.body_joints, strict=True):
            for jid in joints:
                parts.append(np.asarray(source.inertias[jid].toDynamicParameters()))
            column = source.joints[source.getJointId(flipper)].idx_v
            parts.append(
                np.array(
                    [
                        source.armature[column],
                        source.damping[column],
                        source.friction[column],
                    ]
                )
            )
        return np.concatenate(parts)

    def model_with(self, parameters: npt.ArrayLike) -> pin.Model:
        """A copy of :attr:`model` whose flipper subtrees carry ``parameters`` ``(n_parameters,)``.

        Every other body, joint and placement stays as it is.

        Raises:
            ShapeError: ``parameters`` has the wrong size.
        """
        pi = np.asarray(parameters, dtype=np.float64)
        if pi.shape != (self.n_parameters,):
            raise ShapeError("parameters", f"({self.n_parameters},)", pi.shape)
        out = pin.Model(self.model)
        armature = np.array(out.armature)
        damping = np.array(out.damping)
        friction = np.array(out.friction)
        p = self.per_flipper
        for i, (flipper, joints) in enumerate(
            zip(self.flipper_names, self.body_joints, strict=True)
        ):
            block = pi[i * p : (i + 1) * p]
            for k, jid in enumerate(joints):
                out.inertias[jid] = pin.Inertia.FromDynamicParameters(block[10 * k : 10 * k + 10])
            column = out.joints[out.getJointId(flipper)].idx_v
            armature[column], damping[column], friction[column] = block[-3:]
        out.armature = armature
        out.damping = damping
        out.friction = friction
        return out
