"""How fast the drones answer, on the simulated clock, over several seeded games: from the person's
hand leaving the board to the answering drone's touchdown (median <= 3.5 s, max <= 4.5 s), and
the "drone coming" cue at least 0.8 s before that drone lifts off (tools/response_breakdown.py
prints the same answers split into their stages)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.sim.human import HumanConfig
from swarmplay_rt.units import NS_PER_S

GAMES = 4
SEED = 4


@pytest.fixture(scope="module")
def answers():
    # The options of `swarmplay demo --games 4 --seed 4`.
    options = SimOptions(
        seed=SEED, games=GAMES, n_drones=5, human=HumanConfig(skill="ib", think_s=(0.5, 1.5))
    )
    world = build_sim_world(options)
    world.run()
    assert world.session.games_finished == GAMES
    assert world.summary()["collisions"] == 0
    return world.answers


@pytest.mark.slow  # four games: about 15 s of CPU
def test_the_warning_leads_every_lift_off_and_overlaps_the_confirmation(answers):
    assert len(answers) >= 8
    for a in answers:
        assert a.takeoff_ns - a.cued_ns >= 0.8 * NS_PER_S  # the warning is never cut short
        assert a.takeoff_ns >= a.confirmed_ns  # nothing flies on an unconfirmed board
        assert a.cued_ns <= a.confirmed_ns  # the cue goes out while the board is confirmed
    # The warning runs while the board is confirmed: lift-off comes well under the whole warning
    # after the confirmation.
    waits = [(a.takeoff_ns - a.confirmed_ns) / NS_PER_S for a in answers]
    assert np.median(waits) < 0.5


@pytest.mark.slow  # four games: about 15 s of CPU
def test_answers_land_within_3_5_s_median_and_4_5_s_max_of_the_hand_leaving(answers):
    response = np.array([(a.touchdown_ns - a.hand_left_ns) / NS_PER_S for a in answers])
    assert np.median(response) <= 3.5
    assert response.max() <= 4.5


@pytest.mark.slow  # ten games: about 30 s of CPU
def test_the_far_cells_seed_answers_in_time_over_ten_games():
    """`swarmplay demo --games 10 --seed 11`: its answers go to the far cells 3, 6 and 9 more often
    than other seeds' (the median was 3.61 s with the pads 1.22 m from them)."""
    options = SimOptions(seed=11, games=10, n_drones=5, human=HumanConfig(skill="ib", think_s=(0.5, 1.5)))
    world = build_sim_world(options)
    world.run()
    summary = world.summary()
    assert world.session.games_finished == 10 and summary["collisions"] == 0
    assert summary["response_s_p50"] <= 3.5 and summary["response_s_max"] <= 4.5
    assert summary["warning_lead_s_min"] >= 0.8
