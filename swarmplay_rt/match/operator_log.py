"""The operator channel of an unattended kiosk: a bounded list of messages (the kiosk prints them),
with the typed event of each message that reports a guard's or the records' action."""

from __future__ import annotations

import contextlib
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from swarmplay_rt.events import Event, EventKind

if TYPE_CHECKING:
    pass


class OperatorLog:
    """The operator channel: bounded, newest messages kept; an optional sink sees each at once.
    A message that reports a guard's action carries its `EventKind`, kept in `events` (typed, for
    faults and tools to judge; the words are for people and may change)."""

    def __init__(self, capacity: int = 256, sink: Callable[[str], None] | None = None) -> None:
        self.messages: deque[tuple[int, str]] = deque(maxlen=capacity)
        self.events: deque[Event] = deque(maxlen=capacity)
        self.count = 0
        self._sink = sink

    def tell(self, t_ns: int, text: str, kind: EventKind | None = None, drone: int = -1) -> None:
        self.messages.append((int(t_ns), text))
        if kind is not None:
            self.events.append(Event(int(t_ns), int(drone), kind, text))
        self.count += 1
        if self._sink is not None:
            with contextlib.suppress(Exception):  # a broken terminal never stops play
                self._sink(f"[{t_ns / 1e9:9.2f} s] {'operator':<15} {text}")

    def texts(self) -> list[str]:
        return [text for _, text in self.messages]
