"""The eye-in-hand camera rendered in a separate process, so rendering never holds the loop's GIL.

Same interface as :class:`carote.console.camera.CameraStream`. A pump thread in this process
copies the loop's newest ``qpos`` into shared memory and collects the frames; the child process
(started with ``spawn``: no inherited threads) owns the GL context, renders the ``eye_in_hand``
camera of its own copy of the model and encodes the JPEG. Measured here (2 shared cores), the
rendering thread made the 100 Hz loop miss about one period per frame; in a process it does not
take the interpreter lock at all.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import queue
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.console.timing import PeriodMeter
from carote.recording.sample import CameraFrame

if TYPE_CHECKING:
    from carote.console.loop import ConsoleLoop

__all__ = ["CameraProcess"]


def render_worker(
    model: Any,
    qpos: Any,
    stamp: Any,
    frames: Any,
    stop: Any,
    size: tuple[int, int],
    period_s: float,
    quality: int,
) -> None:
    """The child process: render ``qpos`` at up to ``1 / period_s`` frames/s into ``frames``.

    Args:
        model: The MuJoCo model (pickled across).
        qpos: Shared ``qpos`` (``multiprocessing.Array`` of doubles, with its lock).
        stamp: Shared simulated time of ``qpos`` [s].
        frames: Queue of ``(time [s], jpeg bytes, rgb array, fovy [deg])``, or an error string.
        stop: Event that ends the process.
        size: ``(width, height)`` [px].
        period_s: Shortest time between frames [s].
        quality: JPEG quality (0-100).
    """
    import os
    import signal

    from carote.console.realtime import reset_scheduling
    from carote.sim.gl_platform import choose_gl_platform

    # Rendering yields to the control loop: a normal process (a child started by a real-time
    # thread would inherit its policy), a lower priority, and one software-GL thread.
    reset_scheduling()
    os.nice(5)
    # Ctrl-C reaches the whole process group: the parent stops this process itself (its stop
    # event), so the child ignores SIGINT rather than dying with a traceback mid-frame.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault("LP_NUM_THREADS", "1")
    choose_gl_platform()
    import cv2
    import mujoco

    frames.cancel_join_thread()  # exit without waiting for the parent to take every frame
    width, height = size
    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # GL platforms fail in many ways; the page says so
        frames.put(f"camera unavailable: {exc}")
        return
    fovy = float(model.cam("eye_in_hand").fovy[0])
    encode = [int(cv2.IMWRITE_JPEG_QUALITY), quality]
    try:
        while not stop.is_set():
            begun = time.perf_counter()
            with qpos.get_lock():
                data.qpos[:] = np.frombuffer(qpos.get_obj())
                t = float(stamp.value)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            renderer.update_scene(data, camera="eye_in_hand")
            flags = renderer.scene.flags  # no shadows: 8 instead of 75 ms a frame (OSMesa)
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            rgb = renderer.render()
            ok, jpeg = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), encode)
            if ok:
                # The parent is behind when the queue is full: the next frame replaces this one.
                with contextlib.suppress(queue.Full):
                    frames.put_nowait((t, jpeg.tobytes(), np.array(rgb), fovy))
            left = period_s - (time.perf_counter() - begun)
            if left > 0:
                stop.wait(left)
    finally:
        renderer.close()


class CameraProcess:
    """Renders the eye-in-hand camera of a :class:`ConsoleLoop` in a child process.

    Attributes:
        latest: The newest frame (``None`` before the first).
        latest_rgb: Its pixels ``(height, width, 3)``.
        meter: Time between frames received.
        frames: Frames received.
        error: Why the camera does not run ("" while it does).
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
        """Prepare (the process starts with :meth:`start`); arguments as :class:`CameraStream`."""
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
        context = mp.get_context("spawn")
        nq = int(loop.snapshot.qpos.size)
        self._qpos: Any = context.Array("d", nq)
        self._stamp = context.Value("d", 0.0, lock=False)
        self._queue: Any = context.Queue(maxsize=2)
        self._child_stop = context.Event()
        self._process = context.Process(
            target=render_worker,
            args=(
                loop.plant.model,
                self._qpos,
                self._stamp,
                self._queue,
                self._child_stop,
                (width, height),
                self.period_s,
                quality,
            ),
            name="carote-camera",
            daemon=True,
        )
        self._stop = threading.Event()
        self._pump = threading.Thread(target=self._run, name="carote-camera-pump", daemon=True)

    def start(self) -> None:
        """Start the child process and the pump thread."""
        self._publish()
        self._process.start()
        self._pump.start()

    def stop(self) -> None:
        """Stop the pump and the child process."""
        self._stop.set()
        self._child_stop.set()
        if self._pump.is_alive():
            self._pump.join(timeout=5.0)
        if self._process.pid is not None:  # started: a failed start leaves nothing to join
            self._process.join(timeout=5.0)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout=2.0)
        self._queue.close()
        self._queue.join_thread()

    def _publish(self) -> None:
        snapshot = self.loop.snapshot
        with self._qpos.get_lock():
            np.frombuffer(self._qpos.get_obj())[:] = snapshot.qpos
            self._stamp.value = snapshot.time_s

    def _run(self) -> None:
        while not self._stop.is_set():
            self._publish()
            try:
                item = self._queue.get(timeout=self.period_s / 2)
            except queue.Empty:
                if not self._process.is_alive() and self._process.exitcode is not None:
                    self.error = self.error or "camera process ended"
                    return
                continue
            if isinstance(item, str):
                self.error = item
                return
            t, jpeg, rgb, fovy = item
            self.meter.tick(time.perf_counter())
            frame = CameraFrame(t, jpeg, self.width, self.height, fovy)
            self.latest, self.latest_rgb = frame, rgb
            self.frames += 1
            if self.on_frame is not None:
                self.on_frame(frame)
