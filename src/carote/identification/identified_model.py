r"""An identified dynamic model that answers the dynamics questions of a robot's joints.

Data fix the base parameters ``beta = B pi`` only. The model completes them to a standard vector,
the nearest (in parameter-scaled norm) to a prior ``pi_0`` with ``B pi = beta``,

.. math:: \hat\pi = \pi_0 + D (B D)^+ (\beta - B \pi_0), \qquad
   \tau = Y(q, \dot q, \ddot q)\, \hat\pi
   = M(q) \ddot q + C(q, \dot q) \dot q + g(q) + \tau_f(\dot q)

(a consistent fit already gives ``pi``). On every motion the identification excited (for the
youBot experiment: the arm moving, the base still) this equals ``Y_1 beta`` exactly; combinations
the data never saw (those only base accelerations reveal) come from the prior, the nominal model.
The model gives the regressor's rows (the arm joints, or every coordinate) of the inverse
dynamics, of the mass matrix (armature on the diagonal), of the gravity and of the bias torques
(friction included, eq. 2.37), a Pinocchio model carrying the identified inertias, armature and
friction (and an observer's model built on it), and saves to and loads from JSON.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote import validation as check
from carote.dynamics import InverseDynamicsModel, RigidBodyModel
from carote.dynamics.inverse_dynamics_model import InverseDynamics
from carote.errors import ModelError
from carote.identification.base_parameters import BaseParameters
from carote.identification.errors import ModelFileError
from carote.identification.model_document import (
    DocumentReader,
    base_parameters_document,
    read_base_parameters,
)
from carote.identification.regressor import JointTorqueRegressor, RowSelection
from carote.identification.result import IdentificationResult
from carote.robots.joint_friction import JointFriction
from carote.robots.mobile_manipulator import MobileManipulator
from carote.validation import FloatArray

__all__ = ["FILE_FORMAT", "IdentifiedModel"]

#: Value of the ``format`` key of a saved model.
FILE_FORMAT = "carote.identified_model/1"


def _complete(base: BaseParameters, beta: FloatArray, prior: FloatArray) -> FloatArray:
    """``pi_0 + D (B D)^+ (beta - B pi_0)`` with ``D`` the parameters' scales."""
    B = base.matrix()
    spread = np.maximum(np.abs(prior), 1e-3 * max(float(np.max(np.abs(prior))), 1.0))
    correction = np.linalg.lstsq(B * spread, beta - B @ prior, rcond=None)[0]
    completed: FloatArray = prior + spread * correction
    return completed


class _IdentifiedRigidBody(InverseDynamicsModel):
    """Rigid-body terms from an identified RNEA (friction left out), friction on its own."""

    def __init__(
        self,
        rigid_body_torque: InverseDynamics,
        friction: JointFriction,
        coordinate_names: tuple[str, ...],
        actuated_names: tuple[str, ...],
        name: str,
    ) -> None:
        super().__init__(rigid_body_torque, coordinate_names, actuated_names, name)
        self._friction = friction

    def friction(self, v: FloatArray) -> FloatArray:
        """``F_v v + F_s sgn(v)`` ``(nv,)`` with the identified coefficients."""
        return self._friction.torque(v)


class IdentifiedModel:
    """Identified joint dynamics of a :class:`MobileManipulator`.

    Attributes:
        robot: The robot.
        regressor: Its regressor (row selection and offset as identified).
        base: The base-parameter split.
        base_parameters: Identified ``beta`` ``(r,)``.
        standard_parameters: Identified standard parameters ``(p,)`` (consistent fit) or ``None``.
        completed_parameters: ``pi_hat`` ``(p,)``, what the model evaluates (``B pi_hat = beta``).
        method: The estimator that produced the parameters.
    """

    def __init__(
        self,
        regressor: JointTorqueRegressor,
        base: BaseParameters,
        base_parameters: npt.ArrayLike,
        standard_parameters: npt.ArrayLike | None = None,
        method: str = "",
        prior: npt.ArrayLike | None = None,
    ) -> None:
        """Wrap identified parameters.

        Args:
            regressor: The regressor the parameters belong to.
            base: Its base-parameter split.
            base_parameters: Identified ``beta`` ``(r,)``.
            standard_parameters: Identified standard parameters ``(p,)`` if the estimator gave
                them (then they are ``pi_hat``).
            method: Name of the estimator.
            prior: ``pi_0`` ``(p,)`` completing the unexcited combinations; defaults to the
                robot's nominal model.

        Raises:
            ModelError: ``base`` was split for another regressor.
            InputError: Parameters of the wrong size or not finite.
        """
        if base.standard_names != regressor.parameter_names:
            raise ModelError(
                "the base-parameter split belongs to another regressor: its standard parameter "
                "names differ from this robot's"
            )
        self.robot = regressor.robot
        self.regressor = regressor
        self.base = base
        self.base_parameters = check.vector("base_parameters", base_parameters, base.count)
        self.standard_parameters = (
            None
            if standard_parameters is None
            else check.vector("standard_parameters", standard_parameters, regressor.n_parameters)
        )
        self.method = method
        if self.standard_parameters is not None:
            completed = self.standard_parameters
        else:
            pi0 = (
                regressor.standard_parameters()
                if prior is None
                else check.vector("prior", prior, regressor.n_parameters)
            )
            completed = _complete(base, self.base_parameters, pi0)
        self.completed_parameters = completed
        self.completed_parameters.flags.writeable = False

    @classmethod
    def from_result(
        cls, regressor: JointTorqueRegressor, base: BaseParameters, result: IdentificationResult
    ) -> IdentifiedModel:
        """The model of an estimator's result."""
        return cls(
            regressor, base, result.base_parameters, result.standard_parameters, result.method
        )

    # ----------------------------------------------------------------------------------------------
    @property
    def row_indices(self) -> npt.NDArray[np.intp]:
        """Coordinates (indices into ``q``) the model's torques belong to."""
        return self.regressor.row_indices

    def inverse_dynamics(
        self, q: npt.ArrayLike, dq: npt.ArrayLike, ddq: npt.ArrayLike
    ) -> FloatArray:
        """``tau = Y(q, dq, ddq) pi_hat`` ``(n_rows,)`` [N m]; inputs ``(n,)`` in CAROTE order."""
        tau: FloatArray = self.regressor.evaluate(q, dq, ddq) @ self.completed_parameters
        return tau

    def gravity(self, q: npt.ArrayLike) -> FloatArray:
        """``g(q)`` (plus any identified offset) ``(n_rows,)`` [N m]."""
        zeros = np.zeros(self.robot.n)
        return self.inverse_dynamics(q, zeros, zeros)

    def nonlinear_effects(self, q: npt.ArrayLike, dq: npt.ArrayLike) -> FloatArray:
        """``C(q, dq) dq + g(q) + tau_f(dq)`` ``(n_rows,)`` [N m]."""
        return self.inverse_dynamics(q, dq, np.zeros(self.robot.n))

    def mass_matrix(self, q: npt.ArrayLike) -> FloatArray:
        """Rows of ``M(q)`` ``(n_rows, n)`` [kg m^2], armature included.

        Column ``j`` is ``tau(q, 0, e_j) - tau(q, 0, 0)``.
        """
        n = self.robot.n
        zeros = np.zeros(n)
        reference = self.regressor.evaluate(q, zeros, zeros) @ self.completed_parameters
        M = np.empty((self.regressor.n_rows, n))
        unit = np.zeros(n)
        for j in range(n):
            unit[:] = 0.0
            unit[j] = 1.0
            M[:, j] = (
                self.regressor.evaluate(q, zeros, unit) @ self.completed_parameters - reference
            )
        return M

    def pinocchio_model(self) -> pin.Model:
        """A copy of the robot's Pinocchio model with the identified inertias, armature, friction.

        The identified armature goes into ``model.armature`` (so its ``crba``, ``rnea`` and
        ``aba`` include it, as the nominal model's do), viscous and Coulomb coefficients into
        ``model.damping`` and ``model.friction``; coordinates outside the regressor's rows keep
        the nominal values. Its ``rnea`` (reordered by ``robot.velocity_columns``) plus
        ``damping dq + friction sgn(dq)`` equals :meth:`inverse_dynamics` on those rows (without
        an identified offset).

        Raises:
            ModelError: A completed link mass is not positive (a physically meaningless fit;
                use the consistent one).
        """
        model = pin.Model(self.robot.pinocchio_model)
        pi = self.completed_parameters
        for link in range(self.regressor.n_links):
            parameters = pi[10 * link : 10 * link + 10]
            if np.max(np.abs(parameters)) <= 1e-12:
                continue  # massless virtual bodies (planar base joints) stay as they are
            if parameters[0] <= 0.0:
                raise ModelError(
                    f"link {self.regressor.link_names[link]!r} has mass {parameters[0]:.3g} kg in "
                    f"this {self.method or 'identified'} model; use the consistent fit"
                )
            model.inertias[link + 1] = pin.Inertia.FromDynamicParameters(parameters)
        columns = self.robot.velocity_columns[self.regressor.row_indices]
        for kind, attribute in (
            ("armature", "armature"),
            ("viscous", "damping"),
            ("coulomb", "friction"),
        ):
            values = np.array(getattr(model, attribute))
            values[columns] = pi[self.regressor.friction_slice(kind)]
            setattr(model, attribute, values)
        return model

    @property
    def joint_friction(self) -> JointFriction:
        """Identified viscous and Coulomb coefficients per coordinate ``(n,)`` (eq. 2.37).

        Coordinates outside the regressor's rows keep the robot's nominal values.
        """
        model = self.pinocchio_model()
        columns = self.robot.velocity_columns
        return JointFriction(
            viscous=np.array(model.damping)[columns], coulomb=np.array(model.friction)[columns]
        )

    def rigid_body_model(self) -> RigidBodyModel:
        r"""The identified model as an observer's model (a :class:`~carote.dynamics.RigidBodyModel`).

        ``M``, ``C v + g`` and ``C^T v`` come from the inverse dynamics of :meth:`pinocchio_model`
        (identified inertias and armature) in CAROTE's order, through
        :class:`~carote.dynamics.InverseDynamicsModel`; the friction from
        :attr:`joint_friction`,

        .. math:: \tau_f = \hat F_v \dot q + \hat F_s \operatorname{sgn}(\dot q).

        Pass it as ``MomentumObserver(..., model=...)`` (or smoothed, with
        :class:`~carote.observers.SmoothCoulombModel` and :attr:`joint_friction`).

        Raises:
            ModelError: As :meth:`pinocchio_model`.
        """
        robot = self.robot
        model = self.pinocchio_model()
        data = model.createData()
        columns = robot.velocity_columns
        friction = self.joint_friction
        v_pin = np.empty(robot.n)
        a_pin = np.empty(robot.n)

        def rigid_body_torque(q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
            v_pin[columns] = v
            a_pin[columns] = a
            tau = pin.rnea(model, data, robot.to_pinocchio(q), v_pin, a_pin)
            return np.asarray(tau)[columns]

        return _IdentifiedRigidBody(
            rigid_body_torque, friction, robot.joint_names, robot.arm_joint_names, robot.name
        )

    # ----------------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain data of the model (what :meth:`save` writes)."""
        return {
            "format": FILE_FORMAT,
            "robot": self.robot.name,
            "joint_names": list(self.robot.joint_names),
            "rows": self.regressor.rows,
            "offset": self.regressor.offset,
            "method": self.method,
            **base_parameters_document(self.base),
            "base_parameters": self.base_parameters.tolist(),
            "standard_parameters": None
            if self.standard_parameters is None
            else self.standard_parameters.tolist(),
            "completed_parameters": self.completed_parameters.tolist(),
        }

    def save(self, path: str | Path) -> None:
        """Write the model as JSON to ``path`` (atomically)."""
        from carote.atomic_files import write_atomic

        write_atomic(Path(path), json.dumps(self.to_dict(), indent=2).encode())

    @classmethod
    def load(cls, path: str | Path, robot: MobileManipulator) -> IdentifiedModel:
        """Read a model saved by :meth:`save` for ``robot``.

        Raises:
            ModelFileError: The file is unreadable, not JSON, or a key is missing, malformed or
                belongs to another robot (the message names the file and the key).
        """
        where = str(path)
        try:
            document = json.loads(Path(path).read_text())
        except OSError as exc:
            raise ModelFileError(where, "", f"cannot read the file ({exc.strerror})") from exc
        except ValueError as exc:
            raise ModelFileError(where, "", f"not valid JSON ({exc})") from exc
        return cls._from_document(DocumentReader(document, where), robot)

    @classmethod
    def _from_document(cls, reader: DocumentReader, robot: MobileManipulator) -> IdentifiedModel:
        get = reader.get
        if get("format", str) != FILE_FORMAT:
            raise reader.error(
                "format", f"must be {FILE_FORMAT!r}, got {reader.document['format']!r}"
            )
        if get("joint_names", list) != list(robot.joint_names):
            raise reader.error(
                "joint_names",
                f"the model is for joints {reader.document['joint_names']}, the robot has "
                f"{list(robot.joint_names)}",
            )
        rows = get("rows", str)
        if rows not in ("arm", "all"):
            raise reader.error("rows", f"must be 'arm' or 'all', got {rows!r}")
        selection: RowSelection = "arm" if rows == "arm" else "all"
        regressor = JointTorqueRegressor(robot, selection, bool(get("offset", bool)))
        base = read_base_parameters(reader, regressor.parameter_names)
        p, r = regressor.n_parameters, base.count
        beta = reader.array("base_parameters", (r,))
        standard = None
        if reader.document.get("standard_parameters") is not None:
            standard = reader.array("standard_parameters", (p,))
        completed = reader.array("completed_parameters", (p,))
        if not np.allclose(base.matrix() @ completed, beta, rtol=1e-9, atol=1e-12):
            raise reader.error("completed_parameters", "B pi_hat must equal base_parameters")
        prior = completed if standard is None else None
        return cls(regressor, base, beta, standard, str(get("method", str)), prior)
