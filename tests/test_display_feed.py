"""The display feed on a simulated game: what each snapshot says, checked on the simulated clock."""

from __future__ import annotations

import itertools
import json

import pytest

from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.display.explain import move_reason, winning_line
from swarmplay_rt.display.feed import FLYING_PERIOD_NS, DisplayFeed
from swarmplay_rt.game import board as rules
from swarmplay_rt.sim.human import HumanConfig
from swarmplay_rt.units import NS_PER_MS


class _Recorder:
    def __init__(self) -> None:
        self.snaps: list = []

    def publish(self, snapshot) -> None:
        self.snaps.append(snapshot)


def _play(seed: int, *, base_tally=None, games: int = 1):
    recorder = _Recorder()
    feed = DisplayFeed(recorder, None, base_tally=base_tally)
    world = build_sim_world(
        SimOptions(seed=seed, games=games, human=HumanConfig(think_s=(0.2, 0.5), react_s=(0.1, 0.3))),
        extra_cues=[feed],
        on_event=feed.on_event,
        extra_stages=[("display", feed.stage)],
    )
    feed.attach(world)
    world.run()
    return world, recorder.snaps


@pytest.fixture(scope="module")
def game():
    return _play(6, base_tally={"drones": 2, "human": 3, "draw": 1, "games": 6})


def test_the_tally_counts_the_game_in_the_snapshot_that_carries_its_result(game) -> None:
    world, snaps = game
    (record,) = world.records.records
    decided = [s for s in snaps if s.outcome is not None]
    assert decided, "no snapshot carried the result"
    first = decided[0]
    before = {k: 0 for k in ("drones", "human", "draw", "games")}
    before.update({"drones": 2, "human": 3, "draw": 1, "games": 6})
    assert all(dict(s.tally) == before for s in snaps[: snaps.index(first)])
    expected = dict(before)
    expected[record["outcome"]] += 1
    expected["games"] += 1
    assert dict(first.tally) == expected
    assert all(dict(s.tally) == expected for s in decided)  # never counted twice after the clearing
    if record["outcome"] in ("drones", "human"):
        assert first.winning_line is not None
        values = [first.board[c - 1] for c in first.winning_line]
        assert len(set(values)) == 1 and values[0] != 0


def test_the_intention_is_shown_before_the_drone_lifts_off_and_then_taking_off(game) -> None:
    _, snaps = game
    comings = [i for i, s in enumerate(snaps) if s.cue_kind == "drone_coming" and s.heading_cell is not None]
    assert comings
    moves = {}
    for i in comings:
        moves.setdefault((snaps[i].heading_drone, snaps[i].heading_cell, snaps[i].cue_seq), []).append(
            snaps[i]
        )
    for (drone, cell, _), seen in moves.items():
        states = [s.heading_state for s in seen]
        # the cue's first snapshot names the drone and the cell; lift-off is shown when flight says so
        assert seen[0].cue_drone == drone and seen[0].cue_cell == cell
        assert states[0] in ("coming", "taking_off")
        assert "taking_off" in states
        first_up = states.index("taking_off")
        assert all(st == "coming" for st in states[:first_up])
        assert seen[first_up].drones[drone - 1].phase == "taking_off"


def test_positions_stream_at_10_hz_while_a_drone_flies(game) -> None:
    _, snaps = game
    flying = [s for s in snaps if any(d.phase in ("taking_off", "transit", "descending") for d in s.drones)]
    assert len(flying) > 50
    gaps = [b.t_ns - a.t_ns for a, b in itertools.pairwise(snaps) if a in flying]
    assert max(gaps) <= FLYING_PERIOD_NS + 10 * NS_PER_MS
    with_path = [s for s in flying if any(d.path_m for d in s.drones)]
    assert with_path, "no planned path while flying"
    assert snaps[-1].arena is not None and len(snaps[-1].arena["cells_m"]) == 9


def test_move_scores_are_the_strategys_at_each_decision(game) -> None:
    world, snaps = game
    (record,) = world.records.records
    drone_moves = [m for m in record["moves"] if m["player"] == "drones"]
    seen = {}
    for s in snaps:
        if s.cue_kind == "drone_coming" and s.move_scores is not None and s.heading_cell is not None:
            seen[s.cue_seq] = s
    assert len(seen) == len(drone_moves)
    for s, move in zip(seen.values(), drone_moves, strict=True):
        assert s.heading_cell == move["cell"]
        occupied = [i for i, v in enumerate(s.board) if v != 0]
        assert all(s.move_scores[i] is None for i in occupied)
        legal = [v for v in s.move_scores if v is not None]
        # greedy Q-table play: the cell played has the highest score
        assert s.move_scores[move["cell"] - 1] == max(legal)
        assert s.move_reason["cell"] == move["cell"]
    json.dumps(snaps[-1].to_json_dict(), allow_nan=False)


def test_reasons_and_winning_lines() -> None:
    code = rules.encode([1, 1, 0, -1, -1, 0, 0, 0, 0])
    assert move_reason(code, 3)["kind"] == "win"
    assert move_reason(code, 6) == {"kind": "block", "cell": 6, "line": [4, 5, 6], "line_kind": "row"}
    assert move_reason(0, 5)["kind"] == "opening"
    assert move_reason(rules.encode([0, 0, 0, 0, -1, 0, 0, 0, 0]), 1)["kind"] == "best"
    assert winning_line(rules.encode([-1, 1, 1, 0, -1, 1, 0, 0, -1])) == (1, 5, 9)
    assert winning_line(code) is None


def test_each_strategy_scores_the_free_cells_its_own_way() -> None:
    from swarmplay_rt.strategy.base import make_strategy, move_scores

    code = rules.encode([1, 1, 0, -1, -1, 0, 0, 0, 0])  # the drones can win on 3, must else block 6
    minimax = move_scores(make_strategy("minimax", seed=0), code, rules.DRONE)
    assert minimax[2] == 1.0 and minimax[6] == -1.0 and minimax[0] is None  # 7 lets the person win on 6
    ib = move_scores(make_strategy("ib", seed=0), code, rules.DRONE)
    assert ib[2] == 1.0 and ib[5] == 0.0
    rl = move_scores(make_strategy("rl", seed=0), code, rules.DRONE)
    assert rl[2] == max(v for v in rl if v is not None)
    assert move_scores(make_strategy("random", seed=0), code, rules.DRONE) is None
    assert (
        move_scores(make_strategy("minimax", seed=0), rules.encode([1, 1, 1, -1, -1, 0, 0, 0, 0]), 1) is None
    )
