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

from carote import jacobi_kernel
from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["least_motion_kernel", "trade_kernel"]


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
    V = np.eye(m)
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
        # The free columns' rows as columns (n_free, m), times the last iteration's rotation
        # and rotated until orthogonal: then W = A_F^T V has columns sigma_k v_k (v_k the
        # right singular vectors of A_F) and V holds the left ones, so the null space of A_F
        # is what the kept w_k do not span.
        W = np.zeros((n_free, m))
        for i in range(n_free):
            for c in range(m):
                total = 0.0
                for r in range(m):
                    total += A[r, free[i]] * V[r, c]
                W[i, c] = total
        jacobi_kernel.orthogonal_columns(W, V)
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


def _trade(
    J: FloatArray,
    rates: FloatArray,
    row_level: Any,
    soft: Any,
    fixed: Any,
    sigma: FloatArray,
    residual: FloatArray,
    metric: FloatArray,
    box: FloatArray,
    dq0: FloatArray,
    weights: FloatArray,
    J_c: FloatArray,
    rates_c: FloatArray,
    limit: int,
    scales: FloatArray,
) -> FloatArray:
    """The trade of :meth:`carote.teleop.stack_solver.StackSolver.trade_scale`, whole.

    Builds the QP over ``(y, sigma, epsilon)``, solves it (:func:`_least_motion`), shortens
    the step from the SNS solution where a collision row would end below its floor, and maps
    back to the command.

    Args:
        J: The kept levels' rows, stacked ``(m, n)``.
        rates: Their rates ``(m,)``.
        row_level: The kept level of each row ``(m,)`` (int64).
        soft: Whether each kept level is met in the least-squares sense ``(k,)`` (bool).
        fixed: Whether each kept level keeps its SNS scale ``(k,)`` (bool).
        sigma: ``c`` times each kept level's SNS scale ``(k,)``.
        residual: The SNS residual of each row ``(m,)`` (read for the soft levels' rows).
        metric: ``S`` ``(n,)``.
        box: ``(lower, upper, dq_null)`` as rows ``(3, n)``.
        dq0: The SNS solution ``(n,)``.
        weights: ``(c, w, tolerance, rank ratio, row tolerance)``.
        J_c: Every collision row ``(m_c, n)`` (``(0, n)`` without obstacles).
        rates_c: Their lower bounds ``(m_c,)``.
        limit: Cap on the QP's active-set iterations.
        scales: Output: each kept level's scale ``(k,)``.

    Returns:
        The command ``(n,)`` within the box.
    """
    m, n = J.shape
    kept = sigma.size
    c, w, tolerance, rank_ratio, row_tolerance = (
        weights[0],
        weights[1],
        weights[2],
        weights[3],
        weights[4],
    )
    n_soft = 0
    for r in range(m):
        if soft[row_level[r]]:
            n_soft += 1
    size = n + kept + n_soft
    A = np.zeros((m, size))
    start = np.empty(size)
    lower = np.empty(size)
    upper = np.empty(size)
    reference = np.empty(size)
    for j in range(n):
        start[j] = dq0[j] / metric[j]
        lower[j] = box[0, j] / metric[j]
        upper[j] = box[1, j] / metric[j]
        reference[j] = metric[j] * box[2, j]
    for k in range(kept):
        start[n + k] = sigma[k]
        lower[n + k] = sigma[k] if fixed[k] else 0.0
        upper[n + k] = sigma[k]
        reference[n + k] = sigma[k]
    extra = n + kept
    for r in range(m):
        for j in range(n):
            A[r, j] = J[r, j] * metric[j]
        A[r, n + row_level[r]] = -rates[r] / c
        if soft[row_level[r]]:  # epsilon = w r: the residual, free, at a cost |epsilon|^2 / 2
            A[r, extra] = -1.0 / w
            start[extra] = w * residual[r]
            lower[extra] = -math.inf
            upper[extra] = math.inf
            reference[extra] = 0.0
            extra += 1
    z = _least_motion(A, start, lower, upper, reference, limit, tolerance, rank_ratio)
    length = 1.0
    for i in range(J_c.shape[0]):
        achieved = 0.0
        slope = 0.0
        for j in range(n):
            achieved += J_c[i, j] * dq0[j]
            slope += J_c[i, j] * (z[j] * metric[j] - dq0[j])
        # A row SNS met stays met; a row it could not meet (a scaled collision level) may
        # give up its push, but its pair may not approach any faster.
        floor = rates_c[i] if achieved >= rates_c[i] - row_tolerance else min(rates_c[i], 0.0)
        gap = achieved - min(floor, achieved)
        if gap + slope < -row_tolerance:  # this row would end below its floor
            length = min(length, max(gap + row_tolerance, 0.0) / -slope)
    dq = np.empty(n)
    for j in range(n):
        value = (start[j] + length * (z[j] - start[j])) * metric[j]
        value = value if value > box[0, j] else box[0, j]
        dq[j] = value if value < box[1, j] else box[1, j]
    for k in range(kept):
        scales[k] = (start[n + k] + length * (z[n + k] - start[n + k])) / c
    return dq


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loop (or load it from numba's cache) once per process."""
    jacobi_kernel.compile_jacobi()
    return jit_in_place(globals(), ("_least_motion", "_trade"), _COMPILED)


def least_motion_kernel() -> Callable[..., FloatArray]:
    """The compiled :func:`_least_motion` (compiled, or loaded from numba's cache, on first call)."""
    return _compile()["_least_motion"]


def trade_kernel() -> Callable[..., FloatArray]:
    """The compiled :func:`_trade`."""
    return _compile()["_trade"]
