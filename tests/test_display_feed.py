"""The loop's side of the display: when snapshots are published, how they are numbered, and the
session view on a simulated rig."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pytest

from swarmplay_rt.display.feed import DisplayFeed
from swarmplay_rt.display.snapshot import DisplaySnapshot
from swarmplay_rt.ports import Cue

MS = 1_000_000


@dataclass
class _Tick:
    start_ns: int


class _Sink:
    def __init__(self) -> None:
        self.published: list[DisplaySnapshot] = []

    def publish(self, snapshot: DisplaySnapshot) -> None:
        self.published.append(snapshot)


def _run(feed: DisplayFeed, start_ms: int, stop_ms: int) -> None:
    for t_ms in range(start_ms, stop_ms, 10):
        feed.stage(_Tick(t_ms * MS))


def test_publishes_at_once_then_at_the_telemetry_rate() -> None:
    sink = _Sink()
    feed = DisplayFeed(sink, build=lambda t_ns: {"phase": "attract"}, telemetry_period_ns=500 * MS)
    _run(feed, 0, 2000)  # 2 s of loop time at 100 Hz
    assert [s.t_ns // MS for s in sink.published] == [0, 500, 1000, 1500]
    assert [s.seq for s in sink.published] == [1, 2, 3, 4]


def test_each_cue_is_published_on_the_next_tick_with_its_own_cue_seq() -> None:
    sink = _Sink()
    feed = DisplayFeed(sink, build=lambda t_ns: {}, telemetry_period_ns=10_000 * MS)
    feed.stage(_Tick(0))
    feed.cue(Cue(t_ns=5 * MS, kind="your_turn", text="Your turn"))
    feed.stage(_Tick(10 * MS))
    feed.stage(_Tick(20 * MS))  # nothing new: no publish
    feed.cue(Cue(t_ns=25 * MS, kind="drone_coming", text="Drone 2 is coming to cell 4", drone=2, cell=4))
    feed.stage(_Tick(30 * MS))
    assert [(s.t_ns // MS, s.cue_kind, s.cue_text, s.cue_seq) for s in sink.published] == [
        (0, None, None, 0),
        (10, "your_turn", "Your turn", 1),
        (30, "drone_coming", "Drone 2 is coming to cell 4", 2),
    ]


def test_a_change_of_the_key_publishes_at_once() -> None:
    sink = _Sink()
    board = [0] * 9
    feed = DisplayFeed(
        sink,
        build=lambda t_ns: {"board": tuple(board)},
        change_key=lambda t_ns: tuple(board),
        telemetry_period_ns=10_000 * MS,
    )
    _run(feed, 0, 100)
    board[4] = -1
    _run(feed, 100, 200)
    assert [(s.t_ns // MS, s.board[4]) for s in sink.published] == [(0, 0), (100, -1)]


def test_a_failing_builder_is_counted_never_raised_and_retried_later() -> None:
    sink = _Sink()
    calls: list[int] = []

    def build(t_ns: int) -> dict[str, Any]:
        calls.append(t_ns)
        if len(calls) == 1:
            raise RuntimeError("camera reading missing")
        return {}

    feed = DisplayFeed(sink, build=build, telemetry_period_ns=500 * MS)
    _run(feed, 0, 1000)
    assert feed.errors == 1
    assert [s.t_ns // MS for s in sink.published] == [500]


def test_nothing_is_published_before_a_builder_is_bound_but_cues_are_counted() -> None:
    sink = _Sink()
    feed = DisplayFeed(sink)
    feed.cue(Cue(t_ns=0, kind="start", text="Place an O card to start, or wait"))
    _run(feed, 0, 1000)
    assert sink.published == []
    feed.bind(lambda t_ns: {"phase": "attract"})
    feed.stage(_Tick(1000 * MS))
    assert [(s.seq, s.cue_kind, s.cue_seq) for s in sink.published] == [(1, "start", 1)]


def test_a_bad_period_is_refused() -> None:
    with pytest.raises(ValueError):
        DisplayFeed(_Sink(), build=lambda t_ns: {}, telemetry_period_ns=0)


def test_session_view_follows_the_start_of_a_simulated_game() -> None:
    from swarmplay_rt.display.session_view import SessionView
    from swarmplay_rt.match.wiring import SimOptions, build_sim_world

    sink = _Sink()
    feed = DisplayFeed(sink)
    world = build_sim_world(
        SimOptions(seed=2, games=1), extra_cues=[feed], extra_stages=[("display", feed.stage)]
    )
    view = SessionView(
        world.session, world.flight, link=lambda: world.context.link, loop_stats=lambda: world.loop.stats
    )
    feed.bind(view.fields, view.change_key)
    world.run(max_ticks=1400)  # 14 s: the drones' first two moves and the person's first
    assert feed.errors == 0
    snaps = sink.published
    assert [s.seq for s in snaps] == list(range(1, len(snaps) + 1))
    assert snaps[0].cue_kind == "start"
    assert {"drone_turn", "human_turn"} <= {s.phase for s in snaps}

    # Each drone move is announced with the heading highlighted, then its X appears there.
    comings = [s for s in snaps if s.cue_kind == "drone_coming" and s.phase == "drone_turn"]
    first_of_each = [s for i, s in enumerate(comings) if i == 0 or comings[i - 1].cue_seq != s.cue_seq]
    assert len(first_of_each) == 2
    for coming in first_of_each:
        assert coming.board[coming.heading_cell - 1] == 0
        assert coming.turn == "drones"
        assert coming.cue_text == f"Drone {coming.heading_drone} is coming to cell {coming.heading_cell}"
        landed = next(s for s in snaps if s.seq > coming.seq and s.heading_cell is None)
        assert landed.board[coming.heading_cell - 1] == 1
        assert landed.cue_kind == "your_turn" and landed.turn == "human"

    last = snaps[-1]
    assert len(last.drones) == world.options.n_drones
    assert all(math.isfinite(d.battery_v) and d.link_ok and d.position_m is not None for d in last.drones)
    assert all(d.mocap_age_ms < 100 for d in last.drones)
    assert last.loop.ticks > 0 and last.loop.max_ms >= last.loop.p99_ms >= last.loop.p50_ms > 0
    assert last.camera.cells is not None and len(last.camera.cells) == 9
    assert last.strategy and last.first_mover in ("human", "drones")


@dataclass
class _Fault:
    t_ns: int
    kind: str
    detail: str


class _Match:
    def __init__(self, game: int) -> None:
        self.game, self.first_mover, self.strategy_name = game, "human", "rl"
        self.board, self.heading, self.turn, self.phase = (0,) * 9, None, "human", "human_turn"
        self.code, self.hand_over_board, self.last_reading = 0, False, None
        self.faults: list[_Fault] = []
        self.moves = [object()] * 5
        self.finished, self.outcome, self.started_ns, self.result_ns = False, None, 0, None


class _Session:
    def __init__(self) -> None:
        self.match: _Match | None = _Match(1)
        self.tally = {"drones": 0, "human": 0, "draw": 0, "games": 0}
        self.games_finished = 0


class _Flight:
    n = 0


def test_session_view_keeps_the_last_faults_and_finished_games() -> None:
    from swarmplay_rt.display.session_view import SessionView

    session = _Session()
    view = SessionView(session, _Flight(), max_faults=2)
    first = session.match
    assert first is not None
    first.faults.append(_Fault(1_500_000_000, "hand", "a hand stayed over the board"))
    assert view.fields(0)["faults"] == ("game 1, 1.5 s: hand: a hand stayed over the board",)
    first.faults.append(_Fault(2_000_000_000, "illegal", "a card on cell 4, taken"))
    first.finished, first.outcome, first.result_ns = True, "human", 31_000_000_000
    session.match, session.games_finished = _Match(2), 1
    session.tally.update(human=1, games=1)
    fields = view.fields(0)
    assert fields["last_records"] == (
        {"game": 1, "outcome": "human", "first": "human", "strategy": "rl", "moves": 5, "game_s": 31.0},
    )
    assert fields["tally"]["games"] == 1
    assert len(fields["faults"]) == 2 and fields["faults"][-1].endswith("a card on cell 4, taken")
    assert view.fields(0)["faults"] == fields["faults"]  # each fault is listed once
