"""Keeping an unattended kiosk going through faults: safe behaviours that sit beside the match.

- `OperatorLog`, `ResilientRecords`, `GameJournal` (the records and the journal on disk, and the
  operator channel): in `match.durable`, re-exported here.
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

from typing import TYPE_CHECKING, Any

from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.match.config import MatchCounters
from swarmplay_rt.match.durable import GameJournal, OperatorLog, ResilientRecords
from swarmplay_rt.match.flight_port import DronePhase, FlightPort
from swarmplay_rt.match.frames import FramePoller
from swarmplay_rt.match.match import Match, Phase
from swarmplay_rt.ports import BoardReaderPort, BoardReadsPort, CameraPort, CuePort
from swarmplay_rt.rt.loop import Stage, Tick
from swarmplay_rt.units import NS_PER_S

if TYPE_CHECKING:
    from swarmplay_rt.match.session import Session

__all__ = [
    "CameraWatchdog",
    "GameJournal",
    "HandGuard",
    "KioskGuards",
    "OperatorLog",
    "ResilientRecords",
    "StartupRecovery",
    "TakeoffWatchdog",
]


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
        reads: BoardReadsPort | None = None,
    ) -> None:
        self._flight = flight
        self._session = session
        self._operator = operator
        self.interval_ns = int(interval_ns)
        self.clear_frames = int(clear_frames)
        self.holding = False
        self.holds = 0
        self.counters = MatchCounters()  # the guard's own frames, apart from the match's
        self._frames = FramePoller(camera, reader, self.interval_ns, self.counters, reads=reads)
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

    def bind(self, rig: Any, reader: BoardReaderPort, *, reads: BoardReadsPort | None = None) -> None:
        """rig: the app layer's Rig (camera, flight, session, cues; its `guards` list is filled).
        reads: where the hand guard's frames are read (None: on the tick, by `reader`)."""
        self.items = [
            HandGuard(
                camera=rig.camera,
                reader=reader,
                reads=reads,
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
