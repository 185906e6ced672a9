r"""The least motion that achieves what an SNS solution achieves: no idle full-speed self-motion.

The prioritized SNS (:func:`carote.redundancy.sns_stack`) is greedy: when a level cannot be met
in the box, it holds the most violating joint at a bound, solves again with the others, and keeps
the saturation set of the largest scale it met on the way. When that scale is near zero (a joint
braking at its position limit leaves the level almost no room), the joints it saturated stay at
their full-speed bounds while the free joints cancel their effect on the tasks: a motion of up
to the velocity limits that achieves nothing. Which bound is held follows the sign of the
unscaled solution of an almost singular system, which flips from period to period: issue 13's
battery showed ``arm_joint_3/4`` switching between ``+-1.571`` rad/s (and the base between
``+-0.2`` m/s) at 12.5 Hz while the orbit task moved at a scale of 0.002-0.02.

:func:`least_motion` keeps what every level achieved, ``A y = A y_0``, and the box, and takes
the point closest to the null-space reference,

.. math:: \min_y \tfrac12 \lVert y - y_{ref} \rVert^2 \quad \text{s.t.} \quad A y = A y_0,
   \quad l \le y \le u,

a strictly convex QP solved by a primal active set from the feasible SNS solution ``y_0``: each
iterate is feasible and no worse than the one before, so a run cut short by the iteration cap
still returns a valid, feasible command. Where the levels are met without saturation the SNS
solution is already this point (the prioritized least-norm solution, eq. 2.19).
"""

from __future__ import annotations

import numpy as np

from carote.redundancy.inverses import svd
from carote.validation import FloatArray

__all__ = ["least_motion"]

#: Singular values of the free columns below this fraction of the largest count as zero.
_RANK_RATIO = 1e-9
#: A step or a multiplier smaller than this [same unit as y] counts as zero.
_TOLERANCE = 1e-10


def least_motion(
    A: FloatArray,
    start: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    reference: FloatArray,
    max_iterations: int | None = None,
) -> FloatArray:
    """The point closest to ``reference`` with ``A y = A start`` within ``[lower, upper]``.

    On checked inputs from a control loop: ``A`` ``(m, n)`` finite, ``start`` ``(n,)`` within
    the box (the SNS solution), ``reference`` ``(n,)`` finite.

    Args:
        A: Rows of every solved level ``(m, n)`` (kept at their achieved values).
        start: A feasible point ``(n,)``: the SNS solution.
        lower: Lower bounds ``(n,)``.
        upper: Upper bounds ``(n,)``.
        reference: The velocity to stay closest to ``(n,)`` (the null-space reference).
        max_iterations: Cap on active-set iterations (default ``4 n + 8``).

    Returns:
        The solution ``(n,)``, feasible and at most as far from ``reference`` as ``start``.
    """
    n = start.size
    y = np.minimum(np.maximum(start, lower), upper)
    at_upper = y >= upper - _TOLERANCE
    at_lower = (y <= lower + _TOLERANCE) & ~at_upper
    pinned = upper - lower <= _TOLERANCE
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
            rank = int(np.count_nonzero(sigma > _RANK_RATIO * sigma[0]))
            V_r = Vt[:rank]
            step = residual - V_r.T @ (V_r @ residual)
        if np.abs(step).max(initial=0.0) <= _TOLERANCE:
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
            if wrong[worst] <= _TOLERANCE:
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
