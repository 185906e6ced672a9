"""The target localized by the eye-in-hand camera: the tag, its detection, the gates, the loop.

Renders the MuJoCo scene offscreen (EGL or OSMesa, chosen in ``conftest.py``); without an OpenGL
platform every rendering test is skipped with the reason.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from carote.errors import ConfigurationError, RenderingError, ScenarioError
from carote.experiments.orbit import load_scenario, run_orbit
from carote.sim import YoubotPlant, build_youbot_scene
from carote.sim.camera_localization import CameraLocalizer, CameraSettings
from carote.sim.scene import TAG_ID, TAG_SIZE_M, TARGET_T_TAG
from carote.vision.fiducial import FiducialDetector, tag_image, tag_object_points

TARGET = (1.1, 0.0, 0.30)
#: The built-in localization scenario's first waypoint, reached: the camera faces the tag from 0.5 m.
START = """
[operator]
waypoints = [[180.0, -12.0, 0.5, 2.0]]
[localization]
source = "camera"
rate_hz = 5.0
"""


def _localizer_at_start() -> CameraLocalizer:
    """A localizer on a plant driven to the first waypoint of the camera scenario."""
    plant = YoubotPlant(build_youbot_scene((), TARGET), 0.01)
    try:
        return CameraLocalizer(plant, CameraSettings(rate_hz=10.0), TARGET, 0.01)
    except RenderingError as exc:
        pytest.skip(f"offscreen rendering is unavailable here: {exc}")


@pytest.fixture(scope="module")
def converged() -> dict[str, Any]:
    """A short closed-loop run with the camera, and one frame at its end."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        scenario = load_scenario(START, "camera_start")
        try:
            summary = run_orbit(scenario, tmp, progress=False)
        except RenderingError as exc:
            pytest.skip(f"offscreen rendering is unavailable here: {exc}")
        with np.load(Path(tmp) / "orbit_camera_start" / "timeseries.npz") as data:
            q_end = data["q"][-1]
            settled = float(np.max(data["rcm"][data["t"] >= 1.0]))
    localizer = _localizer_at_start()
    localizer.plant.reset(q_end)
    image = localizer.render()
    return {"summary": summary, "localizer": localizer, "image": image, "settled_rcm": settled}


def test_tag_image_decodes_to_its_id_with_exact_corners() -> None:
    """On a synthetic view (a known homography) the refined corners match the true ones."""
    tag = tag_image(TAG_ID, cell_px=8)  # 80 x 80, black square from 8 to 72
    square = np.array([[8, 8], [72, 8], [72, 72], [8, 72]], dtype=np.float64) - 0.5
    target = np.array([[100.3, 60.2], [190.7, 72.1], [182.4, 160.9], [95.1, 150.6]])
    H = cv2.getPerspectiveTransform(square.astype(np.float32), target.astype(np.float32))
    canvas = cv2.warpPerspective(tag, H, (320, 240), flags=cv2.INTER_LINEAR, borderValue=255)
    K = np.array([[300.0, 0.0, 159.5], [0.0, 300.0, 119.5], [0.0, 0.0, 1.0]])
    observation = FiducialDetector(K, 0.1, TAG_ID, max_reprojection_error_px=50.0).observe(canvas)
    assert observation.corners_px is not None
    assert np.max(np.abs(observation.corners_px - target)) < 0.25
    other = FiducialDetector(K, 0.1, TAG_ID + 1).observe(canvas)
    assert other.rejected == "no tag"


def test_camera_frame_is_the_end_effector_frame_of_the_kinematics(
    converged: dict[str, Any],
) -> None:
    """MuJoCo's camera (looking along -z, y up) turned to OpenCV's axes is ``world_T_ee(q)``."""
    localizer = converged["localizer"]
    plant = localizer.plant
    camera = plant.model.camera("eye_in_hand").id
    world_R_camera = plant.data.cam_xmat[camera].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    pose = localizer.world_T_camera(plant.state().q)
    np.testing.assert_allclose(pose[:3, :3], world_R_camera, atol=1e-9)
    np.testing.assert_allclose(pose[:3, 3], plant.data.cam_xpos[camera], atol=1e-9)


def test_tag_pose_matches_the_simulated_truth(converged: dict[str, Any]) -> None:
    """The detected corners lie on the projection of the true tag, the pose within 1 cm."""
    localizer = converged["localizer"]
    observation = localizer.detector.observe(converged["image"])
    assert observation.rejected == ""
    world_T_tag = np.eye(4)
    world_T_tag[:3, 3] = TARGET
    world_T_tag = world_T_tag @ TARGET_T_TAG
    camera_T_tag = np.linalg.inv(localizer.world_T_camera(localizer.plant.state().q)) @ world_T_tag
    corners = (camera_T_tag[:3, :3] @ tag_object_points(TAG_SIZE_M).T).T + camera_T_tag[:3, 3]
    pixels = (localizer.K @ corners.T).T
    pixels = pixels[:, :2] / pixels[:, 2:]
    assert np.max(np.linalg.norm(observation.corners_px - pixels, axis=1)) < 0.3
    assert np.linalg.norm(observation.tag_in_camera[:3, 3] - camera_T_tag[:3, 3]) < 0.01


def test_bad_frames_give_no_fix(converged: dict[str, Any]) -> None:
    """No tag, the tag near the border, motion blur and a large reprojection error: no fix."""
    detector = converged["localizer"].detector
    image = cv2.cvtColor(converged["image"], cv2.COLOR_RGB2GRAY)
    sharp = detector.observe(image)
    assert sharp.rejected == ""
    assert sharp.edge_width_px < detector.max_edge_width_px
    assert detector.observe(np.full_like(image, 128)).rejected == "no tag"
    corners = sharp.corners_px
    assert corners is not None
    left = int(np.floor(corners[:, 0].min())) - 10  # crop: a corner 10 px from the border
    cropped = np.ascontiguousarray(image[:, left:])
    assert detector.observe(cropped).rejected == ""
    assert replace(detector, edge_margin_px=12.0).observe(cropped).rejected == "edge"
    kernel = np.zeros((9, 9))
    kernel[4, :] = 1.0 / 9.0  # 9 px of horizontal motion during the exposure
    blurred = cv2.filter2D(image, -1, kernel)
    observation = detector.observe(blurred)
    assert observation.rejected in ("blur", "no tag")
    if observation.rejected == "blur":
        assert observation.edge_width_px > detector.max_edge_width_px
    assert sharp.reprojection_error_px < 0.2
    strict = replace(detector, max_reprojection_error_px=0.1 * sharp.reprojection_error_px)
    assert strict.observe(image).rejected == "reprojection"


def test_a_jump_is_refused_and_the_estimate_held(converged: dict[str, Any]) -> None:
    """Once a fix is accepted, a target seen 10 cm away (the tag moved) gives no new fix."""
    localizer = converged["localizer"]
    plant = localizer.plant
    state = plant.state()
    localizer.localize(0, state)
    first = localizer.frames[-1]
    assert first.status == "fix"
    held = localizer.estimate.copy()
    import mujoco

    body = plant.model.body("target").id
    plant.model.body_pos[body] += np.array([0.0, 0.1, 0.0])
    try:
        mujoco.mj_forward(plant.model, plant.data)
        reported = localizer.localize(localizer.steps_per_frame, plant.state())
    finally:
        plant.model.body_pos[body] -= np.array([0.0, 0.1, 0.0])
        mujoco.mj_forward(plant.model, plant.data)
    assert localizer.frames[-1].status == "jump"
    np.testing.assert_array_equal(reported.target, held)


def test_closed_loop_with_the_camera_localizes_within_a_centimetre(
    converged: dict[str, Any],
) -> None:
    """The run's summary reports the localization; its fixes are close to the truth."""
    summary = converged["summary"]
    localization = summary["localization"]
    assert localization["frames"] == 10  # 2 s at 5 Hz
    assert localization["fixes"] + localization["losses"] == localization["frames"]
    assert localization["fixes"] >= 8
    assert localization["fix_error_p95_m"] < 0.01
    assert summary["camera_timing"]["frames_per_second"] > 0.0
    # A 2 s run is too short for the summary's convergence (1 s on the manifold), so its max
    # spans the approach; the last second is on the manifold.
    assert converged["settled_rcm"] < 0.015


@pytest.mark.parametrize(
    ("entry", "key"),
    [
        ('source = "stereo"', "source"),
        ("rate_hz = 30.0", "localization.rate_hz"),
        ("rate_hz = 0.0", "rate_hz"),
        ("width_px = 4000", "width_px"),
        ("height_px = 2.5", "height_px"),
        ("max_jump_m = -1.0", "max_jump_m"),
        ("min_keyframe_parallax_px = 150.0", r"min_keyframe_parallax_px must lie in \[0, 100\]"),
    ],
)
def test_bad_localization_tables_are_refused(entry: str, key: str) -> None:
    text = f"[operator]\nwaypoints = [[180.0, -12.0, 0.5, 1.0]]\n[localization]\n{entry}\n"
    with pytest.raises((ScenarioError, ConfigurationError), match=key):
        load_scenario(text, "bad")


def test_ground_truth_is_the_default_source() -> None:
    scenario = load_scenario("[operator]\nwaypoints = [[180.0, -12.0, 0.5, 1.0]]\n", "plain")
    assert scenario.localization["source"] == "ground_truth"


def test_relative_pose_maps_points_of_camera_j_into_camera_i() -> None:
    """``X_i = R_ij X_j + t_ij`` with the true scale, and the unit direction returned."""
    from scipy.spatial.transform import Rotation

    from carote.vision.ego_motion import relative_pose

    rng = np.random.default_rng(3)
    poses = []
    for _ in range(2):
        pose = np.eye(4)
        pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        pose[:3, 3] = rng.normal(size=3)
        poses.append(pose)
    R, t = relative_pose(*poses)
    point_w = rng.normal(size=3)
    in_i = poses[0][:3, :3].T @ (point_w - poses[0][:3, 3])
    in_j = poses[1][:3, :3].T @ (point_w - poses[1][:3, 3])
    scale = np.linalg.norm(poses[0][:3, :3].T @ (poses[1][:3, 3] - poses[0][:3, 3]))
    np.testing.assert_allclose(R @ in_j + scale * t, in_i, atol=1e-12)
    assert np.isclose(np.linalg.norm(t), 1.0)


def _sideways_steps(
    plant: YoubotPlant, settings: CameraSettings, frames: int, step_m: float, turn_deg: float
) -> tuple[dict[str, Any], list[np.ndarray]]:
    """Frames with the base stepping ``step_m`` sideways and turning ``turn_deg`` each, from
    the plant's configuration; the localization summary and the frames' grey images."""
    try:
        localizer = CameraLocalizer(plant, settings, TARGET, 0.01)
    except RenderingError as exc:
        pytest.skip(f"offscreen rendering is unavailable here: {exc}")
    q = plant.state().q.copy()
    robot = plant.robot
    images = []
    try:
        for k in range(frames):
            shifted = q.copy()
            shifted[robot.n_a + 1] += step_m * k
            shifted[robot.n_a + 2] += np.deg2rad(turn_deg) * k
            localizer.localize(k * localizer.steps_per_frame, plant.reset(shifted))
            assert localizer.last_image is not None
            images.append(cv2.cvtColor(localizer.last_image, cv2.COLOR_RGB2GRAY))
    finally:
        localizer.close()
        plant.reset(q)
    return localizer.summary(), images


def test_ego_motion_of_sideways_steps_is_close_to_the_truth(converged: dict[str, Any]) -> None:
    """Three frames, the base stepping 2 cm sideways and turning 1 deg each, in the textured
    scene (floor, backdrop, stand, crates: features at many depths): each pair's rotation is
    estimated to a small fraction of the true one, its translation direction to a degree or
    two, and the tag gives a fix in every frame (the textures decode as no tag).

    Measured here (Mesa EGL): pair rotation error 0.006 deg, translation 0.16 deg; the hard
    triplet of the same pairs is *worse* (0.012 deg, 0.18 deg), bounded but not asserted better.
    """
    plant = converged["localizer"].plant
    settings = CameraSettings(width_px=640, height_px=480, ego_motion=True)
    summary, images = _sideways_steps(plant, settings, 3, 0.02, 1.0)
    assert summary["fixes"] == 3
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    )
    for image in images:  # no false tag of any id in the textures
        _, ids, _ = detector.detectMarkers(image)
        assert ids is not None
        assert ids.reshape(-1).tolist() == [TAG_ID]
    check = summary["ego_motion"]
    assert check["pairs"] == 2
    assert check["pairs_without_pose"] == 0
    assert check["true_rotation_median_deg"] == pytest.approx(1.0, abs=1e-6)
    # A tenth of the true rotation: far better than taking the camera for still.
    assert check["pair_rotation_error_median_deg"] < 0.1 * check["true_rotation_median_deg"]
    assert check["pair_translation_error_median_deg"] < 2.0
    assert check["triplet_pairs"] == 2  # the third frame closes one triplet: its two pairs
    assert check["triplet_hard_rotation_error_median_deg"] < 0.1
    assert check["triplet_hard_translation_error_median_deg"] < 5.0


def test_keyframes_lengthen_the_baseline_and_sharpen_the_translation(
    converged: dict[str, Any],
) -> None:
    """Seven frames 5 mm and 0.25 deg apart: consecutive pairs see an 8 mm baseline; keyframes
    12 px of feature motion apart span two or three frames, and every keyframe pair's
    translation direction is within a degree.

    Measured here (Mesa EGL), median / 90th percentile: consecutive pairs 0.013 / 0.24 deg
    rotation and 0.11 / 25 deg translation direction (one of six pairs off), keyframe pairs
    0.008 / 0.012 deg and 0.08 / 0.15 deg.
    """
    plant = converged["localizer"].plant
    settings = CameraSettings(
        width_px=640, height_px=480, ego_motion=True, min_keyframe_parallax_px=12.0
    )
    summary, _ = _sideways_steps(plant, settings, 7, 0.005, 0.25)
    consecutive, keyframes = summary["ego_motion"], summary["ego_motion_keyframes"]
    assert consecutive["pairs"] == 6
    assert consecutive["frames_apart_median"] == 1.0
    assert keyframes["pairs"] >= 2
    assert keyframes["pairs_without_pose"] == 0
    assert keyframes["frames_apart_median"] >= 2.0
    assert keyframes["true_baseline_median_m"] > 1.5 * consecutive["true_baseline_median_m"]
    assert keyframes["pair_rotation_error_p90_deg"] < 0.05
    assert keyframes["pair_translation_error_p90_deg"] < 1.0


@pytest.mark.parametrize("parallax", [-1.0, 101.0])
def test_a_keyframe_parallax_outside_its_range_is_refused(parallax: float) -> None:
    from carote.sim.ego_motion_check import EgoMotionCheck

    with pytest.raises(
        ConfigurationError, match=r"min_keyframe_parallax_px must lie in \[0, 100\]"
    ):
        EgoMotionCheck(np.eye(3), parallax)


def test_surroundings_are_visual_only_and_leave_the_physics_unchanged() -> None:
    """The textured floor, backdrop, stand and crates collide with nothing: the same commands
    give bit-identical trajectories with and without them."""
    import mujoco

    bare = build_youbot_scene((), TARGET, surroundings=False)
    dressed = build_youbot_scene((), TARGET)
    model: Any = dressed
    before = {bare.geom(k).name for k in range(bare.ngeom)}  # type: ignore[attr-defined]
    added = [k for k in range(model.ngeom) if model.geom(k).name not in before]
    assert len(added) == 5  # backdrop, stand, three crates
    for geom in added:
        assert model.geom_contype[geom] == 0
        assert model.geom_conaffinity[geom] == 0
    trajectories = []
    for model in (bare, dressed):
        data = mujoco.MjData(model)
        data.ctrl[:] = 0.3 * np.sin(np.arange(model.nu))
        for _ in range(200):
            mujoco.mj_step(model, data)
        trajectories.append(np.concatenate([data.qpos, data.qvel]))
    np.testing.assert_array_equal(trajectories[0], trajectories[1])
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    )
    for name in (
        "surroundings_concrete",
        "surroundings_plaster",
        "surroundings_wood",
    ):  # the textures decode as no tag
        texture = model.texture(name)
        size = (int(texture.height[0]), int(texture.width[0]), 3)
        start = int(texture.adr[0])
        rgb = model.tex_data[start : start + int(np.prod(size))].reshape(size)
        _, ids, _ = detector.detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
        assert ids is None or len(ids) == 0, name


def test_exposure_blurs_only_a_moving_camera(converged: dict[str, Any]) -> None:
    """At rest the exposure's renders coincide; turning the base at 1 rad/s smears the tag."""
    plant = converged["localizer"].plant
    try:
        localizer = CameraLocalizer(plant, CameraSettings(exposure_s=0.04), TARGET, 0.01)
    except RenderingError as exc:
        pytest.skip(f"offscreen rendering is unavailable here: {exc}")
    plant.data.qvel[:] = 0.0
    still = localizer.render()
    sharp = converged["localizer"].render()
    yaw = plant.model.joint("base_yaw").dofadr[0]
    plant.data.qvel[yaw] = 1.0
    try:
        moving = localizer.render()
    finally:
        plant.data.qvel[yaw] = 0.0
        localizer.close()
    assert np.abs(still.astype(int) - sharp.astype(int)).max() <= 1
    observation = converged["localizer"].detector.observe(moving)
    assert observation.rejected in ("blur", "no tag") or (
        observation.edge_width_px > converged["localizer"].detector.observe(sharp).edge_width_px
    )


@pytest.mark.parametrize("name", ["crate", "backdrop", "target_stand", "stand", "wood"])
def test_an_obstacle_may_share_a_name_with_the_surroundings(name: str) -> None:
    """The surroundings' geoms are named ``surroundings_*``: any obstacle name still builds."""
    import mujoco

    from carote.sim.scene import SceneObstacle

    obstacle = SceneObstacle("box", (2.0, 1.0, 0.5), (0.1, 0.1, 0.1), name)
    model = build_youbot_scene((obstacle,), TARGET)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(model.ngeom)]
    named = [n for n in names if n]
    assert len(named) == len(set(named))
    assert f"{name}_0" in named


def test_the_surroundings_prefix_is_refused_as_an_obstacle_name() -> None:
    from carote.sim.scene import SceneObstacle

    with pytest.raises(ConfigurationError, match="reserved"):
        SceneObstacle("box", (2.0, 1.0, 0.5), (0.1, 0.1, 0.1), "surroundings_crate")
