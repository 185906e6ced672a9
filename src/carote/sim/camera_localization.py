r"""The target localized by the eye-in-hand camera: render, detect the tag, place it in the world.

At the camera's rate, :class:`CameraLocalizer` renders the scene from the ``eye_in_hand`` camera
(whose OpenCV frame, x right, y down, z forward, is the end effector's frame), detects the
target's AprilTag (:class:`carote.vision.fiducial.FiducialDetector`) and turns the tag's pose
into the target's position in the world with the camera pose from the robot's own kinematics at
the *measured* joint state (never the simulator's truth):

.. math:: {}^{w}T_{target} = {}^{w}T_{ee}(q)\, {}^{c}T_{tag}\, ({}^{target}T_{tag})^{-1}

A frame that gives no pose, or a pose farther than ``max_jump_m`` from the last accepted
estimate (the target does not move), is a *loss*: the last estimate is held. Before the first
fix the estimate is the scenario's nominal target (the operator's prior), as in the runs with
synthetic noise.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import ConfigurationError, RenderingError
from carote.sim.ego_motion_check import EgoMotionCheck
from carote.sim.gl_platform import choose_gl_platform
from carote.sim.scene import TAG_ID, TAG_SIZE_M, TARGET_T_TAG

if TYPE_CHECKING:
    from carote.sim.plant import PlantState, YoubotPlant
    from carote.validation import FloatArray
    from carote.vision.fiducial import TagObservation

__all__ = ["CameraFrame", "CameraLocalizer", "CameraSettings", "camera_matrix"]

#: Renders averaged over a frame's exposure (:attr:`CameraSettings.exposure_s`).
BLUR_SAMPLES = 5
#: Whether the eye-in-hand frames render shadows: off, as the shadow map is three quarters of a
#: software-rendered frame's time (about 45 of 60 ms) and the target's face is lit either way.
SHADOWS = False
#: Name of the eye-in-hand camera of :func:`carote.sim.build_youbot_scene`.
CAMERA_NAME = "eye_in_hand"


def camera_matrix(width: int, height: int, fovy_deg: float) -> FloatArray:
    r"""Pinhole matrix ``K`` (3, 3) [px] of a MuJoCo camera, in OpenCV's pixel convention.

    .. math:: f = \frac{h / 2}{\tan(\mathrm{fovy} / 2)}, \quad
              c_x = \frac{w - 1}{2}, \quad c_y = \frac{h - 1}{2}

    (square pixels; pixel centres at integers, hence the half pixel.)
    """
    f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraSettings:
    """The eye-in-hand camera and the gates of its fixes.

    Attributes:
        rate_hz: Frames per second [Hz].
        width_px: Image width [px].
        height_px: Image height [px].
        max_reprojection_error_px: Poses with a larger RMS corner error are refused [px].
        max_jump_m: Fixes farther than this from the last accepted estimate are refused [m].
        edge_margin_px: Tags with a corner this close to the border are refused [px].
        max_edge_width_px: Tags whose edges are wider (motion blur) are refused [px].
        ego_motion: Also estimate the camera's motion between consecutive frames (pairs and
            hard triplets, :class:`carote.vision.ego_motion.EgoMotionTracker`) and compare it
            with the simulator's camera poses.
        exposure_s: Exposure time [s]: a frame is the mean of :data:`BLUR_SAMPLES` renders
            spread over the exposure, the joints moving at their current rates (motion blur);
            0 renders the instant.
        min_keyframe_parallax_px: With ``ego_motion``, also estimate the motion between
            keyframes whose features moved at least this far (median) [px], in ``[0, 100]``
            (:class:`carote.vision.ego_motion.EgoMotionTracker`), reported beside the
            consecutive frames' as ``ego_motion_keyframes``; 0: consecutive frames only.
    """

    rate_hz: float = 10.0
    width_px: int = 320
    height_px: int = 240
    max_reprojection_error_px: float = 1.0
    max_jump_m: float = 0.05
    edge_margin_px: float = 4.0
    max_edge_width_px: float = 3.0
    ego_motion: bool = False
    exposure_s: float = 0.0
    min_keyframe_parallax_px: float = 0.0


@dataclass(frozen=True)
class CameraFrame:
    """One frame of the camera localization.

    Attributes:
        time_s: Time of the frame [s].
        status: ``"fix"``, a rejection of the detector (``"no tag"``, ``"edge"``, ``"blur"``,
            ``"reprojection"``) or ``"jump"``.
        fix: The target position of this frame [m] ``(3,)`` (NaN unless ``status == "fix"``).
        estimate: The estimate held after the frame [m] ``(3,)``.
        truth: The simulator's target position [m] ``(3,)``.
        render_s: Wall-clock time of the rendering [s].
        detect_s: Wall-clock time of detection and pose [s].
        ego_motion_s: Wall-clock time of the ego-motion check (tracking, pairs, triplets) [s];
            0 without ``ego_motion``.
    """

    time_s: float
    status: str
    fix: FloatArray
    estimate: FloatArray
    truth: FloatArray
    render_s: float
    detect_s: float
    ego_motion_s: float = 0.0


class CameraLocalizer:
    """Localizes the target with the eye-in-hand camera of a :class:`YoubotPlant`."""

    def __init__(
        self,
        plant: YoubotPlant,
        settings: CameraSettings,
        prior_target: npt.ArrayLike,
        control_dt: float,
    ) -> None:
        """Open the offscreen renderer and the detector.

        Args:
            plant: The plant whose scene is rendered (read only).
            settings: Rate, resolution and gates.
            prior_target: The estimate before the first fix [m] ``(3,)``.
            control_dt: Control period [s]; the frame period must be a whole number of them.

        Raises:
            ConfigurationError: A frame period that is not a multiple of ``control_dt``.
            RenderingError: No OpenGL platform, or a size beyond the offscreen buffer.
        """
        choose_gl_platform()
        import mujoco

        from carote.vision.ego_motion import MAX_KEYFRAME_PARALLAX_PX
        from carote.vision.fiducial import FiducialDetector

        self.plant = plant
        self.settings = settings
        period = check.scalar("rate_hz", settings.rate_hz, minimum=0.0, strict=True)
        steps = round(1.0 / (period * control_dt))
        if steps < 1 or abs(steps * control_dt * period - 1.0) > 1e-6:
            raise ConfigurationError(
                f"rate_hz ({settings.rate_hz} Hz) must make a frame period that is a whole "
                f"number of control periods ({control_dt} s)"
            )
        self.steps_per_frame = steps
        model: Any = plant.model
        self._camera = model.camera(CAMERA_NAME).id
        try:
            self._renderer = mujoco.Renderer(model, settings.height_px, settings.width_px)
        except Exception as exc:  # GL platforms fail in many ways (FatalError, ValueError, ...)
            raise RenderingError(
                f"eye-in-hand rendering failed ({exc}); on a headless machine set MUJOCO_GL=egl "
                "or MUJOCO_GL=osmesa before MuJoCo is first imported"
            ) from exc
        self.K = camera_matrix(
            settings.width_px, settings.height_px, float(model.cam_fovy[self._camera])
        )
        self.detector = FiducialDetector(
            self.K,
            TAG_SIZE_M,
            TAG_ID,
            settings.edge_margin_px,
            settings.max_edge_width_px,
            settings.max_reprojection_error_px,
        )
        self.estimate = check.vector("prior_target", prior_target, 3).copy()
        self._accepted = False
        self.frames: list[CameraFrame] = []
        self.last_image: npt.NDArray[np.uint8] | None = None
        self.ego_motion = EgoMotionCheck(self.K) if settings.ego_motion else None
        parallax = check.scalar("min_keyframe_parallax_px", settings.min_keyframe_parallax_px)
        if not 0.0 <= parallax <= MAX_KEYFRAME_PARALLAX_PX:
            raise ConfigurationError(
                f"min_keyframe_parallax_px must lie in [0, {MAX_KEYFRAME_PARALLAX_PX:g}] px, "
                f"got {parallax!r}"
            )
        self.ego_motion_keyframes = (
            EgoMotionCheck(self.K, parallax) if settings.ego_motion and parallax > 0.0 else None
        )
        exposure = check.scalar("exposure_s", settings.exposure_s, minimum=0.0)
        if exposure > 0.0 and model.nq != model.nv:
            raise ConfigurationError("exposure_s > 0 needs a scene without free or ball joints")
        self._exposure_data = mujoco.MjData(model) if exposure > 0.0 else None

    def close(self) -> None:
        """Release the renderer."""
        self._renderer.close()

    def render(self) -> npt.NDArray[np.uint8]:
        """The eye-in-hand image ``(H, W, 3)`` of the plant as it is now.

        With ``exposure_s > 0`` it is blurred over the exposure, which ends now; the plant's
        data is not touched (the renders use a copy of the configuration).
        """
        data: Any = self.plant.data
        import mujoco

        if self._exposure_data is None:
            self._renderer.update_scene(data, camera=self._camera)
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = SHADOWS
            return np.array(self._renderer.render(), dtype=np.uint8)

        shifted: Any = self._exposure_data
        total = np.zeros((self.settings.height_px, self.settings.width_px, 3))
        for lag in np.linspace(self.settings.exposure_s, 0.0, BLUR_SAMPLES):
            shifted.qpos[:] = data.qpos - lag * data.qvel
            mujoco.mj_kinematics(self.plant.model, shifted)
            mujoco.mj_camlight(self.plant.model, shifted)
            self._renderer.update_scene(shifted, camera=self._camera)
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = SHADOWS
            total += self._renderer.render()
        return np.asarray(np.rint(total / BLUR_SAMPLES), dtype=np.uint8)

    def true_world_T_camera(self) -> FloatArray:
        """The simulator's camera pose in the world (OpenCV frame) ``(4, 4)`` [m], for checks."""
        data: Any = self.plant.data
        pose = np.eye(4)
        # MuJoCo's camera looks along its -z with y up; OpenCV's looks along +z with y down.
        pose[:3, :3] = data.cam_xmat[self._camera].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        pose[:3, 3] = data.cam_xpos[self._camera]
        return pose

    def world_T_camera(self, q: npt.ArrayLike) -> FloatArray:
        """Camera pose (OpenCV frame) in the world from the kinematics at ``q`` ``(4, 4)`` [m]."""
        from carote.kinematics import frame_pose

        return frame_pose(self.plant.robot, q, "ee")

    def localize(self, step: int, state: PlantState) -> PlantState:
        """``state`` with ``target`` replaced by the camera's estimate (a new frame when due).

        Args:
            step: Index of the control step (a frame every :attr:`steps_per_frame` steps).
            state: The plant's state now; its ``q`` is the measured joint state.

        Returns:
            The state the robot reports: its ``target`` is the held estimate.
        """
        if step % self.steps_per_frame == 0:
            self._frame(state)
        return replace(state, target=self.estimate.copy())

    def _frame(self, state: PlantState) -> None:
        started = time.perf_counter()
        image = self.render()
        rendered = time.perf_counter()
        observation = self.detector.observe(image)
        fix = np.full(3, np.nan)
        status: str = observation.rejected or "fix"
        if observation.tag_in_camera is not None:
            position = self._target_in_world(state.q, observation)
            jump = float(np.linalg.norm(position - self.estimate))
            if self._accepted and jump > self.settings.max_jump_m:
                status = "jump"
            else:
                fix = position
                self.estimate = position
                self._accepted = True
        detected = time.perf_counter()
        self.last_image = image
        tracked = detected
        if self.ego_motion is not None:
            normal = None if observation.tag_in_camera is None else observation.tag_in_camera[:3, 2]
            truth = self.true_world_T_camera()
            self.ego_motion.add(image, truth, normal)
            if self.ego_motion_keyframes is not None:
                self.ego_motion_keyframes.add(image, truth, normal)
            tracked = time.perf_counter()
        self.frames.append(
            CameraFrame(
                state.time,
                status,
                fix,
                self.estimate.copy(),
                np.asarray(state.target, dtype=np.float64).copy(),
                rendered - started,
                detected - rendered,
                tracked - detected,
            )
        )

    def _target_in_world(self, q: FloatArray, observation: TagObservation) -> FloatArray:
        assert observation.tag_in_camera is not None
        world_T_target = (
            self.world_T_camera(q) @ observation.tag_in_camera @ np.linalg.inv(TARGET_T_TAG)
        )
        return np.asarray(world_T_target[:3, 3], dtype=np.float64)

    def summary(self) -> dict[str, Any]:
        """Localization error against the truth, losses by reason and the frame rate.

        Returns:
            ``frames``, ``fixes``, ``losses`` (frames without an accepted fix) and
            ``losses_by_reason``; the median and 95th percentile of the fixes' error and of the
            held estimate's error over all frames [m]; the first fix's time [s] (wall-clock
            times are :meth:`timing`'s).
        """
        frames = self.frames
        statuses = [f.status for f in frames]
        fixes = np.array([f.fix for f in frames if f.status == "fix"]).reshape(-1, 3)
        truths = np.array([f.truth for f in frames if f.status == "fix"]).reshape(-1, 3)
        fix_error = np.linalg.norm(fixes - truths, axis=1)
        held_error = np.array([np.linalg.norm(f.estimate - f.truth) for f in frames])

        def stat(values: FloatArray, q: float) -> float | None:
            return float(np.percentile(values, q)) if values.size else None

        first = next((f.time_s for f in frames if f.status == "fix"), None)
        reasons = sorted({s for s in statuses if s != "fix"})
        return {
            "source": "camera",
            "rate_hz": self.settings.rate_hz,
            "resolution_px": [self.settings.width_px, self.settings.height_px],
            "frames": len(frames),
            "fixes": int(fix_error.size),
            "losses": len(frames) - int(fix_error.size),
            "losses_by_reason": {r: statuses.count(r) for r in reasons},
            "first_fix_time_s": first,
            "fix_error_median_m": stat(fix_error, 50),
            "fix_error_p95_m": stat(fix_error, 95),
            "fix_error_max_m": float(fix_error.max()) if fix_error.size else None,
            "estimate_error_median_m": stat(held_error, 50),
            "estimate_error_p95_m": stat(held_error, 95),
            **({} if self.ego_motion is None else {"ego_motion": self.ego_motion.summary()}),
            **(
                {}
                if self.ego_motion_keyframes is None
                else {"ego_motion_keyframes": self.ego_motion_keyframes.summary()}
            ),
        }

    def timing(self) -> dict[str, Any]:
        """Mean wall-clock times of rendering and detection [s] and the rate they allow [Hz].

        With ``ego_motion`` also the mean time of the ego-motion check (both trackers when
        keyframes are on) and the rate of rendering, detection and ego-motion together.
        """
        frames = self.frames
        if not frames:
            return {"frames": 0}
        render = float(np.mean([f.render_s for f in frames]))
        detect = float(np.mean([f.detect_s for f in frames]))
        timing = {
            "render_time_mean_s": render,
            "detect_time_mean_s": detect,
            "frames_per_second": 1.0 / (render + detect),
        }
        if self.ego_motion is not None:
            ego = float(np.mean([f.ego_motion_s for f in frames]))
            timing["ego_motion_time_mean_s"] = ego
            timing["frames_per_second_with_ego_motion"] = 1.0 / (render + detect + ego)
        return timing
