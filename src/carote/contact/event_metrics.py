r"""Event-level scores of a contact detector: latency from onset, missed contacts, false alarms.

Window accuracy says how often a detector agrees with the labels; a controller cares about
*events*: how long after a flipper touches the ground the detector says so, how many contacts it
never reports and how often it reports one that is not there. From per-sample truth and decisions
of one channel (a flipper over an episode, at the recording rate):

* **True contact intervals** are the runs of truth. Runs separated by a gap shorter than
  ``merge_gap_s`` are one interval (the simulator's labels chatter on rough ground: most gaps are
  a few tens of milliseconds).
* A **contact event** is a true interval lasting at least ``min_contact_s``; shorter intervals
  (touches) are neither scored as missed nor detected, but alarms near them are not false.
  An interval that begins at the first sample has no observed onset and is not an event.
* An event is **detected** when the decision is on at some sample k with
  onset <= k <= end + ``tolerance_s`` (end = the interval's last sample); its **latency** is
  (k - onset) / rate for the first such k (0 when the decision is already on at the onset). An
  event that is not detected is **missed**.
* An **alarm** is a run of the decision; it is **false** when it overlaps no true interval dilated
  by ``tolerance_s`` on both sides, i.e. it starts more than ``tolerance_s`` after every contact
  ended and ends more than ``tolerance_s`` before the next one starts.
* **False alarms per minute** divide the false alarms by the scored duration of all channels
  together (a rate per flipper-minute).

The defaults (merge 0.1 s, minimum 0.05 s, tolerance 0.1 s) are ours: the thesis (ch. 4) scores
windows only and gives no event rule.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote.contact.errors import ContactInputError

__all__ = [
    "ChannelEvents",
    "EventMetrics",
    "channel_events",
    "contact_intervals",
    "event_metrics",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Default gap [s] under which two true contact runs are one interval.
MERGE_GAP_S = 0.1
#: Default shortest interval [s] scored as a contact event.
MIN_CONTACT_S = 0.05
#: Default tolerance [s] of detection after an interval's end and of the false-alarm rule.
TOLERANCE_S = 0.1


@dataclass(frozen=True)
class ChannelEvents:
    """The events of one channel (one flipper over one record).

    Attributes:
        onsets: (E,) sample index of each contact event's onset.
        latencies_s: (E,) detection latency of each event [s]; NaN where missed.
        alarms: Number of alarms (runs of the decision).
        false_alarms: Alarms that overlap no dilated true interval.
        duration_s: Scored duration of the channel [s].
    """

    onsets: IntArray
    latencies_s: FloatArray
    alarms: int
    false_alarms: int
    duration_s: float

    @property
    def missed(self) -> int:
        """Events never detected."""
        return int(np.isnan(self.latencies_s).sum())


@dataclass(frozen=True)
class EventMetrics:
    """Event scores pooled over channels (module docstring for the rules).

    Attributes:
        events: Contact events scored.
        detected: Events detected.
        missed: Events missed.
        latency_median_s: Median detection latency of the detected events [s] (NaN if none).
        latency_p95_s: 95th percentile of the latency [s] (NaN if none).
        alarms: Alarms raised.
        false_alarms: False alarms.
        duration_s: Scored duration over all channels [s].
        false_alarms_per_min: ``false_alarms`` per minute of ``duration_s``.
        merge_gap_s: Gap [s] under which true runs were merged.
        min_contact_s: Shortest interval [s] scored as an event.
        tolerance_s: Detection and false-alarm tolerance [s].
    """

    events: int
    detected: int
    missed: int
    latency_median_s: float
    latency_p95_s: float
    alarms: int
    false_alarms: int
    duration_s: float
    false_alarms_per_min: float
    merge_gap_s: float
    min_contact_s: float
    tolerance_s: float

    @property
    def missed_fraction(self) -> float:
        """Missed events over events (NaN without events)."""
        return self.missed / self.events if self.events else float("nan")


def _runs(flags: npt.NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
    """Starts and (inclusive) ends of the runs of True."""
    padded = np.concatenate([[False], flags, [False]]).astype(np.int8)
    change = np.diff(padded)
    starts = np.flatnonzero(change == 1).astype(np.int64)
    ends = np.flatnonzero(change == -1).astype(np.int64) - 1
    return starts, ends


def contact_intervals(truth: npt.ArrayLike, merge_gap: int) -> tuple[IntArray, IntArray]:
    """True runs, merged across gaps shorter than ``merge_gap`` samples.

    Args:
        truth: (n,) per-sample contact flags.
        merge_gap: Gap [samples] under which consecutive runs are merged (0: none).

    Returns:
        (starts, ends): first and last (inclusive) sample of each interval.
    """
    starts, ends = _runs(np.asarray(truth, dtype=bool))
    if starts.size <= 1 or merge_gap <= 0:
        return starts, ends
    gaps = starts[1:] - ends[:-1] - 1  # (I - 1,) free samples between runs
    keep = np.concatenate([[True], gaps >= merge_gap])  # an interval starts where the gap is long
    first = np.flatnonzero(keep)
    last = np.concatenate([first[1:] - 1, [starts.size - 1]])
    return starts[first], ends[last]


def _check_rate_and_times(rate_hz: float, *times: tuple[str, float]) -> None:
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ContactInputError(f"rate_hz must be a positive number, got {rate_hz!r}")
    for name, value in times:
        if not (np.isfinite(value) and value >= 0.0):
            raise ContactInputError(f"{name} must be a finite number >= 0 [s], got {value!r}")


def channel_events(
    truth: npt.ArrayLike,
    decision: npt.ArrayLike,
    rate_hz: float,
    *,
    merge_gap_s: float = MERGE_GAP_S,
    min_contact_s: float = MIN_CONTACT_S,
    tolerance_s: float = TOLERANCE_S,
) -> ChannelEvents:
    """Score one channel's decisions against its truth (module docstring).

    Args:
        truth: (n,) per-sample true contact flags.
        decision: (n,) per-sample detector decisions.
        rate_hz: Sample rate [Hz].
        merge_gap_s: Gap [s] under which true runs are merged.
        min_contact_s: Shortest merged interval [s] scored as an event.
        tolerance_s: Detection tolerance after an interval's end and false-alarm tolerance [s].

    Returns:
        The channel's events, latencies and alarms.

    Raises:
        ContactInputError: On mismatched shapes or a non-positive rate / negative time.
    """
    _check_rate_and_times(
        rate_hz,
        ("merge_gap_s", merge_gap_s),
        ("min_contact_s", min_contact_s),
        ("tolerance_s", tolerance_s),
    )
    true = np.asarray(truth, dtype=bool)
    on = np.asarray(decision, dtype=bool)
    if true.ndim != 1 or on.shape != true.shape:
        raise ContactInputError(
            f"truth and decision must be 1-D of the same length, got shapes {true.shape} and "
            f"{on.shape}"
        )
    n = true.size
    tolerance = round(tolerance_s * rate_hz)
    starts, ends = contact_intervals(true, round(merge_gap_s * rate_hz))
    length = ends - starts + 1
    scored = (length >= min_contact_s * rate_hz) & (starts > 0)
    on_index = np.flatnonzero(on)  # sorted samples where the decision is on
    latencies = []
    for start, end in zip(starts[scored], ends[scored], strict=True):
        position = np.searchsorted(on_index, start)
        hit = position < on_index.size and on_index[position] <= min(end + tolerance, n - 1)
        latencies.append((on_index[position] - start) / rate_hz if hit else np.nan)
    alarm_starts, alarm_ends = _runs(on)
    false_alarms = 0
    if alarm_starts.size:
        # an alarm is explained when some dilated interval [s - tol, e + tol] overlaps it
        dilated_starts, dilated_ends = starts - tolerance, ends + tolerance
        candidate = np.searchsorted(dilated_starts, alarm_ends, side="right") - 1
        explained = np.zeros(alarm_starts.size, dtype=bool)
        valid = candidate >= 0
        # intervals are disjoint and sorted, so their dilated ends are sorted too: the last
        # dilated interval starting at or before the alarm's end is the only one to check
        explained[valid] = dilated_ends[candidate[valid]] >= alarm_starts[valid]
        false_alarms = int((~explained).sum())
    return ChannelEvents(
        onsets=starts[scored],
        latencies_s=np.asarray(latencies, dtype=np.float64),
        alarms=int(alarm_starts.size),
        false_alarms=false_alarms,
        duration_s=n / rate_hz,
    )


def event_metrics(
    channels: Iterable[tuple[npt.ArrayLike, npt.ArrayLike]],
    rate_hz: float,
    *,
    merge_gap_s: float = MERGE_GAP_S,
    min_contact_s: float = MIN_CONTACT_S,
    tolerance_s: float = TOLERANCE_S,
) -> EventMetrics:
    """Pool the event scores of many channels (each a (truth, decision) pair of 1-D arrays).

    Args:
        channels: (truth, decision) per channel, e.g. one per flipper per held-out episode.
        rate_hz: Sample rate of every channel [Hz].
        merge_gap_s: Gap [s] under which true runs are merged.
        min_contact_s: Shortest merged interval [s] scored as an event.
        tolerance_s: Detection and false-alarm tolerance [s].

    Returns:
        Counts, latency median and 95th percentile, false alarms per (channel-)minute.
    """
    scores = [
        channel_events(
            truth,
            decision,
            rate_hz,
            merge_gap_s=merge_gap_s,
            min_contact_s=min_contact_s,
            tolerance_s=tolerance_s,
        )
        for truth, decision in channels
    ]
    latencies = (
        np.concatenate([s.latencies_s for s in scores]) if scores else np.zeros(0, np.float64)
    )
    found = latencies[~np.isnan(latencies)]
    duration = float(sum(s.duration_s for s in scores))
    false_alarms = sum(s.false_alarms for s in scores)
    return EventMetrics(
        events=int(latencies.size),
        detected=int(found.size),
        missed=int(latencies.size - found.size),
        latency_median_s=float(np.median(found)) if found.size else float("nan"),
        latency_p95_s=float(np.percentile(found, 95)) if found.size else float("nan"),
        alarms=sum(s.alarms for s in scores),
        false_alarms=false_alarms,
        duration_s=duration,
        false_alarms_per_min=false_alarms / (duration / 60.0) if duration > 0 else float("nan"),
        merge_gap_s=float(merge_gap_s),
        min_contact_s=float(min_contact_s),
        tolerance_s=float(tolerance_s),
    )
