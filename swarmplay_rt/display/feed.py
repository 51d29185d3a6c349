"""Feeds the exhibition display: a DisplaySnapshot at every turn boundary and at 2 Hz for telemetry.

The feed is a cue sink (it remembers the latest cue), a session event hook (turn boundaries) and a
loop stage (the low-rate telemetry). Building a snapshot costs a few small allocations; handing it
over is one reference assignment in `DisplayServer.publish`, so the loop never waits on browsers.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from swarmplay_rt.display.snapshot import CameraStatus, DisplaySnapshot, DroneStatus, LoopStatus
from swarmplay_rt.match.match import Match, Phase, phase_name, reading_cells
from swarmplay_rt.ports import Cue

TELEMETRY_PERIOD_NS = 500_000_000  # 2 Hz
_CELL_WORDS = {0: "empty", 1: "drone", -1: "human", None: "unknown"}


class DisplayFeed:
    def __init__(self, server: Any, rig: Any, *, period_ns: int = TELEMETRY_PERIOD_NS) -> None:
        self._server = server
        self._rig = rig
        self._period_ns = period_ns
        self._next_ns = 0
        self._seq = 0
        self._cue: Cue | None = None
        self._cue_seq = 0
        self._faults: deque[str] = deque(maxlen=5)
        self._last_records: deque[dict[str, Any]] = deque(maxlen=5)
        self._last_match: Match | None = None
        self._tick_summary: Any = None

    @classmethod
    def on_new_server(cls, host: str, port: int) -> DisplayFeed:
        """A feed on a new DisplayServer at host:port, not serving yet: `attach` the rig, then `serve`."""
        from swarmplay_rt.display.server import DisplayServer

        return cls(DisplayServer(host, port), None)

    def serve(self) -> str:
        """Start the server; returns the line that tells the operator where the pages are."""
        server = self._server
        port = server.start()
        return f"display: http://{server.host}:{port}/ (operator: {server.url('operator')})"

    def stop_serving(self) -> None:
        self._server.stop()

    def attach(self, rig: Any) -> None:
        """Give the feed the rig it reports on (built after the feed, which it takes hooks from)."""
        self._rig = rig

    # -- hooks -------------------------------------------------------------------------------

    def cue(self, cue: Cue) -> None:
        self._cue = cue
        self._cue_seq += 1
        self._next_ns = 0  # publish in this tick: a warning must reach the screen before the take-off
        if cue.kind in ("fix_board", "out_of_service"):
            self._faults.append(cue.text)

    def on_event(self, name: str, session: Any, match: Match) -> None:
        self._last_match = match
        if name == "game_recorded":
            self._last_records.append(
                {
                    "game": match.game,
                    "outcome": match.outcome,
                    "first_mover": match.first_mover,
                    "strategy": match.strategy_name,
                }
            )
        # Percentiles sort the stats ring (milliseconds of work): only at turn boundaries.
        self._tick_summary = self._rig.loop.stats.tick()
        self.publish(self._rig.clock.now_ns())

    def stage(self, tick: Any) -> None:
        if tick.start_ns >= self._next_ns:
            self.publish(tick.start_ns)

    # -- snapshot ----------------------------------------------------------------------------

    def publish(self, t_ns: int) -> None:
        self._next_ns = t_ns + self._period_ns
        self._seq += 1
        self._server.publish(self.snapshot(t_ns))

    def snapshot(self, t_ns: int) -> DisplaySnapshot:
        rig = self._rig
        session = rig.session
        match = session.match or self._last_match
        flight = rig.flight
        link = rig.context.link
        stats = rig.loop.stats
        tick = self._tick_summary
        drones = []
        for d in range(flight.n):
            battery = float(link.battery_v[d]) if link is not None else math.nan
            quality = float(link.link_quality[d]) if link is not None else 0.0
            ok = bool(link.link_ok[d]) if link is not None else False
            age_ms = (t_ns - int(flight.est.last_fix_ns[d])) / 1e6 if hasattr(flight, "est") else math.inf
            pos = flight.estimate(d)
            drones.append(
                DroneStatus(
                    index=d,
                    phase=phase_name(flight.phase(d)),
                    battery_v=battery,
                    link_quality=quality,
                    link_ok=ok,
                    mocap_age_ms=age_ms,
                    position_m=(float(pos[0]), float(pos[1]), float(pos[2])),
                )
            )
        camera = CameraStatus()
        board: tuple[int, ...] = (0,) * 9
        heading_cell = heading_drone = None
        turn, phase, first_mover, strategy = "none", Phase.ATTRACT.value, "", ""
        if match is not None:
            board = match.board
            turn, phase = match.turn, match.phase.value
            first_mover, strategy = match.first_mover, match.strategy_name
            if match.heading is not None:
                heading_drone, heading_cell = match.heading[0] + 1, match.heading[1]
            if match.last_reading is not None:
                cells = tuple(_CELL_WORDS[v] for v in reading_cells(match.last_reading))
                age_ms = math.inf if match.last_frame_ns is None else (t_ns - match.last_frame_ns) / 1e6
                camera = CameraStatus(
                    cells=cells, hand_over_board=bool(match.last_reading.hand_over_board), frame_age_ms=age_ms
                )
        cue = self._cue
        return DisplaySnapshot(
            seq=self._seq,
            t_ns=t_ns,
            board=board,
            heading_cell=heading_cell,
            heading_drone=heading_drone,
            turn=turn,
            phase=phase,
            cue_kind=cue.kind if cue else None,
            cue_text=cue.text if cue else None,
            cue_seq=self._cue_seq,
            tally=dict(session.tally),
            first_mover=first_mover,
            strategy=strategy,
            drones=tuple(drones),
            loop=LoopStatus(
                p50_ms=tick.p50_ns / 1e6 if tick is not None else 0.0,
                p99_ms=tick.p99_ns / 1e6 if tick is not None else 0.0,
                max_ms=stats.tick_max_ns / 1e6,
                overruns=stats.overruns,
                ticks=stats.ticks,
            ),
            camera=camera,
            faults=tuple(self._faults),
            last_records=tuple(self._last_records),
        )
