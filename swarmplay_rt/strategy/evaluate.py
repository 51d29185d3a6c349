"""Exact evaluation of strategies over the game tree (no sampling).

A *move distribution* is a function `(code, player) -> [(cell, probability), ...]` for the player to
move. Deterministic strategies give one cell with probability 1; the uniformly random player and
Improved Basic give their exact probabilities, so every figure here is an exact expectation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from swarmplay_rt.game import board as b

MoveDistribution = Callable[[int, int], list[tuple[int, float]]]
FirstMover = Literal["drones", "human"]


def uniform_random(code: int, player: int) -> list[tuple[int, float]]:
    """Every legal cell with equal probability."""
    legal = b.LEGAL_INDICES[code]
    p = 1.0 / len(legal)
    return [(i + 1, p) for i in legal]


def deterministic(choose: Callable[[int, int], int]) -> MoveDistribution:
    """Wrap a `choose(code, player) -> cell` function as a distribution."""
    return lambda code, player: [(choose(code, player), 1.0)]


@dataclass(frozen=True)
class OutcomeProbabilities:
    drones: float
    human: float
    draw: float

    def as_dict(self) -> dict[str, float]:
        return {"drones": self.drones, "human": self.human, "draw": self.draw}


def outcome_probabilities(
    drones: MoveDistribution, human: MoveDistribution, first_mover: FirstMover
) -> OutcomeProbabilities:
    """Exact probabilities of the three outcomes of one game from the empty board."""
    memo: dict[int, tuple[float, float, float]] = {}
    first = b.DRONE if first_mover == "drones" else b.HUMAN

    def solve(code: int, player: int) -> tuple[float, float, float]:
        found = memo.get(code)
        if found is not None:
            return found
        winner = b.WINNER_LIST[code]
        if winner == b.DRONE:
            result = (1.0, 0.0, 0.0)
        elif winner == b.HUMAN:
            result = (0.0, 1.0, 0.0)
        elif b.TERMINAL_LIST[code]:
            result = (0.0, 0.0, 1.0)
        else:
            dist = drones(code, player) if player == b.DRONE else human(code, player)
            win = loss = draw = 0.0
            digit = 1 if player == b.DRONE else 2
            for cell, prob in dist:
                if not prob:
                    continue
                if cell - 1 not in b.LEGAL_INDICES[code]:
                    raise ValueError(f"illegal move {cell} on {b.format_board(code)}")
                w, lo, d = solve(code + digit * b.POW3[cell - 1], -player)
                win += prob * w
                loss += prob * lo
                draw += prob * d
            result = (win, loss, draw)
        memo[code] = result
        return result

    win, loss, draw = solve(0, first)
    return OutcomeProbabilities(drones=win, human=loss, draw=draw)


@dataclass(frozen=True)
class AdversaryResult:
    """What a human who tries every move sequence can do against a deterministic drone strategy."""

    first_mover: FirstMover
    human_can_force_win: bool
    human_can_force_draw: bool
    losing_lines: int  # complete human move sequences that end in a human win
    drawn_lines: int
    won_lines: int  # sequences that end in a drone win
    total_lines: int

    def as_dict(self) -> dict[str, object]:
        return {
            "human_can_force_win": self.human_can_force_win,
            "human_can_force_draw": self.human_can_force_draw,
            "losing_lines": self.losing_lines,
            "drawn_lines": self.drawn_lines,
            "won_lines": self.won_lines,
            "total_lines": self.total_lines,
        }


def exhaustive_adversary(choose: Callable[[int, int], int], first_mover: FirstMover) -> AdversaryResult:
    """Walk every human move sequence against `choose` (the drones' deterministic move)."""
    memo: dict[int, tuple[int, int, int, int]] = {}

    def solve(code: int, player: int) -> tuple[int, int, int, int]:
        """(best value for the human: -1 human win .. +1 drone win, lost, drawn, won lines)."""
        found = memo.get(code)
        if found is not None:
            return found
        winner = b.WINNER_LIST[code]
        if winner == b.DRONE:
            result = (1, 0, 0, 1)
        elif winner == b.HUMAN:
            result = (-1, 1, 0, 0)
        elif b.TERMINAL_LIST[code]:
            result = (0, 0, 1, 0)
        elif player == b.DRONE:
            cell = choose(code, player)
            if cell - 1 not in b.LEGAL_INDICES[code]:
                raise ValueError(f"illegal drone move {cell} on {b.format_board(code)}")
            result = solve(code + b.POW3[cell - 1], b.HUMAN)
        else:
            best, lost, drawn, won = 2, 0, 0, 0
            for i in b.LEGAL_INDICES[code]:
                v, lo, d, w = solve(code + 2 * b.POW3[i], b.DRONE)
                best = min(best, v)
                lost, drawn, won = lost + lo, drawn + d, won + w
            result = (best, lost, drawn, won)
        memo[code] = result
        return result

    value, lost, drawn, won = solve(0, b.DRONE if first_mover == "drones" else b.HUMAN)
    return AdversaryResult(
        first_mover=first_mover,
        human_can_force_win=value == -1,
        human_can_force_draw=value <= 0,
        losing_lines=lost,
        drawn_lines=drawn,
        won_lines=won,
        total_lines=lost + drawn + won,
    )


@dataclass(frozen=True)
class ShippingVerdict:
    """Whether a Q table may play visitors: `ok`, else `reason`, one line naming what is wrong."""

    ok: bool
    reason: str = ""
    adversary: tuple[AdversaryResult, ...] = ()


def shipping_verdict(q: object, *, episodes: int | None = None) -> ShippingVerdict:
    """Judge a Q table (array-like (19683, 9), drones' view) for exhibition play.

    It fails when the table was never trained (`episodes` == 0, or every legal value on the boards
    the drones meet is the same number, so greedy play is just "the lowest free cell"), or when a
    person who tries every move sequence can force a win for either first mover. Pure and exact:
    the exhaustive adversary walks the whole tree (a few thousand boards) in well under a second.
    """
    import numpy as np

    table = np.asarray(q, dtype=np.float64)
    if table.shape != (b.N_CODES, b.N_CELLS):
        return ShippingVerdict(False, f"the table has shape {table.shape}, not ({b.N_CODES}, {b.N_CELLS})")
    if episodes is not None and episodes <= 0:
        return ShippingVerdict(False, "the table was never trained (0 episodes)")
    reachable = (b.REACHABLE_DRONES_FIRST | b.REACHABLE_HUMAN_FIRST) & ~b.TERMINAL
    legal = b.LEGAL_MASK[reachable]
    values = table[reachable]
    if not np.isfinite(values[legal]).all():
        return ShippingVerdict(False, "the table holds non-finite values on legal moves")
    spread = np.where(legal, values, -np.inf).max(axis=1) - np.where(legal, values, np.inf).min(axis=1)
    if not (spread > 0.0).any():
        return ShippingVerdict(False, "the table was never trained (every legal value is the same)")
    masked = np.where(b.LEGAL_MASK, table, -np.inf)
    greedy: list[int] = (np.argmax(masked, axis=1) + 1).tolist()

    def choose(code: int, player: int) -> int:
        return greedy[code]

    results = tuple(exhaustive_adversary(choose, fm) for fm in ("drones", "human"))
    beaten = [r for r in results if r.human_can_force_win]
    if beaten:
        where = "; ".join(
            f"{r.first_mover} first: {r.losing_lines} of {r.total_lines} lines lose" for r in beaten
        )
        return ShippingVerdict(False, f"a person can force a win ({where})", results)
    return ShippingVerdict(True, "", results)


def policy_is_unbeatable(q: object) -> bool:
    """True when no sequence of a person's moves beats the table's greedy play, either first mover."""
    verdict = shipping_verdict(q)
    return bool(verdict.adversary) and not any(r.human_can_force_win for r in verdict.adversary)
