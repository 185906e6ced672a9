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


def test_the_probe_sees_a_pause_of_its_process_on_this_process_s_clock() -> None:
    import os
    import signal

    probe = StallProbe(priority=0)
    assert probe.scheduling == ""  # not started: it never ran
    probe.start()
    assert probe.pid is not None
    deadline = time.perf_counter() + 30.0
    while probe.scheduling == "" and time.perf_counter() < deadline:
        time.sleep(0.01)  # the spawned child imports before its loop starts
    assert probe.scheduling == "normal"
    time.sleep(0.05)
    os.kill(probe.pid, signal.SIGSTOP)  # a stall of the probe, as the machine would cause one
    paused_from = time.perf_counter()
    time.sleep(0.08)
    paused_to = time.perf_counter()
    os.kill(probe.pid, signal.SIGCONT)
    time.sleep(0.05)
    gaps = probe.stop()
    covering = [g for g in gaps if g.start_s <= paused_from + 1e-3 and g.end_s >= paused_to]
    assert len(covering) == 1, gaps
    assert covering[0].length_s < 0.08 + 0.5  # it woke after the pause, not at the end of the run
    assert overlap_s(paused_from, paused_to, gaps) >= paused_to - paused_from - 1e-3
    unstarted = StallProbe()
    assert unstarted.stop() == ()
    assert unstarted.scheduling == ""
