"""The console's 3D view: the robot's MJCF geoms, obstacles, target, orbit sphere, camera, RCM line.

The youBot's URDF has no ``<visual>`` elements, so the robot is drawn from the MuJoCo model's
visual geoms (boxes, cylinders, capsules, spheres) of every body below the world: each body is a
scene frame ``/robot/<body>`` and its geoms hang below it at their fixed local poses. A refresh
then moves only the body frames (one pose per body) and the markers, and only when the
configuration or the command changed, so a robot at rest costs the server nothing.

Frames: the scene is the MuJoCo world (REP-103: x forward, y left, z up, metres).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import viser

    from carote.console.loop import ConsoleLoop, LoopSnapshot

__all__ = ["GEOM_COLOURS", "RobotGeom", "SceneView", "robot_geoms"]

#: Colour of each part of the robot (RGB), by the body's name prefix.
GEOM_COLOURS = {"wheel": (40, 40, 40), "arm": (235, 140, 30), "": (120, 120, 125)}

#: Colour of the obstacles (RGB).
OBSTACLE_COLOUR = (150, 150, 150)


@dataclass(frozen=True, eq=False)
class RobotGeom:
    """One visual geom of the robot, in its body's frame.

    Attributes:
        body: The body's name.
        name: The scene name of the geom.
        kind: ``"box"``, ``"cylinder"``, ``"capsule"`` or ``"sphere"``.
        size: MuJoCo's ``geom_size`` (half extents, or radius and half length) [m].
        position: Position in the body frame [m].
        wxyz: Orientation in the body frame (scalar first).
    """

    body: str
    name: str
    kind: str
    size: np.ndarray
    position: np.ndarray
    wxyz: np.ndarray


#: MuJoCo geom types drawn, by their ``mjtGeom`` value.
_KINDS = {2: "sphere", 3: "capsule", 5: "cylinder", 6: "box"}


def robot_geoms(model: Any, bodies: np.ndarray) -> list[RobotGeom]:
    """The drawable geoms of ``bodies``: boxes, cylinders, capsules, spheres (not planes, meshes).

    Args:
        model: The ``mujoco.MjModel``.
        bodies: Ids of the robot's bodies.

    Returns:
        One entry per geom, in the model's order.
    """
    wanted = {int(b) for b in bodies}
    geoms = []
    for g in range(int(model.ngeom)):
        body = int(model.geom_bodyid[g])
        kind = _KINDS.get(int(model.geom_type[g]))
        if body not in wanted or kind is None:
            continue
        body_name = model.body(body).name
        geoms.append(
            RobotGeom(
                body_name,
                f"/robot/{body_name}/geom_{g}",
                kind,
                np.array(model.geom_size[g], dtype=np.float64),
                np.array(model.geom_pos[g], dtype=np.float64),
                np.array(model.geom_quat[g], dtype=np.float64),
            )
        )
    return geoms


def _colour(body: str) -> tuple[int, int, int]:
    for prefix, colour in GEOM_COLOURS.items():
        if body.startswith(prefix):
            return colour
    return GEOM_COLOURS[""]


class SceneView:
    """The 3D scene of one console session (built once; :meth:`update` per page refresh)."""

    def __init__(self, server: viser.ViserServer, loop: ConsoleLoop) -> None:
        """Draw the ground, obstacles, target, orbit sphere, robot geoms and camera markers.

        Args:
            server: The viser server.
            loop: The loop whose plant's model is drawn.
        """
        import mujoco

        self.server, self.loop = server, loop
        scene = server.scene
        model: Any = loop.plant.model
        self._model = model
        self._data = mujoco.MjData(model)
        target_body = model.body("target").id if _has_body(model, "target") else -1
        # The robot: every body below the world except the target's.
        bodies = np.flatnonzero(
            (np.arange(model.nbody) > 0) & (np.arange(model.nbody) != target_body)
        )
        self.geoms = robot_geoms(model, bodies)
        drawn = sorted({model.body(g.body).id for g in self.geoms})
        self._bodies = np.asarray(drawn, dtype=int)
        self._body_frames = {
            b: scene.add_frame(f"/robot/{model.body(b).name}", show_axes=False) for b in drawn
        }
        for geom in self.geoms:
            self._add_geom(geom)
        self._ee_site = model.site("ee").id
        scene.add_grid("/ground", width=6.0, height=6.0, cell_size=0.5)
        snapshot = loop.snapshot
        # A new page looks at the robot and the target from behind and above the base.
        self._data.qpos[:] = snapshot.qpos
        mujoco.mj_kinematics(model, self._data)
        base = np.array(self._data.body("base_link").xpos[:2])
        target = np.asarray(snapshot.target)
        middle = np.array([*(0.5 * (base + target[:2])), 0.3])
        server.initial_camera.look_at = tuple(middle)
        server.initial_camera.position = tuple(middle + np.array([-1.0, -1.6, 1.1]))
        scene.add_icosphere("/target", radius=0.03, color=(230, 60, 40), position=snapshot.target)
        self.sphere = scene.add_icosphere(
            "/orbit_sphere",
            radius=1.0,
            color=(80, 140, 230),
            wireframe=True,
            opacity=0.25,
            position=snapshot.target,
        )
        for k, obstacle in enumerate(loop.scenario.obstacles):
            self._add_obstacle(k, obstacle)
        self.commanded = scene.add_icosphere("/camera/commanded", 0.02, (60, 200, 90))
        self.actual = scene.add_icosphere("/camera/actual", 0.02, (240, 200, 40))
        self.frustum = scene.add_camera_frustum(
            "/camera/frustum", fov=np.radians(60.0), aspect=4 / 3, scale=0.08
        )
        self.rcm_line = scene.add_line_segments(
            "/rcm_line", np.zeros((1, 2, 3), dtype=np.float32), (230, 60, 40), thickness=0.005
        )
        self._shown: tuple[bytes, tuple[float, float, float]] | None = None

    def _add_geom(self, geom: RobotGeom) -> None:
        scene, colour = self.server.scene, _colour(geom.body)
        pose: dict[str, Any] = {"position": geom.position, "wxyz": geom.wxyz}
        size = geom.size
        if geom.kind == "box":
            scene.add_box(geom.name, colour, tuple(2.0 * size), **pose)
        elif geom.kind == "sphere":
            scene.add_icosphere(geom.name, float(size[0]), colour, **pose)
        elif geom.kind == "cylinder":
            scene.add_cylinder(geom.name, float(size[0]), float(2.0 * size[1]), colour, **pose)
        else:  # capsule: a cylinder and a sphere at each end, along the geom's z axis
            scene.add_frame(geom.name, show_axes=False, **pose)
            scene.add_cylinder(f"{geom.name}/shaft", float(size[0]), float(2.0 * size[1]), colour)
            for end, sign in (("top", 1.0), ("bottom", -1.0)):
                scene.add_icosphere(
                    f"{geom.name}/{end}",
                    float(size[0]),
                    colour,
                    position=(0.0, 0.0, sign * float(size[1])),
                )

    def _add_obstacle(self, k: int, obstacle: Any) -> None:
        scene = self.server.scene
        size = np.asarray(obstacle.size, dtype=np.float64)
        name = f"/obstacles/{k}"
        if obstacle.type == "box":
            scene.add_box(name, OBSTACLE_COLOUR, tuple(2 * size), position=obstacle.center)
        elif obstacle.type == "sphere":
            scene.add_icosphere(name, float(size[0]), OBSTACLE_COLOUR, position=obstacle.center)
        else:
            scene.add_cylinder(
                name,
                radius=float(size[0]),
                height=float(2 * size[1]),
                color=OBSTACLE_COLOUR,
                position=obstacle.center,
            )

    def update(self, snapshot: LoopSnapshot) -> bool:
        """Move the robot and the markers to ``snapshot`` (nothing when it did not change).

        Returns:
            Whether anything was sent.
        """
        import mujoco

        from carote.teleop import orbit_position

        command = snapshot.decision.command
        key = (
            snapshot.qpos.tobytes() + snapshot.target.tobytes(),
            (command.longitude_deg, command.latitude_deg, command.radius_m),
        )
        if key == self._shown:
            return False
        self._shown = key
        data = self._data
        data.qpos[:] = snapshot.qpos
        mujoco.mj_kinematics(self._model, data)
        for b, frame in self._body_frames.items():
            frame.position = np.array(data.xpos[b])
            frame.wxyz = np.array(data.xquat[b])
        self.sphere.scale = float(command.radius_m)
        self.sphere.position = snapshot.target
        self.commanded.position = orbit_position(snapshot.target, command)
        position = np.array(data.site_xpos[self._ee_site])
        rotation = np.array(data.site_xmat[self._ee_site]).reshape(3, 3)
        self.actual.position = position
        wxyz = np.empty(4)
        mujoco.mju_mat2Quat(wxyz, rotation.ravel())
        self.frustum.position, self.frustum.wxyz = position, wxyz
        axis = rotation[:, 2]  # the optical (sagittal) axis of the end effector
        line = np.array([[position, position + axis * 1.5 * command.radius_m]], dtype=np.float32)
        self.rcm_line.points = line
        return True

    def body_positions(self) -> dict[str, np.ndarray]:
        """World position of each drawn body, as last sent [m] (for tests)."""
        return {
            self._model.body(b).name: np.asarray(frame.position, dtype=np.float64)
            for b, frame in self._body_frames.items()
        }


def _has_body(model: Any, name: str) -> bool:
    try:
        model.body(name)
    except KeyError:
        return False
    return True
