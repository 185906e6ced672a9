"""The shipped youBot files equal the generator's output and agree with each other in MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from carote.kinematics import frame_pose, jacobian_split
from carote.robots import youbot, youbot_mjcf_path, youbot_urdf_path
from carote.robots.youbot_description import generate_mjcf, generate_urdf


def test_shipped_files_are_up_to_date() -> None:
    with open(youbot_urdf_path()) as urdf, open(youbot_mjcf_path()) as mjcf:
        assert urdf.read() == generate_urdf()
        assert mjcf.read() == generate_mjcf()


@pytest.fixture(scope="module")
def mujoco_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(youbot_mjcf_path())


def test_mujoco_and_pinocchio_agree(mujoco_model: mujoco.MjModel) -> None:
    """Every link's pose and the end-effector Jacobian at 100 random configurations, to 1e-9."""
    robot = youbot()
    data = mujoco.MjData(mujoco_model)
    qpos_index = {
        name: mujoco_model.jnt_qposadr[mujoco_model.joint(name).id] for name in robot.joint_names
    }
    dof_index = [mujoco_model.jnt_dofadr[mujoco_model.joint(name).id] for name in robot.joint_names]
    links = ["base_link", "arm_link_0", *[f"arm_link_{i}" for i in range(1, 6)]]
    links += ["wheel_fl", "wheel_fr", "wheel_bl", "wheel_br"]
    site = mujoco_model.site("ee").id
    rng = np.random.default_rng(7)
    jacp = np.zeros((3, mujoco_model.nv))
    jacr = np.zeros((3, mujoco_model.nv))
    for _ in range(100):
        q = robot.random_configuration(rng)
        for i, name in enumerate(robot.joint_names):
            data.qpos[qpos_index[name]] = q[i]
        mujoco.mj_kinematics(mujoco_model, data)
        mujoco.mj_comPos(mujoco_model, data)
        for link in links:
            body = mujoco_model.body(link).id
            pose = frame_pose(robot, q, link)
            np.testing.assert_allclose(data.xpos[body], pose[:3, 3], atol=1e-9)
            np.testing.assert_allclose(data.xmat[body].reshape(3, 3), pose[:3, :3], atol=1e-9)
        ee = frame_pose(robot, q, "ee")
        np.testing.assert_allclose(data.site_xpos[site], ee[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), ee[:3, :3], atol=1e-9)
        mujoco.mj_jacSite(mujoco_model, data, jacp, jacr, site)
        expected = np.vstack([jacp, jacr])[:, dof_index]
        np.testing.assert_allclose(jacobian_split(robot, q, "ee").coordinates, expected, atol=1e-9)


def test_mujoco_model_has_the_same_inertia(mujoco_model: mujoco.MjModel) -> None:
    robot = youbot()
    urdf_mass = sum(inertia.mass for inertia in robot.pinocchio_model.inertias)
    assert float(mujoco_model.body_mass.sum()) == pytest.approx(urdf_mass, rel=1e-12)
    assert urdf_mass == pytest.approx(
        22.0 + 4 * 1.4 + 0.961 + 1.390 + 1.318 + 0.821 + 0.769 + 0.687
    )
