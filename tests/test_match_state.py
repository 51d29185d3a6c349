"""The match state machine against tiny fakes of the camera, reader, debouncer, flight and strategy."""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest

from swarmplay_rt.flight import DronePhase
from swarmplay_rt.game import board as rules
from swarmplay_rt.match.cues import RecordedCues
from swarmplay_rt.match.match import Match, MatchConfig, Phase, StrategySchedule, first_mover_for
from swarmplay_rt.ports import BoardReading, CameraFrame, CellState, DebounceResult, Verdict

TICK_NS = 10_000_000


@dataclass
class World:
    """The physical board: values per cell (0, +1, -1) and whether a hand is over it."""

    cells: list[int] = field(default_factory=lambda: [0] * 9)
    hand: bool = False
    log: list[tuple[int, str]] = field(default_factory=list)
    t_ns: int = 0


class FakeCamera:
    def __init__(self, world: World) -> None:
        self.world = world
        self.requests: list[int] = []
        self._frame: CameraFrame | None = None
        self._seq = 0

    def request(self) -> None:
        self.requests.append(self.world.t_ns)
        self._seq += 1
        self._frame = CameraFrame(self.world.t_ns, self._seq, (tuple(self.world.cells), self.world.hand))

    def latest(self) -> CameraFrame | None:
        return self._frame

    def close(self) -> None:
        pass


_STATE = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}


class FakeReader:
    def read(self, image):
        cells, hand = image
        return BoardReading(tuple(_STATE[c] for c in cells), (1.0,) * 9, hand)


class FakeDebouncer:
    """Two equal readings in a row confirm; one new O is a move, anything else different is illegal."""

    def __init__(self) -> None:
        self._last = None

    def reset(self) -> None:
        self._last = None

    def update(self, t_ns, reading, believed):
        if reading.hand_over_board:
            self._last = None
            return DebounceResult(Verdict.HAND_OVER_BOARD)
        values = reading.as_values()
        stable = values == self._last
        self._last = values
        diff = [i + 1 for i in range(9) if values[i] != believed[i]]
        if not diff:
            return DebounceResult(Verdict.CONSISTENT)
        if not stable:
            return DebounceResult(Verdict.WAITING)
        if len(diff) == 1 and believed[diff[0] - 1] == 0 and values[diff[0] - 1] == -1:
            return DebounceResult(Verdict.MOVE, cell=diff[0])
        return DebounceResult(Verdict.ILLEGAL, reason=f"cells {diff} do not match the game")


IN_FLIGHT = (DronePhase.TAKING_OFF, DronePhase.RETURNING, DronePhase.LANDING_IN_PLACE)


class FakeFlight:
    """A drone takes `flight_ticks` ticks from take-off to landing; the return takes as long.
    A FlightPort: phases are DronePhase members."""

    def __init__(self, world: World, n_drones: int = 5, flight_ticks: int = 30) -> None:
        self.world = world
        self.n = n_drones
        self.flight_ticks = flight_ticks
        self.phases = [DronePhase.ON_PAD] * n_drones
        self.cell_of: list[int | None] = [None] * n_drones
        self.takeoff_ns = np.zeros(n_drones, dtype=np.int64)
        self.rest_z_pad = np.zeros(n_drones)
        self.held = False
        self._until = [0] * n_drones
        self._target: list[int | None] = [None] * n_drones
        self.commands: list[tuple[int, str, int, int]] = []  # (t, what, drone, cell)
        self.warned: list[int] = []  # per fly command: when its "drone coming" cue was given

    def fly_to_cell(self, drone: int, cell: int, *, warned_ns: int | None = None) -> bool:
        self.commands.append((self.world.t_ns, "fly", drone, cell))
        self.warned.append(self.world.t_ns if warned_ns is None else warned_ns)
        self.world.log.append((self.world.t_ns, f"fly {drone} {cell}"))
        self.phases[drone] = DronePhase.TAKING_OFF
        self._until[drone] = self.world.t_ns + self.flight_ticks * TICK_NS
        self._target[drone] = cell
        return True

    def return_to_pad(self, drone: int) -> bool:
        if self.phases[drone] is not DronePhase.ON_PAD:
            self.phases[drone] = DronePhase.RETURNING
            self._until[drone] = self.world.t_ns + self.flight_ticks * TICK_NS
            self._target[drone] = None
            self.cell_of[drone] = None
        return True

    def return_all_to_pads(self) -> int:
        self.commands.append((self.world.t_ns, "return", -1, -1))
        sent = 0
        for d in range(self.n):
            if self.phases[d] is DronePhase.LANDED:
                self.return_to_pad(d)
                sent += 1
        return sent

    def land_in_place(self, drone: int) -> None:
        self.commands.append((self.world.t_ns, "land", drone, -1))
        self.phases[drone] = DronePhase.LANDING_IN_PLACE
        self._until[drone] = self.world.t_ns + 5 * TICK_NS
        self._target[drone] = 0

    def choose_drone_for_cell(self, cell: int, exclude=()) -> int | None:
        free = [d for d in range(self.n) if self.phases[d] is DronePhase.ON_PAD and d not in exclude]
        return free[0] if free else None

    def set_takeoff_hold(self, held: bool) -> None:
        self.held = held

    def phase(self, drone: int) -> DronePhase:
        return self.phases[drone]

    def flying(self, drone: int) -> bool:
        return self.phases[drone] in IN_FLIGHT

    def any_flying(self) -> bool:
        return any(self.flying(d) for d in range(self.n))

    def estimate(self, drone: int) -> np.ndarray:
        return np.zeros(3)

    def all_on_pads(self) -> bool:
        return all(p is DronePhase.ON_PAD for p in self.phases)

    def airborne(self) -> bool:
        return self.any_flying()

    def step(self, t_ns: int) -> None:
        for d in range(self.n):
            if self.phases[d] in IN_FLIGHT and t_ns >= self._until[d]:
                target = self._target[d]
                if target is None:
                    self.phases[d] = DronePhase.ON_PAD
                elif target == 0:
                    self.phases[d] = DronePhase.DOWN
                else:
                    self.phases[d] = DronePhase.LANDED
                    self.cell_of[d] = target
                    self.world.cells[target - 1] = 1
        if self.all_on_pads():
            self.world.cells = [c if c != 1 else 0 for c in self.world.cells]


class LowestCell:
    def __init__(self) -> None:
        self.lookups = 0
        self.observed: list[str] = []

    def choose(self, code: int, player: int) -> int:
        self.lookups += 1
        return rules.legal_cells(code)[0]

    def observe_game(self, outcome: str) -> None:
        self.observed.append(outcome)


class ScriptedHuman:
    """Plays the given cells in order, each `think_ticks` after the your_turn cue, with the hand over the
    board for two ticks around the drop; takes the cards off after the clear-board cue."""

    def __init__(self, world: World, cells: list[int], think_ticks: int = 20) -> None:
        self.world = world
        self.cells = list(cells)
        self.think_ticks = think_ticks
        self.plan: list[tuple[int, str, int]] = []

    def cue(self, cue) -> None:
        t = cue.t_ns
        if cue.kind == "your_turn" and self.cells:
            cell = self.cells.pop(0)
            base = t + self.think_ticks * TICK_NS
            self.plan += [
                (base, "hand", 0),
                (base + 2 * TICK_NS, "place", cell),
                (base + 4 * TICK_NS, "away", 0),
            ]
        elif cue.kind == "clear_board":
            base = t + 5 * TICK_NS
            self.plan += [
                (base, "hand", 0),
                (base + 3 * TICK_NS, "clear", 0),
                (base + 6 * TICK_NS, "away", 0),
            ]

    def step(self, t_ns: int) -> None:
        while self.plan and self.plan[0][0] <= t_ns:
            _, what, cell = self.plan.pop(0)
            if what == "hand":
                self.world.hand = True
            elif what == "away":
                self.world.hand = False
            elif what == "place":
                self.world.cells[cell - 1] = -1
            elif what == "clear":
                self.world.cells = [c if c != -1 else 0 for c in self.world.cells]


class Cues(RecordedCues):
    def __init__(self, world: World, human: ScriptedHuman | None = None, sinks: tuple = ()) -> None:
        super().__init__()
        self.world = world
        self.human = human
        self.sinks = sinks  # further cue sinks (the LED rings, say)

    def cue(self, cue) -> None:
        super().cue(cue)
        self.world.log.append((cue.t_ns, f"cue {cue.kind}"))
        if self.human is not None:
            self.human.cue(cue)
        for sink in self.sinks:
            sink.cue(cue)


def make_match(first_mover: str, human_cells: list[int], sinks: tuple = (), **config) -> SimpleNamespace:
    world = World()
    human = ScriptedHuman(world, human_cells)
    cues = Cues(world, human, sinks)
    flight = FakeFlight(world)
    camera = FakeCamera(world)
    strategy = LowestCell()
    match = Match(
        game=1,
        first_mover=first_mover,
        strategy_name="lowest",
        strategy=strategy,
        camera=camera,
        reader=FakeReader(),
        debouncer=FakeDebouncer(),
        flight=flight,
        cues=cues,
        config=MatchConfig(**config),
    )
    return SimpleNamespace(
        world=world, human=human, cues=cues, flight=flight, camera=camera, strategy=strategy, match=match
    )


def run(env: SimpleNamespace, max_ticks: int = 20_000, until=None) -> None:
    """Tick order as in the loop: the world (human), the match, then the flight stage."""
    for k in range(max_ticks):
        t = k * TICK_NS
        env.world.t_ns = t
        env.human.step(t)
        env.match.tick(t)
        env.flight.step(t)
        if env.match.finished or (until is not None and until(env)):
            return
    raise AssertionError(f"the match did not finish; it is in {env.match.phase}")


def test_human_first_game_plays_to_a_recorded_result():
    # Drones (lowest cell) answer 1, 2, 3: the human plays 5, 9, 7 -> drones complete 1-2-3.
    env = make_match("human", [5, 9, 7, 4])
    run(env)
    m = env.match
    assert m.phase == Phase.DONE
    assert m.outcome == rules.outcome(m.code) == "drones"
    assert [(mv.player, mv.cell) for mv in m.moves] == [
        ("human", 5),
        ("drones", 1),
        ("human", 9),
        ("drones", 2),
        ("human", 7),
        ("drones", 3),
    ]
    kinds = env.cues.kinds()
    assert kinds[0] == "start"
    assert kinds.count("drone_coming") == 3
    assert kinds.index("result") > kinds.index("drone_coming")
    assert kinds[-1] == "clear_board"
    record = m.record()
    assert record["outcome"] == "drones" and record["first_mover"] == "human"
    assert [mv["cell"] for mv in record["moves"]] == [5, 1, 9, 2, 7, 3]
    assert (
        record["durations"]["game_s"] > 0 and record["durations"]["total_s"] >= record["durations"]["game_s"]
    )
    assert env.strategy.observed == ["drones"]


def test_drones_first_game_starts_with_a_flight_and_ends_in_a_draw():
    # drones 1, human 2, drones 3, human 5, drones 4, human 7, drones 6, human 9, drones 8: a draw
    env = make_match("drones", [2, 5, 7, 9])
    run(env)
    m = env.match
    assert m.moves[0].player == "drones"
    assert m.outcome == "draw"
    assert len(m.moves) == 9


def test_one_lookup_per_drone_move_and_no_frame_while_a_drone_flies():
    env = make_match("human", [5, 9, 7, 4])
    flying_requests = []
    orig_request = env.camera.request

    def request():
        if env.flight.airborne():
            flying_requests.append(env.world.t_ns)
        orig_request()

    env.camera.request = request
    run(env)
    assert env.strategy.lookups == env.match.counters.drone_moves == 3
    assert flying_requests == []


def test_takeoff_is_commanded_in_the_tick_that_confirms_the_human_move():
    env = make_match("human", [5, 9, 7, 4])
    run(env)
    human_moves = [mv.t_ns for mv in env.match.moves if mv.player == "human"]
    fly_times = [t for t, what, _, _ in env.flight.commands if what == "fly"]
    assert fly_times == human_moves
    # the cue of intention comes before the command, in the same tick
    for t in fly_times:
        entries = [what for when, what in env.world.log if when == t]
        assert entries.index("cue drone_coming") < next(
            i for i, e in enumerate(entries) if e.startswith("fly")
        )


def test_camera_is_rate_limited_while_waiting():
    env = make_match("human", [5, 9, 7, 4], camera_interval_ns=100_000_000)
    run(env)
    gaps = [b - a for a, b in zip(env.camera.requests, env.camera.requests[1:], strict=False)]
    assert min(gaps) >= 100_000_000


def test_illegal_board_pauses_with_a_cue_and_resumes_when_fixed():
    env = make_match("human", [5, 9, 7, 4])

    # After the first drone lands, a second card appears on cell 8 together with the real move.
    def second_card(e):
        return len(e.match.moves) == 2 and e.match.phase == Phase.HUMAN_TURN

    run(env, until=second_card)
    env.world.cells[8 - 1] = -1
    env.world.cells[9 - 1] = -1
    env.human.cells.pop(0)  # the scripted human already "played" 9
    env.human.plan.clear()
    run(env, until=lambda e: e.match.phase == Phase.PAUSED)
    fix = [c for c in env.cues.cues if c.kind == "fix_board"]
    assert fix and "8" in fix[-1].text
    assert env.match.faults[-1].kind == "illegal_board"
    env.world.cells[8 - 1] = 0  # the person takes the extra card back
    run(env, until=lambda e: len(e.match.moves) == 3)
    assert env.match.moves[2].player == "human" and env.match.moves[2].cell == 9
    run(env)
    assert env.match.outcome == "drones"


def test_drones_go_back_only_once_no_hand_is_over_the_board():
    env = make_match("human", [5, 9, 7, 4])
    run(env, until=lambda e: e.match.phase == Phase.GAME_OVER)
    env.world.hand = True
    for _ in range(100):
        env.world.t_ns += TICK_NS
        env.match.tick(env.world.t_ns)
        env.flight.step(env.world.t_ns)
    assert env.match.phase == Phase.GAME_OVER
    assert all(what != "return" for _, what, _, _ in env.flight.commands)
    env.world.hand = False
    run(env, until=lambda e: e.match.phase == Phase.RETURNING)
    assert env.flight.commands[-1][1] == "return"


def test_stop_lands_the_flying_drone_in_place():
    env = make_match("human", [5, 9, 7, 4])
    run(env, until=lambda e: e.match.phase == Phase.DRONE_TURN)
    env.match.stop(env.world.t_ns)
    assert env.flight.commands[-1][1] == "land"
    run(env)
    assert env.match.outcome == "interrupted"
    assert not env.flight.airborne()


def test_no_free_drone_is_out_of_service():
    env = make_match("drones", [5])
    env.flight.choose_drone_for_cell = lambda cell, exclude=(): None
    run(env)
    assert env.match.outcome == "out_of_service"
    assert env.cues.kinds()[-1] == "out_of_service"


def test_drones_missing_from_their_pads_is_out_of_service():
    env = make_match("drones", [5], return_timeout_ns=2_000_000_000)
    env.flight.phases = [DronePhase.FAULT] * env.flight.n
    run(env)
    assert env.match.outcome == "out_of_service"
    assert "pads" in env.match.faults[-1].detail


def test_schedules():
    assert [first_mover_for("alternate", i) for i in range(4)] == ["drones", "human", "drones", "human"]
    assert first_mover_for("human", 3) == "human"
    with pytest.raises(ValueError):
        first_mover_for("robot", 0)
    alternate = StrategySchedule.parse("alternate")
    assert [alternate.name_for(i) for i in range(6)] == ["rl", "rl", "ib", "ib", "rl", "rl"]
    assert StrategySchedule.parse("minimax").name_for(7) == "minimax"


def test_stop_after_the_result_keeps_the_result():
    env = make_match("human", [5, 9, 7, 4])
    run(env, until=lambda e: e.match.phase == Phase.RETURNING)
    env.match.stop(env.world.t_ns)
    run(env)
    assert env.match.outcome == "drones"
    assert env.match.faults[-1].kind == "interrupted"


def test_a_person_who_walks_away_abandons_the_game_and_the_drones_go_home():
    env = make_match("drones", [5], abandon_after_ns=30_000_000_000)
    run(env)
    m = env.match
    assert m.outcome == "abandoned" and m.phase == Phase.DONE
    assert [mv.player for mv in m.moves] == ["drones", "human", "drones"]
    assert any(what == "return" for _, what, _, _ in env.flight.commands)
    assert env.flight.all_on_pads()
    assert "abandoned" in [c for c in env.cues.cues if c.kind == "result"][-1].text


def test_a_card_before_the_drones_first_move_is_asked_off_the_board():
    env = make_match("drones", [2, 5, 7, 9])
    env.world.cells[4] = -1  # the person puts a card down before the drones start
    for k in range(150):
        env.world.t_ns = k * TICK_NS
        env.match.tick(env.world.t_ns)
    assert env.match.phase == Phase.ATTRACT and env.flight.commands == []
    fix = [c for c in env.cues.cues if c.kind == "fix_board"]
    assert len(fix) == 1 and "cell 5" in fix[0].text
    env.world.cells[4] = 0
    run(env)
    assert env.match.moves[0].player == "drones" and env.match.outcome == "draw"


def test_clear_board_is_repeated_while_cards_stay():
    env = make_match("human", [5, 9, 7, 4], clear_reminder_ns=2_000_000_000)
    env.human.cue = lambda cue: None if cue.kind == "clear_board" else ScriptedHuman.cue(env.human, cue)
    run(env, until=lambda e: e.match.phase == Phase.CLEARING)
    for _ in range(500):
        env.world.t_ns += TICK_NS
        env.match.tick(env.world.t_ns)
    assert env.cues.kinds().count("clear_board") >= 3
    assert env.match.phase == Phase.CLEARING


def test_session_plays_on_when_a_record_cannot_be_written():
    from swarmplay_rt.match.records import MemoryRecords
    from swarmplay_rt.match.session import Session, SessionConfig

    world = World()
    human = ScriptedHuman(world, [5, 9, 7, 4] * 2)
    flight = FakeFlight(world)

    class FlakyRecords(MemoryRecords):
        def append(self, record):
            if not self.lines and not getattr(self, "failed", False):
                self.failed = True
                raise OSError(28, "No space left on device")
            super().append(record)

    records = FlakyRecords()
    session = Session(
        config=SessionConfig(first_mover="human", strategy="lowest", max_games=2),
        strategy_factory=lambda name: LowestCell(),
        camera=FakeCamera(world),
        reader=FakeReader(),
        debouncer_factory=FakeDebouncer,
        flight=flight,
        cues=Cues(world, human),
        records=records,
    )
    for k in range(40_000):
        world.t_ns = k * TICK_NS
        human.step(world.t_ns)
        session.step(world.t_ns)
        flight.step(world.t_ns)
        if session.done:
            break
    assert session.done and session.games_finished == 2
    assert session.records_failed == 1 and len(records.records) == 1
    assert records.records[0]["game"] == 2


def test_take_offs_are_held_exactly_while_a_hand_is_seen():
    env = make_match("human", [5, 9, 7, 4])
    held = []
    env.human.cells.clear()  # nobody plays: only a hand hovers over the board for 0.8 s
    for k in range(400):
        env.world.t_ns = k * TICK_NS
        env.world.hand = 100 <= k < 180
        env.match.tick(env.world.t_ns)
        env.flight.step(env.world.t_ns)
        if env.match.last_reading is not None:
            held.append((env.match.last_reading.hand_over_board, env.flight.held))
    assert any(hand for hand, _ in held) and not held[-1][0]
    assert all(hand == hold for hand, hold in held)


class CandidateDebouncer(FakeDebouncer):
    """The fake, telling the match which one legal move an unconfirmed reading shows (as the real
    debouncer does while it waits for a stable board)."""

    def update(self, t_ns, reading, believed):
        result = super().update(t_ns, reading, believed)
        if result.verdict is Verdict.WAITING:
            diff = [i + 1 for i in range(9) if reading.as_values()[i] != believed[i]]
            if len(diff) == 1 and believed[diff[0] - 1] == 0 and reading.as_values()[diff[0] - 1] == -1:
                return DebounceResult(Verdict.WAITING, candidate_cell=diff[0])
        return result


def test_the_answer_is_announced_while_the_move_is_confirmed_and_flown_once_it_is():
    env = make_match("human", [5, 9, 7, 4])
    env.match._debouncer = CandidateDebouncer()
    run(env)
    human_moves = [mv.t_ns for mv in env.match.moves if mv.player == "human"]
    fly_times = [t for t, what, _, _ in env.flight.commands if what == "fly"]
    coming = [c.t_ns for c in env.cues.cues if c.kind == "drone_coming"]
    assert fly_times == human_moves  # flown only on the confirmed move
    assert env.flight.warned == coming  # lift-off counts its warning from the early cue
    assert all(c < t for c, t in zip(coming, fly_times, strict=True))
    assert env.strategy.lookups == env.match.counters.drone_moves == 3


def _ring_of(radio, drone: int) -> tuple[int, int, int]:
    """What drone's LED ring and buzzer are set to: (ring.effect, ring.solidBlue, sound.effect)."""
    params = radio.params[drone]
    return params["ring.effect"], params["ring.solidBlue"], params["sound.effect"]


def test_a_withdrawn_announcement_puts_the_drones_ring_back_to_the_turns_state():
    """A card shown and announced ("drone coming": that drone's ring blue, one beep), then taken
    back before the move is confirmed: the drone is not coming, and its ring shows the person's
    turn again, as every other drone's does (the simulated radio keeps what was set)."""
    from swarmplay_rt.arena import load_arena
    from swarmplay_rt.match.cues import RING_SOLID, RING_SPINNER, SOUND_OFF, SOUND_TONE, RadioCues
    from swarmplay_rt.sim.world import SwarmSim

    radio = SwarmSim(load_arena(), 5, np.random.default_rng(3)).radio
    env = make_match("human", [], sinks=(RadioCues(radio, 5),), camera_interval_ns=TICK_NS)
    env.match._debouncer = CandidateDebouncer()
    world = env.world
    run(env, until=lambda e: e.match.phase is Phase.HUMAN_TURN)
    turn = _ring_of(radio, 4)
    assert turn == (RING_SPINNER, 0, SOUND_OFF)
    world.cells[4] = -1  # a card on cell 5, the hand off the board: the answer is announced
    while "drone_coming" not in env.cues.kinds():
        world.t_ns += TICK_NS
        env.match.tick(world.t_ns)
    coming = env.cues.cues[-1]
    announced = coming.drone - 1
    assert _ring_of(radio, announced) == (RING_SOLID, 200, SOUND_TONE)
    world.cells[4] = 0  # the person takes the card back before it is confirmed
    for _ in range(10):
        world.t_ns += TICK_NS
        env.match.tick(world.t_ns)
    assert env.match.phase is Phase.HUMAN_TURN and env.flight.commands == []
    assert _ring_of(radio, announced) == turn  # not blue: nothing is coming
    assert [_ring_of(radio, d) for d in range(5)] == [turn] * 5
    withdrawn = env.cues.cues[-1]
    assert (withdrawn.drone, withdrawn.cell) == (coming.drone, coming.cell)
    assert withdrawn.kind != "drone_coming" and withdrawn.t_ns > coming.t_ns


def test_a_confirmed_move_other_than_the_one_announced_is_answered_afresh():
    env = make_match("human", [], camera_interval_ns=TICK_NS)
    env.match._debouncer = CandidateDebouncer()
    world = env.world
    run(env, until=lambda e: e.match.phase is Phase.HUMAN_TURN)
    world.cells[4] = -1  # a card on cell 5, the hand off the board: the answer is announced ...
    while "drone_coming" not in env.cues.kinds():
        world.t_ns += TICK_NS
        env.match.tick(world.t_ns)
    assert [c.kind for c in env.cues.cues].count("drone_coming") == 1
    assert env.flight.commands == []  # ... but nothing flies on an unconfirmed board
    world.hand = True  # the person moves the card to cell 9
    world.cells[4], world.cells[8] = 0, -1
    for _ in range(3):
        world.t_ns += TICK_NS
        env.match.tick(world.t_ns)
    world.hand = False
    for _ in range(10):
        world.t_ns += TICK_NS
        env.match.tick(world.t_ns)
    assert [mv.cell for mv in env.match.moves] == [9]
    coming = [c for c in env.cues.cues if c.kind == "drone_coming"]
    assert len(coming) == 2 and env.strategy.lookups == 2
    _, what, drone, cell = env.flight.commands[0]
    assert what == "fly" and cell == coming[-1].cell == 1 and drone + 1 == coming[-1].drone
    assert env.flight.warned == [coming[-1].t_ns]
