r"""Compiled lower bounds on link-obstacle distances, and the link shapes' world poses.

For link ``i``, a primitive placed at ``frame_T_shape = (R_p, t_p)`` in a frame at
``world_T_frame = (R_f, p_f)``, inside the sphere of radius ``r_i`` about its local origin
``c_i = R_f t_p + p_f``, and obstacle ``j`` inside a box of half-extents ``h_j`` rounded by
``r_j`` at ``(R_j, t_j)``:

.. math::
    d(\text{link}_i, \text{obstacle}_j) \ge
    \big\| \max(|R_j^T (c_i - t_j)| - h_j, 0) \big\| - r_j - r_i

(``-inf`` for an unbounded obstacle, a half-space). One compiled loop computes every bound,
the pairs' order by bound and each shape's world pose ``(R_f R_p, c_i)``: at a few links and
obstacles a dozen NumPy calls cost more in interpreter overhead than in arithmetic. Compiled with
numba on first use and cached on disk next to this file (an edit here recompiles it); works on
checked inputs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["lower_bounds_kernel"]


def _lower_bounds(
    frame_poses: FloatArray,
    placements: FloatArray,
    link_radii: FloatArray,
    rotations: FloatArray,
    translations: FloatArray,
    half_extents: FloatArray,
    radii: FloatArray,
    unbounded: Any,
    shape_poses: FloatArray,
    bounds: FloatArray,
) -> Any:
    """Fill ``shape_poses`` ``(m, 3, 4)`` and ``bounds`` ``(m k,)``; return the pairs' order.

    Args:
        frame_poses: ``world_T_frame`` of each link's frame ``(m, 4, 4)``.
        placements: ``frame_T_shape`` of each link ``(m, 4, 4)``.
        link_radii: ``r_i`` ``(m,)`` [m].
        rotations: ``R_j`` ``(k, 3, 3)``.
        translations: ``t_j`` ``(k, 3)`` [m].
        half_extents: ``h_j`` ``(k, 3)`` [m].
        radii: ``r_j`` ``(k,)`` [m].
        unbounded: Whether obstacle ``j`` is unbounded ``(k,)``.
        shape_poses: Output: ``(R_f R_p | c_i)`` per link.
        bounds: Output: the bound of pair ``(i, j)`` at ``i k + j`` [m].

    Returns:
        The flat pair indices sorted by bound (stable: ties keep the (link, obstacle) order).
    """
    m, k = frame_poses.shape[0], rotations.shape[0]
    for i in range(m):
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for s in range(3):
                    acc += frame_poses[i, r, s] * placements[i, s, c]
                shape_poses[i, r, c] = acc
            acc = frame_poses[i, r, 3]
            for s in range(3):
                acc += frame_poses[i, r, s] * placements[i, s, 3]
            shape_poses[i, r, 3] = acc
        for j in range(k):
            if unbounded[j]:
                bounds[i * k + j] = -math.inf
                continue
            squared = 0.0
            for c in range(3):
                local = 0.0  # (R_j^T (c_i - t_j))_c
                for r in range(3):
                    local += rotations[j, r, c] * (shape_poses[i, r, 3] - translations[j, r])
                outside = abs(local) - half_extents[j, c]
                if outside > 0.0:
                    squared += outside * outside
            bounds[i * k + j] = math.sqrt(squared) - radii[j] - link_radii[i]
    return np.argsort(bounds, kind="mergesort")


_COMPILED: dict[str, Callable[..., Any]] = {}


def lower_bounds_kernel() -> Callable[..., Any]:
    """The compiled :func:`_lower_bounds` (compiled, or loaded from numba's cache, on first call)."""
    return jit_in_place(globals(), ("_lower_bounds",), _COMPILED)["_lower_bounds"]
