"""The strategy interface the match uses, and the registry that builds strategies by name.

A strategy picks a cell for the player to move. Cells are 1..9, players +1 (drones) / -1 (human),
boards are codes of `swarmplay_rt.game.board`. `choose` is called only on boards where the game is
not over and always returns a legal cell; for "rl" and "minimax" it is one list lookup.

Names (`STRATEGY_NAMES`):
- "rl": greedy play of the shipped Q table (`policy.npz`, or `policy=` a path). For the human side
  the board is looked up with roles swapped (the table is trained for both first movers).
- "ib": Improved Basic, the paper's Algorithm 1 (seeded; `random_factor="block"` for the other
  reading of its random factor).
- "minimax": perfect play, tie-break documented in `swarmplay_rt.strategy.minimax`.
- "adaptive": the Q table made weaker on purpose, aimed game by game at a target human win rate
  for each visitor (options: see `AdaptiveStrategy`; `new_visitor()` starts afresh).
- "random": a uniformly random legal cell (seeded).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Protocol, runtime_checkable

from swarmplay_rt.errors import InputError
from swarmplay_rt.strategy.policy import Policy, default_policy_path, load_policy

STRATEGY_NAMES: tuple[str, ...] = ("rl", "ib", "minimax", "adaptive", "random")
OUTCOMES: tuple[str, ...] = ("drones", "human", "draw")

__all__ = [
    "OUTCOMES",
    "STRATEGY_NAMES",
    "Policy",
    "Strategy",
    "default_policy_path",
    "load_policy",
    "make_strategy",
    "move_scores",
]


@runtime_checkable
class Strategy(Protocol):
    """A player of tic-tac-toe for either side."""

    name: str

    def choose(self, code: int, player: int) -> int:
        """A legal cell 1..9 for `player` (+1 drones, -1 human) to play on board `code`."""
        ...

    def observe_game(self, outcome: str) -> None:
        """Told at the end of each game: "drones", "human" or "draw". Adaptive strategies learn."""
        ...


@runtime_checkable
class RanksMoves(Protocol):
    """A strategy that scores every legal move (a Q table's row, minimax's game values); None from
    `scores` when it keeps no ranking (random play)."""

    def scores(self, code: int, player: int) -> tuple[float | None, ...] | None: ...


@runtime_checkable
class PlaysByChance(Protocol):
    """A strategy that knows the chance it plays each cell: (cell 1..9, probability) pairs."""

    def distribution(self, code: int, player: int) -> Iterable[tuple[int, float]]: ...


def move_scores(strategy: object, code: int, player: int) -> tuple[float | None, ...] | None:
    """The strategy's score of each cell 1..9 for `player` on `code` (None for a cell not legal),
    higher is better for `player`; None when the strategy keeps no ranking of its own.

    A strategy may offer `scores(code, player)` (Q table: the row's values; minimax: the game value
    of each move); otherwise its `distribution` (the chance it plays each cell) is its ranking.
    """
    from swarmplay_rt.game import board as b

    legal = b.LEGAL_INDICES[code]
    if not legal:
        return None
    if isinstance(strategy, RanksMoves):
        return strategy.scores(code, player)
    if not isinstance(strategy, PlaysByChance):
        return None
    chances = dict(strategy.distribution(code, player))
    return tuple(float(chances.get(i + 1, 0.0)) if i in legal else None for i in range(b.N_CELLS))


_POLICY_CACHE: dict[Path, tuple[float, Policy]] = {}


def _cached_policy(path: str | Path | None) -> Policy:
    resolved = (default_policy_path() if path is None else Path(path)).resolve()
    try:
        mtime = resolved.stat().st_mtime
    except OSError:
        return load_policy(resolved)  # raises InputError with the reason
    cached = _POLICY_CACHE.get(resolved)
    if cached is not None and cached[0] == mtime:
        return cached[1]
    policy = load_policy(resolved)
    _POLICY_CACHE[resolved] = (mtime, policy)
    return policy


def make_strategy(
    name: str, *, seed: int, policy: str | Path | Policy | None = None, **options: object
) -> Strategy:
    """Build the strategy called `name` (one of STRATEGY_NAMES), seeded.

    `policy` (for "rl" and "adaptive"): a path to a policy file, an already loaded Policy, or None
    for the shipped `policy.npz`. Extra `options` go to the strategy's constructor (adaptive: see
    `AdaptiveStrategy`; ib: `random_factor`, the reading of the paper's random factor).
    """
    from swarmplay_rt.strategy.adaptive import AdaptiveStrategy
    from swarmplay_rt.strategy.improved_basic import ImprovedBasic
    from swarmplay_rt.strategy.minimax import MinimaxStrategy
    from swarmplay_rt.strategy.simple import PolicyStrategy, RandomStrategy

    if name not in STRATEGY_NAMES:
        raise InputError(f"unknown strategy '{name}'; choose one of {', '.join(STRATEGY_NAMES)}")
    if options and name not in ("adaptive", "ib"):
        raise InputError(f"strategy '{name}' takes no options (got {', '.join(sorted(options))})")
    if name == "ib":
        unknown = sorted(set(options) - {"random_factor"})
        if unknown:
            raise InputError(f"strategy 'ib' takes only random_factor (got {', '.join(unknown)})")
        return ImprovedBasic(seed=seed, **options)  # type: ignore[arg-type]
    if name == "minimax":
        return MinimaxStrategy(seed=seed)
    if name == "random":
        return RandomStrategy(seed=seed)
    loaded = policy if isinstance(policy, Policy) else _cached_policy(policy)
    if name == "rl":
        return PolicyStrategy(loaded, seed=seed)
    return AdaptiveStrategy(loaded, seed=seed, **options)  # type: ignore[arg-type]
