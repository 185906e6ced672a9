"""Event-level metrics on hand-made signals: onsets, latency, missed contacts, false alarms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from carote.contact import ContactInputError, channel_events, contact_intervals, event_metrics

RATE = 1000.0


def _flags(n: int, *spans: tuple[int, int]) -> np.ndarray:
    """Flags on over each [start, end) span."""
    flags = np.zeros(n, dtype=bool)
    for start, end in spans:
        flags[start:end] = True
    return flags


def test_intervals_merge_short_gaps_only() -> None:
    truth = _flags(1000, (100, 200), (230, 300), (500, 600))
    starts, ends = contact_intervals(truth, merge_gap=50)
    assert starts.tolist() == [100, 500]
    assert ends.tolist() == [299, 599]
    starts, ends = contact_intervals(truth, merge_gap=30)  # the gap is exactly 30: not merged
    assert starts.tolist() == [100, 230, 500]


def test_latency_is_first_decision_after_onset() -> None:
    truth = _flags(3000, (500, 1000), (2000, 2600))
    decision = _flags(3000, (540, 1050), (2000, 2700))  # 40 ms late, then already on at onset
    events = channel_events(truth, decision, RATE)
    assert events.onsets.tolist() == [500, 2000]
    np.testing.assert_allclose(events.latencies_s, [0.040, 0.0])
    assert events.missed == 0
    assert events.false_alarms == 0  # both alarms overlap their contact
    assert events.alarms == 2


def test_late_detection_within_tolerance_counts_and_beyond_misses() -> None:
    truth = _flags(3000, (500, 600), (1500, 1600))
    # first: on 50 ms after the contact ended (within the 100 ms tolerance); second: 150 ms after
    decision = _flags(3000, (649, 700), (1749, 1800))
    events = channel_events(truth, decision, RATE, tolerance_s=0.1)
    assert events.latencies_s[0] == pytest.approx(0.149)
    assert math.isnan(events.latencies_s[1])
    assert events.missed == 1
    assert events.false_alarms == 1  # the second alarm starts 150 ms after its contact ended


def test_false_alarms_outside_dilated_intervals() -> None:
    truth = _flags(60_000, (10_000, 11_000))
    decision = _flags(
        60_000,
        (9_920, 9_950),  # ends 50 ms before the onset: explained (tolerance 0.1 s)
        (11_050, 11_060),  # starts 51 ms after the end: explained
        (20_000, 20_010),  # far from any contact: false
        (40_000, 40_500),  # false
    )
    events = channel_events(truth, decision, RATE)
    assert events.alarms == 4
    assert events.false_alarms == 2
    # off at the onset: the detection is the alarm 50 ms after the end (within the tolerance)
    np.testing.assert_allclose(events.latencies_s, [1.050])
    metrics = event_metrics([(truth, decision)], RATE)
    assert metrics.false_alarms_per_min == pytest.approx(2.0)  # 2 in one minute


def test_short_touches_and_initial_contact_are_not_events() -> None:
    truth = _flags(5000, (0, 400), (1000, 1020), (3000, 3500))  # in contact at start; a 20 ms touch
    decision = _flags(5000, (1010, 1030), (3080, 3500))
    events = channel_events(truth, decision, RATE, min_contact_s=0.05)
    assert events.onsets.tolist() == [3000]
    np.testing.assert_allclose(events.latencies_s, [0.080])
    assert events.false_alarms == 0  # the touch explains the first alarm


def test_pooled_metrics_over_channels() -> None:
    n = 30_000  # 30 s per channel, two channels: one minute in all
    truth_a = _flags(n, (1000, 2000), (5000, 6000), (9000, 10000))
    decision_a = _flags(n, (1010, 2000), (5030, 6000), (20_000, 20_100))  # third missed, 1 false
    truth_b = _flags(n, (1000, 3000))
    decision_b = _flags(n, (1100, 3000))
    metrics = event_metrics([(truth_a, decision_a), (truth_b, decision_b)], RATE)
    assert metrics.events == 4
    assert metrics.detected == 3
    assert metrics.missed == 1
    assert metrics.missed_fraction == pytest.approx(0.25)
    assert metrics.latency_median_s == pytest.approx(0.030)
    assert metrics.latency_p95_s == pytest.approx(np.percentile([0.010, 0.030, 0.100], 95))
    assert metrics.false_alarms == 1
    assert metrics.duration_s == pytest.approx(60.0)
    assert metrics.false_alarms_per_min == pytest.approx(1.0)


def test_no_events_gives_nan_latency() -> None:
    metrics = event_metrics([(np.zeros(1000, bool), np.zeros(1000, bool))], RATE)
    assert metrics.events == 0
    assert math.isnan(metrics.latency_median_s)
    assert metrics.false_alarms_per_min == 0.0


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(ContactInputError, match="same length"):
        channel_events(np.zeros(10, bool), np.zeros(9, bool), RATE)
    with pytest.raises(ContactInputError, match="rate_hz"):
        channel_events(np.zeros(10, bool), np.zeros(10, bool), 0.0)
    with pytest.raises(ContactInputError, match="tolerance_s"):
        channel_events(np.zeros(10, bool), np.zeros(10, bool), RATE, tolerance_s=-1.0)
