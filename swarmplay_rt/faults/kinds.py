"""One class per fault: `fire()` applies it to the simulated rig when its trigger holds, `judge()`
gives the verdict against the fault's own definition (catalogue.py), from typed events only
(`swarmplay_rt.events`: flight, match, session and the kiosk's guards) and counters, never from
the words of a log line.

How to add a fault: write a `Fault` subclass with `name` (a catalogue entry), `fire(t_ns)` (True
once applied) and `judge(t_ns)` (None while undecided, else `(survived, detail)`), and list it in
`FAULT_CLASSES`. `until_ns` makes the injector release the fault (`release()`) at that time.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from swarmplay_rt.events import EventKind
from swarmplay_rt.game import board as rules
from swarmplay_rt.match.config import Phase
from swarmplay_rt.match.flight_port import DronePhase
from swarmplay_rt.ports import MocapFrame
from swarmplay_rt.units import NS_PER_MS as MS
from swarmplay_rt.units import NS_PER_S

if TYPE_CHECKING:
    from swarmplay_rt.faults.injector import FaultInjector, FaultRun

LOW_BATTERY_V = 3.6
# A drone that lands in place must come down clear of its own cell for the fault to test the swap
# (a cell is 0.32 m x 0.38 m: farther than this from the cell's centre is off the cell).
OFF_CELL_M = 0.25
Verdict = tuple[bool, str]
# The game is decided (or its board being cleared): a move the fault waits for will not come.
_DECIDED = (Phase.GAME_OVER, Phase.RETURNING, Phase.CLEARING)
# The physical board's O cards: cell -> (dx_m, dy_m, angle_rad) (sim.human.PhysicalBoard.cards).
Cards = dict[int, tuple[float, float, float]]
# How a tampered board is put right: ("put", cell, card) or ("remove", cell, None), in order.
Fix = list[tuple[str, int, tuple[float, float, float] | None]]


class Fault:
    """A fault on the simulated rig, from firing to verdict."""

    name: ClassVar[str] = ""
    observe_ns: ClassVar[int] = 20 * NS_PER_S  # the behaviour must show within this of firing

    def __init__(self, injector: FaultInjector, run: FaultRun) -> None:
        self.inj = injector
        self.run = run
        self.until_ns: int | None = None  # released (undone) at this time, when set
        self.released_ns: int | None = None
        self._undo: list[Any] = []

    # -- what every fault defines ------------------------------------------------------------

    def fire(self, t_ns: int) -> bool:
        """Apply the fault if its trigger holds now; True once applied."""
        raise NotImplementedError

    def judge(self, t_ns: int) -> Verdict | None:
        """The verdict once decided (survived, detail); None while the behaviour may still show."""
        raise NotImplementedError

    def final_judge(self) -> Verdict | None:
        """A verdict that needs the run to be over (records closed); None: keep the last one."""
        return None

    # -- shared ------------------------------------------------------------------------------

    def step(self, t_ns: int) -> None:
        if self.until_ns is not None and self.released_ns is None and t_ns >= self.until_ns:
            self.release()
            self.released_ns = t_ns

    def release(self) -> None:
        """Undo what the fault applied (idempotent)."""
        while self._undo:
            self._undo.pop()()

    @property
    def drone(self) -> int:
        """The drone (0-based) the fault concerns, set when it fired."""
        assert self.run.drone is not None
        return self.run.drone

    @property
    def fired_ns(self) -> int:
        assert self.run.fired_ns is not None
        return self.run.fired_ns

    def saw(self, kind: EventKind, drone: int | None = None, since: int | None = None) -> bool:
        return self.first(kind, drone, since) is not None

    def first(self, kind: EventKind, drone: int | None = None, since: int | None = None) -> Any:
        t0 = self.fired_ns if since is None else since
        for ev in self.inj.events:
            if ev.t_ns >= t0 and ev.kind is kind and (drone is None or ev.drone == drone):
                return ev
        return None

    def moves_since(self, t0: int) -> list[int]:
        """The drones (0-based) that made a drone move since t0, in order."""
        return [ev.drone for ev in self.inj.events if ev.t_ns >= t0 and ev.kind is EventKind.DRONE_MOVE]

    def no_internal_error(self) -> bool:
        return not self.saw(EventKind.INTERNAL_ERROR)


# --- motion capture ---------------------------------------------------------------------------


class MocapDropout(Fault):
    """Hold on the prediction while unseen (HOLD_POSE), then carry on to the goal."""

    name = "mocap_dropout_one"
    every_drone = False
    blocked_ns = 200 * MS

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT, over_board=False)
        if d is None:
            return False
        self.run.drone = d
        blocked = self.inj.sim.mocap.blocked
        if self.every_drone:
            blocked[:] = True
        else:
            blocked[d] = True
        self._undo.append(lambda: blocked.__setitem__(slice(None), False))
        self.until_ns = t_ns + self.blocked_ns
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        d = self.drone
        if self.released_ns is None:
            return None
        held = self.saw(EventKind.HOLD_POSE, d)
        if not held and t_ns - self.released_ns > 2 * NS_PER_S:
            return False, f"drone {d + 1} did not hold while unseen"
        arrived = self.saw(EventKind.LANDED_ON_CELL, d, self.released_ns) or self.saw(
            EventKind.HOME_ON_PAD, d, self.released_ns
        )
        if held and arrived:
            ok = self.no_internal_error()
            return ok, f"drone {d + 1} held on its prediction, then flew on to its goal"
        return None


class MocapDropoutAll(MocapDropout):
    name = "mocap_dropout_all"
    every_drone = True


class SentHomeSpareFlies(Fault):
    """Land in place off the cell (the flight event `landing_kind`), sent home (HOME_ON_PAD), and a
    spare makes the move (DRONE_MOVE by another drone). A drone that came down on its own cell
    does not meet the definition: the trigger avoids it, the judge refuses it."""

    landing_kind: ClassVar[EventKind] = EventKind.LINK_LOST_LAND
    observe_ns = 40 * NS_PER_S
    off_cell_m: ClassVar[float] = OFF_CELL_M

    def apply(self, d: int, t_ns: int) -> None:
        raise NotImplementedError

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT, over_board=True, off_cell_m=self.off_cell_m)
        if d is None:
            return False
        self.run.drone = d
        self.run.cell = self.inj.rig.flight.goal_cell[d]
        self.apply(d, t_ns)
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        d = self.drone
        landed = self.saw(self.landing_kind, d)
        movers = self.moves_since(self.fired_ns)
        home = self.saw(EventKind.HOME_ON_PAD, d)
        if movers and movers[0] == d:
            return False, f"drone {d + 1} made the move itself instead of a spare"
        if landed and movers and home:
            return True, f"drone {d + 1}: landed in place, sent home; drone {movers[0] + 1} flew the move"
        if self.inj.match_phase() in _DECIDED and not movers:
            return False, f"drone {d + 1}: no spare flew the move (landed: {landed}, home: {home})"
        return None


class MocapLost(SentHomeSpareFlies):
    name = "mocap_lost_one"
    landing_kind = EventKind.POSE_LOST_BLIND

    def apply(self, d: int, t_ns: int) -> None:
        blocked = self.inj.sim.mocap.blocked
        blocked[d] = True
        self._undo.append(lambda: blocked.__setitem__(slice(None), False))
        self.until_ns = t_ns + 800 * MS

    def judge(self, t_ns: int) -> Verdict | None:
        """Either branch of the definition: seen again while still in the air, the drone is
        replanned from where it is and flies on to its own cell (REPLANNED before it came down,
        then LANDED_ON_CELL and its move); or it comes down blind and is sent home, a spare flying."""
        d = self.drone
        blind = self.first(EventKind.POSE_LOST_BLIND, d)
        if blind is not None:
            replanned = self.first(EventKind.REPLANNED, d, blind.t_ns)
            landed = self.first(EventKind.LANDED_ON_CELL, d, blind.t_ns)
            if replanned is not None and (landed is None or replanned.t_ns < landed.t_ns):
                movers = self.moves_since(self.fired_ns)
                if landed is not None and movers:
                    ok = movers[0] == d
                    return (
                        ok,
                        f"drone {d + 1}: pose lost, landing blind; seen again in the air, "
                        "flew on to its cell",
                    )
                # Not on its cell (yet): it may still come down elsewhere, go home, a spare flying.
        return super().judge(t_ns)


class RadioLinkLost(SentHomeSpareFlies):
    name = "radio_link_lost"
    landing_kind = EventKind.LINK_LOST_LAND

    def apply(self, d: int, t_ns: int) -> None:
        link = self.inj.sim.radio.link_up
        link[d] = False
        self._undo.append(lambda: link.__setitem__(d, True))
        self.until_ns = t_ns + 400 * MS


class CorruptFrames(Fault):
    """Frames that lie about one flying drone for a few frames (passed through the injector)."""

    frames = 3

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT)
        if d is None:
            return False
        self.run.drone = d
        self.left = self.frames
        self.last_seq: int | None = None
        self.rejected_before = int(self.inj.rig.flight.est.outliers_rejected)
        self.inj.frame_hook = self.corrupt
        self._undo.append(lambda: setattr(self.inj, "frame_hook", None))
        return True

    def step(self, t_ns: int) -> None:
        if self.left <= 0 and self.released_ns is None:
            self.release()
            self.released_ns = t_ns

    def corrupt(self, frame: MocapFrame) -> MocapFrame:
        if self.left <= 0:
            return frame
        if self.last_seq != frame.seq:
            self.last_seq = frame.seq
            self.left -= 1
        d = self.drone
        pos = frame.positions_m.copy()
        quat = frame.quaternions_xyzw.copy()
        seen = frame.seen.copy()
        self.lie(d, pos, quat, seen)
        return MocapFrame(frame.timestamp_ns, frame.seq, pos, quat, seen)

    def lie(self, d: int, pos: np.ndarray, quat: np.ndarray, seen: np.ndarray) -> None:
        raise NotImplementedError

    def arrived(self) -> bool:
        d, t0 = self.drone, self.released_ns
        return self.saw(EventKind.LANDED_ON_CELL, d, t0) or self.saw(EventKind.HOME_ON_PAD, d, t0)


class MocapOutlier(CorruptFrames):
    """Gated out (the filter's rejection count), and the flight goes on undisturbed."""

    name = "mocap_outlier"
    frames = 3

    def lie(self, d: int, pos: np.ndarray, quat: np.ndarray, seen: np.ndarray) -> None:
        pos[d, 0] += 0.25

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None:
            return None
        d = self.drone
        rejected = int(self.inj.rig.flight.est.outliers_rejected) - self.rejected_before
        if rejected < self.frames:
            return False, f"only {rejected} of {self.frames} outlier frames gated out"
        if self.saw(EventKind.POSE_LOST_BLIND, d) or self.saw(EventKind.HOLD_POSE, d):
            return False, f"drone {d + 1}'s flight was disturbed by the outliers"
        if self.arrived():
            return self.no_internal_error(), f"{rejected} outlier frames gated out; drone {d + 1} flew on"
        return None


class MocapNan(CorruptFrames):
    """NaN poses count as missing: HOLD_POSE, then the flight goes on."""

    name = "mocap_nan"
    frames = 15

    def lie(self, d: int, pos: np.ndarray, quat: np.ndarray, seen: np.ndarray) -> None:
        pos[d] = np.nan
        quat[d] = np.nan
        seen[d] = True  # a broken source that claims to see the body

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None:
            return None
        d = self.drone
        held = self.saw(EventKind.HOLD_POSE, d)
        if not held and t_ns - self.released_ns > 2 * NS_PER_S:
            return False, f"drone {d + 1} did not hold on NaN poses"
        if held and self.arrived():
            return self.no_internal_error(), f"drone {d + 1} held on NaN poses, then flew on"
        return None


# --- drones -----------------------------------------------------------------------------------


class BatteryLow(Fault):
    """A spare takes the next move; the low drone does not take off."""

    name = "battery_low"

    def fire(self, t_ns: int) -> bool:
        rig = self.inj.rig
        match = rig.session.match
        if match is None or self.inj.match_phase() is not Phase.HUMAN_TURN:
            return False
        flight = rig.flight
        legal = rules.legal_cells(match.code)
        if len(legal) < 2:
            return False
        chosen = [flight.choose_drone_for_cell(c) for c in legal]
        picks = [int(d) for d in chosen if d is not None]
        idle = [d for d in range(flight.n) if self.inj.phase(d) is DronePhase.ON_PAD]
        moves_left = (len(legal) + 1) // 2
        if not picks or len(idle) - 1 < moves_left:
            return False
        self.low = max(sorted(set(picks)), key=picks.count)  # next in line for the most cells
        self.inj.sim.battery_v[self.low] = LOW_BATTERY_V
        self.run.drone = self.low
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        movers = self.moves_since(self.fired_ns)
        if self.saw(EventKind.TAKE_OFF, self.low):
            return False, f"drone {self.low + 1} took off on a low battery"
        if movers:
            ok = movers[0] != self.low
            return ok, f"drone {self.low + 1} low; drone {movers[0] + 1} flew the move"
        if self.inj.match_phase() in (*_DECIDED, None):
            return False, "no drone move after the battery went low"
        return None


class TakeoffFailure(Fault):
    """The take-off is aborted (TAKEOFF_ABORTED) and a spare flies the move."""

    name = "takeoff_failure"

    def fire(self, t_ns: int) -> bool:
        coming = self.inj.last_coming
        if coming is None or coming.drone is None or coming.t_ns < self.run.arm_ns:
            return False
        d = int(coming.drone) - 1
        if self.inj.phase(d) not in (DronePhase.WAITING, DronePhase.TAKING_OFF):
            self.inj.last_coming = None
            return False
        self.run.drone, self.run.cell = d, coming.cell
        stopped = self.inj.sim.physics.estopped
        stopped[d] = True  # the motors do not spin
        self._undo.append(lambda: stopped.__setitem__(d, False))
        return True

    def step(self, t_ns: int) -> None:
        d = self.drone
        if self.released_ns is None and self.saw(EventKind.TAKEOFF_ABORTED, d):
            self.release()  # the attendant would fix the motors; the drone stays benched this game
            self.released_ns = t_ns

    def judge(self, t_ns: int) -> Verdict | None:
        d = self.drone
        aborted = self.saw(EventKind.TAKEOFF_ABORTED, d)
        movers = self.moves_since(self.fired_ns)
        if movers:
            ok = aborted and movers[0] != d
            return ok, f"drone {d + 1} take-off aborted: {aborted}; drone {movers[0] + 1} flew the move"
        if self.inj.match_phase() in (*_DECIDED, None):
            return False, f"drone {d + 1} take-off aborted: {aborted}; no spare flew"
        return None


# --- camera and board -------------------------------------------------------------------------


class CameraOutage(Fault):
    """The game holds: no move accepted and no take-off while blind; the operator is told
    (CAMERA_SILENT); play resumes (CAMERA_BACK)."""

    name = "camera_no_frames"
    mode = "none"

    def fire(self, t_ns: int) -> bool:
        if self.inj.match_phase() is not Phase.HUMAN_TURN:
            return False
        self.inj.camera_mode = self.mode
        self._undo.append(lambda: setattr(self.inj, "camera_mode", None))
        self.until_ns = t_ns + 3 * NS_PER_S
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None:
            return None
        during = [
            ev.kind
            for ev in self.inj.events
            if self.fired_ns <= ev.t_ns <= self.released_ns
            and ev.kind in (EventKind.TAKE_OFF, EventKind.HUMAN_MOVE)
        ]
        told = self.saw(EventKind.CAMERA_SILENT)
        if during or not told:
            return False, f"during the outage: {[k.value for k in during]}; operator told: {told}"
        if self.saw(EventKind.CAMERA_BACK, since=self.released_ns):
            return True, "no move and no take-off while blind; the operator was told; play resumed"
        return None


class CameraBlack(CameraOutage):
    name = "camera_black"
    mode = "black"


class HandOverBoard(Fault):
    """The guard holds (HAND_HOLD) and the drone lands on its cell only after the hand has gone."""

    name = "hand_during_takeoff"
    phase: ClassVar[DronePhase] = DronePhase.TAKING_OFF
    hand_ns = 3000 * MS

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(self.phase)
        if d is None:
            return False
        board = self.inj.board
        self.run.drone, self.run.cell = d, self.inj.rig.flight.goal_cell[d]
        board.hand_cell = self.run.cell

        def take_hand_away() -> None:
            if board.hand_cell == self.run.cell:
                board.hand_cell = None

        self._undo.append(take_hand_away)
        self.until_ns = t_ns + self.hand_ns
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None:
            return None
        d = self.drone
        landed = self.first(EventKind.LANDED_ON_CELL, d)
        if landed is None:
            return None
        held = self.saw(EventKind.HAND_HOLD)
        climbed = self.climbed_back(d)
        ok = held and climbed and landed.t_ns >= self.released_ns
        after = (landed.t_ns - self.released_ns) / NS_PER_S
        return ok, f"guard held: {held}; landed {after:+.2f} s after the hand left"

    def climbed_back(self, d: int) -> bool:
        return True


class HandDuringDescent(HandOverBoard):
    """... and the descending drone climbs back to transit altitude (HOLD_HAND from flight)."""

    name = "hand_during_descent"
    phase = DronePhase.DESCENDING
    hand_ns = 1500 * MS

    def climbed_back(self, d: int) -> bool:
        return self.saw(EventKind.HOLD_HAND, d)


class BoardTampered(Fault):
    """The game pauses (ILLEGAL_BOARD, with a fix_board cue) and resumes once the board is fixed
    (MATCH_RESUMED); the board is put right a second after the pause, as a visitor would."""

    name = "illegal_occupied"

    def fire(self, t_ns: int) -> bool:
        rig = self.inj.rig
        match = rig.session.match
        board = self.inj.board
        if match is None or self.inj.match_phase() is not Phase.HUMAN_TURN or board.hand_cell is not None:
            return False
        if rig.human is not None and rig.human.busy:
            return False
        believed = match.board
        drones = [c for c in range(1, 10) if believed[c - 1] == 1]
        cards = [c for c in range(1, 10) if believed[c - 1] == -1 and c in board.cards]
        free = [c for c in range(1, 10) if believed[c - 1] == 0 and c not in board.cards]
        steps = self.tamper(board.cards, drones, cards, free)
        if steps is None:
            return False
        self.fix = steps
        self.run.cell = steps[0][1]
        self._undo.append(self._put_right)
        return True

    def tamper(self, cards: Cards, drones: list[int], placed: list[int], free: list[int]) -> Fix | None:
        """Change `cards` (the physical board); the steps that put it right, None when it cannot."""
        if not drones:
            return None
        c = drones[int(self.inj.rng.integers(len(drones)))]
        cards[c] = (0.0, 0.0, 0.0)
        return [("remove", c, None)]

    def _put_right(self) -> None:
        cards = self.inj.board.cards
        for step in self.fix:
            _, cell, card = step
            if card is None:
                cards.pop(cell, None)
            else:
                cards[cell] = card

    def step(self, t_ns: int) -> None:
        paused = self.first(EventKind.ILLEGAL_BOARD)
        if paused is not None and self.released_ns is None and t_ns - paused.t_ns > NS_PER_S:
            self.release()
            self.released_ns = t_ns

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None:
            return None
        paused = self.saw(EventKind.ILLEGAL_BOARD)
        went_on = self.first(EventKind.MATCH_RESUMED, since=self.released_ns) or self.first(
            EventKind.HUMAN_MOVE, since=self.released_ns
        )
        if went_on is not None:  # resumed, or the person's next card ended the pause
            return paused, f"paused with a fix_board cue: {paused}; play went on after the fix"
        return None


class TwoCards(BoardTampered):
    name = "illegal_two_cards"

    def tamper(self, cards: Cards, drones: list[int], placed: list[int], free: list[int]) -> Fix | None:
        if len(free) < 3:
            return None
        a, b = (int(x) for x in self.inj.rng.choice(free, size=2, replace=False))
        cards[a] = (0.0, 0.0, 0.0)
        cards[b] = (0.0, 0.0, 0.0)
        return [("remove", a, None), ("remove", b, None)]


class CardRemoved(BoardTampered):
    name = "card_removed"
    moved = False

    def tamper(self, cards: Cards, drones: list[int], placed: list[int], free: list[int]) -> Fix | None:
        if not placed or (self.moved and len(free) < 2):
            return None
        c = placed[int(self.inj.rng.integers(len(placed)))]
        card = cards.pop(c)
        steps: Fix = [("put", c, card)]
        if self.moved:
            f = free[int(self.inj.rng.integers(len(free)))]
            cards[f] = card
            steps.append(("remove", f, None))
        return steps


class CardMoved(CardRemoved):
    name = "card_moved"
    moved = True


# --- the loop and the records -----------------------------------------------------------------


class SlowTurnWork(Fault):
    """Overruns are counted (the loop's counter), one per slow tick, never bursted."""

    name = "slow_turn_work"

    def fire(self, t_ns: int) -> bool:
        if self.inj.match_phase() is not Phase.HUMAN_TURN:
            return False
        self.overruns_before = int(self.inj.rig.loop.stats.overruns)
        self.inj.slow_requests = 5
        return True

    def step(self, t_ns: int) -> None:
        if self.inj.slow_requests == 0 and self.released_ns is None:
            self.released_ns = t_ns  # the last slow tick's overrun is counted after its stages

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None or t_ns == self.released_ns:
            return None
        overruns = int(self.inj.rig.loop.stats.overruns) - self.overruns_before
        return overruns >= 5, f"{overruns} overrun(s) counted for 5 slow ticks"


class RecordsDiskFull(Fault):
    """The operator is told (RECORDS_FAILING), the records wait, and all are written in order once
    the disk takes them (RECORDS_WRITTEN_AGAIN, none dropped)."""

    name = "records_disk_full"
    observe_ns = 10 * 60 * NS_PER_S  # the next two games must end first

    def fire(self, t_ns: int) -> bool:
        if self.inj.disk is None:
            return False
        self.inj.disk.failures_left = 2
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        if self.saw(EventKind.RECORDS_WRITTEN_AGAIN):
            return self._verdict()
        return None

    def final_judge(self) -> Verdict | None:
        if self.run.observed:
            return None
        return self._verdict()

    def _verdict(self) -> Verdict:
        failing = self.saw(EventKind.RECORDS_FAILING)
        again = self.saw(EventKind.RECORDS_WRITTEN_AGAIN)
        dropped = self.saw(EventKind.RECORD_DROPPED)
        ok = failing and again and not dropped
        return ok, f"operator told: {failing}; written again: {again}; dropped: {dropped}"


class StopInFlight(Fault):
    """Every flying drone lands, motors off, the interrupted game is recorded, the session stops
    (SESSION_STOPPED); then, as the service manager restarts a kiosk, play resumes."""

    name = "sigterm_in_flight"
    observe_ns = 60 * NS_PER_S

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT)
        if d is None:
            return False
        self.run.drone = d
        self.inj.rig.session.request_stop()
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        rig = self.inj.rig
        if not self.saw(EventKind.SESSION_STOPPED):
            return None
        recorded = self.saw(EventKind.GAME_RECORDED)
        landed = not rig.flight.any_flying() and not bool(self.inj.sim.motors_on.any())
        if rig.session.done and self.inj.resume_after_stop:
            rig.session.resume()
        ok = landed and recorded
        return ok, f"landed, motors off: {landed}; interrupted game recorded: {recorded}; play resumed"


FAULT_CLASSES: dict[str, type[Fault]] = {
    cls.name: cls
    for cls in (
        MocapDropout,
        MocapDropoutAll,
        MocapLost,
        MocapOutlier,
        MocapNan,
        RadioLinkLost,
        BatteryLow,
        TakeoffFailure,
        CameraOutage,
        CameraBlack,
        HandOverBoard,
        HandDuringDescent,
        BoardTampered,
        TwoCards,
        CardRemoved,
        CardMoved,
        SlowTurnWork,
        RecordsDiskFull,
        StopInFlight,
    )
}
