"""``carote console``: serve the page and run the loop until Ctrl-C.

Threads: the control loop (:meth:`ConsoleLoop.run`, 100 Hz), the camera's pump (the camera
renders in a child process, :class:`~carote.console.camera_process.CameraProcess`), the page
refresh (about 20 Hz), the input bridge (:class:`~carote.console.input_bridge.InputBridge`)
and viser's own server thread. The main thread only waits for Ctrl-C or SIGTERM
(:class:`carote.experiments.interrupts.StopRequest`), then stops the loop (the robot is held),
closes a recording and stops the server.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from carote.console.camera_process import CameraProcess
from carote.console.loop import ConsoleLoop
from carote.console.page import ConsolePage

if TYPE_CHECKING:
    from carote.experiments.orbit import Scenario

__all__ = ["ConsoleSession", "serve_console"]

#: Refresh period of the page [s].
PAGE_PERIOD_S = 0.05

#: Control periods the loop's meter keeps (the status line's p99 is over the last minute).
METER_WINDOW = 6000


class ConsoleSession:
    """A running console: server, loop, camera, input bridge and page (start with :meth:`start`).

    Attributes:
        url: The page's address.
    """

    def __init__(
        self,
        scenario: Scenario,
        host: str = "127.0.0.1",
        port: int = 8080,
        record_dir: str | Path | None = None,
        camera: bool = True,
        realtime: bool = True,
    ) -> None:
        """Start the viser server and the input bridge, and build the loop and the page.

        Args:
            scenario: The scene and its first command.
            host: Address to bind (127.0.0.1: this machine only).
            port: TCP port (0: any free one); the input bridge takes another free one.
            record_dir: Folder under which the record toggle writes recordings (``None``: the
                toggle is disabled).
            camera: Stream the eye-in-hand camera.
            realtime: Ask for real-time scheduling of the control thread
                (:mod:`carote.console.realtime`; refused without the privilege).
        """
        import viser

        from carote.console.input_bridge import InputBridge
        from carote.experiments.orbit_scenarios import SCENARIOS

        self._with_camera = camera
        self._realtime = realtime
        self._threads_before = {t.ident for t in threading.enumerate()}
        #: Support threads given a low real-time priority (:mod:`carote.console.realtime`).
        self.elevated = 0
        self._switch_lock = threading.Lock()
        self.loop = self._new_loop(scenario)
        self.camera = self._new_camera()
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.url = f"http://{host}:{self.server.get_port()}"
        self.bridge = InputBridge(
            lambda: self.loop.gate,
            lambda: self.loop.clock(),
            host,
            page_port=self.server.get_port(),
        )
        folder = None if record_dir is None else Path(record_dir)
        names = tuple(SCENARIOS)
        if scenario.name not in names:
            names = (scenario.name, *names)
        self._scenarios = {scenario.name: scenario}
        self.page = ConsolePage(
            self.server,
            self.loop,
            self.camera,
            folder,
            bridge=self.bridge,
            scenarios=names,
            on_scenario=self.switch_scenario,
        )
        self.bridge.on_release = self.page.released
        self._stop = threading.Event()
        self._loop_thread = self._new_loop_thread()
        self._page_thread = threading.Thread(target=self._refresh, name="carote-page")

    def _new_loop(self, scenario: Scenario) -> ConsoleLoop:
        loop = ConsoleLoop(scenario, meter_window=METER_WINDOW, realtime=self._realtime)
        loop.warm_up()
        return loop

    def _new_camera(self) -> CameraProcess | None:
        if not self._with_camera:
            return None
        return CameraProcess(self.loop, on_frame=self.loop.record_frame)

    def _new_loop_thread(self) -> threading.Thread:
        self._loop_stop = threading.Event()
        return threading.Thread(
            target=self.loop.run, args=(self._loop_stop,), name="carote-loop", daemon=True
        )

    def _refresh(self) -> None:
        while not self._stop.wait(PAGE_PERIOD_S):
            with self._switch_lock:
                self.page.refresh()

    def start(self) -> None:
        """Start the loop, the camera and the page refresh.

        Everything built so far (models, compiled kernels, the server) is moved out of the
        garbage collector's sight first (:func:`gc.freeze`): a full collection of it takes
        about 0.1 s here, holding the interpreter lock, and the control thread would wait.
        """
        gc.collect()
        gc.freeze()
        if self.camera is not None:
            self.camera.start()
        self._loop_thread.start()
        self._page_thread.start()
        if self._realtime:
            from carote.console.realtime import elevate_threads

            ours = [
                t.native_id
                for t in threading.enumerate()
                if t.ident not in self._threads_before
                and t is not self._loop_thread
                and t.native_id is not None
            ]
            self.elevated = elevate_threads(ours)

    def switch_scenario(self, name: str) -> None:
        """Load the scenario ``name`` (stopped, at its start): a new plant, camera and scene.

        A recording under way ends (it belongs to the old scene).

        Args:
            name: A built-in scenario, or the one the console was started with.
        """
        from carote.experiments.orbit import builtin_scenario

        scenario = self._scenarios.get(name) or builtin_scenario(name)
        with self._switch_lock:
            self.loop.gate.press_stop()
            self._loop_stop.set()
            self._loop_thread.join(timeout=5.0)
            if self.camera is not None:
                self.camera.stop()
            recorder = self.loop.set_recorder(None)
            if recorder is not None:
                recorder.close()
            self.loop = self._new_loop(scenario)
            self.camera = self._new_camera()
            self.page.attach(self.loop, self.camera)
            selector = self.page.scenario
            if selector is not None and selector.value != scenario.name:
                selector.value = scenario.name  # type: ignore[misc]  # the page follows
            if self.camera is not None:
                self.camera.start()
            gc.collect()
            gc.freeze()
            self._loop_thread = self._new_loop_thread()
            self._loop_thread.start()

    def close(self) -> None:
        """Hold the robot, stop every thread, close a recording and stop the servers."""
        self.loop.gate.press_stop()
        self._stop.set()
        self._loop_stop.set()
        for thread in (self._loop_thread, self._page_thread):
            if thread.is_alive():
                thread.join(timeout=5.0)
        if self.camera is not None:
            self.camera.stop()
        recorder = self.loop.set_recorder(None)
        if recorder is not None:
            recorder.close()
        self.bridge.close()
        self.server.stop()
        gc.unfreeze()


def serve_console(
    scenario: Scenario,
    host: str = "127.0.0.1",
    port: int = 8080,
    record_dir: str | Path | None = None,
    announce: Callable[[str], None] = print,
    realtime: bool = True,
) -> None:
    """Run a console session until Ctrl-C (SIGINT) or SIGTERM.

    Args:
        scenario: The scene.
        host: Address to bind.
        port: TCP port.
        record_dir: Folder of the record toggle's recordings.
        announce: Where the page's address is printed.
        realtime: Ask for real-time scheduling of the control thread.
    """
    from carote.experiments.interrupts import StopRequest

    session = ConsoleSession(scenario, host, port, record_dir, realtime=realtime)
    try:
        with StopRequest() as request:
            session.start()
            announce(f"carote console: open {session.url} (Ctrl-C stops)")
            threading.Event().wait(0.2)  # the loop thread has asked for its scheduling
            announce(f"control loop: 100 Hz, scheduling {session.loop.scheduling}")
            while not request.signal:
                threading.Event().wait(0.1)
    finally:
        session.close()
