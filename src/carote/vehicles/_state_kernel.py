"""Compiled MuJoCo-to-Pinocchio state conversion (the loop of :mod:`.pinocchio_model`).

:func:`carote.vehicles.pinocchio_model.mujoco_to_pinocchio_state` runs every physics step of an
episode with the observer; this is its arithmetic, operation for operation and in the same order
(so bit for bit its result), compiled with numba on first use (cached on disk next to this file
when the folder is writable).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.numba_kernels import jit_in_place

__all__ = ["pinocchio_state_kernel"]

FloatArray = npt.NDArray[np.float64]


def _pinocchio_state(qpos: FloatArray, qvel: FloatArray) -> tuple[FloatArray, FloatArray, bool]:
    """``(q, v, finite)``: Pinocchio's state, and whether every entry of ``qvel`` is finite.

    Args:
        qpos: MuJoCo configuration, length ``7 + n``.
        qvel: MuJoCo velocity, length ``6 + n``.
    """
    finite = True
    for i in range(qvel.size):
        if not math.isfinite(qvel[i]):
            finite = False
    q = qpos.copy()
    v = qvel.copy()
    w, x, y, z = q[3], q[4], q[5], q[6]
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    q[3], q[4], q[5], q[6] = x, y, z, w
    a, b, c = v[0], v[1], v[2]
    v[0] = (1.0 - 2.0 * (y * y + z * z)) * a + 2.0 * (x * y + w * z) * b + 2.0 * (x * z - w * y) * c
    v[1] = 2.0 * (x * y - w * z) * a + (1.0 - 2.0 * (x * x + z * z)) * b + 2.0 * (y * z + w * x) * c
    v[2] = 2.0 * (x * z + w * y) * a + 2.0 * (y * z - w * x) * b + (1.0 - 2.0 * (x * x + y * y)) * c
    return q, v, finite


_COMPILED: dict[str, Callable[..., Any]] = {}


def pinocchio_state_kernel() -> Callable[..., tuple[FloatArray, FloatArray, bool]]:
    """The compiled :func:`_pinocchio_state` (compiled, or loaded from numba's cache, once).

    Call it as ``kernel(qpos, qvel)`` with C-contiguous float64 vectors, ``qvel`` one shorter.
    """
    return jit_in_place(globals(), ("_pinocchio_state",), _COMPILED)["_pinocchio_state"]
