"""The camera's ego-motion, estimated from its frames, against the simulator's camera poses.

:class:`EgoMotionCheck` feeds each frame to :class:`carote.vision.ego_motion.EgoMotionTracker`
and compares every estimated relative pose with the one of the simulator's camera poses
(:func:`carote.vision.ego_motion.relative_pose`): the rotation error [deg] and the angle between
the translation directions [deg], for the pairwise estimates and, on the same pairs of frames,
for the hard-constrained triplets. The pairs are consecutive frames, or keyframes at least
``min_keyframe_parallax_px`` of feature motion apart.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

    from carote.validation import FloatArray

__all__ = ["EgoMotionCheck"]


class EgoMotionCheck:
    """Errors of the ego-motion estimated from the camera's frames."""

    def __init__(self, K: npt.ArrayLike, min_keyframe_parallax_px: float = 0.0) -> None:
        """Start a tracker for the camera matrix ``K`` ``(3, 3)`` [px].

        Args:
            K: Camera matrix [px].
            min_keyframe_parallax_px: Keyframe spacing of the tracker [px]
                (:class:`carote.vision.ego_motion.EgoMotionTracker`); 0: consecutive frames.

        Raises:
            ConfigurationError: ``min_keyframe_parallax_px`` outside its range.
        """
        from carote.vision.ego_motion import EgoMotionTracker

        self.tracker = EgoMotionTracker(K, min_keyframe_parallax_px=min_keyframe_parallax_px)
        self._frames = 0
        #: Simulator's camera poses of the last two keyframes (the latest last).
        self._keyframes: list[FloatArray] = []
        #: ``(rotation error, translation error, true rotation, true baseline [m], frames
        #: apart)`` [deg] of each pair.
        self.pairs: list[tuple[float, float, float, float, int]] = []
        #: Per triplet pair: ``(pairwise rotation error, triplet rotation error, pairwise
        #: translation error, triplet translation error)`` [deg].
        self.triplets: list[tuple[float, float, float, float]] = []
        self.frames_without_pose = 0
        self._last_pairs: list[tuple[FloatArray, FloatArray] | None] = []

    def add(
        self,
        image: npt.NDArray[np.uint8],
        world_T_camera: FloatArray,
        plane_normal: FloatArray | None = None,
    ) -> None:
        """Add an RGB frame and the simulator's camera pose at it ``(4, 4)`` [m].

        ``plane_normal``: the tag's normal in this frame's camera coordinates when it was
        detected (it picks between the homography's twins, :meth:`EgoMotionTracker.step`).
        """
        import cv2

        from carote.vision.ego_motion import relative_pose
        from carote.vision.metrics import rotation_error_deg, translation_error_deg

        self._frames += 1
        step = self.tracker.step(
            cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), self._frames, plane_normal
        )
        if step is None:
            if not self._keyframes:
                self._keyframes.append(world_T_camera)
            return
        keyframe = self._keyframes[-1]
        R_true, t_true = relative_pose(keyframe, world_T_camera)
        baseline = float(np.linalg.norm(world_T_camera[:3, 3] - keyframe[:3, 3]))
        self._last_pairs.append(step.pair)
        if step.pair is None:
            self.frames_without_pose += 1
        else:
            R, t = step.pair
            self.pairs.append(
                (
                    rotation_error_deg(R, R_true),
                    translation_error_deg(t, t_true),
                    rotation_error_deg(np.eye(3), R_true),
                    baseline,
                    step.frames_apart,
                )
            )
        before = self._keyframes[-2] if len(self._keyframes) >= 2 else None
        self._keyframes = [keyframe, world_T_camera]
        if step.triplet is None or before is None or len(self._last_pairs) < 2:
            return
        R12, t12, R23, t23 = step.triplet
        truths = (relative_pose(before, keyframe), (R_true, t_true))
        for (R, t), pairwise, (Rt, tt) in zip(
            ((R12, t12), (R23, t23)), self._last_pairs[-2:], truths, strict=True
        ):
            if pairwise is None:
                continue
            self.triplets.append(
                (
                    rotation_error_deg(pairwise[0], Rt),
                    rotation_error_deg(R, Rt),
                    translation_error_deg(pairwise[1], tt),
                    translation_error_deg(t, tt),
                )
            )

    def summary(self) -> dict[str, Any]:
        """Medians of the errors [deg], of the true motions, and the counts of pairs and failures.

        The ``*_p90_deg`` entries are 90th percentiles; ``true_baseline_median_m`` is the median
        distance between a pair's camera centres [m], ``frames_apart_median`` the median
        number of frames between them.
        """

        def percentile(values: Any, q: float = 50.0) -> float | None:
            return float(np.percentile(values, q)) if len(values) else None

        pairs = np.array(self.pairs, dtype=np.float64).reshape(-1, 5)
        triplets = np.array(self.triplets).reshape(-1, 4)
        return {
            "min_keyframe_parallax_px": self.tracker.min_keyframe_parallax_px,
            "pairs": len(pairs),
            "pairs_without_pose": self.frames_without_pose,
            "frames_apart_median": percentile(pairs[:, 4]),
            "true_rotation_median_deg": percentile(pairs[:, 2]),
            "true_baseline_median_m": percentile(pairs[:, 3]),
            "pair_rotation_error_median_deg": percentile(pairs[:, 0]),
            "pair_rotation_error_p90_deg": percentile(pairs[:, 0], 90.0),
            "pair_translation_error_median_deg": percentile(pairs[:, 1]),
            "pair_translation_error_p90_deg": percentile(pairs[:, 1], 90.0),
            "triplet_pairs": len(triplets),
            "triplet_pairwise_rotation_error_median_deg": percentile(triplets[:, 0]),
            "triplet_hard_rotation_error_median_deg": percentile(triplets[:, 1]),
            "triplet_pairwise_translation_error_median_deg": percentile(triplets[:, 2]),
            "triplet_hard_translation_error_median_deg": percentile(triplets[:, 3]),
        }
