"""Compiled Sampson-residual pieces of the robust pair estimator (thesis section 5.2.4).

The per-correspondence epipolar terms, the Sampson distances, the essential matrix of its
factors, the chart's retraction (Rodrigues), a small linear solve and the noise scale, written
as loops and compiled with numba on first use (cached on disk next to this file when the folder
is writable); :mod:`carote.vision._robust_essential_kernel` builds its Levenberg-Marquardt
(the iteration of :func:`carote.vision.pair.refine_sampson`) on them. Everything here works on
checked inputs: homogeneous points ``(N, 3)`` with ``z = 1`` and proper rotations ``U, V``.

Per correspondence ``k`` with ``a = E x_j``, ``b = E^T x_i``, ``r = x_i^T a`` and
``s = a_1^2 + a_2^2 + b_1^2 + b_2^2``, the residual is ``rho = r / sqrt(s)`` and its derivative
along the chart coordinate ``l`` follows from ``dE/dx_l = U T_l V^T`` (the tangent basis of
:data:`carote.vision.essential.TANGENT_BASIS`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["noise_scale_kernel"]


def _essential(U: FloatArray, V: FloatArray) -> FloatArray:
    """``E = U E0 V^T``: the first two columns of U times those of V."""
    E = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            E[r, c] = U[r, 0] * V[c, 0] + U[r, 1] * V[c, 1]
    return E


def _epipolar(
    E: FloatArray, p0: float, p1: float, p2: float, q0: float, q1: float, q2: float
) -> tuple[float, float, float, float, float, float, float]:
    """``a = E x_j``, ``b_1, b_2`` of ``b = E^T x_i``, ``r = x_i^T a`` and ``s`` of one correspondence.

    ``x_i = (p0, p1, p2)``, ``x_j = (q0, q1, q2)``; ``s = a_1^2 + a_2^2 + b_1^2 + b_2^2``, so the
    Sampson residual is ``r / sqrt(s)`` (module docstring). Every Sampson loop of the vision
    kernels evaluates it here, in this order of operations.
    """
    a0 = E[0, 0] * q0 + E[0, 1] * q1 + E[0, 2] * q2
    a1 = E[1, 0] * q0 + E[1, 1] * q1 + E[1, 2] * q2
    a2 = E[2, 0] * q0 + E[2, 1] * q1 + E[2, 2] * q2
    b0 = E[0, 0] * p0 + E[1, 0] * p1 + E[2, 0] * p2
    b1 = E[0, 1] * p0 + E[1, 1] * p1 + E[2, 1] * p2
    r = p0 * a0 + p1 * a1 + p2 * a2
    return a0, a1, a2, b0, b1, r, a0 * a0 + a1 * a1 + b0 * b0 + b1 * b1


def _so3_exp(x: float, y: float, z: float) -> FloatArray:
    """Rodrigues' formula (series near zero), as :func:`carote.vision.essential.so3_exp`."""
    theta2 = x * x + y * y + z * z
    if theta2 < 1e-16:
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    else:
        theta = math.sqrt(theta2)
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta2
    out = np.empty((3, 3))
    out[0, 0] = 1.0 - b * (y * y + z * z)
    out[0, 1] = b * x * y - a * z
    out[0, 2] = b * x * z + a * y
    out[1, 0] = b * x * y + a * z
    out[1, 1] = 1.0 - b * (x * x + z * z)
    out[1, 2] = b * y * z - a * x
    out[2, 0] = b * x * z - a * y
    out[2, 1] = b * y * z + a * x
    out[2, 2] = 1.0 - b * (x * x + y * y)
    return out


def _solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """Gaussian elimination with partial pivoting for the small damped normal equations."""
    n = b.shape[0]
    M = A.copy()
    x = b.copy()
    for c in range(n):
        pivot = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[pivot, c]):
                pivot = r
        if pivot != c:
            for k in range(n):
                M[c, k], M[pivot, k] = M[pivot, k], M[c, k]
            x[c], x[pivot] = x[pivot], x[c]
        d = M[c, c]
        if d == 0.0:
            d = 1e-300
        for r in range(c + 1, n):
            f = M[r, c] / d
            for k in range(c, n):
                M[r, k] -= f * M[c, k]
            x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        acc = x[c]
        for k in range(c + 1, n):
            acc -= M[c, k] * x[k]
        d = M[c, c]
        x[c] = acc / (d if d != 0.0 else 1e-300)
    return x


def _distances(U: FloatArray, V: FloatArray, x_i: FloatArray, x_j: FloatArray) -> FloatArray:
    """Sampson distances ``|rho_k|`` (as :func:`carote.vision.pair.sampson_distances`)."""
    E = _essential(U, V)
    count = x_i.shape[0]
    out = np.empty(count)
    for n in range(count):
        p0, p1, p2 = x_i[n, 0], x_i[n, 1], x_i[n, 2]
        q0, q1, q2 = x_j[n, 0], x_j[n, 1], x_j[n, 2]
        _, _, _, _, _, r, s = _epipolar(E, p0, p1, p2, q0, q1, q2)
        out[n] = abs(r) / math.sqrt(s)
    return out


def _noise_scale(distances: FloatArray, threshold: float, rounds: int) -> float:
    """Truncated MAD of :func:`carote.vision.robust_pair.noise_scale`; ``-1`` when undefined."""
    within = distances[distances < threshold]
    if within.size < 6:
        return -1.0
    sigma = 1.4826 * np.median(within)
    for _ in range(rounds):
        within = distances[distances < 3.0 * sigma]
        if within.size < 6:
            break
        sigma = 1.4826 * np.median(within)
    return sigma if sigma > 0.0 else -1.0


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loops (or load them from numba's cache) once per process."""
    return jit_in_place(
        globals(),
        (
            "_essential",
            "_epipolar",
            "_so3_exp",
            "_solve",
            "_noise_scale",
            "_distances",
        ),
        _COMPILED,
    )


def noise_scale_kernel() -> Callable[[FloatArray, float, int], float]:
    """The compiled :func:`_noise_scale`: ``kernel(distances, threshold, rounds)``."""
    return _compile()["_noise_scale"]
