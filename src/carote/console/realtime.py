"""Real-time scheduling of the console's control thread (Linux ``SCHED_FIFO``), where allowed.

The loop needs little CPU (about 0.7 ms of a 10 ms period here), but on a busy machine a thread
that sleeps until its deadline wakes only when the scheduler gets to it: on this 2-core machine,
shared with other jobs (load average 6-7), periods of 20-35 ms followed from that alone. A
``SCHED_FIFO`` thread runs as soon as it wakes, ahead of every normal process, as the control
threads of real robots do (``ros2_control``, MoveIt Servo); the kernel still keeps 5 % of each
second for normal threads (``sched_rt_runtime_us``). Without the privilege (``CAP_SYS_NICE``)
the request is refused and the loop runs with normal scheduling; the console says which it got.

Because the loop shares the interpreter with the page, the camera's pump and the servers,
:func:`request_realtime` also shortens the interpreter's switch interval, so that a thread
holding the GIL hands it over within about 1 ms rather than 5 ms. And a support thread that
holds the GIL must not be preempted by other processes while the loop waits for it (a priority
inversion: periods of 20-50 ms were measured so): :func:`elevate_threads` gives the console's
other threads a low real-time priority (:data:`SUPPORT_PRIORITY`, below the loop's). They use
a few per cent of a core; the camera's renderer, a child process, stays a normal process.
"""

from __future__ import annotations

import os
import sys

__all__ = [
    "DEFAULT_PRIORITY",
    "SUPPORT_PRIORITY",
    "SWITCH_INTERVAL_S",
    "elevate_threads",
    "request_realtime",
    "reset_scheduling",
]

#: ``SCHED_FIFO`` priority of the control thread (1-99; ``ros2_control`` uses 50).
DEFAULT_PRIORITY = 50

#: ``SCHED_FIFO`` priority of the console's support threads (page, bridge, servers, pump).
SUPPORT_PRIORITY = 10

#: The interpreter's thread switch interval while the console runs [s] (Python's default: 5 ms).
SWITCH_INTERVAL_S = 0.001


def request_realtime(priority: int = DEFAULT_PRIORITY) -> str:
    """Ask for ``SCHED_FIFO`` at ``priority`` for the calling thread.

    Args:
        priority: Real-time priority (1-99).

    Returns:
        What the thread got: ``"SCHED_FIFO 50"``, or ``"normal (SCHED_FIFO refused: ...)"``.
    """
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    setter = getattr(os, "sched_setscheduler", None)
    if setter is None:
        return "normal (no SCHED_FIFO on this platform)"
    try:
        setter(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: the calling thread
    except OSError as exc:
        return f"normal (SCHED_FIFO refused: {exc.strerror})"
    return f"SCHED_FIFO {priority}"


def elevate_threads(native_ids: list[int], priority: int = SUPPORT_PRIORITY) -> int:
    """Give the threads ``native_ids`` ``SCHED_FIFO`` at ``priority`` (where allowed).

    Threads they start later inherit it.

    Args:
        native_ids: Kernel thread ids (:attr:`threading.Thread.native_id`).
        priority: Real-time priority (1-99), below the control thread's.

    Returns:
        How many threads were elevated (0 without the privilege).
    """
    setter = getattr(os, "sched_setscheduler", None)
    if setter is None:
        return 0
    elevated = 0
    for native_id in native_ids:
        try:
            setter(native_id, os.SCHED_FIFO, os.sched_param(priority))
        except OSError:  # refused (no privilege) or the thread ended: it stays as it was
            continue
        elevated += 1
    return elevated


def reset_scheduling() -> None:
    """Put the calling thread back to normal scheduling.

    A child process started by an elevated thread inherits its policy.
    """
    setter = getattr(os, "sched_setscheduler", None)
    if setter is not None and os.sched_getscheduler(0) != os.SCHED_OTHER:
        setter(0, os.SCHED_OTHER, os.sched_param(0))
