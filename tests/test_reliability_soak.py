"""A shortened soak: a simulated kiosk session of tens of games with faults sprinkled in keeps its
memory flat, its loop steady on the simulated clock, and records every game (the full 500-game
soak is `python tools/soak.py`, its figures in RELIABILITY.md)."""

from __future__ import annotations

import pytest

from swarmplay_rt.faults.soak import run_soak
from swarmplay_rt.match.records import read_records

pytestmark = pytest.mark.slow  # about a minute on two cores

GAMES = 24
# After warm-up the bounded buffers (the simulated radio's parameter log, the injector's event
# windows) are full; what is left is the young generation between two collections and a record or so
# per game (the session's per-game counters).
OBJECT_BOUND = 1_500


@pytest.fixture(scope="module")
def soak(tmp_path_factory):
    path = tmp_path_factory.mktemp("soak") / "games.jsonl"
    return run_soak(GAMES, seed=1, records_path=path, fault_gap_s=(10.0, 30.0), warm_up_games=12), path


def test_every_game_is_recorded_and_nothing_is_lost(soak):
    result, path = soak
    assert result["games"] == GAMES
    read = read_records(path)
    assert len(read.records) == GAMES and read.truncated_lines == []
    assert [r["game"] for r in read.records] == list(range(1, GAMES + 1))
    assert result["records_lost"] == 0 and result["records_dropped"] == 0


def test_faults_are_survived_safely(soak):
    result, _ = soak
    assert result["faults_fired"] >= 15
    assert result["faults_failed"] == []
    assert result["collisions"] == 0 and result["geofence_violations"] == 0 and result["stage_faults"] == 0


def test_memory_stays_flat(soak):
    memory = soak[0]["memory"]
    assert memory["objects_growth"] < OBJECT_BOUND, memory
    assert memory["objects_max"] - memory["objects_after_warm_up"] < OBJECT_BOUND, memory
    assert memory["rss_growth_kb"] < 64 * 1024, memory


def test_the_loop_stays_steady_on_the_simulated_clock(soak):
    result = soak[0]
    loop = result["loop"]
    slow = result["faults_by_name"]["slow_turn_work"][0]
    # Deadline misses come only from the turn-boundary work made slow on purpose (5 per fault).
    assert loop["deadline_misses"] <= 5 * slow + 1, loop
    assert loop["overruns_per_game_max"] <= 5, loop
