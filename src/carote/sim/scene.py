"""MuJoCo scenes of the youBot built from the shipped MJCF (extra ``sim``).

:func:`build_youbot_scene` adds to the robot: joint-level velocity servos on the arm (forces within
the joints' effort limits), velocity servos on the planar base joints (x, y, yaw), an eye-in-hand
camera whose optical axis is the end effector's z axis, a target carrying a fiducial frame and an
AprilTag 36h11 on its face towards ``-x`` (:data:`TARGET_T_TAG`), visual-only textured surroundings
(:mod:`carote.sim.surroundings`) and any number of obstacles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import ConfigurationError
from carote.robots.youbot import youbot_mjcf_path
from carote.robots.youbot_description import ARM_JOINTS
from carote.sim.gl_platform import choose_gl_platform
from carote.sim.surroundings import SURROUNDINGS_PREFIX, add_surroundings

__all__ = [
    "TAG_ID",
    "TAG_SIZE_M",
    "TARGET_HALF_SIDE_M",
    "TARGET_T_TAG",
    "SceneObstacle",
    "build_youbot_scene",
]

BASE_JOINTS = ("base_x", "base_y", "base_yaw")

#: Half the side of the target's cube [m].
TARGET_HALF_SIDE_M = 0.03
#: Id of the 36h11 tag on the target.
TAG_ID = 0
#: Half the thickness of the plate that carries the tag's texture [m].
_TAG_PLATE_HALF_M = 0.0005
#: Side of the tag's black square [m]: the plate's face spans the tag and a one-cell white margin
#: (10 cells), the black square 8 of them.
TAG_SIZE_M = 2.0 * TARGET_HALF_SIDE_M * 8.0 / 10.0
#: Pose of the tag frame (x right, y up in the tag's image, z out of it) in the target's frame,
#: on the face towards ``-x``: tag x = world -y, tag y = world z, tag z = world -x.
TARGET_T_TAG = np.array(
    [
        [0.0, 0.0, -1.0, -(TARGET_HALF_SIDE_M + 2.0 * _TAG_PLATE_HALF_M)],
        [-1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


@dataclass(frozen=True)
class SceneObstacle:
    """An obstacle of a scenario: ``type`` "box", "sphere" or "cylinder", centre [m] and size.

    ``size``: box half-extents (3), sphere radius (1), cylinder radius and half-height (2).
    """

    type: str
    center: tuple[float, float, float]
    size: tuple[float, ...]
    name: str = "obstacle"

    def __post_init__(self) -> None:
        """Check the type, the number and sign of the size values, and the centre.

        Raises:
            ConfigurationError: An unknown type, a size that does not fit it, or a name in the
                surroundings' namespace (``surroundings_*``, :mod:`carote.sim.surroundings`).
            InputError: ``center`` is not three finite values.
        """
        if self.name.startswith(SURROUNDINGS_PREFIX):
            raise ConfigurationError(
                f"obstacle name {self.name!r}: names starting with {SURROUNDINGS_PREFIX!r} are "
                "reserved for the scene's visual surroundings"
            )
        expected = {"box": 3, "sphere": 1, "cylinder": 2}
        if self.type not in expected:
            raise ConfigurationError(
                f"unknown obstacle type {self.type!r}; use box, sphere or cylinder"
            )
        if len(self.size) != expected[self.type] or any(float(v) <= 0.0 for v in self.size):
            raise ConfigurationError(
                f"a {self.type} obstacle needs {expected[self.type]} positive size value(s), got {self.size}"
            )
        check.vector("center", self.center, 3)


#: Collision bit of the arm's capsules when ``arm_collisions`` is on (obstacles accept it).
ARM_COLLISION_BIT = 2

#: Force limits [N, N, N m] of the base motors (the youBot's wheels, lumped).
BASE_FORCE_LIMITS = (300.0, 300.0, 100.0)


def build_youbot_scene(
    obstacles: Sequence[SceneObstacle] = (),
    target_position: npt.ArrayLike = (1.1, 0.0, 0.3),
    physics_dt: float = 0.002,
    arm_collisions: bool = False,
    surroundings: bool = True,
) -> object:
    """Compile the youBot scene; returns a ``mujoco.MjModel``.

    Args:
        obstacles: Obstacles to place in the world.
        target_position: Position [m] of the target (a small box with a site ``target``).
        physics_dt: Physics time step [s] (0.5-5 ms).
        arm_collisions: Let the arm links' capsules collide with the obstacles (and nothing else:
            not the floor, the target or each other). Off by default, where the robot's geoms are
            visual only.
        surroundings: Texture the floor and put a stand and three low crates, all textured,
            around the target (:func:`carote.sim.surroundings.add_surroundings`): visual only,
            so the physics is the same; the eye-in-hand camera then sees features at many
            depths, not only on the tag's plane.
    """
    choose_gl_platform()  # MuJoCo reads MUJOCO_GL on its first import: a strip may be rendered
    import mujoco

    dt = check.scalar("physics_dt", physics_dt, minimum=0.0, strict=True)
    if not 5e-4 <= dt <= 5e-3:
        raise ConfigurationError(f"physics_dt must lie in [0.5, 5] ms, got {dt * 1e3:.3g} ms")
    target = check.vector("target_position", target_position, 3)
    spec = mujoco.MjSpec.from_file(youbot_mjcf_path())
    spec.option.timestep = dt
    limits = [joint.effort for joint in ARM_JOINTS] + list(BASE_FORCE_LIMITS)
    names = [joint.name for joint in ARM_JOINTS] + list(BASE_JOINTS)
    for name, limit in zip(names, limits, strict=True):
        actuator = spec.add_actuator(name=f"motor_{name}", target=name)
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.set_to_motor()
        actuator.ctrllimited = True
        actuator.ctrlrange = np.array([-limit, limit])
    ee = next(site for site in spec.sites if site.name == "ee")
    parent = ee.parent
    camera = parent.add_camera(name="eye_in_hand", pos=ee.pos)
    # MuJoCo cameras look along their -z axis: turn by pi about x so the view is the ee's +z.
    camera.quat = np.array([0.0, 1.0, 0.0, 0.0])
    camera.fovy = 60.0
    body = spec.worldbody.add_body(name="target", pos=target)
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=np.full(3, TARGET_HALF_SIDE_M),
        rgba=np.array([0.9, 0.2, 0.2, 1.0]),
    )
    body.add_site(name="target", size=np.array([0.01, 0.01, 0.01]))
    _add_tag_plate(spec, body)
    if surroundings:
        add_surroundings(spec, target, TARGET_HALF_SIDE_M)
    kinds = {
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
        "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    }
    for index, obstacle in enumerate(obstacles):
        size = np.zeros(3)
        size[: len(obstacle.size)] = obstacle.size
        spec.worldbody.add_geom(
            name=f"{obstacle.name}_{index}",
            type=kinds[obstacle.type],
            size=size,
            pos=np.asarray(obstacle.center, dtype=np.float64),
            rgba=np.array([0.3, 0.3, 0.8, 0.6]),
            conaffinity=ARM_COLLISION_BIT | 1 if arm_collisions else 1,
        )
    if arm_collisions:
        for geom in spec.geoms:
            if geom.name.startswith("arm_link_") and geom.name.endswith("_shape"):
                geom.contype = ARM_COLLISION_BIT
                geom.conaffinity = 0
    return spec.compile()


def _add_tag_plate(spec: object, body: object) -> None:
    """Put the 36h11 tag :data:`TAG_ID` on the target's ``-x`` face: a thin, visual-only plate.

    The tag's image is made here by OpenCV (no file); MuJoCo maps a 2-D texture onto each face
    of a box mirrored left to right as seen from outside, hence the flip. Without OpenCV (the
    ``vision`` extra) the target carries no tag and the camera localization cannot run; the
    plate has no collisions and the target body no joint, so the physics is the same either way.
    """
    import importlib.util

    import mujoco

    if importlib.util.find_spec("cv2") is None:  # pragma: no cover - no vision extra
        return
    from carote.vision.fiducial import tag_image

    image = np.ascontiguousarray(np.fliplr(tag_image(TAG_ID, cell_px=16)))
    texture = spec.add_texture(  # type: ignore[attr-defined]
        name="target_tag",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        width=image.shape[1],
        height=image.shape[0],
        nchannel=3,
    )
    texture.data = np.repeat(image[:, :, np.newaxis], 3, axis=2).tobytes()
    material = spec.add_material(name="target_tag")  # type: ignore[attr-defined]
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "target_tag"
    body.add_geom(  # type: ignore[attr-defined]
        name="target_tag",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=np.array([_TAG_PLATE_HALF_M, TARGET_HALF_SIDE_M, TARGET_HALF_SIDE_M]),
        pos=np.array([-(TARGET_HALF_SIDE_M + _TAG_PLATE_HALF_M), 0.0, 0.0]),
        material="target_tag",
        contype=0,
        conaffinity=0,
    )
