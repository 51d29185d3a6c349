"""When a new person has come to the board: the adaptive strategy starts afresh for each visitor.

A session's games are one visitor's until one of these says otherwise:
- the person was waited for longer than `gap_s` (the attract screen with nobody placing a card, a
  person's turn or a pause nobody resolved) before the next card was placed: whoever places it is
  taken for a new visitor, and the strategy forgets the last one before the drones' reply;
- a game ended without a result (abandoned, out of service, interrupted): the next game is a new
  visitor's;
- a study's next participant starts (game p N + 1 with N `games_per_visitor` games each);
- the operator says so: `new_visitor()`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from swarmplay_rt.match.match import Match, Phase
from swarmplay_rt.match.session import Session
from swarmplay_rt.strategy.adaptive import AdaptiveStrategy
from swarmplay_rt.units import NS_PER_S

VISITOR_GAP_S = 60.0  # the default of SimOptions.visitor_gap_s: a person thinks seconds, not a minute
_WAITING_PHASES = (Phase.ATTRACT, Phase.HUMAN_TURN, Phase.PAUSED)
_OTHER_PHASES = tuple(p for p in Phase if p not in _WAITING_PHASES)
_RESULTS = ("drones", "human", "draw")


class VisitorWatch:
    """Session events in, `new_visitor()` calls on the session's adaptive strategies out."""

    def __init__(
        self, now_ns: Callable[[], int], gap_s: float = VISITOR_GAP_S, games_per_visitor: int | None = None
    ) -> None:
        self._now_ns = now_ns
        self._games_per_visitor = games_per_visitor
        self._gap_ns = round(gap_s * NS_PER_S)
        self._waiting_since: int | None = None
        self._strategies: list[AdaptiveStrategy] = []
        self.visitors = 1

    def on_event(self, name: str, session: Session, match: Match) -> None:
        strategy: Any = session.strategy(match.strategy_name)
        if isinstance(strategy, AdaptiveStrategy) and strategy not in self._strategies:
            self._strategies.append(strategy)
        now = self._now_ns()
        if name in _WAITING_PHASES:
            if self._waiting_since is None:  # a pause inside a turn keeps the turn's start
                self._waiting_since = now
        elif name in _OTHER_PHASES:
            self._waiting_since = None  # the drones' turn, the end of a game: nobody is waited for
        elif name == "human_move":
            if self._waiting_since is not None and now - self._waiting_since > self._gap_ns:
                self.new_visitor()
            self._waiting_since = None
        elif self._visit_ends(name, match):
            self.new_visitor()

    def _visit_ends(self, name: str, match: Match) -> bool:
        """A game without a result was recorded, or a study's next participant starts a game."""
        if name == "game_recorded":
            return match.outcome not in _RESULTS
        n = self._games_per_visitor
        return name == "start" and n is not None and match.game > 1 and (match.game - 1) % n == 0

    def new_visitor(self) -> None:
        """A new person: every adaptive strategy of the session starts again from its prior."""
        self.visitors += 1
        for strategy in self._strategies:
            strategy.new_visitor()
