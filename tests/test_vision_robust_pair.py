"""Robust relative pose (carote.vision.robust_pair): hypotheses, model selection, refinement."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carote.errors import ConfigurationError, DegenerateGeometryError
from carote.vision import rotation_error_deg, translation_error_deg
from carote.vision.essential import project_to_essential, retract
from carote.vision.pair import _sampson_derivatives, refine_sampson, sampson_distances
from carote.vision.robust_pair import estimate_pair, msac_score, noise_scale
from carote.vision.synthetic import random_scene, relative_pose

pytest.importorskip("cv2")

PIXEL = 1.0 / 800.0  # one pixel in normalized units at f = 800


def _homogeneous(x: np.ndarray) -> np.ndarray:
    return np.column_stack([x, np.ones(len(x))])


def _true_inliers(seed: int, outliers: float, planar: bool) -> np.ndarray:
    """Which correspondences of :func:`random_scene` kept their true observation (within 5 px)."""
    scene = random_scene(100, 1.0, outliers, planar, seed=seed)
    view = scene.views[1]
    projected = scene.camera.project((scene.points - view.C) @ view.R)
    return np.asarray(np.linalg.norm(projected - view.pixels, axis=1) < 5.0)


def test_sampson_gradient_and_jacobian_against_finite_differences() -> None:
    scene = random_scene(40, 1.0, 0.0, False, seed=3)
    a, b = (_homogeneous(x) for x in scene.matches(0, 1))
    R, t = relative_pose(scene.views[0], scene.views[1])
    from carote.vision.essential import essential_from_pose

    factors = retract(project_to_essential(essential_from_pose(R, t)), np.full(5, 0.01))
    weights = np.random.default_rng(0).uniform(0.2, 1.0, len(a))

    def cost(x: np.ndarray) -> float:
        d = sampson_distances(retract(factors, x), a, b)
        return float(0.5 * np.sum(weights * d * d) / weights.sum())

    value, gradient, normal = _sampson_derivatives(factors, a, b, weights)
    assert value == pytest.approx(cost(np.zeros(5)), rel=1e-12)
    h = 1e-6
    numeric = np.array([(cost(h * e) - cost(-h * e)) / (2 * h) for e in np.eye(5)])
    np.testing.assert_allclose(gradient, numeric, rtol=1e-5, atol=1e-12)

    # Gauss-Newton matrix J^T W J / sum w from finite differences of the signed residuals.
    def signed(x: np.ndarray) -> np.ndarray:
        f = retract(factors, x)
        return np.einsum("ij,jk,ik->i", a, f.E, b) / np.maximum(sampson_distances(f, a, b), 1e-300)

    def residuals(x: np.ndarray) -> np.ndarray:
        d = sampson_distances(retract(factors, x), a, b)
        return np.asarray(np.sign(signed(np.zeros(5))) * d)

    J = np.column_stack([(residuals(h * e) - residuals(-h * e)) / (2 * h) for e in np.eye(5)])
    np.testing.assert_allclose(normal, (J.T * weights) @ J / weights.sum(), rtol=1e-4, atol=1e-10)


@pytest.mark.parametrize("planar", [False, True])
def test_noise_free_scenes_are_recovered_exactly(planar: bool) -> None:
    scene = random_scene(60, 0.0, 0.0, planar, seed=11)
    x_i, x_j = scene.matches(0, 1)
    R_true, t_true = relative_pose(scene.views[0], scene.views[1])
    result = estimate_pair(x_i, x_j, threshold=2 * PIXEL)
    assert result.model == ("homography" if planar else "essential")
    assert rotation_error_deg(result.R, R_true) < 1e-4
    assert translation_error_deg(result.t, t_true) < 1e-3
    assert result.inliers.all()


@pytest.mark.parametrize("planar", [False, True])
def test_outliers_are_rejected_and_the_pose_is_accurate(planar: bool) -> None:
    """30 % outliers: the inlier set is close to the truth and the pose error stays small."""
    rotation, translation = [], []
    for seed in range(2000, 2010):
        scene = random_scene(100, 1.0, 0.3, planar, seed=seed)
        x_i, x_j = scene.matches(0, 1)
        R_true, t_true = relative_pose(scene.views[0], scene.views[1])
        result = estimate_pair(x_i, x_j, threshold=3 * PIXEL)
        truth = _true_inliers(seed, 0.3, planar)
        assert np.mean(result.inliers[truth]) > 0.85  # true inliers kept
        assert np.mean(result.inliers[~truth]) < 0.2  # outliers dropped
        assert result.model == ("homography" if planar else "essential")
        rotation.append(rotation_error_deg(result.R, R_true))
        translation.append(translation_error_deg(result.t, t_true))
    assert np.median(rotation) < (1.5 if planar else 1.0)
    assert np.median(translation) < (8.0 if planar else 3.0)


def test_the_result_is_repeatable_for_a_seed() -> None:
    x_i, x_j = random_scene(100, 1.0, 0.2, False, seed=5).matches(0, 1)
    first = estimate_pair(x_i, x_j, seed=4)
    second = estimate_pair(x_i, x_j, seed=4)
    np.testing.assert_array_equal(first.E, second.E)
    np.testing.assert_array_equal(first.inliers, second.inliers)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.0, 1e-2), min_size=1, max_size=30),
    st.floats(1e-4, 5e-3),
)
def test_msac_score_is_the_truncated_quadratic(distances: list[float], tau: float) -> None:
    d = np.array(distances)
    score = msac_score(d, tau)
    assert score <= len(d) * tau * tau + 1e-18
    assert score == pytest.approx(float(np.sum(np.where(d < tau, d * d, tau * tau))))
    assert msac_score(0.5 * d, tau) <= score  # closer points never score worse


@pytest.mark.parametrize("cut", [1.0, 2.0, 4.0])
def test_the_noise_scale_does_not_depend_on_the_threshold(cut: float) -> None:
    """Half-normal distances (sigma = 1 px) plus 20 % far outliers: sigma within 5 % at any cut."""
    rng = np.random.default_rng(0)
    distances = np.concatenate([np.abs(rng.normal(0.0, PIXEL, 400)), rng.uniform(0.02, 0.3, 100)])
    sigma = noise_scale(distances, cut * PIXEL)
    assert sigma is not None
    assert sigma == pytest.approx(PIXEL, rel=0.05)
    assert noise_scale(distances[:5], 1.0) is None  # too few distances


def test_clean_data_keep_every_correspondence_in_the_final_least_squares() -> None:
    """Without outliers the result is the least-squares Sampson fit of all the points."""
    scene = random_scene(100, 1.0, 0.0, False, seed=3004)  # trimming at 3 sigma would differ
    x_i, x_j = scene.matches(0, 1)
    result = estimate_pair(x_i, x_j, threshold=2 * PIXEL)
    a, b = _homogeneous(x_i), _homogeneous(x_j)
    optimum, _, _ = refine_sampson(result.factors, a, b, None, 1e-16, 100)
    assert abs(float(np.sum(optimum.E * result.E))) == pytest.approx(2.0, abs=1e-9)


def test_the_pose_hardly_depends_on_the_sampling_threshold() -> None:
    """The later stages run at the data's own noise level, not at the threshold given."""
    x_i, x_j = random_scene(100, 1.0, 0.2, False, seed=3002).matches(0, 1)
    poses = [estimate_pair(x_i, x_j, threshold=k * PIXEL) for k in (2.0, 3.0, 4.0)]
    for pose in poses[1:]:
        assert rotation_error_deg(pose.R, poses[0].R) < 0.05
        assert translation_error_deg(pose.t, poses[0].t) < 0.2


def test_bad_input() -> None:
    x_i, x_j = random_scene(30, 1.0, 0.0, False, seed=1).matches(0, 1)
    with pytest.raises(ConfigurationError, match="threshold"):
        estimate_pair(x_i, x_j, threshold=0.0)
    with pytest.raises(ConfigurationError, match="confidence"):
        estimate_pair(x_i, x_j, confidence=1.0)
    with pytest.raises(DegenerateGeometryError, match="at least 8"):
        estimate_pair(x_i[:7], x_j[:7])


@pytest.mark.parametrize("planar", [False, True])
def test_the_image_pipeline_rejects_outlier_matches_with_the_robust_estimator(
    monkeypatch: pytest.MonkeyPatch, planar: bool
) -> None:
    """Feature matches go through estimate_pair: outliers dropped; planar pairs give no starts."""
    from carote.vision import pipeline
    from carote.vision.camera import CameraModel

    scenes = iter(random_scene(100, 1.0, 0.2, planar, seed=seed) for seed in (2100, 2101, 2102))
    truths: list[np.ndarray] = []

    def matches(first: object, second: object, detector: str) -> tuple[np.ndarray, np.ndarray]:
        scene = next(scenes)
        truths.append(_true_inliers(2100 + len(truths), 0.2, planar))
        return scene.views[0].pixels, scene.views[1].pixels

    monkeypatch.setattr(pipeline, "match_features", matches)
    camera = CameraModel(random_scene(8, 0.0, 0.0, False, seed=0).camera.K, np.zeros(5))
    views = [pipeline._View(f"view{k}", None, None) for k in range(3)]
    kept, starts = pipeline._feature_matches(views, camera, "orb")
    assert (starts is None) == planar
    for p, truth in zip(kept, truths, strict=True):
        assert truth.sum() - 15 <= kept[p][0].shape[0] <= truth.sum() + 3  # about the true inliers


def test_the_plane_normal_picks_the_true_homography_twin() -> None:
    """Of the two poses a plane's homography leaves, the normal of the plane keeps the true one."""
    from carote.vision.ego_motion import _twin_facing

    errors = []
    for seed in range(2200, 2206):
        scene = random_scene(60, 0.3, 0.0, True, seed=seed)
        x_i, x_j = scene.matches(0, 1)
        R_true, t_true = relative_pose(scene.views[0], scene.views[1])
        in_j = (scene.points - scene.views[1].C) @ scene.views[1].R  # points in view j's frame
        centred = in_j - in_j.mean(axis=0)
        normal = np.linalg.svd(centred)[2][-1]
        chosen = _twin_facing(x_i, x_j, -normal, 2 * PIXEL)  # either sign
        assert chosen is not None
        errors.append(rotation_error_deg(chosen[0], R_true))
        assert translation_error_deg(chosen[1], t_true) < 5.0
    assert max(errors) < 1.0  # the other twin is 7-9 deg off on these scenes
