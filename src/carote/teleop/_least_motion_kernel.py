r"""Compiled least-motion QP of :mod:`carote.teleop.least_motion` (the trade of scale for motion).

The primal active set of :func:`carote.teleop.least_motion.least_motion_reference`, written as
loops: on the dozen variables and handful of rows of a scaled period, the NumPy version spends
most of its time in the interpreter (a boolean mask, a fancy index and an SVD call per
iteration, 5-9 iterations a period). Same algorithm, same tolerances, same choices (the first
blocking bound, the first worst multiplier): the compiled and the NumPy versions follow the
same working sets and agree to rounding (``tests/test_least_motion_kernel.py``); they are not
bit-identical, since the null space of the free columns comes here from one-sided Jacobi
rotations of their few rows (a fraction of the cost of LAPACK's SVD on such a wide matrix) and
in the reference from LAPACK's ``gesvd``. The QP is strictly convex, so its optimum is unique
either way.

Compiled with numba on first use and cached on disk next to this file (an edit here recompiles
it); works on checked inputs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["least_motion_kernel"]


def _orthogonal_columns(W: FloatArray) -> FloatArray:
    """One-sided Jacobi (Hestenes): rotate the columns of ``W`` ``(p, q)`` in place until orthogonal.

    Returns the rotation ``V`` ``(q, q)``: the columns of the rotated ``W`` are ``sigma_k u_k``
    of the ``W`` given (its singular values times its left singular vectors), those of ``V``
    its right singular vectors. For the few columns here (one per equality row) this costs a
    fraction of LAPACK's SVD and is accurate to the last digits in the small singular values.
    """
    p, q = W.shape
    V = np.eye(q)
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
    return V


def _least_motion(
    A: FloatArray,
    start: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    reference: FloatArray,
    limit: int,
    tolerance: float,
    rank_ratio: float,
) -> FloatArray:
    """The point closest to ``reference`` with ``A y = A start`` in ``[lower, upper]``.

    Args:
        A: Equality rows ``(m, n)``, C-contiguous.
        start: A feasible point ``(n,)``.
        lower: Lower bounds ``(n,)`` (may be ``-inf``).
        upper: Upper bounds ``(n,)`` (may be ``+inf``).
        reference: The point to come closest to ``(n,)``.
        limit: Cap on active-set iterations.
        tolerance: A step or a multiplier below this counts as zero.
        rank_ratio: Singular values of the free columns below this fraction of the largest
            count as zero.

    Returns:
        The solution ``(n,)``.
    """
    m, n = A.shape
    y = np.empty(n)
    at_upper = np.zeros(n, dtype=np.bool_)
    at_lower = np.zeros(n, dtype=np.bool_)
    pinned = np.zeros(n, dtype=np.bool_)
    for j in range(n):
        value = start[j] if start[j] > lower[j] else lower[j]
        y[j] = value if value < upper[j] else upper[j]
        at_upper[j] = y[j] >= upper[j] - tolerance
        at_lower[j] = (y[j] <= lower[j] + tolerance) and not at_upper[j]
        pinned[j] = upper[j] - lower[j] <= tolerance
    free = np.empty(n, dtype=np.int64)
    active = np.empty(n, dtype=np.int64)
    for _ in range(limit):
        n_free = 0
        n_active = 0
        for j in range(n):
            if at_upper[j] or at_lower[j]:
                active[n_active] = j
                n_active += 1
            else:
                free[n_free] = j
                n_free += 1
        if n_free == 0:
            break
        step = np.empty(n_free)
        for i in range(n_free):
            step[i] = reference[free[i]] - y[free[i]]
        # The free columns' rows as columns (n_free, m), rotated until orthogonal: then
        # W = A_F^T V has columns sigma_k v_k (v_k the right singular vectors of A_F) and
        # V holds the left ones, so the null space of A_F is what the kept w_k do not span.
        W = np.empty((n_free, m))
        for i in range(n_free):
            for r in range(m):
                W[i, r] = A[r, free[i]]
        V = _orthogonal_columns(W)
        norms2 = np.zeros(m)
        largest2 = 0.0
        for k in range(m):
            for i in range(n_free):
                norms2[k] += W[i, k] * W[i, k]
            largest2 = max(largest2, norms2[k])
        kept = np.zeros(m, dtype=np.bool_)
        for k in range(m):
            kept[k] = math.sqrt(norms2[k]) > rank_ratio * math.sqrt(largest2)
        # The residual projected on the null space of the free columns.
        for k in range(m):
            if kept[k]:
                along = 0.0
                for i in range(n_free):
                    along += W[i, k] * step[i]
                along /= norms2[k]
                for i in range(n_free):
                    step[i] -= W[i, k] * along
        largest = 0.0
        for i in range(n_free):
            largest = max(largest, abs(step[i]))
        if largest <= tolerance:
            if n_active == 0:
                break  # the unconstrained optimum
            # Stationary on the working set: the multipliers of the equalities from the same
            # SVD, then the bound whose multiplier has the wrong sign the most is released.
            # lambda = sum_k u_k (w_k . g_F) / sigma_k^2 over the kept k, g = y - reference.
            multipliers = np.zeros(m)
            for k in range(m):
                if kept[k]:
                    coefficient = 0.0
                    for i in range(n_free):
                        coefficient += W[i, k] * (y[free[i]] - reference[free[i]])
                    coefficient /= norms2[k]
                    for r in range(m):
                        multipliers[r] += V[r, k] * coefficient
            worst = -1
            worst_value = -math.inf
            for a in range(n_active):
                j = active[a]
                pull = -(y[j] - reference[j])
                for r in range(m):
                    pull += A[r, j] * multipliers[r]
                wrong = -pull if at_upper[j] else pull
                if pinned[j]:
                    wrong = -math.inf  # a joint held at zero (locked) never moves
                if worst < 0 or wrong > worst_value:
                    worst, worst_value = a, wrong
            if not worst_value > tolerance:
                break
            index = active[worst]
            at_upper[index] = False
            at_lower[index] = False
            continue
        blocking = 0
        smallest = math.inf
        for i in range(n_free):
            j = free[i]
            if step[i] > 0.0:
                ratio = (upper[j] - y[j]) / step[i]
            elif step[i] < 0.0:
                ratio = (lower[j] - y[j]) / step[i]
            else:
                ratio = math.inf
            if ratio < smallest or (i == 0 and not ratio > smallest):
                blocking, smallest = i, ratio
        length = min(1.0, max(smallest, 0.0))
        for i in range(n_free):
            y[free[i]] += length * step[i]
        if length < 1.0:
            index = free[blocking]
            if step[blocking] > 0.0:
                at_upper[index] = True
            else:
                at_lower[index] = True
    for j in range(n):
        value = y[j] if y[j] > lower[j] else lower[j]
        y[j] = value if value < upper[j] else upper[j]
    return y


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loop (or load it from numba's cache) once per process."""
    return jit_in_place(globals(), ("_orthogonal_columns", "_least_motion"), _COMPILED)


def least_motion_kernel() -> Callable[..., FloatArray]:
    """The compiled :func:`_least_motion` (compiled, or loaded from numba's cache, on first call)."""
    return _compile()["_least_motion"]
