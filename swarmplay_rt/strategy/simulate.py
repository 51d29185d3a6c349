"""Game-level simulation: one strategy for the drones against one for the human, no flight."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Literal

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.base import Strategy

FirstMoverMode = Literal["drones", "human", "alternate"]


def play_game(drones: Strategy, human: Strategy, first_mover: str) -> tuple[str, list[int]]:
    """Play one game from the empty board; return (outcome, cells in order). Both sides observe it."""
    code = 0
    player = b.DRONE if first_mover == "drones" else b.HUMAN
    moves: list[int] = []
    while not b.TERMINAL_LIST[code]:
        mover = drones if player == b.DRONE else human
        cell = mover.choose(code, player)
        code = b.play(code, cell, player)
        moves.append(cell)
        player = -player
    result = b.outcome(code)
    assert result is not None
    drones.observe_game(result)
    human.observe_game(result)
    return result, moves


def first_movers(mode: FirstMoverMode, games: int) -> Iterator[str]:
    for i in range(games):
        if mode == "alternate":
            yield "drones" if i % 2 == 0 else "human"
        else:
            yield mode


def play_session(
    drones: Strategy, human: Strategy, games: int, first_mover: FirstMoverMode = "alternate"
) -> dict[str, int]:
    """Play `games` games in a row; return the outcome counts."""
    counts = {"drones": 0, "human": 0, "draw": 0}
    for fm in first_movers(first_mover, games):
        outcome, _ = play_game(drones, human, fm)
        counts[outcome] += 1
    return counts
