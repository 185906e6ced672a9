"""A rosbag2 recorder (MCAP storage) of the orbit teleoperation loop.

Topics and types (frames follow REP-103: x forward, y left, z up, metres and radians; and
REP-105: ``world`` is the fixed frame, ``odom`` the base's odometry frame, here the same as
``world`` because the simulated base has no drift, ``base_link`` the robot base):

==========================  ================================  ========================================
topic                       type                              content
==========================  ================================  ========================================
``/joint_states``           ``sensor_msgs/msg/JointState``    every coordinate of ``q`` and its rate
``/tf``                     ``tf2_msgs/msg/TFMessage``        ``odom -> base_link -> ee``,
                                                              ``world -> target``
``/tf_static``              ``tf2_msgs/msg/TFMessage``        ``world -> odom`` (identity), once
``/cmd_vel``                ``geometry_msgs/msg/Twist``       the base twist command (base frame)
``/arm/command``            ``sensor_msgs/msg/JointState``    arm joint rate commands (``velocity``)
``/orbit/command``          ``carote_msgs/msg/OrbitCommand``  the operator's orbit command
``/orbit/diagnostics``      ``carote_msgs/msg/OrbitDiagnostics``  the controller's diagnostics
``/contact/state``          ``carote_msgs/msg/ContactState``  contact detection and the reaction
``/camera/image/compressed``  ``sensor_msgs/msg/CompressedImage``  eye-in-hand JPEG images
``/camera/camera_info``     ``sensor_msgs/msg/CameraInfo``    its pinhole intrinsics
==========================  ================================  ========================================

Every message is stamped with the simulated time [s] (as nanoseconds from 0, the epoch): the log
time of each record equals its header stamp. ``/orbit/diagnostics`` has one message per step
at which the controller ran (a delayed feedback channel may skip some); ``/contact/state`` one
per step where a contact monitor runs (the console's alarm, ``carote experiment carote``); the
camera topics one per frame given.

The bag is written into ``.<name>.partial/<name>`` beside ``DIR`` and moved to ``DIR`` when
the recorder closes, so a folder named ``DIR`` is always a complete recording.
"""

from __future__ import annotations

import math
import os
import shutil
from collections import Counter
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from rosbags.rosbag2 import Reader, Writer, WriterError
from rosbags.rosbag2.enums import StoragePlugin
from scipy.spatial.transform import Rotation

from carote.recording.errors import RecordingError
from carote.recording.messages import carote_typestore

if TYPE_CHECKING:
    from rosbags.interfaces import Connection

    from carote.aware import ContactEvent
    from carote.recording.sample import CameraFrame, StepSample
    from carote.robots import MobileManipulator
    from carote.sim import PlantState
    from carote.teleop import OrbitCommand, OrbitDiagnostics
    from carote.validation import FloatArray

__all__ = ["TOPICS", "RosbagRecorder", "read_topic_counts"]

#: ``{topic: ROS 2 message type}`` of every topic a recording may hold.
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/arm/command": "sensor_msgs/msg/JointState",
    "/orbit/command": "carote_msgs/msg/OrbitCommand",
    "/orbit/diagnostics": "carote_msgs/msg/OrbitDiagnostics",
    "/contact/state": "carote_msgs/msg/ContactState",
    "/camera/image/compressed": "sensor_msgs/msg/CompressedImage",
    "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
}

#: Frame of the camera images: its optical axis is the end effector's +z axis.
CAMERA_FRAME = "ee"


def _nanoseconds(time_s: float) -> int:
    """``time_s`` [s] as whole nanoseconds (the bag's log time)."""
    return round(time_s * 1e9)


class RosbagRecorder:
    """Writes the loop's state, commands, diagnostics and camera frames to a rosbag2 folder.

    Use as a context manager, or call :meth:`close`::

        with RosbagRecorder("run1", robot) as recorder:
            recorder.write_step(sample)
            recorder.write_frame(frame)

    Attributes:
        path: The recording folder (complete once closed).
        counts: Messages written, by topic.
    """

    def __init__(self, path: str | Path, robot: MobileManipulator) -> None:
        """Open ``<path>.partial`` for writing.

        Args:
            path: The recording folder to create (must not exist).
            robot: The robot whose joint names label ``/joint_states`` and ``/arm/command``.

        Raises:
            RecordingError: ``path`` exists already, or the folder cannot be written.
        """
        self.path = Path(path)
        if self.path.exists():
            raise RecordingError(
                f"--record: {str(self.path)!r} exists already; name a new folder (a recording "
                "is never written over another)"
            )
        self._staging = self.path.with_name(f".{self.path.name}.partial")
        self._partial = self._staging / self.path.name
        shutil.rmtree(self._staging, ignore_errors=True)
        try:
            self._staging.mkdir(parents=True)
            self._writer = Writer(self._partial, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except (OSError, WriterError) as exc:
            raise RecordingError(f"--record: cannot write {str(self.path)!r}: {exc}") from exc
        self._store = carote_typestore()
        self._types: dict[str, Any] = self._store.types
        self._robot = robot
        self._connections: dict[str, Connection] = {
            topic: self._writer.add_connection(topic, msgtype, typestore=self._store)
            for topic, msgtype in TOPICS.items()
        }
        self.counts: Counter[str] = Counter()
        self._closed = False
        self._write("/tf_static", 0, self._tf_message([self._transform(0, "world", "odom")]))

    def __enter__(self) -> RosbagRecorder:
        """The recorder itself."""
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        """Close the bag (also after an error: what was written is kept)."""
        self.close()

    def close(self) -> None:
        """Finish the MCAP file and move it from its staging folder to ``path`` (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()
        os.replace(self._partial, self.path)
        self._staging.rmdir()

    # ----------------------------------------------------------------------------- messages
    def _write(self, topic: str, stamp_ns: int, message: object) -> None:
        data = self._store.serialize_cdr(message, TOPICS[topic])
        self._writer.write(self._connections[topic], stamp_ns, data)
        self.counts[topic] += 1

    def _header(self, stamp_ns: int, frame_id: str) -> Any:
        types = self._types
        stamp = types["builtin_interfaces/msg/Time"](
            sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000
        )
        return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def _transform(
        self, stamp_ns: int, parent: str, child: str, pose: FloatArray | None = None
    ) -> Any:
        """``geometry_msgs/TransformStamped`` of ``child`` in ``parent`` (homogeneous ``pose``)."""
        types = self._types
        pose = np.eye(4) if pose is None else pose
        x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()  # scalar last, as ROS
        return types["geometry_msgs/msg/TransformStamped"](
            header=self._header(stamp_ns, parent),
            child_frame_id=child,
            transform=types["geometry_msgs/msg/Transform"](
                translation=types["geometry_msgs/msg/Vector3"](*map(float, pose[:3, 3])),
                rotation=types["geometry_msgs/msg/Quaternion"](
                    x=float(x), y=float(y), z=float(z), w=float(w)
                ),
            ),
        )

    def _tf_message(self, transforms: list[Any]) -> Any:
        return self._types["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def _joint_state(
        self,
        stamp_ns: int,
        names: tuple[str, ...],
        position: FloatArray,
        velocity: FloatArray,
    ) -> Any:
        return self._types["sensor_msgs/msg/JointState"](
            header=self._header(stamp_ns, ""),
            name=list(names),
            position=np.asarray(position, dtype=np.float64),
            velocity=np.asarray(velocity, dtype=np.float64),
            effort=np.zeros(0, dtype=np.float64),
        )

    # ------------------------------------------------------------------------------ entries
    def write_step(self, sample: StepSample) -> None:
        """Write the state, transforms, commands and diagnostics of one control step.

        Args:
            sample: The loop's state at the end of the step.
        """
        from carote.kinematics import frame_pose

        robot, types = self._robot, self._types
        stamp = _nanoseconds(sample.time_s)
        q = np.asarray(sample.q, dtype=np.float64)
        self._write(
            "/joint_states", stamp, self._joint_state(stamp, robot.joint_names, q, sample.dq)
        )
        world_T_base = frame_pose(robot, q, "base_link")
        world_T_ee = frame_pose(robot, q, robot.ee_frame)
        base_T_ee = np.asarray(np.linalg.solve(world_T_base, world_T_ee), dtype=np.float64)
        world_T_target = np.eye(4)
        world_T_target[:3, 3] = sample.target
        transforms = [
            self._transform(stamp, "odom", "base_link", world_T_base),
            self._transform(stamp, "base_link", "ee", base_T_ee),
            self._transform(stamp, "world", "target", world_T_target),
        ]
        self._write("/tf", stamp, self._tf_message(transforms))
        u = np.asarray(sample.u, dtype=np.float64)
        n_a = robot.n_a
        vector = types["geometry_msgs/msg/Vector3"]
        twist = types["geometry_msgs/msg/Twist"](
            linear=vector(x=float(u[n_a]), y=float(u[n_a + 1]), z=0.0),
            angular=vector(x=0.0, y=0.0, z=float(u[n_a + 2])),
        )
        self._write("/cmd_vel", stamp, twist)
        arm = robot.command_names[:n_a]
        self._write("/arm/command", stamp, self._joint_state(stamp, arm, np.zeros(0), u[:n_a]))
        command = sample.command
        self._write(
            "/orbit/command",
            stamp,
            types["carote_msgs/msg/OrbitCommand"](
                header=self._header(stamp, "world"),
                longitude_deg=float(command.longitude_deg),
                latitude_deg=float(command.latitude_deg),
                radius_m=float(command.radius_m),
                enabled=bool(sample.enabled),
            ),
        )
        if sample.diagnostics is not None:
            self._write("/orbit/diagnostics", stamp, self._diagnostics(stamp, sample))

    def write_plant_step(
        self,
        time_s: float,
        state: PlantState,
        u: FloatArray,
        command: OrbitCommand,
        diagnostics: OrbitDiagnostics | None,
        enabled: bool = True,
    ) -> None:
        """:meth:`write_step` of a plant's state (:class:`carote.sim.PlantState`).

        Args:
            time_s: Simulated time at the end of the step [s].
            state: The plant's state at ``time_s``.
            u: Command applied during the step (see :class:`StepSample`).
            command: The operator's orbit command.
            diagnostics: The controller's diagnostics (``None``: it did not run).
            enabled: Whether the dead-man enable was held.
        """
        from carote.recording.sample import StepSample

        self.write_step(
            StepSample(time_s, state.q, state.dq, state.target, u, command, enabled, diagnostics)
        )

    def write_contact_state(
        self,
        time_s: float,
        in_contact: bool,
        event: ContactEvent | None,
        phase: str = "alarm",
        mapped_obstacles: int = 0,
        removed_speed_mps: float = 0.0,
    ) -> None:
        """Write ``/contact/state``: what the contact monitor saw in the step ending at ``time_s``.

        Args:
            time_s: Simulated time at the end of the step [s].
            in_contact: Whether the detector fired during the step.
            event: The last detected contact (``None`` before the first).
            phase: The reaction's phase (``free``, ``reflex``, ``recovering``), or ``alarm``
                where the contact is only reported.
            mapped_obstacles: Obstacles the reaction has mapped.
            removed_speed_mps: Speed into the contact the reflex removed [m/s].
        """
        types = self._types
        stamp = _nanoseconds(time_s)
        nan = math.nan
        point = (nan, nan, nan) if event is None else tuple(map(float, event.point_world_m))
        force = (nan, nan, nan) if event is None else tuple(map(float, event.force_world_n))
        self._write(
            "/contact/state",
            stamp,
            types["carote_msgs/msg/ContactState"](
                header=self._header(stamp, "world"),
                in_contact=bool(in_contact),
                phase=phase,
                joint="" if event is None else event.joint,
                link="" if event is None else event.link,
                detected_s=nan if event is None else float(event.time_s),
                point=types["geometry_msgs/msg/Point"](*point),
                force=types["geometry_msgs/msg/Vector3"](*force),
                force_n=nan if event is None else float(np.linalg.norm(event.force_world_n)),
                mapped_obstacles=int(mapped_obstacles),
                removed_speed_mps=float(removed_speed_mps),
            ),
        )

    def _diagnostics(self, stamp: int, sample: StepSample) -> Any:
        d = sample.diagnostics
        assert d is not None  # checked by the caller
        clearance = d.min_clearance_m
        return self._types["carote_msgs/msg/OrbitDiagnostics"](
            header=self._header(stamp, "world"),
            rcm_error_m=float(d.rcm_error_m),
            tip_error_m=float(d.tip_error_m),
            radius_m=float(d.radius_m),
            manipulability=float(d.manipulability),
            orbit_scale=float(d.orbit_scale),
            min_clearance_m=math.nan if clearance is None else float(clearance),
            self_distance_m=float(d.self_distance_m),
            levels=list(d.levels),
            task_scales=np.asarray(d.task_scales, dtype=np.float64),
            saturated=list(d.saturated),
            stopped=bool(d.stopped),
            command_clamped=bool(d.command_clamped),
            target_lost=bool(d.target_lost),
        )

    def write_image(
        self,
        time_s: float,
        rgb: npt.NDArray[np.uint8],
        camera_matrix: FloatArray,
        quality: int = 80,
    ) -> None:
        r"""Encode an RGB image as JPEG and write it with its intrinsics (:meth:`write_frame`).

        The vertical field of view comes from the pinhole matrix ``K``:
        :math:`\mathrm{fovy} = 2 \arctan\left(\frac{h / 2}{f_y}\right)`.

        Args:
            time_s: Simulated time the image shows [s].
            rgb: The image ``(height, width, 3)``.
            camera_matrix: Its pinhole matrix ``K`` ``(3, 3)`` [px].
            quality: JPEG quality (0-100).

        Raises:
            RecordingError: The image cannot be encoded.
        """
        import cv2

        height, width = int(rgb.shape[0]), int(rgb.shape[1])
        ok, jpeg = cv2.imencode(
            ".jpg",
            np.ascontiguousarray(rgb[:, :, ::-1]),
            [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)],
        )
        if not ok:
            raise RecordingError(
                f"--record: the {width}x{height} camera image at {time_s} s "
                "could not be encoded as JPEG"
            )
        fovy = math.degrees(2.0 * math.atan(0.5 * height / float(camera_matrix[1][1])))
        from carote.recording.sample import CameraFrame

        self.write_frame(CameraFrame(time_s, jpeg.tobytes(), width, height, fovy))

    def write_frame(self, frame: CameraFrame) -> None:
        r"""Write one camera image and its intrinsics (pinhole from the vertical field of view).

        .. math:: f_y = \frac{h / 2}{\tan(\mathrm{fovy} / 2)}, \quad f_x = f_y,
                  \quad c = \left(\frac{w - 1}{2}, \frac{h - 1}{2}\right)

        (pixel centres at integers, the convention of OpenCV and of ROS ``CameraInfo``; the
        same matrix as :func:`carote.sim.camera_localization.camera_matrix`).

        Args:
            frame: The JPEG image and its size.
        """
        types = self._types
        stamp = _nanoseconds(frame.time_s)
        self._write(
            "/camera/image/compressed",
            stamp,
            types["sensor_msgs/msg/CompressedImage"](
                header=self._header(stamp, CAMERA_FRAME),
                format="jpeg",
                data=np.frombuffer(frame.jpeg, dtype=np.uint8),
            ),
        )
        f = 0.5 * frame.height / math.tan(math.radians(frame.fovy_deg) / 2.0)
        cx, cy = 0.5 * (frame.width - 1), 0.5 * (frame.height - 1)
        roi = types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        self._write(
            "/camera/camera_info",
            stamp,
            types["sensor_msgs/msg/CameraInfo"](
                header=self._header(stamp, CAMERA_FRAME),
                height=frame.height,
                width=frame.width,
                distortion_model="plumb_bob",
                d=np.zeros(5),
                k=np.array([f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0]),
                r=np.eye(3).ravel(),
                p=np.array([f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0]),
                binning_x=0,
                binning_y=0,
                roi=roi,
            ),
        )


def read_topic_counts(path: str | Path) -> dict[str, int]:
    """Messages per topic of the rosbag2 recording ``path``.

    Raises:
        RecordingError: ``path`` is not a readable rosbag2 folder.
    """
    try:
        with Reader(Path(path)) as reader:
            return {c.topic: c.msgcount for c in reader.connections}
    except Exception as exc:  # rosbags raises its own errors and OSErrors
        raise RecordingError(f"{str(path)!r} is not a rosbag2 recording: {exc}") from exc
