"""The least-motion QP's optimum by a general solver, shared by the trade's tests."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize


def slsqp_optimum(
    A: np.ndarray, start: np.ndarray, lower: np.ndarray, upper: np.ndarray, reference: np.ndarray
) -> float:
    """``min |x - reference|^2 / 2`` s.t. ``A x = A start`` and the box, by SciPy's SLSQP."""
    target = A @ start
    result = minimize(
        lambda x: 0.5 * np.sum((x - reference) ** 2),
        start,
        jac=lambda x: x - reference,
        bounds=list(zip(lower, upper, strict=True)),
        constraints=[{"type": "eq", "fun": lambda x: A @ x - target}],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    return float(0.5 * np.sum((result.x - reference) ** 2))
