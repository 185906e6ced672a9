r"""The model side of model-based estimators: what an observer asks of a robot's dynamics.

A :class:`RigidBodyModel` answers, for a configuration ``q`` ``(nq,)`` and generalized velocity
``v`` ``(nv,)``, the terms of

.. math:: M(q) \\dot v + C(q, v) v + g(q) + \\tau_f(v) = \\tau + \\tau_{ext}

(thesis eqs. 2.37 and 2.44, with the external torque on the right; see ``docs/conventions.md``).
Nothing here assumes a fixed or planar base: a floating base (``nq = nv + 1`` for a quaternion)
fits the same interface, which is why observers take ``q`` and ``v`` separately. The nominal
model of a :class:`~carote.robots.MobileManipulator` is
:class:`~carote.dynamics.MobileManipulatorDynamics`; an identified model implements this
interface too (or wraps its inverse dynamics in :class:`~carote.dynamics.InverseDynamicsModel`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence

import numpy as np

from carote.errors import UnknownJointError
from carote.validation import FloatArray

__all__ = ["RigidBodyModel", "RowInverseDynamics", "RowTerms"]

#: ``(q, v) -> (S M, S b)``: the observed rows of the mass matrix and of a bias term, built once by
#: :meth:`RigidBodyModel.row_terms` and called every sample on validated inputs.
RowTerms = Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
#: ``(q, v, a) -> S (M a + C v + g + tau_f(v))``: the observed rows of the inverse dynamics with
#: friction, built once by :meth:`RigidBodyModel.row_inverse_dynamics`.
RowInverseDynamics = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


class RigidBodyModel(ABC):
    """Mass matrix, bias force and friction of a rigid multibody system.

    Attributes:
        name: Name of the robot the model describes (observers check it).
        nq: Size of a configuration vector.
        coordinate_names: Name of each velocity coordinate ``(nv,)``, in the order of ``v``.
        actuated_names: The joints whose torques are measured, observed by default.
    """

    name: str
    nq: int
    coordinate_names: tuple[str, ...]
    actuated_names: tuple[str, ...]

    @property
    def nv(self) -> int:
        """Number of velocity coordinates."""
        return len(self.coordinate_names)

    def coordinate_index(self, names: tuple[str, ...]) -> tuple[int, ...]:
        """Indices in ``v`` of the coordinates ``names``.

        Raises:
            UnknownJointError: A name is not a coordinate of the model (lists the valid ones).
        """
        index = {name: i for i, name in enumerate(self.coordinate_names)}
        result = []
        for name in names:
            if name not in index:
                raise UnknownJointError(name, self.coordinate_names)
            result.append(index[name])
        return tuple(result)

    def row_terms(self, rows: Sequence[int], momentum: bool = False) -> RowTerms:
        r"""An evaluator of the rows ``S`` of the observed coordinates, built once per observer.

        The evaluator maps validated ``(q, v)`` to ``(S M, S (C v + g + \tau_f))`` (``n_obs, nv``
        and ``n_obs,``), or with ``momentum`` to ``(S M, S (C^T v - g - \tau_f))``: what the
        momentum observer needs each sample (eqs. 2.44-2.47). This generic one takes the rows of
        the full terms; a model may override it to skip work on unobserved rows, with the same
        floating-point results.

        Args:
            rows: Indices in ``v`` of the observed coordinates (from :meth:`coordinate_index`).
            momentum: The momentum-rate bias ``C^T v - g`` instead of ``C v + g``.
        """
        index = np.asarray(rows, dtype=np.intp)
        start = int(index[0]) if index.size else 0
        take: slice | np.ndarray = (
            slice(start, start + index.size)
            if np.array_equal(index, np.arange(start, start + index.size))
            else index
        )

        def evaluate(q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
            friction = self.friction(v)[take]
            if momentum:
                mass, beta = self.mass_and_momentum_bias(q, v)
                return mass[take], beta[take] - friction
            mass, bias = self.mass_and_bias(q, v)
            return mass[take], bias[take] + friction

        return evaluate

    def row_inverse_dynamics(self, rows: Sequence[int]) -> RowInverseDynamics | None:
        r"""A one-call evaluator of ``S (M a + C v + g + \tau_f(v))`` (eq. 2.37), or None.

        The momentum observer's discrete-exact step needs exactly this at sample ``k`` with
        ``a = (v_{k+1} - v_k) / h`` (its module docstring). A model that can evaluate the rows
        faster than through :meth:`row_terms` returns the evaluator; equal to ``S M a + S b``
        up to rounding (the order of the sums differs). None (this default) keeps the observer on
        :meth:`row_terms`.

        Args:
            rows: Indices in ``v`` of the observed coordinates.
        """
        del rows
        return None

    @abstractmethod
    def mass_and_bias(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``M(q)`` ``(nv, nv)`` [kg m^2, kg] and ``C(q, v) v + g(q)`` ``(nv,)`` [N m, N].

        Inputs are already validated (finite, right sizes).
        """

    @abstractmethod
    def mass_and_momentum_bias(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        r"""``M(q)`` and ``C(q, v)^T v - g(q)`` ``(nv,)``: the rate of ``p = M v`` without inputs.

        .. math:: \\dot p = \\tau + C^T v - g - \\tau_f + \\tau_{ext}  \\quad \\text{(from eq. 2.38)}
        """

    @abstractmethod
    def friction(self, v: FloatArray) -> FloatArray:
        """Friction force ``F_v v + F_s sgn(v)`` ``(nv,)`` [N m, N] (eq. 2.37)."""
