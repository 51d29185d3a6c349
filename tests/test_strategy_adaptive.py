"""Adaptive play: the controller steers the human win rate of a session toward its target."""

from __future__ import annotations

import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.strategy import make_strategy
from swarmplay_rt.strategy.evaluate import outcome_probabilities
from swarmplay_rt.strategy.simulate import play_session


@pytest.mark.parametrize("skill", ["random", "ib", "minimax"])
@pytest.mark.parametrize("target", [0.2, 0.4])
def test_human_win_rate_lands_near_the_target_over_200_games(skill: str, target: float) -> None:
    drones = make_strategy("adaptive", seed=7, target_human_win_rate=target)
    human = make_strategy(skill, seed=21)
    counts = play_session(drones, human, 200, first_mover="alternate")
    assert sum(counts.values()) == 200
    assert abs(counts["human"] / 200 - target) <= 0.10


def test_weakness_moves_with_the_outcomes() -> None:
    drones = make_strategy("adaptive", seed=0, target_human_win_rate=0.3, initial_weakness=0.2)
    start = drones.weakness  # type: ignore[attr-defined]
    drones.observe_game("drones")
    assert drones.weakness > start  # type: ignore[attr-defined]
    for _ in range(20):
        drones.observe_game("human")
    assert drones.weakness == 0.0  # type: ignore[attr-defined]
    with pytest.raises(InputError):
        drones.observe_game("tie")


def test_zero_weakness_is_the_greedy_policy() -> None:
    drones = make_strategy("adaptive", seed=0, initial_weakness=0.0)
    rl = make_strategy("rl", seed=0)
    human = make_strategy("minimax", seed=0)
    p = outcome_probabilities(drones.distribution, human.distribution, "human")  # type: ignore[attr-defined]
    assert p.human == 0.0
    for code in (0, 1, 2 * 3**4):
        assert drones.choose(code, 1) == rl.choose(code, 1)
