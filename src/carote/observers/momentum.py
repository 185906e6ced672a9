r"""Generalized-momentum observer of external joint torques (thesis eqs. 2.44-2.47, 4.1-4.3).

Convention (``docs/conventions.md``): ``M(q) dv + C(q, v) v + g(q) + tau_f(v) = tau + tau_ext``,
and the residual ``r`` converges to ``tau_ext``. The thesis writes ``tau - tau_f`` on the right
(eq. 2.44), so its residual is the opposite of ours.

With ``p = M(q) v`` over *all* velocity coordinates (arm and base), eq. 2.38 gives, row by row,

.. math:: \\dot p = \\tau + C^T v - g - \\tau_f + \\tau_{ext}.

The rows of the observed (actuated) joints hold for the whole system, so a moving base enters
only through its measured velocities, never its accelerations; the thesis instead neglects base
accelerations (eq. 4.4). Two discretizations with sample time ``h`` are offered:

- ``"discrete_exact"`` (default): the momentum balance of one semi-implicit Euler step,
  ``S M_k (v_{k+1} - v_k) = h S (tau_k - C_k v_k - g_k - tau_f + tau_ext)``, gives a measured
  external torque ``w_k``; the residual dynamics ``dr/dt = K (tau_ext - r)`` (eq. 4.3) is then
  discretized exactly for a zero-order hold: ``r_{k+1} = e^{-K h} r_k + (1 - e^{-K h}) w_k``.
  When ``v`` is the simulator's own velocity, ``r`` equals the filtered true external torque.
  The bracket is ``S`` times the inverse dynamics at sample ``k`` with ``a = (v_{k+1} - v_k)/h``:
  a model that offers :meth:`~carote.dynamics.RigidBodyModel.row_inverse_dynamics` (the floating-
  base vehicle) evaluates it in one RNEA at ``k + 1``; the others keep ``S M_k`` and the bias rows
  from sample ``k`` (:meth:`~carote.dynamics.RigidBodyModel.row_terms`). The two agree to rounding.
- ``"forward_euler"``: eq. 2.47 integrated by forward Euler, as most public code does:
  ``p_hat_{k+1} = p_hat_k + h S (tau_k + C_k^T v_k - g_k - tau_f + r_k)``,
  ``r_{k+1} = K (S M_{k+1} v_{k+1} - p_hat_{k+1})``.

Both start from the measured initial momentum ``p(0)`` (eq. 2.46 omits it), so a robot already
moving at :meth:`MomentumObserver.reset` produces no start-up transient.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.dynamics.model import RigidBodyModel
from carote.dynamics.pinocchio_dynamics import MobileManipulatorDynamics
from carote.errors import ConfigurationError, ModelError, ShapeError
from carote.robots.mobile_manipulator import MobileManipulator
from carote.validation import FloatArray

__all__ = ["INTEGRATION_METHODS", "MomentumObserver"]

IntegrationMethod = Literal["discrete_exact", "forward_euler"]
INTEGRATION_METHODS: tuple[str, ...] = ("discrete_exact", "forward_euler")


def _state_vector(name: str, value: npt.ArrayLike, size: int) -> FloatArray:
    """A finite float vector of ``size`` entries (a lean twin of ``validation.vector``).

    ``a @ a`` is finite for finite entries (short of overflow beyond 1e154, which the exact
    check below lets through), and costs a fraction of ``np.isfinite(a).all()``.
    """
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (size,):
        raise ShapeError(name, f"({size},)", array.shape)
    if not math.isfinite(array @ array):
        return check.check_finite(name, array)
    return array


class MomentumObserver:
    """Residual ``r`` ``(n_obs,)`` [N m] of the external torque on the observed joints.

    Args:
        robot: A :class:`MobileManipulator`, or any :class:`~carote.dynamics.RigidBodyModel`
            (a floating-base vehicle with its base twist measured).
        gain: Observer gain ``K`` [1/s]: a scalar or one positive value per observed joint. The
            residual follows ``tau_ext`` with time constant ``1/K``.
        dt: Sample time ``h`` of :meth:`update` [s].
        joints: ``"arm"`` (the model's actuated joints) or a sequence of coordinate names.
        model: The dynamic model the observer trusts: ``None`` for the nominal (URDF) model of
            ``robot``, or an identified model of the *same* robot (same name and coordinates).
        method: ``"discrete_exact"`` or ``"forward_euler"`` (see the module docstring).
        moving_base: ``False`` reproduces the thesis's fixed-base observer (eq. 4.4): the
            velocities of the unobserved coordinates (the base) are taken as zero.

    Raises:
        ConfigurationError: A gain is not positive, ``dt <= 0`` or an unknown ``method``.
        ModelError: ``model`` describes another robot.
        UnknownJointError: A name in ``joints`` is not a coordinate of the model.
    """

    def __init__(
        self,
        robot: MobileManipulator | RigidBodyModel,
        gain: float | npt.ArrayLike,
        dt: float,
        joints: str | Sequence[str] = "arm",
        model: RigidBodyModel | None = None,
        method: IntegrationMethod = "discrete_exact",
        moving_base: bool = True,
    ) -> None:
        """Check the arguments; call :meth:`reset` with the first measured state before use."""
        nominal = (
            MobileManipulatorDynamics(robot) if isinstance(robot, MobileManipulator) else robot
        )
        if model is None:
            model = nominal
        elif model.name != nominal.name or model.coordinate_names != nominal.coordinate_names:
            raise ModelError(
                f"model describes robot {model.name!r} with coordinates {model.coordinate_names}, "
                f"but the observer is for {nominal.name!r} with {nominal.coordinate_names}"
            )
        self.model = model
        if isinstance(joints, str):
            if joints != "arm":
                raise ConfigurationError(
                    f"joints must be 'arm' or a sequence of coordinate names, got {joints!r}"
                )
            names = model.actuated_names
        else:
            names = tuple(joints)
        if not names:
            raise ConfigurationError("joints is empty; observe at least one joint")
        self.joint_names: tuple[str, ...] = names
        self._rows = np.array(model.coordinate_index(names), dtype=np.intp)
        start = int(self._rows[0])
        contiguous = np.array_equal(self._rows, np.arange(start, start + len(names)))
        # A slice is cheaper than fancy indexing on the hot path (the arm rows are contiguous).
        self._take: slice | npt.NDArray[np.intp] = (
            slice(start, start + len(names)) if contiguous else self._rows
        )
        n_obs = len(names)
        gains = np.asarray(gain, dtype=np.float64)
        if gains.ndim == 0:
            gains = np.full(n_obs, float(gains))
        gains = check.vector("gain", gains, n_obs)
        if np.any(gains <= 0.0):
            raise ConfigurationError(
                f"gain must be > 0 [1/s] for every observed joint {names}, got {gains.tolist()}"
            )
        self.gain = gains
        self.dt = check.scalar("dt", dt, minimum=0.0, strict=True)
        if method not in INTEGRATION_METHODS:
            raise ConfigurationError(
                f"unknown method {method!r}; choose one of {', '.join(INTEGRATION_METHODS)}"
            )
        self.method: IntegrationMethod = method
        self._exact = method == "discrete_exact"
        self.moving_base = bool(moving_base)
        unobserved = np.ones(model.nv, dtype=bool)
        unobserved[self._rows] = False
        self._unobserved = unobserved
        self._decay = np.exp(-gains * self.dt)
        self._blend = 1.0 - self._decay
        self._residual = np.zeros(n_obs)
        self._started = False
        # Sizes and the rows' evaluator, fixed here so that a sample pays for no look-ups.
        self._nq, self._nv, self._n_obs = model.nq, model.nv, n_obs
        rows = tuple(int(i) for i in self._rows)
        self._terms = model.row_terms(rows, momentum=not self._exact)
        # Discrete-exact in one call per sample where the model offers it: the rows of the
        # inverse dynamics at sample k, evaluated at k + 1 once the step's acceleration is known.
        self._inverse_dynamics = model.row_inverse_dynamics(rows) if self._exact else None
        self._position = np.zeros(model.nq)
        # Discrete-exact memory: S M_k, S (C_k v_k + g_k + tau_f), v_k.
        self._mass_rows = np.zeros((n_obs, model.nv))
        self._bias_rows = np.zeros(n_obs)
        self._velocity = np.zeros(model.nv)
        # Forward-Euler memory: p_hat and S (C^T v - g - tau_f) at the last sample.
        self._momentum_estimate = np.zeros(n_obs)
        self._beta_rows = np.zeros(n_obs)

    @property
    def residual(self) -> FloatArray:
        """The latest residual ``r`` ``(n_obs,)`` [N m] (a copy)."""
        return self._residual.copy()

    def _checked(self, q: npt.ArrayLike, dq: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        q_arr = _state_vector("q", q, self._nq)
        v = _state_vector("dq", dq, self._nv)
        if not self.moving_base:
            v = np.where(self._unobserved, 0.0, v)
        return q_arr, v

    def _remember(self, q: FloatArray, v: FloatArray) -> None:
        """Store the model's terms at sample ``k`` (the rows of the observed joints)."""
        if self._exact:
            self._mass_rows, self._bias_rows = self._terms(q, v)
        else:
            self._mass_rows, self._beta_rows = self._terms(q, v)
        self._velocity = v

    def reset(self, q: npt.ArrayLike, dq: npt.ArrayLike) -> None:
        """Start at the measured state: ``r = 0`` and the integral at ``p(0) = S M(q) dq``.

        Args:
            q: Configuration ``(nq,)`` (for a mobile manipulator ``(n,)``, CAROTE order).
            dq: Coordinate rates ``(nv,)``: observed joints and base [rad/s, m/s].
        """
        q_arr, v = self._checked(q, dq)
        if self._inverse_dynamics is not None:
            self._position, self._velocity = q_arr.copy(), v.copy()
        else:
            self._remember(q_arr, v)
            self._momentum_estimate = self._mass_rows @ v
        self._residual = np.zeros(len(self.joint_names))
        self._started = True

    def update(self, q: npt.ArrayLike, dq: npt.ArrayLike, tau: npt.ArrayLike) -> FloatArray:
        """Advance one sample and return the residual ``r`` ``(n_obs,)`` [N m].

        Args:
            q: Configuration at the end of the sample ``(nq,)``.
            dq: Coordinate rates at the end of the sample ``(nv,)`` [rad/s, m/s].
            tau: Torques of the observed joints applied *during* the sample ``(n_obs,)`` [N m].

        Raises:
            ModelError: :meth:`reset` was not called first.
            ShapeError, NonFiniteError: Wrong sizes or non-finite values (named).
        """
        if not self._started:
            raise ModelError(
                "call MomentumObserver.reset(q, dq) with the first state before update"
            )
        q_arr = np.asarray(q, dtype=np.float64)
        v = np.asarray(dq, dtype=np.float64)
        torque = np.asarray(tau, dtype=np.float64)
        # one finiteness test for the three inputs (sums of squares cannot cancel); any doubt
        # goes through the per-argument checks, which name the culprit
        if (
            q_arr.shape != (self._nq,)
            or v.shape != (self._nv,)
            or torque.shape != (self._n_obs,)
            or not math.isfinite(q_arr @ q_arr + v @ v + torque @ torque)
        ):
            torque = _state_vector("tau", tau, self._n_obs)
            q_arr = _state_vector("q", q, self._nq)
            v = _state_vector("dq", dq, self._nv)
        if not self.moving_base:
            v = np.where(self._unobserved, 0.0, v)
        if self._inverse_dynamics is not None:
            # The same S (M_k a + C_k v_k + g_k + tau_f) - tau_k, a = (v_{k+1} - v_k) / h, by RNEA.
            acceleration = (v - self._velocity) / self.dt
            measured = self._inverse_dynamics(self._position, self._velocity, acceleration) - torque
            residual = self._decay * self._residual + self._blend * measured
            self._position, self._velocity = q_arr.copy(), v.copy()
            self._residual = residual
            return residual.copy()
        if self._exact:
            # S M_k (v_{k+1} - v_k) / h + S (C v + g + tau_f)_k - tau_k: tau_ext over the step.
            measured = self._mass_rows @ ((v - self._velocity) / self.dt) + (
                self._bias_rows - torque
            )
            residual = self._decay * self._residual + self._blend * measured
            self._mass_rows, self._bias_rows = self._terms(q_arr, v)
        else:
            self._momentum_estimate = self._momentum_estimate + self.dt * (
                torque + self._beta_rows + self._residual
            )
            self._mass_rows, self._beta_rows = self._terms(q_arr, v)
            residual = self.gain * (self._mass_rows @ v - self._momentum_estimate)
        self._velocity = v
        self._residual = residual
        return residual.copy()

    def run(self, q: npt.ArrayLike, dq: npt.ArrayLike, tau: npt.ArrayLike) -> FloatArray:
        """Feed ``K`` samples in order (rows of ``q`` ``(K, nq)``, ``dq`` ``(K, nv)``, ``tau``).

        Returns:
            The residual after each sample ``(K, n_obs)`` [N m].
        """
        q_rows = check.matrix("q", q, None, self._nq)
        dq_rows = check.matrix("dq", dq, q_rows.shape[0], self._nv)
        tau_rows = check.matrix("tau", tau, q_rows.shape[0], len(self.joint_names))
        return np.array(
            [self.update(a, b, c) for a, b, c in zip(q_rows, dq_rows, tau_rows, strict=True)]
        ).reshape(q_rows.shape[0], len(self.joint_names))
