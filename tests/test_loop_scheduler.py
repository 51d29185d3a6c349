"""The fixed-rate loop, against the simulated clock only."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.rt.gc_policy import collect_at_turn_boundary, freeze_after_startup, restore
from swarmplay_rt.rt.loop import Tick, TickLoop
from swarmplay_rt.rt.stats import LoopStats, nearest_rank

PERIOD = 10_000_000


def test_sim_clock_moves_only_when_told_and_tells_listeners() -> None:
    clock = SimClock(start_ns=5)
    seen: list[int] = []
    clock.add_listener(seen.append)
    clock.sleep_until(3)  # in the past: no move
    assert clock.now_ns() == 5
    clock.sleep_until(100)
    clock.advance(7)
    clock.advance(0)
    assert clock.now_ns() == 107
    assert seen == [100, 107]
    with pytest.raises(ValueError):
        clock.advance(-1)


def test_ticks_are_exactly_one_period_apart_over_100k_ticks() -> None:
    clock = SimClock(start_ns=1_000)
    starts = np.zeros(100_000, dtype=np.int64)

    def record(tick: Tick) -> None:
        starts[tick.index] = tick.start_ns

    loop = TickLoop(clock, [("record", record)])
    stats = loop.run(max_ticks=100_000)
    expected = 1_000 + PERIOD * np.arange(100_000, dtype=np.int64)
    assert np.array_equal(starts, expected)
    assert stats.ticks == 100_000
    assert stats.overruns == 0 and stats.skipped_ticks == 0
    assert stats.lateness().max_ns == 0


def test_a_25ms_stage_drops_exactly_two_ticks_and_keeps_phase() -> None:
    clock = SimClock()
    indices: list[int] = []
    starts: list[int] = []

    def work(tick: Tick) -> None:
        indices.append(tick.index)
        starts.append(tick.start_ns)
        if tick.index == 5:
            clock.advance(25_000_000)

    loop = TickLoop(clock, [("work", work)])
    stats = loop.run(max_ticks=10)
    assert indices == [0, 1, 2, 3, 4, 5, 8, 9, 10, 11]
    assert starts == [k * PERIOD for k in indices]  # back on the original phase
    assert stats.overruns == 1
    assert stats.skipped_ticks == 2


def test_work_of_exactly_one_period_is_not_an_overrun() -> None:
    clock = SimClock()
    loop = TickLoop(clock, [("full", lambda tick: clock.advance(PERIOD))])
    stats = loop.run(max_ticks=4)
    assert stats.overruns == 0
    assert clock.now_ns() == 4 * PERIOD


def test_run_can_be_resumed_on_the_same_phase() -> None:
    clock = SimClock()
    starts: list[int] = []
    loop = TickLoop(clock, [("s", lambda tick: starts.append(tick.start_ns))])
    loop.run(max_ticks=3)
    clock.advance(3 * PERIOD + 1)  # something outside the loop took time
    loop.run(max_ticks=2)
    assert starts == [0, PERIOD, 2 * PERIOD, 6 * PERIOD, 7 * PERIOD]


def test_should_stop_is_checked_before_every_tick() -> None:
    clock = SimClock()
    count = [0]

    def bump(tick: Tick) -> None:
        count[0] += 1

    TickLoop(clock, [("bump", bump)]).run(should_stop=lambda: count[0] >= 7)
    assert count[0] == 7


def test_a_raising_stage_is_reported_and_the_tick_goes_on() -> None:
    clock = SimClock()
    faults: list[tuple[str, str]] = []
    after: list[int] = []

    def broken(tick: Tick) -> None:
        if tick.index == 1:
            raise RuntimeError("sensor glitch")

    loop = TickLoop(
        clock,
        [("broken", broken), ("after", lambda tick: after.append(tick.index))],
        on_fault=lambda stage, exc: faults.append((stage, str(exc))),
    )
    stats = loop.run(max_ticks=3)
    assert faults == [("broken", "sensor glitch")]
    assert after == [0, 1, 2]
    assert stats.stage_faults == 1


def test_statistics_match_a_hand_computation() -> None:
    # A scripted meter: stage "a" costs 1..100 us over 100 ticks, stage "b" always 5 us.
    readings: list[int] = []
    t = 0
    for k in range(100):
        readings.append(t)  # tick begin
        t += (k + 1) * 1_000
        readings.append(t)  # after a
        t += 5_000
        readings.append(t)  # after b
    it = iter(readings)
    loop = TickLoop(SimClock(), [("a", lambda tick: None), ("b", lambda tick: None)], meter=lambda: next(it))
    stats = loop.run(max_ticks=100)
    a, b, whole = stats.stage("a"), stats.stage("b"), stats.tick()
    # Nearest rank over 1..100 us: p50 is the 50th value, p99 the 99th.
    assert (a.p50_ns, a.p99_ns, a.max_ns) == (50_000, 99_000, 100_000)
    assert (b.p50_ns, b.p99_ns, b.max_ns) == (5_000, 5_000, 5_000)
    assert (whole.p50_ns, whole.p99_ns, whole.max_ns) == (55_000, 104_000, 105_000)
    assert stats.as_dict()["stages"]["a"]["p99_ms"] == pytest.approx(0.099)


def test_stats_ring_keeps_the_newest_window_and_the_all_time_max() -> None:
    stats = LoopStats(["s"], capacity=4)
    for value in (900, 1, 2, 3, 4, 5):
        stats.record_stage(0, value)
        stats.record_tick(value, 0)
    summary = stats.stage("s")
    assert summary.max_ns == 900  # all-time
    assert summary.p99_ns == 5  # window holds 2, 3, 4, 5
    assert summary.p50_ns == 3


def test_nearest_rank_edge_cases() -> None:
    assert nearest_rank(np.array([], dtype=np.int64), 50) == 0
    assert nearest_rank(np.array([7]), 99) == 7
    assert nearest_rank(np.array([3, 1, 2]), 50) == 2


def test_bad_loop_configuration_is_refused() -> None:
    with pytest.raises(ValueError):
        TickLoop(SimClock(), [], period_ns=0)
    with pytest.raises(ValueError):
        TickLoop(SimClock(), [("x", lambda t: None), ("x", lambda t: None)])


def test_gc_is_frozen_after_startup_and_collects_only_at_turn_boundaries() -> None:
    try:
        freeze_after_startup()
        assert not gc.isenabled()
        assert gc.get_freeze_count() > 0
        garbage = []
        garbage.append(garbage)  # a reference cycle only the collector can free
        del garbage
        assert collect_at_turn_boundary() >= 1
    finally:
        restore()
    assert gc.isenabled()
