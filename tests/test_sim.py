"""The MuJoCo youBot plant: servos, frames, camera, and the orbit controller in closed loop."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from carote.errors import ConfigurationError
from carote.kinematics import frame_pose
from carote.sim import SceneObstacle, YoubotPlant, build_youbot_scene
from carote.teleop import OrbitCommand, OrbitController, OrbitParams


@pytest.fixture(scope="module")
def plant() -> YoubotPlant:
    return YoubotPlant(build_youbot_scene([SceneObstacle("sphere", (2.0, 2.0, 0.3), (0.1,))]))


@pytest.mark.parametrize("index", range(8))
def test_velocity_servos_track_every_command(plant: YoubotPlant, index: int) -> None:
    robot = plant.robot
    start = robot.home()
    start[robot.n_a + 2] = 0.7  # a heading, so the base twist is not the world velocity
    plant.reset(start)
    u = np.zeros(robot.n_u)
    u[index] = 0.2
    for _ in range(50):
        state = plant.step(u)
        assert np.all(np.abs(state.tau) <= plant.effort_limits + 1e-9)
    np.testing.assert_allclose(state.dq, robot.command_map(state.q) @ u, atol=2e-3)


def test_plant_and_model_agree_on_the_end_effector(plant: YoubotPlant) -> None:
    robot = plant.robot
    rng = np.random.default_rng(0)
    site = plant.model.site("ee").id  # type: ignore[attr-defined]
    camera = plant.model.camera("eye_in_hand").id  # type: ignore[attr-defined]
    for _ in range(5):
        q = robot.random_configuration(rng)
        plant.reset(q)
        pose = frame_pose(robot, q, "ee")
        np.testing.assert_allclose(plant.data.site_xpos[site], pose[:3, 3], atol=1e-9)
        # MuJoCo cameras look along -z: the camera's -z is the end effector's z (optical axis).
        view = -plant.data.cam_xmat[camera].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(view, pose[:3, 2], atol=1e-9)
    mujoco.mj_forward(plant.model, plant.data)


def test_orbit_controller_in_closed_loop_with_mujoco() -> None:
    """RCM error < 5 mm within 3 s and < 1.5 cm during a transverse orbit (figs. 3.3-3.4 set-up)."""
    plant = YoubotPlant(build_youbot_scene(target_position=(1.1, 0.0, 0.3)), control_dt=0.01)
    controller = OrbitController(plant.robot, OrbitParams(locked_joints=("arm_joint_5",)))
    errors = []
    for k in range(900):
        state = plant.state()
        t = max(k - 300, 0) * 0.01  # the scripted operator eases into the orbit over 2 s
        longitude = 180.0 + 30.0 * math.sin(2 * math.pi * t / 8.0) * min(1.0, t / 2.0)
        out = controller.step(state.q, OrbitCommand(longitude, -12.0, 0.5), state.target, 0.01)
        assert np.all(np.abs(out.u) <= plant.robot.velocity_limit + 1e-12)
        plant.step(out.u)
        errors.append(out.diagnostics.rcm_error_m)
    assert errors[0] > 0.05
    assert errors[299] < 5e-3
    assert max(errors[300:]) < 1.5e-2


def test_bad_scene_and_plant_parameters() -> None:
    with pytest.raises(ConfigurationError, match="unknown obstacle type"):
        SceneObstacle("cone", (0, 0, 0), (1.0,))
    with pytest.raises(ConfigurationError, match="positive size"):
        SceneObstacle("box", (0, 0, 0), (1.0, 1.0))
    with pytest.raises(ConfigurationError, match="physics_dt"):
        build_youbot_scene(physics_dt=0.02)
    model = build_youbot_scene()
    with pytest.raises(ConfigurationError, match="multiple of the physics step"):
        YoubotPlant(model, control_dt=0.003)
    with pytest.raises(ConfigurationError, match="stable servo"):
        YoubotPlant(model, servo_bandwidth=1000.0)
