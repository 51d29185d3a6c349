"""Adaptive play: the learned policy made weaker on purpose, aimed at a target human win rate P for
each visitor.

Every game the drones play at one weakness x (`adaptive_model.drone_mix`: greedy, a random other
move, or the table's worst move). x is chosen at the drones' first move of each game so that the
predicted chance that this visitor wins the game is the game's target:

- the prediction is exact for a person of skill s (the perfect move with probability s, else a
  random cell; `adaptive_model`), averaged over the belief about this visitor's s. The belief
  starts from the prior (uniform over s = 0, 0.1, ..., 1) and is updated by Bayes' rule on every
  move the visitor makes (seen on the board at the drones' next turn): one game of a random or a
  perfect person already tells them apart, so the first games of a visit are aimed well;
- the game's target is P corrected by the visitor's record so far: `P + gain * (P * games -
  human_wins)`, clipped to [0, 1], an integral term on the outcomes that pulls the visitor's own
  win rate to P even when the person is not of the model's family (Improved Basic, a real person).

`new_visitor()` starts afresh from the prior: the kiosk calls it when a new person comes (after the
attract screen, a long pause, a new study participant). Within a visit nothing carries over from
the visitors before.
"""

from __future__ import annotations

import random

import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.adaptive_model import (
    PEOPLE,
    WEAKNESSES,
    drone_mix,
    human_win_table,
    person_move_probabilities,
    worst_indices,
)
from swarmplay_rt.strategy.policy import Policy

OUTCOMES = ("drones", "human", "draw")


def check_human_win_target(target: float | None, *, adaptive: bool) -> None:
    """The `--human-win-target P` of demo and kiosk: a probability, and only with adaptive play."""
    if target is None:
        return
    if not adaptive:
        raise InputError("--human-win-target is for adaptive play: add --strategy adaptive")
    if not 0.0 <= target <= 1.0:
        raise InputError(f"--human-win-target is a probability 0..1, got {target}")


class AdaptiveStrategy:
    """Greedy Q play made weaker per game, aimed at a target human win rate for each visitor."""

    name = "adaptive"

    def __init__(
        self,
        policy: Policy,
        seed: int = 0,
        *,
        target_human_win_rate: float = 0.3,
        gain: float = 0.5,
        prior: tuple[float, ...] | None = None,
    ) -> None:
        if not 0.0 <= target_human_win_rate <= 1.0:
            raise InputError(f"target human win rate must be in 0..1, got {target_human_win_rate}")
        if not gain >= 0.0:
            raise InputError(f"outcome correction gain must be >= 0, got {gain}")
        if prior is not None and (len(prior) != len(PEOPLE) or min(prior) < 0.0 or sum(prior) <= 0.0):
            raise InputError(f"prior must be {len(PEOPLE)} non-negative weights, one per kind in PEOPLE")
        self.policy = policy
        self.target = float(target_human_win_rate)
        self.gain = float(gain)
        weights = np.ones(len(PEOPLE)) if prior is None else np.asarray(prior, dtype=np.float64)
        self._prior = weights / weights.sum()
        self._rows, self._table = human_win_table(policy.q)
        self._rng = random.Random(seed)
        self._q = policy.q.tolist()
        self._greedy: list[int] = policy.greedy.astype(int).tolist()
        self._worst: list[int] = worst_indices(policy.q).tolist()
        self._swap = b.SWAP_ROLES.tolist()
        self.new_visitor()

    # -- per visitor ----------------------------------------------------------------------------

    def new_visitor(self) -> None:
        """Forget the visitor so far: belief back to the prior, the visitor's record to zero."""
        self.belief = self._prior.copy()
        self.games = 0
        self.human_wins = 0
        self.weakness = self._weakness_for(0, self.target)
        self._after: int | None = None  # the board after the drones' last move in this game
        self._start = 0  # the board the drones' first move of this game was made on

    @property
    def human_win_rate(self) -> float:
        return self.human_wins / self.games if self.games else 0.0

    @property
    def game_target(self) -> float:
        """The chance of a human win aimed at in the next game (P corrected by the record)."""
        return min(1.0, max(0.0, self.target + self.gain * (self.target * self.games - self.human_wins)))

    def predicted_human_win(self, code: int, weakness: float) -> float:
        """The believed chance that this visitor wins from `code` (drones to move) when the drones
        play at `weakness` to the end (interpolated on the grid)."""
        curve = self.belief @ self._table[self._rows[code]]
        return float(np.interp(weakness, WEAKNESSES, curve))

    def _weakness_for(self, code: int, target: float) -> float:
        row = self._rows[code]
        if row < 0:
            return self.weakness  # not a board of a game the drones play: keep the weakness
        curve = self.belief @ self._table[row]  # rises with the weakness
        if target <= curve[0]:
            return 0.0
        if target >= curve[-1]:
            return float(WEAKNESSES[-1])
        k = int(np.searchsorted(curve, target))  # curve[k - 1] < target <= curve[k]
        lo, hi = curve[k - 1], curve[k]
        frac = 0.0 if hi <= lo else (target - lo) / (hi - lo)
        return float(WEAKNESSES[k - 1] + frac * (WEAKNESSES[k] - WEAKNESSES[k - 1]))

    def _observe_person(self, before: int, after: int) -> None:
        """Bayes' rule on the person's move from `before` to `after` (one O more)."""
        diff = [i for i in range(b.N_CELLS) if b.DIGITS[after][i] != b.DIGITS[before][i]]
        if len(diff) != 1 or b.DIGITS[after][diff[0]] != 2:
            return  # not one O card more (a board the match would not show): learn nothing
        cell = diff[0] + 1
        posterior = self.belief * person_move_probabilities(before, cell)
        if posterior.sum() > 0.0:
            self.belief = posterior / posterior.sum()

    # -- the Strategy interface -----------------------------------------------------------------

    def choose(self, code: int, player: int) -> int:
        if player == b.DRONE:
            self._see(code)
        key = code if player == b.DRONE else self._swap[code]
        legal = b.LEGAL_INDICES[key]
        best = self._greedy[key]
        index = best
        if len(legal) > 1:
            greedy_p, other_p, _ = drone_mix(self.weakness)
            r = self._rng.random()
            if r >= greedy_p + other_p:
                index = self._worst[key]
            elif r >= greedy_p:
                others = [i for i in legal if i != best]
                index = others[self._rng.randrange(len(others))]
        if player == b.DRONE:
            self._after = code + b.POW3[index]
        return index + 1

    def _see(self, code: int) -> None:
        """Before a drone move: learn from the person's move since the drones' last one (or the
        opening, in a game the person starts), then aim the game at its target with what is now
        believed of the person. The aim is always from the game's start (the empty board, or the
        board after the person's opening), not from the board now: aiming from the board now would
        hand a lost game back to the person, whereas a won one cannot be taken away, and the
        person would win more than the target."""
        if int(b.COUNT_DRONE[code]) == 0:
            self._start = code
            if int(b.COUNT_HUMAN[code]) == 1:
                self._observe_person(0, code)
        elif self._after is not None:
            self._observe_person(self._after, code)
        self.weakness = self._weakness_for(self._start, self.game_target)

    def distribution(self, code: int, player: int) -> list[tuple[int, float]]:
        """Exact move probabilities at the current weakness (for the exact evaluation)."""
        key = code if player == b.DRONE else self._swap[code]
        legal = b.LEGAL_INDICES[key]
        best = self._greedy[key]
        if len(legal) == 1:
            return [(best + 1, 1.0)]
        greedy_p, other_p, worst_p = drone_mix(self.weakness)
        probs = {i: other_p / (len(legal) - 1) for i in legal if i != best}
        probs[best] = greedy_p
        probs[self._worst[key]] = probs.get(self._worst[key], 0.0) + worst_p
        return sorted((i + 1, p) for i, p in probs.items())

    def scores(self, code: int, player: int) -> tuple[float | None, ...]:
        """The Q row it ranks its moves by (the greedy and the worst move are read from it)."""
        from swarmplay_rt.strategy.simple import q_row_scores

        return q_row_scores(self.policy.q, code, player)

    def observe_game(self, outcome: str) -> None:
        if outcome not in OUTCOMES:
            raise InputError(f"game outcome must be 'drones', 'human' or 'draw', got {outcome!r}")
        self.games += 1
        self.human_wins += int(outcome == "human")
        self._after = None
