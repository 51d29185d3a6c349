"""A simulated person who plays O by placing cards on the physical board (demos and tests).

The person listens to the cues like a visitor would (`cue(cue)`, a CuePort) and acts on the
physical board truth (`PhysicalBoard`), which the simulated camera renders; the match only learns
what the camera reads. Everything is seeded: same seed, same thinking times, same cards, same
mistakes.

- Skill: "random" (any free cell), "ib" (the Improved Basic rules, played as O), "perfect"
  (minimax), "learning" (starts random and plays more and more perfect moves game after game).
- A turn: think (uniform in think_s), reach over the cell (the hand is over the board, which the
  camera sees), drop the card at the end of reach_s, withdraw for withdraw_s.
- Mistakes: with probability mistake_rate a card goes onto an occupied cell (next to a drone);
  after the "fix the board" cue the person takes it back (again with the hand over the board), and
  plays properly on the next "your turn" cue.
- "Please clear the board": the person takes every card off, hand over the board meanwhile.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swarmplay_rt.game import board as rules
from swarmplay_rt.ports import Cue
from swarmplay_rt.units import NS_PER_S

SKILLS = ("random", "ib", "perfect", "learning")

Chooser = Callable[[int, int], int]  # (board code, player) -> cell 1..9


@dataclass(frozen=True, slots=True)
class HumanConfig:
    """How the simulated person behaves. Times in seconds."""

    skill: str = "ib"
    think_s: tuple[float, float] = (1.0, 3.0)
    reach_s: float = 0.5
    withdraw_s: float = 0.4
    react_s: tuple[float, float] = (0.3, 1.0)  # to a "fix the board" or "clear the board" cue
    clear_card_s: float = 0.4  # per card taken off the board
    mistake_rate: float = 0.0
    learning_games: int = 10  # games until the learning person plays perfectly

    def __post_init__(self) -> None:
        if self.skill not in SKILLS:
            raise ValueError(f"human skill must be one of {', '.join(SKILLS)}, not {self.skill!r}")


@dataclass(slots=True)
class PhysicalBoard:
    """What is really on the board, as the camera renders it.

    cards: cell -> (dx_m, dy_m, angle_rad) of each O card (slightly askew); hand_cell: the cell a hand
    is over (None when no hand is over the board). Drones are the simulation's business.
    """

    cards: dict[int, tuple[float, float, float]] = field(default_factory=dict)
    hand_cell: int | None = None


@dataclass(slots=True)
class _Action:
    t_ns: int
    kind: str  # "reach" (decide, then hand over the cell), "hand", "place", "remove", "withdraw"
    cell: int | None = None


class SimHuman:
    """The person. Step with `step(t_ns)` once per tick (before the match); give it the cues."""

    def __init__(
        self,
        rng: np.random.Generator,
        config: HumanConfig,
        board: PhysicalBoard,
        drone_cells: Callable[[], set[int]],
        choosers: dict[str, Chooser],
    ) -> None:
        self.rng = rng
        self.config = config
        self.board = board
        self._drone_cells = drone_cells
        self._choosers = choosers
        self._plan: list[_Action] = []
        self.games_seen = 0
        self.moves_made = 0
        self.mistakes_made = 0
        self._now_ns = 0
        self._misplaced: int | None = None

    # -- CuePort -----------------------------------------------------------------------------

    def cue(self, cue: Cue) -> None:
        t = max(cue.t_ns, self._now_ns)
        if cue.kind == "your_turn":
            self._plan_move(t)
        elif cue.kind == "fix_board":
            self._plan_fix(t)
        elif cue.kind == "clear_board":
            self._plan_clear(t)
        elif cue.kind == "result":
            self.games_seen += 1

    # -- time --------------------------------------------------------------------------------

    def step(self, t_ns: int) -> None:
        self._now_ns = t_ns
        plan = self._plan
        while plan and plan[0].t_ns <= t_ns:
            action = plan.pop(0)
            self._do(action)

    @property
    def busy(self) -> bool:
        return bool(self._plan)

    # -- planning ----------------------------------------------------------------------------

    def _seconds(self, span: tuple[float, float]) -> int:
        lo, hi = span
        return round(float(self.rng.uniform(lo, hi)) * NS_PER_S)

    def _physical_code(self) -> int:
        drones = self._drone_cells()
        cells = [0] * 9
        for c in drones:
            cells[c - 1] = 1
        for c in self.board.cards:
            cells[c - 1] = -1
        return rules.encode(cells)

    def _plan_move(self, t_ns: int) -> None:
        if any(a.kind in ("reach", "place") for a in self._plan):
            return  # a card is already on its way
        if self._plan:  # still busy (a correction in progress): the cue is heard, play afterwards
            t_ns = self._plan[-1].t_ns
        self._schedule(_Action(t_ns + self._seconds(self.config.think_s), "reach"))

    def _reach(self, t_ns: int) -> None:
        """Decide on what is on the board now (after thinking), then reach over that cell."""
        code = self._physical_code()
        legal = rules.legal_cells(code)
        if not legal:
            return
        cell = self._pick(code, legal)
        occupied = sorted(self._drone_cells())
        if occupied and self.config.mistake_rate > 0 and self.rng.random() < self.config.mistake_rate:
            cell = int(occupied[int(self.rng.integers(len(occupied)))])
            self.mistakes_made += 1
        self.board.hand_cell = cell
        t_place = t_ns + int(self.config.reach_s * NS_PER_S)
        t_gone = t_place + int(self.config.withdraw_s * NS_PER_S)
        self._schedule(_Action(t_place, "place", cell))
        self._schedule(_Action(t_gone, "withdraw"))

    def _schedule(self, action: _Action) -> None:
        bisect.insort_right(self._plan, action, key=lambda a: a.t_ns)

    def _pick(self, code: int, legal: tuple[int, ...]) -> int:
        skill = self.config.skill
        if skill == "learning":
            p_perfect = min(1.0, self.games_seen / max(1, self.config.learning_games))
            skill = "perfect" if self.rng.random() < p_perfect else "random"
        if skill == "random" or skill not in self._choosers:
            return int(legal[int(self.rng.integers(len(legal)))])
        cell = int(self._choosers[skill](code, rules.HUMAN))
        return cell if cell in legal else int(legal[0])

    def _plan_fix(self, t_ns: int) -> None:
        if self._misplaced is None or any(a.kind == "remove" for a in self._plan):
            return
        t_hand = t_ns + self._seconds(self.config.react_s)
        t_take = t_hand + int(self.config.reach_s * NS_PER_S)
        t_gone = t_take + int(self.config.withdraw_s * NS_PER_S)
        cell = self._misplaced
        for action in (
            _Action(t_hand, "hand", cell),
            _Action(t_take, "remove", cell),
            _Action(t_gone, "withdraw"),
        ):
            self._schedule(action)

    def _plan_clear(self, t_ns: int) -> None:
        t = t_ns + self._seconds(self.config.react_s)
        step = int(self.config.clear_card_s * NS_PER_S)
        for cell in sorted(self.board.cards):
            self._schedule(_Action(t, "hand", cell))
            t += step
            self._schedule(_Action(t, "remove", cell))
        self._schedule(_Action(t + int(self.config.withdraw_s * NS_PER_S), "withdraw"))

    def _do(self, action: _Action) -> None:
        board = self.board
        if action.kind == "reach":
            self._reach(action.t_ns)
        elif action.kind == "hand":
            board.hand_cell = action.cell
        elif action.kind == "withdraw":
            board.hand_cell = None
        elif action.kind == "place" and action.cell is not None:
            dx, dy = self.rng.normal(0.0, 0.01, size=2)
            angle = float(self.rng.normal(0.0, 0.1))
            board.cards[action.cell] = (float(dx), float(dy), angle)
            self.moves_made += 1
            if action.cell in self._drone_cells():
                self._misplaced = action.cell
        elif action.kind == "remove" and action.cell is not None:
            board.cards.pop(action.cell, None)
            if action.cell == self._misplaced:
                self._misplaced = None
