"""From images to refined three-view geometry: corners or features, then :func:`refine_triplet`.

Chessboard corners are labelled by the board itself (:mod:`carote.vision.chessboard`), so the
``k``-th corner is the same physical corner in every view whichever way the board is turned and
whichever order the pattern is given in. A folder is read image by image: an image that cannot be
read, or in which the board is not found, is skipped and reported, and so is a triplet whose
geometry is degenerate, as long as some triplet remains.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from carote.errors import ConfigurationError, DegenerateGeometryError
from carote.validation import FloatArray
from carote.vision.camera import CameraModel, ImageError, load_camera
from carote.vision.chessboard import check_unambiguous_pattern, detect_chessboard
from carote.vision.essential import essential_from_pose
from carote.vision.images import load_image, match_features
from carote.vision.metrics import PAIRS
from carote.vision.robust_pair import estimate_pair
from carote.vision.triplet import TripletResult, refine_triplet

__all__ = [
    "IMAGE_SUFFIXES",
    "SequenceReport",
    "SkippedInput",
    "TripletReport",
    "sequence_from_folder",
    "triplet_from_images",
]

#: File suffixes (lower case) that :func:`sequence_from_folder` reads as images.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")

#: Sampson distance [normalized units] above which a feature match counts as an outlier.
INLIER_THRESHOLD = 3e-3

#: Most skipped inputs an error message lists one by one.
LISTED_SKIPS = 5


@dataclass(frozen=True)
class TripletReport:
    """Refined geometry of three images and the number of correspondences used per pair."""

    images: tuple[str, str, str]
    result: TripletResult
    correspondences: dict[tuple[int, int], int]

    def as_dict(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        pairs = {}
        for p in PAIRS:
            pose = self.result.pairs[p]
            angle_axis = _rotation_vector(pose.R)
            pairs[f"{p[0]}{p[1]}"] = {
                "R": pose.R.tolist(),
                "rotation_vector_deg": np.degrees(angle_axis).tolist(),
                "t": pose.t.tolist(),
                "correspondences": self.correspondences[p],
            }
        final = self.result.final
        return {
            "images": list(self.images),
            "mode": self.result.mode,
            "pairs": pairs,
            "e_e": final.e_e,
            "e_c": final.e_c,
            "e_r": final.e_r,
            "iterations": len(self.result.history) - 1,
            "converged": self.result.converged,
        }


def _rotation_vector(R: FloatArray) -> FloatArray:
    import pinocchio as pin

    return np.asarray(pin.log3(R))


@dataclass(frozen=True)
class SkippedInput:
    """An image or a triplet that :func:`sequence_from_folder` left out, and why."""

    name: str
    reason: str


@dataclass(frozen=True)
class SequenceReport:
    """The triplets of a folder that could be refined, and what was skipped.

    Attributes:
        triplets: Consecutive triplets of the usable images, in name order.
        skipped: Images that could not be read or show no board, and degenerate triplets.
    """

    triplets: tuple[TripletReport, ...]
    skipped: tuple[SkippedInput, ...]


@dataclass(frozen=True)
class _View:
    """One image ready for matching: its name, and its pixels or its normalized corners."""

    name: str
    image: Any
    corners: FloatArray | None


def _read_view(path: str | Path, camera: CameraModel, board: tuple[int, int] | None) -> _View:
    image = load_image(path)
    if board is None:
        return _View(str(path), image, None)
    corners = detect_chessboard(image, board, name=f"image {str(path)!r}")
    return _View(str(path), None, camera.normalize(corners))


def _refine(
    views: Sequence[_View], camera: CameraModel, features: str | None, mode: str
) -> TripletReport:
    matches: dict[tuple[int, int], tuple[FloatArray, FloatArray]]
    starts: dict[tuple[int, int], FloatArray] | None = None
    if features is None:
        corners = [v.corners for v in views]
        matches = {(i, j): (corners[i - 1], corners[j - 1]) for i, j in PAIRS}  # type: ignore[misc]
    else:
        matches, starts = _feature_matches(views, camera, features)
    try:
        result = refine_triplet(matches, starts, mode=mode)  # type: ignore[arg-type]
    except DegenerateGeometryError as exc:
        names = " / ".join(repr(v.name) for v in views)
        raise DegenerateGeometryError(f"images {names}: {exc}") from exc
    counts = {p: int(matches[p][0].shape[0]) for p in PAIRS}
    return TripletReport((views[0].name, views[1].name, views[2].name), result, counts)


def _feature_matches(
    views: Sequence[_View], camera: CameraModel, detector: str
) -> tuple[
    dict[tuple[int, int], tuple[FloatArray, FloatArray]], dict[tuple[int, int], FloatArray] | None
]:
    """Inlier matches of each pair and the starts of the refinement, from :func:`estimate_pair`.

    The robust estimator (hypotheses, local optimization, planar model selection) rejects the
    outlier matches at :data:`INLIER_THRESHOLD` and its poses start the refinement. When a pair
    looks planar (the homography model won), two views cannot tell the true pose from its twin:
    no starts are returned then, and :func:`refine_triplet` picks among the twins of every pair
    the combination whose rotations close the loop.
    """
    matches = {}
    starts = {}
    planar = False
    for i, j in PAIRS:
        pair = f"images {views[i - 1].name!r} and {views[j - 1].name!r}"
        try:
            a, b = match_features(views[i - 1].image, views[j - 1].image, detector)
            x_i, x_j = camera.normalize(a), camera.normalize(b)
            robust = estimate_pair(x_i, x_j, threshold=INLIER_THRESHOLD)
        except DegenerateGeometryError as exc:
            raise DegenerateGeometryError(f"{pair}: {exc}") from exc
        keep = robust.inliers
        if keep.sum() < 8:
            raise DegenerateGeometryError(
                f"{pair}: only {int(keep.sum())} inlier matches (at least 8 needed)"
            )
        matches[(i, j)] = (x_i[keep], x_j[keep])
        starts[(i, j)] = essential_from_pose(robust.R, robust.t)
        planar = planar or robust.model == "homography"
    return matches, None if planar else starts


def _board(pattern: tuple[int, int] | None, features: str | None) -> tuple[int, int] | None:
    """The checked pattern for chessboard corners, ``None`` when features are matched."""
    if features is not None:
        if features not in ("orb", "sift"):
            raise ConfigurationError(f"unknown features {features!r}; use 'orb' or 'sift'")
        return None
    return check_unambiguous_pattern(pattern)


def triplet_from_images(
    paths: Sequence[str | Path],
    camera_file: str | Path,
    pattern: tuple[int, int] | None = (9, 6),
    features: str | None = None,
    mode: str = "hard",
    *,
    no_distortion: bool = False,
) -> TripletReport:
    """Relative poses of three images, refined with the coplanarity constraint.

    Args:
        paths: Three image files.
        camera_file: OpenCV YAML with ``camera_matrix`` and ``distortion_coefficients``
            (:func:`carote.vision.camera.load_camera`).
        pattern: Inner corners ``(columns, rows)`` of the chessboard (used unless ``features`` is
            given); one side even and one odd, in either order.
        features: ``"orb"`` or ``"sift"`` to match features instead of chessboard corners.
        mode: ``"unconstrained"``, ``"soft"`` or ``"hard"``.
        no_distortion: The images are rectified: the camera file has no distortion block.

    Raises:
        ConfigurationError: ``pattern`` is not a pair of integers ``>= 3`` with one even and one
            odd side while ``features`` is ``None``.
        ImageError: The camera file or an image is missing or malformed.
        DegenerateGeometryError: Not three images, no chessboard found (the message names the
            image), or too few inliers.
    """
    if len(paths) != 3:
        raise DegenerateGeometryError(f"a triplet needs three images, got {len(paths)}")
    board = _board(pattern, features)
    camera = load_camera(camera_file, no_distortion=no_distortion)
    views = [_read_view(p, camera, board) for p in paths]
    return _refine(views, camera, features, mode)


def sequence_from_folder(
    folder: str | Path,
    camera_file: str | Path,
    pattern: tuple[int, int] | None = (9, 6),
    features: str | None = None,
    mode: str = "hard",
    *,
    no_distortion: bool = False,
) -> SequenceReport:
    """:func:`triplet_from_images` on consecutive triplets of the usable images of ``folder``.

    Images are taken in name order. An image that cannot be read or shows no board is skipped,
    and so is a triplet whose geometry is degenerate; each skip is listed in the report.

    Raises:
        ConfigurationError: As :func:`triplet_from_images`.
        ImageError: The folder or the camera file is missing or malformed, or fewer than three
            images are usable (the message lists why images were skipped).
        DegenerateGeometryError: No triplet of usable images could be refined.
    """
    board = _board(pattern, features)
    directory = Path(folder)
    if not directory.is_dir():
        raise ImageError(f"image folder {str(directory)!r} does not exist")
    paths = sorted(p for p in directory.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if len(paths) < 3:
        raise ImageError(
            f"image folder {str(directory)!r} holds {len(paths)} images; at least 3 are needed"
        )
    camera = load_camera(camera_file, no_distortion=no_distortion)
    views: list[_View] = []
    skipped: list[SkippedInput] = []
    for path in paths:
        try:
            views.append(_read_view(path, camera, board))
        except (ImageError, DegenerateGeometryError) as exc:
            skipped.append(SkippedInput(str(path), str(exc)))
    if len(views) < 3:
        raise ImageError(
            f"image folder {str(directory)!r}: {len(views)} of {len(paths)} images are usable; "
            f"at least 3 are needed ({_listing(skipped)})"
        )
    reports = []
    for k in range(len(views) - 2):
        triplet = views[k : k + 3]
        try:
            reports.append(_refine(triplet, camera, features, mode))
        except DegenerateGeometryError as exc:
            skipped.append(SkippedInput(" / ".join(v.name for v in triplet), str(exc)))
    if not reports:
        raise DegenerateGeometryError(
            f"image folder {str(directory)!r}: no triplet could be refined ({_listing(skipped)})"
        )
    return SequenceReport(tuple(reports), tuple(skipped))


def _listing(skipped: Sequence[SkippedInput]) -> str:
    """The first :data:`LISTED_SKIPS` skips as ``name: reason`` on one line."""
    shown = "; ".join(f"{s.name}: {s.reason}" for s in skipped[:LISTED_SKIPS])
    more = len(skipped) - LISTED_SKIPS
    return shown + (f"; and {more} more" if more > 0 else "")
