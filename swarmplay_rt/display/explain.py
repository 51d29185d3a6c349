"""Why the drones chose a cell, in words a visitor reads at a glance, and the line that won a game.

Pure functions of a board code (`swarmplay_rt.game.board`); the page turns the reason into a
sentence of its language ("Cell 3 wins", "Cell 5 blocks your row", "Cell 1: the best opening").
"""

from __future__ import annotations

from typing import Any

from swarmplay_rt.game import board as b

_LINE_KINDS = ("row", "row", "row", "column", "column", "column", "diagonal", "diagonal")
"""The kind of each of `board.LINES`, in its order (three rows, three columns, two diagonals)."""


def _completes(code: int, cell: int, player: int) -> list[int]:
    """Indices of the lines that `player` would complete by playing `cell` on `code`."""
    values = b.VALUES[code]
    found = []
    for k, line in enumerate(b.LINES):
        if cell in line and all(values[c - 1] == player for c in line if c != cell):
            found.append(k)
    return found


def move_reason(code: int, cell: int, player: int = b.DRONE) -> dict[str, Any]:
    """Why `player` plays `cell` on `code` (the board before the move).

    kind: "win" (completes a line of its own), "block" (would otherwise be the opponent's line:
    `line` names it, `line_kind` "row" / "column" / "diagonal"), "opening" (an empty board),
    "best" (none of these: the strategy's own ranking).
    """
    wins = _completes(code, cell, player)
    if wins:
        return {
            "kind": "win",
            "cell": cell,
            "line": list(b.LINES[wins[0]]),
            "line_kind": _LINE_KINDS[wins[0]],
        }
    blocks = _completes(code, cell, -player)
    if blocks:
        return {
            "kind": "block",
            "cell": cell,
            "line": list(b.LINES[blocks[0]]),
            "line_kind": _LINE_KINDS[blocks[0]],
        }
    if int(b.COUNT_EMPTY[code]) == b.N_CELLS:
        return {"kind": "opening", "cell": cell, "line": None, "line_kind": None}
    return {"kind": "best", "cell": cell, "line": None, "line_kind": None}


def winning_line(code: int) -> tuple[int, int, int] | None:
    """The cells 1..9 of a completed line on `code` (the first in `board.LINES` order), or None."""
    values = b.VALUES[code]
    for line in b.LINES:
        total = sum(int(values[c - 1]) for c in line)
        if total in (3, -3):
            return line
    return None
