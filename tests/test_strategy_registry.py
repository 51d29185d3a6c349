"""The strategy registry and interface the match uses."""

from __future__ import annotations

import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import STRATEGY_NAMES, Strategy, make_strategy
from swarmplay_rt.strategy.simulate import play_game


@pytest.mark.parametrize("name", STRATEGY_NAMES)
def test_every_strategy_plays_legal_moves_for_both_sides(name: str) -> None:
    s = make_strategy(name, seed=3)
    assert isinstance(s, Strategy)
    assert s.name == name
    for code in range(0, b.N_CODES, 11):
        if b.TERMINAL[code]:
            continue
        for player in (1, -1):
            assert s.choose(code, player) in b.legal_cells(code)
    opponent = make_strategy("random", seed=4)
    for k in range(20):
        outcome, _moves = play_game(s, opponent, "drones" if k % 2 else "human")
        assert outcome in ("drones", "human", "draw")


def test_seeded_strategies_repeat() -> None:
    for name in ("ib", "random", "adaptive"):
        a, c = make_strategy(name, seed=9), make_strategy(name, seed=9)
        opp_a, opp_c = make_strategy("random", seed=1), make_strategy("random", seed=1)
        assert [play_game(a, opp_a, "drones") for _ in range(10)] == [
            play_game(c, opp_c, "drones") for _ in range(10)
        ]


def test_rl_and_minimax_never_lose_to_each_other() -> None:
    rl, mm = make_strategy("rl", seed=0), make_strategy("minimax", seed=0)
    for fm in ("drones", "human"):
        assert play_game(rl, mm, fm)[0] == "draw"
        assert play_game(mm, rl, fm)[0] == "draw"


def test_unknown_names_and_bad_options_are_refused(tmp_path) -> None:
    with pytest.raises(InputError, match="unknown strategy"):
        make_strategy("genius", seed=0)
    with pytest.raises(InputError, match="no options"):
        make_strategy("minimax", seed=0, temperature=2)
    with pytest.raises(InputError, match="only random_factor"):
        make_strategy("ib", seed=0, temperature=2)
    with pytest.raises(InputError, match="not found"):
        make_strategy("rl", seed=0, policy=tmp_path / "none.npz")
