r"""Compiled gradient of ``H0 = w^2 = det(J J^T)`` from a frame's Jacobian and kinematic Hessian.

The arithmetic of :func:`carote.kinematics.manipulability_from_derivatives` for a base whose
map ``G`` has orthonormal columns (``G G^T = I``, so ``J J^T`` is the same in Pinocchio's column
order): for the task rows ``J_s = S J_p``,

.. math::
    A = J_s J_s^T, \quad B_6 = S^T \mathrm{adj}(A) J_s, \quad
    \frac{\partial H_0}{\partial q_k} = 2 \sum_{ij} (B_6)_{ij} \frac{\partial (J_p)_{ij}}{\partial q_k}

(section 2.1.3), for up to three task rows. At the few rows and columns of a frame Jacobian
the dozen small NumPy calls this takes cost more in interpreter overhead than in arithmetic, so
they run as one compiled function, whose products call BLAS as NumPy does (same results, bit
for bit). Compiled with numba on first use and cached on disk next to this file (numba keys the
cache on this file: an edit here recompiles it); works on checked inputs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["manipulability_gradient_kernel"]


def _adjugate_and_det(A: FloatArray) -> tuple[FloatArray, float]:
    """Adjugate and determinant of a symmetric positive semi-definite ``A`` ``(k, k)``, ``k <= 3``.

    By cofactors, exact at singular ``A`` too, with the operations, in the same order, of
    :func:`carote.kinematics.manipulability._adjugate_and_det` (so the same bits).
    """
    k = A.shape[0]
    adjugate = np.empty((k, k))
    if k == 1:
        adjugate[0, 0] = 1.0
        return adjugate, A[0, 0]
    if k == 2:
        a, b, d = A[0, 0], A[0, 1], A[1, 1]
        adjugate[0, 0], adjugate[0, 1], adjugate[1, 0], adjugate[1, 1] = d, -b, -b, a
        return adjugate, a * d - b * b
    a, b, c = A[0, 0], A[0, 1], A[0, 2]
    d, e, f = A[1, 1], A[1, 2], A[2, 2]
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    adjugate[0, 0], adjugate[0, 1], adjugate[0, 2] = c00, c01, c02
    adjugate[1, 0], adjugate[1, 1], adjugate[1, 2] = c01, c11, c12
    adjugate[2, 0], adjugate[2, 1], adjugate[2, 2] = c02, c12, c22
    return adjugate, max(a * c00 + b * c01 + c * c02, 0.0)


def _manipulability_gradient(
    J_pinocchio: FloatArray,
    H_rows: FloatArray,
    S: FloatArray,
    start: int,
    stop: int,
    columns: Any,
    gradient: FloatArray,
) -> float:
    """``H0``, and ``dH0/dq`` written to ``gradient`` ``(n,)`` in CAROTE's coordinate order.

    The products go through BLAS (``np.dot``), as NumPy's ``@`` does in
    :func:`carote.kinematics.manipulability_from_derivatives`: the results are the same bits.

    Args:
        J_pinocchio: The frame Jacobian ``(6, nv)`` in Pinocchio's column order.
        H_rows: Its kinematic Hessian as ``(nv, 6 nv)``: row ``k`` is ``dJ/dq_k`` flattened
            column by column (Pinocchio's column-major tensor, read C-ordered).
        S: Task-row selection ``(m, 6)``, ``m <= 3``, used when ``start < 0``.
        start: First row of a contiguous selection ``start:stop`` (``-1``: use ``S``).
        stop: One past its last row.
        columns: Pinocchio's velocity index of each CAROTE coordinate ``(n,)``.
        gradient: Output ``(n,)``.
    """
    nv = J_pinocchio.shape[1]
    # The task rows (m, nv): a contiguous block, or S Jp.
    Js = np.ascontiguousarray(J_pinocchio[start:stop]) if start >= 0 else np.dot(S, J_pinocchio)
    adjugate, h0 = _adjugate_and_det(np.dot(Js, Js.T))
    Bp = np.dot(adjugate, Js)  # (m, nv)
    # B6 = S^T Bp (6, nv), flattened column by column like the Hessian's rows.
    flat = np.zeros(6 * nv)
    if start >= 0:
        for r in range(Bp.shape[0]):
            for c in range(nv):
                flat[6 * c + start + r] = Bp[r, c]
    else:
        B6 = np.dot(S.T, Bp)
        for i in range(6):
            for c in range(nv):
                flat[6 * c + i] = B6[i, c]
    gradient_pinocchio = np.dot(H_rows, flat)
    for j in range(columns.size):
        gradient[j] = gradient_pinocchio[columns[j]] * 2.0
    return h0


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loop (or load it from numba's cache) once per process."""
    return jit_in_place(globals(), ("_adjugate_and_det", "_manipulability_gradient"), _COMPILED)


def manipulability_gradient_kernel() -> Callable[..., float]:
    """The compiled :func:`_manipulability_gradient` (compiled, or loaded, on first call)."""
    return _compile()["_manipulability_gradient"]
