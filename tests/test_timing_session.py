"""Timing analysis of whole simulated sessions, against the simulated clock (never the wall clock)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pytest

from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.ports import SetpointMode
from swarmplay_rt.sim.human import HumanConfig

PERIOD_NS = 10_000_000
WARNING_NS = 800_000_000  # the "drone coming" cue comes at least this long before the lift-off
FAST_HUMAN = HumanConfig(skill="ib", think_s=(0.2, 0.6), react_s=(0.2, 0.4))
CAPACITY = 40_000


@dataclass
class Probe:
    """Per-tick record taken as the last stage: what the loop did, what the world truly was."""

    n: int
    index: np.ndarray = field(init=False)
    start_ns: np.ndarray = field(init=False)
    deadline_ns: np.ndarray = field(init=False)
    mode: np.ndarray = field(init=False)
    airborne: np.ndarray = field(init=False)
    count: int = 0
    # (t_ns, a drone was airborne, the match's latest reading showed a hand over the board)
    camera_requests: list[tuple[int, bool, bool]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.index = np.zeros(CAPACITY, dtype=np.int64)
        self.start_ns = np.zeros(CAPACITY, dtype=np.int64)
        self.deadline_ns = np.zeros(CAPACITY, dtype=np.int64)
        self.mode = np.zeros((CAPACITY, self.n), dtype=np.int8)
        self.airborne = np.zeros((CAPACITY, self.n), dtype=bool)

    def trim(self) -> None:
        for name in ("index", "start_ns", "deadline_ns", "mode", "airborne"):
            setattr(self, name, getattr(self, name)[: self.count])


def run_session(
    *,
    seed: int,
    games: int,
    first_mover: str = "alternate",
    slow_lookup_ns: int = 0,
    slow_frame_ns: int = 0,
    strategy: str = "ib",
    stop_after_ticks: int | None = None,
):
    probe = Probe(5)
    holder: dict = {}

    def probe_stage(tick) -> None:
        world = holder["world"]
        i = probe.count
        probe.index[i] = tick.index
        probe.start_ns[i] = tick.start_ns
        probe.deadline_ns[i] = tick.deadline_ns
        probe.mode[i] = world.context.setpoints.mode
        probe.airborne[i] = world.sim.airborne
        probe.count += 1
        if stop_after_ticks is not None and probe.count == stop_after_ticks:
            world.session.request_stop()

    world = build_sim_world(
        SimOptions(seed=seed, games=games, first_mover=first_mover, strategy=strategy, human=FAST_HUMAN),
        extra_stages=[("probe", probe_stage)],
    )
    holder["world"] = world
    camera, clock, sim = world.camera, world.clock, world.sim
    original_request = camera.request

    def request() -> None:
        match = world.session.match
        hand = bool(match is not None and match.hand_over_board)
        probe.camera_requests.append((clock.now_ns(), bool(sim.airborne.any()), hand))
        if slow_frame_ns:
            clock.advance(slow_frame_ns)
        original_request()

    camera.request = request
    if slow_lookup_ns:
        session = world.session
        original_factory = session._strategy_factory

        def slow_factory(name):
            strategy = original_factory(name)
            original_choose = strategy.choose

            def choose(code, player):
                clock.advance(slow_lookup_ns)  # a lookup that costs 35 ms of (simulated) CPU
                return original_choose(code, player)

            strategy.choose = choose
            return strategy

        session._strategy_factory = slow_factory
    world.run(max_ticks=CAPACITY)
    probe.trim()
    return world, probe


@pytest.fixture(scope="module")
def normal():
    return run_session(seed=5, games=2)


def test_session_completes_safely(normal):
    world, _ = normal
    s = world.summary()
    assert s["games"] == 2 and sum(s["outcomes"].values()) == 2
    assert s["collisions"] == 0 and s["geofence_violations"] == 0
    assert s["stage_faults"] == 0 and not s["out_of_service"]
    assert s["max_landing_error_m"] < 0.05


def test_ticks_exactly_every_10_ms_with_no_overrun(normal):
    world, probe = normal
    assert world.loop.stats.overruns == 0 and world.loop.stats.skipped_ticks == 0
    k = np.arange(probe.count)
    assert np.array_equal(probe.index, k)
    assert np.array_equal(probe.deadline_ns, probe.deadline_ns[0] + k * PERIOD_NS)
    assert np.array_equal(probe.start_ns, probe.deadline_ns)


def test_frames_and_lookups_only_at_turn_boundaries(normal):
    world, probe = normal
    assert probe.camera_requests, "the board was never looked at"
    assert not any(airborne for _, airborne, _ in probe.camera_requests), (
        "a frame was taken while a drone flew"
    )
    for counters in world.session.counters_per_game:
        assert counters["lookups"] == counters["drone_moves"] > 0
        assert counters["frames_while_flying"] == 0
    times = np.array([t for t, _, _ in probe.camera_requests])
    hand = np.array([h for _, _, h in probe.camera_requests])
    config = world.options.match
    # One frame per interval; after a frame showing a hand over the board, the shorter one.
    limit = np.where(hand[1:], config.hand_camera_interval_ns, config.camera_interval_ns)
    assert np.all(np.diff(times) >= limit)
    assert hand.any() and np.any(np.diff(times)[hand[1:]] < config.camera_interval_ns)


def test_every_flying_drone_gets_a_setpoint_in_every_tick(normal):
    _, probe = normal
    for d in range(probe.n):
        fly = np.flatnonzero(probe.mode[:, d] == SetpointMode.FLY)
        assert fly.size, f"drone {d + 1} never flew"
        # while truly airborne (down to the last millimetre after motors-off) it is never silent
        airborne = probe.airborne[:, d]
        assert np.all(probe.mode[airborne, d] != SetpointMode.SILENT)
        # from its first take-off setpoint to motors-off, never a silent tick
        first, last_off = fly[0], fly[-1]
        after = np.flatnonzero(probe.mode[last_off:, d] == SetpointMode.MOTORS_OFF)
        assert after.size, f"drone {d + 1} never got its motors-off setpoint"
        span = probe.mode[first : last_off + after[0] + 1, d]
        assert np.all(span != SetpointMode.SILENT)


def test_takeoff_follows_a_confirmed_human_move_after_the_warning_and_no_later(normal):
    """The "drone coming" cue goes out while the move is still being confirmed; the answering drone
    lifts off only once the move is confirmed and the warning has had its lead time, within a tick
    or so of the later of the two: the warning is never cut short, the answer never delayed beyond
    it, and nothing flies on an unconfirmed board."""
    world, probe = normal
    records = world.records.records
    answers = {a.confirmed_ns: a for a in world.answers}
    checked = early = 0
    for record in records:
        moves = record["moves"]
        for human, drone in itertools.pairwise(moves):
            if human["player"] != "human" or drone["player"] != "drones":
                continue
            confirmed_ns = round(human["t_s"] * 1e9) + _game_start_ns(world, record)
            d = drone["drone"] - 1
            tick = int(np.searchsorted(probe.start_ns, confirmed_ns))
            assert not np.any(probe.mode[max(tick - 100, 0) : tick, d] == SetpointMode.FLY)
            first_fly = tick + int(np.argmax(probe.mode[tick:, d] == SetpointMode.FLY))
            lift_ns = int(probe.start_ns[first_fly])
            answer = min(answers.values(), key=lambda a: abs(a.confirmed_ns - confirmed_ns))
            assert abs(answer.confirmed_ns - confirmed_ns) <= PERIOD_NS
            assert lift_ns - answer.cued_ns >= WARNING_NS
            due_ns = max(confirmed_ns, answer.cued_ns + WARNING_NS)
            assert due_ns <= lift_ns <= due_ns + 3 * PERIOD_NS, (lift_ns, due_ns)
            early += answer.cued_ns < confirmed_ns
            checked += 1
    assert checked >= 3
    assert early >= checked - 1  # the warning overlaps the confirmation


def _game_start_ns(world, record) -> int:
    return round(record["start_s"] * 1e9)


def test_slow_turn_boundary_work_counts_as_overruns_and_leaves_flight_safe():
    world, probe = run_session(
        seed=6, games=1, first_mover="human", slow_lookup_ns=35_000_000, slow_frame_ns=15_000_000
    )
    stats = world.loop.stats
    lookups = world.session.counters_per_game[0]["lookups"]
    assert stats.overruns >= lookups > 0
    assert stats.skipped_ticks >= 3 * lookups
    s = world.summary()
    assert s["games"] == 1 and s["collisions"] == 0 and s["geofence_violations"] == 0
    # the setpoint stream to flying drones has no gap: consecutive ticks while anything flies
    flying = (probe.mode == SetpointMode.FLY).any(axis=1)
    gaps = np.diff(probe.start_ns[flying])
    runs = np.diff(np.flatnonzero(flying))
    assert np.all(gaps[runs == 1] == PERIOD_NS)


def test_same_seed_same_records_and_telemetry():
    a, _ = run_session(seed=11, games=1, first_mover="drones")
    b, _ = run_session(seed=11, games=1, first_mover="drones")
    assert a.records.text() == b.records.text()
    assert a.telemetry.to_bytes() == b.telemetry.to_bytes()
    c, _ = run_session(seed=12, games=1, first_mover="drones")
    assert c.records.text() != a.records.text()


def test_stop_lands_every_flying_drone_and_records_the_interrupted_game():
    world, probe = run_session(seed=7, games=3, first_mover="drones", stop_after_ticks=150)
    assert world.session.done
    assert not world.sim.airborne.any()
    assert not world.flight.any_flying()
    assert world.records.records[-1]["outcome"] == "interrupted"
    assert probe.mode[-1].tolist().count(SetpointMode.FLY) == 0
