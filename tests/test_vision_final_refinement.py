"""The robust pair estimator's final refinement: chirality, influence, and its compiled algebra."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carote.vision.essential import (
    TANGENT_BASIS,
    EssentialFactors,
    decompose,
    essential_from_pose,
    project_to_essential,
    retract,
    so3_exp,
)
from carote.vision.pair import sampson_distances
from carote.vision.synthetic import random_scene, relative_pose

pytest.importorskip("numba")


def _homogeneous(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.column_stack([x, np.ones(len(x))]))


def _kernels() -> dict:
    from carote.vision import _homography_kernel, _matrix3_kernel, _robust_essential_kernel

    return {
        **_matrix3_kernel.compile_matrix3(),
        **_homography_kernel._compile(),
        **_robust_essential_kernel._compile(),
    }


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return so3_exp(rng.normal(size=3))


@pytest.mark.parametrize("seed", range(5))
def test_compiled_poses_are_those_of_decompose(seed: int) -> None:
    """The four (R, t) of the compiled chirality step equal decompose's, in the same order."""
    rng = np.random.default_rng(seed)
    factors = EssentialFactors(_rotation(rng), _rotation(rng))
    pose = _kernels()["_pose"]
    for index, (R, t) in enumerate(decompose(factors)):
        R_k, t_k = pose(np.ascontiguousarray(factors.U), np.ascontiguousarray(factors.V), index)
        np.testing.assert_allclose(R_k, R, atol=1e-14)
        np.testing.assert_allclose(t_k, t, atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_closed_form_inverse_and_the_early_transfer_test(seed: int) -> None:
    """The adjugate inverse matches LAPACK's; skipping the backward transfer never changes a
    decision of the symmetric transfer test."""
    rng = np.random.default_rng(seed)
    H = np.eye(3) + 0.3 * rng.normal(size=(3, 3))
    kernels = _kernels()
    inverse, det = kernels["_inverse3"](H)
    np.testing.assert_allclose(det, np.linalg.det(H), rtol=1e-10, atol=1e-14)
    if abs(det) > 1e-3:
        np.testing.assert_allclose(inverse @ H, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(kernels["_product3"](H, inverse), H @ inverse, atol=1e-12)
        x_j = _homogeneous(rng.uniform(-0.5, 0.5, (40, 2)))
        mapped = x_j @ H.T
        x_i = _homogeneous(mapped[:, :2] / mapped[:, 2:3] + rng.normal(0.0, 0.01, (40, 2)))
        errors = kernels["_errors_squared"](H, inverse, x_i, x_j)
        for limit2 in (1e-5, 1e-4, float(np.median(errors))):
            decided = [kernels["_within_limit"](H, inverse, x_i, x_j, n, limit2) for n in range(40)]
            assert decided == list(errors < limit2)


def _residuals(factors: EssentialFactors, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    E = factors.E
    r = np.einsum("ni,ij,nj->n", a, E, b)
    ea = b @ E.T
    eb = a @ E
    return r / np.sqrt(ea[:, 0] ** 2 + ea[:, 1] ** 2 + eb[:, 0] ** 2 + eb[:, 1] ** 2)


def test_cook_distances_match_the_definition_on_a_finite_difference_jacobian() -> None:
    """``D_k = rho_k^2 h_k / (p s^2 (1 - h_k)^2)`` with the chart Jacobian by central differences."""
    scene = random_scene(40, 1.0, 0.0, False, seed=3)
    a, b = (_homogeneous(x) for x in scene.matches(0, 1))
    R, t = relative_pose(scene.views[0], scene.views[1])
    factors = retract(project_to_essential(essential_from_pose(R, t)), np.full(5, 1e-3))
    step = 1e-6
    J = np.column_stack(
        [
            (
                _residuals(retract(factors, step * e), a, b)
                - _residuals(retract(factors, -step * e), a, b)
            )
            / (2.0 * step)
            for e in np.eye(5)
        ]
    )
    rho = _residuals(factors, a, b)
    h = np.einsum("nk,kl,nl->n", J, np.linalg.inv(J.T @ J), J)
    s2 = float(rho @ rho) / (len(rho) - 5)
    expected = rho**2 / (5.0 * s2) * h / (1.0 - h) ** 2
    U, V = (np.ascontiguousarray(m) for m in (factors.U, factors.V))
    found = _kernels()["_cook_distances"](U, V, TANGENT_BASIS, a, b)
    np.testing.assert_allclose(found, expected, rtol=1e-6)


def _final(
    factors: EssentialFactors, a: np.ndarray, b: np.ndarray, cutoff: float = 1.0, least: int = 50
) -> tuple:
    from carote.vision._robust_essential_kernel import final_refinement_kernel

    U, V = (np.ascontiguousarray(m) for m in (factors.U, factors.V))
    return final_refinement_kernel()(U, V, TANGENT_BASIS, a, b, 1.25e-3, 5.0, 3, 3, cutoff, least)


@pytest.mark.parametrize("seed", [8, 9, 10, 11])
def test_a_point_behind_the_cameras_is_left_out_however_well_it_fits(seed: int) -> None:
    """A correspondence exactly on its epipolar line but behind both cameras is not fitted.

    On outlier-free data (every point kept) the result is then the fit without it, bit for bit
    (the planted zero distance moves the noise scale, which only decides the clean-data test).
    """
    scene = random_scene(60, 1.0, 0.0, False, seed=seed)
    a, b = (_homogeneous(x) for x in scene.matches(0, 1))
    R, t = relative_pose(scene.views[0], scene.views[1])
    start = project_to_essential(essential_from_pose(R, t))
    X_j = np.array([0.4, -0.3, -5.0])  # behind camera j, and behind camera i
    X_i = R @ X_j + t
    assert X_i[2] < 0.0
    planted_a = np.vstack([a, X_i / X_i[2]])
    planted_b = np.vstack([b, X_j / X_j[2]])
    assert sampson_distances(start, planted_a[-1:], planted_b[-1:])[0] < 1e-12
    U, V = _final(start, a, b)
    U_planted, V_planted = _final(start, planted_a, planted_b)
    np.testing.assert_array_equal(U_planted, U)
    np.testing.assert_array_equal(V_planted, V)


@pytest.mark.parametrize("seed", range(6))
def test_outlier_free_scenes_lose_no_point_to_the_influence_test(seed: int) -> None:
    """With Gaussian noise only no correspondence reaches Cook's distance 1: the result is the
    least squares on every point (the influence step is inert without outliers)."""
    scene = random_scene(100, 1.0, 0.0, False, seed=100 + seed)
    a, b = (_homogeneous(x) for x in scene.matches(0, 1))
    R, t = relative_pose(scene.views[0], scene.views[1])
    start = project_to_essential(essential_from_pose(R, t))
    U, V = _final(start, a, b)
    distances = _kernels()["_cook_distances"](U, V, TANGENT_BASIS, a, b)
    assert distances.max() < 1.0
    U_off, V_off = _final(start, a, b, cutoff=np.inf)
    np.testing.assert_array_equal(U, U_off)
    np.testing.assert_array_equal(V, V_off)


def test_an_influential_outlier_near_its_epipolar_line_is_dropped() -> None:
    """An outlier 2 px off its epipolar line, far from its true match, passes the distance and
    chirality tests but not the influence test; without that test it moves the pose."""
    scene = random_scene(100, 1.0, 0.0, False, seed=21)
    a, b = (_homogeneous(x) for x in scene.matches(0, 1))
    R, t = relative_pose(scene.views[0], scene.views[1])
    truth = project_to_essential(essential_from_pose(R, t))
    # A point in a corner of view j, matched to a point at the other side of view i (f = 800,
    # 640 x 480: |x| < 0.4, |y| < 0.3) on its true epipolar line, moved 2 px off the line: in
    # front of both cameras and within 3 sigma, yet wrong.
    q = np.array([-0.38, -0.28, 1.0])
    line = truth.E @ q
    normal = line[:2] / np.hypot(line[0], line[1])
    direction = np.array([-normal[1], normal[0]])
    foot = -line[2] * normal / np.hypot(line[0], line[1])
    p = np.array([*(foot + 0.35 * direction - 2.5e-3 * normal), 1.0])
    assert abs(p[0]) < 0.4
    assert abs(p[1]) < 0.3
    planted_a = np.vstack([a, p])
    planted_b = np.vstack([b, q])
    kept = _final(truth, a, b)
    with_test = _final(truth, planted_a, planted_b)
    without_test = _final(truth, planted_a, planted_b, cutoff=np.inf)
    influence = _kernels()["_cook_distances"](
        without_test[0], without_test[1], TANGENT_BASIS, planted_a, planted_b
    )
    assert influence[-1] > 1.0
    assert influence[:-1].max() < 1.0

    def gap(result: tuple) -> float:
        return float(np.abs(EssentialFactors(*result).E - EssentialFactors(*kept).E).max())

    # Equal to the fit without the outlier up to the LM's early stop (a step gaining < 1e-6).
    assert gap(with_test) < 1e-6
    assert gap(without_test) > 100.0 * gap(with_test)


@pytest.mark.parametrize("count", [12, 20, 40])
def test_few_points_skip_the_influence_test(count: int) -> None:
    """Below 50 points the cut would drop inliers (mean leverage 5 / N): the test is skipped.

    Some of these outlier-free scenes do have a point of Cook's distance above 1; the refinement
    then equals the one with the test switched off, bit for bit.
    """
    crossed = 0
    for seed in range(8):
        scene = random_scene(count, 1.0, 0.0, False, seed=200 + seed)
        a, b = (_homogeneous(x) for x in scene.matches(0, 1))
        R, t = relative_pose(scene.views[0], scene.views[1])
        start = project_to_essential(essential_from_pose(R, t))
        U, V = _final(start, a, b)
        crossed += int(_kernels()["_cook_distances"](U, V, TANGENT_BASIS, a, b).max() > 1.0)
        U_off, V_off = _final(start, a, b, cutoff=np.inf)
        np.testing.assert_array_equal(U, U_off)
        np.testing.assert_array_equal(V, V_off)
    if count <= 20:
        assert crossed > 0  # the situation the skip is for does arise


def test_the_refit_screen_keeps_a_dominant_plane_and_skips_a_minor_one() -> None:
    """``refit_fraction``: a plane holding most points is re-fitted as with 0 (same H, bit for
    bit); a best sample holding fewer than the fraction is returned as sampled."""
    from carote.vision._homography_kernel import homography_kernel

    rng = np.random.default_rng(12)
    H_true = np.array([[1.02, 0.03, 0.05], [-0.02, 0.98, -0.04], [0.01, -0.02, 1.0]])
    x_j = _homogeneous(rng.uniform(-0.4, 0.4, (80, 2)))
    mapped = x_j @ H_true.T
    x_i = np.ascontiguousarray(mapped / mapped[:, 2:3])
    x_i[:, :2] += rng.normal(0.0, 1e-3, (80, 2))
    samples = np.argsort(rng.random((30, 80)), axis=1)[:, :4].astype(np.int64)
    kernel = homography_kernel()
    always, _ = kernel(x_i, x_j, 2.5e-3, samples, 2, 0.0)
    screened, _ = kernel(x_i, x_j, 2.5e-3, samples, 2, 0.25)
    np.testing.assert_array_equal(screened, always)
    # 30 of the 80 points on the plane, the first sample among them: its support (3/8) is under
    # the fraction asked (1/2), so it comes back unrefitted; without the screen it is refitted.
    x_i[30:, :2] = rng.uniform(-0.4, 0.4, (50, 2))
    samples[0] = (0, 1, 2, 3)
    sampled, _ = kernel(x_i, x_j, 2.5e-3, samples, 0, 0.0)
    skipped, _ = kernel(x_i, x_j, 2.5e-3, samples, 2, 0.5)
    refitted, _ = kernel(x_i, x_j, 2.5e-3, samples, 2, 0.0)
    np.testing.assert_array_equal(skipped, sampled)
    assert not np.array_equal(refitted, sampled)
    np.testing.assert_allclose(refitted / refitted[2, 2], H_true, atol=1e-2)
