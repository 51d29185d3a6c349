"""Loop statistics in preallocated arrays.

Per-stage compute times and per-tick lateness go into fixed-size rings (the newest `capacity`
ticks); maxima and counters cover the whole run. Recording a sample is a couple of stores into
`array.array` buffers (a fraction of a numpy element store's cost) that numpy reads in place;
percentiles are computed only when asked for, outside the loop.

Percentiles are nearest-rank: p-th percentile = the smallest sample with at least p% of the
samples at or below it, so they are always a sample that was seen and easy to check by hand.
"""

from __future__ import annotations

from array import array
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def nearest_rank(samples: np.ndarray, percent: float) -> int:
    """The nearest-rank percentile of integer samples (0 when there are none)."""
    if samples.size == 0:
        return 0
    ordered = np.sort(samples)
    rank = max(1, int(np.ceil(percent / 100.0 * ordered.size)))
    return int(ordered[rank - 1])


@dataclass(frozen=True, slots=True)
class Summary:
    """Figures of one series, in nanoseconds."""

    p50_ns: int
    p99_ns: int
    max_ns: int
    count: int

    def as_ms(self) -> dict[str, float]:
        return {
            "p50_ms": self.p50_ns / 1e6,
            "p99_ms": self.p99_ns / 1e6,
            "max_ms": self.max_ns / 1e6,
            "count": self.count,
        }


class LoopStats:
    """What the loop measured: stage compute times, tick compute, lateness, overruns, skips."""

    def __init__(self, stage_names: Sequence[str], capacity: int = 1 << 16) -> None:
        if capacity < 1:
            raise ValueError("capacity must be at least one tick")
        self.stage_names = tuple(stage_names)
        self.capacity = capacity
        k = len(self.stage_names)
        # The rings: flat int64 buffers written by index, and numpy views of the same memory.
        self._stage_buf = array("q", bytes(8 * k * capacity))
        self._tick_buf = array("q", bytes(8 * capacity))
        self._lateness_buf = array("q", bytes(8 * capacity))
        self._stage_ns = np.frombuffer(self._stage_buf, dtype=np.int64).reshape(k, capacity)
        self._tick_ns = np.frombuffer(self._tick_buf, dtype=np.int64)
        self._lateness_ns = np.frombuffer(self._lateness_buf, dtype=np.int64)
        self._stage_max_ns = [0] * k
        self.tick_max_ns = 0
        self.lateness_max_ns = 0
        self.ticks = 0
        self.overruns = 0
        self.skipped_ticks = 0
        self.stage_faults = 0

    # -- recording (called by the loop, every tick) ------------------------------------------

    def record_stage(self, stage: int, compute_ns: int) -> None:
        self._stage_buf[stage * self.capacity + self.ticks % self.capacity] = compute_ns
        if compute_ns > self._stage_max_ns[stage]:
            self._stage_max_ns[stage] = compute_ns

    def record_stages(self, compute_ns: Sequence[int]) -> None:
        """Every stage's compute time of this tick at once (record_stage for each, in one call)."""
        cap, buf, peaks = self.capacity, self._stage_buf, self._stage_max_ns
        slot = self.ticks % cap
        for stage, ns in enumerate(compute_ns):
            buf[stage * cap + slot] = ns
            if ns > peaks[stage]:
                peaks[stage] = ns

    def record_tick(self, compute_ns: int, lateness_ns: int) -> None:
        slot = self.ticks % self.capacity
        self._tick_buf[slot] = compute_ns
        self._lateness_buf[slot] = lateness_ns
        if compute_ns > self.tick_max_ns:
            self.tick_max_ns = compute_ns
        if lateness_ns > self.lateness_max_ns:
            self.lateness_max_ns = lateness_ns
        self.ticks += 1

    def record_overrun(self, skipped: int) -> None:
        self.overruns += 1
        self.skipped_ticks += skipped

    # -- reading (outside the loop) ----------------------------------------------------------

    def _window(self, series: np.ndarray) -> np.ndarray:
        return series[: min(self.ticks, self.capacity)]

    def stage_series(self, name: str, last: int | None = None) -> np.ndarray:
        """The compute times (ns) of stage `name` in tick order, the newest `last` (default: all kept)."""
        i = self.stage_names.index(name)
        kept = min(self.ticks, self.capacity)
        n = kept if last is None else min(int(last), kept)
        slots = (np.arange(self.ticks - n, self.ticks) % self.capacity) if n else np.zeros(0, dtype=np.int64)
        series: np.ndarray = self._stage_ns[i, slots].copy()
        return series

    def lateness_series(self) -> np.ndarray:
        """The lateness (ns) of the ticks kept, in tick order."""
        kept = min(self.ticks, self.capacity)
        slots = np.arange(self.ticks - kept, self.ticks) % self.capacity
        series: np.ndarray = self._lateness_ns[slots].copy()
        return series

    def stage(self, name: str) -> Summary:
        i = self.stage_names.index(name)
        window = self._window(self._stage_ns[i])
        peak = int(self._stage_max_ns[i])
        return Summary(nearest_rank(window, 50), nearest_rank(window, 99), peak, self.ticks)

    def tick(self) -> Summary:
        window = self._window(self._tick_ns)
        return Summary(nearest_rank(window, 50), nearest_rank(window, 99), self.tick_max_ns, self.ticks)

    def lateness(self) -> Summary:
        window = self._window(self._lateness_ns)
        return Summary(nearest_rank(window, 50), nearest_rank(window, 99), self.lateness_max_ns, self.ticks)

    def as_dict(self) -> dict[str, object]:
        return {
            "ticks": self.ticks,
            "overruns": self.overruns,
            "skipped_ticks": self.skipped_ticks,
            "stage_faults": self.stage_faults,
            "tick_compute": self.tick().as_ms(),
            "lateness": self.lateness().as_ms(),
            "stages": {name: self.stage(name).as_ms() for name in self.stage_names},
        }
