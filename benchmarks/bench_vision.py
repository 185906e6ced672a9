"""Chapter 5: a Gauss-Newton iteration, pair refinements, the robust pair estimator, triplets.

The robust pair estimator runs beside PoseLib (its defaults and ``min_iterations = 20``) on the
same scene (100 points, 20 % outliers, 1 px noise, f = 800, both at 3 px);
``benchmarks/peers_vo.py`` compares their accuracy.
"""

from __future__ import annotations

import numpy as np

from carote.vision import PAIRS, data_matrix, refine_pair, refine_triplet, retract
from carote.vision.pair import _derivatives, _solve_spd
from carote.vision.robust_pair import estimate_pair
from carote.vision.synthetic import chessboard_sequence, random_scene
from harness import Case

scene = random_scene(n_points=100, pixel_noise=1.0, seed=3)
x_i, x_j = scene.matches(0, 1)
homogeneous_i = np.hstack([x_i, np.ones((100, 1))])
homogeneous_j = np.hstack([x_j, np.ones((100, 1))])
M = data_matrix(homogeneous_i, homogeneous_j)
factors = refine_pair(x_i, x_j).factors


def gauss_newton_iteration() -> object:
    """Cost, gradient and J^T M J at the estimate, the 5 x 5 solve and the retraction."""
    _, gradient, normal, _ = _derivatives(factors, M, False)
    step = _solve_spd(normal, -gradient)
    assert step is not None
    return retract(factors, step)


outlier_scene = random_scene(n_points=100, pixel_noise=1.0, outlier_fraction=0.2, seed=3)
outlier_i, outlier_j = outlier_scene.matches(0, 1)
CAMERA = {"model": "PINHOLE", "width": 640, "height": 480, "params": [800.0, 800.0, 320.0, 240.0]}
pixels_i, pixels_j = outlier_i * 800.0 + [320.0, 240.0], outlier_j * 800.0 + [320.0, 240.0]


_five_i = np.column_stack([outlier_i, np.ones(len(outlier_i))])
_five_j = np.column_stack([outlier_j, np.ones(len(outlier_j))])
_five_out = np.zeros((10, 3, 3))


def five_point() -> object:
    """One five-point solve (with the root polish) on the first five correspondences."""
    from carote.vision._five_point_kernel import five_point_kernel

    return five_point_kernel()(_five_i, _five_j, np.arange(5, dtype=np.int64), _five_out)


def poselib_pair(min_iterations: int = 1000) -> object:
    """PoseLib's LO-RANSAC and refinement at 3 px (x2 = view i, x1 = view j).

    ``min_iterations = 1000`` is PoseLib's default; ``20`` is as accurate on the benchmark
    scenes of ``peers_vo.py`` and several times faster.
    """
    import poselib

    options = {"max_epipolar_error": 3.0, "min_iterations": min_iterations}
    return poselib.estimate_relative_pose(pixels_j, pixels_i, CAMERA, CAMERA, options, {})


views = chessboard_sequence(pixel_noise=0.5, seed=1)
matches = views.triplet_matches(15, 18, 23)
linear = refine_triplet(matches, mode="unconstrained", max_iterations=0)
linear_start = {p: linear.pairs[p].E for p in PAIRS}

CASES = [
    Case("vision: one Gauss-Newton iteration, 100 points", gauss_newton_iteration, target_us=60.0),
    Case(
        "vision: refine_pair (algebraic, 8-point start)",
        lambda: refine_pair(x_i, x_j),
        target_us=1000.0,
    ),
    Case("vision: refine_pair (Sampson LM)", lambda: refine_pair(x_i, x_j, cost="sampson")),
    Case(
        "vision: hard triplet from the linear start",
        lambda: refine_triplet(matches, E_init=linear_start, mode="hard"),
        target_us=5000.0,
    ),
    Case("vision: hard triplet incl. initialization", lambda: refine_triplet(matches, mode="hard")),
    Case("vision: PoseLib estimate_relative_pose, 20 % outliers, 3 px", poselib_pair),
    Case(
        "vision: PoseLib estimate_relative_pose min_iterations 20, 20 % outliers, 3 px",
        lambda: poselib_pair(20),
    ),
    Case("vision: five-point solve (compiled, one sample)", five_point),
    Case(
        "vision: estimate_pair, 20 % outliers, 3 px",
        lambda: estimate_pair(outlier_i, outlier_j, threshold=3.0 / 800.0),
        peer="vision: PoseLib estimate_relative_pose min_iterations 20, 20 % outliers, 3 px",
    ),
]
