"""Written-out 3 x 3 matrix algebra for the vision kernels (numba-compiled on first use).

At 3 x 3 a call into BLAS or LAPACK from compiled code costs more than the arithmetic, and it
asks for contiguous operands; these loops do neither.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["compile_matrix3"]


def _product3(A: FloatArray, B: FloatArray) -> FloatArray:
    """``A B`` of two 3 x 3 matrices, written out (a library call costs more than its flops)."""
    out = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            out[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c]
    return out


def _inverse3(H: FloatArray) -> tuple[FloatArray, float]:
    """``(H^-1, det H)`` by the adjugate; the inverse is meaningless when ``det H`` is 0."""
    c00 = H[1, 1] * H[2, 2] - H[1, 2] * H[2, 1]
    c01 = H[1, 2] * H[2, 0] - H[1, 0] * H[2, 2]
    c02 = H[1, 0] * H[2, 1] - H[1, 1] * H[2, 0]
    det = H[0, 0] * c00 + H[0, 1] * c01 + H[0, 2] * c02
    out = np.empty((3, 3))
    inv = 1.0 / det if det != 0.0 else 0.0
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (H[0, 2] * H[2, 1] - H[0, 1] * H[2, 2]) * inv
    out[1, 1] = (H[0, 0] * H[2, 2] - H[0, 2] * H[2, 0]) * inv
    out[2, 1] = (H[0, 1] * H[2, 0] - H[0, 0] * H[2, 1]) * inv
    out[0, 2] = (H[0, 1] * H[1, 2] - H[0, 2] * H[1, 1]) * inv
    out[1, 2] = (H[0, 2] * H[1, 0] - H[0, 0] * H[1, 2]) * inv
    out[2, 2] = (H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]) * inv
    return out, det


_COMPILED: dict[str, Callable[..., Any]] = {}


def compile_matrix3() -> dict[str, Callable[..., Any]]:
    """Compile the helpers (or load them from numba's cache) once per process."""
    return jit_in_place(globals(), ("_product3", "_inverse3"), _COMPILED)
