"""The camera's ego-motion, estimated from its frames, against the simulator's camera poses.

:class:`EgoMotionCheck` feeds each frame to :class:`carote.vision.ego_motion.EgoMotionTracker`
and compares every estimated relative pose with the one of the simulator's camera poses
(:func:`carote.vision.ego_motion.relative_pose`): the rotation error [deg] and the angle between
the translation directions [deg], for the pairwise estimates and, on the same pairs of frames,
for the hard-constrained triplets.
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

    def __init__(self, K: npt.ArrayLike) -> None:
        """Start a tracker for the camera matrix ``K`` ``(3, 3)`` [px]."""
        from carote.vision.ego_motion import EgoMotionTracker

        self.tracker = EgoMotionTracker(K)
        self._poses: list[FloatArray] = []
        #: ``(rotation error, translation error, true rotation)`` [deg] of each pair.
        self.pairs: list[tuple[float, float, float]] = []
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

        self._poses.append(world_T_camera)
        step = self.tracker.step(
            cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), len(self._poses), plane_normal
        )
        if step is None:
            return
        R_true, t_true = relative_pose(self._poses[-2], self._poses[-1])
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
                )
            )
        if step.triplet is None or len(self._poses) < 3 or len(self._last_pairs) < 2:
            return
        R12, t12, R23, t23 = step.triplet
        truths = (relative_pose(self._poses[-3], self._poses[-2]), (R_true, t_true))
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
        """Medians of the errors [deg] and the counts of pairs, triplets and failures."""

        def median(values: list[float]) -> float | None:
            return float(np.median(values)) if values else None

        pairs = np.array(self.pairs).reshape(-1, 3)
        triplets = np.array(self.triplets).reshape(-1, 4)
        return {
            "pairs": len(pairs),
            "pairs_without_pose": self.frames_without_pose,
            "true_rotation_median_deg": median(list(pairs[:, 2])),
            "pair_rotation_error_median_deg": median(list(pairs[:, 0])),
            "pair_translation_error_median_deg": median(list(pairs[:, 1])),
            "triplet_pairs": len(triplets),
            "triplet_pairwise_rotation_error_median_deg": median(list(triplets[:, 0])),
            "triplet_hard_rotation_error_median_deg": median(list(triplets[:, 1])),
            "triplet_pairwise_translation_error_median_deg": median(list(triplets[:, 2])),
            "triplet_hard_translation_error_median_deg": median(list(triplets[:, 3])),
        }
