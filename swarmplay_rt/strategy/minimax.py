"""Perfect play: minimax values and move tables over every board code, computed once.

`VALUE[p][code]` is the game value (+1 drones win, 0 draw, -1 human wins, always from the drones'
point of view) when player `p` (+1 drones, -1 human) is to move on `code` and both sides play
perfectly. The tables are built level by level (boards with fewer empty cells first) with numpy, so
the whole game tree is solved in a few milliseconds, memoised over codes rather than over move
sequences.

Tie-break among moves of equal minimax value (documented contract of the "minimax" strategy):
1. the best minimax value for the mover;
2. then the best expected score (P(win) - P(loss), the mover's view) against an opponent that
   plays uniformly at random from then on while the mover keeps this same rule;
3. then the quickest end: the fewest plies to the end of the game when the mover wins or draws,
   the most when it loses (so a win on the board is taken at once);
4. then the lowest cell number.
Rule 2 makes perfect play also as strong as possible against weak players: against a uniformly
random human it wins 99.5% of games moving first and 91.6% moving second, and it never loses.
"""

from __future__ import annotations

import numpy as np

from swarmplay_rt.game import board as b

_POW3 = np.array(b.POW3, dtype=np.int64)
_CODES = np.arange(b.N_CODES, dtype=np.int64)
# CHILD[p][code, i]: the code after player p plays index i (meaningful only where legal).
CHILD = {
    b.DRONE: _CODES[:, None] + 1 * _POW3[None, :],
    b.HUMAN: _CODES[:, None] + 2 * _POW3[None, :],
}
_LEVELS = [np.flatnonzero(k == b.COUNT_EMPTY) for k in range(b.N_CELLS + 1)]


def _solve() -> tuple[dict[int, np.ndarray], dict[int, np.ndarray], dict[int, np.ndarray]]:
    """Minimax values, tie-break scores against a random opponent, and best-move indices."""
    winner = b.WINNER.astype(np.float64)
    terminal = b.TERMINAL
    value = {p: np.where(terminal, winner, 0.0) for p in (b.DRONE, b.HUMAN)}
    # score_best[p]: expected drones-view score when p (the perfect player) is to move.
    # score_rand[p]: expected drones-view score when p is to move and plays uniformly at random,
    # with the *other* side being the perfect player.
    score_best = {p: np.where(terminal, winner, 0.0) for p in (b.DRONE, b.HUMAN)}
    score_rand = {p: np.where(terminal, winner, 0.0) for p in (b.DRONE, b.HUMAN)}
    best = {p: np.full(b.N_CODES, -1, dtype=np.int8) for p in (b.DRONE, b.HUMAN)}
    plies = {p: np.zeros(b.N_CODES, dtype=np.float64) for p in (b.DRONE, b.HUMAN)}
    for level in _LEVELS[1:]:
        codes = level[~terminal[level]]
        if codes.size == 0:
            continue
        legal = b.LEGAL_MASK[codes]
        for p in (b.DRONE, b.HUMAN):
            children = np.where(legal, CHILD[p][codes], 0)
            child_value = value[-p][children]
            child_best = score_rand[-p][children]  # after p moves perfectly, the opponent is random
            mover_value = p * child_value
            mover_score = p * child_best
            key = np.where(legal, np.round(4.0 * mover_value + mover_score, 12), -np.inf)
            top = key >= key.max(axis=1, keepdims=True)
            length = 1.0 + plies[-p][children]
            losing = mover_value < 0
            # among the best keys: quickest end (longest when losing); argmin's first hit = lowest cell
            third = np.where(top, np.where(losing, -length, length), np.inf)
            choice = np.argmin(third, axis=1)
            rows = np.arange(codes.size)
            plies[p][codes] = length[rows, choice]
            value[p][codes] = child_value[rows, choice]
            score_best[p][codes] = child_best[rows, choice]
            best[p][codes] = choice.astype(np.int8)
            # p moving at random, the other side perfect afterwards
            n_legal = legal.sum(axis=1)
            score_rand[p][codes] = np.where(legal, score_best[-p][children], 0.0).sum(axis=1) / n_legal
    return value, score_best, best


_VALUE, _SCORE, _BEST = _solve()
for _table in (*_VALUE.values(), *_SCORE.values(), *_BEST.values()):
    _table.setflags(write=False)

VALUE: dict[int, np.ndarray] = {p: _VALUE[p].astype(np.int8) for p in (b.DRONE, b.HUMAN)}
"""VALUE[p][code]: minimax value (drones' view, -1/0/+1) with p to move."""
BEST_INDEX: dict[int, np.ndarray] = _BEST
"""BEST_INDEX[p][code]: index 0..8 of the perfect move for p (tie-break: module doc); -1 if over."""
BEST_CELL_LIST: dict[int, list[int]] = {p: (_BEST[p].astype(np.int64) + 1).tolist() for p in _BEST}
BEST_INDEX_LIST: dict[int, list[int]] = {p: _BEST[p].astype(np.int64).tolist() for p in _BEST}
MOVE_VALUES: dict[int, np.ndarray] = {}
"""MOVE_VALUES[p][code, i]: minimax value (drones' view) after p plays index i; NaN where illegal."""
for _p in (b.DRONE, b.HUMAN):
    _vals = np.where(b.LEGAL_MASK, _VALUE[-_p][np.where(b.LEGAL_MASK, CHILD[_p], 0)], np.nan)
    _vals.setflags(write=False)
    MOVE_VALUES[_p] = _vals


def value(code: int, player: int) -> int:
    """Minimax value (+1 drones win, 0 draw, -1 human wins) with `player` to move on `code`."""
    return int(VALUE[player][code])


def best_cell(code: int, player: int) -> int:
    """The perfect move (cell 1..9) for `player` on `code` under the documented tie-break."""
    cell = BEST_CELL_LIST[player][code]
    if cell <= 0:
        raise ValueError(f"no move on a finished board ({b.format_board(code)})")
    return cell


def optimal_cells(code: int, player: int) -> tuple[int, ...]:
    """All cells whose minimax value is best for `player` (before the tie-break)."""
    vals = MOVE_VALUES[player][code]
    legal = b.LEGAL_INDICES[code]
    if not legal:
        return ()
    target = max(player * vals[i] for i in legal)
    return tuple(i + 1 for i in legal if player * vals[i] == target)


class MinimaxStrategy:
    """Perfect play for either side, one table lookup per move (no allocation)."""

    name = "minimax"

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed  # deterministic; kept for a uniform constructor
        self._drone_cells = BEST_CELL_LIST[b.DRONE]
        self._human_cells = BEST_CELL_LIST[b.HUMAN]

    def choose(self, code: int, player: int) -> int:
        return self._drone_cells[code] if player == b.DRONE else self._human_cells[code]

    def distribution(self, code: int, player: int) -> list[tuple[int, float]]:
        return [(BEST_CELL_LIST[player][code], 1.0)]

    def scores(self, code: int, player: int) -> tuple[float | None, ...]:
        """The game value of each move for `player` under perfect play: +1 win, 0 draw, -1 loss."""
        vals = MOVE_VALUES[player][code]
        legal = b.LEGAL_INDICES[code]
        return tuple(float(player * vals[i]) if i in legal else None for i in range(b.N_CELLS))

    def observe_game(self, outcome: str) -> None:
        return None
