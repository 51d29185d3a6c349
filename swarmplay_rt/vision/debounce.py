"""Debounce board readings across frames into one verdict the match can act on.

A reading counts only after the same nine cells have been read for `min_frames` frames spanning
at least `min_stable_ns`, with no hand over the board and no unknown cell. A cell the match
believes holds a drone (it saw the drone land there in the motion capture) is taken as that drone
when the camera cannot tell: an odd-looking drone never stalls the game, and an O card or an
empty cell read there is still a contradiction. Then it is compared
with the board the match believes in (never changed here):
- the same board: consistent;
- exactly one new O card on a cell the match believes empty: a move on that cell;
- anything else (an O on a drone's cell, two new cards, a card removed, a drone seen where none
  is or missing): illegal, with the reason in words an operator can act on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from swarmplay_rt.errors import InputError
from swarmplay_rt.ports import BoardReading, CellState, DebounceResult, Verdict

_WORD = {0: "empty", 1: "a drone", -1: "an O card"}


def describe_change(believed: Sequence[int], seen: Sequence[int]) -> tuple[int | None, str | None]:
    """(cell, None) for one legal human move, (None, reason) for anything else, (None, None) if equal."""
    changed = [i for i in range(9) if believed[i] != seen[i]]
    if not changed:
        return None, None
    new_cards = [i + 1 for i in changed if seen[i] == -1 and believed[i] == 0]
    if len(changed) == 1 and len(new_cards) == 1:
        return new_cards[0], None
    reasons: list[str] = []
    on_drone = [i + 1 for i in changed if seen[i] == -1 and believed[i] == 1]
    removed = [i + 1 for i in changed if believed[i] == -1 and seen[i] == 0]
    drone_missing = [i + 1 for i in changed if believed[i] == 1 and seen[i] == 0]
    drone_new = [i + 1 for i in changed if seen[i] == 1 and believed[i] != 1]
    for cell in on_drone:
        reasons.append(f"an O card was placed on cell {cell}, where a drone stands")
    if len(new_cards) > 1:
        reasons.append(
            f"{len(new_cards)} new O cards appeared, on cells {_cells(new_cards)}; place one card per turn"
        )
    for cell in removed:
        reasons.append(f"the O card on cell {cell} was removed or moved")
    for cell in drone_missing:
        reasons.append(f"the drone on cell {cell} is not seen there")
    for cell in drone_new:
        was = _WORD[believed[cell - 1]]
        reasons.append(
            f"a drone is seen on cell {cell}, which should be {was}"
            if was != "empty"
            else f"a drone is seen on cell {cell}, where none has landed"
        )
    if not reasons:
        reasons.append(
            "the board changed in a way that is not one move: cells " + _cells([i + 1 for i in changed])
        )
    return None, "; ".join(reasons)


def _cells(cells: Sequence[int]) -> str:
    return ", ".join(str(c) for c in cells[:-1]) + (" and " if len(cells) > 1 else "") + str(cells[-1])


class Debouncer:
    """Turns a stream of readings into waiting / hand / consistent / move / illegal verdicts.

    min_frames: frames with the identical reading needed; min_stable_ns: time they must span
    (nanoseconds on the loop's clock, measured from the first frame of the run to the current one).
    A hand over the board or a change of reading starts the count again; a frame with an unknown
    cell is passed over (it neither counts nor restarts).
    """

    def __init__(self, min_frames: int = 3, min_stable_ns: int = 500_000_000) -> None:
        if min_frames < 1 or min_stable_ns < 0:
            raise InputError(
                f"debounce needs min_frames >= 1 and min_stable_ns >= 0, got {min_frames}, {min_stable_ns}"
            )
        self.min_frames = int(min_frames)
        self.min_stable_ns = int(min_stable_ns)
        self.reset()

    @staticmethod
    def with_drones_believed(reading: BoardReading, believed: Sequence[int]) -> BoardReading:
        """The reading with each unknown cell where the match has a drone (the motion capture saw it
        land there) taken as that drone: the camera only has to show that no O card lies there.
        An O seen there, or an empty cell, still counts against the belief."""
        if reading.problem is not None or CellState.UNKNOWN not in reading.cells:
            return reading
        cells = tuple(
            CellState.DRONE if c is CellState.UNKNOWN and believed[i] == 1 else c
            for i, c in enumerate(reading.cells)
        )
        return replace(reading, cells=cells)

    def reset(self) -> None:
        self._candidate: tuple[CellState, ...] | None = None
        self._since_ns = 0
        self._frames = 0

    def update(self, t_ns: int, reading: BoardReading, believed: Sequence[int]) -> DebounceResult:
        believed = tuple(int(v) for v in believed)
        if len(believed) != 9 or any(v not in (-1, 0, 1) for v in believed):
            raise InputError(f"the believed board must be 9 values of 0, +1 or -1, got {believed}")
        if reading.hand_over_board:
            self.reset()
            return DebounceResult(Verdict.HAND_OVER_BOARD)
        reading = self.with_drones_believed(reading, believed)
        if reading.problem is not None or CellState.UNKNOWN in reading.cells:
            # an unreadable frame (glare, blur) neither counts nor starts the count again; a hand does
            unknown = [i + 1 for i, c in enumerate(reading.cells) if c is CellState.UNKNOWN]
            why = reading.problem or f"cells {_cells(unknown)} cannot be read"
            return DebounceResult(Verdict.WAITING, reason=why, stable_frames=self._frames)
        if reading.cells != self._candidate or t_ns < self._since_ns:
            self._candidate = reading.cells
            self._since_ns = int(t_ns)
            self._frames = 0
        self._frames += 1
        stable_ns = int(t_ns) - self._since_ns
        seen = [v for v in reading.as_values() if v is not None]  # all nine: no unknown cell here
        cell, reason = describe_change(believed, seen)
        if self._frames < self.min_frames or stable_ns < self.min_stable_ns:
            return DebounceResult(
                Verdict.WAITING, stable_frames=self._frames, stable_ns=stable_ns, candidate_cell=cell
            )
        if cell is not None:
            verdict = Verdict.MOVE
        elif reason is not None:
            verdict = Verdict.ILLEGAL
        else:
            verdict = Verdict.CONSISTENT
        return DebounceResult(
            verdict, cell=cell, reason=reason, stable_frames=self._frames, stable_ns=stable_ns
        )
