"""``carote console --benchmark SECONDS``: the real-time figures of the whole console, headless.

A full :class:`~carote.console.server.ConsoleSession` runs (the viser server, the page refresh
with its scene, plots and image updates, the input bridge, the camera rendering in its child
process) without a browser. A stand-in operator sends what the page's input script would, 20
times a second: the ``D`` key held, so the longitude turns at the key rate and the controller
works every period. After ``SECONDS`` of wall-clock time the result says how well the 100 Hz
period was held, how many camera frames per second reached the server, the scheduling the
control thread got and the machine's load average (1 min) at the start and at the end.
"""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from carote.console.timing import PeriodStats

if TYPE_CHECKING:
    from carote.experiments.orbit import Scenario

__all__ = ["BenchmarkResult", "run_benchmark"]

#: The stand-in operator's message period [s] (the page's input script: 50 ms).
OPERATOR_PERIOD_S = 0.05


@dataclass(frozen=True)
class BenchmarkResult:
    """Real-time figures of one benchmark run.

    Attributes:
        duration_s: Wall-clock time run [s].
        control: Periods of the control loop.
        camera_fps: Camera frames received per second, from the first frame on [1/s].
        camera_error: Why the camera did not run ("" when it did).
        scheduling: The control thread's scheduling (``"SCHED_FIFO 50"``, ``"normal ..."``).
        load_start: The 1-minute load average when the run started.
        load_end: The 1-minute load average when it ended.
        cpus: Processors of the machine.
    """

    duration_s: float
    control: PeriodStats
    camera_fps: float
    camera_error: str
    scheduling: str = "normal"
    load_start: float = float("nan")
    load_end: float = float("nan")
    cpus: int = 0

    def lines(self) -> list[str]:
        """The figures, one per line, in milliseconds and frames/s."""
        c = self.control
        return [
            f"duration: {self.duration_s:.1f} s, {c.count} control periods, "
            f"scheduling {self.scheduling}",
            f"control period: median {c.median_s * 1e3:.2f} ms, p99 {c.p99_s * 1e3:.2f} ms "
            f"(target {c.nominal_s * 1e3:.1f} ms)",
            f"longest period: {c.max_s * 1e3:.2f} ms; periods over 1.5x target: {c.missed}",
            f"camera: {self.camera_fps:.1f} frames/s"
            + (f" ({self.camera_error})" if self.camera_error else ""),
            f"load average (1 min): {self.load_start:.2f} at the start, {self.load_end:.2f} at "
            f"the end, on {self.cpus} CPUs",
        ]


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def run_benchmark(
    scenario: Scenario, duration_s: float, realtime: bool = True, camera: bool = True
) -> BenchmarkResult:
    """Run a headless console session for ``duration_s`` [s] of wall-clock time.

    Args:
        scenario: The scene to run.
        duration_s: Wall-clock duration [s].
        realtime: Ask for real-time scheduling of the control thread.
        camera: Stream the camera.

    Returns:
        The figures.
    """
    from carote.console.server import ConsoleSession

    load_start = _load()
    session = ConsoleSession(scenario, port=0, camera=camera, realtime=realtime)
    loop = session.loop
    stop = threading.Event()
    held = json.dumps({"visible": True, "keys": ["KeyD"], "axes": [], "buttons": []})

    def operator() -> None:  # holds the enable and the D key, as the page's script reports
        loop.gate.set_enabled(True, loop.clock())
        while not stop.wait(OPERATOR_PERIOD_S):
            session.bridge.handle(held)

    pinger = threading.Thread(target=operator, name="carote-operator", daemon=True)
    started = time.perf_counter()
    try:
        session.start()
        pinger.start()
        if realtime and pinger.native_id is not None:  # it stands in for the bridge's thread
            from carote.console.realtime import elevate_threads

            elevate_threads([pinger.native_id])
        stop.wait(duration_s)
        elapsed = time.perf_counter() - started
        control = loop.meter.stats()
        cam = session.camera
        fps = cam.meter.rate_hz if cam is not None else 0.0  # from the first frame on
        error = cam.error if cam is not None else "off"
        scheduling = loop.scheduling
    finally:
        stop.set()
        session.close()
    return BenchmarkResult(
        elapsed, control, fps, error, scheduling, load_start, _load(), os.cpu_count() or 0
    )
