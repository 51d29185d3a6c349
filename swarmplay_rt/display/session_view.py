"""What the display shows of a running kiosk session: the fields of a DisplaySnapshot.

`SessionView` reads the session (its match and tally), the flight stack, the radio's link status
and the loop's statistics, and returns the snapshot fields that `DisplayFeed` publishes. It works
the same for the simulated rig and the real one (both have the same session and flight stack). It
only reads, and is duck-typed on what it reads, so the display layer imports nothing above it:

    view = SessionView(session, flight, link=lambda: context.link, loop_stats=lambda: loop.stats)
    feed.bind(view.fields, view.change_key)          # feed = DisplayFeed(display), see feed.py

It runs on the tick thread (inside the feed's stage), so its work is bounded: a few attribute reads
per drone, and the loop's percentiles (a sort of the statistics ring, under a millisecond) at most
every `loop_refresh_ns`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Hashable
from typing import Any

from swarmplay_rt.display.snapshot import CameraStatus, DroneStatus, LoopStatus

NS_PER_MS = 1_000_000
NS_PER_S = 1_000_000_000


def _name(value: Any) -> str:
    """An enum's value (or a plain string) as a lower-case name."""
    return str(getattr(value, "value", value)).lower()


class SessionView:
    """Builds snapshot fields from a session; keeps the last faults and game summaries it saw.

    session: has `match` (or None between games), `tally`, `games_finished`.
    flight: has `n`, `phase(d)`, `estimate(d)` and an estimator `est` with `last_fix_ns`.
    link(): the radio's latest LinkStatus (or None). loop_stats(): the loop's LoopStats (or None).
    """

    def __init__(
        self,
        session: Any,
        flight: Any,
        *,
        link: Callable[[], Any] | None = None,
        loop_stats: Callable[[], Any] | None = None,
        max_faults: int = 8,
        max_records: int = 5,
        loop_refresh_ns: int = 2 * NS_PER_S,
    ) -> None:
        self._session = session
        self._flight = flight
        self._link = link
        self._loop_stats = loop_stats
        self.loop_refresh_ns = int(loop_refresh_ns)
        self._faults: deque[str] = deque(maxlen=max_faults)
        self._records: deque[dict[str, Any]] = deque(maxlen=max_records)
        self._match: Any = None  # the match shown (the last one, between games)
        self._faults_seen = 0
        self._reading: Any = None
        self._reading_ns: int | None = None
        self._loop = LoopStatus()
        self._loop_ns: int | None = None

    # --- for DisplayFeed --------------------------------------------------------------------

    def change_key(self, t_ns: int) -> Hashable:
        """Cheap, every tick: what, when it changes, is worth a snapshot at once."""
        match = self._session.match
        if match is None:
            return (None, self._session.games_finished)
        reading = match.last_reading
        if reading is not self._reading:  # note when the camera's reading arrived, for its age
            self._reading, self._reading_ns = reading, t_ns
        return (id(match), match.phase, match.code, match.heading, match.hand_over_board)

    def fields(self, t_ns: int) -> dict[str, Any]:
        """The snapshot's fields (all but seq, t_ns and the cue fields) as of loop time t_ns."""
        self._follow_match()
        match = self._match
        session = self._session
        fields: dict[str, Any] = {
            "tally": dict(session.tally),
            "drones": self._drones(t_ns),
            "loop": self._loop_status(t_ns),
            "faults": tuple(self._faults),
            "last_records": tuple(self._records),
        }
        if match is None:
            return fields
        heading = match.heading
        fields.update(
            board=tuple(int(v) for v in match.board),
            heading_cell=None if heading is None else int(heading[1]),
            heading_drone=None if heading is None else int(heading[0]) + 1,
            turn=match.turn,
            phase=_name(match.phase),
            first_mover=str(match.first_mover),
            strategy=str(match.strategy_name),
            camera=self._camera(match, t_ns),
        )
        return fields

    # --- parts ------------------------------------------------------------------------------

    def _follow_match(self) -> None:
        current = self._session.match
        shown = self._match
        if shown is not None and current is not shown:
            self._collect_faults(shown)
            if shown.finished:
                self._records.append(_summary(shown))
        if current is not None and current is not shown:
            self._match, self._faults_seen = current, 0
        if self._match is not None:
            self._collect_faults(self._match)

    def _collect_faults(self, match: Any) -> None:
        faults = match.faults
        for fault in faults[self._faults_seen :]:
            self._faults.append(
                f"game {match.game}, {fault.t_ns / NS_PER_S:.1f} s: {fault.kind}: {fault.detail}"
            )
        self._faults_seen = len(faults)

    def _drones(self, t_ns: int) -> tuple[DroneStatus, ...]:
        flight = self._flight
        link = self._link() if self._link is not None else None
        last_fix = getattr(getattr(flight, "est", None), "last_fix_ns", None)
        seen = getattr(getattr(flight, "est", None), "initialised", None)
        drones = []
        for d in range(int(flight.n)):
            age_ms = math.inf
            if last_fix is not None and (seen is None or bool(seen[d])):
                age_ms = max(0.0, (t_ns - int(last_fix[d])) / NS_PER_MS)
            position = tuple(float(v) for v in flight.estimate(d)[:3]) if age_ms != math.inf else None
            drones.append(
                DroneStatus(
                    index=d,
                    phase=_name(flight.phase(d)),
                    battery_v=float(link.battery_v[d]) if link is not None else math.nan,
                    link_quality=float(link.link_quality[d]) if link is not None else 0.0,
                    link_ok=bool(link.link_ok[d]) if link is not None else False,
                    mocap_age_ms=age_ms,
                    position_m=position,  # type: ignore[arg-type]
                )
            )
        return tuple(drones)

    def _loop_status(self, t_ns: int) -> LoopStatus:
        stats = self._loop_stats() if self._loop_stats is not None else None
        if stats is None:
            return self._loop
        if self._loop_ns is None or t_ns - self._loop_ns >= self.loop_refresh_ns:
            tick = stats.tick()  # sorts the ring: only every loop_refresh_ns
            self._loop = LoopStatus(
                p50_ms=tick.p50_ns / NS_PER_MS,
                p99_ms=tick.p99_ns / NS_PER_MS,
                max_ms=tick.max_ns / NS_PER_MS,
                overruns=int(stats.overruns),
                ticks=int(stats.ticks),
            )
            self._loop_ns = t_ns
        else:  # the counters are cheap: keep them current
            self._loop = LoopStatus(
                p50_ms=self._loop.p50_ms,
                p99_ms=self._loop.p99_ms,
                max_ms=max(self._loop.max_ms, int(stats.tick_max_ns) / NS_PER_MS),
                overruns=int(stats.overruns),
                ticks=int(stats.ticks),
            )
        return self._loop

    def _camera(self, match: Any, t_ns: int) -> CameraStatus:
        reading = match.last_reading
        if reading is None:
            return CameraStatus(cells=None, hand_over_board=bool(match.hand_over_board))
        if reading is not self._reading:
            self._reading, self._reading_ns = reading, t_ns
        age_ms = math.inf if self._reading_ns is None else (t_ns - self._reading_ns) / NS_PER_MS
        return CameraStatus(
            cells=tuple(_name(c) for c in reading.cells),
            hand_over_board=bool(match.hand_over_board),
            frame_age_ms=age_ms,
        )


def _summary(match: Any) -> dict[str, Any]:
    """A finished game in one line for the operator."""
    game_s = None
    if match.result_ns is not None and match.started_ns is not None:
        game_s = round((match.result_ns - match.started_ns) / NS_PER_S, 1)
    return {
        "game": int(match.game),
        "outcome": str(match.outcome),
        "first": str(match.first_mover),
        "strategy": str(match.strategy_name),
        "moves": len(match.moves),
        "game_s": game_s,
    }
