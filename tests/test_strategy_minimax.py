"""Minimax reference: game values, perfect play for both sides, the documented tie-break."""

from __future__ import annotations

import pytest

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import minimax as m
from swarmplay_rt.strategy.evaluate import exhaustive_adversary, outcome_probabilities, uniform_random


def test_the_empty_board_is_a_draw_and_every_opening_draws() -> None:
    assert m.value(0, 1) == 0 and m.value(0, -1) == 0
    assert m.optimal_cells(0, 1) == tuple(range(1, 10))


def test_known_positions() -> None:
    # X on 1 and 2, O on 4 and 5, X to move: X wins at once
    code = b.encode([1, 1, 0, -1, -1, 0, 0, 0, 0])
    assert m.value(code, 1) == 1 and m.best_cell(code, 1) == 3
    # same board, O to move: O wins at 6
    assert m.value(code, -1) == -1 and m.best_cell(code, -1) == 6
    # X took a corner, O answered on an edge next to it: X can force a win
    code = b.encode([1, -1, 0, 0, 0, 0, 0, 0, 0])
    assert m.value(code, 1) == 1


@pytest.mark.parametrize("first_mover", ["drones", "human"])
def test_minimax_never_loses_as_the_drones(first_mover: str) -> None:
    s = m.MinimaxStrategy()
    assert not exhaustive_adversary(s.choose, first_mover).human_can_force_win  # type: ignore[arg-type]


def test_expectations_against_a_random_opponent_follow_the_tie_break() -> None:
    s = m.MinimaxStrategy()
    first = outcome_probabilities(s.distribution, uniform_random, "drones")
    second = outcome_probabilities(s.distribution, uniform_random, "human")
    assert first.drones == pytest.approx(0.99479, abs=1e-4) and first.human == 0.0
    assert second.drones == pytest.approx(0.91640, abs=1e-4) and second.human == 0.0
    # perfect human play is the mirror image
    human = outcome_probabilities(uniform_random, s.distribution, "human")
    assert human.human == pytest.approx(first.drones)


def test_best_cell_is_always_optimal_and_legal() -> None:
    for code in range(0, b.N_CODES, 5):
        if b.TERMINAL[code]:
            continue
        for player in (1, -1):
            cell = m.best_cell(code, player)
            assert cell in b.legal_cells(code)
            assert cell in m.optimal_cells(code, player)
