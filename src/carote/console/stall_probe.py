"""An independent witness of machine stalls, beside the console's control loop (like ``cyclictest``).

A late control period has two possible causes: the console itself (a long step, the interpreter
lock held by another of its threads), or the machine (a virtual CPU descheduled by its host,
memory reclaimed under the guest), which no program in the guest can prevent. To tell them apart
the benchmark starts :class:`StallProbe`: a child process, at the control thread's real-time
priority or just above it, that does nothing but sleep 1 ms and note each wake-up that comes
later than :data:`PROBE_LATE_S`. A late control period that overlaps a late wake-up of the probe
happened while an unrelated process was held up too: a machine stall. The two share one clock
(``time.perf_counter`` is ``CLOCK_MONOTONIC`` on Linux, the same in every process).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from dataclasses import dataclass
from typing import Any

__all__ = ["PROBE_LATE_S", "PROBE_SLEEP_S", "ProbeGap", "StallProbe", "overlap_s"]

#: The probe's sleep [s].
PROBE_SLEEP_S = 0.001
#: A probe wake-up later than this after the previous one is recorded [s].
PROBE_LATE_S = 0.005
#: Gaps the probe can record (one shared array, no allocation while it runs).
_CAPACITY = 4096


@dataclass(frozen=True)
class ProbeGap:
    """A stretch in which the probe process did not run.

    Attributes:
        start_s: The wake-up before the gap (``time.perf_counter`` of the machine) [s].
        end_s: The late wake-up that ended it [s].
    """

    start_s: float
    end_s: float

    @property
    def length_s(self) -> float:
        """How long the probe was held up [s] (its 1 ms sleep included)."""
        return self.end_s - self.start_s


def overlap_s(start_s: float, end_s: float, gaps: tuple[ProbeGap, ...]) -> float:
    """Total time [s] of ``[start_s, end_s]`` during which the probe was held up."""
    return sum(max(0.0, min(end_s, g.end_s) - max(start_s, g.start_s)) for g in gaps)


def _probe(stamps: Any, count: Any, granted: Any, stop: Any, priority: int) -> None:
    """The child: sleep, wake, note late wake-ups in ``stamps`` until ``stop`` is set."""
    setter = getattr(os, "sched_setscheduler", None)
    got = 0
    if setter is not None and priority > 0:
        try:
            setter(0, os.SCHED_FIFO, os.sched_param(priority))
            got = priority
        except OSError:  # refused: the probe runs at normal priority and says so
            got = 0
    granted.value = got  # from -1 (never ran): the probe is running
    clock = time.perf_counter
    sleep = time.sleep
    previous = clock()
    n = 0
    while not stop.is_set():
        sleep(PROBE_SLEEP_S)
        now = clock()
        if now - previous > PROBE_LATE_S and n < _CAPACITY:
            stamps[2 * n] = previous
            stamps[2 * n + 1] = now
            n += 1
            count.value = n
        previous = now


class StallProbe:
    """Runs the probe process; :meth:`stop` returns the gaps it saw.

    Attributes:
        priority: ``SCHED_FIFO`` priority asked for the probe (0: normal scheduling).
    """

    def __init__(self, priority: int = 51) -> None:
        """Prepare the probe (it starts with :meth:`start`).

        Args:
            priority: ``SCHED_FIFO`` priority to ask for (0: normal scheduling); the default sits
                just above the control thread's 50, so the probe is not delayed by it.
        """
        self.priority = priority
        context = mp.get_context("spawn")
        self._stamps: Any = context.Array("d", 2 * _CAPACITY, lock=False)
        self._count: Any = context.Value("i", 0, lock=False)
        self._granted: Any = context.Value("i", -1, lock=False)
        self._stop = context.Event()
        self._process = context.Process(
            target=_probe,
            args=(self._stamps, self._count, self._granted, self._stop, priority),
            name="carote-stall-probe",
            daemon=True,
        )

    def start(self) -> None:
        """Start the probe process."""
        self._process.start()

    @property
    def scheduling(self) -> str:
        """The probe's scheduling: ``"SCHED_FIFO <priority>"``, ``"normal"``, or ``""`` if it never ran."""
        granted = int(self._granted.value)
        if granted < 0:
            return ""
        return f"SCHED_FIFO {granted}" if granted > 0 else "normal"

    @property
    def pid(self) -> int | None:
        """The probe process's id (``None`` before :meth:`start`)."""
        return self._process.pid

    def stop(self) -> tuple[ProbeGap, ...]:
        """Stop the probe and return the gaps it recorded, in time order."""
        self._stop.set()
        if self._process.pid is not None:
            self._process.join(timeout=5.0)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout=2.0)
        n = int(self._count.value)
        return tuple(ProbeGap(self._stamps[2 * i], self._stamps[2 * i + 1]) for i in range(n))
