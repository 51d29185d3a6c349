"""Game after game: who moves first and which strategy plays each game of a session."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from swarmplay_rt.game import board as rules


def first_mover_for(schedule: str, game_index: int) -> str:
    """Who starts game `game_index` (0-based): "alternate" starts with the drones."""
    if schedule == "alternate":
        return "drones" if game_index % 2 == 0 else "human"
    if schedule in rules.FIRST_MOVERS:
        return schedule
    raise ValueError(f"first mover must be alternate, human or drones, not {schedule!r}")


@dataclass(slots=True)
class StrategySchedule:
    """Which strategy plays game i. "alternate" switches between RL and IB every two games, so each
    strategy meets both first movers when the first mover alternates (the paper's study design)."""

    names: Sequence[str] = field(default_factory=lambda: ("rl",))
    games_per_block: int = 1

    @classmethod
    def parse(cls, schedule: str) -> StrategySchedule:
        if schedule == "alternate":
            return cls(("rl", "ib"), 2)
        if "," in schedule:
            return cls(tuple(s.strip() for s in schedule.split(",") if s.strip()), 1)
        return cls((schedule,), 1)

    def name_for(self, game_index: int) -> str:
        return self.names[(game_index // self.games_per_block) % len(self.names)]
