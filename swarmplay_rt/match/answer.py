"""The drones' answer to a human move: the one strategy lookup, made as soon as a hand-free frame
shows the move (announced early, while the debouncer still confirms it) or else once it is
confirmed; and when its "drone coming" warning began.

Nothing here flies anything: the match commands the flight on the confirmed move only, and only
an announcement of exactly that move, cell and drone counts as its warning. An announcement that
will not be flown (another move or none shown, another move confirmed, another drone picked) is
withdrawn with a "coming_withdrawn" cue for its drone and cell, so no one is left expecting it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from swarmplay_rt.game import board as rules
from swarmplay_rt.match.benched import BenchedDrones
from swarmplay_rt.match.config import MatchCounters, MoveRecord
from swarmplay_rt.match.flight_port import FlightPort


class Chooser(Protocol):
    def choose(self, code: int, player: int) -> int: ...


@dataclass(frozen=True, slots=True)
class EarlyAnswer:
    """The answer to a human move the camera shows but the debouncer has not confirmed yet."""

    human_cell: int
    cell: int  # the drones' answer
    drone: int | None  # 0-based, the drone announced (None: none was ready, nothing cued)
    cued_ns: int


class Answers:
    """Chooses each drone move and remembers the one announced early (at most one at a time)."""

    def __init__(
        self,
        strategy: Chooser,
        counters: MatchCounters,
        flight: FlightPort,
        benched: BenchedDrones,
        *,
        fault: Callable[[int, str, str], None],
        cue: Callable[..., None],
    ) -> None:
        """fault(t_ns, kind, detail) records a fault; cue(t_ns, kind, drone=1-based, cell=...)
        tells the person; benched drones are never picked."""
        self._strategy = strategy
        self._counters = counters
        self._flight = flight
        self._benched = benched
        self._fault = fault
        self._cue = cue
        self.early: EarlyAnswer | None = None
        self.code = 0  # the board the latest answer was chosen on

    @property
    def heading(self) -> tuple[int, int] | None:
        """(drone 0-based, cell) announced early and not flying yet (what a display shows as coming)."""
        early = self.early
        return None if early is None or early.drone is None else (early.drone, early.cell)

    def pick(self, cell: int) -> int | None:
        """The drone to fly to `cell` now (None: none is ready)."""
        return self._flight.choose_drone_for_cell(cell, exclude=frozenset(self._benched.drones))

    def choose(self, t_ns: int, code: int) -> int:
        """The one strategy lookup of a drone move, on the board `code` (a legal cell always)."""
        self._counters.lookups += 1
        self.code = code
        cell = int(self._strategy.choose(code, rules.DRONE))
        legal = rules.legal_cells(code)
        if cell not in legal:
            self._fault(t_ns, "strategy", f"strategy chose cell {cell}, not legal; played {legal[0]}")
            cell = legal[0]
        return cell

    def shown(self, code: int, human_cell: int | None) -> int | None:
        """A reading shows `human_cell` played on the believed board `code`: the board to answer
        early (None: nothing to announce: no move shown, the same one as announced, an illegal
        move, or one that ends the game). Another move or none withdraws the announcement."""
        early = self.early
        if human_cell is not None and early is not None and early.human_cell == human_cell:
            return None
        self.early = None
        if human_cell is None or human_cell not in rules.legal_cells(code):
            return None
        after = rules.play(code, human_cell, rules.HUMAN)
        return None if rules.outcome(after) is not None else after

    def announce(self, t_ns: int, code: int, human_cell: int | None, *, late: bool) -> None:
        """A hand-free reading shows `human_cell` (None: no one legal move) on the believed board
        `code`: choose the answer, pick its drone and cue "drone coming" now, unless this move is
        announced already, ends the game, or the tick has no time left (`late`). An earlier
        announcement of another move is withdrawn."""
        before = self.early
        after = self.shown(code, human_cell)
        if before is not None and self.early is None:
            self._withdraw(t_ns, before)
        if after is None or human_cell is None or late:
            return
        cell = self.choose(t_ns, after)
        drone = self.pick(cell)
        if drone is not None:
            self._cue(t_ns, "drone_coming", drone=drone + 1, cell=cell)
        self.early = EarlyAnswer(human_cell, cell, drone, t_ns)

    def for_confirmed(self, t_ns: int, code: int, moves: list[MoveRecord]) -> int:
        """The drones' move on the confirmed board `code`: the one announced for the human move
        just confirmed (the last of `moves`), else one lookup now."""
        early, last = self.early, (moves[-1] if moves else None)
        if (
            early is not None
            and last is not None
            and last.player == "human"
            and last.cell == early.human_cell
        ):
            return early.cell
        self.early = None
        if early is not None:
            self._withdraw(t_ns, early)
        return self.choose(t_ns, code)

    def warned_ns(self, t_ns: int, drone: int, cell: int) -> int | None:
        """When the warning for this drone and cell was cued early (None: it must be cued now; an
        announcement of another drone or cell is withdrawn at t_ns)."""
        early, self.early = self.early, None
        if early is not None and early.drone == drone and early.cell == cell:
            return early.cued_ns
        if early is not None:
            self._withdraw(t_ns, early)
        return None

    def _withdraw(self, t_ns: int, early: EarlyAnswer) -> None:
        """Tell the people around the board that the drone announced early is not coming."""
        if early.drone is not None:
            self._cue(t_ns, "coming_withdrawn", drone=early.drone + 1, cell=early.cell)
