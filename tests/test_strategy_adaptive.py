"""Adaptive play: the exact model it aims with, the per-visitor controller, and the human win rate it
gives simulated people over several seeds and targets (the figures of docs/STRATEGY.md come from
tools/adaptive_play.py, which runs more of them)."""

from __future__ import annotations

import statistics

import numpy as np
import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import load_policy, make_strategy
from swarmplay_rt.strategy.adaptive import AdaptiveStrategy, check_human_win_target
from swarmplay_rt.strategy.adaptive_model import PEOPLE, WEAKNESSES, human_win_table
from swarmplay_rt.strategy.evaluate import outcome_probabilities, uniform_random
from swarmplay_rt.strategy.improved_basic import ImprovedBasic
from swarmplay_rt.strategy.minimax import MinimaxStrategy
from swarmplay_rt.strategy.simulate import first_movers, play_game, play_session

SEEDS = (0, 1, 2)


def _kind(perfect: float, ib: float, rand: float) -> int:
    return int(np.flatnonzero(np.all(np.isclose(PEOPLE, [perfect, ib, rand]), axis=1))[0])


@pytest.mark.parametrize("weakness", [0.5, 1.0, 1.5])
@pytest.mark.parametrize(
    ("kind", "person"),
    [
        ((1, 0, 0), MinimaxStrategy().distribution),
        ((0, 1, 0), ImprovedBasic().distribution),
        ((0, 0, 1), uniform_random),
    ],
)
def test_model_table_is_the_exact_expectation(weakness: float, kind: tuple, person) -> None:
    """The vectorised table against the recursive evaluator of `evaluate`, for both first movers
    (the human-first game is averaged over the person's opening)."""
    policy = load_policy()
    rows, table = human_win_table(policy.q)
    drones = AdaptiveStrategy(policy)
    drones.weakness = weakness
    column = int(np.flatnonzero(np.isclose(WEAKNESSES, weakness))[0])
    k = _kind(*kind)
    first = outcome_probabilities(drones.distribution, person, "drones").human
    assert table[rows[0], k, column] == pytest.approx(first, abs=1e-5)
    second = outcome_probabilities(drones.distribution, person, "human").human
    opening = sum(p * table[rows[b.POW3[c - 1] * 2], k, column] for c, p in person(0, b.HUMAN))
    assert opening == pytest.approx(second, abs=1e-5)


@pytest.mark.parametrize("skill", ["random", "ib", "minimax"])
@pytest.mark.parametrize("target", [0.1, 0.3, 0.6])
def test_one_person_100_games_within_10_points_every_seed(skill: str, target: float) -> None:
    for seed in SEEDS:
        drones = make_strategy("adaptive", seed=seed, target_human_win_rate=target)
        human = make_strategy(skill, seed=100 + seed)
        counts = play_session(drones, human, 100, first_mover="alternate")
        assert abs(counts["human"] / 100 - target) <= 0.10, (seed, counts)


@pytest.mark.parametrize("skill", ["random", "ib", "minimax"])
@pytest.mark.parametrize("target", [0.2, 0.5])
def test_visitors_of_four_games_within_10_points_over_seeds(skill: str, target: float) -> None:
    """100 games by 25 people of the same kind, four games each, afresh for each: the mean over the
    seeds lands within 10 points of the target."""
    rates = []
    for seed in SEEDS:
        drones = make_strategy("adaptive", seed=seed, target_human_win_rate=target)
        wins = 0
        for i, fm in enumerate(first_movers("alternate", 100)):
            if i % 4 == 0:
                drones.new_visitor()  # type: ignore[attr-defined]
                human = make_strategy(skill, seed=1000 * seed + i)
            outcome, _ = play_game(drones, human, fm)
            wins += outcome == "human"
        rates.append(wins / 100)
    assert abs(statistics.fmean(rates) - target) <= 0.10, rates


def test_a_new_visitor_starts_from_the_prior() -> None:
    drones = make_strategy("adaptive", seed=3, target_human_win_rate=0.4)
    fresh = make_strategy("adaptive", seed=4, target_human_win_rate=0.4)
    start_weakness = drones.weakness  # type: ignore[attr-defined]
    human = make_strategy("minimax", seed=0)
    play_session(drones, human, 3)
    assert drones.games == 3  # type: ignore[attr-defined]
    assert not np.allclose(drones.belief, fresh.belief)  # type: ignore[attr-defined]
    drones.new_visitor()  # type: ignore[attr-defined]
    assert (drones.games, drones.human_wins) == (0, 0)  # type: ignore[attr-defined]
    assert np.array_equal(drones.belief, fresh.belief)  # type: ignore[attr-defined]
    assert drones.weakness == start_weakness == fresh.weakness  # type: ignore[attr-defined]


def test_moves_teach_the_belief_which_person_plays() -> None:
    policy = load_policy()
    perfect_weight = PEOPLE[:, 0]
    for skill, expect_perfect in (("minimax", True), ("random", False)):
        drones = AdaptiveStrategy(policy, seed=1)
        prior_mean = float(drones.belief @ perfect_weight)
        play_session(drones, make_strategy(skill, seed=5), 2)
        mean = float(drones.belief @ perfect_weight)
        assert (mean > prior_mean + 0.2) if expect_perfect else (mean < prior_mean - 0.2)


def test_the_record_corrects_the_next_games_target() -> None:
    drones = make_strategy("adaptive", seed=0, target_human_win_rate=0.3)
    assert drones.game_target == pytest.approx(0.3)  # type: ignore[attr-defined]
    drones.observe_game("human")
    assert drones.game_target == 0.0  # type: ignore[attr-defined]  # 0.3 + 0.5 (0.3 - 1) < 0
    drones.observe_game("drones")
    drones.observe_game("draw")
    assert drones.game_target == pytest.approx(0.3 + 0.5 * (0.9 - 1))  # type: ignore[attr-defined]
    with pytest.raises(InputError):
        drones.observe_game("tie")


def test_zero_target_is_the_unbeatable_policy() -> None:
    drones = make_strategy("adaptive", seed=0, target_human_win_rate=0.0)
    rl = make_strategy("rl", seed=0)
    human = make_strategy("minimax", seed=0)
    for fm in ("drones", "human"):
        code = 0 if fm == "drones" else 2 * b.POW3[4]
        drones.choose(code, b.DRONE)  # aims the game: weakness 0
        assert drones.weakness == 0.0  # type: ignore[attr-defined]
        p = outcome_probabilities(drones.distribution, human.distribution, fm)  # type: ignore[attr-defined]
        assert p.human == 0.0
    for code in (0, 1, 2 * 3**4):
        assert drones.choose(code, 1) == rl.choose(code, 1)


def test_options_are_checked() -> None:
    with pytest.raises(InputError, match="target"):
        make_strategy("adaptive", seed=0, target_human_win_rate=1.5)
    with pytest.raises(InputError, match="prior"):
        make_strategy("adaptive", seed=0, prior=(1.0, 2.0))
    with pytest.raises(InputError, match="--strategy adaptive"):
        check_human_win_target(0.3, adaptive=False)
    with pytest.raises(InputError, match=r"0\.\.1"):
        check_human_win_target(-0.1, adaptive=True)
    check_human_win_target(None, adaptive=False)
