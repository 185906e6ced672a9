"""The eye-in-hand camera stream: JPEG frames rendered in their own thread.

The thread owns its OpenGL context and its own ``MjData``: each frame it copies the newest
``qpos`` from the loop's :class:`~carote.console.loop.LoopSnapshot`, computes the kinematics,
renders the scene's ``eye_in_hand`` camera (320x240 by default) and encodes a JPEG
(OpenCV). The control loop only publishes its snapshot, so a slow renderer (OSMesa on a CPU:
tens of milliseconds a frame) lowers the frame rate, never the control rate.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.console.timing import PeriodMeter
from carote.recording.sample import CameraFrame

if TYPE_CHECKING:
    from carote.console.loop import ConsoleLoop

__all__ = ["CameraStream"]


class CameraStream:
    """Renders the eye-in-hand camera of a :class:`ConsoleLoop` at up to ``fps`` frames/s.

    Attributes:
        latest: The newest frame (``None`` before the first).
        latest_rgb: Its pixels ``(height, width, 3)``.
        meter: Time between frames.
        frames: Frames rendered.
    """

    def __init__(
        self,
        loop: ConsoleLoop,
        width: int = 320,
        height: int = 240,
        fps: float = 15.0,
        quality: int = 80,
        on_frame: Callable[[CameraFrame], None] | None = None,
    ) -> None:
        """Prepare (the thread starts with :meth:`start`).

        Args:
            loop: The loop whose snapshots are rendered.
            width: Image width [px].
            height: Image height [px].
            fps: Highest frame rate [1/s].
            quality: JPEG quality (0-100).
            on_frame: Called with each frame, in the camera's thread.
        """
        self.loop = loop
        self.width, self.height = width, height
        self.period_s = 1.0 / fps
        self.quality = quality
        self.on_frame = on_frame
        self.latest: CameraFrame | None = None
        self.latest_rgb: np.ndarray | None = None
        self.meter = PeriodMeter(self.period_s)
        self.frames = 0
        self.error = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="carote-camera", daemon=True)

    def start(self) -> None:
        """Start rendering."""
        self._thread.start()

    def stop(self) -> None:
        """Stop rendering and wait for the thread."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        from carote.sim.gl_platform import choose_gl_platform

        choose_gl_platform()
        import cv2
        import mujoco

        model: Any = self.loop.plant.model
        data = mujoco.MjData(model)
        try:
            renderer = mujoco.Renderer(model, self.height, self.width)
        except Exception as exc:  # GL platforms fail in many ways; the page says so
            self.error = f"camera unavailable: {exc}"
            return
        fovy = float(model.cam("eye_in_hand").fovy[0])
        encode = [int(cv2.IMWRITE_JPEG_QUALITY), self.quality]
        try:
            while not self._stop.is_set():
                begun = time.perf_counter()
                self.meter.tick(begun)
                snapshot = self.loop.snapshot
                data.qpos[:] = snapshot.qpos
                mujoco.mj_kinematics(model, data)
                mujoco.mj_camlight(model, data)
                renderer.update_scene(data, camera="eye_in_hand")
                flags = renderer.scene.flags  # no shadows: 8 instead of 75 ms a frame (OSMesa)
                flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                rgb = renderer.render()
                ok, jpeg = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), encode)
                if ok:
                    frame = CameraFrame(
                        snapshot.time_s, jpeg.tobytes(), self.width, self.height, fovy
                    )
                    self.latest = frame
                    self.latest_rgb = np.array(rgb)
                    self.frames += 1
                    if self.on_frame is not None:
                        self.on_frame(frame)
                left = self.period_s - (time.perf_counter() - begun)
                if left > 0:
                    self._stop.wait(left)
        finally:
            renderer.close()
