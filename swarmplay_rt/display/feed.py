"""Feeds the exhibition display: a DisplaySnapshot at every turn boundary and cue, and telemetry at
10 Hz while a drone flies (2 Hz otherwise).

The feed is a cue sink (it remembers the latest cue), a session event hook (turn boundaries) and a
loop stage (telemetry, and the moment the heading drone lifts off). Building a snapshot costs a few
small allocations; handing it over is one reference assignment in `DisplayServer.publish`, so the
loop never waits on browsers.

The tally shown counts a game in the very snapshot that first carries its result (the session
counts it only once the board is cleared); the session's tally itself starts from the records of
earlier sessions (`Session.continue_from`, the kiosk's `--records`), so a restart does not reset it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol

from swarmplay_rt.display.explain import move_reason, winning_line
from swarmplay_rt.display.snapshot import CameraStatus, DisplaySnapshot, DroneStatus, LoopStatus
from swarmplay_rt.game import board as rules
from swarmplay_rt.match.flight_port import DronePhase, FlightView
from swarmplay_rt.match.match import Match, Phase, phase_name, reading_cells
from swarmplay_rt.ports import Clock, Cue, LinkStatus
from swarmplay_rt.strategy.base import move_scores

if TYPE_CHECKING:
    from swarmplay_rt.arena import Arena
    from swarmplay_rt.match.session import Session
    from swarmplay_rt.rt.loop import Tick, TickLoop
    from swarmplay_rt.rt.stats import Summary

TELEMETRY_PERIOD_NS = 500_000_000  # 2 Hz while nothing flies
FLYING_PERIOD_NS = 100_000_000  # 10 Hz while any drone flies: the arena view moves smoothly
PATH_POINTS_MAX = 24  # points of a planned path sent to the page (the plan is sampled every 50 ms)
_CELL_WORDS = {0: "empty", 1: "drone", -1: "human", None: "unknown"}
# What the page says the heading drone is doing, by its flight phase (others: "flying").
_HEADING_STATES = {
    DronePhase.WAITING: "coming",
    DronePhase.ON_PAD: "coming",
    DronePhase.TAKING_OFF: "taking_off",
    DronePhase.TRANSIT: "flying",
    DronePhase.DESCENDING: "landing",
    DronePhase.LANDED: "landing",
    DronePhase.HOLDING: "holding",
    DronePhase.LANDING_IN_PLACE: "landing",
}
_DECIDED_PHASES = (Phase.GAME_OVER, Phase.RETURNING, Phase.CLEARING, Phase.DONE)
TALLY_KEYS = ("drones", "human", "draw", "games")
OUTCOMES = ("drones", "human", "draw")


class _LoopContext(Protocol):
    @property
    def link(self) -> LinkStatus | None: ...


class FedRig(Protocol):
    """What the feed reads of the rig it reports on (the app layer's Rig, simulated or real)."""

    @property
    def arena(self) -> Arena: ...

    @property
    def clock(self) -> Clock: ...

    @property
    def flight(self) -> FlightView: ...

    @property
    def session(self) -> Session: ...

    @property
    def loop(self) -> TickLoop: ...

    @property
    def context(self) -> _LoopContext: ...


def arena_geometry(arena: Arena | None, n_drones: int) -> dict[str, Any] | None:
    """The arena as the page's top-down view draws it (metres, world frame), or None without one."""
    if arena is None:
        return None
    return {
        "board_center_m": [float(v) for v in arena.board_center_m[:2]],
        "board_size_m": [float(v) for v in arena.board_size_m[:2]],
        "cells_m": [[float(c[0]), float(c[1])] for c in arena.cells_m],
        "pads_m": [[float(p[0]), float(p[1])] for p in arena.pads_m[:n_drones]],
        "pad_radius_m": float(arena.pad_radius_m),
        "cruise_altitude_m": float(arena.cruise_altitude_m),
        "bounds_m": [float(v) for v in (*arena.geofence_min_m[:2], *arena.geofence_max_m[:2])],
    }


class DisplayFeed:
    def __init__(
        self,
        server: Any,
        rig: FedRig | None,
        *,
        period_ns: int = TELEMETRY_PERIOD_NS,
        flying_period_ns: int = FLYING_PERIOD_NS,
        base_tally: Mapping[str, int] | None = None,
    ) -> None:
        self._server = server
        self._rig = rig
        self._period_ns = period_ns
        self._flying_period_ns = flying_period_ns
        self._next_ns = 0
        self._last_ns = 0
        self._seq = 0
        self._cue: Cue | None = None
        self._cue_seq = 0
        self._faults: deque[str] = deque(maxlen=5)
        self._last_records: deque[dict[str, Any]] = deque(maxlen=5)
        self._last_match: Match | None = None
        self._tick_summary: Summary | None = None
        self.base_tally = {key: int((base_tally or {}).get(key, 0)) for key in TALLY_KEYS}
        self._scores: tuple[float | None, ...] | None = None
        self._reason: dict[str, Any] | None = None
        self._heading_phase: tuple[int, DronePhase] | None = None
        self._arena: Mapping[str, Any] | None = None
        self._paths: dict[int, tuple[int, tuple[tuple[float, float], ...]]] = {}
        if rig is not None:
            self.attach(rig)

    @classmethod
    def on_new_server(cls, host: str, port: int, *, lang: str = "en") -> DisplayFeed:
        """A feed on a new DisplayServer at host:port, not serving yet: `attach` the rig, then `serve`.

        lang: the visitor page's language (`display.messages.LANGUAGES`).
        """
        from swarmplay_rt.display.server import DisplayServer

        return cls(DisplayServer(host, port, lang=lang), None)

    @property
    def server(self) -> Any:
        return self._server

    def serve(self) -> str:
        """Start the server; returns the line that tells the operator where the pages are."""
        server = self._server
        port = server.start()
        return f"display: http://{server.host}:{port}/ (operator: {server.url('operator')})"

    def stop_serving(self) -> None:
        self._server.stop()

    @property
    def rig(self) -> FedRig:
        """The rig reported on; only once `attach`ed (the hooks it gives are called by that rig)."""
        if self._rig is None:
            raise RuntimeError("the display feed has no rig: attach one before it runs")
        return self._rig

    def attach(self, rig: FedRig) -> None:
        """Give the feed the rig it reports on (built after the feed, which it takes hooks from)."""
        self._rig = rig
        geometry = arena_geometry(rig.arena, rig.flight.n)
        self._arena = None if geometry is None else MappingProxyType(geometry)

    # -- hooks -------------------------------------------------------------------------------

    def cue(self, cue: Cue) -> None:
        self._cue = cue
        self._cue_seq += 1
        self._next_ns = 0  # publish in this tick: a warning must reach the screen before the take-off
        if cue.kind in ("fix_board", "out_of_service"):
            self._faults.append(cue.text)
        if cue.kind == "start":
            self._scores = self._reason = None
        elif cue.kind == "drone_coming" and cue.cell is not None:
            self._explain(cue.cell)

    def _explain(self, cell: int) -> None:
        """The strategy's scores and the reason for `cell`, on the board it was chosen on (a turn
        boundary: one table row, or a memoised rule)."""
        if self._rig is None:
            return
        session = self._rig.session
        match = session.match
        if match is None:
            return
        code = match.answers.code  # the board the answer was chosen on (before its move is confirmed)
        try:
            self._scores = move_scores(session.strategy(match.strategy_name), code, rules.DRONE)
        except Exception:  # a strategy without a ranking must never cost the game its display
            self._scores = None
        self._reason = move_reason(code, int(cell), rules.DRONE)

    def on_event(self, name: str, session: Session, match: Match) -> None:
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
        self._tick_summary = self.rig.loop.stats.tick()
        self.publish(self.rig.clock.now_ns())

    def stage(self, tick: Tick) -> None:
        if tick.start_ns >= self._next_ns or self._heading_changed():
            self.publish(tick.start_ns)

    def _heading_changed(self) -> bool:
        """The heading drone changed its phase (lifted off, began its descent): show it now."""
        match = self.rig.session.match
        heading = (match.heading or match.answers.heading) if match is not None else None
        if heading is None:
            return self._heading_phase is not None
        now = (heading[0], self.rig.flight.phase(heading[0]))
        return now != self._heading_phase

    # -- snapshot ----------------------------------------------------------------------------

    def publish(self, t_ns: int) -> None:
        period = self._flying_period_ns if self.rig.flight.any_flying() else self._period_ns
        self._next_ns = t_ns + period
        self._seq += 1
        self._server.publish(self.snapshot(t_ns))

    def tally(self) -> dict[str, int]:
        """The session's tally (from earlier records on), and the game in play once decided.

        base_tally: games counted elsewhere (a figure's made-up history), added on top.
        """
        session = self.rig.session
        tally = {key: self.base_tally[key] + int(session.tally.get(key, 0)) for key in TALLY_KEYS}
        match = session.match
        if match is not None and match.result_ns is not None and match.outcome in OUTCOMES:
            tally[match.outcome] += 1
            tally["games"] += 1
        return tally

    def _path(self, flight: FlightView, d: int) -> tuple[tuple[float, float], ...]:
        plan = flight.plans[d]
        if plan is None:
            self._paths.pop(d, None)
            return ()
        cached = self._paths.get(d)
        if cached is not None and cached[0] == id(plan):
            return cached[1]
        samples = plan.samples_m
        step = max(1, math.ceil(len(samples) / PATH_POINTS_MAX))
        points = [(float(p[0]), float(p[1])) for p in samples[::step]]
        last = samples[-1]
        points.append((float(last[0]), float(last[1])))
        path = tuple(points)
        self._paths[d] = (id(plan), path)
        return path

    def snapshot(self, t_ns: int) -> DisplaySnapshot:
        rig = self.rig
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
            age_ms = (t_ns - int(flight.est.last_fix_ns[d])) / 1e6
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
                    path_m=self._path(flight, d),
                )
            )
        camera = CameraStatus()
        board: tuple[int, ...] = (0,) * 9
        heading_cell = heading_drone = heading_state = None
        turn, phase, first_mover, strategy = "none", Phase.ATTRACT.value, "", ""
        game, outcome, line = 0, None, None
        fix_cells: tuple[int, ...] = ()
        self._heading_phase = None
        if match is not None:
            board = match.board
            turn, phase = match.turn, match.phase.value
            first_mover, strategy = match.first_mover, match.strategy_name
            game = match.game
            if match.result_ns is not None or match.phase in _DECIDED_PHASES or match.finished:
                outcome = match.outcome
                line = winning_line(match.code)
            heading = match.heading or match.answers.heading  # (announced while the move is confirmed)
            if heading is not None and match is session.match:
                heading_drone, heading_cell = heading[0] + 1, heading[1]
                heading_phase = flight.phase(heading[0])
                self._heading_phase = (heading[0], heading_phase)
                heading_state = _HEADING_STATES.get(heading_phase, "flying")
            if match.last_reading is not None:
                read = reading_cells(match.last_reading)
                cells = tuple(_CELL_WORDS[v] for v in read)
                age_ms = math.inf if match.last_frame_ns is None else (t_ns - match.last_frame_ns) / 1e6
                camera = CameraStatus(
                    cells=cells, hand_over_board=bool(match.last_reading.hand_over_board), frame_age_ms=age_ms
                )
                if match.phase == Phase.PAUSED:
                    fix_cells = tuple(
                        i + 1 for i, (r, v) in enumerate(zip(read, board, strict=True)) if r != v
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
            tally=self.tally(),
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
            game=game,
            outcome=outcome,
            winning_line=line,
            heading_state=heading_state,
            cue_drone=cue.drone if cue else None,
            cue_cell=cue.cell if cue else None,
            move_scores=self._scores,
            move_reason=self._reason,
            fix_cells=fix_cells,
            arena=self._arena,
        )
