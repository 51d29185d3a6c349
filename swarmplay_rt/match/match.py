"""One game of tic-tac-toe as a state machine stepped once per tick (docs/MATCH.md).

    attract -> human_turn | drone_turn -> ... -> game_over -> returning -> clearing -> done
                      \\-> paused (illegal board) -/            (out_of_service from anywhere)

The match is pure logic: `tick(t_ns)` is one loop stage and returns at once. It touches ports only at
turn boundaries: while it waits on the board it asks the camera for a frame at most every
`camera_interval_ns` and reads it; a frame showing a human move gets its answer looked up and cued
at once (`match.answer`), the confirmed move its take-off command (the flight stage, after the match
in every tick, sends the first setpoint once the warning is over). While a drone flies the match
only asks the flight stack for the drone's phase: no frames, no lookups.

What the match believes of the board comes only from what it commanded (drones) and what the
camera read (human cards), never from the simulation's truth.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any, Protocol

from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.game import board as rules
from swarmplay_rt.match.answer import Answers, Chooser
from swarmplay_rt.match.benched import BenchedDrones
from swarmplay_rt.match.config import (
    FINAL_PHASES,
    PHASE_CODES,
    MatchConfig,
    MatchCounters,
    MatchFault,
    MoveRecord,
    Phase,
)
from swarmplay_rt.match.cues import cue_text, result_text
from swarmplay_rt.match.flight_port import AIRBORNE, DronePhase, FlightPort
from swarmplay_rt.match.frames import FramePoller, reading_cells, reading_is_empty
from swarmplay_rt.match.game_record import game_record
from swarmplay_rt.match.schedule import StrategySchedule, first_mover_for
from swarmplay_rt.ports import (
    BoardReaderPort,
    BoardReading,
    BoardReadsPort,
    CameraPort,
    Cue,
    CuePort,
    DebouncerPort,
    Verdict,
)

__all__ = [
    "FINAL_PHASES",
    "PHASE_CODES",
    "Match",
    "MatchConfig",
    "MatchCounters",
    "MatchFault",
    "MoveRecord",
    "Phase",
    "StrategyLike",
    "StrategySchedule",
    "first_mover_for",
    "is_airborne",
    "phase_name",
    "reading_cells",
    "reading_is_empty",
]

# ---------------------------------------------------------------------------------------------
# What the match needs of its collaborators: the camera, reader and debouncer ports
# (swarmplay_rt.ports), the flight port (match.flight_port) and a strategy.


class StrategyLike(Chooser, Protocol):
    def observe_game(self, outcome: str) -> None: ...


def phase_name(drone_phase: DronePhase) -> str:
    """A flight phase as its lower-case name ("on_pad", "taking_off", "landed", "fault", ...)."""
    return drone_phase.value


LANDED_ON_CELL = (DronePhase.LANDED,)
# Cues that ask a person to put a hand over the board: never given while a drone flies.
REACH_CUES = ("your_turn", "clear_board", "fix_board")
SWAPPABLE = (DronePhase.ON_PAD, DronePhase.DOWN)  # came down short of the cell, able to fly home
FLIGHT_FAULTS = (DronePhase.FAULT, DronePhase.DOWN)


def is_airborne(drone_phase: DronePhase) -> bool:
    return drone_phase in AIRBORNE


# ---------------------------------------------------------------------------------------------


class Match:
    """The state machine of one game. Construct, then call `tick(t_ns)` once per tick until `finished`."""

    def __init__(
        self,
        *,
        game: int,
        first_mover: str,
        strategy_name: str,
        strategy: StrategyLike,
        camera: CameraPort,
        reader: BoardReaderPort,
        debouncer: DebouncerPort,
        flight: FlightPort,
        cues: CuePort,
        config: MatchConfig | None = None,
        on_event: Callable[[str, Match], None] | None = None,
        events: deque[Event] | None = None,
        camera_not_before_ns: int = 0,
        now_ns: Callable[[], int] | None = None,
        reads: BoardReadsPort | None = None,
    ) -> None:
        if first_mover not in rules.FIRST_MOVERS:
            raise ValueError(f"first mover must be 'drones' or 'human', not {first_mover!r}")
        self.game = game
        self.first_mover = first_mover
        self.strategy_name = strategy_name
        self._strategy = strategy
        self._debouncer = debouncer
        self._flight = flight
        self._cues = cues
        self.config = config = config or MatchConfig()
        self._on_event = on_event
        self.events = events  # a bounded ring of typed events, shared across games (the session's)

        self.phase = Phase.ATTRACT
        self.code = 0  # the believed board
        self.moves: list[MoveRecord] = []
        self.faults: list[MatchFault] = []
        self.counters = MatchCounters()
        self.outcome: str | None = None
        self.hand_over_board = False
        self._frames = FramePoller(camera, reader, config.camera_interval_ns, self.counters, reads=reads)
        self._frames.not_before(camera_not_before_ns)  # the rate limit carries over from the last game
        self._frames.faults = self.faults  # a failed read is told there
        self._frames.hand_interval_ns = config.hand_camera_interval_ns  # the hand leaving, seen sooner
        self.last_cue: Cue | None = None
        self.heading: tuple[int, int] | None = None  # (drone 0-based, cell) while a drone moves

        self.started_ns: int | None = None
        self.result_ns: int | None = None
        self.returned_ns: int | None = None
        self.finished_ns: int | None = None
        self.human_turn_started_ns: int | None = None
        self.human_ns = 0
        self.drones_ns = 0

        self._entered_ns = 0
        self._now_ns = now_ns
        self._return_pending = False
        self._streak = 0
        self._paused_reason = ""
        self._resume_phase = Phase.HUMAN_TURN
        self._drone: int | None = None
        self._cell: int | None = None
        self._decided_ns = 0
        self._benched = BenchedDrones(flight, config.home_by_hand_after_ns, events)
        self._held_cue: tuple[str, int | None, int | None, str] | None = None  # see _cue
        self.answers = Answers(
            strategy, self.counters, flight, self._benched, fault=self._fault, cue=self._cue
        )
        self.swaps = 0
        self._dirty_frames = 0
        self._last_clear_cue_ns = 0

    # -- public ------------------------------------------------------------------------------

    @property
    def next_frame_ns(self) -> int:
        """The earliest loop time of the next camera request (the rate limit)."""
        return self._frames.next_ns

    @property
    def last_reading(self) -> BoardReading | None:
        """The reading of the frame last read."""
        return self._frames.last_reading

    @property
    def last_frame_ns(self) -> int | None:
        """Capture time of the frame last read (ns, loop time)."""
        return self._frames.last_frame_ns

    @property
    def finished(self) -> bool:
        return self.phase in FINAL_PHASES

    @property
    def board(self) -> tuple[int, ...]:
        return tuple(int(v) for v in rules.VALUES[self.code])

    @property
    def turn(self) -> str:
        if self.phase in (Phase.HUMAN_TURN, Phase.PAUSED) or (
            self.phase == Phase.ATTRACT and self.first_mover == "human"
        ):
            return "human"
        if self.phase == Phase.DRONE_TURN:
            return "drones"
        return "none"

    def tick(self, t_ns: int) -> None:
        """Advance the game by one tick at loop time t_ns. Bounded work; never blocks."""
        if self.started_ns is None:
            self._start(t_ns)
        self._benched.tick(t_ns)
        if self._held_cue is not None and not self._any_airborne():
            kind, drone, cell, detail = self._held_cue
            self._held_cue = None
            self._cue(t_ns, kind, drone=drone, cell=cell, detail=detail)
        phase = self.phase
        if phase == Phase.DRONE_TURN:
            self._tick_drone_turn(t_ns)
        elif phase in (Phase.ATTRACT, Phase.HUMAN_TURN, Phase.PAUSED):
            self._tick_board_watch(t_ns)
        elif phase == Phase.GAME_OVER:
            self._tick_game_over(t_ns)
        elif phase == Phase.RETURNING:
            self._tick_returning(t_ns)
        elif phase == Phase.CLEARING:
            self._tick_clearing(t_ns)
        elif phase == Phase.STOPPING:
            self._tick_stopping(t_ns)

    def stop(self, t_ns: int) -> None:
        """Shutdown: land every flying drone where it is; the match ends once none is airborne."""
        if self.finished or self.phase == Phase.STOPPING:
            return
        self._fault(t_ns, "interrupted", "stopped by the operator")
        if self.result_ns is None:  # a game already decided keeps its result
            self.outcome = "interrupted"
        self._land_airborne()
        self._enter(Phase.STOPPING, t_ns)

    def out_of_service(self, t_ns: int, reason: str) -> None:
        """A fault the game cannot go on with: land what flies, cue, and end the game."""
        if self.finished:
            return
        self._fault(t_ns, "out_of_service", reason)
        self._land_airborne()
        self.outcome = "out_of_service"
        self._cue(t_ns, "out_of_service", detail=reason)
        self.finished_ns = t_ns
        self._enter(Phase.OUT_OF_SERVICE, t_ns)

    def record(self) -> dict[str, Any]:
        """The game record (times in seconds from the start cue on the loop's clock)."""
        return game_record(self)

    # -- phases ------------------------------------------------------------------------------

    def _start(self, t_ns: int) -> None:
        self.started_ns = t_ns
        self._entered_ns = t_ns
        if self.first_mover == "drones":
            text = "The drones start this game: please wait"
        else:
            text = cue_text("start")
        self._cue_text(t_ns, "start", text)
        self._event("start")

    def _enter(self, phase: Phase, t_ns: int) -> None:
        self.phase = phase
        self._entered_ns = t_ns
        self._streak = 0
        self._event(phase.value)

    def _tick_board_watch(self, t_ns: int) -> None:
        abandon = self.config.abandon_after_ns
        if (
            abandon is not None
            and self.human_turn_started_ns is not None
            and self.phase in (Phase.HUMAN_TURN, Phase.PAUSED)
            and t_ns - self.human_turn_started_ns > abandon
        ):
            self._abandon(t_ns)
            return
        if self.phase == Phase.ATTRACT and self._check_pads_timeout(t_ns):
            return
        reading = self._poll_camera(t_ns)
        if reading is None:
            return
        # Take-offs are held exactly while the latest reading shows a hand over the board.
        self._set_hand(bool(reading.hand_over_board))
        if self.phase == Phase.ATTRACT and self.first_mover == "drones":
            self._attract_drones_first(t_ns, reading)
            return
        result = self._debouncer.update(t_ns, reading, self.board)
        verdict = result.verdict
        if verdict is not Verdict.MOVE and not (verdict is Verdict.WAITING and result.reason):
            shown = result.candidate_cell if self.phase is Phase.HUMAN_TURN else None  # unreadable: kept
            self.answers.announce(t_ns, self.code, shown, late=self._late(t_ns))
        if verdict is Verdict.HAND_OVER_BOARD:
            return
        if verdict is Verdict.MOVE and result.cell is not None:
            if self.phase == Phase.ATTRACT and not self._flight.all_on_pads():
                self._pause(t_ns, "wait until the drones are back on their pads")
                return
            self._human_moved(t_ns, result.cell)
        elif verdict is Verdict.ILLEGAL:
            self._pause(t_ns, result.reason or "the board does not match the game")
        elif verdict is Verdict.CONSISTENT:
            if self.phase == Phase.PAUSED:
                self._resume(t_ns)
            elif self.phase == Phase.ATTRACT:
                self._begin_human_turn(t_ns)

    def _check_pads_timeout(self, t_ns: int) -> bool:
        if t_ns - self._entered_ns > self.config.return_timeout_ns and not self._flight.all_on_pads():
            self.out_of_service(t_ns, "the drones are not on their pads")
            return True
        return False

    def _attract_drones_first(self, t_ns: int, reading: BoardReading) -> None:
        if reading_is_empty(reading) and self._flight.all_on_pads():
            self._streak += 1
            self._dirty_frames = 0
            if self._streak >= self.config.clear_frames:
                self._begin_drone_turn(t_ns)
            return
        self._streak = 0
        if reading.hand_over_board:
            return
        cards = [i + 1 for i, v in enumerate(reading_cells(reading)) if v == -1]
        self._dirty_frames += 1
        if cards and self._dirty_frames == self.config.clear_frames:
            where = ", ".join(str(c) for c in cards)
            self._fault(t_ns, "illegal_board", f"O card on cell {where} before the drones' first move")
            self._cue(t_ns, "fix_board", detail=f"the drones start this game; take the card off cell {where}")

    def _begin_human_turn(self, t_ns: int) -> None:
        self._enter(Phase.HUMAN_TURN, t_ns)
        self.human_turn_started_ns = t_ns
        self._cue(t_ns, "your_turn")

    def _human_moved(self, t_ns: int, cell: int) -> None:
        if cell not in rules.legal_cells(self.code):
            self._pause(t_ns, f"cell {cell} is taken: please move that card to a free cell")
            return
        self.code = rules.play(self.code, cell, rules.HUMAN)
        self.moves.append(MoveRecord("human", cell, t_ns))
        if self.human_turn_started_ns is not None:
            self.human_ns += t_ns - self.human_turn_started_ns
        self.human_turn_started_ns = None
        self._event("human_move")
        if not self._maybe_game_over(t_ns):
            self._begin_drone_turn(t_ns)

    def _begin_drone_turn(self, t_ns: int) -> None:
        """The answer (announced already, or one lookup now), the drone, its cue and take-off command
        when a drone is ready (otherwise retried every tick for `assign_timeout_ns`)."""
        cell = self.answers.for_confirmed(t_ns, self.code, self.moves)
        self._drone, self._cell, self._decided_ns = None, cell, t_ns
        self._enter(Phase.DRONE_TURN, t_ns)
        self._try_assign(t_ns)

    def _late(self, t_ns: int) -> bool:
        return self._now_ns is not None and self._now_ns() - t_ns > self.config.late_work_ns

    def _try_assign(self, t_ns: int) -> None:
        if self._late(t_ns):
            return  # the next tick commands it, on time
        cell = self._cell
        assert cell is not None
        drone = self.answers.pick(cell)
        if drone is not None:
            warned_ns = self.answers.warned_ns(t_ns, drone, cell)  # announced while the move was confirmed
            if warned_ns is None:
                warned_ns = t_ns
                self._cue(t_ns, "drone_coming", drone=drone + 1, cell=cell)
            if self._flight.fly_to_cell(drone, cell, warned_ns=warned_ns):
                self._drone = drone
                self.heading = (drone, cell)
                return
            refused = f"drone {drone + 1} could not start for cell {cell}"
            if not self.faults or self.faults[-1].detail != refused:  # retried every tick: told once
                self._fault(t_ns, "flight", refused)
        if t_ns - self._decided_ns > self.config.assign_timeout_ns and not self._benched.leaving(t_ns):
            self.out_of_service(t_ns, "no drone is ready to fly")

    def _tick_drone_turn(self, t_ns: int) -> None:
        if self._drone is None:
            self._try_assign(t_ns)
            return
        assert self._cell is not None
        phase = self._flight.phase(self._drone)
        if phase in LANDED_ON_CELL and not self._landed_on_target():
            phase = DronePhase.DOWN  # landed in place on another cell: it never reached its own
        name = phase.value
        if phase in LANDED_ON_CELL:
            self.code = rules.play(self.code, self._cell, rules.DRONE)
            self.counters.drone_moves += 1
            self.moves.append(MoveRecord("drones", self._cell, t_ns, self._drone + 1, self._decided_ns))
            self.drones_ns += t_ns - self._decided_ns
            self.heading = None
            self._settle_before_next_frame(t_ns)
            self._event("drone_move")
            if not self._maybe_game_over(t_ns):
                self._begin_human_turn(t_ns)
        elif phase in SWAPPABLE and self.swaps < self.config.max_swaps:
            self._swap(t_ns, phase)
        elif phase in SWAPPABLE or phase in FLIGHT_FAULTS:
            self.out_of_service(t_ns, f"drone {self._drone + 1} could not land on cell {self._cell} ({name})")
        elif t_ns - self._decided_ns > self.config.drone_move_timeout_ns:
            self.out_of_service(t_ns, f"drone {self._drone + 1} did not land on cell {self._cell} in time")

    def _landed_on_target(self) -> bool:
        return self._drone is None or self._flight.cell_of[self._drone] in (None, self._cell)

    def _swap(self, t_ns: int, phase: DronePhase) -> None:
        """The drone came down short of its cell: send it home, bench it for this game, and let a
        spare fly the same move (the strategy is not asked again)."""
        drone, cell = self._drone, self._cell
        assert drone is not None and cell is not None
        self.swaps += 1
        self._fault(
            t_ns, "swap", f"drone {drone + 1} came down short of cell {cell} ({phase.value}); a spare flies"
        )
        self._benched.bench(drone, t_ns, fly_home=phase is not DronePhase.ON_PAD)
        self._drone = None
        self.heading = None
        self._decided_ns = t_ns  # the spare gets its own assignment and flight time
        self._try_assign(t_ns)

    def _maybe_game_over(self, t_ns: int) -> bool:
        outcome = rules.outcome(self.code)
        if outcome is None:
            return False
        self.outcome = outcome
        self.result_ns = t_ns
        self._enter(Phase.GAME_OVER, t_ns)
        self._cue_text(t_ns, "result", result_text(outcome))
        self._strategy.observe_game(outcome)
        return True

    def _abandon(self, t_ns: int) -> None:
        self._fault(t_ns, "abandoned", "nobody played for too long")
        self.outcome = "abandoned"
        self.result_ns = t_ns
        self.human_turn_started_ns = None
        self._enter(Phase.GAME_OVER, t_ns)
        self._cue_text(t_ns, "result", "Game abandoned: the drones go home")

    def _tick_game_over(self, t_ns: int) -> None:
        """Drones leave the board only once no hand is over it."""
        if self._return_pending:
            self._return_pending = False
            self._flight.return_all_to_pads()
            self._enter(Phase.RETURNING, t_ns)
            return
        reading = self._poll_camera(t_ns)
        if reading is None:
            return
        hand = bool(reading.hand_over_board)
        self._set_hand(hand)
        self._streak = 0 if hand else self._streak + 1
        if self._streak >= self.config.no_hand_frames:
            if self._late(t_ns):
                self._return_pending = True
                return
            self._flight.return_all_to_pads()
            self._enter(Phase.RETURNING, t_ns)

    def _tick_returning(self, t_ns: int) -> None:
        if self._flight.all_on_pads():
            self._settle_before_next_frame(t_ns)
            self.returned_ns = t_ns
            self._enter(Phase.CLEARING, t_ns)
            if rules.COUNT_HUMAN[self.code] > 0:
                self._last_clear_cue_ns = t_ns
                self._cue(t_ns, "clear_board")
        elif t_ns - self._entered_ns > self.config.return_timeout_ns:
            self.out_of_service(t_ns, "the drones did not get back to their pads in time")

    def _tick_clearing(self, t_ns: int) -> None:
        if t_ns - self._last_clear_cue_ns >= self.config.clear_reminder_ns and rules.COUNT_HUMAN[self.code]:
            self._last_clear_cue_ns = t_ns
            self._cue(t_ns, "clear_board")
        reading = self._poll_camera(t_ns)
        if reading is None:
            return
        self._set_hand(bool(reading.hand_over_board))
        self._streak = self._streak + 1 if reading_is_empty(reading) else 0
        if self._streak >= self.config.clear_frames:
            self.finished_ns = t_ns
            self._enter(Phase.DONE, t_ns)

    def _tick_stopping(self, t_ns: int) -> None:
        if not self._any_airborne():
            self.finished_ns = t_ns
            self._enter(Phase.DONE, t_ns)

    def _pause(self, t_ns: int, reason: str) -> None:
        if self.phase != Phase.PAUSED:
            self._resume_phase = self.phase
            self._enter(Phase.PAUSED, t_ns)
        if reason != self._paused_reason:
            self._paused_reason = reason
            self._fault(t_ns, "illegal_board", reason)
            self._cue(t_ns, "fix_board", detail=reason)
            self._event("illegal_board")

    def _resume(self, t_ns: int) -> None:
        self._paused_reason = ""
        self._event("resumed")
        if self._resume_phase == Phase.ATTRACT:
            self._enter(Phase.ATTRACT, t_ns)
            if self.first_mover == "human":
                self._begin_human_turn(t_ns)
        else:
            self._enter(Phase.HUMAN_TURN, t_ns)
            self._cue(t_ns, "your_turn")

    # -- helpers -----------------------------------------------------------------------------

    def _poll_camera(self, t_ns: int) -> BoardReading | None:
        """The board read from a fresh frame, when one is due and delivered (match.frames)."""
        reading = self._frames.poll(t_ns)
        if reading is not None and self._drone is not None and self._airborne(self._drone):
            self.counters.frames_while_flying += 1
        return reading

    def _settle_before_next_frame(self, t_ns: int) -> None:
        """A drone has just been reported landed: the next frame waits until it has settled."""
        self._frames.not_before(t_ns + self.config.landing_settle_ns)

    def _set_hand(self, hand: bool) -> None:
        if hand != self.hand_over_board:
            self.hand_over_board = hand
            self._flight.set_takeoff_hold(hand)  # nothing takes off or descends under a hand

    def _airborne(self, drone: int) -> bool:
        return self._flight.flying(drone)

    def _drones(self) -> range:
        return range(self._flight.n)

    def _any_airborne(self) -> bool:
        if self._drone is not None and self._airborne(self._drone):
            return True
        return any(self._airborne(d) for d in self._drones())

    def _land_airborne(self) -> None:
        """Land every flying drone where it is, and cancel a take-off still waiting to start."""
        drones = set(self._drones())
        if self._drone is not None:
            drones.add(self._drone)
        for d in sorted(drones):
            if self._airborne(d) or self._flight.phase(d) is DronePhase.WAITING:
                self._flight.land_in_place(d)

    def _fault(self, t_ns: int, kind: str, detail: str) -> None:
        self.faults.append(MatchFault(t_ns, kind, detail))

    def _cue(
        self, t_ns: int, kind: str, *, drone: int | None = None, cell: int | None = None, detail: str = ""
    ) -> None:
        if kind in REACH_CUES and self._any_airborne():
            # Never ask a person to reach over the board while a drone flies (a drone flying home
            # after a restart, a benched drone on its way to its pad): said once nothing flies.
            self._held_cue = (kind, drone, cell, detail)
            return
        self._cue_text(
            t_ns, kind, cue_text(kind, drone=drone, cell=cell, detail=detail), drone=drone, cell=cell
        )

    def _cue_text(
        self, t_ns: int, kind: str, text: str, *, drone: int | None = None, cell: int | None = None
    ) -> None:
        cue = Cue(t_ns=t_ns, kind=kind, text=text, drone=drone, cell=cell)
        self.last_cue = cue
        self._cues.cue(cue)

    def _event(self, name: str) -> None:
        if self.events is not None:
            kind = _EVENT_KINDS.get(name, EventKind.MATCH_PHASE)
            drone = -1
            if kind is EventKind.DRONE_MOVE and self.moves and self.moves[-1].drone is not None:
                drone = self.moves[-1].drone - 1
            t_ns = self._now_ns() if self._now_ns is not None else self._entered_ns
            self.events.append(Event(int(t_ns), drone, kind, f"game {self.game}: {name}"))
        if self._on_event is not None:
            self._on_event(name, self)


# The typed kind of each hook name the match raises (any other name is a phase entered).
_EVENT_KINDS = {
    "start": EventKind.MATCH_START,
    "human_move": EventKind.HUMAN_MOVE,
    "drone_move": EventKind.DRONE_MOVE,
    "game_over": EventKind.GAME_OVER,
    "illegal_board": EventKind.ILLEGAL_BOARD,
    "resumed": EventKind.MATCH_RESUMED,
}
