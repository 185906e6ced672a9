"""``carote replay DIR``: play a recording back into the console's page (view only).

The recorded configurations are put on the plant one after the other, at the recorded stamps
divided by ``speed`` (1x or faster); the page shows the scene, the camera (rendered again from
each recorded configuration) and the recorded command. Nothing is simulated and no input moves
anything: the status line says ``held: replay``.
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from carote.errors import CaroteError

if TYPE_CHECKING:
    from carote.console.loop import ConsoleLoop
    from carote.experiments.orbit import Scenario
    from carote.recording import Recording

__all__ = ["play_recording", "serve_replay"]


def play_recording(
    recording: Recording,
    loop: ConsoleLoop,
    speed: float,
    stop: threading.Event,
) -> int:
    """Show each recorded step on ``loop`` at its stamp divided by ``speed``.

    Args:
        recording: The recording.
        loop: The loop whose plant shows the steps (nothing is simulated).
        speed: Playback speed (>= 1: 1x or faster).
        stop: Set it to end the playback early.

    Returns:
        Steps shown.

    Raises:
        CaroteError: ``speed`` below 1 or not finite.
    """
    from carote.teleop import OrbitCommand

    if not (speed >= 1.0 and speed < float("inf")):
        raise CaroteError(f"--speed must be >= 1 (1x or faster) and finite, got {speed}")
    t0 = float(recording.time_s[0])
    started = time.perf_counter()
    shown = 0
    commands = recording.command
    for k, t in enumerate(recording.time_s):
        if stop.is_set():
            break
        wait = (float(t) - t0) / speed - (time.perf_counter() - started)
        if wait > 0 and stop.wait(wait):
            break
        row = commands[min(k, len(commands) - 1)] if len(commands) else (0.0, 0.0, 1.0)
        loop.show(recording.q[k], float(t), OrbitCommand(*map(float, row)))
        shown += 1
    return shown


def serve_replay(
    path: str | Path,
    scenario: Scenario,
    host: str = "127.0.0.1",
    port: int = 8080,
    speed: float = 1.0,
) -> None:
    """Serve the console page and play the recording ``path`` into it until it ends or Ctrl-C.

    Args:
        path: The recording folder.
        scenario: The scene to show it in (obstacles); the target is the recorded one.
        host: Address to bind.
        port: TCP port.
        speed: Playback speed (>= 1).
    """
    import viser

    from carote.console.camera_process import CameraProcess
    from carote.console.loop import ConsoleLoop
    from carote.console.page import ConsolePage
    from carote.experiments.interrupts import StopRequest
    from carote.recording import read_recording

    recording = read_recording(path)
    if recording.target.size:
        x, y, z = (float(v) for v in recording.target[0])
        scenario = replace(scenario, target=(x, y, z))
    loop = ConsoleLoop(scenario, monitor_contacts=False)
    camera = CameraProcess(loop)
    server = viser.ViserServer(host=host, port=port, verbose=False)
    page = ConsolePage(server, loop, camera)
    stop = threading.Event()

    def refresh() -> None:
        while not stop.wait(0.05):
            page.refresh()

    player = threading.Thread(
        target=play_recording, args=(recording, loop, speed, stop), name="carote-replay"
    )
    refresher = threading.Thread(target=refresh, name="carote-page")
    try:
        with StopRequest() as request:
            camera.start()
            refresher.start()
            player.start()
            print(
                f"carote replay: open http://{host}:{server.get_port()} "
                f"({recording.duration_s:.1f} s at {speed:g}x; Ctrl-C stops)"
            )
            while not request.signal and player.is_alive():
                player.join(0.1)
    finally:
        stop.set()
        for thread in (player, refresher):
            if thread.is_alive():
                thread.join(timeout=5.0)
        camera.stop()
        server.stop()
