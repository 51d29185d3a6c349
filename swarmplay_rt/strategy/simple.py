"""The uniformly random player and the greedy player of a Q table (the "rl" strategy)."""

from __future__ import annotations

import random

import numpy as np

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.policy import Policy


def q_row_scores(q: np.ndarray, code: int, player: int) -> tuple[float | None, ...]:
    """The values of a Q table's row for `code` (looked up with roles swapped for the human)."""
    key = code if player == b.DRONE else int(b.SWAP_ROLES[code])
    legal = b.LEGAL_INDICES[key]
    row = q[key]
    return tuple(float(row[i]) if i in legal else None for i in range(b.N_CELLS))


class RandomStrategy:
    """A uniformly random legal cell, seeded."""

    name = "random"

    def __init__(self, seed: int = 0) -> None:
        self._rng = random.Random(seed)

    def choose(self, code: int, player: int) -> int:
        legal = b.LEGAL_INDICES[code]
        return legal[self._rng.randrange(len(legal))] + 1

    def distribution(self, code: int, player: int) -> list[tuple[int, float]]:
        legal = b.LEGAL_INDICES[code]
        return [(i + 1, 1.0 / len(legal)) for i in legal]

    def scores(self, code: int, player: int) -> None:
        return None  # no ranking: every legal cell is as likely

    def observe_game(self, outcome: str) -> None:
        return None


class PolicyStrategy:
    """Greedy play of a Q table: the legal cell with the largest value, ties to the lowest cell.

    For the drones (+1) the board code is looked up as it is; for the human (-1) the board is looked
    up with the roles swapped, so the same table plays both sides. Each move is one list lookup.
    """

    name = "rl"

    def __init__(self, policy: Policy, seed: int = 0) -> None:
        self.policy = policy
        self._drone_cells = policy.greedy_cell_list
        self._human_cells = [policy.greedy_cell_list[s] for s in b.SWAP_ROLES.tolist()]

    def choose(self, code: int, player: int) -> int:
        return self._drone_cells[code] if player == b.DRONE else self._human_cells[code]

    def distribution(self, code: int, player: int) -> list[tuple[int, float]]:
        return [(self.choose(code, player), 1.0)]

    def scores(self, code: int, player: int) -> tuple[float | None, ...]:
        """The Q row of the board (roles swapped for the human side); None for cells not legal."""
        return q_row_scores(self.policy.q, code, player)

    def observe_game(self, outcome: str) -> None:
        return None
