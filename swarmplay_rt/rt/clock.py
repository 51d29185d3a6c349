"""Clocks: the loop's only source of time (the `Clock` port of swarmplay_rt.ports).

`SimClock` is simulated time: it moves only when the loop sleeps to its next deadline or when
simulated work is charged with `advance`, and tells its listeners (the physics simulation) each
time it moves. `WallClock` is the real adapter: integer nanoseconds from `time.perf_counter_ns`,
absolute deadlines, a sleep then a short spin for the tail.

This module is the one place in the loop that reads the wall clock.
"""

from __future__ import annotations

import time
from collections.abc import Callable

TimeListener = Callable[[int], None]


class SimClock:
    """Simulated time in integer nanoseconds, advanced by the loop itself.

    `sleep_until` jumps to the deadline at once; every listener is then called with the new time,
    so a simulation registered with `add_listener` integrates its physics up to that instant.
    """

    def __init__(self, start_ns: int = 0) -> None:
        self._now_ns = int(start_ns)
        self._listeners: list[TimeListener] = []

    def now_ns(self) -> int:
        return self._now_ns

    def add_listener(self, listener: TimeListener) -> None:
        """Call `listener(t_ns)` every time simulated time moves forward."""
        self._listeners.append(listener)

    def sleep_until(self, deadline_ns: int) -> None:
        if deadline_ns > self._now_ns:
            self._move_to(deadline_ns)

    def advance(self, duration_ns: int) -> None:
        """Charge `duration_ns` of simulated time, as work that takes that long would."""
        if duration_ns < 0:
            raise ValueError(f"simulated work cannot take negative time ({duration_ns} ns)")
        if duration_ns:
            self._move_to(self._now_ns + int(duration_ns))

    def _move_to(self, t_ns: int) -> None:
        self._now_ns = t_ns
        for listener in self._listeners:
            listener(t_ns)


class WallClock:
    """The real clock: `time.perf_counter_ns`, with sleep-then-spin to absolute deadlines.

    The OS sleep is woken `spin_ns` early and the rest is spun, because a sleep's wake-up jitter
    (typically 50-100 us, far more on a loaded VM) is larger than the spin it saves.
    """

    def __init__(self, spin_ns: int = 200_000) -> None:
        self._spin_ns = int(spin_ns)

    def now_ns(self) -> int:
        return time.perf_counter_ns()

    def sleep_until(self, deadline_ns: int) -> None:
        remaining_ns = deadline_ns - time.perf_counter_ns()
        if remaining_ns > self._spin_ns:
            time.sleep((remaining_ns - self._spin_ns) / 1e9)
        while time.perf_counter_ns() < deadline_ns:
            pass


# The monotonic counter used to measure how long each stage of a tick computes: perf_counter_ns
# itself (a wrapper around it would add a Python call to every stage of every tick).
cpu_meter_ns: Callable[[], int] = time.perf_counter_ns
