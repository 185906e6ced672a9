"""Compiled LO-RANSAC for the essential matrix: five-point samples, MSAC, local optimization.

One call does steps 1-4 of :mod:`carote.vision.robust_pair` in machine code, so that no Python
runs per hypothesis:

1. *Sampling.* Five distinct correspondences per sample (numba's generator, seeded), solved by
   :mod:`carote.vision._five_point_kernel`; every solution is scored by the truncated quadratic
   (MSAC) loss ``sum_k min(d_k^2, tau^2)`` of its Sampson distances, the sum abandoned as soon as
   it exceeds the worst of the kept scores (a model that cannot enter the kept set costs only
   the points it took to tell). The ``keep`` best hypotheses of distinct basins are kept (two
   unit-norm essential matrices with ``|<E_a, E_b>| > SAME_BASIN`` count as one basin; the better
   stays). The run stops when ``(1 - w^5)^k <= 1 - confidence`` after ``k`` samples, with ``w``
   the inlier fraction of the best hypothesis (at least ``min_iterations``, at most
   ``max_iterations`` samples), as in PoseLib and OpenCV.
2. *Local optimization at ``tau``* of each kept hypothesis (inlier selection alternating with
   Levenberg-Marquardt on the Sampson residuals, :mod:`carote.vision._sampson_kernel`).
3. *Local optimization at the data's scale* ``LO_SIGMAS sigma`` from the winner and the kept
   hypotheses that score better there.
4. *Final refinement*: least squares on the inliers of ``3 sigma`` (every point when none lies
   beyond ``CLEAN_DATA_SIGMAS sigma``), ``sigma`` renewed each round.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray
from carote.vision import _five_point_kernel, _homography_kernel, _sampson_kernel

__all__ = [
    "SAME_BASIN",
    "final_refinement_kernel",
    "inliers_and_pose_kernel",
    "plane_polish_kernel",
    "pose_and_plane_kernel",
    "pose_scores_kernel",
    "robust_essential_kernel",
]

#: Two unit-norm essential matrices whose inner product exceeds this (in absolute value) lie in
#: the same basin of the local optimization; only the better one is kept.
SAME_BASIN = 0.98
#: Levenberg-Marquardt stops after a step that lowers the cost by less than this fraction.
RELATIVE_GAIN = 1e-6
#: Levenberg-Marquardt steps of the short local optimization that ranks the kept hypotheses.
SHORT_LO_ITERATIONS = 3
_INV_SQRT2 = 1.0 / math.sqrt(2.0)


def _msac_bounded(
    E: FloatArray, x_i: FloatArray, x_j: FloatArray, tau2: float, bound: float
) -> float:
    """MSAC score of ``E`` (any scale), abandoned once it exceeds ``bound`` (returned then)."""
    score = 0.0
    for n in range(x_i.shape[0]):
        p0, p1, p2 = x_i[n, 0], x_i[n, 1], x_i[n, 2]
        q0, q1, q2 = x_j[n, 0], x_j[n, 1], x_j[n, 2]
        _, _, _, _, _, r, s = _sampson_kernel._epipolar(E, p0, p1, p2, q0, q1, q2)
        d2 = r * r / s if s > 0.0 else tau2
        score += d2 if d2 < tau2 else tau2
        if score > bound:
            return score
    return score


def _inlier_count(E: FloatArray, x_i: FloatArray, x_j: FloatArray, tau2: float) -> int:
    """Correspondences whose squared Sampson distance to ``E`` is below ``tau2``."""
    count = 0
    for n in range(x_i.shape[0]):
        p0, p1, p2 = x_i[n, 0], x_i[n, 1], x_i[n, 2]
        q0, q1, q2 = x_j[n, 0], x_j[n, 1], x_j[n, 2]
        _, _, _, _, _, r, s = _sampson_kernel._epipolar(E, p0, p1, p2, q0, q1, q2)
        if s > 0.0 and r * r < tau2 * s:
            count += 1
    return count


def _factors(E: FloatArray) -> tuple[FloatArray, FloatArray, bool]:
    """``U, V`` of the closest essential matrix (proper rotations); ``False`` for rank < 2."""
    U, s, Vt = np.linalg.svd(E)
    V = np.ascontiguousarray(Vt.T)
    U = np.ascontiguousarray(U)
    if s[1] <= 1e-12 * max(s[0], 1e-300):
        return U, V, False
    if np.linalg.det(U) < 0.0:
        U[:, 2] *= -1.0
    if np.linalg.det(V) < 0.0:
        V[:, 2] *= -1.0
    return U, V, True


def _msac(U: FloatArray, V: FloatArray, x_i: FloatArray, x_j: FloatArray, tau: float) -> float:
    """MSAC score of ``U E0 V^T`` at ``tau``."""
    E = _sampson_kernel._essential(U, V)
    return _msac_bounded(E, x_i, x_j, tau * tau, np.inf)


def _derivatives(
    U: FloatArray,
    V: FloatArray,
    basis: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    gradient: FloatArray,
    normal: FloatArray,
) -> float:
    """As :func:`carote.vision._sampson_kernel._derivatives`, accumulated in the entries of ``E``.

    Per correspondence the derivative ``g = d rho / d vec(E)`` (9,) is cheaper than the five chart
    derivatives; ``sum g rho`` and ``sum g g^T`` are accumulated and mapped to the chart once,
    ``J = T g`` with the rows ``T_l = vec(U B_l V^T)`` of the tangent basis ``B_l``.
    """
    E = _sampson_kernel._essential(U, V)
    Vt = np.ascontiguousarray(V.T)
    tangents = np.empty((5, 9))
    for k in range(5):
        T = U @ basis[k] @ Vt
        for row in range(3):
            for c in range(3):
                tangents[k, 3 * row + c] = T[row, c]
    g_sum = np.zeros(9)
    G = np.zeros((9, 9))
    g = np.empty(9)
    cost = 0.0
    count = x_i.shape[0]
    for n in range(count):
        p0, p1, p2 = x_i[n, 0], x_i[n, 1], x_i[n, 2]
        q0, q1, q2 = x_j[n, 0], x_j[n, 1], x_j[n, 2]
        a0, a1, _, b0, b1, r, s = _sampson_kernel._epipolar(E, p0, p1, p2, q0, q1, q2)
        root = math.sqrt(s)
        rho = r / root
        inv = 1.0 / root
        f2 = r / (s * root)
        # d rho / d E[r, c] = p_r q_c / root - f2 (a_r q_c [r < 2] + b_c p_r [c < 2]).
        g[0] = p0 * q0 * inv - f2 * (a0 * q0 + b0 * p0)
        g[1] = p0 * q1 * inv - f2 * (a0 * q1 + b1 * p0)
        g[2] = p0 * q2 * inv - f2 * (a0 * q2)
        g[3] = p1 * q0 * inv - f2 * (a1 * q0 + b0 * p1)
        g[4] = p1 * q1 * inv - f2 * (a1 * q1 + b1 * p1)
        g[5] = p1 * q2 * inv - f2 * (a1 * q2)
        g[6] = p2 * q0 * inv - f2 * (b0 * p2)
        g[7] = p2 * q1 * inv - f2 * (b1 * p2)
        g[8] = p2 * q2 * inv
        cost += rho * rho
        for k in range(9):
            g_sum[k] += g[k] * rho
            gk = g[k]
            for m in range(k, 9):
                G[k, m] += gk * g[m]
    for k in range(9):
        for m in range(k):
            G[k, m] = G[m, k]
    scale = 1.0 / count
    TG = tangents @ G  # (5, 9)
    for k in range(5):
        total = 0.0
        for m in range(9):
            total += tangents[k, m] * g_sum[m]
        gradient[k] = total * scale
        for c in range(5):
            acc = 0.0
            for m in range(9):
                acc += TG[k, m] * tangents[c, m]
            normal[k, c] = acc * scale
    return float(0.5 * cost * scale)


def _lm(
    U: FloatArray,
    V: FloatArray,
    basis: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    max_iterations: int,
) -> tuple[FloatArray, FloatArray]:
    """Levenberg-Marquardt on the Sampson residuals, stopped once a step gains < ``RELATIVE_GAIN``.

    The iteration of :func:`carote.vision._sampson_kernel._sampson_lm` (same chart, damping and
    acceptance) with one more stopping rule: a step that lowers the cost by less than a fraction
    :data:`RELATIVE_GAIN` of it ends the run (the later steps of a converged LM only polish
    digits that the noise makes meaningless).
    """
    gradient = np.empty(5)
    normal = np.empty((5, 5))
    trial_gradient = np.empty(5)
    trial_normal = np.empty((5, 5))
    damping = 1e-9
    cost = _derivatives(U, V, basis, x_i, x_j, gradient, normal)
    for _ in range(max_iterations):
        if math.sqrt(np.sum(gradient * gradient)) <= 1e-12:
            break
        accepted = False
        for _attempt in range(30):
            scale = 1e-300
            for k in range(5):
                scale = max(scale, normal[k, k])
            damped = normal.copy()
            for k in range(5):
                damped[k, k] += damping * scale
            step = _sampson_kernel._solve(damped, -gradient)
            trial_U = U @ _sampson_kernel._so3_exp(
                step[0] * _INV_SQRT2, step[1] * _INV_SQRT2, 0.5 * step[2]
            )
            trial_V = V @ _sampson_kernel._so3_exp(
                step[3] * _INV_SQRT2, step[4] * _INV_SQRT2, -0.5 * step[2]
            )
            trial_cost = _derivatives(
                trial_U, trial_V, basis, x_i, x_j, trial_gradient, trial_normal
            )
            if trial_cost <= cost * (1.0 + 1e-12):
                damping = max(damping / 10.0, 1e-12)
                accepted = True
                break
            damping *= 10.0
        if not accepted:
            break
        gain = cost - trial_cost
        U, V, cost = trial_U, trial_V, trial_cost
        gradient[:] = trial_gradient
        normal[:, :] = trial_normal
        if gain <= RELATIVE_GAIN * cost:
            break
    return U, V


def _local_optimization(
    U: FloatArray,
    V: FloatArray,
    basis: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    threshold: float,
    rounds: int,
    iterations: int,
) -> tuple[FloatArray, FloatArray, float]:
    """Inlier selection (``d < tau``) alternating with :func:`_lm`; the MSAC score of the result.

    As :func:`carote.vision._sampson_kernel._local_optimization` with the early-stopping LM.
    """
    inliers = _sampson_kernel._distances(U, V, x_i, x_j) < threshold
    for _ in range(rounds):
        index = np.nonzero(inliers)[0]
        if index.size < 6:
            break
        U, V = _lm(U, V, basis, x_i[index], x_j[index], iterations)
        updated = _sampson_kernel._distances(U, V, x_i, x_j) < threshold
        if np.all(updated == inliers):
            break
        inliers = updated
    return U, V, _msac(U, V, x_i, x_j, threshold)


def _sample(count: int, picks: np.ndarray) -> None:
    """Five distinct indices in ``[0, count)`` into ``picks``."""
    k = 0
    while k < 5:
        # numba's generator (per thread, seeded in the kernel): no Generator objects in nopython.
        candidate = np.random.randint(0, count)  # noqa: NPY002
        fresh = True
        for m in range(k):
            if picks[m] == candidate:
                fresh = False
                break
        if fresh:
            picks[k] = candidate
            k += 1


def _robust_essential(
    x_i: FloatArray,
    x_j: FloatArray,
    basis: FloatArray,
    tau: float,
    confidence: float,
    seed: int,
    keep: int,
    min_iterations: int,
    max_iterations: int,
    lo_sigmas: float,
    clean_sigmas: float,
    final_rounds: int,
    scale_rounds: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float, int, int, float]:
    """Steps 1-4 of the module docstring (step 4 skipped when ``final_rounds`` is 0).

    Returns ``(U_start, V_start, U, V, score, hypotheses, samples, sigma)``: the winner after
    local optimization, after the final refinement, its MSAC score at the last local
    optimization's threshold, how many hypotheses were kept, how many samples were drawn and the
    noise scale of the winner's distances (``-1`` when undefined). ``hypotheses`` is 0 when no
    sample gave an essential matrix.
    """
    np.random.seed(seed)  # noqa: NPY002 - numba's own generator, seeded per call
    count = x_i.shape[0]
    tau2 = tau * tau
    kept = np.zeros((keep, 3, 3))
    kept_scores = np.full(keep, np.inf)
    kept_count = 0
    solutions = np.empty((_five_point_kernel.MAX_SOLUTIONS, 3, 3))
    picks = np.empty(5, dtype=np.int64)
    work = np.empty(_five_point_kernel.FLOAT_WORK)
    index_work = np.empty(_five_point_kernel.INDEX_WORK, dtype=np.int64)
    best_inliers = 0
    needed = max_iterations
    log_failure = math.log(1.0 - confidence)
    samples = 0
    while samples < max(needed, min_iterations) and samples < max_iterations:
        samples += 1
        _sample(count, picks)
        found = _five_point_kernel._five_point_into(
            x_i, x_j, picks, solutions, work, index_work, False
        )
        for m in range(found):
            E = solutions[m]
            worst = kept_scores[keep - 1] if kept_count == keep else np.inf
            score = _msac_bounded(E, x_i, x_j, tau2, worst)
            if score >= worst:
                continue
            # Same basin as a kept one: replace it when better, else drop.
            same = -1
            for h in range(kept_count):
                inner = 0.0
                for r in range(3):
                    for c in range(3):
                        inner += E[r, c] * kept[h, r, c]
                if abs(inner) > SAME_BASIN:
                    same = h
                    break
            if same >= 0:
                if score >= kept_scores[same]:
                    continue
                slot = same
            elif kept_count < keep:
                slot = kept_count
                kept_count += 1
            else:
                slot = keep - 1
            kept[slot] = E
            kept_scores[slot] = score
            # Keep the list sorted by score (insertion step).
            while slot > 0 and kept_scores[slot] < kept_scores[slot - 1]:
                kept_scores[slot], kept_scores[slot - 1] = kept_scores[slot - 1], kept_scores[slot]
                swap = kept[slot].copy()
                kept[slot] = kept[slot - 1]
                kept[slot - 1] = swap
                slot -= 1
            if slot == 0:
                inliers = _inlier_count(E, x_i, x_j, tau2)
                if inliers > best_inliers:
                    best_inliers = inliers
                    w = best_inliers / count
                    miss = 1.0 - w**5
                    needed = 1 if miss <= 1e-12 else math.ceil(log_failure / math.log(miss))
    U_best = np.eye(3)
    V_best = np.eye(3)
    if kept_count == 0:
        return U_best, V_best, U_best, V_best, np.inf, 0, samples, -1.0
    starts_U = np.empty((kept_count, 3, 3))
    starts_V = np.empty((kept_count, 3, 3))
    usable = 0
    for h in range(kept_count):
        U, V, ok = _factors(kept[h])
        if ok:
            starts_U[usable] = U
            starts_V[usable] = V
            usable += 1
    if usable == 0:
        return U_best, V_best, U_best, V_best, np.inf, 0, samples, -1.0
    # Step 2: local optimization of every kept hypothesis at tau.
    # A short optimization (one round, SHORT_LO_ITERATIONS steps) ranks the kept basins, then
    # the best of them is optimized fully.
    best_score = np.inf
    for h in range(usable):
        U, V, score = _local_optimization(
            starts_U[h], starts_V[h], basis, x_i, x_j, tau, 1, SHORT_LO_ITERATIONS
        )
        if score < best_score:
            best_score = score
            U_best = U
            V_best = V
    U_best, V_best, best_score = _local_optimization(U_best, V_best, basis, x_i, x_j, tau, 4, 10)
    # Step 3: at the data's own scale.
    sigma = _sampson_kernel._noise_scale(
        _sampson_kernel._distances(U_best, V_best, x_i, x_j), tau, scale_rounds
    )
    if sigma > 0.0:
        tau_data = lo_sigmas * sigma
        first = _msac(U_best, V_best, x_i, x_j, tau_data)
        U_first = U_best.copy()
        V_first = V_best.copy()
        U, V, score = _local_optimization(U_first, V_first, basis, x_i, x_j, tau_data, 4, 10)
        best_score = score
        U_best = U
        V_best = V
        for h in range(usable):
            if _msac(starts_U[h], starts_V[h], x_i, x_j, tau_data) < first:
                U, V, score = _local_optimization(
                    starts_U[h], starts_V[h], basis, x_i, x_j, tau_data, 4, 10
                )
                if score < best_score:
                    best_score = score
                    U_best = U
                    V_best = V
    U_start = U_best.copy()
    V_start = V_best.copy()
    # Step 4: final refinement.
    if sigma > 0.0 and final_rounds > 0:
        U_best, V_best = _final_refinement(
            U_best, V_best, basis, x_i, x_j, sigma, clean_sigmas, final_rounds, scale_rounds
        )
    return U_start, V_start, U_best, V_best, best_score, usable, samples, sigma


def _final_refinement(
    U: FloatArray,
    V: FloatArray,
    basis: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    sigma: float,
    clean_sigmas: float,
    final_rounds: int,
    scale_rounds: int,
) -> tuple[FloatArray, FloatArray]:
    """Step 4: least squares on the inliers of ``3 sigma``, ``sigma`` renewed each round.

    Every correspondence is kept when none lies beyond ``clean_sigmas sigma``; the rounds stop
    early when the inlier set repeats (LM would return its input).
    """
    count = x_i.shape[0]
    previous = np.empty(0, dtype=np.int64)
    for _ in range(final_rounds):
        distances = _sampson_kernel._distances(U, V, x_i, x_j)
        updated = _sampson_kernel._noise_scale(distances, 3.0 * sigma, scale_rounds)
        if updated <= 0.0:
            break
        sigma = updated
        if distances.max() < clean_sigmas * sigma:
            index = np.arange(count)
        else:
            index = np.nonzero(distances < 3.0 * sigma)[0]
        if index.size < 6:
            break
        if index.size == previous.size and np.all(index == previous):
            break  # the same points as the last round: LM would return its result
        previous = index
        U, V = _lm(U, V, basis, x_i[index], x_j[index], 10)
    return U, V


def _inliers_and_pose(
    U: FloatArray, V: FloatArray, x_i: FloatArray, x_j: FloatArray, tau: float
) -> tuple[npt.NDArray[np.bool_], int]:
    """Sampson inliers (``d < tau``) of ``U E0 V^T`` and :func:`_chirality_index` on them."""
    inliers = _sampson_kernel._distances(U, V, x_i, x_j) < tau
    index = np.nonzero(inliers)[0]
    if index.size > 0:
        return inliers, _chirality_index(U, V, x_i[index], x_j[index])
    return inliers, _chirality_index(U, V, x_i, x_j)


def _count_in_front(R: FloatArray, t: FloatArray, x_i: FloatArray, x_j: FloatArray) -> int:
    """Points with positive depths in both views for ``X_i = R X_j + t``.

    Depths as :func:`carote.vision.essential.triangulate_depths`: ``lambda_i x_i ~= lambda_j
    R x_j + t`` by the 2 x 2 normal equations of each point.
    """
    t0, t1, t2 = t[0], t[1], t[2]
    front = 0
    for n in range(x_i.shape[0]):
        p0, p1, p2 = x_i[n, 0], x_i[n, 1], x_i[n, 2]
        r0 = R[0, 0] * x_j[n, 0] + R[0, 1] * x_j[n, 1] + R[0, 2] * x_j[n, 2]
        r1 = R[1, 0] * x_j[n, 0] + R[1, 1] * x_j[n, 1] + R[1, 2] * x_j[n, 2]
        r2 = R[2, 0] * x_j[n, 0] + R[2, 1] * x_j[n, 1] + R[2, 2] * x_j[n, 2]
        a11 = p0 * p0 + p1 * p1 + p2 * p2
        a12 = -(p0 * r0 + p1 * r1 + p2 * r2)
        a22 = r0 * r0 + r1 * r1 + r2 * r2
        b1 = p0 * t0 + p1 * t1 + p2 * t2
        b2 = -(r0 * t0 + r1 * t1 + r2 * t2)
        det = a11 * a22 - a12 * a12
        if det == 0.0:
            continue
        if (a22 * b1 - a12 * b2) / det > 0.0 and (a11 * b2 - a12 * b1) / det > 0.0:
            front += 1
    return front


def _chirality_index(U: FloatArray, V: FloatArray, x_i: FloatArray, x_j: FloatArray) -> int:
    """Index in :func:`carote.vision.essential.decompose` of the pose with most points in front.

    The four poses are ``(R_a, t), (R_a, -t), (R_b, t), (R_b, -t)`` with ``t = U e_3``,
    ``R_a = U W^T V^T`` and ``R_b = U W V^T``.
    """
    W = np.zeros((3, 3))
    W[0, 1] = -1.0
    W[1, 0] = 1.0
    W[2, 2] = 1.0
    Vt = np.ascontiguousarray(V.T)
    rotations = np.empty((2, 3, 3))
    rotations[0] = U @ np.ascontiguousarray(W.T) @ Vt
    rotations[1] = U @ W @ Vt
    t = np.empty(3)
    best = 0
    best_count = -1
    for k in range(4):
        sign = 1.0 if k % 2 == 0 else -1.0
        for r in range(3):
            t[r] = sign * U[r, 2]
        front = _count_in_front(rotations[k // 2], t, x_i, x_j)
        if front > best_count:
            best_count = front
            best = k
    return best


def _plane_polish(
    H: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    e_inliers: npt.NDArray[np.bool_],
    limit: float,
    iterations: int,
) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """``H`` refined on the transfer error of the essential inliers within ``limit`` of it.

    The refinement of :func:`carote.vision._homography_kernel._transfer_lm` (when at least 8
    such points exist); returns it and every correspondence within ``limit`` of it.
    """
    limit2 = limit * limit
    errors = _homography_kernel._errors_squared(H, np.linalg.inv(H), x_i, x_j)  # type: ignore[arg-type]
    index = np.nonzero(e_inliers & (errors < limit2))[0]
    if index.size >= 8:
        H = _homography_kernel._transfer_lm(
            H, np.ascontiguousarray(x_i[index]), np.ascontiguousarray(x_j[index]), iterations
        )
        errors = _homography_kernel._errors_squared(H, np.linalg.inv(H), x_i, x_j)  # type: ignore[arg-type]
    return H, errors < limit2


def _pose_scores(
    rotations: FloatArray,
    translations: FloatArray,
    normals: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    selected: npt.NDArray[np.bool_],
    tau: float,
) -> tuple[npt.NDArray[np.int64], FloatArray]:
    """Points in front (of the ``selected``) and MSAC score (of all) of each pose ``(K, 3, 3)``.

    ``translations`` ``(K, 3)`` are unit vectors; a pose whose plane normal ``(K, 3)`` faces away
    from most selected points of view ``j`` (``x_j . n <= 0``) gets ``-1`` points in front. The
    score is that of ``E = [t]_x R`` at ``tau``.
    """
    poses = rotations.shape[0]
    fronts = np.full(poses, -1, dtype=np.int64)
    scores = np.full(poses, np.inf)
    index = np.nonzero(selected)[0]
    a = np.ascontiguousarray(x_i[index])
    b = np.ascontiguousarray(x_j[index])
    E = np.empty((3, 3))
    for k in range(poses):
        facing = 0
        for n in range(b.shape[0]):
            if b[n, 0] * normals[k, 0] + b[n, 1] * normals[k, 1] + b[n, 2] * normals[k, 2] > 0.0:
                facing += 1
        if 2 * facing < b.shape[0]:
            continue
        R = rotations[k]
        t = translations[k]
        fronts[k] = _count_in_front(R, t, a, b)
        for c in range(3):
            E[0, c] = -t[2] * R[1, c] + t[1] * R[2, c]
            E[1, c] = t[2] * R[0, c] - t[0] * R[2, c]
            E[2, c] = -t[1] * R[0, c] + t[0] * R[1, c]
        scores[k] = _msac_bounded(E, x_i, x_j, tau * tau, np.inf)
    return fronts, scores


def _pose_and_plane(
    U: FloatArray,
    V: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    tau: float,
    homography_limit: float,
    seed: int,
    homography_iterations: int,
    homography_refits: int,
) -> tuple[npt.NDArray[np.bool_], int, FloatArray, bool, npt.NDArray[np.bool_]]:
    """Inliers of ``U E0 V^T``, its chirality index, and a homography among those inliers.

    Returns ``(inliers, pose_index, H, found, homography_inliers)``: the Sampson inliers
    (``d < tau``), :func:`_chirality_index` on them (on every point when there are none), the
    homography ``x_i ~ H x_j`` of :mod:`carote.vision._homography_kernel` (random four-point
    samples of the inliers, seeded), whether one was found (at least 8 inliers and a usable
    sample), and the correspondences within ``homography_limit`` of it.
    """
    count = x_i.shape[0]
    inliers = _sampson_kernel._distances(U, V, x_i, x_j) < tau
    index = np.nonzero(inliers)[0]
    if index.size > 0:
        pose_index = _chirality_index(U, V, x_i[index], x_j[index])
    else:
        pose_index = _chirality_index(U, V, x_i, x_j)
    H = np.eye(3)
    h_inliers = np.zeros(count, dtype=np.bool_)
    if index.size < 8:
        return inliers, pose_index, H, False, h_inliers
    np.random.seed(seed)  # noqa: NPY002 - numba's own generator, seeded per call
    samples = np.empty((homography_iterations, 4), dtype=np.int64)
    for s in range(homography_iterations):
        k = 0
        while k < 4:
            candidate = np.random.randint(0, index.size)  # noqa: NPY002
            fresh = True
            for m in range(k):
                if samples[s, m] == candidate:
                    fresh = False
            if fresh:
                samples[s, k] = candidate
                k += 1
    a = np.ascontiguousarray(x_i[index])
    b = np.ascontiguousarray(x_j[index])
    H, found = _homography_kernel._homography_ransac(
        a, b, homography_limit, samples, homography_refits
    )
    if not found:
        return inliers, pose_index, H, False, h_inliers
    errors = _homography_kernel._errors_squared(H, np.linalg.inv(H), x_i, x_j)  # type: ignore[arg-type]
    limit2 = homography_limit * homography_limit
    for n in range(count):
        h_inliers[n] = errors[n] < limit2
    return inliers, pose_index, H, True, h_inliers


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loops (or load them from numba's cache) once per process."""
    if not _COMPILED:  # the kernels these loops call, compiled first
        _sampson_kernel.local_optimization_kernel()
        _five_point_kernel.compile_five_point()
        _homography_kernel.homography_kernel()
    return jit_in_place(
        globals(),
        (
            "_msac_bounded",
            "_inlier_count",
            "_factors",
            "_msac",
            "_derivatives",
            "_lm",
            "_local_optimization",
            "_sample",
            "_final_refinement",
            "_robust_essential",
            "_count_in_front",
            "_chirality_index",
            "_pose_and_plane",
            "_inliers_and_pose",
            "_plane_polish",
            "_pose_scores",
        ),
        _COMPILED,
    )


def robust_essential_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_robust_essential` (compiled, or loaded from numba's cache, first).

    Call it as ``kernel(x_i, x_j, TANGENT_BASIS, tau, confidence, seed, keep, min_iterations,
    max_iterations, lo_sigmas, clean_sigmas, final_rounds, scale_rounds)`` with C-contiguous
    float64 homogeneous points ``(N, 3)``.
    """
    return _compile()["_robust_essential"]


def pose_and_plane_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_pose_and_plane`.

    ``kernel(U, V, x_i, x_j, tau, homography_limit, seed, homography_iterations,
    homography_refits)`` returns ``(inliers, pose_index, H, found, homography_inliers)``.
    """
    return _compile()["_pose_and_plane"]


def plane_polish_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_plane_polish`.

    ``kernel(H, x_i, x_j, e_inliers, limit, iterations)`` returns ``(H, homography_inliers)``.
    """
    return _compile()["_plane_polish"]


def pose_scores_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_pose_scores`.

    ``kernel(rotations, translations, normals, x_i, x_j, selected, tau)`` returns
    ``(points_in_front, msac_scores)``.
    """
    return _compile()["_pose_scores"]


def final_refinement_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_final_refinement`.

    ``kernel(U, V, TANGENT_BASIS, x_i, x_j, sigma, clean_sigmas, final_rounds, scale_rounds)``
    returns ``(U, V)``.
    """
    return _compile()["_final_refinement"]


def inliers_and_pose_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_inliers_and_pose`: ``kernel(U, V, x_i, x_j, tau)``."""
    return _compile()["_inliers_and_pose"]
