"""Compiled LO-RANSAC for the essential matrix: five-point samples, MSAC, local optimization.

:func:`_robust_essential` does steps 1-3 of :mod:`carote.vision.robust_pair` in machine code, so
that no Python runs per hypothesis, and :func:`_estimate` adds the plane screen, step 4 and the
chirality test in the same call:

1. *Sampling.* Five distinct correspondences per sample (numba's generator, seeded), solved by
   :mod:`carote.vision._five_point_kernel`; every solution is scored by the truncated quadratic
   (MSAC) loss ``sum_k min(d_k^2, tau^2)`` of its Sampson distances, the sum abandoned as soon as
   it exceeds the worst of the kept scores (a model that cannot enter the kept set costs only
   the points it took to tell). The ``keep`` best hypotheses of distinct basins are kept (two
   unit-norm essential matrices with ``|<E_a, E_b>| > SAME_BASIN`` count as one basin; the better
   stays). The run stops when ``(1 - w^5)^k <= 1 - confidence`` after ``k`` samples, with ``w``
   the inlier fraction of the best hypothesis (at least ``min_iterations``, at most
   ``max_iterations`` samples), as in PoseLib and OpenCV.
2. *Ranking* of the kept hypotheses by a short local optimization at ``tau`` (inlier selection
   and Levenberg-Marquardt on the Sampson residuals, :mod:`carote.vision._sampson_kernel`).
3. *Local optimization at the data's scale* ``LO_SIGMAS sigma`` (``sigma`` from the best ranked
   hypothesis's distances) from it and the kept hypotheses that score better there.
4. *Final refinement*: least squares on the inliers of ``3 sigma`` (every point when none lies
   beyond ``CLEAN_DATA_SIGMAS sigma``) in front of both cameras, ``sigma`` renewed each round,
   then without the points of Cook's distance above a cut.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray
from carote.vision import _five_point_kernel, _homography_kernel, _matrix3_kernel, _sampson_kernel

__all__ = [
    "ESSENTIAL",
    "NO_HYPOTHESIS",
    "PLANE_CANDIDATE",
    "SAME_BASIN",
    "essential_result_kernel",
    "estimate_kernel",
    "final_refinement_kernel",
    "plane_polish_kernel",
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


def _tangent_rows(U: FloatArray, V: FloatArray, basis: FloatArray, out: FloatArray) -> None:
    """``out[l] = vec(U B_l V^T)`` ``(5, 9)``: the chart's tangents ``dE/dx_l`` (eq. 5.11), row-major.

    Written out (no matrix-product calls): at 3 x 3 a library call costs more than its flops.
    """
    for k in range(5):
        for r in range(3):
            ub0 = U[r, 0] * basis[k, 0, 0] + U[r, 1] * basis[k, 1, 0] + U[r, 2] * basis[k, 2, 0]
            ub1 = U[r, 0] * basis[k, 0, 1] + U[r, 1] * basis[k, 1, 1] + U[r, 2] * basis[k, 2, 1]
            ub2 = U[r, 0] * basis[k, 0, 2] + U[r, 1] * basis[k, 1, 2] + U[r, 2] * basis[k, 2, 2]
            for c in range(3):
                out[k, 3 * r + c] = ub0 * V[c, 0] + ub1 * V[c, 1] + ub2 * V[c, 2]


def _entry_rows(E: FloatArray, x_i: FloatArray, x_j: FloatArray, rows: FloatArray) -> None:
    """Per correspondence ``n``: ``rows[n, :9] = d rho_n / d vec(E)`` and ``rows[n, 9] = rho_n``.

    With ``a = E x_j``, ``b = E^T x_i``, ``r = x_i^T a``, ``s = a_1^2 + a_2^2 + b_1^2 + b_2^2``
    and ``rho = r / sqrt(s)``, the derivative is the rank-two matrix
    ``d rho / dE = u x_j^T - x_i w^T`` with ``u = x_i / sqrt(s) - (rho / s) (a_1, a_2, 0)`` and
    ``w = (rho / s) (b_1, b_2, 0)``.
    """
    for n in range(x_i.shape[0]):
        p0, p1, p2 = x_i[n, 0], x_i[n, 1], x_i[n, 2]
        q0, q1, q2 = x_j[n, 0], x_j[n, 1], x_j[n, 2]
        a0, a1, _, b0, b1, r, s = _sampson_kernel._epipolar(E, p0, p1, p2, q0, q1, q2)
        inv = 1.0 / math.sqrt(s)
        rho = r * inv
        f2 = rho * inv * inv
        u0 = p0 * inv - f2 * a0
        u1 = p1 * inv - f2 * a1
        u2 = p2 * inv
        w0 = f2 * b0
        w1 = f2 * b1
        rows[n, 0] = u0 * q0 - w0 * p0
        rows[n, 1] = u0 * q1 - w1 * p0
        rows[n, 2] = u0 * q2
        rows[n, 3] = u1 * q0 - w0 * p1
        rows[n, 4] = u1 * q1 - w1 * p1
        rows[n, 5] = u1 * q2
        rows[n, 6] = u2 * q0 - w0 * p2
        rows[n, 7] = u2 * q1 - w1 * p2
        rows[n, 8] = u2 * q2
        rows[n, 9] = rho


def _derivatives(
    U: FloatArray,
    V: FloatArray,
    basis: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    gradient: FloatArray,
    normal: FloatArray,
) -> float:
    """Cost ``1/(2N) sum rho^2``, gradient ``(5,)`` and Gauss-Newton matrix ``(5, 5)`` in the chart.

    Per correspondence the derivative ``g = d rho / d vec(E)`` (9,) is cheaper than the five chart
    derivatives (:func:`_entry_rows`); with ``rho`` as a tenth column, one matrix product of the
    ``(N, 10)`` rows with themselves gives ``sum g g^T``, ``sum g rho`` and ``sum rho^2`` at
    once, and they are mapped to the chart, ``J = T g`` with the rows ``T_l = vec(U B_l V^T)``
    of the tangent basis ``B_l`` (:func:`_tangent_rows`).
    """
    E = _sampson_kernel._essential(U, V)
    tangents = np.empty((5, 9))
    _tangent_rows(U, V, basis, tangents)
    count = x_i.shape[0]
    rows = np.empty((count, 10))
    _entry_rows(E, x_i, x_j, rows)
    moments = np.dot(rows.T, rows)  # (10, 10)
    scale = 1.0 / count
    TG = np.zeros((5, 9))
    for k in range(5):
        for m in range(9):
            acc = 0.0
            for c in range(9):
                acc += tangents[k, c] * moments[c, m]
            TG[k, m] = acc
    for k in range(5):
        total = 0.0
        for m in range(9):
            total += tangents[k, m] * moments[m, 9]
        gradient[k] = total * scale
        for c in range(5):
            acc = 0.0
            for m in range(9):
                acc += TG[k, m] * tangents[c, m]
            normal[k, c] = acc * scale
    return float(0.5 * moments[9, 9] * scale)


def _lm(
    U: FloatArray,
    V: FloatArray,
    basis: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    max_iterations: int,
) -> tuple[FloatArray, FloatArray]:
    """Levenberg-Marquardt on the Sampson residuals, stopped once a step gains < ``RELATIVE_GAIN``.

    The iteration of the numpy reference :func:`carote.vision.pair.refine_sampson` (same chart,
    damping and acceptance) with one more stopping rule: a step that lowers the cost by less than a fraction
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
            turn_U = _sampson_kernel._so3_exp(
                step[0] * _INV_SQRT2, step[1] * _INV_SQRT2, 0.5 * step[2]
            )
            turn_V = _sampson_kernel._so3_exp(
                step[3] * _INV_SQRT2, step[4] * _INV_SQRT2, -0.5 * step[2]
            )
            trial_U = _matrix3_kernel._product3(U, turn_U)
            trial_V = _matrix3_kernel._product3(V, turn_V)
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

    The score is :func:`carote.vision.robust_pair.msac_score` of the result at ``threshold``.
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
    scale_rounds: int,
) -> tuple[FloatArray, FloatArray, float, int, int, float]:
    """Steps 1-3 of the module docstring.

    Returns ``(U, V, score, hypotheses, samples, sigma)``: the winner after local optimization,
    its MSAC score at the last local optimization's threshold, how many hypotheses were kept,
    how many samples were drawn and the noise scale of the winner's distances (``-1`` when
    undefined). ``hypotheses`` is 0 when no sample gave an essential matrix.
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
        return U_best, V_best, np.inf, 0, samples, -1.0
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
        return U_best, V_best, np.inf, 0, samples, -1.0
    # Step 2: a short local optimization at tau (one round, SHORT_LO_ITERATIONS steps) ranks
    # the kept basins; the best one's distances give the noise scale.
    best_score = np.inf
    for h in range(usable):
        U, V, score = _local_optimization(
            starts_U[h], starts_V[h], basis, x_i, x_j, tau, 1, SHORT_LO_ITERATIONS
        )
        if score < best_score:
            best_score = score
            U_best = U
            V_best = V
    # Step 3: the full local optimization at the data's own scale.
    sigma = _sampson_kernel._noise_scale(
        _sampson_kernel._distances(U_best, V_best, x_i, x_j), tau, scale_rounds
    )
    if sigma <= 0.0:  # too few points within tau for a scale: at tau itself
        U_best, V_best, best_score = _local_optimization(
            U_best, V_best, basis, x_i, x_j, tau, 4, 10
        )
    else:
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
    return U_best, V_best, best_score, usable, samples, sigma


def _cook_distances(
    U: FloatArray, V: FloatArray, basis: FloatArray, x_i: FloatArray, x_j: FloatArray
) -> FloatArray:
    """Cook's distance of each correspondence in the Sampson least squares at ``(U, V)``.

    ``D_k = rho_k^2 / (p s^2) h_k / (1 - h_k)^2`` with ``p = 5`` chart coordinates, the residual
    variance ``s^2 = sum rho^2 / (N - p)`` and the leverage ``h_k = J_k (J^T J)^-1 J_k^T`` of
    the chart Jacobian's row ``J_k = T g_k`` (:func:`_entry_rows`, :func:`_tangent_rows`): how
    far the fit would move, in units of its own uncertainty, without that point (Cook 1977).
    ``N > p`` points are expected; a point of leverage 1 gets an infinite distance.
    """
    count = x_i.shape[0]
    E = _sampson_kernel._essential(U, V)
    tangents = np.empty((5, 9))
    _tangent_rows(U, V, basis, tangents)
    rows = np.empty((count, 10))
    _entry_rows(E, x_i, x_j, rows)
    J = np.empty((count, 5))
    for n in range(count):
        for k in range(5):
            acc = 0.0
            for m in range(9):
                acc += tangents[k, m] * rows[n, m]
            J[n, k] = acc
    normal = np.dot(J.T, J)
    inverse = np.empty((5, 5))
    unit = np.zeros(5)
    for k in range(5):
        unit[:] = 0.0
        unit[k] = 1.0
        inverse[:, k] = _sampson_kernel._solve(normal, unit)
    variance = 0.0
    for n in range(count):
        variance += rows[n, 9] * rows[n, 9]
    variance /= max(count - 5, 1)
    out = np.empty(count)
    for n in range(count):
        h = 0.0
        for k in range(5):
            acc = 0.0
            for m in range(5):
                acc += inverse[k, m] * J[n, m]
            h += J[n, k] * acc
        if h >= 1.0 or variance <= 0.0:
            out[n] = np.inf
            continue
        out[n] = rows[n, 9] * rows[n, 9] / (5.0 * variance) * h / ((1.0 - h) * (1.0 - h))
    return out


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
    cook_cutoff: float,
    cook_min_points: int,
) -> tuple[FloatArray, FloatArray]:
    """Step 4: least squares on the inliers of ``3 sigma`` in front of both views, then influence.

    Each round renews ``sigma``, selects the correspondences within ``3 sigma`` (every one when
    none lies beyond ``clean_sigmas sigma``) that triangulate in front of both cameras for the
    present pose (a point behind a camera is no inlier, however close to its epipolar line),
    and refits; the rounds stop early when the selection repeats (LM would return its input).
    Then, when at least ``cook_min_points`` are fitted, the points whose Cook's distance
    exceeds ``cook_cutoff`` (:func:`_cook_distances`) are dropped and the fit repeated once: an
    outlier that happens to lie near its epipolar line passes every distance test but pulls the
    fit far more than an inlier would. With few points every point carries a large share of
    the leverage (``p / N`` on average) and inliers cross the cut too, so the test is skipped.
    """
    count = x_i.shape[0]
    previous = np.empty(0, dtype=np.int64)
    selected = np.zeros(count, dtype=np.bool_)
    for _ in range(final_rounds):
        distances = _sampson_kernel._distances(U, V, x_i, x_j)
        updated = _sampson_kernel._noise_scale(distances, 3.0 * sigma, scale_rounds)
        if updated <= 0.0:
            break
        sigma = updated
        clean = distances.max() < clean_sigmas * sigma
        for n in range(count):
            selected[n] = clean or distances[n] < 3.0 * sigma
        chosen = np.nonzero(selected)[0]
        R, t = _pose(U, V, _chirality_index(U, V, x_i[chosen], x_j[chosen]))
        for n in range(count):
            selected[n] = selected[n] and _in_front(R, t, x_i, x_j, n)
        index = np.nonzero(selected)[0]
        if index.size < 6:
            break
        if index.size == previous.size and np.all(index == previous):
            break  # the same points as the last round: LM would return its result
        previous = index
        U, V = _lm(U, V, basis, x_i[index], x_j[index], 10)
    if previous.size >= max(cook_min_points, 6):
        a = np.ascontiguousarray(x_i[previous])
        b = np.ascontiguousarray(x_j[previous])
        influence = _cook_distances(U, V, basis, a, b)
        keep = np.nonzero(influence <= cook_cutoff)[0]
        if 6 <= keep.size < previous.size:
            U, V = _lm(U, V, basis, a[keep], b[keep], 10)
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


def _in_front(R: FloatArray, t: FloatArray, x_i: FloatArray, x_j: FloatArray, n: int) -> bool:
    """Whether correspondence ``n`` triangulates with positive depths in both views.

    Depths as :func:`carote.vision.essential.triangulate_depths`: ``lambda_i x_i ~= lambda_j
    R x_j + t`` by the 2 x 2 normal equations of the point (``X_i = R X_j + t``).
    """
    p0, p1, p2 = x_i[n, 0], x_i[n, 1], x_i[n, 2]
    r0 = R[0, 0] * x_j[n, 0] + R[0, 1] * x_j[n, 1] + R[0, 2] * x_j[n, 2]
    r1 = R[1, 0] * x_j[n, 0] + R[1, 1] * x_j[n, 1] + R[1, 2] * x_j[n, 2]
    r2 = R[2, 0] * x_j[n, 0] + R[2, 1] * x_j[n, 1] + R[2, 2] * x_j[n, 2]
    a11 = p0 * p0 + p1 * p1 + p2 * p2
    a12 = -(p0 * r0 + p1 * r1 + p2 * r2)
    a22 = r0 * r0 + r1 * r1 + r2 * r2
    b1 = p0 * t[0] + p1 * t[1] + p2 * t[2]
    b2 = -(r0 * t[0] + r1 * t[1] + r2 * t[2])
    det = a11 * a22 - a12 * a12
    if det == 0.0:
        return False
    return bool((a22 * b1 - a12 * b2) / det > 0.0 and (a11 * b2 - a12 * b1) / det > 0.0)


def _count_in_front(R: FloatArray, t: FloatArray, x_i: FloatArray, x_j: FloatArray) -> int:
    """Points with positive depths in both views for ``X_i = R X_j + t`` (:func:`_in_front`)."""
    front = 0
    for n in range(x_i.shape[0]):
        if _in_front(R, t, x_i, x_j, n):
            front += 1
    return front


def _pose(U: FloatArray, V: FloatArray, index: int) -> tuple[FloatArray, FloatArray]:
    """Pose ``index`` of :func:`carote.vision.essential.decompose` (``R``, unit ``t``).

    The four are ``(R_a, t), (R_a, -t), (R_b, t), (R_b, -t)`` with ``t = U e_3``,
    ``R_a = U W^T V^T`` and ``R_b = U W V^T``, ``W`` the rotation by +90 deg about z.
    """
    sign = 1.0 if index < 2 else -1.0  # R_a: U W^T = (-u_2, u_1, u_3); R_b: (u_2, -u_1, u_3)
    R = np.empty((3, 3))
    for r in range(3):
        w0 = -sign * U[r, 1]
        w1 = sign * U[r, 0]
        for c in range(3):
            R[r, c] = w0 * V[c, 0] + w1 * V[c, 1] + U[r, 2] * V[c, 2]
    t = np.empty(3)
    direction = 1.0 if index % 2 == 0 else -1.0
    for r in range(3):
        t[r] = direction * U[r, 2]
    return R, t


def _chirality_index(U: FloatArray, V: FloatArray, x_i: FloatArray, x_j: FloatArray) -> int:
    """Index in :func:`carote.vision.essential.decompose` of the pose with most points in front."""
    best = 0
    best_count = -1
    for k in range(4):
        R, t = _pose(U, V, k)
        front = _count_in_front(R, t, x_i, x_j)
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


def _plane_screen(
    U: FloatArray,
    V: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    tau: float,
    homography_limit: float,
    seed: int,
    homography_iterations: int,
    homography_refits: int,
    refit_fraction: float,
) -> tuple[npt.NDArray[np.bool_], FloatArray, bool, npt.NDArray[np.bool_]]:
    """Inliers of ``U E0 V^T`` and a homography among them (step 5's screen).

    Returns ``(inliers, H, found, homography_inliers)``: the Sampson inliers (``d < tau``), the
    homography ``x_i ~ H x_j`` of :mod:`carote.vision._homography_kernel` (random four-point
    samples of the inliers, seeded; re-fitted only when its best sample holds
    ``refit_fraction`` of them), whether one was found (at least 8 inliers and a usable
    sample), and the correspondences within ``homography_limit`` of it.
    """
    count = x_i.shape[0]
    inliers = _sampson_kernel._distances(U, V, x_i, x_j) < tau
    index = np.nonzero(inliers)[0]
    H = np.eye(3)
    h_inliers = np.zeros(count, dtype=np.bool_)
    if index.size < 8:
        return inliers, H, False, h_inliers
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
        a, b, homography_limit, samples, homography_refits, refit_fraction
    )
    if not found:
        return inliers, H, False, h_inliers
    errors = _homography_kernel._errors_squared(H, np.linalg.inv(H), x_i, x_j)  # type: ignore[arg-type]
    limit2 = homography_limit * homography_limit
    for n in range(count):
        h_inliers[n] = errors[n] < limit2
    return inliers, H, True, h_inliers


def _essential_result(
    U: FloatArray,
    V: FloatArray,
    basis: FloatArray,
    x_i: FloatArray,
    x_j: FloatArray,
    tau: float,
    sigma: float,
    clean_sigmas: float,
    final_rounds: int,
    scale_rounds: int,
    cook_cutoff: float,
    cook_min_points: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """Steps 4 and 6 for an essential-matrix model: ``(U, V, R, t, inliers)``.

    The final refinement (:func:`_final_refinement`, skipped when ``sigma`` is undefined), the
    ``tau`` inliers of the refined model and the pose chosen by chirality on them.
    """
    if sigma > 0.0:
        U, V = _final_refinement(
            U, V, basis, x_i, x_j, sigma, clean_sigmas, final_rounds, scale_rounds, cook_cutoff,
            cook_min_points,
        )  # fmt: skip
    inliers, index = _inliers_and_pose(U, V, x_i, x_j, tau)
    R, t = _pose(U, V, index)
    return U, V, R, t, inliers


#: :func:`_estimate`'s outcomes.
NO_HYPOTHESIS = 0
ESSENTIAL = 1
PLANE_CANDIDATE = 2


def _estimate(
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
    cook_cutoff: float,
    cook_min_points: int,
    homography_limit: float,
    homography_iterations: int,
    homography_refits: int,
    prescreen_support: float,
) -> tuple[
    int,
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    npt.NDArray[np.bool_],
    float,
    int,
    float,
    FloatArray,
    npt.NDArray[np.bool_],
]:
    """Steps 1-4 and 6 of :mod:`carote.vision.robust_pair` in one call, up to the plane test.

    Steps 1-3 (:func:`_robust_essential`), then the plane screen (:func:`_plane_screen`,
    re-fitting the best homography only when it holds half of what the screen asks). When
    fewer than ``prescreen_support`` of the inliers lie off the homography the scene may be
    planar and the outcome is :data:`PLANE_CANDIDATE` (the caller polishes the homography and
    decides); otherwise the final refinement (:func:`_final_refinement`) and the chirality
    test follow and the outcome is :data:`ESSENTIAL`.

    Returns ``(outcome, U_start, V_start, U, V, R, t, inliers, score, hypotheses, sigma, H,
    homography_inliers)``: the locally optimized winner, the refined factors, the pose and the
    ``tau`` inliers of the refined model (for a plane candidate the start's, with ``R, t``
    undefined), the winner's MSAC score, the kept hypotheses, the noise scale, the homography
    and its inliers.
    """
    count = x_i.shape[0]
    U_start, V_start, score, hypotheses, _, sigma = _robust_essential(
        x_i, x_j, basis, tau, confidence, seed, keep, min_iterations, max_iterations,
        lo_sigmas, scale_rounds,
    )  # fmt: skip
    R = np.eye(3)
    t = np.zeros(3)
    if hypotheses == 0:
        empty = np.zeros(count, dtype=np.bool_)
        return (
            NO_HYPOTHESIS, U_start, V_start, U_start, V_start, R, t, empty, score, 0, sigma,
            np.eye(3), empty,
        )  # fmt: skip
    inliers, H, found, h_inliers = _plane_screen(
        U_start, V_start, x_i, x_j, tau, homography_limit, seed, homography_iterations,
        homography_refits, 0.5 * (1.0 - prescreen_support),
    )  # fmt: skip
    support = 0
    parallax = 0
    for n in range(count):
        if inliers[n]:
            support += 1
            if not h_inliers[n]:
                parallax += 1
    if found and parallax < prescreen_support * max(support, 1):
        return (
            PLANE_CANDIDATE, U_start, V_start, U_start, V_start, R, t, inliers, score,
            hypotheses, sigma, H, h_inliers,
        )  # fmt: skip
    U, V, R, t, inliers = _essential_result(
        U_start, V_start, basis, x_i, x_j, tau, sigma, clean_sigmas, final_rounds, scale_rounds,
        cook_cutoff, cook_min_points,
    )  # fmt: skip
    return (
        ESSENTIAL, U_start, V_start, U, V, R, t, inliers, score, hypotheses, sigma, H,
        h_inliers,
    )  # fmt: skip


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loops (or load them from numba's cache) once per process."""
    if not _COMPILED:  # the kernels these loops call, compiled first
        _matrix3_kernel.compile_matrix3()
        _sampson_kernel.noise_scale_kernel()
        _five_point_kernel.compile_five_point()
        _homography_kernel.homography_kernel()
    return jit_in_place(
        globals(),
        (
            "_msac_bounded",
            "_inlier_count",
            "_factors",
            "_msac",
            "_tangent_rows",
            "_entry_rows",
            "_derivatives",
            "_lm",
            "_local_optimization",
            "_sample",
            "_robust_essential",
            "_in_front",
            "_count_in_front",
            "_pose",
            "_chirality_index",
            "_cook_distances",
            "_final_refinement",
            "_plane_screen",
            "_inliers_and_pose",
            "_essential_result",
            "_estimate",
            "_plane_polish",
            "_pose_scores",
        ),
        _COMPILED,
    )


def robust_essential_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_robust_essential` (compiled, or loaded from numba's cache, first).

    Call it as ``kernel(x_i, x_j, TANGENT_BASIS, tau, confidence, seed, keep, min_iterations,
    max_iterations, lo_sigmas, scale_rounds)`` with C-contiguous float64 homogeneous points
    ``(N, 3)``.
    """
    return _compile()["_robust_essential"]


def estimate_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_estimate`, arguments and results as documented there."""
    return _compile()["_estimate"]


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

    ``kernel(U, V, TANGENT_BASIS, x_i, x_j, sigma, clean_sigmas, final_rounds, scale_rounds,
    cook_cutoff, cook_min_points)`` returns ``(U, V)``.
    """
    return _compile()["_final_refinement"]


def essential_result_kernel() -> Callable[..., tuple[Any, ...]]:
    """The compiled :func:`_essential_result`, arguments and results as documented there."""
    return _compile()["_essential_result"]
