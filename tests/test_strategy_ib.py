"""Improved Basic (the paper's Algorithm 1): each rule, its randomness, and termination."""

from __future__ import annotations

from collections import Counter

import pytest

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.improved_basic import ImprovedBasic, rule_distribution
from swarmplay_rt.strategy.simple import RandomStrategy
from swarmplay_rt.strategy.simulate import play_game

X, H = 1, -1


def _code(cells: list[int]) -> int:
    return b.encode(cells)


def test_wins_when_a_line_can_be_completed() -> None:
    # drones hold 1, 2; the human holds 4, 5 and threatens 6: winning beats blocking
    code = _code([X, X, 0, H, H, 0, 0, 0, 0])
    ib = ImprovedBasic(seed=0)
    assert {ib.choose(code, X) for _ in range(50)} == {3}
    assert ib.last_rule == "win"


def test_blocks_the_human_line() -> None:
    code = _code([H, H, 0, 0, X, 0, 0, 0, X])  # human threatens 3; the drones cannot win
    ib = ImprovedBasic(seed=1)
    assert {ib.choose(code, X) for _ in range(50)} == {3}
    assert ib.last_rule == "block"


def test_plays_for_the_human_side_too() -> None:
    code = _code([X, X, 0, H, H, 0, 0, 0, 0])
    ib = ImprovedBasic(seed=0)
    assert ib.choose(code, H) == 6  # the human completes 4-5-6


def test_develop_is_half_two_in_a_row_half_random() -> None:
    code = _code([X, 0, 0, 0, H, 0, 0, 0, 0])  # drones may make two in row 1 or column 1
    _, branches = rule_distribution(code, X)
    assert branches[0] == ((2, 3, 4, 7), 0.5)
    assert branches[1] == ((2, 3, 4, 6, 7, 8, 9), 0.5)
    ib = ImprovedBasic(seed=3)
    counts = Counter(ib.choose(code, X) for _ in range(4000))
    assert set(counts) == {2, 3, 4, 6, 7, 8, 9}
    # exact law: cells of the two-in-a-row set get 1/8 + 1/14, the others 1/14
    assert counts[6] / 4000 == pytest.approx(1 / 14, abs=0.02)
    assert counts[2] / 4000 == pytest.approx(1 / 8 + 1 / 14, abs=0.025)


def test_opening_is_half_centre_half_random_and_can_pick_cell_1() -> None:
    ib = ImprovedBasic(seed=5)
    counts = Counter(ib.choose(0, X) for _ in range(4000))
    assert set(counts) == set(range(1, 10))  # cell 1 included
    assert counts[5] / 4000 == pytest.approx(0.5 + 0.5 / 9, abs=0.03)
    assert counts[1] / 4000 == pytest.approx(0.5 / 9, abs=0.02)
    dist = dict(ImprovedBasic().distribution(0, X))
    assert dist[5] == pytest.approx(0.5 + 1 / 18)
    assert sum(dist.values()) == pytest.approx(1.0)


def test_no_two_in_a_row_falls_back_to_the_strategic_move() -> None:
    code = _code([0, 0, 0, 0, H, 0, 0, 0, 0])  # drones second, no drone yet: centre taken -> corners
    _, branches = rule_distribution(code, X)
    assert branches[0] == ((1, 3, 7, 9), 0.5)


def test_any_free_cell_can_be_chosen_including_cell_1() -> None:
    code = _code([0, X, 0, 0, H, 0, 0, 0, 0])  # no threats: develop rule
    ib = ImprovedBasic(seed=7)
    seen = {ib.choose(code, H) for _ in range(2000)}
    assert seen == {1, 3, 4, 6, 7, 8, 9}


def test_same_seed_same_moves_and_games_terminate() -> None:
    a, c = ImprovedBasic(seed=11), ImprovedBasic(seed=11)
    games_a = [play_game(a, RandomStrategy(seed=k), "drones" if k % 2 else "human") for k in range(200)]
    games_c = [play_game(c, RandomStrategy(seed=k), "drones" if k % 2 else "human") for k in range(200)]
    assert games_a == games_c
    for outcome, moves in games_a:
        assert outcome in ("drones", "human", "draw")
        assert 5 <= len(moves) <= 9


def test_distribution_sums_to_one_on_every_reachable_board() -> None:
    ib = ImprovedBasic()
    for code in range(0, b.N_CODES, 3):
        if b.TERMINAL[code] or not b.REACHABLE_DRONES_FIRST[code]:
            continue
        player = b.to_move(code, "drones")
        dist = ib.distribution(code, player)
        assert sum(p for _, p in dist) == pytest.approx(1.0)
        assert all(c in b.legal_cells(code) for c, _ in dist)


def test_the_other_reading_of_the_random_factor_blocks_half_the_time() -> None:
    from swarmplay_rt.errors import InputError
    from swarmplay_rt.strategy import make_strategy

    code = _code([H, H, 0, 0, X, 0, 0, 0, X])  # the human threatens 3; the drones cannot win
    free = b.legal_cells(code)
    block = ImprovedBasic(random_factor="block")
    dist = dict(block.distribution(code, X))
    assert dist[3] == pytest.approx(0.5 + 0.5 / len(free))
    assert sum(dist.values()) == pytest.approx(1.0)
    assert set(dist) == set(free)
    assert dict(ImprovedBasic().distribution(code, X)) == {3: 1.0}  # the default always blocks
    drawn = Counter(block.choose(code, X) for _ in range(4000))
    assert 0.5 < drawn[3] / 4000 < 0.65
    with pytest.raises(InputError, match="random factor"):
        ImprovedBasic(random_factor="sometimes")
    assert make_strategy("ib", seed=0, random_factor="block").random_factor == "block"  # type: ignore[attr-defined]
    with pytest.raises(InputError):
        make_strategy("ib", seed=0, target_human_win_rate=0.3)


def test_exact_odds_of_both_readings_against_a_perfect_person() -> None:
    """The figures of docs/STRATEGY.md (tools/ib_readings.py): a perfect person who opens beats the
    default reading in 43.75% of games, the block reading in 79.5%; neither ever beats the person."""
    from swarmplay_rt.strategy.evaluate import outcome_probabilities
    from swarmplay_rt.strategy.minimax import MinimaxStrategy

    perfect = MinimaxStrategy().distribution
    develop = outcome_probabilities(ImprovedBasic().distribution, perfect, "human")
    block = outcome_probabilities(ImprovedBasic(random_factor="block").distribution, perfect, "human")
    assert develop.human == pytest.approx(0.4375, abs=5e-4)
    assert block.human == pytest.approx(0.795, abs=5e-3)
    assert develop.drones == block.drones == 0.0
