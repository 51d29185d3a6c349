"""Adaptive play in the simulated rig: the target reaches the strategy, a visitor's games carry the
controller's record, and a person who is waited for longer than the visitor gap is a new visitor."""

from __future__ import annotations

from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.app.visitors import VISITOR_GAP_S
from swarmplay_rt.sim.human import HumanConfig


def _rig(games: int, think_s: tuple[float, float], gap_s: float = VISITOR_GAP_S):
    return build_sim_world(
        SimOptions(
            visitor_gap_s=gap_s,
            seed=5,
            games=games,
            first_mover="human",
            strategy="adaptive",
            human_win_target=0.45,
            human=HumanConfig(skill="random", think_s=think_s),
        )
    )


def test_one_visitor_keeps_the_record_across_games() -> None:
    rig = _rig(2, (0.2, 0.4), gap_s=10.0)
    rig.run()
    strategy = rig.session.strategy("adaptive")
    assert strategy.target == 0.45  # type: ignore[attr-defined]
    assert rig.visitors is not None and rig.visitors.visitors == 1
    assert strategy.games == 2  # type: ignore[attr-defined]


def test_a_long_wait_for_the_person_starts_a_new_visitor() -> None:
    rig = _rig(1, (11.0, 12.0), gap_s=10.0)
    rig.run()
    strategy = rig.session.strategy("adaptive")
    # every card of this game came after more than the gap: each placed it as a new visitor
    # (a person opens and plays at least three cards), so the record holds only the game's end
    assert rig.visitors is not None and rig.visitors.visitors >= 4
    assert strategy.games == 1  # type: ignore[attr-defined]


def test_each_study_participant_is_a_new_visitor() -> None:
    rig = build_sim_world(
        SimOptions(
            seed=6,
            games=3,
            strategy="adaptive",
            games_per_visitor=2,
            human=HumanConfig(skill="ib", think_s=(0.2, 0.4)),
        )
    )
    rig.run()
    strategy = rig.session.strategy("adaptive")
    assert rig.visitors is not None and rig.visitors.visitors == 2
    assert strategy.games == 1  # type: ignore[attr-defined]  # the second participant's first game
