"""Relative pose against PoseLib and OpenCV, every method at its own best threshold (issue 16).

Four rows: general and planar scenes with 0 % and 20 % outliers (100 points, 1 px Gaussian noise,
f = 800, 640 x 480), 200 scenes per row by default (seeds 1000 onwards, the same scenes for every
method; ``--first-seed`` moves them, e.g. to tune on other scenes). Every robust method runs at each
inlier threshold of ``THRESHOLDS_PX`` and is reported at its best threshold per row (lowest median
rotation error; an exact tie, which a method whose result does not depend on the threshold
produces, goes to the threshold with the lower median time) and at the common threshold
``COMMON_PX``:

- CAROTE: :func:`carote.vision.robust_pair.estimate_pair` (compiled LO-RANSAC with its own
  five-point solver, MSAC score and adaptive stopping, local optimization, homography model
  selection, Sampson least squares on the manifold);
- PoseLib: ``estimate_relative_pose`` (LO-RANSAC with its five-point solver and bundle refinement)
  at each iteration setting of ``POSELIB_ITERATIONS`` (``min_iterations``, ``max_iterations``;
  its defaults force 1000 samples); "PoseLib best setting" is, per row, the most accurate of all
  settings and thresholds (median rotation error; settings within ``ACCURACY_TIE`` of it count
  as tied and the one with the lowest median CPU time wins), chosen on the scenes being
  reported, which favours the peer;
- OpenCV: ``findEssentialMat`` with USAC_MAGSAC, USAC_ACCURATE and RANSAC, then ``recoverPose``;
- refinement alone, from the same start: CAROTE's winning hypothesis after local optimization
  (``RobustPairResult.start``) refined on its inliers by PoseLib's ``refine_relative_pose``
  (default bundle options) and by CAROTE's final refinement (which is CAROTE's result).

All methods run interleaved on each scene so that their times per pair see the same machine load.
Reported per row and method: median rotation and translation-direction errors [deg], mAA(10 deg)
and the median wall and thread CPU times per pair [ms] (on a shared machine the CPU time is the
steadier of the two: a wall clock also counts the time other jobs hold the core, which grows
faster than linearly with the length of the call). A failed estimate counts as a 180 deg error.
``--skip NAME ...`` leaves methods out (OpenCV RANSAC costs 0.1-0.6 s per pair) and
``--no-three-view`` the three-view row, for quick runs.

The three-view row: rotation error against ground truth of the pair-wise (unconstrained) and the
hard-constrained triplet refinement, on synthetic chessboard triplets and on the real chessboard
images of ``tests/fixtures/opencv_chessboard`` (truth: OpenCV's calibration extrinsics).

The load average of the machine at the start and the end is printed and stored with the results.

Usage: ``python benchmarks/peers_vo.py [--scenes N] [--first-seed S] [--json FILE] [--skip ...]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import track
from rich.table import Table

from carote.vision import (
    PAIRS,
    maa,
    refine_triplet,
    rotation_error_deg,
    translation_error_deg,
)
from carote.vision.pair import choose_pose, sampson_distances
from carote.vision.robust_pair import RobustPairResult, estimate_pair
from carote.vision.synthetic import chessboard_sequence, random_scene, relative_pose

FOCAL = 800.0
PRINCIPAL = np.array([320.0, 240.0])
THRESHOLDS_PX = (0.5, 1.0, 2.0, 3.0, 4.0)
COMMON_PX = 2.0
CAMERA = {"model": "PINHOLE", "width": 640, "height": 480, "params": [FOCAL, FOCAL, 320.0, 240.0]}
FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "opencv_chessboard"

Pose = tuple[np.ndarray, np.ndarray]


def _pixels(x: np.ndarray) -> np.ndarray:
    return x[:, :2] * FOCAL + PRINCIPAL


def _poselib(
    min_iterations: int, max_iterations: int
) -> Callable[[np.ndarray, np.ndarray, float], Pose]:
    def run(x_i: np.ndarray, x_j: np.ndarray, threshold_px: float) -> Pose:
        import poselib

        options = {
            "max_epipolar_error": threshold_px,
            "min_iterations": min_iterations,
            "max_iterations": max_iterations,
        }
        # PoseLib: x2 ~ R x1 + t with x1 = view j, x2 = view i, i.e. X_i = R_ij X_j + t_ij.
        pose, _ = poselib.estimate_relative_pose(
            _pixels(x_j), _pixels(x_i), CAMERA, CAMERA, options, {}
        )
        return np.asarray(pose.R), np.asarray(pose.t)

    return run


#: PoseLib's ``RansacOptions`` iteration settings swept: ``(min_iterations, max_iterations)``.
#: ``(1000, 100000)`` are its defaults; its adaptive stopping (success probability 0.9999,
#: ``dyn_num_trials_mult = 3``) ends a run between the two.
POSELIB_ITERATIONS = ((1000, 100000), (100, 100000), (50, 100000), (20, 100000), (50, 200))
POSELIB_DEFAULT = "PoseLib min 1000 max 100000"
POSELIB_BEST = "PoseLib best setting"
#: Two PoseLib settings whose median rotation errors differ by less than this fraction count as
#: equally accurate; the faster one is then its best.
ACCURACY_TIE = 0.01


def _opencv(method: str) -> Callable[[np.ndarray, np.ndarray, float], Pose]:
    def run(x_i: np.ndarray, x_j: np.ndarray, threshold_px: float) -> Pose:
        import cv2

        E, mask = cv2.findEssentialMat(
            x_j, x_i, np.eye(3), method=getattr(cv2, method), prob=0.9999,
            threshold=threshold_px / FOCAL,
        )  # fmt: skip
        _, R, t, _ = cv2.recoverPose(E[:3], x_j, x_i, np.eye(3), mask=mask)
        return np.asarray(R), np.asarray(t).ravel()

    return run


def _carote(x_i: np.ndarray, x_j: np.ndarray, threshold_px: float) -> RobustPairResult:
    return estimate_pair(x_i, x_j, threshold=threshold_px / FOCAL)


def _poselib_refine(result: RobustPairResult, x_i: np.ndarray, x_j: np.ndarray) -> Pose:
    """PoseLib's refinement from CAROTE's start, on the start's inliers."""
    import poselib

    a = np.column_stack([x_i, np.ones(len(x_i))])
    b = np.column_stack([x_j, np.ones(len(x_j))])
    inliers = sampson_distances(result.start, a, b) < result.threshold
    if inliers.sum() < 6:
        inliers[:] = True
    R, t = choose_pose(result.start, a[inliers], b[inliers])
    start = poselib.CameraPose()
    start.R = R
    start.t = t
    pose, _ = poselib.refine_relative_pose(
        _pixels(x_j[inliers]), _pixels(x_i[inliers]), start, CAMERA, CAMERA, {}
    )
    return np.asarray(pose.R), np.asarray(pose.t)


ROBUST: dict[str, Callable[[np.ndarray, np.ndarray, float], Pose]] = {
    **{f"PoseLib min {lo} max {hi}": _poselib(lo, hi) for lo, hi in POSELIB_ITERATIONS},
    "OpenCV USAC_MAGSAC": _opencv("USAC_MAGSAC"),
    "OpenCV USAC_ACCURATE": _opencv("USAC_ACCURATE"),
    "OpenCV RANSAC": _opencv("RANSAC"),
}
REFINE = "PoseLib refine (CAROTE start)"
METHODS = (*ROBUST, "CAROTE", REFINE)
POSELIB_SETTINGS = tuple(name for name in ROBUST if name.startswith("PoseLib"))

#: Rotation error [deg], translation error [deg], wall time [s], CPU time of the thread [s].
Sample = tuple[float, float, float, float]


class _Clock:
    """Wall and thread CPU time since construction (CPU time is robust to a shared machine)."""

    def __init__(self) -> None:
        self.wall = time.perf_counter()
        self.cpu = time.thread_time()

    def elapsed(self) -> tuple[float, float]:
        return time.perf_counter() - self.wall, time.thread_time() - self.cpu


def _errors(pose: Pose, truth: Pose, elapsed: tuple[float, float]) -> Sample:
    return (
        rotation_error_deg(pose[0], truth[0]),
        translation_error_deg(pose[1], truth[1]),
        *elapsed,
    )


def _failed(elapsed: tuple[float, float]) -> Sample:
    return (180.0, 180.0, *elapsed)


def _scene(planar: bool, outliers: float, seed: int) -> dict[tuple[str, float], Sample]:
    """Every method at every threshold on one scene, interleaved."""
    scene = random_scene(100, 1.0, outliers, planar, seed=seed)
    truth = relative_pose(scene.views[0], scene.views[1])
    x_i, x_j = scene.matches(0, 1)
    x_i, x_j = np.ascontiguousarray(x_i), np.ascontiguousarray(x_j)
    samples: dict[tuple[str, float], Sample] = {}
    for threshold in THRESHOLDS_PX:
        for name, method in ROBUST.items():
            started = _Clock()
            try:
                pose = method(x_i, x_j, threshold)
                samples[name, threshold] = _errors(pose, truth, started.elapsed())
            except Exception:
                samples[name, threshold] = _failed(started.elapsed())
        started = _Clock()
        try:
            result = _carote(x_i, x_j, threshold)
        except Exception:
            samples["CAROTE", threshold] = _failed(started.elapsed())
            samples[REFINE, threshold] = _failed((0.0, 0.0))
            continue
        samples["CAROTE", threshold] = _errors((result.R, result.t), truth, started.elapsed())
        started = _Clock()
        try:
            pose = _poselib_refine(result, x_i, x_j)
            samples[REFINE, threshold] = _errors(pose, truth, started.elapsed())
        except Exception:
            samples[REFINE, threshold] = _failed(started.elapsed())
    return samples


def _summary(values: list[Sample], threshold: float) -> dict[str, float]:
    array = np.array(values)
    return {
        "threshold_px": threshold,
        "rotation_deg_median": float(np.median(array[:, 0])),
        "translation_deg_median": float(np.median(array[:, 1])),
        "maa_10deg": maa(array[:, 0], array[:, 1]),
        "time_ms_median": float(np.median(array[:, 2]) * 1e3),
        "cpu_ms_median": float(np.median(array[:, 3]) * 1e3),
    }


def pairwise(
    scenes: int, first_seed: int = 1000
) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """``rows[row][method]["best" | "common" | "<thr> px"]`` summaries (see module docstring)."""
    rows: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    cases = [(planar, outliers) for planar in (False, True) for outliers in (0.0, 0.2)]
    for planar, outliers in cases:
        label = f"{'planar' if planar else 'general'}, {int(outliers * 100)}% outliers"
        collected: dict[tuple[str, float], list[Sample]] = {}
        for seed in track(range(scenes), description=label, transient=True):
            for key, sample in _scene(planar, outliers, first_seed + seed).items():
                collected.setdefault(key, []).append(sample)
        row: dict[str, dict[str, dict[str, float]]] = {}
        for name in (*ROBUST, "CAROTE", REFINE):
            per = {thr: _summary(collected[name, thr], thr) for thr in THRESHOLDS_PX}
            best = min(per.values(), key=lambda s: (s["rotation_deg_median"], s["cpu_ms_median"]))
            row[name] = {"best": best, "common": per[COMMON_PX]}
            row[name].update({f"{thr} px": s for thr, s in per.items()})
        best_poselib = _poselib_best(row)
        row[POSELIB_BEST] = {
            "best": best_poselib,
            "common": row[str(best_poselib["setting"])]["common"],
        }
        rows[label] = row
    return rows


def _poselib_best(row: dict[str, dict[str, dict[str, float]]]) -> dict[str, float]:
    """PoseLib over every iteration setting and threshold: the most accurate, ties to the faster.

    Accuracy is the median rotation error; settings within :data:`ACCURACY_TIE` of the lowest
    count as tied and the one with the lowest median time among them is returned (with its
    setting under ``"setting"``).
    """
    candidates = [
        (name, summary)
        for name in POSELIB_SETTINGS
        if name in row
        for key, summary in row[name].items()
        if key.endswith(" px")
    ]
    lowest = min(s["rotation_deg_median"] for _, s in candidates)
    tied = [
        (n, s) for n, s in candidates if s["rotation_deg_median"] <= lowest * (1 + ACCURACY_TIE)
    ]
    name, summary = min(tied, key=lambda c: c[1]["cpu_ms_median"])
    return {**summary, "setting": name}  # type: ignore[dict-item]


def _triplet_rotations(
    matches: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]],
    truth: dict[tuple[int, int], np.ndarray],
) -> tuple[list[float], list[float]]:
    free = refine_triplet(matches, mode="unconstrained")
    hard = refine_triplet(matches, mode="hard")
    return (
        [rotation_error_deg(free.pairs[p].R, truth[p]) for p in PAIRS],
        [rotation_error_deg(hard.pairs[p].R, truth[p]) for p in PAIRS],
    )


def three_view(count: int = 16) -> dict[str, dict[str, float]]:
    """Pair-wise vs hard-constrained rotation errors [deg] on synthetic and real triplets."""
    from carote.experiments.vo import triplets

    views = chessboard_sequence(pixel_noise=0.5, seed=0)
    free_all: list[float] = []
    hard_all: list[float] = []
    for triplet in triplets(count, 30, 0):
        truth = {
            p: relative_pose(views.views[triplet[p[0] - 1]], views.views[triplet[p[1] - 1]])[0]
            for p in PAIRS
        }
        free, hard = _triplet_rotations(views.triplet_matches(*triplet), truth)
        free_all += free
        hard_all += hard
    out = {
        "synthetic": {
            "triplets": float(count),
            "rotation_deg_median_pairwise": float(np.median(free_all)),
            "rotation_deg_median_hard": float(np.median(hard_all)),
            "rotation_deg_max_pairwise": float(np.max(free_all)),
            "rotation_deg_max_hard": float(np.max(hard_all)),
        }
    }
    real = _real_triplets()
    if real is not None:
        out["real chessboard"] = real
    return out


def _real_triplets() -> dict[str, float] | None:
    try:
        import cv2

        from carote.vision.pipeline import triplet_from_images
    except ImportError:
        return None
    calibrated = [f"left{k:02d}.jpg" for k in (1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14)]
    storage = cv2.FileStorage(str(FIXTURES / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    extrinsics = storage.getNode("extrinsic_parameters").mat()
    storage.release()

    def board_rotation(name: str) -> np.ndarray:
        return np.asarray(cv2.Rodrigues(extrinsics[calibrated.index(name), :3])[0])

    free_all: list[float] = []
    hard_all: list[float] = []
    for names in (
        ("left01.jpg", "left02.jpg", "left03.jpg"),
        ("left06.jpg", "left07.jpg", "left08.jpg"),
    ):
        paths = [FIXTURES / n for n in names]
        camera = FIXTURES / "left_intrinsics.yml"
        free = triplet_from_images(paths, camera, (9, 6), mode="unconstrained").result
        hard = triplet_from_images(paths, camera, (9, 6), mode="hard").result
        for i, j in PAIRS:
            R_true = board_rotation(names[i - 1]) @ board_rotation(names[j - 1]).T
            free_all.append(rotation_error_deg(free.pairs[i, j].R, R_true))
            hard_all.append(rotation_error_deg(hard.pairs[i, j].R, R_true))
    return {
        "triplets": 2.0,
        "rotation_deg_median_pairwise": float(np.median(free_all)),
        "rotation_deg_median_hard": float(np.median(hard_all)),
        "rotation_deg_max_pairwise": float(np.max(free_all)),
        "rotation_deg_max_hard": float(np.max(hard_all)),
    }


def _write_atomically(path: Path, text: str) -> None:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(handle, "w") as stream:
        stream.write(text)
    os.replace(temporary, path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--first-seed", type=int, default=1000)
    parser.add_argument("--json", type=Path)
    parser.add_argument(
        "--skip",
        nargs="*",
        default=[],
        help="method names to leave out (quick tuning runs), e.g. 'OpenCV RANSAC'",
    )
    parser.add_argument("--no-three-view", action="store_true", help="skip the three-view row")
    args = parser.parse_args()
    for name in args.skip:
        ROBUST.pop(name)
    load_start = os.getloadavg()
    rows = pairwise(args.scenes, args.first_seed)
    table = Table(
        title=f"Relative pose, {args.scenes} scenes per row from seed {args.first_seed} "
        "(100 points, 1 px, f = 800); "
        f"best = lowest median rotation error over thresholds {THRESHOLDS_PX} px"
    )
    for column in (
        "scene",
        "method",
        "thr. [px]",
        "rot. [deg]",
        "trans. [deg]",
        "mAA(10)",
        "ms",
        "CPU ms",
    ):
        table.add_column(column)
    for label, row in rows.items():
        for name, summaries in row.items():
            for which in ("best", "common"):
                s = summaries[which]
                if name == POSELIB_BEST and which == "common":
                    continue
                shown = name if name != POSELIB_BEST else f"{name}: {s['setting']}"
                table.add_row(
                    label,
                    f"{shown} ({which})",
                    f"{s['threshold_px']:g}",
                    f"{s['rotation_deg_median']:.3f}",
                    f"{s['translation_deg_median']:.3f}",
                    f"{s['maa_10deg']:.3f}",
                    f"{s['time_ms_median']:.2f}",
                    f"{s['cpu_ms_median']:.2f}",
                )
        table.add_section()
    console = Console(width=150)
    console.print(table)
    triplet = {} if args.no_three_view else three_view()
    console.print("Three views, rotation error vs ground truth [deg]:", triplet)
    load = {"start": list(load_start), "end": list(os.getloadavg())}
    console.print("Load average (1, 5, 15 min) at start and end:", load)
    if args.json:
        payload = {
            "scenes": args.scenes,
            "first_seed": args.first_seed,
            "load_average": load,
            "pairwise": rows,
            "three_view": triplet,
        }
        _write_atomically(args.json, json.dumps(payload, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
