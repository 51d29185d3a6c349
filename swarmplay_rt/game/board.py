"""Tic-tac-toe rules over board codes: pure, table driven, no I/O.

A board is nine values for cells 1..9 (row by row): 0 empty, +1 drone (X), -1 human (O). Its code is
the base-3 number `sum(d_i * 3**i)` for cell `i + 1` with digit d = 0 empty, 1 drone, 2 human
(the policy file's format, docs/STRATEGY.md), so the empty board is code 0 and there are
`N_CODES = 3**9 = 19683` codes.
Every public function speaks cell numbers 1..9; indices 0..8 are used only inside the tables.

All tables are computed once at import with numpy (a few milliseconds) and are read-only:

- `DIGITS[code]` (19683, 9) int8 digits 0/1/2; `VALUES[code]` (19683, 9) int8 values 0/+1/-1;
- `COUNT_DRONE`, `COUNT_HUMAN`, `COUNT_EMPTY` (19683,) int8 piece counts;
- `DRONE_LINE`, `HUMAN_LINE` (19683,) bool: the side holds at least one full line;
- `WINNER` (19683,) int8: +1 if only the drones hold a line, -1 if only the human does, else 0;
- `TERMINAL` (19683,) bool: a line is complete or the board is full (no move is legal);
- `LEGAL_MASK` (19683, 9) bool: column j is True when cell j + 1 may be played (empty, game not over);
- `REACHABLE_DRONES_FIRST`, `REACHABLE_HUMAN_FIRST` (19683,) bool: the board occurs in a legal game
  started by that side (5478 boards each).

Impossible boards (wrong piece counts, two winners, play after a win) still have a code; `validate`
says why they are impossible.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from swarmplay_rt.errors import InputError

FirstMover = Literal["drones", "human"]

N_CELLS = 9
N_CODES = 3**N_CELLS
DRONE = 1
HUMAN = -1
EMPTY = 0
FIRST_MOVERS: tuple[FirstMover, ...] = ("drones", "human")

POW3: tuple[int, ...] = tuple(3**i for i in range(N_CELLS))
"""POW3[i] = 3**i: the weight of cell i + 1 in a code."""

LINES: tuple[tuple[int, int, int], ...] = (
    (1, 2, 3),
    (4, 5, 6),
    (7, 8, 9),
    (1, 4, 7),
    (2, 5, 8),
    (3, 6, 9),
    (1, 5, 9),
    (3, 5, 7),
)
"""The eight winning lines, as cell numbers 1..9."""

_LINE_INDEX = np.array(LINES, dtype=np.intp) - 1
_DIGIT_OF_VALUE = {EMPTY: 0, DRONE: 1, HUMAN: 2}


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _build_digits() -> np.ndarray:
    codes = np.arange(N_CODES, dtype=np.int64)
    return ((codes[:, None] // np.array(POW3, dtype=np.int64)[None, :]) % 3).astype(np.int8)


DIGITS = _read_only(_build_digits())
VALUES = _read_only(np.where(DIGITS == 2, np.int8(-1), DIGITS).astype(np.int8))
COUNT_DRONE = _read_only((DIGITS == 1).sum(axis=1).astype(np.int8))
COUNT_HUMAN = _read_only((DIGITS == 2).sum(axis=1).astype(np.int8))
COUNT_EMPTY = _read_only((DIGITS == 0).sum(axis=1).astype(np.int8))
_LINE_SUMS = VALUES[:, _LINE_INDEX].sum(axis=2)  # (19683, 8)
DRONE_LINE = _read_only((_LINE_SUMS == 3).any(axis=1))
HUMAN_LINE = _read_only((_LINE_SUMS == -3).any(axis=1))
WINNER = _read_only(
    np.where(DRONE_LINE & ~HUMAN_LINE, 1, np.where(HUMAN_LINE & ~DRONE_LINE, -1, 0)).astype(np.int8)
)
TERMINAL = _read_only(DRONE_LINE | HUMAN_LINE | (COUNT_EMPTY == 0))
LEGAL_MASK = _read_only((DIGITS == 0) & ~TERMINAL[:, None])

# Plain Python copies for hot loops (list indexing beats numpy scalar indexing by ~20x).
WINNER_LIST: list[int] = WINNER.tolist()
TERMINAL_LIST: list[bool] = TERMINAL.tolist()
LEGAL_INDICES: list[tuple[int, ...]] = [
    tuple(i for i, legal in enumerate(row) if legal) for row in LEGAL_MASK.tolist()
]
"""LEGAL_INDICES[code]: the legal cell indices 0..8 (cell - 1), ascending; () when the game is over."""


def _build_reachable(first: int) -> np.ndarray:
    reachable = np.zeros(N_CODES, dtype=bool)
    reachable[0] = True
    frontier = [0]
    player = first
    while frontier:
        digit = 1 if player == DRONE else 2
        nxt: set[int] = set()
        for code in frontier:
            for i in LEGAL_INDICES[code]:
                nxt.add(code + digit * POW3[i])
        frontier = sorted(nxt)
        reachable[frontier] = True
        player = -player
    return reachable


REACHABLE_DRONES_FIRST = _read_only(_build_reachable(DRONE))
REACHABLE_HUMAN_FIRST = _read_only(_build_reachable(HUMAN))


def _build_swap() -> np.ndarray:
    swapped = np.where(DIGITS == 0, 0, 3 - DIGITS).astype(np.int64)
    return swapped @ np.array(POW3, dtype=np.int64)


SWAP_ROLES = _read_only(_build_swap())
"""SWAP_ROLES[code]: the same board with drones and human exchanged (X <-> O)."""


# ---------------------------------------------------------------------------------------------
# Symmetries of the square


def _build_symmetries() -> np.ndarray:
    grid = np.arange(N_CELLS).reshape(3, 3)
    perms = []
    for flip in (False, True):
        base = grid.T if flip else grid
        for turns in range(4):
            perms.append(np.rot90(base, k=turns).reshape(-1))
    return np.array(perms, dtype=np.int8)


SYMMETRY_PERMS = _read_only(_build_symmetries())
"""(8, 9) int8. Symmetry s maps a board b (indices 0..8) to t with t[i] = b[SYMMETRY_PERMS[s, i]].
Row 0 is the identity; rows 1-3 rotate by 90, 180, 270 degrees; rows 4-7 are the reflections."""

SYMMETRY_INVERSE = _read_only(np.argsort(SYMMETRY_PERMS, axis=1).astype(np.int8))
"""SYMMETRY_INVERSE[s, j]: the index in the transformed board where source index j lands."""


def _build_transformed() -> np.ndarray:
    weights = np.array(POW3, dtype=np.int64)
    return np.stack([DIGITS[:, SYMMETRY_PERMS[s]].astype(np.int64) @ weights for s in range(8)], axis=1)


TRANSFORMED = _read_only(_build_transformed())
"""(19683, 8) int64: TRANSFORMED[code, s] is the code of the board after symmetry s."""
CANONICAL = _read_only(TRANSFORMED.min(axis=1))
CANONICAL_SYMMETRY = _read_only(TRANSFORMED.argmin(axis=1).astype(np.int8))


# ---------------------------------------------------------------------------------------------
# Public functions


def _check_code(code: int) -> int:
    if isinstance(code, bool) or not isinstance(code, int | np.integer):
        raise InputError(f"board code must be an integer, got {code!r}")
    code = int(code)
    if not 0 <= code < N_CODES:
        raise InputError(f"board code {code} is outside 0..{N_CODES - 1}")
    return code


def _check_cell(cell: int) -> int:
    if isinstance(cell, bool) or not isinstance(cell, int | np.integer) or not 1 <= int(cell) <= N_CELLS:
        raise InputError(f"cell must be a number 1..9, got {cell!r}")
    return int(cell)


def _check_player(player: int) -> int:
    if player not in (DRONE, HUMAN) or isinstance(player, bool):
        raise InputError(f"player must be +1 (drones) or -1 (human), got {player!r}")
    return int(player)


def encode(cells: Sequence[int]) -> int:
    """The code of a board given as nine values 0/+1/-1 for cells 1..9."""
    if len(cells) != N_CELLS:
        raise InputError(f"a board has 9 cells, got {len(cells)} values")
    code = 0
    for i, value in enumerate(cells):
        digit = _DIGIT_OF_VALUE.get(int(value)) if value in (0, 1, -1) else None
        if digit is None:
            raise InputError(f"cell {i + 1} holds {value!r}; expected 0 (empty), +1 (drone) or -1 (human)")
        code += digit * POW3[i]
    return code


def decode(code: int) -> np.ndarray:
    """The nine values 0/+1/-1 (int8, a fresh array) of cells 1..9 for a board code."""
    values: np.ndarray = VALUES[_check_code(code)].copy()
    return values


def as_matrix(code: int) -> np.ndarray:
    """The board as a 3 x 3 int8 matrix (row 0 = cells 1, 2, 3)."""
    return decode(code).reshape(3, 3)


def is_over(code: int) -> bool:
    return bool(TERMINAL[_check_code(code)])


def outcome(code: int) -> str | None:
    """ "drones" or "human" when that side holds a line, "draw" for a full board, None while in play."""
    code = _check_code(code)
    winner = WINNER_LIST[code]
    if winner == DRONE:
        return "drones"
    if winner == HUMAN:
        return "human"
    if TERMINAL_LIST[code]:
        return "draw"
    return None


def legal_cells(code: int) -> tuple[int, ...]:
    """The cells 1..9 that may be played now, ascending; () when the game is over."""
    return tuple(i + 1 for i in LEGAL_INDICES[_check_code(code)])


def play(code: int, cell: int, player: int) -> int:
    """The code after `player` (+1 drones, -1 human) places a piece on `cell` (1..9)."""
    code = _check_code(code)
    cell = _check_cell(cell)
    player = _check_player(player)
    if TERMINAL_LIST[code]:
        raise InputError(f"cell {cell} cannot be played: the game is already over ({outcome(code)})")
    if DIGITS[code, cell - 1] != 0:
        owner = "a drone" if DIGITS[code, cell - 1] == 1 else "a human card"
        raise InputError(f"cell {cell} is already occupied by {owner}")
    return code + (1 if player == DRONE else 2) * POW3[cell - 1]


def counts(code: int) -> tuple[int, int]:
    """(number of drone pieces, number of human pieces) on the board."""
    code = _check_code(code)
    return int(COUNT_DRONE[code]), int(COUNT_HUMAN[code])


def _as_code(cells_or_code: int | Sequence[int] | np.ndarray) -> int:
    if isinstance(cells_or_code, int | np.integer) and not isinstance(cells_or_code, bool):
        return _check_code(int(cells_or_code))
    return encode(list(cells_or_code))  # type: ignore[arg-type]


def _impossibility(code: int, first_mover: FirstMover) -> str | None:
    """Why `code` cannot occur in a game started by `first_mover`, or None when it can."""
    drones, humans = int(COUNT_DRONE[code]), int(COUNT_HUMAN[code])
    first, second = ("drones", "human") if first_mover == "drones" else ("human", "drones")
    n_first, n_second = (drones, humans) if first_mover == "drones" else (humans, drones)
    if n_first - n_second not in (0, 1):
        return (
            f"{drones} drone(s) and {humans} human card(s) cannot occur when the {first} move first "
            f"(the {first} have as many pieces as the {second} or one more)"
        )
    if DRONE_LINE[code] and HUMAN_LINE[code]:
        return "both the drones and the human hold a full line"
    if DRONE_LINE[code] or HUMAN_LINE[code]:
        winner = "drones" if DRONE_LINE[code] else "human"
        last = first if n_first > n_second else second
        if winner != last:
            return f"the {winner} hold a line but the {last} moved after it (play continued after a win)"
    reachable = REACHABLE_DRONES_FIRST if first_mover == "drones" else REACHABLE_HUMAN_FIRST
    if not reachable[code]:
        return (
            "play continued after a win (the lines on the board could not all be completed by one last move)"
        )
    return None


def validate(cells_or_code: int | Sequence[int] | np.ndarray, first_mover: FirstMover | None = None) -> int:
    """Check that a board can occur in a legal game; return its code or raise InputError with the reason.

    With `first_mover` None the board must be possible for at least one of the two first movers.
    """
    code = _as_code(cells_or_code)
    if first_mover is not None and first_mover not in FIRST_MOVERS:
        raise InputError(f"first mover must be 'drones' or 'human', got {first_mover!r}")
    movers: tuple[FirstMover, ...] = FIRST_MOVERS if first_mover is None else (first_mover,)
    reasons = [_impossibility(code, mover) for mover in movers]
    if any(reason is None for reason in reasons):
        return code
    if first_mover is None and reasons[0] != reasons[1]:
        # Report the reason for the first mover the piece counts point at.
        drones, humans = int(COUNT_DRONE[code]), int(COUNT_HUMAN[code])
        reason = reasons[1] if humans > drones else reasons[0]
    else:
        reason = reasons[0]
    raise InputError(f"impossible board {format_board(code)}: {reason}")


def to_move(code: int, first_mover: FirstMover) -> int:
    """Who moves next (+1 drones, -1 human) on `code` in a game started by `first_mover`.

    Raises InputError when the board cannot occur with that first mover. A finished board still
    answers whose turn it would be (nobody may play it; `play` refuses).
    """
    code = validate(code, first_mover)
    drones, humans = int(COUNT_DRONE[code]), int(COUNT_HUMAN[code])
    if first_mover == "drones":
        return DRONE if drones == humans else HUMAN
    return HUMAN if drones == humans else DRONE


def swap_roles(code: int) -> int:
    """The board with drones and human exchanged."""
    return int(SWAP_ROLES[_check_code(code)])


def transform(code: int, sym: int) -> int:
    """The code of the board after symmetry `sym` (0..7, see SYMMETRY_PERMS)."""
    return int(TRANSFORMED[_check_code(code), int(sym)])


def transform_cell(cell: int, sym: int) -> int:
    """Where cell `cell` (1..9) of a board lands after symmetry `sym`."""
    return int(SYMMETRY_INVERSE[int(sym), _check_cell(cell) - 1]) + 1


def inverse_transform_cell(cell: int, sym: int) -> int:
    """The source cell that symmetry `sym` moves onto `cell`."""
    return int(SYMMETRY_PERMS[int(sym), _check_cell(cell) - 1]) + 1


def canonical(code: int) -> tuple[int, int]:
    """(smallest code among the 8 symmetric images, the symmetry index that produces it)."""
    code = _check_code(code)
    return int(CANONICAL[code]), int(CANONICAL_SYMMETRY[code])


def format_board(code: int) -> str:
    """A compact one-line picture, e.g. 'X.O/.X./..O' (rows of cells 1-3, 4-6, 7-9)."""
    marks = {0: ".", 1: "X", -1: "O"}
    values = VALUES[_check_code(code)]
    rows = ["".join(marks[int(v)] for v in values[r * 3 : r * 3 + 3]) for r in range(3)]
    return "/".join(rows)
