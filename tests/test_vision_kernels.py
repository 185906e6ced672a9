"""Compiled kernels of the robust pair estimator against their numpy references."""

from __future__ import annotations

import numpy as np
import pytest

from carote.vision.essential import (
    TANGENT_BASIS,
    EssentialFactors,
    essential_from_pose,
    project_to_essential,
    retract,
)
from carote.vision.pair import refine_sampson
from carote.vision.robust_pair import _homography, _homography_errors, estimate_pair, noise_scale
from carote.vision.synthetic import random_scene, relative_pose

pytest.importorskip("numba")


def _homogeneous(x: np.ndarray) -> np.ndarray:
    return np.column_stack([x, np.ones(len(x))])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_compiled_sampson_lm_matches_the_numpy_refinement(seed: int) -> None:
    """The estimator's compiled LM takes the steps of refine_sampson: the same E to rounding.

    Two steps from a start 0.02 off in every chart coordinate, where each step gains far more
    than the compiled loop's early-stop fraction, so both loops take exactly two.
    """
    from carote.vision._robust_essential_kernel import _compile

    scene = random_scene(60, 1.0, 0.0, seed % 2 == 0, seed=seed)
    a, b = (_homogeneous(x) for x in scene.matches(0, 1))
    R, t = relative_pose(scene.views[0], scene.views[1])
    start = retract(project_to_essential(essential_from_pose(R, t)), np.full(5, 0.02))
    reference, history, _ = refine_sampson(start, a, b, None, 1e-12, 2)
    assert history[0].cost - history[1].cost > 1e-6 * history[1].cost
    assert history[1].cost - history[2].cost > 1e-6 * history[2].cost
    U0, V0 = (np.ascontiguousarray(m) for m in (start.U, start.V))
    U, V = _compile()["_lm"](U0, V0, TANGENT_BASIS, a, b, 2)
    assert np.abs(EssentialFactors(U, V).E - start.E).max() > 1e-3
    np.testing.assert_allclose(EssentialFactors(U, V).E, reference.E, atol=1e-10)


def test_compiled_noise_scale_matches_the_truncated_mad() -> None:
    rng = np.random.default_rng(4)
    distances = np.abs(np.concatenate([rng.normal(0.0, 1e-3, 200), rng.uniform(0.0, 0.05, 40)]))
    sigma = 1.4826 * np.median(distances[distances < 5e-3])
    for _ in range(3):
        sigma = 1.4826 * np.median(distances[distances < 3.0 * sigma])
    assert noise_scale(distances, 5e-3) == pytest.approx(sigma, rel=1e-12)
    assert noise_scale(distances[:3], 5e-3) is None


@pytest.mark.parametrize("outliers", [0.0, 0.3])
def test_compiled_homography_recovers_the_plane_exactly(outliers: float) -> None:
    """Noise-free planar points: the RANSAC + DLT kernel returns the true homography."""
    rng = np.random.default_rng(5)
    H_true = np.array([[1.02, 0.03, 0.05], [-0.02, 0.98, -0.04], [0.01, -0.02, 1.0]])
    x_j = _homogeneous(rng.uniform(-0.4, 0.4, (80, 2)))
    mapped = x_j @ H_true.T
    x_i = mapped / mapped[:, 2:3]
    bad = rng.random(80) < outliers
    x_i[bad, :2] += rng.uniform(-0.1, 0.1, (int(bad.sum()), 2))
    from carote.vision._homography_kernel import homography_kernel

    samples = np.argsort(rng.random((30, 80)), axis=1)[:, :4].astype(np.int64)
    exact, found = homography_kernel()(x_i, x_j, 1.25 * 2.5e-3, samples, 2, 0.0)
    assert found
    np.testing.assert_allclose(exact / exact[2, 2], H_true, atol=1e-10)
    # After OpenCV's polish (LM with its own stopping tolerance).
    H = _homography(x_i, x_j, 2.5e-3)
    assert H is not None
    np.testing.assert_allclose(H / H[2, 2], H_true, atol=1e-6)
    assert np.array_equal(_homography_errors(H, x_i, x_j) < 1e-5, ~bad)


@pytest.mark.parametrize(("planar", "runs"), [(False, 1), (False, 2), (True, 1), (True, 2)])
def test_the_library_start_gives_the_exact_model_on_noise_free_data(
    planar: bool, runs: int
) -> None:
    """OpenCV's USAC start, then CAROTE's refinement: the exact pose without noise."""
    scene = random_scene(60, 0.0, 0.0, planar, seed=11)
    R, t = relative_pose(scene.views[0], scene.views[1])
    result = estimate_pair(*scene.matches(0, 1), runs=runs)
    E_true = project_to_essential(essential_from_pose(R, t)).E
    sign = np.sign(np.sum(result.E * E_true))
    np.testing.assert_allclose(sign * result.E, E_true, atol=1e-7)
    np.testing.assert_allclose(result.R, R, atol=1e-7)
