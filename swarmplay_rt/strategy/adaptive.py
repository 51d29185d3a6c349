"""Adaptive play: the learned policy made weaker on purpose, steered toward a target human win rate.

Each drone move is the greedy move of the Q table with probability 1 - w, and otherwise a weaker
choice: the k-th best legal move by Q value with k drawn uniformly from 2..n (n legal moves), i.e. a
uniformly random move that is not the best one. The weakness w in [0, 1] is set by a controller
after every game (`observe_game`):

    w_state += gain * (target - human_won)          w = clip(w_state, 0, 1)

an integral controller on the session's human win count. Its state is proportional to the running
deficit `target * games - human_wins`, so the realised human win rate of a session differs from the
target by `(w_state - w_start) / (gain * games)`; the state is kept within [-margin, 1 + margin]
(anti-windup) so that bound stays small when the target is hard to reach.
"""

from __future__ import annotations

import random

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.policy import Policy


class AdaptiveStrategy:
    """Greedy Q play blended with weaker moves, with a per-session controller on the human win rate."""

    name = "adaptive"

    def __init__(
        self,
        policy: Policy,
        seed: int = 0,
        *,
        target_human_win_rate: float = 0.3,
        gain: float = 0.1,
        initial_weakness: float = 0.2,
        windup_margin: float = 0.5,
    ) -> None:
        if not 0.0 <= target_human_win_rate <= 1.0:
            raise InputError(f"target human win rate must be in 0..1, got {target_human_win_rate}")
        if not gain > 0.0:
            raise InputError(f"controller gain must be positive, got {gain}")
        self.policy = policy
        self.target = float(target_human_win_rate)
        self.gain = float(gain)
        self.margin = float(windup_margin)
        self._state = float(initial_weakness)
        self._rng = random.Random(seed)
        self._q = policy.q.tolist()
        self._greedy = policy.greedy.astype(int).tolist()
        self._swap = b.SWAP_ROLES.tolist()
        self.games = 0
        self.human_wins = 0

    @property
    def weakness(self) -> float:
        """Probability that a move is a weaker choice, 0..1."""
        return min(1.0, max(0.0, self._state))

    def choose(self, code: int, player: int) -> int:
        key = code if player == b.DRONE else self._swap[code]
        best = self._greedy[key]
        legal = b.LEGAL_INDICES[key]
        if len(legal) > 1 and self._rng.random() < self.weakness:
            row = self._q[key]
            ranked = sorted(legal, key=lambda i: (-row[i], i))  # best first, ties lowest cell
            return ranked[1 + self._rng.randrange(len(ranked) - 1)] + 1
        return best + 1

    def distribution(self, code: int, player: int) -> list[tuple[int, float]]:
        key = code if player == b.DRONE else self._swap[code]
        best = self._greedy[key]
        legal = b.LEGAL_INDICES[key]
        if len(legal) == 1:
            return [(best + 1, 1.0)]
        w = self.weakness
        other = w / (len(legal) - 1)
        return [(i + 1, (1.0 - w) if i == best else other) for i in legal]

    def scores(self, code: int, player: int) -> tuple[float | None, ...]:
        """The Q row it ranks its moves by (the weaker choices are drawn from the same ranking)."""
        from swarmplay_rt.strategy.simple import q_row_scores

        return q_row_scores(self.policy.q, code, player)

    def observe_game(self, outcome: str) -> None:
        if outcome not in ("drones", "human", "draw"):
            raise InputError(f"game outcome must be 'drones', 'human' or 'draw', got {outcome!r}")
        won = 1.0 if outcome == "human" else 0.0
        self.games += 1
        self.human_wins += int(won)
        self._state += self.gain * (self.target - won)
        self._state = min(1.0 + self.margin, max(-self.margin, self._state))

    @property
    def human_win_rate(self) -> float:
        return self.human_wins / self.games if self.games else 0.0
