"""``carote console --benchmark SECONDS``: the real-time figures of the whole console, headless.

A full :class:`~carote.console.server.ConsoleSession` runs (the viser server, the page refresh
with its scene, plots and image updates, the input bridge, the camera rendering in its child
process) without a browser. A stand-in operator sends what the page's input script would, 20
times a second: the ``D`` key held, so the longitude turns at the key rate and the controller
works every period. After ``SECONDS`` of wall-clock time the result says how well the 100 Hz
period was held, how many camera frames per second reached the server, the scheduling the
control thread got and the machine's load average (1 min) at the start and at the end.

Beside the console runs a :class:`~carote.console.stall_probe.StallProbe`, a process that only
sleeps 1 ms at a time: each control period over :data:`LONG_PERIOD_S` is set against the probe's
own late wake-ups, so that a stall of the machine (both held up at once) is told apart from a
period the console itself lost.
"""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from carote.console.stall_probe import ProbeGap, StallProbe, overlap_s
from carote.console.timing import PeriodStats

if TYPE_CHECKING:
    from carote.experiments.orbit import Scenario

__all__ = [
    "LONG_PERIOD_S",
    "BenchmarkResult",
    "LongPeriod",
    "classify_long_periods",
    "run_benchmark",
]

#: The stand-in operator's message period [s] (the page's input script: 50 ms).
OPERATOR_PERIOD_S = 0.05
#: The issue's bound on any one control period [s].
LONG_PERIOD_S = 0.020


@dataclass(frozen=True)
class LongPeriod:
    """A control period longer than :data:`LONG_PERIOD_S`.

    Attributes:
        start_s: Start of the period (``time.perf_counter``) [s].
        length_s: Its length [s].
        probe_held_s: How much of it the stall probe was held up too [s].
        machine_stall: The probe was held up for at least half of the period's delay (its length
            beyond the nominal period): the machine stalled, not the console.
    """

    start_s: float
    length_s: float
    probe_held_s: float
    machine_stall: bool


def classify_long_periods(
    late: tuple[tuple[float, float], ...], gaps: tuple[ProbeGap, ...], nominal_s: float
) -> tuple[LongPeriod, ...]:
    """The periods over :data:`LONG_PERIOD_S`, each set against the probe's gaps.

    Args:
        late: ``(start_s, end_s)`` of the late control periods.
        gaps: The probe's gaps.
        nominal_s: The control period [s].
    """
    found = []
    for start, end in late:
        if end - start <= LONG_PERIOD_S:
            continue
        held = overlap_s(start, end, gaps)
        found.append(LongPeriod(start, end - start, held, held >= 0.5 * (end - start - nominal_s)))
    return tuple(found)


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
        long_periods: The control periods over :data:`LONG_PERIOD_S`.
        probe_gaps: The stall probe's gaps (wake-ups later than its threshold).
        probe_scheduling: The stall probe's scheduling ("" when it did not run).
    """

    duration_s: float
    control: PeriodStats
    camera_fps: float
    camera_error: str
    scheduling: str = "normal"
    load_start: float = float("nan")
    load_end: float = float("nan")
    cpus: int = 0
    long_periods: tuple[LongPeriod, ...] = ()
    probe_gaps: tuple[ProbeGap, ...] = ()
    probe_scheduling: str = ""

    @property
    def own_long_periods(self) -> tuple[LongPeriod, ...]:
        """The periods over :data:`LONG_PERIOD_S` that no machine stall explains."""
        return tuple(p for p in self.long_periods if not p.machine_stall)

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
            *self._stall_lines(),
        ]

    def _stall_lines(self) -> list[str]:
        limit = f"{LONG_PERIOD_S * 1e3:.0f} ms"
        own = self.own_long_periods
        lines = [
            f"periods over {limit}: {len(self.long_periods)}"
            + (
                f" ({len(self.long_periods) - len(own)} during machine stalls, {len(own)} the "
                "console's own)"
                if self.probe_scheduling
                else " (no stall probe ran)"
            )
        ]
        for p in self.long_periods:
            lines.append(
                f"  {p.length_s * 1e3:.1f} ms period; the stall probe was held up "
                f"{p.probe_held_s * 1e3:.1f} ms of it"
                + (": machine stall" if p.machine_stall else "")
            )
        if self.probe_scheduling:
            longest = max((g.length_s for g in self.probe_gaps), default=0.0)
            over = sum(g.length_s > LONG_PERIOD_S for g in self.probe_gaps)
            lines.append(
                f"stall probe (a process sleeping 1 ms at a time, {self.probe_scheduling}): "
                f"longest wake-up gap "
                f"{longest * 1e3:.1f} ms, {over} over {limit}"
            )
        return lines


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
    probe = StallProbe(priority=51 if realtime else 0)
    gaps: tuple[ProbeGap, ...] = ()
    probe.start()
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
        late = loop.meter.late_periods()
    finally:
        stop.set()
        gaps = probe.stop()
        session.close()
    return BenchmarkResult(
        elapsed,
        control,
        fps,
        error,
        scheduling,
        load_start,
        _load(),
        os.cpu_count() or 0,
        classify_long_periods(late, gaps, control.nominal_s),
        gaps,
        probe.scheduling,
    )
