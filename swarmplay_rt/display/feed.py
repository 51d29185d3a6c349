"""The loop's side of the display: when to publish, and the numbering the pages rely on.

`DisplayFeed` is a cue sink (ports.CuePort) and a loop stage in one. It publishes a snapshot

- on every cue (the turn boundaries: a move confirmed, a drone's intention, a landing, the result),
- whenever a cheap change key moves (e.g. the match phase, the believed board, the heading),
- and otherwise at a low telemetry rate (default twice a second of loop time),

numbering snapshots (`seq`) and cues (`cue_seq`) so that each page draws every snapshot once and
plays each cue's sound once. What goes into a snapshot comes from a `build(t_ns)` callable that the
wiring supplies (it knows the match, the flight stack and the links); the feed adds seq, t_ns and
the cue fields. A failing build or publish is counted and logged, never raised: the display is
never needed to play.

    feed = DisplayFeed(display)
    world = build_sim_world(options, extra_cues=[feed], extra_stages=[("display", feed.stage)])
    view = SessionView(world.session, world.flight, link=..., loop_stats=...)  # session_view.py
    feed.bind(view.fields, view.change_key)
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Hashable, Mapping
from typing import Any, Protocol

from swarmplay_rt.display.snapshot import DisplaySnapshot
from swarmplay_rt.ports import Cue

_log = logging.getLogger("swarmplay.display")

DEFAULT_TELEMETRY_PERIOD_NS = 500_000_000


class SnapshotSink(Protocol):
    def publish(self, snapshot: DisplaySnapshot) -> None: ...


class _TickLike(Protocol):
    start_ns: int


class DisplayFeed:
    """Publishes DisplaySnapshots to a sink (a DisplayServer) from inside the tick loop.

    build(t_ns): the snapshot's fields other than seq, t_ns, cue_kind, cue_text and cue_seq
    (None until `bind`: the feed publishes nothing before it has one).
    change_key(t_ns): called every tick, must be cheap; a new value publishes at once.
    telemetry_period_ns: loop time between publishes when nothing else happens.
    """

    def __init__(
        self,
        sink: SnapshotSink,
        build: Callable[[int], Mapping[str, Any]] | None = None,
        *,
        change_key: Callable[[int], Hashable] | None = None,
        telemetry_period_ns: int = DEFAULT_TELEMETRY_PERIOD_NS,
    ) -> None:
        if telemetry_period_ns <= 0:
            raise ValueError("telemetry_period_ns must be positive")
        self._sink = sink
        self._build = build
        self._change_key = change_key
        self.telemetry_period_ns = int(telemetry_period_ns)
        self.seq = 0
        self.cue_seq = 0
        self.errors = 0
        self.last: DisplaySnapshot | None = None
        self._cue: Cue | None = None
        self._due = True
        self._next_ns: int | None = None
        self._key: Hashable = None

    def bind(
        self, build: Callable[[int], Mapping[str, Any]], change_key: Callable[[int], Hashable] | None = None
    ) -> None:
        """Set the builder (and change key) once what they read exists: the feed is usually
        handed to the wiring as a cue sink and a stage before the session it shows is built."""
        self._build = build
        if change_key is not None:
            self._change_key = change_key
        self._due = True

    def cue(self, cue: Cue) -> None:
        """CuePort: remember the cue; the next stage call publishes it. Never blocks."""
        self._cue = cue
        self.cue_seq += 1
        self._due = True

    def mark_changed(self) -> None:
        """Publish on the next stage call (for a change the change key does not see)."""
        self._due = True

    def stage(self, tick: _TickLike) -> None:
        """The loop stage: publish when due. Bounded work; never raises."""
        t_ns = int(tick.start_ns)
        if self._build is None:
            return
        try:
            if self._change_key is not None:
                key = self._change_key(t_ns)
                if key != self._key:
                    self._key = key
                    self._due = True
            if self._due or self._next_ns is None or t_ns >= self._next_ns:
                self.publish_now(t_ns)
        except Exception:
            self.errors += 1
            if self.errors == 1:  # once: a broken builder must not flood the log at 100 Hz
                _log.exception("display feed failed; the game goes on without it")
            self._due = False
            self._next_ns = t_ns + self.telemetry_period_ns

    def publish_now(self, t_ns: int) -> DisplaySnapshot:
        """Build and publish a snapshot for loop time t_ns (raises what build raises)."""
        if self._build is None:
            raise RuntimeError("DisplayFeed.publish_now before bind(): nothing to build a snapshot from")
        fields = dict(self._build(t_ns))
        cue = self._cue
        self.seq += 1
        snapshot = DisplaySnapshot(
            seq=self.seq,
            t_ns=t_ns,
            cue_kind=None if cue is None else cue.kind,
            cue_text=None if cue is None else cue.text,
            cue_seq=self.cue_seq,
            **fields,
        )
        self._due = False
        self._next_ns = t_ns + self.telemetry_period_ns
        self.last = snapshot
        self._sink.publish(snapshot)
        return snapshot
