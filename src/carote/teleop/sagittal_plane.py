"""The end effector's sagittal plane: the row maps of the split orbit task (section 3.2.4)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from carote.validation import FloatArray

__all__ = ["SagittalPlane", "norm3", "sagittal_plane"]


class SagittalPlane(NamedTuple):
    """Row maps of the split orbit task (``split_task``), frozen at the current period.

    Attributes:
        sagittal: ``(4, 6)``: the tip-position and RCM rows of ``J_O`` onto the plane's
            horizontal direction ``s`` and the world up axis.
        transverse: ``(2, 6)``: the same rows onto the plane's normal ``n = up x s``.
        manipulability_rows: ``(2, 6)`` selection of the twist's linear rows ``(s; up)``.
    """

    sagittal: FloatArray
    transverse: FloatArray
    manipulability_rows: FloatArray


def sagittal_plane(z_axis: FloatArray) -> SagittalPlane | None:
    """The vertical plane through the end effector's z axis, or ``None`` if the axis is vertical.

    Args:
        z_axis: The end effector's unit z axis in the world ``(3,)``.
    """
    # In Python floats, the operations NumPy ran on the arrays (the same bits), one array each.
    x, y = float(z_axis[0]), float(z_axis[1])
    length = math.sqrt(x * x + y * y + 0.0 * 0.0)  # norm3 of (x, y, 0)
    if length < 1e-6:
        return None
    sx, sy, sz = x / length, y / length, 0.0 / length
    nx, ny = -sy, sx  # n = up x s, third component 0
    sagittal = np.array(  # tip and RCM rows along s, then along the world up axis
        [
            [sx, sy, sz, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, sx, sy, sz],
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ]
    )
    transverse = np.array([[nx, ny, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, nx, ny, 0.0]])
    return SagittalPlane(sagittal, transverse, sagittal[:2].copy())


def norm3(vector: FloatArray) -> float:
    """Euclidean norm of a 3-vector (cheaper than ``np.linalg.norm`` at this size)."""
    x, y, z = vector.tolist()
    return math.sqrt(x * x + y * y + z * z)
