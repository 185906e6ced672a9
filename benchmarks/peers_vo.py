"""Relative-pose accuracy and speed against OpenCV and PoseLib (issue: ch. 5, comparison with peers).

Synthetic scenes (planar and non-planar; 100 points; 1 px noise at f = 800; 0 % and 20 % outliers),
50 scenes each. CAROTE refines with the Sampson cost (Cauchy IRLS with outliers) from its own start
(eight-point / homography twins; USAC start with outliers); OpenCV runs ``findEssentialMat``
(USAC_MAGSAC) and ``recoverPose``; PoseLib runs ``estimate_relative_pose`` (LO-RANSAC + LM).
Prints median rotation and translation-direction errors [deg], mAA(10 deg) and the median time per
pair, and the three-view comparison (pair-wise vs hard-constrained) on the chessboard sequence.

Usage: ``python benchmarks/peers_vo.py [--scenes N] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from carote.vision import (
    PAIRS,
    maa,
    refine_pair,
    refine_triplet,
    rotation_error_deg,
    translation_error_deg,
)
from carote.vision.synthetic import chessboard_sequence, random_scene, relative_pose


def _ours(x_i: np.ndarray, x_j: np.ndarray, outliers: bool) -> tuple[np.ndarray, np.ndarray]:
    result = refine_pair(x_i, x_j, cost="sampson", robust="cauchy" if outliers else "none")
    return result.R, result.t


def _opencv(x_i: np.ndarray, x_j: np.ndarray, outliers: bool) -> tuple[np.ndarray, np.ndarray]:
    import cv2

    E, _ = cv2.findEssentialMat(
        x_j, x_i, np.eye(3), method=cv2.USAC_MAGSAC, prob=0.999, threshold=1.0 / 800
    )
    _, R, t, _ = cv2.recoverPose(E[:3], x_j, x_i, np.eye(3))
    return R, t.ravel()


def _poselib(x_i: np.ndarray, x_j: np.ndarray, outliers: bool) -> tuple[np.ndarray, np.ndarray]:
    import poselib

    camera = {
        "model": "PINHOLE",
        "width": 640,
        "height": 480,
        "params": [800.0, 800.0, 320.0, 240.0],
    }
    to_pixels = lambda x: x * 800.0 + np.array([320.0, 240.0])  # noqa: E731
    # PoseLib: x2 ~ R x1 + t with x1 = view j, x2 = view i, i.e. exactly X_i = R_ij X_j + t_ij.
    pose, _ = poselib.estimate_relative_pose(
        to_pixels(x_j), to_pixels(x_i), camera, camera, {"max_epipolar_error": 1.0}, {}
    )
    return np.asarray(pose.R), np.asarray(pose.t)


METHODS = {"CAROTE": _ours, "OpenCV USAC_MAGSAC": _opencv, "PoseLib": _poselib}


def pairwise(scenes: int) -> dict[str, dict[str, float]]:
    rows: dict[str, dict[str, float]] = {}
    for planar in (False, True):
        for outliers in (0.0, 0.2):
            errors: dict[str, list[tuple[float, float, float]]] = {m: [] for m in METHODS}
            for seed in range(scenes):
                scene = random_scene(100, 1.0, outliers, planar, seed=1000 + seed)
                R_true, t_true = relative_pose(scene.views[0], scene.views[1])
                x_i, x_j = scene.matches(0, 1)
                for name, method in METHODS.items():
                    started = time.perf_counter()
                    try:
                        R, t = method(x_i, x_j, outliers > 0)
                        elapsed = time.perf_counter() - started
                        errors[name].append(
                            (
                                rotation_error_deg(R, R_true),
                                translation_error_deg(t, t_true),
                                elapsed,
                            )
                        )
                    except Exception:  # a failed estimate counts as a 180 deg error
                        errors[name].append((180.0, 180.0, time.perf_counter() - started))
            for name, values in errors.items():
                array = np.array(values)
                key = (
                    f"{'planar' if planar else 'general'}, {int(outliers * 100)}% outliers | {name}"
                )
                rows[key] = {
                    "rotation_deg_median": float(np.median(array[:, 0])),
                    "translation_deg_median": float(np.median(array[:, 1])),
                    "maa_10deg": maa(array[:, 0], array[:, 1]),
                    "time_ms_median": float(np.median(array[:, 2]) * 1e3),
                }
    return rows


def three_view(count: int = 16) -> dict[str, float]:
    from carote.experiments.vo import triplets

    views = chessboard_sequence(pixel_noise=0.5, seed=0)
    e_c, e_r, rot_free, rot_hard = [], [], [], []
    for triplet in triplets(count, 30, 0):
        matches = views.triplet_matches(*triplet)
        free = refine_triplet(matches, mode="unconstrained")
        hard = refine_triplet(matches, mode="hard")
        e_c.append(free.final.e_c / max(hard.final.e_c, 1e-300))
        e_r.append(free.final.e_r / max(hard.final.e_r, 1e-300))
        for p in PAIRS:
            R_true, _ = relative_pose(
                views.views[triplet[p[0] - 1]], views.views[triplet[p[1] - 1]]
            )
            rot_free.append(rotation_error_deg(free.pairs[p].R, R_true))
            rot_hard.append(rotation_error_deg(hard.pairs[p].R, R_true))
    return {
        "e_c_reduction_median": float(np.median(e_c)),
        "e_c_reduction_min": float(np.min(e_c)),
        "e_r_reduction_median": float(np.median(e_r)),
        "e_r_reduction_min": float(np.min(e_r)),
        "rotation_deg_median_pairwise": float(np.median(rot_free)),
        "rotation_deg_median_hard": float(np.median(rot_hard)),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=50)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rows = pairwise(args.scenes)
    table = Table(title=f"Relative pose, {args.scenes} scenes per row (100 points, 1 px, f = 800)")
    for column in (
        "scene | method",
        "rot. median [deg]",
        "trans. median [deg]",
        "mAA(10)",
        "time [ms]",
    ):
        table.add_column(column)
    for key, row in rows.items():
        table.add_row(
            key,
            f"{row['rotation_deg_median']:.3f}",
            f"{row['translation_deg_median']:.3f}",
            f"{row['maa_10deg']:.3f}",
            f"{row['time_ms_median']:.2f}",
        )
    console = Console(width=140)
    console.print(table)
    triplet = three_view()
    console.print("Three views (16 chessboard triplets), hard-constrained vs pair-wise:", triplet)
    if args.json:
        args.json.write_text(json.dumps({"pairwise": rows, "three_view": triplet}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
