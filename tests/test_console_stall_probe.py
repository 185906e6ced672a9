"""The stall probe and the benchmark's split of long periods into machine stalls and the console's own."""

from __future__ import annotations

import time

from hypothesis import given
from hypothesis import strategies as st

from carote.console.benchmark import BenchmarkResult, classify_long_periods
from carote.console.stall_probe import ProbeGap, StallProbe, overlap_s
from carote.console.timing import PeriodMeter

NOMINAL_S = 0.01


def test_a_long_period_inside_a_probe_gap_is_a_machine_stall_and_one_outside_is_not() -> None:
    late = ((1.000, 1.050), (2.000, 2.030), (3.000, 3.014))  # 50 ms, 30 ms, 14 ms
    gaps = (ProbeGap(0.998, 1.046), ProbeGap(2.025, 2.027))
    periods = classify_long_periods(late, gaps, NOMINAL_S)
    assert [round(p.length_s, 3) for p in periods] == [0.05, 0.03]  # 14 ms is within the bound
    assert periods[0].machine_stall
    assert abs(periods[0].probe_held_s - 0.046) < 1e-12
    assert not periods[1].machine_stall  # the probe ran through most of it: the console's own


def test_the_result_counts_and_prints_the_console_s_own_long_periods() -> None:
    from carote.console.timing import PeriodStats

    stats = PeriodStats(NOMINAL_S, 100, 0.01, 0.011, 0.05, 2, 1.0)
    late = ((1.000, 1.050), (2.000, 2.030))
    gaps = (ProbeGap(0.998, 1.046),)
    result = BenchmarkResult(
        1.0, stats, 15.0, "", "SCHED_FIFO 50", 0.1, 0.1, 2,
        classify_long_periods(late, gaps, NOMINAL_S), gaps, "SCHED_FIFO 51",
    )  # fmt: skip
    assert len(result.own_long_periods) == 1
    text = "\n".join(result.lines())
    assert "periods over 20 ms: 2 (1 during machine stalls, 1 the console's own)" in text
    assert "longest wake-up gap 48.0 ms, 1 over 20 ms" in text


@given(
    st.lists(st.tuples(st.floats(0, 10), st.floats(0, 1)), max_size=8),
    st.floats(0, 10),
    st.floats(0, 2),
)
def test_overlap_is_within_the_window_and_the_gaps(
    raw: list[tuple[float, float]], start: float, length: float
) -> None:
    gaps = tuple(ProbeGap(a, a + d) for a, d in raw)
    held = overlap_s(start, start + length, gaps)
    assert -1e-12 <= held <= sum(g.length_s for g in gaps) + 1e-12
    if len(gaps) <= 1:  # one gap cannot cover more than the window
        assert held <= length + 1e-12


def test_the_meter_keeps_the_late_periods_with_their_stamps() -> None:
    meter = PeriodMeter(NOMINAL_S)
    for t in (0.0, 0.01, 0.02, 0.05, 0.06):
        meter.tick(t)
    assert meter.late_periods() == ((0.02, 0.05),)
    assert meter.stats().missed == 1


def test_the_probe_runs_in_its_own_process_and_reports_its_scheduling() -> None:
    probe = StallProbe(priority=0)
    probe.start()
    t0 = time.perf_counter()
    time.sleep(0.3)
    gaps = probe.stop()
    assert probe.scheduling == "normal"
    assert all(g.end_s > g.start_s and g.length_s > 0.005 for g in gaps)
    assert all(g.start_s >= t0 - 5.0 for g in gaps)  # the same clock as this process
    unstarted = StallProbe()
    assert unstarted.stop() == ()
