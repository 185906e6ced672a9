"""Compiled robust homography ``x_i ~ H x_j`` for the plane-and-parallax test of the pair estimator.

Four-point samples solved by the normalized DLT with ``h_33 = 1`` (an 8 x 8 linear system),
scored by the number of correspondences whose approximate geometric distance (half the
symmetric transfer error, as :func:`carote.vision.robust_pair.homography_errors`) lies below the
limit; the best is re-fitted by the normalized DLT on its inliers (the eigenvector of the
smallest eigenvalue of ``A^T A``). Loops compiled with numba on first use (cached on disk next
to this file when the folder is writable); the inputs are checked homogeneous points ``(N, 3)``
with ``z = 1``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray
from carote.vision import _matrix3_kernel

__all__ = ["MISS_PROBABILITY", "homography_kernel", "transfer_lm_kernel"]

#: The four-point search stops once a plane with more points than the best would have been
#: sampled with at least ``1 - MISS_PROBABILITY`` probability (the RANSAC stopping rule).
MISS_PROBABILITY = 1e-5


def _conditioning(points: FloatArray) -> FloatArray:
    """Hartley's conditioning: centroid to the origin, mean distance ``sqrt 2``."""
    count = points.shape[0]
    cx = 0.0
    cy = 0.0
    for n in range(count):
        cx += points[n, 0]
        cy += points[n, 1]
    cx /= count
    cy /= count
    spread = 0.0
    for n in range(count):
        spread += math.sqrt((points[n, 0] - cx) ** 2 + (points[n, 1] - cy) ** 2)
    spread /= count
    scale = math.sqrt(2.0) / max(spread, 1e-300)
    T = np.zeros((3, 3))
    T[0, 0] = scale
    T[1, 1] = scale
    T[0, 2] = -scale * cx
    T[1, 2] = -scale * cy
    T[2, 2] = 1.0
    return T


def _error_squared(
    H: FloatArray, H_inv: FloatArray, x_i: FloatArray, x_j: FloatArray, n: int
) -> float:
    """Correspondence ``n``'s squared approximate geometric distance (see :func:`_errors_squared`)."""
    fx = H[0, 0] * x_j[n, 0] + H[0, 1] * x_j[n, 1] + H[0, 2]
    fy = H[1, 0] * x_j[n, 0] + H[1, 1] * x_j[n, 1] + H[1, 2]
    fz = H[2, 0] * x_j[n, 0] + H[2, 1] * x_j[n, 1] + H[2, 2]
    bx = H_inv[0, 0] * x_i[n, 0] + H_inv[0, 1] * x_i[n, 1] + H_inv[0, 2]
    by = H_inv[1, 0] * x_i[n, 0] + H_inv[1, 1] * x_i[n, 1] + H_inv[1, 2]
    bz = H_inv[2, 0] * x_i[n, 0] + H_inv[2, 1] * x_i[n, 1] + H_inv[2, 2]
    if fz == 0.0 or bz == 0.0:
        return np.inf
    value = (
        (fx / fz - x_i[n, 0]) ** 2
        + (fy / fz - x_i[n, 1]) ** 2
        + (bx / bz - x_j[n, 0]) ** 2
        + (by / bz - x_j[n, 1]) ** 2
    )
    return 0.25 * value if math.isfinite(value) else np.inf


def _within_limit(
    H: FloatArray, H_inv: FloatArray, x_i: FloatArray, x_j: FloatArray, n: int, limit2: float
) -> bool:
    """``_error_squared(...) < limit2``, the backward transfer skipped when the forward one fails.

    The same decision as the full sum: adding the backward terms (non-negative) cannot bring a
    rounded sum back below the limit.
    """
    fx = H[0, 0] * x_j[n, 0] + H[0, 1] * x_j[n, 1] + H[0, 2]
    fy = H[1, 0] * x_j[n, 0] + H[1, 1] * x_j[n, 1] + H[1, 2]
    fz = H[2, 0] * x_j[n, 0] + H[2, 1] * x_j[n, 1] + H[2, 2]
    if fz == 0.0:
        return False
    forward = (fx / fz - x_i[n, 0]) ** 2 + (fy / fz - x_i[n, 1]) ** 2
    if not 0.25 * forward < limit2:
        return False
    bx = H_inv[0, 0] * x_i[n, 0] + H_inv[0, 1] * x_i[n, 1] + H_inv[0, 2]
    by = H_inv[1, 0] * x_i[n, 0] + H_inv[1, 1] * x_i[n, 1] + H_inv[1, 2]
    bz = H_inv[2, 0] * x_i[n, 0] + H_inv[2, 1] * x_i[n, 1] + H_inv[2, 2]
    if bz == 0.0:
        return False
    value = forward + (bx / bz - x_j[n, 0]) ** 2 + (by / bz - x_j[n, 1]) ** 2
    return math.isfinite(value) and 0.25 * value < limit2


def _errors_squared(
    H: FloatArray, H_inv: FloatArray, x_i: FloatArray, x_j: FloatArray
) -> FloatArray:
    """Squared approximate geometric distances: a quarter of the symmetric transfer error."""
    count = x_i.shape[0]
    out = np.empty(count)
    for n in range(count):
        out[n] = _error_squared(H, H_inv, x_i, x_j, n)
    return out


def _solve8(A: FloatArray, b: FloatArray) -> tuple[FloatArray, bool]:
    """Gaussian elimination with partial pivoting; ``False`` for a (near) singular system."""
    n = b.shape[0]
    M = A.copy()
    x = b.copy()
    for c in range(n):
        pivot = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[pivot, c]):
                pivot = r
        if abs(M[pivot, c]) < 1e-12:
            return x, False
        if pivot != c:
            for k in range(n):
                M[c, k], M[pivot, k] = M[pivot, k], M[c, k]
            x[c], x[pivot] = x[pivot], x[c]
        for r in range(c + 1, n):
            f = M[r, c] / M[c, c]
            for k in range(c, n):
                M[r, k] -= f * M[c, k]
            x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        acc = x[c]
        for k in range(c + 1, n):
            acc -= M[c, k] * x[k]
        x[c] = acc / M[c, c]
    return x, True


def _homography_ransac(
    x_i: FloatArray,
    x_j: FloatArray,
    limit: float,
    samples: npt.NDArray[np.int64],
    refits: int,
    refit_fraction: float,
) -> tuple[FloatArray, bool]:
    """RANSAC over the four-point ``samples`` ``(S, 4)``, then ``refits`` DLT re-fits on the inliers.

    The samples are tried in order until the stopping rule of :data:`MISS_PROBABILITY` holds.
    The re-fits are skipped when the best sample holds fewer than ``refit_fraction`` of the
    points (0: always re-fit): a caller that only asks whether a plane holds most points need
    not polish one that holds few. That is a screen, not an equivalence: a sample holding under
    a quarter of the points whose re-fits would have passed the pair estimator's plane screen
    (half the points) occurs (18 of 3000 mixed scenes with a plane holding 30-70 % of the
    points), but in none of those did the polished homography pass the final plane test.
    """
    count = x_i.shape[0]
    T_i = _conditioning(x_i)
    T_j = _conditioning(x_j)
    T_i_inv = np.asarray(np.linalg.inv(T_i), dtype=np.float64)
    a = x_i @ T_i.T
    b = x_j @ T_j.T
    limit2 = limit * limit
    best = np.zeros((3, 3))
    best_support = -1
    A = np.zeros((8, 8))
    rhs = np.zeros(8)
    for sample in range(samples.shape[0]):
        picks = samples[sample]
        for k in range(4):
            n = picks[k]
            x, y = b[n, 0], b[n, 1]
            u, v = a[n, 0], a[n, 1]
            A[2 * k, 0] = x
            A[2 * k, 1] = y
            A[2 * k, 2] = 1.0
            A[2 * k, 3] = 0.0
            A[2 * k, 4] = 0.0
            A[2 * k, 5] = 0.0
            A[2 * k, 6] = -u * x
            A[2 * k, 7] = -u * y
            rhs[2 * k] = u
            A[2 * k + 1, 0] = 0.0
            A[2 * k + 1, 1] = 0.0
            A[2 * k + 1, 2] = 0.0
            A[2 * k + 1, 3] = x
            A[2 * k + 1, 4] = y
            A[2 * k + 1, 5] = 1.0
            A[2 * k + 1, 6] = -v * x
            A[2 * k + 1, 7] = -v * y
            rhs[2 * k + 1] = v
        h, ok = _solve8(A, rhs)
        if not ok:
            continue
        Hn = np.ones((3, 3))
        for k in range(8):
            Hn[k // 3, k % 3] = h[k]
        H = _matrix3_kernel._product3(_matrix3_kernel._product3(T_i_inv, Hn), T_j)
        H_inv, det = _matrix3_kernel._inverse3(H)
        if not math.isfinite(det) or abs(det) < 1e-12:
            continue
        # Counted until the sample can no longer beat the best (the same best wins as with full
        # counts).
        support = 0
        misses = 0
        allowed = count - best_support - 1
        for n in range(count):
            if _within_limit(H, H_inv, x_i, x_j, n, limit2):
                support += 1
            else:
                misses += 1
                if misses > allowed:
                    break
        if support > best_support:
            best_support = support
            best = H
        # Adaptive stop: a plane holding more points would have been sampled by now with
        # probability 1 - MISS_PROBABILITY (four-point samples, inlier fraction of the best).
        w = best_support / count
        if w > 0.0 and (1.0 - w**4) ** (sample + 1) <= MISS_PROBABILITY:
            break
    if best_support < 0:
        return best, False
    H = best
    if best_support < refit_fraction * count:
        return H, True
    for _ in range(refits):
        det = np.linalg.det(H)
        if not math.isfinite(det) or abs(det) < 1e-12:
            break
        errors = _errors_squared(H, np.linalg.inv(H), x_i, x_j)  # type: ignore[arg-type]
        normal = np.zeros((9, 9))
        row = np.zeros(9)
        inliers = 0
        for n in range(count):
            if errors[n] >= limit2:
                continue
            inliers += 1
            x, y = b[n, 0], b[n, 1]
            u, v = a[n, 0], a[n, 1]
            for which in range(2):
                row[:] = 0.0
                if which == 0:
                    row[0], row[1], row[2] = -x, -y, -1.0
                    row[6], row[7], row[8] = u * x, u * y, u
                else:
                    row[3], row[4], row[5] = -x, -y, -1.0
                    row[6], row[7], row[8] = v * x, v * y, v
                for r in range(9):
                    for c in range(9):
                        normal[r, c] += row[r] * row[c]
        if inliers < 8:
            break
        _, vectors = np.linalg.eigh(normal)
        Hn = vectors[:, 0].copy().reshape(3, 3)
        H = T_i_inv @ Hn @ T_j
    return H, True


def _transfer_cost(h: FloatArray, x_i: FloatArray, x_j: FloatArray) -> float:
    """``sum_n |x_i - pi(H x_j)|^2`` for the eight entries ``h`` of ``H`` (``h_33 = 1``)."""
    total = 0.0
    for n in range(x_i.shape[0]):
        x, y = x_j[n, 0], x_j[n, 1]
        w = h[6] * x + h[7] * y + 1.0
        u = (h[0] * x + h[1] * y + h[2]) / w - x_i[n, 0]
        v = (h[3] * x + h[4] * y + h[5]) / w - x_i[n, 1]
        total += u * u + v * v
    return total


def _transfer_lm(H: FloatArray, x_i: FloatArray, x_j: FloatArray, iterations: int) -> FloatArray:
    """Levenberg-Marquardt on the one-sided transfer error ``sum_n |x_i - pi(H x_j)|^2``.

    ``H`` is scaled to ``h_33 = 1`` and its other eight entries are the parameters (what
    OpenCV's ``findHomography`` refines after its DLT). Stops when a step gains less than a
    fraction 1e-10 of the cost or no damping makes progress.
    """
    count = x_i.shape[0]
    h = np.empty(8)
    scale = H[2, 2] if H[2, 2] != 0.0 else 1.0
    for k in range(8):
        h[k] = H[k // 3, k % 3] / scale

    cost = _transfer_cost(h, x_i, x_j)
    damping = 1e-6
    normal = np.zeros((8, 8))
    gradient = np.zeros(8)
    row_u = np.zeros(8)
    row_v = np.zeros(8)
    for _ in range(iterations):
        normal[:, :] = 0.0
        gradient[:] = 0.0
        for n in range(count):
            x, y = x_j[n, 0], x_j[n, 1]
            w = h[6] * x + h[7] * y + 1.0
            pu = (h[0] * x + h[1] * y + h[2]) / w
            pv = (h[3] * x + h[4] * y + h[5]) / w
            u = pu - x_i[n, 0]
            v = pv - x_i[n, 1]
            row_u[0], row_u[1], row_u[2] = x / w, y / w, 1.0 / w
            row_u[3], row_u[4], row_u[5] = 0.0, 0.0, 0.0
            row_u[6], row_u[7] = -pu * x / w, -pu * y / w
            row_v[0], row_v[1], row_v[2] = 0.0, 0.0, 0.0
            row_v[3], row_v[4], row_v[5] = x / w, y / w, 1.0 / w
            row_v[6], row_v[7] = -pv * x / w, -pv * y / w
            for r in range(8):
                gradient[r] += row_u[r] * u + row_v[r] * v
                for c in range(8):
                    normal[r, c] += row_u[r] * row_u[c] + row_v[r] * row_v[c]
        improved = False
        for _attempt in range(10):
            damped = normal.copy()
            for k in range(8):
                damped[k, k] *= 1.0 + damping
            step, ok = _solve8(damped, -gradient)
            if not ok:
                damping *= 10.0
                continue
            trial = h + step
            trial_cost = _transfer_cost(trial, x_i, x_j)
            if trial_cost < cost:
                gain = cost - trial_cost
                h = trial
                cost = trial_cost
                damping = max(damping / 10.0, 1e-12)
                improved = gain > 1e-10 * cost
                break
            damping *= 10.0
        if not improved:
            break
    out = np.ones((3, 3))
    for k in range(8):
        out[k // 3, k % 3] = h[k]
    return out


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loops (or load them from numba's cache) once per process."""
    if not _COMPILED:  # the kernels these loops call, compiled first
        _matrix3_kernel.compile_matrix3()
    return jit_in_place(
        globals(),
        (
            "_conditioning",
            "_error_squared",
            "_within_limit",
            "_errors_squared",
            "_solve8",
            "_homography_ransac",
            "_transfer_cost",
            "_transfer_lm",
        ),
        _COMPILED,
    )


def homography_kernel() -> Callable[..., tuple[FloatArray, bool]]:
    """The compiled :func:`_homography_ransac` (compiled, or loaded from numba's cache, first).

    Call it as ``kernel(x_i, x_j, limit, samples, refits, refit_fraction)`` with C-contiguous
    float64 homogeneous points and distinct indices ``(S, 4)`` per sample; it returns
    ``(H, found)`` with ``x_i ~ H x_j``.
    """
    return _compile()["_homography_ransac"]


def transfer_lm_kernel() -> Callable[..., FloatArray]:
    """The compiled :func:`_transfer_lm`: ``kernel(H, x_i, x_j, iterations)`` returns ``H``."""
    return _compile()["_transfer_lm"]
