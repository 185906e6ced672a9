r"""The base parameters of the flipper rows: what flipper motion on a still, level base reveals.

QR with column pivoting (:func:`carote.identification.base_parameters_of`, thesis section 2.2.3)
of the flipper regressor stacked over random flipper states with the base level and still, the
class of motion the identification experiment makes. Each flipper's 53 columns reduce to 5
combinations: its inertia about the axis (the link's, the wheels' with their ``m d^2`` and the
drive's armature together), its two first moments in the plane normal to the axis (gravity), and
the viscous and Coulomb coefficients. The combinations only base accelerations would reveal are
left to the prior (:mod:`carote.vehicles.identified_vehicle_model`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote.identification.base_parameters import BaseParameters, base_parameters_of
from carote.vehicles.flipper_regressor import FlipperRegressor

__all__ = ["EXCITATION_RANGE_RAD", "flipper_base_parameters", "stacked_at_rest"]

FloatArray = npt.NDArray[np.float64]

#: Flipper angles [rad] the excitation stays within: level (0) to 80 deg up, clear of the ground
#: (see :mod:`carote.vehicles.identification_experiment`).
EXCITATION_RANGE_RAD = (0.0, 1.4)
#: Random states of the base-parameter split, and its rank tolerance.
SPLIT_SAMPLES = 200
SPLIT_TOLERANCE = 1e-8


def stacked_at_rest(
    regressor: FlipperRegressor, q_f: npt.ArrayLike, dq_f: npt.ArrayLike, ddq_f: npt.ArrayLike
) -> FloatArray:
    """Regressor ``(4 N, p)`` at flipper states ``(N, 4)`` with the base level and still.

    Every other coordinate rests at Pinocchio's neutral configuration (base at the origin, level).
    """
    Q = np.atleast_2d(np.asarray(q_f, dtype=np.float64))
    DQ = np.atleast_2d(np.asarray(dq_f, dtype=np.float64))
    DDQ = np.atleast_2d(np.asarray(ddq_f, dtype=np.float64))
    model = regressor.model
    q = pin.neutral(model)
    v = np.zeros(model.nv)
    a = np.zeros(model.nv)
    out = np.empty((4 * Q.shape[0], regressor.n_parameters))
    for k in range(Q.shape[0]):
        q[regressor.flipper_q_index] = Q[k]
        v[regressor.flipper_columns] = DQ[k]
        a[regressor.flipper_columns] = DDQ[k]
        out[4 * k : 4 * k + 4] = regressor.evaluate(q, v, a)
    return out


def flipper_base_parameters(regressor: FlipperRegressor, seed: int = 0) -> BaseParameters:
    """The base-parameter split of the flipper rows (step 1 of the module docstring).

    Args:
        regressor: The flippers' regressor.
        seed: Seed of the random states.
    """
    rng = np.random.default_rng(seed)
    low, high = EXCITATION_RANGE_RAD
    q = rng.uniform(low, high, (SPLIT_SAMPLES, 4))
    dq = rng.standard_normal((SPLIT_SAMPLES, 4))
    ddq = rng.standard_normal((SPLIT_SAMPLES, 4))
    Y = stacked_at_rest(regressor, q, dq, ddq)
    return base_parameters_of(Y, regressor.parameter_names, SPLIT_TOLERANCE)
