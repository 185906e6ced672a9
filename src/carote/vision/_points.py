"""Validation of correspondence arrays."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import DegenerateGeometryError, ShapeError
from carote.validation import FloatArray


def homogeneous(name: str, points: npt.ArrayLike) -> FloatArray:
    """``(N, 2)`` normalized points (or ``(N, 3)`` homogeneous ones) as ``(N, 3)`` with z = 1."""
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] not in (2, 3):
        raise ShapeError(name, "(N, 2) or (N, 3)", array.shape)
    check.check_finite(name, array)
    if array.shape[1] == 3:
        z = array[:, 2:3]
        if np.any(np.abs(z) < 1e-12):
            raise DegenerateGeometryError(f"{name} has points at infinity (z = 0)")
        array = array / z
    else:
        out = np.empty((array.shape[0], 3))
        out[:, :2] = array
        out[:, 2] = 1.0
        array = out
    return array


def pair(x_i: npt.ArrayLike, x_j: npt.ArrayLike, minimum: int) -> tuple[FloatArray, FloatArray]:
    """Two matched point sets of equal length with at least ``minimum`` correspondences."""
    a = homogeneous("x_i", x_i)
    b = homogeneous("x_j", x_j)
    if a.shape[0] != b.shape[0]:
        raise ShapeError("x_j", f"({a.shape[0]}, 2) to match x_i", b.shape)
    if a.shape[0] < minimum:
        raise DegenerateGeometryError(
            f"{a.shape[0]} correspondences given; at least {minimum} are needed"
        )
    count = a.shape[0]
    for name, points in (("x_i", a), ("x_j", b)):
        xy = points[:, :2]
        spread = xy - xy.sum(axis=0) / count  # (np.mean costs several times more at this size)
        scatter = spread.T @ spread
        sxx, sxy, syy = float(scatter[0, 0]), float(scatter[0, 1]), float(scatter[1, 1])
        # Smaller eigenvalue of the 2x2 scatter matrix: zero when the points lie on a line.
        smallest = 0.5 * (sxx + syy) - math.sqrt(0.25 * (sxx - syy) ** 2 + sxy * sxy)
        largest = max(1.0, float(xy.max()), -float(xy.min()))  # max |points| (z = 1)
        if math.sqrt(max(smallest, 0.0) / count) < 1e-9 * (1.0 + largest):
            raise DegenerateGeometryError(
                f"the points of {name} are all collinear or identical: no epipolar geometry"
            )
    return a, b
