"""The application layer: a rig is built, then watched and extended through hooks attached to it."""

from __future__ import annotations

import pytest

from swarmplay_rt.match.cues import RecordedCues


def test_hooks_attached_after_the_build_see_the_session_in_order(sim_rig) -> None:
    rig = sim_rig(seed=2)
    seen: list[str] = []
    ticks: list[int] = []
    cues = RecordedCues()
    rig.attach(cues=[cues], on_event=lambda name, session, match: seen.append(name))
    rig.add_stage("watch", lambda tick: ticks.append(tick.index))
    rig.run(max_ticks=200_000)
    assert rig.session.games_finished == 1
    assert "game_recorded" in seen and seen.index("start") < seen.index("game_recorded")
    assert cues.kinds() and ticks == list(range(len(ticks))) and len(ticks) == rig.loop.stats.ticks
    assert rig.loop.stats.stage_names[-1] == "watch"  # attached stages run after the rig's own
    assert rig.summary()["battery_swaps"] >= 0 and rig.landing_errors_m  # the rig's own hooks ran too


def test_a_stage_cannot_join_a_loop_that_has_run(sim_rig) -> None:
    rig = sim_rig(seed=3)
    rig.run(max_ticks=3)
    with pytest.raises(RuntimeError, match="after the loop has run"):
        rig.add_stage("late", lambda tick: None)
    with pytest.raises(ValueError, match="already in the loop"):
        sim_rig(seed=3).add_stage("flight", lambda tick: None)
