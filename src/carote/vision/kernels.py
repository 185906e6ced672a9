"""Warm the vision package's compiled kernels that the estimator's first call does not reach.

:func:`carote.vision.robust_pair.estimate_pair` compiles its LO-RANSAC kernel on its first
call, and with it the five-point solver without its root polish; the solver's public entry
(with the polish) is another compiled variant, warmed here so that no later caller pays it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from carote.vision._five_point_kernel import MAX_SOLUTIONS, five_point_kernel

__all__ = ["warm_five_point_solver"]


def warm_five_point_solver(x_i: npt.ArrayLike, x_j: npt.ArrayLike) -> None:
    """Run the five-point solver once on the first five of two matched point sets.

    Args:
        x_i: Normalized image points ``(n, 2)``, n >= 5.
        x_j: Their matches ``(n, 2)``.
    """
    first = np.asarray(x_i, dtype=np.float64)
    second = np.asarray(x_j, dtype=np.float64)
    five_point_kernel()(
        np.column_stack([first, np.ones(len(first))]),
        np.column_stack([second, np.ones(len(second))]),
        np.arange(5, dtype=np.int64),
        np.zeros((MAX_SOLUTIONS, 3, 3)),
    )
