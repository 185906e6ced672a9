r"""Compiled SNS (Flacco et al., the basic SNS with task scaling, thesis section 3.2.3).

Three loops, compiled with numba on first use and cached on disk next to this file (when the
folder is writable): for the handful of joints of a mobile manipulator, array calls from Python
cost more in interpreter overhead than the arithmetic they do. They share one file because
numba's disk cache of a function is invalidated only by edits to the file that defines it, and
the stack loop calls the two level loops. Everything here works on checked inputs.

*One level on the normal equations* (:func:`_level`): the common case where the stack
``M = [E; J]`` of the higher levels and this task keeps full row rank on the free joints. Then
``x_F = z_F + M_F^T (M_F M_F^T)^-1 (target - M z)`` holds exactly, and each iteration costs one
Gram matrix and one Cholesky factorization of at most a few rows.

*One level by SVD* (:func:`_svd_level`): the general case, run when the normal equations give
up because the stack lost row rank on the free joints (a conflict between this task and a
higher level). Each iteration solves, for the current saturation set ``S`` and free joints ``F``,

.. math::
    x_0 = E_F^+ (f - E_S x_S), \quad P = I - E_F^+ E_F, \quad \tilde J = J_F P,

    x_F(s) = s \, \tilde J^+ dx + x_0 + \tilde J^+ (-J_S x_S - J_F x_0)
             + (P - \tilde J^+ \tilde J) z_F,

so the higher rows hold exactly wherever they are consistent and this task is met in the
least-squares sense inside them, then saturates the most critical joint (or keeps the best
scale met on the way). Pseudo-inverses drop singular values below ``rcond * scale``.

*The prioritized stack* (:func:`_stack`): the levels one after the other, each keeping the
rows of the levels above at the values they achieved (see :func:`carote.redundancy.sns_stack`).

Beside them, the smallest singular value of a task Jacobian by the same Jacobi rotations
(:func:`_smallest_singular_value`), from which a controller sizes its adaptive damping.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from carote import jacobi_kernel
from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = [
    "PATH_COMPILED",
    "PATH_SVD",
    "PATH_WITHOUT_REFERENCE",
    "STATUS_FALLBACK",
    "STATUS_NO_SCALE",
    "STATUS_OK",
    "smallest_singular_value_kernel",
    "sns_level_kernel",
    "sns_stack_kernel",
    "sns_svd_level_kernel",
]

#: The level was solved.
STATUS_OK = 0
#: The stack is (numerically) rank deficient or the answer is inaccurate: use the SVD loop.
STATUS_FALLBACK = 1
#: No saturation set admits any scale of the task: keep the higher levels' solution.
STATUS_NO_SCALE = 2
#: How the stack solved a level: on the normal equations ...
PATH_COMPILED = 0
#: ... by SVD (the stack was rank deficient) ...
PATH_SVD = 1
#: ... or on the normal equations again without the null-space reference, which alone had
#: left the task no positive scale.
PATH_WITHOUT_REFERENCE = 2


def _level(
    M: FloatArray,
    task_rows: int,
    dx: FloatArray,
    f: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    saturated: Any,
    values: FloatArray,
    dq_null: FloatArray,
    pivot_ratio: float,
    tolerance: float,
    damping2: float,
) -> tuple[int, FloatArray, float, Any, int]:
    """``(status, dq, scale, saturated, iterations)`` of one SNS level.

    ``M`` is ``(rows, n)`` with the ``task_rows`` rows of the task last; ``f`` holds the values
    the higher levels' rows must keep. Saturated joints stay at ``values``; free joints follow
    ``dq_null`` in the freedom left. ``damping2 = mu^2 > 0`` damps the task rows (DLS, eq.
    2.21): the free joints then minimize ``|J x - s dx|^2 + mu^2 |x - z|^2`` subject to the
    higher rows, which stay exact. That is ``mu^2`` added to the task block of ``M_F M_F^T``.
    """
    rows, n = M.shape
    higher = rows - task_rows
    free = ~saturated
    z = np.where(saturated, values, dq_null)
    gram = np.empty((rows, rows))
    chol = np.zeros((rows, rows))
    y0 = np.empty(rows)
    y1 = np.empty(rows)
    a = np.zeros(n)
    b = np.zeros(n)
    best_a = np.zeros(n)
    best_b = np.zeros(n)
    best_free = free.copy()
    best_scale = -1.0
    found = False
    iterations = 0
    for iteration in range(1, n + 2):
        iterations = iteration
        if np.count_nonzero(free) < rows:
            if iteration == 1:
                return STATUS_FALLBACK, a, 0.0, saturated, iterations
            break  # fewer free joints than rows: rank(M W) dropped
        for i in range(rows):
            for j in range(i + 1):
                acc = 0.0
                for k in range(n):
                    if free[k]:
                        acc += M[i, k] * M[j, k]
                gram[i, j] = acc
            if i >= higher:
                gram[i, i] += damping2
        # Cholesky factor of M_F M_F^T (lower triangle), with the pivot-ratio rank test.
        singular = False
        largest, smallest = 0.0, math.inf
        for j in range(rows):
            d = gram[j, j]
            for k in range(j):
                d -= chol[j, k] * chol[j, k]
            if d <= 0.0:
                singular = True
                break
            pivot = math.sqrt(d)
            chol[j, j] = pivot
            largest, smallest = max(largest, pivot), min(smallest, pivot)
            for i in range(j + 1, rows):
                s = gram[i, j]
                for k in range(j):
                    s -= chol[i, k] * chol[j, k]
                chol[i, j] = s / pivot
        if singular or smallest < pivot_ratio * largest:
            if iteration == 1:
                return STATUS_FALLBACK, a, 0.0, saturated, iterations
            break  # the saturations took the task's rank
        # Right-hand sides: the task direction (0 on the higher rows, dx on the task rows) and
        # the offset f - M z that keeps the higher rows and starts from z.
        for i in range(rows):
            acc = 0.0
            for k in range(n):
                acc += M[i, k] * z[k]
            y1[i] = (f[i] if i < higher else 0.0) - acc
            y0[i] = dx[i - higher] if i >= higher else 0.0
        for y in (y0, y1):  # L L^T y = rhs, in place
            for i in range(rows):
                s = y[i]
                for k in range(i):
                    s -= chol[i, k] * y[k]
                y[i] = s / chol[i, i]
            for i in range(rows - 1, -1, -1):
                s = y[i]
                for k in range(i + 1, rows):
                    s -= chol[k, i] * y[k]
                y[i] = s / chol[i, i]
        for k in range(n):
            if free[k]:
                t0, t1 = 0.0, 0.0
                for i in range(rows):
                    t0 += M[i, k] * y0[i]
                    t1 += M[i, k] * y1[i]
                a[k], b[k] = t0, z[k] + t1
            else:
                a[k], b[k] = 0.0, z[k]
        # Worst violation at s = 1, and the largest s in [0, 1] keeping a s + b in the box.
        worst, worst_violation, worst_side = -1, tolerance, 0.0
        s_high, s_low, critical, feasible = 1.0, 0.0, -1, True
        for k in range(n):
            if not free[k]:
                continue
            value = a[k] + b[k]
            if value - upper[k] > worst_violation:
                worst, worst_violation, worst_side = k, value - upper[k], upper[k]
            elif lower[k] - value > worst_violation:
                worst, worst_violation, worst_side = k, lower[k] - value, lower[k]
            if a[k] > 1e-15:
                up, down = (upper[k] - b[k]) / a[k], (lower[k] - b[k]) / a[k]
            elif a[k] < -1e-15:
                up, down = (lower[k] - b[k]) / a[k], (upper[k] - b[k]) / a[k]
            else:
                if b[k] < lower[k] - tolerance or b[k] > upper[k] + tolerance:
                    feasible = False
                continue
            if up < s_high:
                s_high, critical = up, k
            if down > s_low:
                s_low = down
        if worst < 0:  # the whole task fits
            best_scale, found = 1.0, True
            best_a[:], best_b[:], best_free[:] = a, b, free
            break
        feasible = feasible and s_high >= 0.0 and s_high >= s_low - 1e-12
        if feasible and (not found or s_high > best_scale):
            best_scale, found = s_high, True
            best_a[:], best_b[:], best_free[:] = a, b, free
        if not feasible or critical < 0:
            critical, side = worst, worst_side
        else:
            side = upper[critical] if a[critical] > 0.0 else lower[critical]
        free[critical] = False
        z[critical] = side
    if not found:
        return STATUS_NO_SCALE, a, 0.0, saturated, iterations
    dq = best_a * best_scale + best_b
    # The normal equations square the condition number: accept only an accurate answer.
    largest_target, largest_error = 0.0, 0.0
    checked_rows = higher if damping2 > 0.0 else rows  # damped task rows are not met exactly
    for i in range(checked_rows):
        target = f[i] if i < higher else best_scale * dx[i - higher]
        acc = 0.0
        for k in range(n):
            acc += M[i, k] * dq[k]
        largest_target = max(largest_target, abs(target))
        largest_error = max(largest_error, abs(acc - target))
    if largest_error > 1e-9 * (1.0 + largest_target):
        return STATUS_FALLBACK, dq, 0.0, saturated, iterations
    return STATUS_OK, dq, best_scale, ~best_free, iterations


# --------------------------------------------------------------------------------------------------
# One level by SVD


def _pinv_rank(A: FloatArray, threshold: float) -> tuple[FloatArray, int]:
    """Pseudo-inverse and rank of ``A``; singular values ``<= threshold`` are dropped.

    By one-sided Jacobi (:func:`_jacobi_columns`) on whichever of ``A`` and ``A^T`` has fewer
    columns: ``B V = W`` with orthogonal columns ``w_k = sigma_k u_k``, so
    ``B^+ = sum_k v_k w_k^T / sigma_k^2`` over the kept ``sigma_k = |w_k|``. For the few rows
    and columns of a level this costs less than LAPACK's general SVD, and Jacobi is accurate
    to the last digits even for the small singular values that decide the rank.
    """
    m, n = A.shape
    if m == 0 or n == 0:
        return np.zeros((n, m)), 0
    wide = m < n
    B = np.ascontiguousarray(A.T) if wide else A.copy()
    W, V = _jacobi_columns(B)
    p, q = W.shape
    pinv_B = np.zeros((q, p))  # B^+
    rank = 0
    for k in range(q):
        norm2 = 0.0
        for i in range(p):
            norm2 += W[i, k] * W[i, k]
        if math.sqrt(norm2) > threshold:
            rank += 1
            for r in range(q):
                factor = V[r, k] / norm2
                for c in range(p):
                    pinv_B[r, c] += factor * W[c, k]
    return (np.ascontiguousarray(pinv_B.T) if wide else pinv_B), rank


def _jacobi_columns(W: FloatArray) -> tuple[FloatArray, FloatArray]:
    """One-sided Jacobi (Hestenes): rotate the columns of ``W`` (in place) until orthogonal.

    Returns ``(W V, V)`` with ``V`` orthogonal: the columns of ``W V`` are the singular
    vectors ``u_k`` scaled by the singular values ``sigma_k``, those of ``V`` the ``v_k``.
    """
    V = np.eye(W.shape[1])
    jacobi_kernel.orthogonal_columns(W, V)
    return W, V


def _smallest_singular_value(A: FloatArray) -> float:
    """``sigma_min`` of a wide (or square) ``A`` ``(m, n)``, ``m <= n``, by one-sided Jacobi.

    The columns of ``A^T V`` are ``sigma_k u_k`` (:func:`_jacobi_columns`): the smallest
    column norm is the smallest of the ``m`` singular values, accurate to the last digits.
    """
    W, _ = _jacobi_columns(np.ascontiguousarray(A.T))
    p, q = W.shape
    smallest = math.inf
    for k in range(q):
        norm2 = 0.0
        for i in range(p):
            norm2 += W[i, k] * W[i, k]
        smallest = min(smallest, norm2)
    return math.sqrt(smallest) if q else 0.0


def _matmul(A: FloatArray, B: FloatArray) -> FloatArray:
    """``A @ B`` for small matrices (any of whose sizes may be zero)."""
    m, k = A.shape
    n = B.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for p in range(k):
            factor = A[i, p]
            for j in range(n):
                out[i, j] += factor * B[p, j]
    return out


def _matvec(A: FloatArray, x: FloatArray) -> FloatArray:
    """``A @ x`` for a small matrix (any of whose sizes may be zero)."""
    m, k = A.shape
    out = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for p in range(k):
            acc += A[i, p] * x[p]
        out[i] = acc
    return out


def _norm(x: FloatArray) -> float:
    """Euclidean norm (0 for an empty vector)."""
    acc = 0.0
    for value in x:
        acc += value * value
    return float(np.sqrt(acc))


def _columns(A: FloatArray, index: Any) -> FloatArray:
    """``A[:, index]`` as a C-contiguous copy."""
    out = np.empty((A.shape[0], index.size))
    for j in range(index.size):
        out[:, j] = A[:, index[j]]
    return out


def _affine(
    J: FloatArray,
    dx: FloatArray,
    E: FloatArray,
    f: FloatArray,
    saturated: Any,
    values: FloatArray,
    dq_null: FloatArray,
    threshold: float,
) -> tuple[FloatArray, FloatArray, int, bool]:
    """``(a, b, rank, consistent)`` of the candidate ``dq(s) = a s + b`` for one saturation set."""
    n = J.shape[1]
    free_index = np.flatnonzero(~saturated)
    fixed_index = np.flatnonzero(saturated)
    x_S = values[fixed_index]
    d_F = dq_null[free_index]
    a = np.zeros(n)
    b = np.where(saturated, values, 0.0)
    E_F, J_F = _columns(E, free_index), _columns(J, free_index)
    target_E = f - _matvec(_columns(E, fixed_index), x_S)
    E_pinv, _ = _pinv_rank(E_F, threshold)
    x0 = _matvec(E_pinv, target_E)
    consistent = _norm(_matvec(E_F, x0) - target_E) <= 1e-9 * (1.0 + _norm(f))
    P = np.eye(free_index.size) - _matmul(E_pinv, E_F)
    J_tilde = _matmul(J_F, P)
    J_pinv, rank = _pinv_rank(J_tilde, threshold)
    x_part = x0 + _matvec(J_pinv, -_matvec(_columns(J, fixed_index), x_S) - _matvec(J_F, x0))
    P_rest = P - _matmul(J_pinv, J_tilde)
    a_F = _matvec(J_pinv, dx)
    b_F = x_part + _matvec(P_rest, d_F)
    for k in range(free_index.size):
        a[free_index[k]] = a_F[k]
        b[free_index[k]] = b_F[k]
    return a, b, rank, consistent


def _scaling(
    a: FloatArray,
    b: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    free: Any,
    tolerance: float,
) -> tuple[float, int]:
    """Largest ``s`` in ``[0, 1]`` keeping ``a s + b`` in bounds, and the joint that limits it.

    Returns ``(-1, j)`` when no ``s`` in ``[0, 1]`` is feasible (``j`` the joint whose bound is
    the tightest, ``-1`` when a still joint is already out of bounds).
    """
    n = a.size
    high_min, critical = np.inf, 0
    low_max = -np.inf
    for k in range(n):
        if not free[k]:
            continue
        if abs(a[k]) > 1e-15:
            to_upper = (upper[k] - b[k]) / a[k]
            to_lower = (lower[k] - b[k]) / a[k]
            high = to_upper if a[k] > 0.0 else to_lower
            low = to_lower if a[k] > 0.0 else to_upper
            if high < high_min:
                high_min, critical = high, k
            low_max = max(low_max, low)
        elif b[k] < lower[k] - tolerance or b[k] > upper[k] + tolerance:
            return -1.0, -1
    s_high = min(high_min, 1.0)
    s_low = max(low_max, 0.0)
    if s_high < s_low - 1e-12 or s_high < 0.0:
        return -1.0, critical
    return max(s_high, 0.0), critical if high_min < 1.0 else -1


def _svd_level(
    J: FloatArray,
    dx: FloatArray,
    E: FloatArray,
    f: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    saturated_in: Any,
    values_in: FloatArray,
    dq_null: FloatArray,
    rcond: float,
    tolerance: float,
) -> tuple[int, FloatArray, float, Any, FloatArray, int]:
    """``(status, dq, scale, saturated, values, iterations)`` of one SNS level by SVD.

    The general loop (section docstring above); ``STATUS_NO_SCALE``: the caller keeps the
    higher levels' solution and saturation set.
    """
    n = J.shape[1]
    scale = max(np.abs(J).max(), np.abs(E).max() if E.size else 0.0, 1e-300)
    threshold = rcond * scale
    saturated, values = saturated_in.copy(), values_in.copy()
    required = -1
    found = False
    best_s = 0.0
    best_a, best_b = np.zeros(n), np.zeros(n)
    best_saturated, best_values = saturated.copy(), values.copy()
    iterations = 0
    for iteration in range(1, n + 2):
        iterations = iteration
        if required >= 0 and np.count_nonzero(~saturated) < required:
            break  # fewer free joints than the task's rank: rank(J W) dropped
        a, b, rank, consistent = _affine(J, dx, E, f, saturated, values, dq_null, threshold)
        if required < 0:
            required = rank
            if required == 0:
                break  # nothing of this task is reachable in the freedom the higher levels left
        if not consistent or rank < required:
            break
        dq = a + b
        violation = np.maximum(dq - upper, lower - dq)
        if violation.max() <= tolerance:
            return STATUS_OK, dq, 1.0, saturated, values, iterations
        free = ~saturated
        s, critical = _scaling(a, b, lower, upper, free, tolerance)
        if s >= 0.0 and (not found or s > best_s):
            found, best_s = True, s
            best_a[:], best_b[:] = a, b
            best_saturated[:], best_values[:] = saturated, values
        if s < 0.0 or critical < 0 or violation[critical] <= tolerance:
            critical, worst = 0, -np.inf
            for k in range(n):
                if free[k] and violation[k] > worst:
                    critical, worst = k, violation[k]
        saturated[critical] = True
        values[critical] = upper[critical] if dq[critical] > upper[critical] else lower[critical]
        if saturated.all():
            break
    if not found:
        return STATUS_NO_SCALE, np.zeros(n), 0.0, saturated_in, values_in, iterations
    return STATUS_OK, best_a * best_s + best_b, best_s, best_saturated, best_values, iterations


# --------------------------------------------------------------------------------------------------
# The prioritized stack


def _stack(
    J: FloatArray,
    dx: FloatArray,
    rows: Any,
    lower: FloatArray,
    upper: FloatArray,
    dq_null: FloatArray,
    damping: FloatArray,
    rcond: float,
    pivot_ratio: float,
    tolerance: float,
    out: FloatArray,
) -> int:
    """The prioritized SNS stack: fills ``out`` and returns the total number of iterations.

    ``out`` ``(2 n + 2 levels,)`` receives ``(dq, scales, paths, saturated)``: the joint
    velocity, each level's scale, how each level was solved (``PATH_*``) and the joints held
    at a bound (1.0) or free (0.0). One output array, because every array a compiled function
    returns to Python costs as much as a few of its arithmetic loops.

    ``J`` ``(total, n)`` and ``dx`` ``(total,)`` hold every level's rows, highest priority
    first, ``rows[k]`` of them for level ``k``, damped by ``damping[k]`` (DLS). Each level runs
    on the normal equations, by SVD when those give up; when following ``dq_null`` leaves a
    level no positive scale (the reference alone presses on the box), it is solved again
    without the reference: a secondary motion must never freeze the task it serves. The SVD
    level, which runs only on a conflict the reference cannot cause, is undamped and not
    retried. ``dq`` is clipped into the box (against rounding).
    """
    total, n = J.shape
    levels = rows.size
    achieved = np.zeros(total)  # J_j dq after level j: what the lower levels keep
    saturated = np.zeros(n, dtype=np.bool_)
    values = np.zeros(n)
    dq = np.zeros(n)
    no_reference = np.zeros(n)
    scales = np.zeros(levels)
    paths = np.zeros(levels, dtype=np.int64)
    has_reference = False
    for k in range(n):
        if dq_null[k] != 0.0:
            has_reference = True
    iterations = 0
    start = 0
    for index in range(levels):
        count = rows[index]
        end = start + count
        task_dx = dx[start:end]
        higher = achieved[:start]
        mu2 = damping[index] * damping[index]
        status, new_dq, scale, mask, steps = _level(
            J[:end],
            count,
            task_dx,
            higher,
            lower,
            upper,
            saturated,
            values,
            dq_null,
            pivot_ratio,
            tolerance,
            mu2,
        )
        path = PATH_COMPILED
        if status == STATUS_FALLBACK:
            status, new_dq, scale, mask, new_values, steps = _svd_level(
                J[start:end],
                task_dx,
                J[:start],
                higher,
                lower,
                upper,
                saturated,
                values,
                dq_null,
                rcond,
                tolerance,
            )
            path = PATH_SVD
            if status == STATUS_NO_SCALE:
                new_dq, scale, mask, new_values = dq, 0.0, saturated, values
        else:
            if status == STATUS_NO_SCALE:
                new_dq, scale, mask = dq, 0.0, saturated
                new_values = values
            else:
                new_values = np.where(mask, new_dq, 0.0)
            if scale <= 0.0 and has_reference:
                status_2, dq_2, scale_2, mask_2, steps_2 = _level(
                    J[:end],
                    count,
                    task_dx,
                    higher,
                    lower,
                    upper,
                    saturated,
                    values,
                    no_reference,
                    pivot_ratio,
                    tolerance,
                    mu2,
                )
                if status_2 == STATUS_OK and scale_2 > 0.0:
                    new_dq, scale, mask, steps = dq_2, scale_2, mask_2, steps_2
                    new_values = np.where(mask_2, dq_2, 0.0)
                    path = PATH_WITHOUT_REFERENCE
        dq, saturated, values = new_dq, mask, new_values
        scales[index] = scale
        paths[index] = path
        iterations += steps
        if index + 1 < levels:  # what the next levels keep: through BLAS, as numpy does it
            achieved[start:end] = np.dot(np.ascontiguousarray(J[start:end]), dq)
        start = end
    out[:n] = np.minimum(np.maximum(dq, lower), upper)
    out[n : n + levels] = scales
    out[n + levels : n + 2 * levels] = paths
    for k in range(n):
        out[n + 2 * levels + k] = 1.0 if saturated[k] else 0.0
    return iterations


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loops (or load them from numba's cache) once per process."""
    # Each function is compiled and bound in place of its Python version, so the ones
    # compiled after it call it as a compiled function (the Jacobi rotations first).
    jacobi_kernel.compile_jacobi()
    return jit_in_place(
        globals(),
        (
            "_matmul",
            "_matvec",
            "_norm",
            "_columns",
            "_jacobi_columns",
            "_smallest_singular_value",
            "_pinv_rank",
            "_affine",
            "_scaling",
            "_level",
            "_svd_level",
            "_stack",
        ),
        _COMPILED,
    )


def sns_level_kernel() -> Callable[..., tuple[int, FloatArray, float, Any, int]]:
    """The compiled :func:`_level` (compiled, or loaded from numba's cache, on first call)."""
    return _compile()["_level"]


def sns_svd_level_kernel() -> Callable[..., tuple[int, FloatArray, float, Any, FloatArray, int]]:
    """The compiled :func:`_svd_level`."""
    return _compile()["_svd_level"]


def sns_stack_kernel() -> Callable[..., int]:
    """The compiled :func:`_stack`."""
    return _compile()["_stack"]


def smallest_singular_value_kernel() -> Callable[[FloatArray], float]:
    """The compiled :func:`_smallest_singular_value`."""
    return _compile()["_smallest_singular_value"]
