"""The exact model behind adaptive play: how often a person of a given skill beats the drones at a
given weakness, for both first movers, over the whole game tree.

Drones at weakness x in [0, 2] (`drone_mix`): for x <= 1 each move is the table's greedy move with
probability 1 - x and a uniformly random other legal move with probability x; for x in (1, 2] the
random other move gives way to the table's worst move (lowest Q, ties to the lowest cell) with
probability x - 1. So x = 0 is the shipped unbeatable play, x = 1 plays no best move, x = 2 plays
the worst move every time; the second half exists because a person who plays at random wins at most
43% of the games the drones open against x = 1, and 68% against x = 2.

A person (`PEOPLE`, `person_move_probability`) is a mixture of three ways to play O, drawn afresh
for every move: the perfect move (minimax, with the tie-break of `strategy.minimax`), the paper's
model of a person (Improved Basic: take a win, block, else half the time build two in a row, half
the time any cell) and a uniformly random cell. The kinds the controller considers lie on the
edges of that triangle in steps of 0.1: random -> perfect, random -> Improved Basic, Improved
Basic -> perfect (30 kinds). A real person is none of them exactly, which is why the controller
also corrects on outcomes.

`human_win_table(q)` solves the tree once for every (kind, x) of the grids, level by level over
the reachable boards with numpy (about 1-2 s), memoised per table.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.minimax import BEST_INDEX, CHILD


def _people() -> np.ndarray:
    steps = np.round(np.linspace(0.0, 1.0, 11), 10)
    kinds = [(s, 0.0, 1.0 - s) for s in steps]  # random -> perfect
    kinds += [(0.0, s, 1.0 - s) for s in steps[1:]]  # random -> Improved Basic
    kinds += [(s, 1.0 - s, 0.0) for s in steps[1:-1]]  # Improved Basic -> perfect
    return np.array(kinds)


PEOPLE = _people()  # (30, 3): weights of (perfect, Improved Basic, random) per kind of person
WEAKNESSES = np.round(np.linspace(0.0, 2.0, 21), 10)  # drone weakness grid
FIRST_MOVERS = ("drones", "human")
_BEST_HUMAN = BEST_INDEX[b.HUMAN].astype(np.int64)


def drone_mix(x: float) -> tuple[float, float, float]:
    """Probabilities (greedy, a uniformly random other move, the worst move) at weakness x."""
    x = min(2.0, max(0.0, float(x)))
    if x <= 1.0:
        return 1.0 - x, x, 0.0
    return 0.0, 2.0 - x, x - 1.0


def worst_indices(q: np.ndarray) -> np.ndarray:
    """(19683,) the legal move index with the lowest value (ties to the lowest cell); -1 if over."""
    masked = np.where(b.LEGAL_MASK, q, np.inf)
    return np.where(b.TERMINAL, -1, np.argmin(masked, axis=1)).astype(np.int64)


@lru_cache(maxsize=1)
def ib_human_moves() -> np.ndarray:
    """(19683, 9) Improved Basic's exact move probabilities as O; 0 on finished boards."""
    from swarmplay_rt.strategy.improved_basic import ImprovedBasic

    ib = ImprovedBasic()
    out = np.zeros((b.N_CODES, b.N_CELLS))
    for code in np.flatnonzero(~b.TERMINAL).tolist():
        for cell, p in ib.distribution(code, b.HUMAN):
            out[code, cell - 1] = p
    out.setflags(write=False)
    return out


def person_move_probabilities(code: int, cell: int) -> np.ndarray:
    """(len(PEOPLE),) probability that each kind of person plays `cell` (1..9) as O on `code`."""
    ways = np.array(
        [
            1.0 if _BEST_HUMAN[code] == cell - 1 else 0.0,
            ib_human_moves()[code, cell - 1],
            1.0 / len(b.LEGAL_INDICES[code]),
        ]
    )
    expected: np.ndarray = PEOPLE @ ways
    return expected


def _rows(indices: np.ndarray) -> np.ndarray:
    """One-hot (n, 9) rows of move indices."""
    out = np.zeros((indices.size, b.N_CELLS))
    out[np.arange(indices.size), indices] = 1.0
    return out


@lru_cache(maxsize=2)
def _table_for(q_bytes: bytes) -> tuple[np.ndarray, np.ndarray]:
    q = np.frombuffer(q_bytes, dtype=np.float64).reshape(b.N_CODES, b.N_CELLS)
    greedy = np.argmax(np.where(b.LEGAL_MASK, q, -np.inf), axis=1)
    worst = worst_indices(q)
    ib = ib_human_moves()
    mixes = np.array([drone_mix(x) for x in WEAKNESSES])  # (X, 3)
    # A board with the drones to move tells the first mover by its piece counts, so one table over
    # those boards serves both first movers.
    drone_turn = ~b.TERMINAL & (
        (b.REACHABLE_DRONES_FIRST & (b.COUNT_DRONE == b.COUNT_HUMAN))
        | (b.REACHABLE_HUMAN_FIRST & (b.COUNT_HUMAN == b.COUNT_DRONE + 1))
    )
    rows = np.full(b.N_CODES, -1, dtype=np.int64)
    rows[drone_turn] = np.arange(int(drone_turn.sum()))
    out = np.zeros((int(drone_turn.sum()), len(PEOPLE), WEAKNESSES.size), dtype=np.float32)
    for fm in FIRST_MOVERS:
        reachable = b.REACHABLE_DRONES_FIRST if fm == "drones" else b.REACHABLE_HUMAN_FIRST
        drones_move = (b.COUNT_DRONE == b.COUNT_HUMAN) if fm == "drones" else (b.COUNT_HUMAN > b.COUNT_DRONE)
        codes_all = np.flatnonzero(reachable)
        index = np.full(b.N_CODES, codes_all.size, dtype=np.int64)  # unreachable: the spare row
        index[codes_all] = np.arange(codes_all.size)
        win = np.zeros((codes_all.size + 1, len(PEOPLE), WEAKNESSES.size))
        win[index[np.flatnonzero(reachable & (b.WINNER == b.HUMAN))]] = 1.0
        for empties in range(1, b.N_CELLS + 1):
            level = reachable & ~b.TERMINAL & (empties == b.COUNT_EMPTY)
            for drones in (True, False):
                codes = np.flatnonzero(level & (drones_move if drones else ~drones_move))
                if codes.size == 0:
                    continue
                legal = b.LEGAL_MASK[codes]
                n_legal = legal.sum(axis=1, keepdims=True)
                player = b.DRONE if drones else b.HUMAN
                child_win = win[index[np.where(legal, CHILD[player][codes], 0)]]  # (n, 9, P, X)
                if drones:
                    g = _rows(greedy[codes])
                    others = np.where(legal & (g == 0), 1.0, 0.0)
                    others = np.where(n_legal > 1, others / np.maximum(1, n_legal - 1), g)
                    ways, weights = [g, others, _rows(worst[codes])], mixes[None, None, :, :]
                else:
                    ways, weights = (
                        [_rows(_BEST_HUMAN[codes]), ib[codes], legal / n_legal],
                        PEOPLE[None, :, None, :],
                    )
                parts = [np.einsum("ni,nisx->nsx", m, child_win) for m in ways]
                value = sum(parts[k] * weights[..., k] for k in range(3))
                win[index[codes]] = value
                if drones:
                    out[rows[codes]] = value
    out.setflags(write=False)
    rows.setflags(write=False)
    return rows, out


def human_win_table(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, table): for a board `code` with the drones to move, `table[rows[code]]` is the
    (len(PEOPLE), len(WEAKNESSES)) exact probability that each kind of person wins from there when
    the drones play at that weakness to the end; `rows[code]` is -1 on other boards. The empty
    board is the drones-first start; a human-first game's start is the board after the opening."""
    return _table_for(np.ascontiguousarray(q, dtype=np.float64).tobytes())
