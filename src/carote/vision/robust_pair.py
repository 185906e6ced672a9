"""Robust relative pose of two views: hypotheses, model selection, local optimization (section 5.2.4).

The pair refinement of :func:`carote.vision.refine_pair` needs a start close to the solution and
a set of correspondences free of gross outliers. :func:`estimate_pair` provides both:

1. *Hypotheses.* LO-RANSAC with CAROTE's own compiled five-point solver (Nistér's method,
   :mod:`carote.vision._five_point_kernel`): random five-point samples, every solution scored by
   the truncated quadratic (MSAC) loss of its Sampson distances, ``sum_k min(d_k^2, tau^2)`` with
   ``tau`` the inlier threshold (abandoned as soon as it exceeds the worst kept score), and the
   ``keep`` best hypotheses of distinct basins kept. The run stops when ``(1 - w^5)^k <= 1 -
   confidence`` after ``k`` samples (``w`` the best hypothesis's inlier fraction; at least
   :data:`MIN_SAMPLER_ITERATIONS`, at most :data:`MAX_SAMPLER_ITERATIONS`), the rule of PoseLib
   and OpenCV.
2. *Ranking.* A short Levenberg-Marquardt run on the Sampson residuals of each kept
   hypothesis's inliers at ``tau``, in the chart of eq. 5.11 (retraction eq. 5.15), ranks them.
3. *Local optimization at the data's own scale.* The noise level ``sigma`` of the best ranked
   hypothesis's distances is estimated (:func:`noise_scale`, a truncated MAD that does not
   depend on ``tau``), and the full local optimization (LM alternating with inlier re-selection,
   ``d_k < LO_SIGMAS sigma``, until the inlier set stops changing) runs from it and from the
   kept hypotheses that score better at that threshold (at ``tau`` itself when too few points
   give a scale). The result then hardly depends on the threshold given: ``tau`` only has to
   admit the inliers. A sampling threshold of several ``sigma`` otherwise lets the local
   optimization settle on a model that fits a few outliers close to their epipolar lines.
4. *Final refinement.* Least squares on the Sampson distances of the inliers of ``3 sigma``,
   ``sigma`` re-estimated and the inliers re-selected each round (stopping when they repeat);
   when no distance lies beyond :data:`CLEAN_DATA_SIGMAS` ``sigma`` the data look outlier-free
   and every correspondence is kept (plain least squares, the maximum-likelihood estimate for
   Gaussian noise). Two tests no distance can make follow: a correspondence that triangulates
   behind either camera for the present pose is left out (an outlier can lie on its epipolar
   line by chance, but then it is as likely behind a camera as in front), and after the rounds
   the points whose Cook's distance (the fit's displacement without the point, in units of the
   fit's own uncertainty) exceeds :data:`COOK_CUTOFF` are dropped and the fit repeated (with at
   least :data:`COOK_MIN_POINTS` points). A random outlier within ``3 sigma`` of its line is
   rare (under one a pair at 20 % outliers), but one far from the other points can move the
   translation direction by degrees.
5. *Model selection (planar degeneracy).* A homography is sought among the essential matrix's
   inliers (four-point RANSAC with the usual stopping rule, DLT re-fits). When fewer than
   :data:`PARALLAX_SUPPORT` of them lie off it (little plane-and-parallax support; the plain DLT
   fit screens at :data:`PRESCREEN_SUPPORT`, then the fit polished by Levenberg-Marquardt on the
   transfer error decides), the scene is planar: an essential matrix then has spare freedom that
   fits outliers and ignores the planarity, so the pose comes from the homography's
   decomposition instead, the twin with the most points in front (then the lower MSAC score)
   being kept.
6. The pose ``(R, t)`` is chosen by chirality on the final inliers.

Speed: for a scene that is not nearly planar, steps 1-4 and 6 are one compiled call
(:func:`carote.vision._robust_essential_kernel.estimate_kernel`; numba): no Python runs per
hypothesis, and Python only validates the input and builds the result. A plane candidate's
homography polish, twin choice and (if it is no plane after all) final refinement are compiled
too (:mod:`carote.vision._homography_kernel`), around OpenCV's ``decomposeHomographyMat``. The
Levenberg-Marquardt iterations are those of the numpy reference
:func:`carote.vision.pair.refine_sampson`, stopped early once a step gains less than a fraction
``1e-6`` of the cost. Timings against PoseLib: ``docs/vo_peers.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import ConfigurationError, DegenerateGeometryError
from carote.validation import FloatArray
from carote.vision import _points
from carote.vision._homography_kernel import homography_kernel, transfer_lm_kernel
from carote.vision._robust_essential_kernel import (
    ESSENTIAL,
    NO_HYPOTHESIS,
    essential_result_kernel,
    estimate_kernel,
    plane_polish_kernel,
    pose_scores_kernel,
)
from carote.vision._sampson_kernel import noise_scale_kernel
from carote.vision.essential import (
    TANGENT_BASIS,
    EssentialFactors,
    essential_from_pose,
    project_to_essential,
)

__all__ = ["RobustPairResult", "estimate_pair", "msac_score", "noise_scale"]

Model = Literal["essential", "homography"]

#: Homography inlier threshold relative to the essential one: the chi-square quantiles (95 %) of
#: two and one degrees of freedom, sqrt(5.99 / 3.84).
HOMOGRAPHY_THRESHOLD_RATIO = 1.25
#: The scene is taken as planar when fewer than this fraction of the essential matrix's inliers
#: lie off the homography (the plane-and-parallax support).
PARALLAX_SUPPORT = 0.25
#: The compiled search's plain-DLT homography screens scenes first: only when fewer than this
#: fraction of the inliers lie off it is the homography polished and the test above applied.
PRESCREEN_SUPPORT = 0.5
#: Cap on the four-point samples of the homography search (see :func:`_homography`).
HOMOGRAPHY_ITERATIONS = 30
#: Inlier re-selections and re-fits (DLT + LM) after the homography's RANSAC.
HOMOGRAPHY_REFITS = 2
#: Rounds of inlier re-selection and least squares in the final refinement.
FINAL_ROUNDS = 3
#: Repeats of the truncated MAD in :func:`noise_scale`.
SCALE_ROUNDS = 3
#: Threshold of the second local optimization, in units of the estimated noise ``sigma``.
LO_SIGMAS = 2.0
#: The final refinement keeps every correspondence when none lies this many ``sigma`` out.
CLEAN_DATA_SIGMAS = 5.0
#: After the final least squares, points whose Cook's distance exceeds this are dropped and the
#: fit repeated (1 is the customary cut for an influential observation) ...
COOK_CUTOFF = 1.0
#: ... when at least this many points are fitted (10 per chart coordinate): with fewer, the mean
#: leverage ``5 / N`` is high and inliers cross the cut (at N = 15, outlier-free: median rotation
#: error 1.78 deg with the test against 1.59 without).
COOK_MIN_POINTS = 50
#: Multiplier of the sampler's adaptive sample count (the stopping rule's count times this), as
#: PoseLib's ``dyn_num_trials_mult``: 1 stops as soon as the confidence is met.
SAMPLER_RUNS = 1
#: Fewest samples of the five-point sampler, whatever the stopping rule says: the best of a few
#: samples is rarely in the basin of the best fit when the inlier fraction is first misjudged.
MIN_SAMPLER_ITERATIONS = 10
#: Cap on the samples of the five-point sampler.
MAX_SAMPLER_ITERATIONS = 5000


@dataclass(frozen=True)
class RobustPairResult:
    """Robustly estimated relative pose between views ``i`` and ``j`` (``X_i = R X_j + t``).

    Attributes:
        E: Essential matrix, ``||E|| = sqrt(2)``.
        R: Rotation ``R_ij``.
        t: Unit translation ``t_ij`` (chirality-checked sign).
        factors: ``E = U E0 V^T``.
        inliers: Correspondences whose final Sampson distance is below the threshold ``(N,)``.
        model: Which hypothesis family the winner came from (``"essential"`` or ``"homography"``).
        start: The winning hypothesis after local optimization, before the final refinement (for
            the homography model, the chosen decomposition itself).
        score: MSAC score of the winner before the final refinement, at the threshold of the
            last local optimization (``LO_SIGMAS sigma``, or ``tau`` when no scale could be
            estimated) [normalized units squared].
        hypotheses: Number of hypotheses of distinct basins kept from the sampler and locally
            optimized (at most ``keep``).
        threshold: The inlier threshold ``tau`` [normalized image units].
    """

    E: FloatArray
    R: FloatArray
    t: FloatArray
    factors: EssentialFactors
    inliers: npt.NDArray[np.bool_]
    model: Model
    start: EssentialFactors
    score: float
    hypotheses: int
    threshold: float


def msac_score(distances: FloatArray, threshold: float) -> float:
    """``sum_k min(d_k^2, tau^2)``: the truncated quadratic loss of MSAC (Torr and Zisserman).

    Args:
        distances: Sampson distances ``(N,)`` [normalized image units].
        threshold: Inlier threshold ``tau`` [normalized image units].
    """
    return float(np.minimum(distances * distances, threshold * threshold).sum())


def _homography(
    x_i: FloatArray, x_j: FloatArray, threshold: float, seed: int = 0
) -> FloatArray | None:
    """Robust homography ``x_i ~ H x_j``: RANSAC (:data:`HOMOGRAPHY_ITERATIONS`), then re-fits.

    The points given are the essential matrix's inliers, and a plane only matters when it holds
    most of them (:data:`PARALLAX_SUPPORT`), so a short search suffices: with three quarters of
    the points on the plane, 30 four-point samples miss it with probability ``(1 - 0.75^4)^30``
    (about 1e-5). The samples are solved by the normalized DLT and scored by their inliers
    (:func:`_homography_errors` below ``HOMOGRAPHY_THRESHOLD_RATIO tau``); the best is re-fitted
    by the normalized DLT on its inliers :data:`HOMOGRAPHY_REFITS` times (compiled loops,
    :mod:`carote.vision._homography_kernel`) and polished once by OpenCV's DLT + LM on the
    final inliers. ``None`` when no sample is usable.
    """
    draws = np.random.default_rng(seed).random((HOMOGRAPHY_ITERATIONS, x_i.shape[0]))
    samples = np.ascontiguousarray(np.argsort(draws, axis=1)[:, :4], dtype=np.int64)
    H, found = homography_kernel()(
        np.ascontiguousarray(x_i),
        np.ascontiguousarray(x_j),
        HOMOGRAPHY_THRESHOLD_RATIO * threshold,
        samples,
        HOMOGRAPHY_REFITS,
        0.0,
    )
    if not found:
        return None
    return _polish_homography(np.asarray(H), x_i, x_j, threshold)


def _polish_homography(
    H: FloatArray, x_i: FloatArray, x_j: FloatArray, threshold: float
) -> FloatArray:
    """Levenberg-Marquardt on the transfer error of the inliers of ``H`` (compiled).

    The decomposition's pose is only as good as ``H``; the plain DLT is not the best fit. The
    inliers are those within ``HOMOGRAPHY_THRESHOLD_RATIO threshold``; with fewer than 8, ``H``
    is returned unchanged. (The refinement OpenCV's ``findHomography`` applies after its DLT.)
    """
    inliers = _homography_errors(H, x_i, x_j) < HOMOGRAPHY_THRESHOLD_RATIO * threshold
    if inliers.sum() < 8:
        return H
    refined: FloatArray = transfer_lm_kernel()(
        H, np.ascontiguousarray(x_i[inliers]), np.ascontiguousarray(x_j[inliers]), 20
    )
    return refined


def _homography_errors(H: FloatArray, x_i: FloatArray, x_j: FloatArray) -> FloatArray:
    """Approximate geometric distances [normalized units]: symmetric transfer error over 2."""
    forward = x_j @ H.T
    backward = x_i @ np.linalg.inv(H).T
    squared = np.sum((forward[:, :2] / forward[:, 2:3] - x_i[:, :2]) ** 2, axis=1) + np.sum(
        (backward[:, :2] / backward[:, 2:3] - x_j[:, :2]) ** 2, axis=1
    )
    errors: FloatArray = np.sqrt(0.25 * squared)
    return errors


def _homography_poses(
    H: FloatArray, x_i: FloatArray, x_j: FloatArray
) -> list[tuple[int, FloatArray, FloatArray]]:
    """``(points in front, R, t)`` of each decomposition of ``H`` with the scene in front of ``j``."""
    decomposition = _decompose_homography(H)
    if decomposition is None:
        return []
    rotations, translations, normals = decomposition
    fronts, _ = pose_scores_kernel()(
        rotations, translations, normals, x_i, x_j, np.ones(x_i.shape[0], dtype=bool), 1.0
    )
    return [
        (int(fronts[k]), rotations[k], translations[k])
        for k in range(fronts.shape[0])
        if fronts[k] >= 0
    ]


def _decompose_homography(H: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """OpenCV's decomposition of ``H``: rotations, unit translations, normals (zero baselines out)."""
    import cv2

    count, rotations, translations, normals = cv2.decomposeHomographyMat(H, np.eye(3))
    keep = []
    for k in range(count):
        norm = float(np.linalg.norm(translations[k]))
        if norm >= 1e-9:
            keep.append((rotations[k], np.asarray(translations[k]).ravel() / norm, normals[k]))
    if not keep:
        return None
    return (
        np.ascontiguousarray([np.asarray(r, dtype=np.float64) for r, _, _ in keep]),
        np.ascontiguousarray([t for _, t, _ in keep], dtype=np.float64),
        np.ascontiguousarray([np.asarray(n, dtype=np.float64).ravel() for _, _, n in keep]),
    )


def _homography_twin(
    H: FloatArray, x_i: FloatArray, x_j: FloatArray, h_inliers: npt.NDArray[np.bool_], tau: float
) -> tuple[FloatArray, FloatArray] | None:
    """The pose of ``H``'s decomposition: most homography inliers in front, then lowest MSAC.

    Decompositions within ``max(1, front // 20)`` points of the most in front count as tied;
    among those the one whose essential matrix ``[t]_x R`` scores lowest (MSAC at ``tau`` over
    every correspondence) wins. ``None`` when no decomposition has the plane facing view ``j``.
    """
    decomposition = _decompose_homography(H)
    if decomposition is None:
        return None
    rotations, translations, normals = decomposition
    fronts, scores = pose_scores_kernel()(
        rotations, translations, normals, x_i, x_j, h_inliers, tau
    )
    if fronts.max() < 0:
        return None
    front = int(fronts.max())
    tied = np.nonzero(fronts >= front - max(1, front // 20))[0]
    best = int(tied[np.argmin(scores[tied])])
    return rotations[best], translations[best]


def noise_scale(distances: FloatArray, threshold: float) -> float | None:
    """Robust noise level ``sigma`` of the inliers' Sampson distances [normalized units].

    Starts from ``1.4826 median(d_k)`` over the distances within ``tau`` (the MAD about zero) and
    repeats it over those within ``3 sigma``: a sampling threshold of one or two ``sigma`` cuts the
    distances' half-normal distribution short and biases the first value low; the repeats remove
    that bias and the dependence on ``tau``. ``None`` when fewer than 6 distances are in range.
    """
    sigma = float(
        noise_scale_kernel()(
            np.ascontiguousarray(distances, dtype=np.float64), threshold, SCALE_ROUNDS
        )
    )
    return sigma if sigma > 0.0 else None


def estimate_pair(
    x_i: npt.ArrayLike,
    x_j: npt.ArrayLike,
    threshold: float = 2.5e-3,
    confidence: float = 0.9999,
    seed: int = 0,
    keep: int = 3,
    runs: int | None = None,
) -> RobustPairResult:
    """Robust relative pose from normalized correspondences with outliers (module docstring).

    Args:
        x_i: Matched normalized points ``(N, 2)`` (or homogeneous ``(N, 3)``) of view ``i``.
        x_j: The same points in view ``j``; ``x_i^T E x_j = 0``.
        threshold: Inlier threshold ``tau`` on the Sampson distance [normalized image units]
            (2.5e-3 is 2 px at f = 800) of the sampler, the first local optimization, the
            reported inliers and the model selection; the later stages use the noise level
            estimated from the data.
        confidence: Success probability asked of the sampler's stopping rule, in ``(0, 1)``.
        seed: Seed of the five-point sampler and of the homography search.
        keep: How many hypotheses of distinct basins the sampler keeps for the local
            optimization (the best-scored ones).
        runs: Multiplier of the stopping rule's sample count (default :data:`SAMPLER_RUNS`):
            ``runs`` independent runs' worth of samples, i.e. confidence ``1 - (1 -
            confidence)^runs``.

    Raises:
        DegenerateGeometryError: Fewer than 8 correspondences, collinear points, or no hypothesis.
    """
    tau = check.scalar("threshold", threshold, minimum=0.0, strict=True)
    prob = check.scalar("confidence", confidence, minimum=0.0, strict=True)
    if prob >= 1.0:
        raise ConfigurationError(f"confidence must lie in (0, 1), got {prob}")
    count = int(check.scalar("keep", keep, minimum=1))
    a, b = _points.pair(x_i, x_j, 8)
    sampler_runs = SAMPLER_RUNS if runs is None else int(check.scalar("runs", runs, minimum=1))
    limit = HOMOGRAPHY_THRESHOLD_RATIO * tau
    # Steps 1-4 and 6 in one compiled call, unless the scene may be planar (step 5 here then).
    (outcome, U_start, V_start, U, V, R, t, inliers, score, hypotheses, sigma, H,
     h_inliers) = estimate_kernel()(
        a, b, TANGENT_BASIS, tau, 1.0 - (1.0 - prob) ** sampler_runs, int(seed), count,
        MIN_SAMPLER_ITERATIONS, MAX_SAMPLER_ITERATIONS, LO_SIGMAS, CLEAN_DATA_SIGMAS,
        FINAL_ROUNDS, SCALE_ROUNDS, COOK_CUTOFF, COOK_MIN_POINTS, limit, HOMOGRAPHY_ITERATIONS,
        HOMOGRAPHY_REFITS, PRESCREEN_SUPPORT,
    )  # fmt: skip
    if outcome == NO_HYPOTHESIS:
        raise DegenerateGeometryError("no essential matrix explains the correspondences x_i, x_j")
    start = EssentialFactors(U_start, V_start)
    score = float(score)
    if outcome == ESSENTIAL:
        factors = EssentialFactors(U, V)
        return RobustPairResult(
            factors.E, R, t, factors, inliers, "essential", start, score, int(hypotheses), tau
        )
    # A plane candidate: the polished homography decides (the plain DLT fit only screened).
    support = max(int(inliers.sum()), 1)
    H, h_inliers = plane_polish_kernel()(np.asarray(H), a, b, inliers, limit, 20)
    parallax = int(np.count_nonzero(inliers & ~h_inliers))
    if parallax < PARALLAX_SUPPORT * support:
        twin = _homography_twin(np.asarray(H), a, b, h_inliers, tau)
        if twin is not None:
            R, t = twin
            factors = project_to_essential(essential_from_pose(R, t))
            return RobustPairResult(
                factors.E, R, t, factors, h_inliers, "homography", factors, score,
                int(hypotheses), tau,
            )  # fmt: skip
    # No plane after all: the same final refinement and pose as the compiled call's.
    U, V, R, t, inliers = essential_result_kernel()(
        U_start, V_start, TANGENT_BASIS, a, b, tau, sigma, CLEAN_DATA_SIGMAS, FINAL_ROUNDS,
        SCALE_ROUNDS, COOK_CUTOFF, COOK_MIN_POINTS,
    )  # fmt: skip
    factors = EssentialFactors(U, V)
    return RobustPairResult(
        factors.E, R, t, factors, inliers, "essential", start, score, int(hypotheses), tau
    )
