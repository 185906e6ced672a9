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


def test_localization_noise_statistics_and_losses() -> None:
    from carote.sim import LocalizationNoise

    noise = LocalizationNoise(
        sigma_m=0.01, outlier_rate=0.1, outlier_sigma_m=0.5, loss_rate=0.2, seed=3
    )
    samples = [noise.observe(np.zeros(3)) for _ in range(4000)]
    seen = np.array([s for s in samples if s is not None])
    assert abs(1.0 - len(seen) / 4000 - 0.2) < 0.03
    outliers = np.linalg.norm(seen, axis=1) > 0.1
    assert abs(outliers.mean() - 0.1) < 0.03
    assert abs(np.std(seen[~outliers]) - 0.01) < 0.002
    again = LocalizationNoise(
        sigma_m=0.01, outlier_rate=0.1, outlier_sigma_m=0.5, loss_rate=0.2, seed=3
    )
    first = again.observe(np.zeros(3))
    assert (first is None and samples[0] is None) or np.allclose(first, samples[0])  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError):
        LocalizationNoise(loss_rate=1.5)


def test_delayed_channel_latency_jitter_drops_and_order() -> None:
    from carote.sim import DelayedChannel

    channel: DelayedChannel[int] = DelayedChannel(delay_s=0.1, jitter_s=0.02, drop_rate=0.2, seed=4)
    delivered = []
    for k in range(1000):
        t = k * 0.01
        channel.send(t, k)
        got = channel.receive(t)
        if got is not None:
            sent, payload = got
            assert sent == payload * 0.01
            assert t - sent >= 0.08 - 1e-12  # never earlier than delay - jitter
            delivered.append(payload)
    assert delivered == sorted(delivered)  # overtaken messages are dropped, never replayed
    assert len(set(delivered)) < 0.8 * 1000  # 20 % lost, and jitter > period overtakes some more
    steady: DelayedChannel[int] = DelayedChannel(delay_s=0.1, drop_rate=0.2, seed=5)
    arrivals = []
    for k in range(1000):
        steady.send(k * 0.01, k)
        got = steady.receive(k * 0.01)
        if got is not None:
            arrivals.append(got[1])
            assert k * 0.01 - got[0] >= 0.1 - 1e-9  # exactly the latency, or older after a drop
    # Without jitter the drops (20 %) and same-step double arrivals (the older is skipped) are lost.
    assert 0.7 < len(set(arrivals)) / 1000 <= 0.82
    with pytest.raises(ConfigurationError, match="jitter_s cannot exceed"):
        DelayedChannel(delay_s=0.01, jitter_s=0.02)


def test_orbit_converges_with_100_ms_delay_each_way() -> None:
    """Feedback and commands both delayed 100 ms (+-20 ms jitter, 5 % loss): stable, converging.

    The gains respect K * RTT < 1 (RTT = 0.2 s); with the default 8/s on the RCM the loop oscillates.
    """
    from carote.sim import DelayedChannel

    plant = YoubotPlant(build_youbot_scene(target_position=(1.1, 0.0, 0.3)), control_dt=0.01)
    robot = plant.robot
    params = OrbitParams(locked_joints=("arm_joint_5",), rcm_gain=4.0, position_gain=1.0)
    controller = OrbitController(robot, params)
    feedback: DelayedChannel[object] = DelayedChannel(0.1, 0.02, 0.05, seed=1)
    commands: DelayedChannel[np.ndarray] = DelayedChannel(0.1, 0.02, 0.05, seed=2)
    errors = []
    for k in range(800):
        t = k * 0.01
        feedback.send(t, plant.state())
        received = feedback.receive(t)
        if received is not None:
            state = received[1]
            out = controller.step(state.q, OrbitCommand(180.0, -12.0, 0.5), state.target, 0.01)  # type: ignore[attr-defined]
            commands.send(t, out.u)
        latest = commands.receive(t)
        stale = latest is None or t - latest[0] > params.command_timeout_s
        plant.step(np.zeros(robot.n_u) if stale else latest[1])  # type: ignore[index]
        pose = frame_pose(robot, plant.state().q, "ee")
        offset = plant.state().target - pose[:3, 3]
        errors.append(float(np.linalg.norm(offset - pose[:3, 2] * (pose[:3, 2] @ offset))))
    assert errors[0] > 0.05
    assert errors[499] < 5e-3
    assert max(errors[500:]) < 5e-3
