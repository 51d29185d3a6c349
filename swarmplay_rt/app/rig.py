"""A rig: the tick loop and everything it drives, wired the same way for the simulation and the real rig.

Stages of one tick, in order (docs/ARCHITECTURE.md):
  inputs    latest mocap frame and link status (non-blocking)
  human     the simulated person acts on the physical board (simulation only)
  match     the session / match state machine (turn-boundary work happens here, when due)
  flight    estimation, trajectories, control and safety for every drone -> setpoints
  radio     hand the setpoints over (latest value wins)
  telemetry one row into the preallocated ring
The physics integrates on the simulated clock's listener, between ticks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmplay_rt.app.options import SimOptions
from swarmplay_rt.app.visitors import VisitorWatch
from swarmplay_rt.match.cues import CueFanOut, RadioCues
from swarmplay_rt.match.match import PHASE_CODES, Match, Phase
from swarmplay_rt.match.records import MemoryRecords
from swarmplay_rt.match.session import Session, SessionConfig
from swarmplay_rt.match.telemetry import TelemetryRing
from swarmplay_rt.ports import Cue, CuePort, MocapFrame, RecordsPort, SetpointBatch
from swarmplay_rt.rt.loop import Stage, StageFn, Tick, TickLoop
from swarmplay_rt.sim.human import PhysicalBoard, SimHuman
from swarmplay_rt.units import NS_PER_S

if TYPE_CHECKING:
    from swarmplay_rt.adapters.board_worker import BoardReadWorker
    from swarmplay_rt.adapters.hardware import HardwarePorts
    from swarmplay_rt.arena import Arena
    from swarmplay_rt.flight import FlightStack
    from swarmplay_rt.match.recovery import KioskGuards
    from swarmplay_rt.ports import BoardReaderPort, CameraPort, Clock, LinkStatus, MocapPort, RadioPort
    from swarmplay_rt.rt.stats import LoopStats
    from swarmplay_rt.sim import SwarmSim
    from swarmplay_rt.strategy import Strategy


class LoopContext:
    """The per-tick values stages hand to each other (mocap frame, link status, setpoints)."""

    def __init__(self, n_drones: int) -> None:
        self.frame: MocapFrame | None = None
        self.link: LinkStatus | None = None
        self.setpoints = SetpointBatch.zeros(n_drones)


SessionHook = Callable[[str, Session, Match], None]


class EventHooks:
    """The session's event hook: calls every attached hook in the order they were attached."""

    def __init__(self) -> None:
        self.hooks: list[SessionHook] = []

    def __call__(self, name: str, session: Session, match: Match) -> None:
        for hook in self.hooks:
            hook(name, session, match)


@dataclass
class Rig:
    """The loop and everything it drives: simulated (sim, human, board set) or the real rig (hardware).

    Built by `build_sim_world` or `build_hardware_rig`; what watches or extends it (the display feed,
    the kiosk's guards, a fault injector) is attached afterwards, before the first `run`:
    `add_cues(sink)`, `add_event_hook(hook)`, `add_stage(name, fn)` (stages run after telemetry,
    in the order they were added).
    """

    options: SimOptions
    clock: Clock  # rt.clock.SimClock (simulation) or WallClock
    arena: Arena
    camera: CameraPort
    flight: FlightStack
    session: Session
    loop: TickLoop
    telemetry: TelemetryRing
    context: LoopContext
    cues: CueFanOut
    records: RecordsPort
    events: EventHooks = field(default_factory=EventHooks)
    sim: SwarmSim | None = None
    human: SimHuman | None = None
    board: PhysicalBoard | None = None
    visitors: VisitorWatch | None = None  # tells adaptive play when a new person has come
    hardware: HardwarePorts | None = None
    guards: list[Any] = field(default_factory=list)  # the kiosk's guard stages (match.recovery), once bound
    landing_errors_m: list[float] = field(default_factory=list)
    # Per answering drone move: hand off the board -> touchdown, and "drone coming" cue -> lift-off (s).
    response_s: list[float] = field(default_factory=list)
    warning_lead_s: list[float] = field(default_factory=list)
    # The same answers split into their stages (`AnswerTiming`, `tools/response_breakdown.py`).
    answers: list[AnswerTiming] = field(default_factory=list)
    stage_faults: list[tuple[int, str, str]] = field(default_factory=list)
    battery_swaps: int = 0
    reads: BoardReadWorker | None = None  # where the match's frames are read (a worker thread)
    guard_reads: BoardReadWorker | None = None  # where the kiosk's hand guard reads its frames

    def bind_guards(self, guards: KioskGuards, reader: BoardReaderPort) -> None:
        """Bind the kiosk's guards to this rig, the hand guard reading its frames with `reader`
        on a board-read worker of its own, handed over as the match's are (in simulation
        `options.board_read_after_ns` after the frame, on the rig once read); `stop_workers`
        ends it with the match's."""
        from swarmplay_rt.adapters.board_worker import BoardReadWorker

        handover_ns = self.options.board_read_after_ns if self.sim is not None else None
        self.guard_reads = BoardReadWorker(reader, handover_after_ns=handover_ns, name="hand-guard-reader")
        guards.bind(self, reader, reads=self.guard_reads)

    def stop_workers(self) -> None:
        """End the rig's own threads (the board readers'); the hardware ports close apart."""
        for worker in (self.guard_reads, self.reads):
            if worker is not None:
                worker.close()

    def add_cues(self, sink: CuePort) -> None:
        self.cues.add(sink)

    def add_event_hook(self, hook: SessionHook) -> None:
        self.events.hooks.append(hook)

    def add_stage(self, name: str, fn: StageFn) -> None:
        self.loop.add_stage(name, fn)

    def attach(
        self,
        *,
        cues: Sequence[CuePort] = (),
        on_event: SessionHook | None = None,
        stages: Sequence[Stage] = (),
    ) -> None:
        """Attach several at once: cue sinks, one event hook, loop stages (in that order)."""
        for sink in cues:
            self.add_cues(sink)
        if on_event is not None:
            self.add_event_hook(on_event)
        for name, fn in stages:
            self.add_stage(name, fn)

    def run(self, max_ticks: int | None = None) -> LoopStats:
        return self.loop.run(max_ticks=max_ticks, should_stop=self.session.should_stop)

    def summary(self) -> dict[str, Any]:
        """The figures of `swarmplay demo --json` that the loop knows (no wall-clock ones).

        Safety figures (collisions, separation, geofence) are the simulation's truth; on the real
        rig they are None (the safety pass acts on them, but nothing here can count a collision).
        """
        stats = self.loop.stats
        tick = stats.tick()
        tally = self.session.tally
        sim = self.sim
        sep = float(sim.min_separation_m) if sim is not None else math.nan
        return {
            "games": self.session.games_finished,
            "outcomes": {k: tally[k] for k in ("drones", "human", "draw")},
            "collisions": int(sim.collisions) if sim is not None else None,
            "min_separation_m": round(sep, 4) if math.isfinite(sep) else None,
            "max_landing_error_m": round(max(self.landing_errors_m), 4) if self.landing_errors_m else None,
            "geofence_violations": int(sim.geofence_violations) if sim is not None else None,
            "deadline_misses": int(stats.overruns),
            "skipped_ticks": int(stats.skipped_ticks),
            "ticks": int(stats.ticks),
            "stage_faults": int(stats.stage_faults),
            "p99_tick_compute_ms": round(tick.p99_ns / 1e6, 4),
            "max_tick_compute_ms": round(tick.max_ns / 1e6, 4),
            "sim_time_s": round(self.clock.now_ns() / NS_PER_S, 3) if sim is not None else None,
            "out_of_service": self.session.out_of_service,
            "battery_swaps": self.battery_swaps,
            "response_s_p50": round(float(np.median(self.response_s)), 3) if self.response_s else None,
            "response_s_max": round(max(self.response_s), 3) if self.response_s else None,
            "warning_lead_s_min": round(min(self.warning_lead_s), 3) if self.warning_lead_s else None,
        }


def strategy_factory(
    seed: int,
    policy_path: str | None,
    human_win_target: float | None = None,
    ib_random_factor: str = "develop",
) -> Callable[[str], Strategy]:
    """Seeded strategies by name; "rl" and "adaptive" read the policy file (None: policy.npz);
    "adaptive" aims at `human_win_target` (None: its default); "ib" reads its random factor as
    `ib_random_factor`."""
    from swarmplay_rt.strategy import make_strategy

    def factory(name: str) -> Strategy:
        policy = policy_path if name in ("rl", "adaptive") else None
        options: dict[str, object] = {}
        if name == "adaptive" and human_win_target is not None:
            options["target_human_win_rate"] = human_win_target
        if name == "ib" and ib_random_factor != "develop":
            options["random_factor"] = ib_random_factor
        return make_strategy(name, seed=seed * 7919 + sum(map(ord, name)), policy=policy, **options)

    return factory


def assemble(
    options: SimOptions,
    *,
    clock: Clock,
    arena: Arena,
    mocap: MocapPort,
    radio: RadioPort,
    camera: CameraPort,
    reader: BoardReaderPort,
    records: RecordsPort | None,
    record_extra: dict[str, Any],
    resting_xy: Callable[[int], np.ndarray] | None = None,
    human: SimHuman | None = None,
    record_stamp: Callable[[], dict[str, Any]] | None = None,
    reads: BoardReadWorker | None = None,
) -> Rig:
    """Wire ports, flight, session, telemetry and the loop (the same for the simulation and the rig).

    resting_xy(d): where drone d rests (metres, world x y), for the landing errors; None: the flight
    stack's estimate. reads: where the match's frames are read (None: on the tick, by `reader`).
    The simulated person, when there is one, hears the cues first after the radio.
    """
    from swarmplay_rt.flight import FlightStack
    from swarmplay_rt.vision.debounce import Debouncer

    flight = FlightStack(arena, options.n_drones)
    cues = CueFanOut([RadioCues(radio, options.n_drones), *([human] if human is not None else [])])
    records = records if records is not None else MemoryRecords()
    context = LoopContext(options.n_drones)
    events = EventHooks()
    landing_errors_m: list[float] = []
    stage_faults: list[tuple[int, str, str]] = []
    rest_xy = resting_xy if resting_xy is not None else (lambda d: flight.estimate(d)[:2])
    visitors = VisitorWatch(clock.now_ns, options.visitor_gap_s, options.games_per_visitor)
    events.hooks.append(visitors.on_event)
    timing = _ResponseTiming(options.n_drones)
    cues.add(timing)

    def landing_error(name: str, session: Session, match: Match) -> None:
        if name == "drone_move" and match.moves:
            move = match.moves[-1]
            assert move.drone is not None
            centre = arena.cell_center(move.cell)[:2]
            landing_errors_m.append(float(np.hypot(*(rest_xy(move.drone - 1) - centre))))
            timing.drone_move(match, flight)

    events.hooks.append(landing_error)
    session = Session(
        config=SessionConfig(
            first_mover=options.first_mover,
            strategy=options.strategy,
            max_games=options.games,
            match=options.match,
            collect_garbage=True,
            record_extra=record_extra,
            resume_after_out_of_service=options.resume_after_out_of_service,
        ),
        strategy_factory=strategy_factory(
            int(options.seed), options.policy_path, options.human_win_target, options.ib_random_factor
        ),
        camera=camera,
        reader=reader,
        debouncer_factory=Debouncer,
        flight=flight,
        cues=cues,
        records=records,
        on_event=events,
        now_ns=clock.now_ns,
        record_stamp=record_stamp,
        reads=reads,
    )
    telemetry = TelemetryRing(options.n_drones, options.telemetry_capacity)
    setpoints = context.setpoints

    def inputs(tick: Tick) -> None:
        context.frame = mocap.latest()
        context.link = radio.link_status()

    def flight_stage(tick: Tick) -> None:
        flight.step(tick.start_ns, context.frame, context.link, setpoints)

    def radio_stage(tick: Tick) -> None:
        radio.submit(tick.start_ns, setpoints)

    def telemetry_stage(tick: Tick) -> None:
        match = session.match
        phase = PHASE_CODES[match.phase] if match is not None else PHASE_CODES[Phase.DONE]
        telemetry.record(tick.start_ns, tick.index, phase, setpoints, context.frame)

    stages: list[Stage] = [("inputs", inputs)]
    if human is not None:
        person = human

        def human_stage(tick: Tick) -> None:
            person.step(tick.start_ns)
            timing.watch_hand(tick.start_ns, person.board.hand_cell)

        stages.append(("human", human_stage))
    stages += [
        ("match", session.tick),
        ("flight", flight_stage),
        ("radio", radio_stage),
        ("telemetry", telemetry_stage),
    ]

    def on_fault(stage: str, exc: BaseException) -> None:
        stage_faults.append((clock.now_ns(), stage, f"{type(exc).__name__}: {exc}"))
        if stage == "match" and session.match is not None:
            session.match.out_of_service(clock.now_ns(), f"internal error in the game logic ({exc})")

    rig = Rig(
        options=options,
        clock=clock,
        arena=arena,
        camera=camera,
        flight=flight,
        session=session,
        loop=TickLoop(clock, stages, on_fault=on_fault),
        telemetry=telemetry,
        context=context,
        cues=cues,
        records=records,
        events=events,
        human=human,
        landing_errors_m=landing_errors_m,
        response_s=timing.response_s,
        warning_lead_s=timing.warning_lead_s,
        answers=timing.answers,
        stage_faults=stage_faults,
        reads=reads,
    )
    rig.visitors = visitors
    session.warm_up()
    return rig


@dataclass(frozen=True, slots=True)
class AnswerTiming:
    """One drone answer to a human move, as loop times (ns): the hand leaves the board, the debouncer
    confirms the move, the strategy chooses the answer, "drone coming" is cued, the drone lifts off
    and touches down."""

    hand_left_ns: int
    confirmed_ns: int
    chosen_ns: int
    cued_ns: int
    takeoff_ns: int
    touchdown_ns: int
    # Within the flight (0: not reached): the descent begins, the drone is over its cell (the
    # descent's reference at rest), its touchdown begins.
    descent_ns: int = 0
    over_cell_ns: int = 0
    touchdown_start_ns: int = 0

    def stages_s(self) -> dict[str, float]:
        """The stages in seconds: each from the previous moment (`cue` may come before `confirm`)."""
        points = (self.hand_left_ns, self.confirmed_ns, self.chosen_ns, self.cued_ns)
        return {
            "confirm": (self.confirmed_ns - self.hand_left_ns) / NS_PER_S,
            "choose": (self.chosen_ns - self.confirmed_ns) / NS_PER_S,
            "cue": (self.cued_ns - self.hand_left_ns) / NS_PER_S,
            "lift_off": (self.takeoff_ns - max(points)) / NS_PER_S,
            "flight": (self.touchdown_ns - self.takeoff_ns) / NS_PER_S,
            "response": (self.touchdown_ns - self.hand_left_ns) / NS_PER_S,
            "warning": (self.takeoff_ns - self.cued_ns) / NS_PER_S,
            **self.flight_stages_s(),
        }

    def flight_stages_s(self) -> dict[str, float]:
        """The flight split (seconds): lift-off -> descent begins (`transit`) -> over the cell
        (`descent`) -> touchdown begins (`align`) -> touchdown confirmed (`touchdown`)."""
        marks = [
            self.takeoff_ns,
            self.descent_ns,
            self.over_cell_ns,
            self.touchdown_start_ns,
            self.touchdown_ns,
        ]
        for k in range(len(marks) - 2, 0, -1):  # a stage not reached takes no time
            if marks[k] == 0:
                marks[k] = marks[k + 1]
        names = ("transit", "descent", "align", "touchdown")
        return {name: (marks[k + 1] - marks[k]) / NS_PER_S for k, name in enumerate(names)}


class _ResponseTiming:
    """The demo's response figures (a fixed contract): from the person's hand leaving the board
    after placing a card to the answering drone's touchdown, and from each "drone coming" cue to
    that drone's lift-off. A cue sink and a watcher of the simulated board."""

    def __init__(self, n_drones: int) -> None:
        self.hand_left_ns: int | None = None
        self._hand: int | None = None
        self.coming_ns = [0] * n_drones
        self.response_s: list[float] = []
        self.warning_lead_s: list[float] = []
        self.answers: list[AnswerTiming] = []

    def cue(self, cue: Cue) -> None:
        if cue.kind == "drone_coming" and cue.drone is not None:
            self.coming_ns[cue.drone - 1] = cue.t_ns

    def watch_hand(self, t_ns: int, hand_cell: int | None) -> None:
        if self._hand is not None and hand_cell is None:
            self.hand_left_ns = t_ns
        self._hand = hand_cell

    def drone_move(self, match: Match, flight: FlightStack) -> None:
        move = match.moves[-1]
        if move.drone is None:
            return
        d = move.drone - 1
        touchdown_ns = int(flight.mission_end_ns[d])
        self.warning_lead_s.append((int(flight.takeoff_ns[d]) - self.coming_ns[d]) / NS_PER_S)
        answered = len(match.moves) >= 2 and match.moves[-2].player == "human"
        if answered and self.hand_left_ns is not None and self.hand_left_ns <= match.moves[-2].t_ns:
            self.response_s.append((touchdown_ns - self.hand_left_ns) / NS_PER_S)
            chosen_ns = move.decided_ns if move.decided_ns is not None else match.moves[-2].t_ns
            self.answers.append(
                AnswerTiming(
                    self.hand_left_ns,
                    match.moves[-2].t_ns,
                    chosen_ns,
                    self.coming_ns[d],
                    int(flight.takeoff_ns[d]),
                    touchdown_ns,
                    int(flight.descent_ns[d]),
                    int(flight.over_goal_ns[d]),
                    int(flight.touchdown_start_ns[d]),
                )
            )
