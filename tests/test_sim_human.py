"""The simulated person: think, reach, place, withdraw; mistakes and their correction; clearing."""

from __future__ import annotations

import numpy as np

from swarmplay_rt.ports import Cue
from swarmplay_rt.sim.human import HumanConfig, PhysicalBoard, SimHuman
from swarmplay_rt.units import NS_PER_MS as MS


def make(seed=0, drones=(), **config):
    board = PhysicalBoard()
    chosen = []

    def perfect(code, player):
        chosen.append(code)
        return 9 if 9 not in drones and 9 not in board.cards else 8

    human = SimHuman(
        np.random.default_rng(seed),
        HumanConfig(**{"think_s": (0.5, 0.5), "reach_s": 0.3, "withdraw_s": 0.2, **config}),
        board,
        lambda: set(drones),
        {"perfect": perfect, "ib": perfect},
    )
    return human, board, chosen


def run(human, board, until_ms, step_ms=10):
    timeline = []
    for t in range(0, until_ms, step_ms):
        human.step(t * MS)
        timeline.append((t, board.hand_cell, dict(board.cards)))
    return timeline


def test_a_turn_thinks_reaches_places_and_withdraws():
    human, board, _ = make(skill="perfect")
    human.cue(Cue(0, "your_turn", "Your turn"))
    timeline = run(human, board, 1200)
    hand_times = [t for t, hand, _ in timeline if hand is not None]
    assert hand_times[0] == 500 and hand_times[-1] < 1000  # 0.5 s thinking, 0.5 s over the board
    placed = next(t for t, _, cards in timeline if cards)
    assert placed == 800 and board.cards.keys() == {9}
    assert board.hand_cell is None and human.moves_made == 1


def test_a_second_cue_while_a_card_is_on_its_way_is_ignored():
    human, board, _ = make(skill="perfect")
    human.cue(Cue(0, "your_turn", "Your turn"))
    human.cue(Cue(100 * MS, "your_turn", "Your turn"))
    run(human, board, 3000)
    assert len(board.cards) == 1


def test_mistake_goes_onto_a_drone_cell_and_is_taken_back_after_the_fix_cue():
    human, board, _ = make(skill="perfect", drones=(5,), mistake_rate=1.0)
    human.cue(Cue(0, "your_turn", "Your turn"))
    run(human, board, 1200)
    assert board.cards.keys() == {5} and human.mistakes_made == 1
    human.cue(Cue(1200 * MS, "fix_board", "Fix board"))
    for t in range(1200, 4000, 10):
        human.step(t * MS)
    assert board.cards == {} and board.hand_cell is None


def test_clear_board_takes_every_card_off_with_the_hand_over_the_board():
    human, board, _ = make()
    board.cards.update({1: (0.0, 0.0, 0.0), 5: (0.0, 0.0, 0.0), 9: (0.0, 0.0, 0.0)})
    human.cue(Cue(0, "clear_board", "Please clear"))
    timeline = run(human, board, 4000)
    assert board.cards == {} and board.hand_cell is None
    assert any(hand is not None for _, hand, _ in timeline)


def test_same_seed_same_play():
    def play(seed):
        human, board, _ = make(seed=seed, skill="random", think_s=(0.2, 2.0))
        human.cue(Cue(0, "your_turn", "Your turn"))
        return run(human, board, 3000)

    assert play(3) == play(3)
    assert play(3) != play(4)


def test_learning_person_plays_perfectly_after_enough_games():
    human, board, chosen = make(skill="learning", learning_games=2)
    for _ in range(2):
        human.cue(Cue(0, "result", "Draw"))
    human.cue(Cue(0, "your_turn", "Your turn"))
    run(human, board, 1200)
    assert chosen and board.cards.keys() == {9}
