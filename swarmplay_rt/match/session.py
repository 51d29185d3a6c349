"""Game after game: the kiosk session around the match.

The session is one loop stage (`tick`). It starts a match, steps it, and when a game ends it writes
the game record (one JSON line, flushed), updates the tally, collects the young garbage (a turn
boundary, nothing flies) and starts the next game, until `max_games` or a stop request.

Shutdown: `request_stop()` only sets a flag (it is what a signal handler calls). On the next tick
the match in play lands every flying drone where it is; once none is airborne the interrupted game
is recorded and `done` becomes True, which is what the loop's `should_stop` looks at.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.match.flight_port import FlightPort
from swarmplay_rt.match.match import (
    Match,
    MatchConfig,
    StrategyLike,
    StrategySchedule,
    first_mover_for,
)
from swarmplay_rt.ports import (
    BoardReaderPort,
    BoardReadsPort,
    CameraPort,
    CuePort,
    DebouncerPort,
    RecordsPort,
)
from swarmplay_rt.rt.gc_policy import collect_at_turn_boundary

OUTCOME_KEYS = ("drones", "human", "draw")
_log = logging.getLogger("swarmplay.session")


@dataclass(frozen=True, slots=True)
class SessionConfig:
    first_mover: str = "alternate"  # alternate (drones first in game 1), human, drones
    strategy: str = "rl"  # a strategy name, "alternate" (rl, rl, ib, ib, ...) or a comma list
    max_games: int | None = None
    match: MatchConfig = field(default_factory=MatchConfig)
    collect_garbage: bool = False  # young-generation collection after each game
    # After a stop, keep streaming (motors-off) setpoints this long once nothing flies, so every
    # motor has spun down and the thrust lock is re-armed before the process exits.
    stop_drain_ns: int = 500_000_000
    record_extra: Mapping[str, Any] = field(default_factory=dict)  # copied into every record
    # An unattended kiosk starts a fresh game after a game that went out of service (its drones
    # landed; the next game's attract phase waits until they are home), up to this many such games
    # in a row; 0 ends the session at the first one.
    resume_after_out_of_service: int = 0

    def __post_init__(self) -> None:
        first_mover_for(self.first_mover, 0)  # raises on a bad name


class Session:
    """Plays games one after the other inside the loop."""

    def __init__(
        self,
        *,
        config: SessionConfig,
        strategy_factory: Callable[[str], StrategyLike],
        camera: CameraPort,
        reader: BoardReaderPort,
        debouncer_factory: Callable[[], DebouncerPort],
        flight: FlightPort,
        cues: CuePort,
        records: RecordsPort,
        on_event: Callable[[str, Session, Match], None] | None = None,
        now_ns: Callable[[], int] | None = None,
        record_stamp: Callable[[], Mapping[str, Any]] | None = None,
        reads: BoardReadsPort | None = None,
    ) -> None:
        self.config = config
        self._schedule = StrategySchedule.parse(config.strategy)
        self._strategy_factory = strategy_factory
        self._strategies: dict[str, StrategyLike] = {}
        self._camera = camera
        self._reader = reader
        self._reads = reads  # where the games' frames are read (None: on the tick, by `reader`)
        self._debouncer_factory = debouncer_factory
        self.flight = flight
        self._cues = cues
        self._records = records
        self._on_event = on_event
        self._now_ns = now_ns
        self._record_stamp = record_stamp  # e.g. the wall-clock date on the real rig (never in simulation)

        self.match: Match | None = None
        # Typed events of the matches and the session, newest kept (faults and tools judge these).
        self.events: deque[Event] = deque(maxlen=512)
        self.first_game = 1  # the id of this session's first game (see `continue_from`)
        self.games_started = 0
        self.games_finished = 0
        self.tally = {"drones": 0, "human": 0, "draw": 0, "games": 0}
        self.counters_per_game: list[dict[str, int]] = []
        self.out_of_service = False
        self.out_of_service_games = 0
        self._out_of_service_in_row = 0
        self.records_failed = 0
        self.done = False
        self._stop_requested = False
        self._camera_not_before_ns = 0
        self._settling = False
        self._drain_until_ns: int | None = None

    # -- control -----------------------------------------------------------------------------

    def request_stop(self) -> None:
        """Ask for an orderly stop. Safe to call from a signal handler: it only sets a flag."""
        self._stop_requested = True

    @property
    def stop_requested(self) -> bool:
        return self._stop_requested

    def continue_from(self, next_game: int, tally: Mapping[str, int]) -> None:
        """Carry on from the records of earlier sessions (a kiosk restarted): game ids go on from
        `next_game`, so they stay unique in the records, and the tally starts at `tally`. The
        strategy schedule follows the game id, so it goes on where it was too (a study's
        participant plays with the group of their number); the first mover's alternation starts
        again with the session. Called before the first game."""
        if self.games_started:
            raise RuntimeError("continue_from must be called before the first game")
        self.first_game = max(1, int(next_game))
        for key in self.tally:
            self.tally[key] = int(tally.get(key, 0))

    def should_stop(self) -> bool:
        return self.done

    def warm_up(self) -> None:
        """Build every scheduled strategy now (policy files, tables), before the loop starts, so the
        first game's first lookup costs what every other one does."""
        for name in dict.fromkeys(self._schedule.names):
            self.strategy(name)

    def strategy(self, name: str) -> StrategyLike:
        """One strategy object per name for the whole session (the adaptive one learns across games)."""
        if name not in self._strategies:
            self._strategies[name] = self._strategy_factory(name)
        return self._strategies[name]

    # -- the stage ---------------------------------------------------------------------------

    def tick(self, tick: Any) -> None:
        self.step(tick.start_ns)

    def step(self, t_ns: int) -> None:
        if self.done:
            return
        if self._settling:
            self._settle(t_ns)
            return
        match = self.match
        if match is None:
            if self._stop_requested or (
                self.config.max_games is not None and self.games_started >= self.config.max_games
            ):
                self.done = True
                return
            match = self._new_match()
        if self._stop_requested:
            match.stop(t_ns)
        match.tick(t_ns)
        if match.finished:
            self._finish(match)

    # -- internals ---------------------------------------------------------------------------

    def _new_match(self) -> Match:
        game = self.first_game + self.games_started
        name = self._schedule.name_for(game - 1)  # counted from the first game ever recorded
        self.match = Match(
            game=game,
            first_mover=first_mover_for(self.config.first_mover, self.games_started),
            strategy_name=name,
            strategy=self.strategy(name),
            camera=self._camera,
            reader=self._reader,
            debouncer=self._debouncer_factory(),
            flight=self.flight,
            cues=self._cues,
            config=self.config.match,
            on_event=self._match_event,
            events=self.events,
            camera_not_before_ns=self._camera_not_before_ns,
            now_ns=self._now_ns,
            reads=self._reads,
        )
        self.games_started += 1
        return self.match

    def _finish(self, match: Match) -> None:
        record = dict(self.config.record_extra)
        record.update(match.record())
        if self._record_stamp is not None:
            record.update(self._record_stamp())
        try:
            self._records.append(record)
        except Exception:  # a full disk must not stop play: the game goes on, the operator is told
            self.records_failed += 1
            _log.exception("could not write the record of game %d", match.game)
        self.games_finished += 1
        if match.outcome in OUTCOME_KEYS:
            self.tally[match.outcome] += 1
            self.tally["games"] += 1
        self.counters_per_game.append(
            {
                "frames_requested": match.counters.frames_requested,
                "frames_read": match.counters.frames_read,
                "frames_while_flying": match.counters.frames_while_flying,
                "lookups": match.counters.lookups,
                "drone_moves": match.counters.drone_moves,
            }
        )
        self.match = None
        self._camera_not_before_ns = match.next_frame_ns
        self.events.append(
            Event(
                int(match.finished_ns or 0),
                -1,
                EventKind.GAME_RECORDED,
                f"game {match.game}: {match.outcome}",
            )
        )
        self._event("game_recorded", match)
        if match.outcome == "out_of_service":
            self.out_of_service_games += 1
            self._out_of_service_in_row += 1
            if self._out_of_service_in_row > self.config.resume_after_out_of_service:
                self.out_of_service = True
                self._settling = True
        elif match.outcome is not None and match.outcome != "interrupted":
            self._out_of_service_in_row = 0
        if match.outcome == "interrupted" or self._stop_requested:
            self._settling = True
        if self.config.collect_garbage:
            collect_at_turn_boundary()

    def _settle(self, t_ns: int) -> None:
        """Before the session ends: wait until nothing flies, then stream motors-off a little longer."""
        if self.flight.any_flying():
            self._drain_until_ns = None
            return
        if self._drain_until_ns is None:
            self._drain_until_ns = t_ns + self.config.stop_drain_ns
        self.done = t_ns >= self._drain_until_ns
        if self.done:
            self.events.append(Event(int(t_ns), -1, EventKind.SESSION_STOPPED, "the session ended"))

    def resume(self) -> None:
        """Play on after an orderly stop, as a kiosk restarted by its service manager does: the next
        game starts (its id the next one). Only once the session is done."""
        if not self.done:
            raise RuntimeError("resume only a session that has stopped")
        self.done = False
        self._stop_requested = False
        self._settling = False
        self._drain_until_ns = None
        self.out_of_service = False

    def _match_event(self, name: str, match: Match) -> None:
        self._event(name, match)

    def _event(self, name: str, match: Match) -> None:
        if self._on_event is not None:
            self._on_event(name, self, match)
