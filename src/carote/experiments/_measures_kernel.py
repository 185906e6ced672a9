r"""Compiled loops of :class:`carote.experiments.orbit_measures.LimitMonitor`.

The monitor checks every physics step of every control period; for a period's handful of
steps the two dozen NumPy calls of the excesses and their tallies cost more than the rest of
the monitor, so they run as two compiled functions. Element-wise only and in NumPy's order
(``np.maximum(a, b)`` propagates NaN, ``argmax`` takes the first of equal maxima): the same
numbers. Compiled with numba on first use and cached on disk next to this file (numba keys the
cache on this file: an edit here recompiles it); works on checked inputs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["measures_kernels"]


def _excesses(
    q: FloatArray,
    dq: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    limit: FloatArray,
    n_a: int,
    base_bound: float,
    position_excess: FloatArray,
    velocity_excess: FloatArray,
    solve: Any,
) -> None:
    """Position and arm velocity excesses of each step; which steps need the base's solve.

    Args:
        q: Configurations ``(K, n)``.
        dq: Rates ``(K, n)``.
        lower: Position lower limits ``(n,)``.
        upper: Position upper limits ``(n,)``.
        limit: Velocity limits ``(n_u,)``.
        n_a: Number of arm joints (their commands are their rates).
        base_bound: Norm of the base rates below which no base command can exceed its limit
            (``inf``: every finite step is solved).
        position_excess: Output ``(K, n)``: ``max(lo - q, q - hi, 0)``, ``inf`` where ``q`` is NaN.
        velocity_excess: Output ``(K, n_u)``: ``max(|dq_a| - v, 0)`` on the arm, 0 on the base,
            ``inf`` on a step with a non-finite entry.
        solve: Output ``(K,)``: the finite steps whose base commands are to be solved.
    """
    steps, n = q.shape
    n_u = velocity_excess.shape[1]
    for k in range(steps):
        finite = True
        for i in range(n):
            value = q[k, i]
            if math.isnan(value):
                position_excess[k, i] = math.inf
            else:
                below, above = lower[i] - value, value - upper[i]
                worst = below if below > above else above
                position_excess[k, i] = worst if worst > 0.0 else 0.0
            if not (math.isfinite(value) and math.isfinite(dq[k, i])):
                finite = False
        norm = 0.0
        for i in range(n_a, n):
            norm += dq[k, i] * dq[k, i]
        for j in range(n_u):
            if not finite:
                velocity_excess[k, j] = math.inf
            elif j < n_a:
                excess = abs(dq[k, j]) - limit[j]
                velocity_excess[k, j] = excess if excess > 0.0 else 0.0
            else:
                velocity_excess[k, j] = 0.0
        # sqrt of the sum of squares is within a few ulps of np.linalg.norm; the bound has a
        # relative margin of 1e-9.
        solve[k] = finite and n > n_a and math.sqrt(norm) >= base_bound


def _tally(excess: FloatArray, tolerance: float) -> tuple[int, float, int]:
    """``(steps with an excess over tolerance, the largest excess, its column)``.

    The column is that of the first largest entry in C order (``np.argmax``); ``-1`` when
    ``excess`` is empty.
    """
    steps, columns = excess.shape
    count = 0
    largest = -math.inf
    column = -1
    for k in range(steps):
        over = False
        for j in range(columns):
            value = excess[k, j]
            if value > tolerance:
                over = True
            if value > largest:
                largest, column = value, j
        if over:
            count += 1
    return count, largest, column


_COMPILED: dict[str, Callable[..., Any]] = {}


def measures_kernels() -> dict[str, Callable[..., Any]]:
    """The compiled ``_excesses`` and ``_tally`` (compiled, or loaded, on first call)."""
    return jit_in_place(globals(), ("_excesses", "_tally"), _COMPILED)
