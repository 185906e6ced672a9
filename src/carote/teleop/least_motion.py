r"""The point nearest a reference on an affine set within a box, from a feasible start.

.. math:: \min_z \tfrac12 \lVert z - z_{ref} \rVert^2 \quad \text{s.t.} \quad A z = A z_0,
   \quad l \le z \le u

is a strictly convex QP. :func:`least_motion_reference` (NumPy) and :func:`least_motion` (its
compiled twin, :mod:`carote.teleop._least_motion_kernel`, the one the controller runs) solve it
by a primal active set started at the feasible point ``z_0``: each step is the residual
``z_ref - z`` projected on the null space of the free columns of ``A`` (so no small singular
value amplifies anything), shortened at the first bound it meets; on a stationary point the
bound whose multiplier has the wrong sign is released. Every iterate is feasible and no farther
from the reference than the one before, so a run cut short by the iteration cap still returns a
valid command.

:meth:`carote.teleop.stack_solver.StackSolver.trade_scale` uses it with ``z`` the command in the
metric of the command weights, extended by one variable per scaled level (its scale) and per
least-squares level (its residual): issue 13's chatter under task scaling (docs/orbit_battery.md).
"""

from __future__ import annotations

import numpy as np

from carote.redundancy.inverses import svd
from carote.teleop._least_motion_kernel import least_motion_kernel
from carote.validation import FloatArray

__all__ = ["QP_RANK_RATIO", "QP_TOLERANCE", "least_motion", "least_motion_reference"]

#: Singular values of the free columns below this fraction of the largest count as zero.
QP_RANK_RATIO = 1e-9
#: A step or a multiplier smaller than this [same unit as y] counts as zero.
QP_TOLERANCE = 1e-10


def least_motion(
    A: FloatArray,
    start: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    reference: FloatArray,
    max_iterations: int | None = None,
) -> FloatArray:
    """The point closest to ``reference`` with ``A y = A start`` within ``[lower, upper]``, compiled.

    :func:`least_motion_reference` as one numba loop (:mod:`carote.teleop._least_motion_kernel`):
    the same working sets, the same tolerances, the same result to rounding.

    Args:
        A: The equality rows ``(m, n)`` (kept at their values at ``start``).
        start: A feasible point ``(n,)`` (the SNS solution, extended).
        lower: Lower bounds ``(n,)``.
        upper: Upper bounds ``(n,)``.
        reference: The point to come closest to ``(n,)``.
        max_iterations: Cap on active-set iterations (default ``4 n + 8``).

    Returns:
        The solution ``(n,)``, feasible and at most as far from ``reference`` as ``start``.
    """
    n = start.size
    limit = 4 * n + 8 if max_iterations is None else max_iterations
    kernel = least_motion_kernel()
    return kernel(
        np.ascontiguousarray(A, dtype=np.float64),
        np.ascontiguousarray(start, dtype=np.float64),
        np.ascontiguousarray(lower, dtype=np.float64),
        np.ascontiguousarray(upper, dtype=np.float64),
        np.ascontiguousarray(reference, dtype=np.float64),
        limit,
        QP_TOLERANCE,
        QP_RANK_RATIO,
    )


def least_motion_reference(
    A: FloatArray,
    start: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    reference: FloatArray,
    max_iterations: int | None = None,
) -> FloatArray:
    """The point closest to ``reference`` with ``A y = A start`` within ``[lower, upper]``, NumPy.

    The reference the compiled :func:`least_motion` is tested against. On checked inputs
    from a control loop: ``A`` ``(m, n)`` finite, ``start`` ``(n,)`` within the box,
    ``reference`` ``(n,)`` finite; bounds may be infinite.

    Args:
        A: The equality rows ``(m, n)`` (kept at their values at ``start``).
        start: A feasible point ``(n,)`` (the SNS solution, extended).
        lower: Lower bounds ``(n,)``.
        upper: Upper bounds ``(n,)``.
        reference: The point to come closest to ``(n,)``.
        max_iterations: Cap on active-set iterations (default ``4 n + 8``).

    Returns:
        The solution ``(n,)``, feasible and at most as far from ``reference`` as ``start``.
    """
    n = start.size
    y = np.minimum(np.maximum(start, lower), upper)
    at_upper = y >= upper - QP_TOLERANCE
    at_lower = (y <= lower + QP_TOLERANCE) & ~at_upper
    pinned = upper - lower <= QP_TOLERANCE
    limit = 4 * n + 8 if max_iterations is None else max_iterations
    for _ in range(limit):
        active = at_upper | at_lower
        free = ~active
        if not free.any():
            break
        A_F = A[:, free]
        residual = reference[free] - y[free]
        # The step is the residual projected on the null space of the free columns: the
        # equalities stay met, and no small singular value amplifies anything.
        step = residual
        if A.shape[0]:
            U, sigma, Vt = svd(np.ascontiguousarray(A_F))
            rank = int(np.count_nonzero(sigma > QP_RANK_RATIO * sigma[0]))
            V_r = Vt[:rank]
            step = residual - V_r.T @ (V_r @ residual)
        if np.abs(step).max(initial=0.0) <= QP_TOLERANCE:
            if not active.any():
                break  # the unconstrained optimum
            # Stationary on the working set: release the bound whose multiplier has the wrong
            # sign, the one that most wants to move back inside.
            gradient = y - reference
            rows = A.T[active]
            # (y - ref)_F = A_F^T lambda on the free columns; least squares when rank deficient.
            pull = -gradient[active]
            if A.shape[0]:
                # lambda = U_r diag(1 / sigma_r) V_r (y - ref)_F, from the same SVD.
                multipliers = U[:, :rank] @ ((V_r @ gradient[free]) / sigma[:rank])
                pull += rows @ multipliers
            wrong = np.where(at_upper[active], -pull, pull)
            wrong[pinned[active]] = -np.inf  # a joint held at zero (locked) never moves
            worst = int(np.argmax(wrong))
            if wrong[worst] <= QP_TOLERANCE:
                break
            index = int(np.flatnonzero(active)[worst])
            at_upper[index] = at_lower[index] = False
            continue
        y_free = y[free]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(
                step > 0.0,
                (upper[free] - y_free) / step,
                np.where(step < 0.0, (lower[free] - y_free) / step, np.inf),
            )
        blocking = int(np.argmin(ratios))
        length = min(1.0, max(float(ratios[blocking]), 0.0))
        y[free] = y_free + length * step
        if length < 1.0:
            index = int(np.flatnonzero(free)[blocking])
            if step[blocking] > 0.0:
                at_upper[index] = True
            else:
                at_lower[index] = True
    return np.minimum(np.maximum(y, lower), upper)
