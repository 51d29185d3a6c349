"""Faults of the camera and the board: no frames or black frames, a hand over the board while a
drone flies to it, a board tampered with (a card on a drone's cell, two cards, a card taken away
or moved)."""

from __future__ import annotations

from typing import ClassVar

from swarmplay_rt.events import EventKind
from swarmplay_rt.faults.kinds.base import Fault, Verdict
from swarmplay_rt.match.config import Phase
from swarmplay_rt.match.flight_port import DronePhase
from swarmplay_rt.units import NS_PER_MS as MS
from swarmplay_rt.units import NS_PER_S

# The physical board's O cards: cell -> (dx_m, dy_m, angle_rad) (sim.human.PhysicalBoard.cards).
Cards = dict[int, tuple[float, float, float]]
# How a tampered board is put right: ("put", cell, card) or ("remove", cell, None), in order.
Fix = list[tuple[str, int, tuple[float, float, float] | None]]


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
