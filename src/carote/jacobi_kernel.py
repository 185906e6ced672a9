r"""One-sided Jacobi rotations (Hestenes) of a small dense matrix, compiled.

Shared by the compiled SNS levels (:mod:`carote.redundancy`) and the least-motion trade
(:mod:`carote.teleop`): for the few columns of a task level this costs a fraction of LAPACK's
SVD and is accurate to the last digits in the small singular values. Compiled with numba on
first use (:func:`compile_jacobi`, which a caller's kernel module runs before compiling its
own functions, as they call :func:`orthogonal_columns`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["compile_jacobi", "orthogonal_columns"]


def orthogonal_columns(W: FloatArray, V: FloatArray) -> None:
    """One-sided Jacobi (Hestenes): rotate the columns of ``W`` ``(p, q)`` in place until orthogonal.

    Every rotation is applied to the columns of ``V`` ``(q, q)`` too: from ``W = B V_0`` with
    ``V_0`` orthogonal, the rotated ``W`` has columns ``sigma_k u_k`` (the singular values of
    ``B`` times its left singular vectors) and ``V`` holds its right singular vectors. For the
    few columns here (one per equality row) this costs a fraction of LAPACK's SVD and is
    accurate to the last digits in the small singular values; started from the last
    iteration's ``V``, when the matrix has changed by one row, it takes a sweep or two.
    """
    p, q = W.shape
    for _ in range(60):  # quadratic convergence: a handful of sweeps in practice
        rotated = False
        for i in range(q - 1):
            for j in range(i + 1, q):
                alpha = beta = gamma = 0.0
                for r in range(p):
                    alpha += W[r, i] * W[r, i]
                    beta += W[r, j] * W[r, j]
                    gamma += W[r, i] * W[r, j]
                if gamma == 0.0 or abs(gamma) <= 1e-15 * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for r in range(p):
                    w_i, w_j = W[r, i], W[r, j]
                    W[r, i], W[r, j] = c * w_i - s * w_j, s * w_i + c * w_j
                for r in range(q):
                    v_i, v_j = V[r, i], V[r, j]
                    V[r, i], V[r, j] = c * v_i - s * v_j, s * v_i + c * v_j
        if not rotated:
            break


_COMPILED: dict[str, Callable[..., Any]] = {}


def compile_jacobi() -> dict[str, Callable[..., Any]]:
    """Compile :func:`orthogonal_columns` (or load it from numba's cache) once per process."""
    return jit_in_place(globals(), ("orthogonal_columns",), _COMPILED)
