r"""An identified model of the vehicle: the flippers' parameters from data, the rest from a prior.

The experiment fixes the base parameters ``beta = B pi`` of the flipper rows only
(:mod:`carote.vehicles.identification`). The model completes them to a standard vector, as the
arm's :class:`~carote.identification.IdentifiedModel` does: the one nearest (in parameter-scaled
norm) to the prior ``pi_0`` that reproduces ``beta``,

.. math:: \hat\pi = \pi_0 + D (B D)^+ (\beta - B \pi_0), \qquad D = \operatorname{diag}(|\pi_0|)

(``"nearest"``; the floor is on the scaling ``D`` only, no parameter is clipped, so friction may
come out negative), or that nearest one among the physically consistent ones (every flipper
link's and wheel's pseudo-inertia positive definite, the armature and the viscous and Coulomb
friction non-negative; ``"consistent"``, the default, an SDP). Each friction coefficient is a base
parameter of its own, so the consistent completion needs ``beta``'s friction entries >= 0:
:func:`~carote.vehicles.identification.identify_flipper_dynamics` fits them with that bound.
The model writes ``pi_hat`` into the flipper links and wheels of the prior's Pinocchio model
(armature, viscous and Coulomb coefficients into ``armature``, ``damping``, ``friction``). Why this
choice: on every motion the experiment excited, ``Y pi_hat = Y_1 beta`` exactly; the combinations it
could not excite (those only base accelerations reveal, and the split of the flipper's inertia
about its axis between the link, its wheels and the drive's armature) keep the prior's values, the
smallest change to the user's model that the data ask for. The prior is the user's own model: the
nominal one or, in the ablation, the CAD-error one (:mod:`carote.vehicles.cad_error`).

The file is JSON (``format`` :data:`VEHICLE_MODEL_FORMAT`), with the keys of the arm's model file
where they apply (``standard_names``, ``independent``, ``dependent``, ``dependency``,
``base_names``, ``base_parameters``, ``completed_parameters``, ``method``), written atomically.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote.atomic_files import write_atomic
from carote.dynamics import FloatingBaseDynamics
from carote.errors import ConfigurationError, ModelError
from carote.identification.base_parameters import BaseParameters
from carote.identification.errors import ModelFileError
from carote.identification.model_document import (
    DocumentReader,
    base_parameters_document,
    read_base_parameters,
)
from carote.identification.pseudo_inertia import PSEUDO_INERTIA_BASIS
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.cad_error import cad_error_model
from carote.vehicles.flipper_regressor import DRIVE_PARAMETER_KINDS, FlipperRegressor
from carote.vehicles.parameters import ABSOLEM, VehicleParameters
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model

__all__ = [
    "COMPLETIONS",
    "PRIORS",
    "VEHICLE_MODEL_FORMAT",
    "IdentifiedVehicleModel",
    "check_completion",
    "friction_base_indices",
    "prior_model",
]

FloatArray = npt.NDArray[np.float64]

#: Value of the ``format`` key of a saved vehicle model.
VEHICLE_MODEL_FORMAT = "carote.identified_vehicle_model/1"
#: The priors a model can be completed from: the nominal model, or the CAD-error one.
PRIORS = ("nominal", "cad_error")


def prior_model(prior: str, params: VehicleParameters = ABSOLEM) -> pin.Model:
    """The Pinocchio model named ``prior`` (one of :data:`PRIORS`).

    Raises:
        ConfigurationError: An unknown prior (names the valid ones).
    """
    if prior == "nominal":
        return vehicle_pinocchio_model(params)
    if prior == "cad_error":
        return cad_error_model(params)
    raise ConfigurationError(f"--prior must be one of {', '.join(PRIORS)}, got {prior!r}")


#: The ways to complete ``beta`` (module docstring): least change, or least change that keeps
#: every flipper body physically consistent.
COMPLETIONS = ("consistent", "nearest")
#: A model file's ``B pi_hat`` must match its ``beta`` to this, relative to ``1 + |beta_k|``
#: (the completions reproduce it to 1e-13; the SDP solver's equality tolerance is 1e-8).
REPRODUCTION_TOLERANCE = 1e-6
#: Smallest pseudo-inertia eigenvalue [kg m^2] the consistent completion keeps.
CONSISTENCY_MARGIN = 1e-8


def check_completion(completion: str) -> None:
    """Refuse a completion that cannot run here, before any experiment.

    Raises:
        ConfigurationError: Not one of :data:`COMPLETIONS`.
        ModelError: ``"consistent"`` without cvxpy or clarabel installed.
    """
    if completion not in COMPLETIONS:
        raise ConfigurationError(
            f"--completion must be one of {', '.join(COMPLETIONS)}, got {completion!r}"
        )
    if completion == "consistent":
        missing = [name for name in ("cvxpy", "clarabel") if importlib.util.find_spec(name) is None]
        if missing:
            raise ModelError(
                f"--completion consistent needs {' and '.join(missing)}: pip install "
                "'carote[identification]' (or use --completion nearest)"
            )


def friction_base_indices(regressor: FlipperRegressor, base: BaseParameters) -> tuple[int, ...]:
    """Indices of the base parameters that are one flipper's viscous or Coulomb coefficient alone."""
    B = base.matrix()
    p = regressor.per_flipper
    inertial = p - len(DRIVE_PARAMETER_KINDS)
    columns = [i * p + inertial + k for i in range(4) for k in (1, 2)]  # viscous, Coulomb
    found = []
    for row in range(B.shape[0]):
        support = np.flatnonzero(B[row])
        if support.size == 1 and int(support[0]) in columns:
            found.append(row)
    return tuple(found)


def _spread(prior: FloatArray) -> FloatArray:
    floor = 1e-3 * max(float(np.max(np.abs(prior))), 1e-6)
    spread: FloatArray = np.maximum(np.abs(prior), floor)
    return spread


def _complete(base: BaseParameters, beta: FloatArray, prior: FloatArray) -> FloatArray:
    B = base.matrix()
    spread = _spread(prior)
    correction = np.linalg.lstsq(B * spread, beta - B @ prior, rcond=None)[0]
    completed: FloatArray = prior + spread * correction
    return completed


def _complete_consistent(
    regressor: FlipperRegressor, base: BaseParameters, beta: FloatArray, prior: FloatArray
) -> FloatArray:
    r"""``argmin || D^{-1} (pi - pi_0) ||^2`` s.t. ``B pi = beta``, ``J_k(pi) >= eps I``, drive >= 0.

    Drive: each flipper's armature, viscous and Coulomb coefficients.

    ``J_k`` is the pseudo-inertia (Wensing, Kim, Slotine 2018) of each flipper link and wheel; an
    SDP solved by Clarabel through cvxpy (the ``identification`` extra, as the arm's consistent
    fit).

    Raises:
        ModelError: cvxpy is not installed.
        ConfigurationError: A negative friction base parameter (no consistent completion
            reproduces it), or the SDP is infeasible or the solver fails.
    """
    negative = [k for k in friction_base_indices(regressor, base) if beta[k] < 0.0]
    if negative:
        k = negative[0]
        raise ConfigurationError(
            f"the consistent completion needs friction >= 0, but base parameter "
            f"{base.names[k]!r} is {beta[k]:.4g}: fit it with the bound "
            "(fit_flipper_wls(..., nonnegative=friction_base_indices(...))) or complete with "
            "'nearest'"
        )
    try:
        cp: Any = importlib.import_module("cvxpy")  # typed Any: cvxpy ships partial stubs
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ModelError(
            "the consistent completion needs cvxpy and clarabel: pip install "
            "'carote[identification]' (or complete with 'nearest')"
        ) from exc
    p = regressor.per_flipper
    inertial = (p - len(DRIVE_PARAMETER_KINDS)) // 10
    pi = cp.Variable(regressor.n_parameters)
    constraints = [base.matrix() @ pi == beta]
    for i in range(4):
        for k in range(inertial):
            start = i * p + 10 * k
            J = sum(pi[start + j] * PSEUDO_INERTIA_BASIS[j] for j in range(10))
            constraints.append(J - CONSISTENCY_MARGIN * np.eye(4) >> 0)
        for k in range(len(DRIVE_PARAMETER_KINDS)):  # armature, viscous, Coulomb
            constraints.append(pi[i * p + 10 * inertial + k] >= 0.0)
    objective = cp.sum_squares(cp.multiply(1.0 / _spread(prior), pi - prior))
    sdp = cp.Problem(cp.Minimize(objective), constraints)
    try:
        sdp.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise ConfigurationError(f"the consistent completion's SDP failed: {exc}") from exc
    if sdp.status not in ("optimal", "optimal_inaccurate") or pi.value is None:
        raise ConfigurationError(
            f"the consistent completion's SDP ended {sdp.status!r}: no physically consistent "
            "flipper parameters reproduce the identified base parameters (complete with "
            "'nearest' to see them)"
        )
    return np.asarray(pi.value, dtype=np.float64)


class IdentifiedVehicleModel:
    """The vehicle with identified flipper parameters (see the module docstring).

    Attributes:
        prior: Name of the prior (:data:`PRIORS`).
        regressor: The flippers' regressor on the prior model.
        base: The base-parameter split.
        base_parameters: Identified ``beta`` ``(r,)``.
        completed_parameters: ``pi_hat`` ``(p,)`` with ``B pi_hat = beta``.
        method: The estimator (``"wls"``).
        completion: How ``beta`` was completed (:data:`COMPLETIONS`).
    """

    def __init__(
        self,
        prior: str,
        base: BaseParameters,
        base_parameters: npt.ArrayLike,
        method: str,
        params: VehicleParameters = ABSOLEM,
        completion: str = "consistent",
        completed_parameters: npt.ArrayLike | None = None,
    ) -> None:
        """Complete ``base_parameters`` from ``prior`` (or take given completed parameters).

        Raises:
            ConfigurationError: An unknown prior or completion, or an infeasible completion.
            ModelError: The consistent completion without cvxpy.
        """
        if completion not in COMPLETIONS:
            raise ConfigurationError(
                f"--completion must be one of {', '.join(COMPLETIONS)}, got {completion!r}"
            )
        self.prior = prior
        self.completion = completion
        self.regressor = FlipperRegressor(prior_model(prior, params))
        self.base = base
        self.base_parameters = np.array(base_parameters, dtype=np.float64)
        self.method = method
        if completed_parameters is not None:
            completed = np.array(completed_parameters, dtype=np.float64)
        elif completion == "nearest":
            completed = _complete(base, self.base_parameters, self.regressor.standard_parameters())
        else:
            completed = _complete_consistent(
                self.regressor, base, self.base_parameters, self.regressor.standard_parameters()
            )
        self.completed_parameters = completed
        self.completed_parameters.flags.writeable = False

    def pinocchio_model(self) -> pin.Model:
        """The prior's Pinocchio model with the flipper subtrees' completed parameters."""
        return self.regressor.model_with(self.completed_parameters)

    def dynamics(self) -> FloatingBaseDynamics:
        """The model as an observer's model (pass it as ``flipper_observer(model=...)``)."""
        return FloatingBaseDynamics(self.pinocchio_model(), actuated=flipper_names())

    def to_dict(self) -> dict[str, Any]:
        """Plain data of the model (what :meth:`save` writes)."""
        return {
            "format": VEHICLE_MODEL_FORMAT,
            "vehicle": str(self.regressor.model.name),
            "prior": self.prior,
            "method": self.method,
            "completion": self.completion,
            **base_parameters_document(self.base),
            "base_parameters": self.base_parameters.tolist(),
            "completed_parameters": self.completed_parameters.tolist(),
        }

    def to_json(self) -> str:
        """The file's text."""
        return json.dumps(self.to_dict(), indent=2)

    def save(self, path: str | Path) -> None:
        """Write the model as JSON to ``path`` (atomically)."""
        write_atomic(Path(path), self.to_json().encode())

    @staticmethod
    def digest(text: str) -> str:
        """SHA-256 of ``text``'s UTF-8 bytes (``sha256sum`` of a file with exactly that content).

        The dataset manifest records the hash of the model file's own bytes.
        """
        return hashlib.sha256(text.encode()).hexdigest()

    @classmethod
    def load(cls, path: str | Path, params: VehicleParameters = ABSOLEM) -> IdentifiedVehicleModel:
        """Read a model saved by :meth:`save`.

        Raises:
            ModelFileError: Unreadable, not JSON, or a key missing, malformed or of another
                vehicle: ``independent`` and ``dependent`` not listing each column exactly once,
                an index that is not a whole number, or ``completed_parameters`` that do not
                reproduce ``base_parameters`` to :data:`REPRODUCTION_TOLERANCE` (the message
                names the file and the key).
        """
        where = str(path)
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise ModelFileError(where, "", f"cannot read the file ({exc.strerror})") from exc
        return cls.from_json(text, where, params)

    @classmethod
    def from_json(
        cls, text: str, where: str = "<text>", params: VehicleParameters = ABSOLEM
    ) -> IdentifiedVehicleModel:
        """Parse a model file's text (``where`` names it in errors).

        Raises:
            ModelFileError: As :meth:`load`.
        """
        try:
            document = json.loads(text)
        except ValueError as exc:
            raise ModelFileError(where, "", f"not valid JSON ({exc})") from exc
        reader = DocumentReader(document, where)
        get = reader.get
        if get("format") != VEHICLE_MODEL_FORMAT:
            raise reader.error("format", f"must be {VEHICLE_MODEL_FORMAT!r}, got {get('format')!r}")
        prior = get("prior")
        if prior not in PRIORS:
            raise reader.error("prior", f"must be one of {', '.join(PRIORS)}, got {prior!r}")
        regressor = FlipperRegressor(prior_model(prior, params))
        if get("vehicle") != str(regressor.model.name):
            raise reader.error(
                "vehicle", f"must be {regressor.model.name!r}, got {get('vehicle')!r}"
            )
        base = read_base_parameters(reader, regressor.parameter_names)
        p, r = regressor.n_parameters, base.count
        base_names = base.names
        method = get("method")
        if not isinstance(method, str):
            raise ModelFileError(where, "method", "must be a string")
        completion = get("completion")
        if completion not in COMPLETIONS:
            raise ModelFileError(
                where, "completion", f"must be one of {', '.join(COMPLETIONS)}, got {completion!r}"
            )
        beta = reader.array("base_parameters", (r,))
        completed = reader.array("completed_parameters", (p,))
        mismatch = np.abs(base.matrix() @ completed - beta)
        bound = REPRODUCTION_TOLERANCE * (1.0 + np.abs(beta))
        if np.any(mismatch > bound):
            k = int(np.argmax(mismatch / bound))
            raise ModelFileError(
                where,
                "completed_parameters",
                f"do not reproduce base_parameters: B pi differs from {base_names[k]!r} by "
                f"{mismatch[k]:.3g}, more than {REPRODUCTION_TOLERANCE:g} (1 + |beta|)",
            )
        return cls(prior, base, beta, method, params, completion, completed_parameters=completed)
