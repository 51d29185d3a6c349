"""Keeping an unattended kiosk going through faults: safe behaviours that sit beside the match.

- `OperatorLog`: the operator channel, a bounded list of messages (the kiosk prints them).
- `ResilientRecords`: a RecordsPort wrapper that never lets a failed write (a full disk, a
  vanished share) stop play: unwritten records wait in a bounded buffer, in order, the operator is
  told once per outage, and the buffer is retried at every later append and at close.
- `HandGuard`: a loop stage that watches the board for a hand while drones fly to or from it (the
  match reads the camera only while it waits on the board). A hand holds take-offs and makes a
  descending drone climb back to transit altitude (`FlightPort.set_takeoff_hold`), until the board
  has been seen hand-free twice.
- `TakeoffWatchdog`: a loop stage that aborts a take-off the motion capture does not see happen
  (motors that do not spin up): the drone is set down on its pad and the operator is told.
- `CameraWatchdog`: tells the operator when the board is watched but no readable frame came for a
  while, and again when frames are back.

All stages do bounded work and never raise (the loop would turn an exception into a fault state).
"""

from __future__ import annotations

import contextlib
import errno
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

from swarmplay_rt.crashpoints import crash_point
from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.match.config import MatchCounters
from swarmplay_rt.match.flight_port import DronePhase, FlightPort
from swarmplay_rt.match.frames import FramePoller
from swarmplay_rt.match.match import Match, Phase
from swarmplay_rt.match.records import format_record
from swarmplay_rt.ports import BoardReaderPort, CameraPort, CuePort
from swarmplay_rt.rt.loop import Stage, Tick
from swarmplay_rt.units import NS_PER_S

if TYPE_CHECKING:
    from swarmplay_rt.match.session import Session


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


class ResilientRecords:
    """RecordsPort: records are appended in order; a write that raises OSError keeps the record
    (and every later one) in a bounded buffer until a retry succeeds. The inner port must leave no
    partial bytes behind when it raises (`JsonlRecords` does), so a retry never duplicates a line.

    recorded: game ids already in the records (read back at start-up): a record for one of them is
    never written again (a game recovered from its journal after a crash that came just after the
    record was durable). `on_durable` callbacks see each record once it is written (the journal
    of its game may go then). `spill` sees, at close, the line of every record still unwritten
    (the kiosk prints them on standard error, which the service manager's journal keeps).

    capacity: records kept while the disk refuses them (a day of games at one a minute is about
    1500; beyond the capacity the oldest waiting record is dropped and counted in `dropped`).
    """

    def __init__(
        self,
        inner: Any,
        *,
        capacity: int = 4096,
        operator: OperatorLog | None = None,
        now_ns: Callable[[], int] | None = None,
        recorded: Iterable[int] = (),
        spill: Callable[[str], None] | None = None,
    ) -> None:
        self.inner = inner
        self.pending: deque[Mapping[str, Any]] = deque()
        self.capacity = int(capacity)
        self.operator = operator
        self._now_ns = now_ns or (lambda: 0)
        self.recorded: set[int] = set(recorded)
        self.on_durable: list[Callable[[Mapping[str, Any]], None]] = []
        self._spill = spill
        self.written = 0
        self.failures = 0
        self.dropped = 0
        self.duplicates_refused = 0
        self.outages = 0
        self.last_error: str | None = None
        self._failing = False

    def append(self, record: Mapping[str, Any]) -> None:
        format_record(record)  # a record that cannot be written at all is a bug: raise now
        game = _game_of(record)
        if game is not None and (game in self.recorded or self.is_pending(game)):
            self.duplicates_refused += 1
            self._tell(f"game {game} is already in the records: not written twice")
            return
        if len(self.pending) >= self.capacity:
            self.pending.popleft()
            self.dropped += 1
            self._tell(
                f"records buffer full: the oldest unwritten record was dropped ({self.dropped})",
                EventKind.RECORD_DROPPED,
            )
        self.pending.append(dict(record))
        self.retry()

    def is_pending(self, game: int) -> bool:
        """The record of `game` waits in memory (not yet durable)."""
        return any(_game_of(r) == game for r in self.pending)

    def pending_record(self, game: int) -> Mapping[str, Any] | None:
        return next((r for r in self.pending if _game_of(r) == game), None)

    def retry(self) -> bool:
        """Write what waits, oldest first. True when nothing waits any more."""
        while self.pending:
            record = self.pending[0]
            try:
                self.inner.append(record)
            except OSError as exc:
                self.failures += 1
                self.last_error = _oserror_text(exc)
                if not self._failing:
                    self._failing = True
                    self.outages += 1
                    self._tell(
                        f"records cannot be written ({self.last_error}); "
                        f"keeping them in memory and retrying at each game",
                        EventKind.RECORDS_FAILING,
                    )
                return False
            self.pending.popleft()
            self.written += 1
            game = _game_of(record)
            if game is not None:
                self.recorded.add(game)
            for callback in self.on_durable:
                with contextlib.suppress(Exception):  # tidying up never stops play
                    callback(record)
        if self._failing:
            self._failing = False
            self._tell(
                f"records are written again; nothing was lost ({self.written} written)",
                EventKind.RECORDS_WRITTEN_AGAIN,
            )
        return True

    def close(self) -> None:
        self.retry()
        if self.pending:
            games = ", ".join(str(_game_of(r)) for r in self.pending)
            self._tell(
                f"{len(self.pending)} record(s) could not be written before closing (games {games}): "
                "their journals stay beside the records and are recorded at the next start"
            )
            if self._spill is not None:
                for record in self.pending:
                    with contextlib.suppress(Exception):
                        self._spill(format_record(record))
        try:
            self.inner.close()
        except OSError as exc:
            self._tell(f"closing the records file failed ({_oserror_text(exc)})")

    def _tell(self, text: str, kind: EventKind | None = None) -> None:
        if self.operator is not None:
            self.operator.tell(self._now_ns(), text, kind)


def _game_of(record: Mapping[str, Any]) -> int | None:
    game = record.get("game")
    return game if isinstance(game, int) and not isinstance(game, bool) else None


def _oserror_text(exc: OSError) -> str:
    if exc.errno is not None and exc.errno in errno.errorcode:
        return f"{errno.errorcode[exc.errno]}: {exc.strerror or exc}"
    return str(exc)


# ---------------------------------------------------------------------------------------------
# Stages


# Flight phases during which a hand over the board matters (to or from the board, or about to go).
WATCHED_FLIGHT = (
    DronePhase.WAITING,
    DronePhase.TAKING_OFF,
    DronePhase.TRANSIT,
    DronePhase.DESCENDING,
    DronePhase.HOLDING,
    DronePhase.RETURNING,
)


class HandGuard:
    """Watch for a hand over the board while drones fly to or from it (see the module docstring)."""

    def __init__(
        self,
        *,
        camera: CameraPort,
        reader: BoardReaderPort,
        flight: FlightPort,
        session: Session,
        operator: OperatorLog | None = None,
        interval_ns: int = 250_000_000,
        clear_frames: int = 2,
    ) -> None:
        self._flight = flight
        self._session = session
        self._operator = operator
        self.interval_ns = int(interval_ns)
        self.clear_frames = int(clear_frames)
        self.holding = False
        self.holds = 0
        self.counters = MatchCounters()  # the guard's own frames, apart from the match's
        self._frames = FramePoller(camera, reader, self.interval_ns, self.counters)
        self._clear = 0

    @property
    def frames_read(self) -> int:
        return self.counters.frames_read

    def _active(self) -> bool:
        """On whenever a drone flies, in every phase of the match and between games (drones
        brought home at a restart fly in the attract phase, before any game)."""
        flight = self._flight
        return any(flight.phase(d) in WATCHED_FLIGHT for d in range(flight.n))

    def stage(self, tick: Tick) -> None:
        t_ns = tick.start_ns
        if not self._active():
            self._frames.cancel()
            if self.holding:
                self._release(t_ns)
            return
        reading = self._frames.poll(t_ns)
        if reading is None:
            return
        if reading.hand_over_board:
            self._clear = 0
            if not self.holding:
                self.holding = True
                self.holds += 1
                self._flight.set_takeoff_hold(True)
                self._tell(
                    t_ns, "a hand is over the board: the drones hold until it has gone", EventKind.HAND_HOLD
                )
        elif self.holding:
            self._clear += 1
            if self._clear >= self.clear_frames:
                self._release(t_ns)

    def _release(self, t_ns: int) -> None:
        self.holding = False
        self._clear = 0
        match = self._session.match
        if match is None or not match.hand_over_board:
            self._flight.set_takeoff_hold(False)
        self._tell(t_ns, "the board is clear of hands: the drones carry on", EventKind.HAND_CLEAR)

    def _tell(self, t_ns: int, text: str, kind: EventKind | None = None) -> None:
        if self._operator is not None:
            self._operator.tell(t_ns, text, kind)


class TakeoffWatchdog:
    """Abort a take-off that the motion capture does not see: after `timeout_ns` in the take-off
    phase the drone must have risen `min_rise_m` above its resting height, else it is set down
    where it is (on its pad) and the operator is told. `aborted` lists (t_ns, drone)."""

    def __init__(
        self,
        flight: FlightPort,
        *,
        operator: OperatorLog | None = None,
        timeout_ns: int = 1_000_000_000,
        min_rise_m: float = 0.05,
    ) -> None:
        self._flight = flight
        self._operator = operator
        self.timeout_ns = int(timeout_ns)
        self.min_rise_m = float(min_rise_m)
        self.aborted: list[tuple[int, int]] = []
        self._done_for: dict[int, int] = {}

    def stage(self, tick: Tick) -> None:
        flight = self._flight
        t_ns = tick.start_ns
        for d in range(flight.n):
            if flight.phase(d) is not DronePhase.TAKING_OFF:
                continue
            started = int(flight.takeoff_ns[d])
            if t_ns - started < self.timeout_ns or self._done_for.get(d) == started:
                continue
            rise = float(flight.estimate(d)[2] - flight.rest_z_pad[d])
            if rise >= self.min_rise_m:
                continue
            self._done_for[d] = started
            self.aborted.append((t_ns, d))
            flight.land_in_place(d)
            if self._operator is not None:
                self._operator.tell(
                    t_ns,
                    f"drone {d + 1} did not take off (rose {rise * 100:.0f} cm): take-off aborted",
                    EventKind.TAKEOFF_ABORTED,
                    d,
                )


class CameraWatchdog:
    """Tell the operator when the board is watched but no readable frame came for `after_ns`."""

    def __init__(self, session: Session, operator: OperatorLog, *, after_ns: int = 2 * NS_PER_S) -> None:
        self._session = session
        self._operator = operator
        self.after_ns = int(after_ns)
        self.alarms = 0
        self._frames = -1
        self._since_ns: int | None = None
        self._alarm = False

    def stage(self, tick: Tick) -> None:
        t_ns = tick.start_ns
        match = self._session.match
        watching = match is not None and match.phase in (
            Phase.ATTRACT,
            Phase.HUMAN_TURN,
            Phase.PAUSED,
            Phase.GAME_OVER,
            Phase.CLEARING,
        )
        if not watching:
            self._since_ns = None
            return
        assert match is not None  # watching
        reading = match.last_reading
        readable = reading is not None and reading.problem is None
        frames = match.counters.frames_read if readable else -1
        if frames != self._frames and readable:
            self._frames = frames
            self._since_ns = t_ns
            if self._alarm:
                self._alarm = False
                self._operator.tell(t_ns, "the camera delivers readable frames again", EventKind.CAMERA_BACK)
            return
        if self._since_ns is None:
            self._since_ns = t_ns
        if not self._alarm and t_ns - self._since_ns > self.after_ns:
            self._alarm = True
            self.alarms += 1
            self._operator.tell(
                t_ns,
                f"no readable camera frame for {self.after_ns / NS_PER_S:.0f} s: the game waits",
                EventKind.CAMERA_SILENT,
            )


class KioskGuards:
    """The guard stages of a kiosk as one loop stage, bound to the rig once it is built.

    guards = KioskGuards(operator)
    rig = build_sim_world(...)
    guards.bind(rig, reader)
    rig.add_stage(*guards.stage_entry())
    """

    def __init__(self, operator: OperatorLog) -> None:
        self.operator = operator
        self.items: list[HandGuard | TakeoffWatchdog | CameraWatchdog | StartupRecovery] = []

    def stage_entry(self) -> Stage:
        return ("guards", self._stage)

    def bind(self, rig: Any, reader: BoardReaderPort) -> None:
        """rig: the app layer's Rig (camera, flight, session, cues; its `guards` list is filled)."""
        self.items = [
            HandGuard(
                camera=rig.camera,
                reader=reader,
                flight=rig.flight,
                session=rig.session,
                operator=self.operator,
            ),
            TakeoffWatchdog(rig.flight, operator=self.operator),
            CameraWatchdog(rig.session, self.operator),
            StartupRecovery(rig.flight, rig.session, rig.cues, self.operator),
        ]
        rig.guards = self.items

    def _stage(self, tick: Tick) -> None:
        for item in self.items:
            item.stage(tick)


class StartupRecovery:
    """After a crash or a power cut the kiosk may start with drones resting on cells or away from
    their pads (found by the motion capture) and O cards left on the board. Before the first game
    this stage sends every such drone home (retried each second while none flies), then asks for a
    clear board; the first game starts once the drones are home and the board reads empty (the
    match's own attract phase waits for exactly that)."""

    def __init__(
        self,
        flight: FlightPort,
        session: Session,
        cues: CuePort,
        operator: OperatorLog | None = None,
        *,
        settle_ns: int = 300_000_000,
        retry_ns: int = NS_PER_S,
        cue_every_ns: int = 20 * NS_PER_S,
    ) -> None:
        self._flight = flight
        self._session = session
        self._cues = cues
        self._operator = operator
        self.settle_ns = int(settle_ns)
        self.retry_ns = int(retry_ns)
        self.cue_every_ns = int(cue_every_ns)
        self.done = False
        self.found: list[int] = []  # 0-based drones found away from their pads (the latest time)
        self.sent_home = 0
        self.clear_cues = 0
        self._t0: int | None = None
        self._next_try_ns = 0
        self._next_cue_ns = 0
        self.stuck_after_ns = 30 * NS_PER_S
        self._stuck_told = False
        self.recoveries = 0  # games that began with drones away from their pads
        self._match: Match | None = None
        self._looked = False
        self._rearmed_ns = 0

    def stage(self, tick: Tick) -> None:
        t_ns = tick.start_ns
        match = self._session.match
        if match is not self._match:
            # A new game (the first, or the one after a game that went out of service): look again.
            self._match = match
            self.done = match is None
            self._looked = False
            self._stuck_told = False
            self._rearmed_ns = t_ns
        if self.done:
            return
        if self._t0 is None:
            self._t0 = t_ns
        if t_ns - self._t0 < self.settle_ns:
            return  # the first mocap fixes place every drone
        if match is None or match.phase not in (Phase.ATTRACT, Phase.PAUSED):
            self.done = True  # the game has begun: the match is in charge
            return
        flight = self._flight
        away = [d for d in range(flight.n) if flight.phase(d) is not DronePhase.ON_PAD]
        if not self._looked and away:
            self._looked = True
            self.found = list(away)
            self.recoveries += 1
            for d in away:
                cell = flight.cell_of[d]
                where = f"on cell {cell}" if cell is not None else "away from its pad"
                self._tell(t_ns, f"drone {d + 1} was found {where} before the game: bringing it home")
        if away:
            if not flight.any_flying() and t_ns >= self._next_try_ns:
                self.sent_home += int(flight.return_all_to_pads())
                self._next_try_ns = t_ns + self.retry_ns
            if not self._stuck_told and t_ns - self._rearmed_ns > self.stuck_after_ns:
                self._stuck_told = True
                where = ", ".join(str(d + 1) for d in away)
                self._tell(
                    t_ns, f"drone(s) {where} cannot fly home from where they are: put them on their pads"
                )
                for d in away:
                    self._event(t_ns, EventKind.CANNOT_FLY_HOME, d)
            return
        reading = match.last_reading
        if reading is None:
            return
        cards = [i + 1 for i, v in enumerate(reading.as_values()) if v == -1]
        if cards and t_ns >= self._next_cue_ns:
            from swarmplay_rt.match.cues import cue_text
            from swarmplay_rt.ports import Cue

            self.clear_cues += 1
            self._next_cue_ns = t_ns + self.cue_every_ns
            self._cues.cue(Cue(t_ns=t_ns, kind="clear_board", text=cue_text("clear_board")))
        elif not cards and not reading.hand_over_board:
            self.done = True
            if self.found or self.clear_cues:
                self._tell(t_ns, "recovery done: drones home, board clear")

    def _tell(self, t_ns: int, text: str) -> None:
        if self._operator is not None:
            self._operator.tell(t_ns, text)

    def _event(self, t_ns: int, kind: EventKind, drone: int) -> None:
        if self._operator is not None:
            self._operator.events.append(Event(int(t_ns), int(drone), kind, f"drone {drone + 1}"))


class GameJournal:
    """The game in play, kept beside the records so that a crash or a power cut loses no game.

    Files beside the records file `R`:
    - `R.game`: the game in play. At every turn boundary (its start, each move) its record so far
      replaces the file atomically: written to `R.game.tmp`, fsync'd, renamed over `R.game`, the
      directory fsync'd. It goes only once the game's record is durable in `R`.
    - `R.game.<id>`: the journal of a finished game whose record could not be written yet (a full
      disk), set aside (a rename, which needs no free space) so the next game's journal does not
      replace it. It goes once that record is durable.

    - `R.game-id.<id>`: an empty file whose name is the id of the latest game begun (see `_mark`).

    Each journal holds `{"journal": 1, "final": bool, "record": {...}}` ("final": the game's finished
    record). At start-up `recover` reconciles them with the records, idempotently: a game already
    in the records loses its journal and nothing is written; a final record is appended as it is;
    any other game is appended with `"outcome": "interrupted"` and a `restart` fault. So a kill at
    any point records every finished game exactly once and an interrupted game once.
    """

    EVENTS = ("start", "human_move", "drone_move", "paused", "game_over")

    def __init__(
        self, path: str | Any, records: ResilientRecords, operator: OperatorLog | None = None
    ) -> None:
        from pathlib import Path

        self.path = Path(path)
        self.records = records
        self.operator = operator
        self.writes = 0
        self.errors = 0
        self._current: int | None = None  # the game whose journal is `path`
        self._failing = False
        records.on_durable.append(self._durable)

    # -- during play -------------------------------------------------------------------------

    def on_event(self, name: str, session: Session, match: Match | None) -> None:
        if match is None:
            return
        if name == "game_recorded":
            if self.records.is_pending(match.game):
                self._park(match.game, self.records.pending_record(match.game))
            elif self._current == match.game:
                self._remove(self.path)
                self._current = None
        elif name in self.EVENTS:
            if name == "start":
                self._mark(match.game)
            record = dict(session.config.record_extra)
            record.update(match.record())
            if self._write(record, final=False):
                self._current = match.game

    def _mark(self, game: int) -> None:
        """Keep the id of the latest game begun in a file name (`R.game-id.<id>`, empty), renamed
        forward at each game: a rename needs no free space, so even on a full disk a restart never
        gives a game begun before the crash's id to a new game."""
        import os

        marks = self._marks()
        target = self.path.with_name(f"{self.path.name}-id.{game}")
        try:
            if marks:
                os.replace(marks[-1][1], target)
                for _, old in marks[:-1]:
                    self._remove(old)
            else:
                os.close(os.open(target, os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC, 0o644))
            _fsync_dir(self.path.parent)
        except OSError:
            self.errors += 1

    def _marks(self) -> list[tuple[int, Any]]:
        prefix = f"{self.path.name}-id."
        found = []
        for path in self.path.parent.glob(f"{prefix}*"):
            suffix = path.name[len(prefix) :]
            if suffix.isdigit():
                found.append((int(suffix), path))
        return sorted(found)

    def last_begun(self) -> int:
        """The id of the latest game begun by an earlier run (0 when none is known)."""
        marks = self._marks()
        return marks[-1][0] if marks else 0

    def _durable(self, record: Mapping[str, Any]) -> None:
        game = _game_of(record)
        if game is None:
            return
        self._remove(self._parked(game))
        if self._current == game:
            self._remove(self.path)
            self._current = None

    def _parked(self, game: int) -> Any:
        return self.path.with_name(f"{self.path.name}.{game}")

    def _park(self, game: int, final: Mapping[str, Any] | None) -> None:
        """Set the journal of an unwritten finished game aside (with its final record if the disk
        takes it; else the last state written stays, recovered as interrupted)."""
        if final is not None:
            self._write(final, final=True)
        import os

        try:
            if self._current == game or final is not None:
                os.replace(self.path, self._parked(game))
                _fsync_dir(self.path.parent)
        except FileNotFoundError:
            pass  # the disk was full before this game's first journal: the game is in memory only
        except OSError:
            self.errors += 1
        crash_point("journal.parked")
        self._current = None

    def _write(self, record: Mapping[str, Any], *, final: bool) -> bool:
        import os

        line = format_record({"journal": 1, "final": final, "record": record}) + "\n"
        data = line.encode("utf-8")
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o644)
            try:
                if os.write(fd, data) != len(data):
                    raise OSError(errno.ENOSPC, "short write")
                os.fsync(fd)
            finally:
                os.close(fd)
            crash_point("journal.tmp_written")
            os.replace(tmp, self.path)
            crash_point("journal.renamed")
            _fsync_dir(self.path.parent)
        except OSError as exc:
            self.errors += 1
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            if not self._failing:
                self._failing = True
                self._tell(f"the game journal cannot be written ({_oserror_text(exc)})")
            return False
        if self._failing:
            self._failing = False
            self._tell("the game journal is written again")
        self.writes += 1
        return True

    def _remove(self, path: Any) -> None:
        try:
            path.unlink()
        except FileNotFoundError:
            return
        except OSError:
            self.errors += 1
            return
        crash_point("journal.removed")

    def _tell(self, text: str) -> None:
        if self.operator is not None:
            self.operator.tell(0, text)

    # -- at start-up -------------------------------------------------------------------------

    def recover(self, recorded: Iterable[int]) -> list[dict[str, Any]]:
        """Reconcile the journals left behind with the records (see the class docstring); returns
        the records appended (or waiting to be) for games cut off by a crash, oldest first."""
        import os

        recorded = set(recorded)
        with contextlib.suppress(OSError):
            os.unlink(self.path.with_name(self.path.name + ".tmp"))  # never a journal
        current = self._read(self.path)
        if current is not None:
            game = _game_of(current[1])
            if game is None:
                self._set_aside(self.path, "it names no game")
            else:
                try:
                    os.replace(self.path, self._parked(game))
                except OSError:
                    self.errors += 1
        found: list[tuple[int, Any]] = []
        for path in self.path.parent.glob(f"{self.path.name}.*"):
            suffix = path.name[len(self.path.name) + 1 :]
            if suffix.isdigit():
                found.append((int(suffix), path))
        appended: list[dict[str, Any]] = []
        for game, path in sorted(found):
            read = self._read(path)
            if read is None:
                continue
            final, record = read
            if _game_of(record) != game:
                self._set_aside(path, f"it holds game {_game_of(record)}, not {game}")
                continue
            if game in recorded or game in self.records.recorded:
                self._remove(path)  # recorded before the crash removed the journal
                self._tell(f"game {game} was already recorded: its journal was removed")
                continue
            record = dict(record)
            if not final:
                record["outcome"] = "interrupted"
                faults = list(record.get("faults") or [])
                faults.append(
                    {
                        "kind": "restart",
                        "detail": "the kiosk stopped without finishing this game",
                        "t_s": None,
                    }
                )
                record["faults"] = faults
            self.records.append(record)
            appended.append(record)
            how = "recorded from its journal" if final else "recorded as interrupted"
            self._tell(f"game {game} was cut off by a crash: {how}")
        return appended

    def _read(self, path: Any) -> tuple[bool, dict[str, Any]] | None:
        from swarmplay_rt import bounded
        from swarmplay_rt.errors import InputError

        if not path.exists():
            return None
        try:
            value = bounded.loads_json(
                bounded.read_bytes(path, 4 * bounded.MIB, "game journal"), where="the journal"
            )
        except InputError as exc:
            self._set_aside(path, str(exc))
            return None
        if isinstance(value, dict) and value.get("journal") == 1 and isinstance(value.get("record"), dict):
            return bool(value.get("final")), value["record"]
        if isinstance(value, dict) and "game" in value:
            return False, value  # a journal of the earlier format: the bare record so far
        self._set_aside(path, "it is not a game journal")
        return None

    def _set_aside(self, path: Any, why: str) -> None:
        """A journal that cannot be read is kept (renamed .bad) for a person to look at, never deleted."""
        import os

        target = path.with_name(path.name + ".bad")
        try:
            os.replace(path, target)
        except OSError:
            self.errors += 1
            target = path
        self._tell(f"the game journal {path.name} cannot be used ({why}): kept as {target.name}")


def _fsync_dir(directory: Any) -> None:
    """Make a rename in `directory` durable (POSIX: fsync the directory)."""
    import os

    fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
