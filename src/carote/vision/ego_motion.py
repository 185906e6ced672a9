"""The camera's ego-motion from its frames: tracked features, pairs and hard triplets.

Features (Shi-Tomasi corners) of a keyframe are tracked into the following frames by pyramidal
Lucas-Kanade flow, kept when the backward flow returns within :data:`MAX_ROUND_TRIP_PX`. Each
pair (keyframe, frame) gives a relative pose by :func:`carote.vision.estimate_pair` (robust start,
model selection between essential matrix and homography, chapter 5); each run of three keyframes
whose features were tracked through all three gives the hard-constrained triplet of
:func:`carote.vision.refine_triplet` (Algorithm 3, baseline coplanarity), started from the three
pairwise estimates. By default every frame is a keyframe (consecutive frames); with
``min_keyframe_parallax_px`` a frame is paired with the keyframe only once the features have
moved that far (longer baselines, :class:`EgoMotionTracker`).

Poses follow the pair convention ``X_i = R_ij X_j + t_ij`` with ``|t_ij| = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import ConfigurationError, DegenerateGeometryError
from carote.validation import FloatArray

__all__ = ["EgoMotionStep", "EgoMotionTracker", "relative_pose"]

#: Largest forward-backward flow discrepancy of a kept track [px].
MAX_ROUND_TRIP_PX = 1.0
#: Fewest tracked features for a pose.
MIN_TRACKS = 12
#: Inlier threshold of the pair estimator [px] (converted with the focal length). The rendered
#: frames' tracks lie within 0.02-0.05 px (median) of the true epipolar lines; at 1 px, half a
#: pixel of off-plane parallax still fitted the floor's homography and the twin it leaves was
#: often wrong (docs/vo_camera.md). The sampler, the model selection (homography within 1.25
#: times it) and the reported inliers use it; later stages estimate the noise from the data.
INLIER_THRESHOLD_PX = 0.5
#: Smallest ``|cos|`` of the angle between a homography twin's plane normal and the plane-normal
#: hint for the hint to pick that twin (25 deg).
MIN_TWIN_ALIGNMENT = 0.9
#: Largest :attr:`EgoMotionTracker.min_keyframe_parallax_px` [px].
MAX_KEYFRAME_PARALLAX_PX = 100.0
#: A frame becomes a keyframe, whatever its parallax, once fewer than this fraction of the
#: features found in the last keyframe are still tracked.
KEYFRAME_TRACK_FRACTION = 0.5


def relative_pose(
    world_T_i: npt.ArrayLike, world_T_j: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    r"""``(R_ij, t_ij / |t_ij|)`` of two camera poses in the world (``X_i = R_ij X_j + t_ij``).

    .. math:: R_{ij} = R_{wi}^\top R_{wj}, \quad t_{ij} = R_{wi}^\top (p_j - p_i)

    Args:
        world_T_i: Pose of camera ``i`` ``(4, 4)`` [m].
        world_T_j: Pose of camera ``j`` ``(4, 4)`` [m].
    """
    a = check.matrix("world_T_i", world_T_i, 4, 4)
    b = check.matrix("world_T_j", world_T_j, 4, 4)
    R = a[:3, :3].T @ b[:3, :3]
    t = a[:3, :3].T @ (b[:3, 3] - a[:3, 3])
    norm = float(np.linalg.norm(t))
    return R, t / norm if norm > 0.0 else t


@dataclass(frozen=True)
class EgoMotionStep:
    """The ego-motion estimated at one frame.

    Attributes:
        tracks: Features tracked from the pair's keyframe (the previous frame when keyframes
            are off).
        pair: ``(R, t)`` from the keyframe ``i`` to this frame ``j`` (``X_i = R X_j + t``), or
            ``None`` (too few tracks, or degenerate).
        triplet: ``(R_12, t_12, R_23, t_23)`` of the last two keyframes and this frame from the
            hard triplet, or ``None``.
        triplet_tracks: Features tracked through those three frames.
        model: The pair estimator's model (``"essential"``, ``"homography"`` or ``""``).
        frames_apart: Frames from the pair's keyframe to this frame (1: consecutive frames).
        triplet_frames_apart: Frames spanned by the triplet's two pairs, or ``None``.
    """

    tracks: int
    pair: tuple[FloatArray, FloatArray] | None
    triplet: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None
    triplet_tracks: int
    model: str
    frames_apart: int = 1
    triplet_frames_apart: tuple[int, int] | None = None


def _twin_facing(
    x_i: FloatArray, x_j: FloatArray, normal: FloatArray, threshold: float
) -> tuple[FloatArray, FloatArray] | None:
    """The decomposition of the homography ``x_i ~ H x_j`` whose plane normal is closest to ``normal``.

    ``H = R + t n^T / d`` with ``n`` in view ``j``'s frame (OpenCV's ``decomposeHomographyMat``);
    of the four decompositions the two with the points in front of view ``j`` are the twins, and
    the one whose ``n`` makes the smaller angle with ``normal`` (either sign) is returned as
    ``(R, t / |t|)``; ``None`` when no homography or no decomposition is found, or when no
    twin's plane is within ``arccos`` :data:`MIN_TWIN_ALIGNMENT` of ``normal`` (the dominant
    plane is then another one, e.g. the floor, and the hint says nothing about it).
    """
    import cv2

    from carote.vision.robust_pair import _homography

    if len(x_i) < 8:
        return None
    a = np.column_stack([x_i, np.ones(len(x_i))])
    b = np.column_stack([x_j, np.ones(len(x_j))])
    H = _homography(a, b, threshold)
    if H is None:
        return None
    count, rotations, translations, normals = cv2.decomposeHomographyMat(H, np.eye(3))
    unit = normal / max(float(np.linalg.norm(normal)), 1e-300)
    best: tuple[float, FloatArray, FloatArray] | None = None
    for k in range(count):
        n = np.asarray(normals[k], dtype=np.float64).ravel()
        t = np.asarray(translations[k], dtype=np.float64).ravel()
        norm = float(np.linalg.norm(t))
        if norm < 1e-12 or np.mean(b @ n > 0.0) < 0.5:
            continue
        alignment = abs(float(n @ unit)) / max(float(np.linalg.norm(n)), 1e-300)
        if best is None or alignment > best[0]:
            best = (alignment, np.asarray(rotations[k], dtype=np.float64), t / norm)
    if best is None or best[0] < MIN_TWIN_ALIGNMENT:
        return None
    return best[1], best[2]


@dataclass(frozen=True)
class _Tracks:
    """Features followed from a keyframe (working state of :class:`EgoMotionTracker`).

    Attributes:
        at_keyframes: Their pixels at each keyframe since the one they were found in ``(N, 2)``.
        now: Their pixels in the last frame ``(N, 2)``.
    """

    at_keyframes: list[FloatArray]
    now: FloatArray

    def __len__(self) -> int:
        return len(self.now)

    def kept(self, mask: npt.NDArray[np.bool_], now: FloatArray) -> _Tracks:
        """The tracks of ``mask``, with ``now`` as their pixels in the last frame."""
        return _Tracks([p[mask] for p in self.at_keyframes], now[mask])


class EgoMotionTracker:
    """Tracks features through frames and estimates the camera's motion between keyframes.

    With ``min_keyframe_parallax_px = 0`` every frame is a keyframe: each pair is two consecutive
    frames and each triplet three. Otherwise the features found in the last keyframe are followed
    frame by frame, and a pair (keyframe, frame) is estimated only once their median displacement
    in the image (the rotation's share included) since the keyframe reaches
    ``min_keyframe_parallax_px`` (or fewer than :data:`KEYFRAME_TRACK_FRACTION` of them are
    left): the frame then becomes the next keyframe.
    The baselines are then longer than one frame's motion, and the triplets span three keyframes.
    Each frame's pixels are measured against the keyframe itself (the frame-to-frame flow only
    predicts them), so the tracks do not drift over the frames in between.
    """

    def __init__(
        self, K: npt.ArrayLike, max_features: int = 300, min_keyframe_parallax_px: float = 0.0
    ) -> None:
        """Keep the camera matrix.

        Args:
            K: Camera matrix ``(3, 3)`` [px].
            max_features: Cap on the features detected per keyframe.
            min_keyframe_parallax_px: Median feature displacement since the last keyframe at
                which a frame is paired with it and becomes the next keyframe [px], in
                ``[0, MAX_KEYFRAME_PARALLAX_PX]``; 0 pairs consecutive frames.

        Raises:
            ConfigurationError: ``min_keyframe_parallax_px`` outside its range.
        """
        self.K = check.matrix("K", K, 3, 3)
        self._K_inv = np.linalg.inv(self.K)
        #: :data:`INLIER_THRESHOLD_PX` in normalized image units.
        self.threshold = INLIER_THRESHOLD_PX * 2.0 / (abs(self.K[0, 0]) + abs(self.K[1, 1]))
        self.max_features = int(check.scalar("max_features", max_features, minimum=8))
        parallax = check.scalar("min_keyframe_parallax_px", min_keyframe_parallax_px)
        if not 0.0 <= parallax <= MAX_KEYFRAME_PARALLAX_PX:
            raise ConfigurationError(
                f"min_keyframe_parallax_px must lie in [0, {MAX_KEYFRAME_PARALLAX_PX:g}] px, "
                f"got {parallax!r}"
            )
        self.min_keyframe_parallax_px = parallax
        #: The last frame and the last keyframe.
        self._gray: npt.NDArray[np.uint8] | None = None
        self._keyframe: npt.NDArray[np.uint8] | None = None
        #: Features found in the last keyframe, followed into the last frame.
        self._fresh: _Tracks | None = None
        #: Features found in the keyframe before, through the last keyframe into the last frame.
        self._chain: _Tracks | None = None
        #: Frames since the last keyframe, and between the last two keyframes.
        self._since_keyframe = 0
        self._keyframe_span = 0
        #: Features found in the last keyframe.
        self._detected = 0

    def _normalized(self, pixels: FloatArray) -> FloatArray:
        homogeneous = np.column_stack([pixels, np.ones(len(pixels))])
        rays = homogeneous @ self._K_inv.T
        return np.asarray(rays[:, :2] / rays[:, 2:], dtype=np.float64)

    def _detect(self, image: npt.NDArray[np.uint8]) -> _Tracks:
        """Shi-Tomasi corners of ``image``, as tracks that start in it."""
        import cv2

        found = cv2.goodFeaturesToTrack(image, self.max_features, 0.01, 3)
        points = (
            np.zeros((0, 2))
            if found is None
            else np.asarray(found, dtype=np.float64).reshape(-1, 2)
        )
        return _Tracks([points], points)

    def _track(
        self,
        first: npt.NDArray[np.uint8],
        second: npt.NDArray[np.uint8],
        points: FloatArray,
        guess: FloatArray | None = None,
    ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        """Lucas-Kanade flow of ``points`` into ``second``, and which round trips held.

        ``guess``: predicted pixels in ``second`` to start the flow from (else ``points``).
        """
        import cv2

        if len(points) == 0:
            return points, np.zeros(0, dtype=bool)
        start = points.astype(np.float32).reshape(-1, 1, 2)
        if guess is None:
            forward, ok, _ = cv2.calcOpticalFlowPyrLK(
                first, second, start, None, winSize=(15, 15), maxLevel=3
            )
        else:
            forward, ok, _ = cv2.calcOpticalFlowPyrLK(
                first,
                second,
                start,
                guess.astype(np.float32).reshape(-1, 1, 2),
                flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
                winSize=(15, 15),
                maxLevel=3,
            )
        back, ok_back, _ = cv2.calcOpticalFlowPyrLK(
            second, first, forward, None, winSize=(15, 15), maxLevel=3
        )
        trip = np.linalg.norm((back - start).reshape(-1, 2), axis=1)
        kept = (ok.reshape(-1) == 1) & (ok_back.reshape(-1) == 1) & (trip < MAX_ROUND_TRIP_PX)
        return np.asarray(forward.reshape(-1, 2), dtype=np.float64), kept

    def _follow(
        self, tracks: _Tracks | None, previous: npt.NDArray[np.uint8], image: npt.NDArray[np.uint8]
    ) -> _Tracks | None:
        """``tracks`` followed from ``previous`` into ``image``, measured against the keyframe."""
        if tracks is None:
            return None
        moved, kept = self._track(previous, image, tracks.now)
        assert self._keyframe is not None
        if self._keyframe is not previous:  # the keyframe is older than the last frame
            anchored, held = self._track(self._keyframe, image, tracks.at_keyframes[-1], moved)
            moved, kept = anchored, kept & held
        return tracks.kept(kept, moved)

    def step(
        self, gray: npt.ArrayLike, seed: int = 0, plane_normal: npt.ArrayLike | None = None
    ) -> EgoMotionStep | None:
        """Add a grey frame; the motion from the last keyframe, or ``None`` when none is due.

        ``None`` for the first frame and, with ``min_keyframe_parallax_px > 0``, for the frames
        whose features have not moved far enough from the keyframe yet.

        Args:
            gray: Grey image ``(H, W)``, uint8.
            seed: Seed of the pair estimator's samplers.
            plane_normal: Normal of the scene's dominant plane in this frame's camera
                coordinates ``(3,)`` when known (e.g. a fiducial's pose), either sign. Two views
                of a plane leave two poses (the homography's twins); when the pair looks planar
                the twin whose plane is closest to this normal is kept, if it lies within
                ``arccos`` :data:`MIN_TWIN_ALIGNMENT` of it.
        """
        from carote.vision.robust_pair import estimate_pair

        image = np.ascontiguousarray(np.asarray(gray, dtype=np.uint8))
        previous, self._gray = self._gray, image
        if previous is None:
            self._promote(image, None)
            return None
        self._since_keyframe += 1
        fresh = self._follow(self._fresh, previous, image)
        self._chain = self._follow(self._chain, previous, image)
        assert fresh is not None
        self._fresh = fresh
        a, b = fresh.at_keyframes[-1], fresh.now
        parallax = float(np.median(np.linalg.norm(b - a, axis=1))) if len(a) else 0.0
        if parallax < self.min_keyframe_parallax_px and not self._lost(fresh):
            return None
        pair = None
        model = ""
        if len(a) >= MIN_TRACKS:
            try:
                result = estimate_pair(
                    self._normalized(a), self._normalized(b), self.threshold, seed=seed
                )
                pair, model = (result.R, result.t), result.model
                if plane_normal is not None and model == "homography":
                    facing = _twin_facing(
                        self._normalized(a[result.inliers]),
                        self._normalized(b[result.inliers]),
                        check.vector("plane_normal", plane_normal, 3),
                        self.threshold,
                    )
                    pair = pair if facing is None else facing
            except DegenerateGeometryError:
                pair = None
        triplet, triplet_tracks = self._triplet(pair)
        span, chain_span = self._since_keyframe, self._keyframe_span
        self._promote(image, fresh if len(a) else None)
        return EgoMotionStep(
            len(a),
            pair,
            triplet,
            triplet_tracks,
            model,
            span,
            None if triplet is None else (chain_span, span),
        )

    def _lost(self, fresh: _Tracks) -> bool:
        """Whether fewer than :data:`KEYFRAME_TRACK_FRACTION` of the keyframe's features are left."""
        return len(fresh) < max(MIN_TRACKS, KEYFRAME_TRACK_FRACTION * self._detected)

    def _promote(self, image: npt.NDArray[np.uint8], fresh: _Tracks | None) -> None:
        """Make ``image`` the keyframe; the tracks ``fresh`` found in the last one become the chain."""
        self._keyframe = image
        self._chain = (
            None if fresh is None else _Tracks([*fresh.at_keyframes, fresh.now], fresh.now)
        )
        self._fresh = self._detect(image)
        self._detected = len(self._fresh)
        self._keyframe_span, self._since_keyframe = self._since_keyframe, 0

    def _triplet(
        self, pair: tuple[FloatArray, FloatArray] | None
    ) -> tuple[tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None, int]:
        """The hard triplet of the last two keyframes and this frame, from the chain's tracks."""
        from carote.errors import CaroteError
        from carote.vision.essential import essential_from_pose
        from carote.vision.robust_pair import estimate_pair
        from carote.vision.triplet import refine_triplet

        if self._chain is None or pair is None:
            return None, 0
        first, second = self._chain.at_keyframes
        x1, x2, x3 = (self._normalized(p) for p in (first, second, self._chain.now))
        if len(x1) < MIN_TRACKS:
            return None, len(x1)
        try:
            starts = {
                (1, 2): estimate_pair(x1, x2, self.threshold),
                (2, 3): estimate_pair(x2, x3, self.threshold),
                (3, 1): estimate_pair(x3, x1, self.threshold),
            }
            # Tracks that are inliers of all three pairs; a planar pair's pose may be the
            # homography's twin, and then the triplet's own start picks the twins whose
            # rotations close the loop.
            inliers = starts[(1, 2)].inliers & starts[(2, 3)].inliers & starts[(3, 1)].inliers
            if inliers.sum() < MIN_TRACKS:
                return None, int(inliers.sum())
            x1, x2, x3 = x1[inliers], x2[inliers], x3[inliers]
            planar = any(r.model == "homography" for r in starts.values())
            result = refine_triplet(
                {(1, 2): (x1, x2), (2, 3): (x2, x3), (3, 1): (x3, x1)},
                None if planar else {p: essential_from_pose(r.R, r.t) for p, r in starts.items()},
                mode="hard",
            )
        except CaroteError:
            return None, len(x1)
        p12, p23 = result.pairs[(1, 2)], result.pairs[(2, 3)]
        return (p12.R, p12.t, p23.R, p23.t), len(x1)
