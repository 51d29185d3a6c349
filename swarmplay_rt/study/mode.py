"""Study mode in the kiosk: who plays which strategy, and when the survey is asked.

Participant p (0-based) plays games p*N+1 .. p*N+N of the session (N = `matches`, default 2, as in
the paper) with the strategy of their group; the kiosk alternates the first mover game by game, so
with N = 2 everyone meets the drones first once and starts once. After a participant's last game
the survey desk opens one survey for those games. Outside study mode (`--surveys` alone) N is 1 and
the strategy is the kiosk's: the survey follows every game.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from swarmplay_rt.study.assign import DEFAULT_GROUPS, GroupAssignment
from swarmplay_rt.study.records import PlayedGame

PLANNED_PARTICIPANTS = 5000
"""Participants written into the strategy schedule when the kiosk runs on (it repeats after them)."""


@dataclass
class StudyPlan:
    groups: tuple[str, ...] = DEFAULT_GROUPS
    matches: int = 2
    seed: int = 0
    assignment: GroupAssignment = field(init=False)

    def __post_init__(self) -> None:
        if self.matches < 1:
            raise ValueError("matches must be at least 1")
        self.assignment = GroupAssignment(self.groups, seed=self.seed)

    def participant_of(self, game: int) -> int:
        """The participant (0-based) of session game number `game` (1-based, as in the records)."""
        return (game - 1) // self.matches

    def begun_before(self, game: int) -> int:
        """How many participants had begun playing before game number `game` (1-based)."""
        return -(-(max(1, game) - 1) // self.matches)

    def strategy_schedule(self, games: int | None = None) -> str:
        """The session's strategy schedule: a comma list naming every game's strategy in turn."""
        participants = PLANNED_PARTICIPANTS if games is None else -(-games // self.matches)
        return ",".join(g for g in self.assignment.first(participants) for _ in range(self.matches))


class SurveyRounds:
    """The session hook that opens the survey after each participant's last game."""

    def __init__(
        self,
        desk: Any,
        *,
        matches: int = 1,
        plan: StudyPlan | None = None,
        tell: Callable[[str], None] | None = None,
    ) -> None:
        self.desk = desk
        self._tell = tell
        self.matches = plan.matches if plan is not None else matches
        self.plan = plan
        self._games: list[PlayedGame] = []
        self._participant: int | None = None
        self._played: Counter[str] = Counter()
        self._publish()

    def continue_from(self, next_game: int) -> None:
        """Carry on after a restart whose first game is `next_game` (the kiosk's, from the stored
        records and surveys): the study panel counts the participants begun before it."""
        if self.plan is not None:
            begun = self.plan.assignment.first(self.plan.begun_before(next_game))
            self._played = Counter(begun)
            self._publish()

    def on_event(self, name: str, session: Any, match: Any) -> None:
        if name == "start" and self.plan is not None and (match.game - 1) % self.matches == 0:
            self._played[self.plan.assignment.group_of(self.plan.participant_of(match.game))] += 1
            self._publish(match.game)
        if name != "game_recorded":
            return
        participant = (match.game - 1) // self.matches
        if participant != self._participant:
            self._games, self._participant = [], participant
        self._games.append(PlayedGame(match.game, match.strategy_name, match.first_mover, str(match.outcome)))
        if match.game % self.matches == 0:
            token = self.desk.open(self._games)
            if token is not None and self._tell is not None:
                games = ", ".join(
                    str(g.game) for g in self._games if g.outcome in ("drones", "human", "draw")
                )
                self._tell(f"survey open on the tablet for game(s) {games} ({match.strategy_name})")
            self._games = []
        self._publish(match.game)

    def _publish(self, game: int | None = None) -> None:
        """The operator page's study panel: participants per group so far (one dict swap)."""
        if self.plan is None:
            return
        self.desk.study_status = {
            "groups": {g: self._played[g] for g in self.plan.groups},
            "matches": self.plan.matches,
            "seed": self.plan.seed,
            "participant": None if game is None else self.plan.participant_of(game) + 1,
        }
