r"""Identification of the flipper dynamics from the experiment's data (thesis section 2.2.3).

:func:`identify_flipper_dynamics` runs the experiment of
:mod:`carote.vehicles.identification_experiment`, fits the flipper rows' base parameters by
weighted least squares and builds an :class:`IdentifiedVehicleModel`:

1. **Base parameters** (:func:`~carote.vehicles.flipper_base_parameters.flipper_base_parameters`):
   each flipper's 53 columns reduce to 5 combinations.
2. **WLS** (Gautier's weighting, as :func:`carote.identification.fit_wls`): per flipper a noise
   level from its own OLS residuals, rows weighted by its inverse,
   ``beta = argmin || W^{1/2} (tau - Y_1 beta) ||^2``; covariance ``s^2 (Y_1^T W Y_1)^{-1}``.
   For the consistent completion the friction base parameters are bounded at 0 (bounded least
   squares; the unbounded fit gave -0.013 N m s viscous on the documented run, friction no drive
   can have).
3. **Model**: ``beta`` completed from the prior (:mod:`carote.vehicles.identified_vehicle_model`),
   by default to the nearest physically consistent parameters (an SDP: the "consistent fit" of the
   arm, made cheap by fitting ``beta`` by WLS first and imposing it as an equality).

The small base motion of the experiment (the chassis rocks on its tracks) enters the regressor's
columns, and the combinations only base accelerations reveal stay at the prior's values; the
validation RMS on a second trajectory shows what that costs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import lsq_linear

from carote.errors import ConfigurationError
from carote.identification.base_parameters import BaseParameters
from carote.identification.fourier_trajectory import FourierTrajectory
from carote.identification.pseudo_inertia import minimum_eigenvalue
from carote.identification.result import IdentificationResult
from carote.vehicles.flipper_base_parameters import flipper_base_parameters
from carote.vehicles.flipper_regressor import DRIVE_PARAMETER_KINDS, FlipperRegressor
from carote.vehicles.identification_experiment import (
    SETTLE_S,
    FlipperSamples,
    check_flipper_recording,
    flipper_excitation,
    flipper_noise,
    flipper_samples,
    record_flipper_experiment,
)
from carote.vehicles.identified_vehicle_model import (
    PRIORS,
    IdentifiedVehicleModel,
    check_completion,
    friction_base_indices,
    prior_model,
)
from carote.vehicles.parameters import ABSOLEM, VehicleParameters
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model

__all__ = [
    "VehicleIdentification",
    "fit_flipper_wls",
    "identify_flipper_dynamics",
]

FloatArray = npt.NDArray[np.float64]

#: Shortest identification run [s] (3 s of samples after settling) and validation run [s].
MIN_DURATION_S = 5.0
MIN_VALIDATION_S = SETTLE_S + 1.0


def _condition(A: FloatArray) -> float:
    sigma = np.linalg.svd(A, compute_uv=False)
    return float(sigma[0] / max(sigma[-1], 1e-300))


def _noise_level(Y_j: FloatArray, residual_j: FloatArray) -> float:
    """Flipper ``j``'s unbiased noise level ``sqrt(||e_j||^2 / (n_j - r_j))`` [N m].

    ``n_j``: its rows; ``r_j``: the base columns its rows involve (the regressor is block
    diagonal, so these are its own 5), Gautier's per-joint estimate.
    """
    n_j = Y_j.shape[0]
    r_j = int(np.count_nonzero(np.any(Y_j != 0.0, axis=0)))
    return float(np.sqrt(float(residual_j @ residual_j) / max(n_j - r_j, 1)))


def fit_flipper_wls(
    samples: FlipperSamples, base: BaseParameters, nonnegative: Sequence[int] = ()
) -> IdentificationResult:
    """Weighted least squares of the base parameters (step 2 of the module docstring).

    Args:
        samples: The filtered samples.
        base: The base-parameter split.
        nonnegative: Base parameters bounded below by 0 (the friction coefficients, for the
            consistent completion): the weighted problem is then solved as a bounded least
            squares (BVLS); the noise levels still come from the unbounded OLS residuals, and the
            covariance is the unbounded formula at the bounded estimate.

    Raises:
        ConfigurationError: The base regressor is rank deficient on the samples.
    """
    Y1 = base.reduce(samples.Y.reshape(-1, samples.Y.shape[2]))  # (4 N, r)
    tau = samples.tau.reshape(-1)
    row = np.tile(np.arange(4), samples.count)
    r = Y1.shape[1]
    if np.linalg.matrix_rank(Y1) < r:
        raise ConfigurationError(
            f"the flipper base regressor is rank deficient on these samples "
            f"(cond {_condition(Y1):.3g}); record longer or excite more"
        )
    beta = np.linalg.lstsq(Y1, tau, rcond=None)[0]
    residual = tau - Y1 @ beta
    levels = np.array([_noise_level(Y1[row == j], residual[row == j]) for j in range(4)])
    levels = np.maximum(levels, max(float(levels.max()) * 1e-12, 1e-300))
    weights = 1.0 / levels[row]
    A = Y1 * weights[:, None]
    b = tau * weights
    if nonnegative:
        lower = np.full(r, -np.inf)
        lower[list(nonnegative)] = 0.0
        beta = lsq_linear(A, b, bounds=(lower, np.full(r, np.inf)), method="bvls").x
    else:
        beta = np.linalg.lstsq(A, b, rcond=None)[0]
    weighted = b - A @ beta
    scale = float(weighted @ weighted) / max(A.shape[0] - r, 1)
    covariance = scale * np.linalg.inv(A.T @ A)
    final = tau - Y1 @ beta
    rms = np.array([np.sqrt(np.mean(final[row == j] ** 2)) for j in range(4)])
    return IdentificationResult(
        method="wls",
        base_names=base.names,
        base_parameters=beta,
        covariance=covariance,
        condition_number=_condition(Y1),
        weighted_condition_number=_condition(A),
        residual_rms=rms,
        noise_std=levels,
        rows_used=int(A.shape[0]),
        rows_rejected=0,
        iterations=1,
    )


@dataclass(frozen=True)
class VehicleIdentification:
    """What :func:`identify_flipper_dynamics` found, with its diagnostics.

    Attributes:
        model: The identified model.
        result: The WLS result (condition numbers, covariance, residuals).
        truth_base_parameters: ``B pi`` of the plant (the MJCF's parameter table) ``(r,)``.
        validation_rms_nm: Per flipper, RMS of filtered measured minus predicted torque on a
            second, held-out trajectory ``(4,)`` [N m].
        prior_validation_rms_nm: The same for the prior model's prediction ``(4,)`` [N m].
        validation_torque_rms_nm: RMS of the filtered held-out torque itself ``(4,)`` [N m].
        min_pseudo_inertia_eigenvalue: Smallest pseudo-inertia eigenvalue over the completed
            flipper links and wheels [kg m^2] (>= 0: physically consistent).
        excitation: The identification trajectory.
        duration_s: Simulated time of the identification run [s].
        samples: Samples in the fit (after filtering and decimation).
        noise: The sensor quality.
        external_torque_max_nm: Largest external flipper torque in the runs (0: no contact)
            [N m]; a run above
            :data:`~carote.vehicles.identification_experiment.EXTERNAL_TORQUE_FLOOR_NM` is refused.
        saturated_share: Largest share of samples, over the runs, with some flipper torque at its
            effort limit; a run above
            :data:`~carote.vehicles.identification_experiment.SATURATED_SHARE_LIMIT` is refused.
        base_pitch_rate_rms_radps: RMS pitch rate of the chassis during the run [rad/s].
    """

    model: IdentifiedVehicleModel
    result: IdentificationResult
    truth_base_parameters: FloatArray
    validation_rms_nm: FloatArray
    prior_validation_rms_nm: FloatArray
    validation_torque_rms_nm: FloatArray
    min_pseudo_inertia_eigenvalue: float
    excitation: FourierTrajectory
    duration_s: float
    samples: int
    noise: str
    external_torque_max_nm: float
    saturated_share: float
    base_pitch_rate_rms_radps: float

    def parameter_table(self) -> list[dict[str, Any]]:
        """Per base parameter: name, truth, estimate, error and relative standard deviation."""
        estimate = self.result.base_parameters
        rel_std = self.result.relative_std
        rows = []
        for k, name in enumerate(self.result.base_names):
            truth = float(self.truth_base_parameters[k])
            error = float(estimate[k] - truth)
            rows.append(
                {
                    "name": name,
                    "truth": truth,
                    "estimate": float(estimate[k]),
                    "error": error,
                    "relative_error": abs(error / truth) if truth != 0.0 else None,
                    "relative_std": float(rel_std[k]) if np.isfinite(rel_std[k]) else None,
                }
            )
        return rows

    def summary(self) -> dict[str, Any]:
        """Plain data of the diagnostics (what ``carote contact identify`` writes)."""
        table = self.parameter_table()
        relative = [row["relative_error"] for row in table if row["relative_error"] is not None]
        return {
            "prior": self.model.prior,
            "noise": self.noise,
            "duration_s": self.duration_s,
            "samples": self.samples,
            "method": self.result.method,
            "base_parameter_count": len(table),
            "condition_number": self.result.condition_number,
            "weighted_condition_number": self.result.weighted_condition_number,
            "max_relative_error_inertial": max(relative) if relative else None,
            "residual_rms_nm": self.result.residual_rms.tolist(),
            "validation_rms_nm": self.validation_rms_nm.tolist(),
            "prior_validation_rms_nm": self.prior_validation_rms_nm.tolist(),
            "validation_torque_rms_nm": self.validation_torque_rms_nm.tolist(),
            "min_pseudo_inertia_eigenvalue": self.min_pseudo_inertia_eigenvalue,
            "external_torque_max_nm": self.external_torque_max_nm,
            "saturated_share": self.saturated_share,
            "base_pitch_rate_rms_radps": self.base_pitch_rate_rms_radps,
            "excitation": self.excitation.to_dict(),
            "parameters": table,
        }


def identify_flipper_dynamics(
    duration_s: float = 40.0,
    seed: int = 0,
    noise: str = "default",
    prior: str = "nominal",
    params: VehicleParameters = ABSOLEM,
    validation_s: float = 20.0,
    completion: str = "consistent",
) -> VehicleIdentification:
    """Run the experiment on the plant ``params``, fit, complete from ``prior``, validate.

    Args:
        duration_s: Simulated time of the identification run [s].
        seed: Seed of the excitation draws and the sensor noise (the validation run uses
            ``seed + 1``).
        noise: Sensor quality (:data:`~carote.vehicles.identification_experiment.NOISE_LEVELS`).
        prior: The user's model the identification completes (:data:`PRIORS`).
        params: The plant's parameter table (the truth).
        validation_s: Simulated time of the held-out validation run [s].
        completion: How the model completes the base parameters
            (:data:`~carote.vehicles.identified_vehicle_model.COMPLETIONS`).

    Raises:
        ConfigurationError: An unknown noise level, prior or completion, a negative seed, a
            duration under :data:`MIN_DURATION_S` or a validation time under
            :data:`MIN_VALIDATION_S` (the message names both values and both bounds).
        ModelError: The consistent completion without cvxpy (before any simulation).
        ExperimentViolationError: A run whose flippers touched the terrain or whose motors
            saturated (:func:`~carote.vehicles.identification_experiment.check_flipper_recording`).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigurationError(f"--seed must be an integer >= 0, got {seed!r}")
    if prior not in PRIORS:
        raise ConfigurationError(f"--prior must be one of {', '.join(PRIORS)}, got {prior!r}")
    check_completion(completion)
    lengths_ok = all(
        isinstance(value, (int, float)) and not isinstance(value, bool) and value >= minimum
        for value, minimum in ((duration_s, MIN_DURATION_S), (validation_s, MIN_VALIDATION_S))
    )
    if not lengths_ok:
        raise ConfigurationError(
            f"the identification run needs duration_s >= {MIN_DURATION_S:g} s (--duration) and "
            f"the validation run validation_s >= {MIN_VALIDATION_S:g} s, got duration_s="
            f"{duration_s!r} and validation_s={validation_s!r}"
        )
    sensors = flipper_noise(noise, params)
    regressor = FlipperRegressor(prior_model(prior, params))
    base = flipper_base_parameters(regressor)
    excitation = flipper_excitation(regressor, seed, params)
    recording = record_flipper_experiment(excitation, duration_s, sensors, seed, params)
    check_flipper_recording(recording, "identification")
    samples = flipper_samples(recording, regressor)
    bounded = friction_base_indices(regressor, base) if completion == "consistent" else ()
    result = fit_flipper_wls(samples, base, bounded)
    model = IdentifiedVehicleModel(
        prior, base, result.base_parameters, result.method, params, completion
    )
    truth = base.from_standard(regressor.standard_parameters(vehicle_pinocchio_model(params)))
    held_out = flipper_excitation(regressor, seed + 1, params)
    validation = record_flipper_experiment(held_out, validation_s, sensors, seed + 1, params)
    check_flipper_recording(validation, "validation")
    check = flipper_samples(validation, regressor)
    Y = check.Y
    predicted = np.einsum("nij,j->ni", Y, model.completed_parameters)
    prior_predicted = np.einsum("nij,j->ni", Y, regressor.standard_parameters())
    p = regressor.per_flipper
    inertial = p - len(DRIVE_PARAMETER_KINDS)
    eigenvalues = [
        minimum_eigenvalue(model.completed_parameters[i * p + 10 * k : i * p + 10 * k + 10])
        for i in range(4)
        for k in range(inertial // 10)
    ]
    return VehicleIdentification(
        model=model,
        result=result,
        truth_base_parameters=truth,
        validation_rms_nm=np.sqrt(np.mean((check.tau - predicted) ** 2, axis=0)),
        prior_validation_rms_nm=np.sqrt(np.mean((check.tau - prior_predicted) ** 2, axis=0)),
        validation_torque_rms_nm=np.sqrt(np.mean(check.tau**2, axis=0)),
        min_pseudo_inertia_eigenvalue=float(min(eigenvalues)),
        excitation=excitation,
        duration_s=float(duration_s),
        samples=samples.count,
        noise=noise,
        external_torque_max_nm=max(
            recording.external_torque_max_nm, validation.external_torque_max_nm
        ),
        saturated_share=max(recording.saturated, validation.saturated),
        base_pitch_rate_rms_radps=recording.base_pitch_rate_rms_radps,
    )
