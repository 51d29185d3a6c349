"""The fixed-rate tick loop.

Tick k is due at the absolute deadline t0 + k * period. The loop sleeps to it on the clock port,
runs the named stages in order, and measures each stage's compute time with a monotonic meter.
If the work of tick k ends after the deadline of tick k+1, that is an overrun: the deadlines
already past are skipped (counted, never run late in a burst), and the loop resumes on the next
deadline still ahead, so it keeps its phase and never drifts.

A stage that raises does not stop the loop: the exception goes to `on_fault` (which turns it into a
state with a safe behaviour) and the tick carries on with the next stage.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from swarmplay_rt.ports import Clock
from swarmplay_rt.rt.clock import cpu_meter_ns
from swarmplay_rt.rt.stats import LoopStats

DEFAULT_PERIOD_NS = 10_000_000  # 100 Hz


@dataclass(slots=True)
class Tick:
    """The tick being run: its number, its deadline and when it really started (loop clock, ns)."""

    index: int
    deadline_ns: int
    start_ns: int


StageFn = Callable[[Tick], None]
Stage = tuple[str, StageFn]
FaultHandler = Callable[[str, BaseException], None]


class TickLoop:
    """Runs `stages` every `period_ns` on `clock` until `max_ticks` or `should_stop()`.

    start_ns: the deadline of tick 0 (default: the clock's time when `run` is first called).
    """

    def __init__(
        self,
        clock: Clock,
        stages: Sequence[Stage],
        period_ns: int = DEFAULT_PERIOD_NS,
        *,
        meter: Callable[[], int] = cpu_meter_ns,
        on_fault: FaultHandler | None = None,
        stats_capacity: int = 1 << 16,
        start_ns: int | None = None,
    ) -> None:
        if period_ns <= 0:
            raise ValueError(f"the tick period must be positive, not {period_ns} ns")
        if len({name for name, _ in stages}) != len(stages):
            raise ValueError("stage names must be unique")
        self.clock = clock
        self.period_ns = int(period_ns)
        self._names = tuple(name for name, _ in stages)
        self._fns = tuple(fn for _, fn in stages)
        self._meter = meter
        self._on_fault = on_fault
        self._stats_capacity = stats_capacity
        self.stats = LoopStats(self._names, stats_capacity)
        self.t0_ns: int | None = start_ns
        self._next_index = 0

    def add_stage(self, name: str, fn: StageFn) -> None:
        """Append a stage (it runs after the others). Only before the first tick: a stage added later
        would make the statistics of the ticks already run disagree with the stage list."""
        if self.stats.ticks:
            raise RuntimeError(f"stage {name!r} added after the loop has run")
        if name in self._names:
            raise ValueError(f"a stage named {name!r} is already in the loop")
        self._names = (*self._names, name)
        self._fns = (*self._fns, fn)
        self.stats = LoopStats(self._names, self._stats_capacity)

    def run(self, max_ticks: int | None = None, should_stop: Callable[[], bool] | None = None) -> LoopStats:
        """Run ticks. Calling `run` again continues on the same phase: t0 is kept, and deadlines that
        passed between the two calls are left out (a pause, not an overrun)."""
        clock, period, stats, meter = self.clock, self.period_ns, self.stats, self._meter
        fns = self._fns
        stage_ns = [0] * len(fns)  # this tick's compute time per stage
        if self.t0_ns is None:
            self.t0_ns = clock.now_ns()
        t0 = self.t0_ns
        tick = Tick(index=0, deadline_ns=t0, start_ns=t0)
        ran = 0
        k = self._next_index
        now = clock.now_ns()
        if now > t0 + k * period:
            k = -(-(now - t0) // period)  # the first deadline not yet past
        while (max_ticks is None or ran < max_ticks) and not (should_stop is not None and should_stop()):
            deadline = t0 + k * period
            clock.sleep_until(deadline)
            start = clock.now_ns()
            tick.index, tick.deadline_ns, tick.start_ns = k, deadline, start
            tick_begin = mark = meter()
            for i, fn in enumerate(fns):
                try:
                    fn(tick)
                except Exception as exc:  # a fault becomes a state, never an escape
                    stats.stage_faults += 1
                    if self._on_fault is not None:
                        self._on_fault(self._names[i], exc)
                now = meter()
                stage_ns[i] = now - mark
                mark = now
            stats.record_stages(stage_ns)
            stats.record_tick(mark - tick_begin, start - deadline)
            ran += 1
            k += 1
            end = clock.now_ns()
            if end > t0 + k * period:
                resume = (end - t0) // period + 1  # the first deadline still ahead
                stats.record_overrun(resume - k)
                k = resume
        self._next_index = k
        return stats
