"""The compiled five-point solver and the LO-RANSAC built on it."""

from __future__ import annotations

import numpy as np
import pytest

from carote.vision.essential import TANGENT_BASIS, EssentialFactors, essential_from_pose, so3_exp
from carote.vision.synthetic import random_scene, relative_pose

pytest.importorskip("numba")


def _problem(rng: np.random.Generator, count: int = 20) -> tuple[np.ndarray, ...]:
    """Noise-free views ``X_i = R X_j + t`` of random points in front of both cameras."""
    R = so3_exp(rng.normal(0.0, 0.3, 3))
    t = rng.normal(size=3)
    X_j = np.column_stack([rng.uniform(-1.0, 1.0, (count, 2)), rng.uniform(3.0, 6.0, count)])
    X_i = X_j @ R.T + t
    E = essential_from_pose(R, t)
    return X_i / X_i[:, 2:], X_j / X_j[:, 2:], E / np.linalg.norm(E)


def _solve(x_i: np.ndarray, x_j: np.ndarray, picks: np.ndarray) -> np.ndarray:
    from carote.vision._five_point_kernel import MAX_SOLUTIONS, five_point_kernel

    out = np.zeros((MAX_SOLUTIONS, 3, 3))
    count = five_point_kernel()(x_i, x_j, picks.astype(np.int64), out)
    assert 0 <= count <= MAX_SOLUTIONS
    return out[:count]


def test_every_solution_is_an_essential_matrix_through_the_five_points() -> None:
    """x_i^T E x_j = 0 on the sample; singular values (1, 1, 0) / sqrt 2 to 1e-9."""
    rng = np.random.default_rng(20)
    total = 0
    for _ in range(200):
        x_i, x_j, _ = _problem(rng)
        picks = rng.choice(20, 5, replace=False)
        solutions = _solve(x_i, x_j, picks)
        total += len(solutions)
        for E in solutions:
            residuals = np.einsum("ni,ij,nj->n", x_i[picks], E, x_j[picks])
            assert np.abs(residuals).max() < 1e-9
            s = np.linalg.svd(E, compute_uv=False)
            assert s[0] - s[1] < 1e-9
            assert s[2] < 1e-9
            assert np.linalg.norm(E) == pytest.approx(1.0, abs=1e-12)
    # The degree-10 polynomial has an even number of real roots; on average about four.
    assert 2.0 < total / 200 < 10.0


def test_the_true_essential_matrix_is_among_the_solutions() -> None:
    """Noise-free data: one solution is the ground truth (up to sign) and fits all 20 points."""
    rng = np.random.default_rng(21)
    for _ in range(200):
        x_i, x_j, E_true = _problem(rng)
        solutions = _solve(x_i, x_j, rng.choice(20, 5, replace=False))
        gaps = [min(np.abs(E - E_true).max(), np.abs(E + E_true).max()) for E in solutions]
        best = solutions[int(np.argmin(gaps))]
        assert min(gaps) < 1e-8
        assert np.abs(np.einsum("ni,ij,nj->n", x_i, best, x_j)).max() < 1e-9


def test_a_sample_with_a_repeated_point_has_no_solution() -> None:
    """Four distinct correspondences leave a five-dimensional null space: nothing is returned."""
    x_i, x_j, _ = _problem(np.random.default_rng(22))
    assert len(_solve(x_i, x_j, np.array([0, 1, 2, 3, 3]))) == 0


def test_the_sampler_stops_by_the_confidence_rule() -> None:
    """More outliers need more samples; the count follows (1 - w^5)^k <= 1 - confidence."""
    from carote.vision._robust_essential_kernel import robust_essential_kernel

    kernel = robust_essential_kernel()
    samples = {}
    for outliers in (0.0, 0.4):
        scene = random_scene(100, 0.0, outliers, False, seed=23)
        a, b = (np.column_stack([x, np.ones(len(x))]) for x in scene.matches(0, 1))
        result = kernel(a, b, TANGENT_BASIS, 2.5e-3, 0.9999, 0, 3, 1, 5000, 2.0, 3)
        samples[outliers] = int(result[4])
        assert int(result[3]) >= 1
        R, t = relative_pose(scene.views[0], scene.views[1])
        E = essential_from_pose(R, t)
        found = EssentialFactors(result[0], result[1]).E
        assert min(np.abs(found - E).max(), np.abs(found + E).max()) < 1e-7
        w = float(np.mean(np.abs(np.einsum("ni,ij,nj->n", a, E, b)) < 1e-9))
        if outliers > 0.0:
            expected = int(np.ceil(np.log(1e-4) / np.log(1.0 - w**5)))
    # Noise-free and outlier-free: the first all-inlier sample ends the run.
    assert samples[0.0] == 1
    # With outliers the run ends at ceil(log(1e-4) / log(1 - w^5)) samples, w the inlier
    # fraction of the exact model (all inliers fit it exactly: no noise).
    assert samples[0.4] == expected
