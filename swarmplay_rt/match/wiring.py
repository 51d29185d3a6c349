"""Builds the rig and its loop: simulated (`swarmplay demo`, `kiosk --sim`) or real (`kiosk`).

    world = build_sim_world(SimOptions(seed=1, games=3))
    world.run()                  # ticks until the session is done
    world.summary()              # the figures of the demo's JSON contract

Stages of one tick, in order (DESIGN.md section 4):
  inputs    latest mocap frame and link status (non-blocking)
  human     the simulated person acts on the physical board (simulation only)
  match     the session / match state machine (turn-boundary work happens here, when due)
  flight    estimation, trajectories, control and safety for every drone -> setpoints
  radio     hand the setpoints over (latest value wins)
  telemetry one row into the preallocated ring
The physics integrates on the simulated clock's listener, between ticks. `build_hardware_rig`
wires the same stages (without the simulated person) to the cflib radio, the motion capture and
the webcam on the wall clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from swarmplay_rt.match.cues import CueFanOut, RadioCues, RecordedCues
from swarmplay_rt.match.human_sim import HumanConfig, PhysicalBoard, SimHuman
from swarmplay_rt.match.match import PHASE_CODES, Match, MatchConfig, Phase
from swarmplay_rt.match.records import MemoryRecords
from swarmplay_rt.match.session import Session, SessionConfig
from swarmplay_rt.match.telemetry import TelemetryRing
from swarmplay_rt.ports import CuePort, MocapFrame, RecordsPort, SetpointBatch
from swarmplay_rt.rt.loop import Stage, TickLoop
from swarmplay_rt.units import NS_PER_S

DRONE_ON_CELL_RADIUS_M = 0.12  # a resting drone this close to a cell centre sits on that cell


@dataclass(frozen=True, slots=True)
class SimOptions:
    """Everything a simulated session needs. Times in seconds of simulated time."""

    seed: int = 0
    games: int | None = 1
    n_drones: int = 5
    first_mover: str = "alternate"
    strategy: str = "rl"
    human: HumanConfig = field(default_factory=HumanConfig)
    camera_size: tuple[int, int] = (320, 240)
    camera_difficulty: str = "clean"
    match: MatchConfig = field(default_factory=MatchConfig)
    policy_path: str | None = None
    telemetry_capacity: int = 1 << 14
    # Between games the attendant swaps the battery of every drone below this voltage (simulation).
    battery_swap_below_v: float = 3.85
    physics_dt_ns: int = 1_000_000  # 1 kHz: 10 physics steps per tick, 15 per motor time constant
    # Fresh games after a game that went out of service, in a row, before the session ends (kiosk).
    resume_after_out_of_service: int = 0
    # Disturbances of the simulated rig (sim.disturbances.Disturbances; None: the default rig).
    disturbances: Any = None


class LoopContext:
    """The per-tick values stages hand to each other (mocap frame, link status, setpoints)."""

    def __init__(self, n_drones: int) -> None:
        self.frame: MocapFrame | None = None
        self.link: Any = None
        self.setpoints = SetpointBatch.zeros(n_drones)


@dataclass
class Rig:
    """The loop and everything it drives: simulated (sim, human, board set) or the real rig (hardware)."""

    options: SimOptions
    clock: Any
    arena: Any
    camera: Any
    flight: Any
    session: Session
    loop: TickLoop
    telemetry: TelemetryRing
    context: LoopContext
    cues: CueFanOut
    records: RecordsPort
    sim: Any = None
    human: SimHuman | None = None
    board: PhysicalBoard | None = None
    hardware: Any = None
    landing_errors_m: list[float] = field(default_factory=list)
    stage_faults: list[tuple[int, str, str]] = field(default_factory=list)
    battery_swaps: int = 0

    def run(self, max_ticks: int | None = None) -> Any:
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
        }


SimWorld = Rig


def drone_cells(sim: Any, arena: Any) -> dict[int, tuple[float, float, float]]:
    """Cells a resting drone sits on (truth), with its offset from the cell centre and its yaw."""
    out: dict[int, tuple[float, float, float]] = {}
    pos = sim.positions_m
    airborne = sim.airborne
    cells = arena.cells_m
    for d in range(pos.shape[0]):
        if airborne[d]:
            continue
        delta = cells[:, :2] - pos[d, :2]
        dist = np.hypot(delta[:, 0], delta[:, 1])
        c = int(np.argmin(dist))
        if dist[c] <= DRONE_ON_CELL_RADIUS_M:
            yaw = float(sim.attitudes_rad[d, 2]) if sim.attitudes_rad.shape[1] > 2 else 0.0
            out[c + 1] = (float(-delta[c, 0]), float(-delta[c, 1]), yaw)
    return out


def scene_source(sim: Any, arena: Any, board: PhysicalBoard) -> Callable[[], Any]:
    """The BoardScene the simulated camera renders: the person's cards and hand, the resting drones."""
    from swarmplay_rt.vision.render import BoardScene

    def scene() -> Any:
        values = [0] * 9
        offsets = [(0.0, 0.0, 0.0)] * 9
        for cell, (dx_world, dy_world, yaw_world) in drone_cells(sim, arena).items():
            values[cell - 1] = 1
            # The board frame runs x from cell 1 to 3 (world +x) and y from cell 1 to 7 (world -y):
            # a reflection, so y offsets and angles change sign.
            offsets[cell - 1] = (dx_world, -dy_world, -yaw_world)
        for cell, offset in board.cards.items():  # a card put on a drone's cell hides that drone
            values[cell - 1] = -1
            offsets[cell - 1] = offset
        return BoardScene(cells=tuple(values), hand_cell=board.hand_cell, card_offsets=tuple(offsets))

    return scene


def strategy_factory(seed: int, policy_path: str | None) -> Callable[[str], Any]:
    """Seeded strategies by name; "rl" and "adaptive" read the policy file (None: policy.npz)."""
    from swarmplay_rt.strategy import make_strategy

    def factory(name: str) -> Any:
        policy = policy_path if name in ("rl", "adaptive") else None
        return make_strategy(name, seed=seed * 7919 + sum(map(ord, name)), policy=policy)

    return factory


def human_choosers(seed: int) -> dict[str, Callable[[int, int], int]]:
    from swarmplay_rt.strategy import make_strategy

    ib = make_strategy("ib", seed=seed + 11)
    perfect = make_strategy("minimax", seed=seed + 13)
    return {"ib": ib.choose, "perfect": perfect.choose}


def paced_sim_clock() -> Any:
    """A simulated clock that also waits on the wall clock, so simulated time runs at real speed."""
    from swarmplay_rt.rt.clock import SimClock, WallClock

    class PacedSimClock(SimClock):
        def __init__(self) -> None:
            super().__init__()
            self._wall = WallClock()
            self._wall_origin_ns: int | None = None  # set by the first sleep: start-up is not paced

        def sleep_until(self, deadline_ns: int) -> None:
            if self._wall_origin_ns is None:
                self._wall_origin_ns = self._wall.now_ns() - deadline_ns
            self._wall.sleep_until(self._wall_origin_ns + deadline_ns)
            super().sleep_until(deadline_ns)

    return PacedSimClock()


def _assemble(
    options: SimOptions,
    *,
    clock: Any,
    arena: Any,
    mocap: Any,
    radio: Any,
    camera: Any,
    reader: Any,
    records: RecordsPort | None,
    extra_cues: Sequence[CuePort],
    on_event: Callable[[str, Session, Match], None] | None,
    extra_stages: Sequence[Stage],
    record_extra: dict[str, Any],
    resting_xy: Callable[[int], np.ndarray],
    human: SimHuman | None = None,
    first_cues: Sequence[CuePort] = (),
    record_stamp: Callable[[], dict[str, Any]] | None = None,
) -> Rig:
    """Wire ports, flight, session, telemetry and the loop (the same for the simulation and the rig)."""
    from swarmplay_rt.flight import FlightStack
    from swarmplay_rt.vision.debounce import Debouncer

    flight = FlightStack(arena, options.n_drones)
    cues = CueFanOut([RadioCues(radio, options.n_drones), *first_cues, *extra_cues])
    records = records if records is not None else MemoryRecords()
    context = LoopContext(options.n_drones)
    rig_ref: list[Rig] = []

    def session_event(name: str, session: Session, match: Match) -> None:
        if name == "drone_move" and match.moves:
            move = match.moves[-1]
            assert move.drone is not None
            centre = arena.cell_center(move.cell)[:2]
            rig_ref[0].landing_errors_m.append(float(np.hypot(*(resting_xy(move.drone - 1) - centre))))
        if on_event is not None:
            on_event(name, session, match)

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
        strategy_factory=strategy_factory(int(options.seed), options.policy_path),
        camera=camera,
        reader=reader,
        debouncer_factory=Debouncer,
        flight=flight,
        cues=cues,
        records=records,
        on_event=session_event,
        now_ns=clock.now_ns,
        record_stamp=record_stamp,
    )
    telemetry = TelemetryRing(options.n_drones, options.telemetry_capacity)
    setpoints = context.setpoints

    def inputs(tick: Any) -> None:
        context.frame = mocap.latest()
        context.link = radio.link_status()

    def flight_stage(tick: Any) -> None:
        flight.step(tick.start_ns, context.frame, context.link, setpoints)

    def radio_stage(tick: Any) -> None:
        radio.submit(tick.start_ns, setpoints)

    def telemetry_stage(tick: Any) -> None:
        match = session.match
        phase = PHASE_CODES[match.phase] if match is not None else PHASE_CODES[Phase.DONE]
        telemetry.record(tick.start_ns, tick.index, phase, setpoints, context.frame)

    stages: list[Stage] = [("inputs", inputs)]
    if human is not None:
        person = human

        def human_stage(tick: Any) -> None:
            person.step(tick.start_ns)

        stages.append(("human", human_stage))
    stages += [
        ("match", session.tick),
        ("flight", flight_stage),
        ("radio", radio_stage),
        ("telemetry", telemetry_stage),
        *extra_stages,
    ]

    def on_fault(stage: str, exc: BaseException) -> None:
        rig_ref[0].stage_faults.append((clock.now_ns(), stage, f"{type(exc).__name__}: {exc}"))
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
        human=human,
    )
    rig_ref.append(rig)
    session.warm_up()
    return rig


def build_sim_world(
    options: SimOptions,
    *,
    records: RecordsPort | None = None,
    extra_cues: Sequence[CuePort] = (),
    on_event: Callable[[str, Session, Match], None] | None = None,
    extra_stages: Sequence[Stage] = (),
    realtime: bool = False,
) -> Rig:
    """The simulated rig wired to the session and the loop, ready to `run()`."""
    from swarmplay_rt.adapters.camera_sim import SimCamera
    from swarmplay_rt.arena import load_arena
    from swarmplay_rt.rt.clock import SimClock
    from swarmplay_rt.sim import SwarmSim
    from swarmplay_rt.sim.world import BATTERY_FULL_V
    from swarmplay_rt.vision.camera_model import default_sim_calibration
    from swarmplay_rt.vision.reader import BoardReader

    seed = int(options.seed)
    sim_seed, camera_seed, human_seed = np.random.SeedSequence(seed).spawn(3)
    clock = paced_sim_clock() if realtime else SimClock()
    arena = load_arena()
    sim = SwarmSim(
        arena,
        options.n_drones,
        np.random.default_rng(sim_seed),
        physics_dt_ns=options.physics_dt_ns,
        disturbances=options.disturbances,
    )
    clock.add_listener(sim.advance_to)
    board = PhysicalBoard()
    calibration = default_sim_calibration(options.camera_size)
    camera = SimCamera(
        scene_source(sim, arena, board),
        clock,
        np.random.default_rng(camera_seed),
        calibration=calibration,
        size=options.camera_size,
        difficulty=options.camera_difficulty,
    )
    rig_ref: list[Rig] = []
    rig_reader = BoardReader(calibration)

    def attendant(name: str, session: Session, match: Match) -> None:
        """Between games (every drone on its pad) fresh batteries go into the drones that need one."""
        if name == "game_recorded":
            low = np.flatnonzero(sim.battery_v < options.battery_swap_below_v)
            sim.battery_v[low] = BATTERY_FULL_V  # in place: the simulated radio reads the same array
            rig_ref[0].battery_swaps += int(low.size)
            sim.new_game()
        if on_event is not None:
            on_event(name, session, match)

    human = SimHuman(
        np.random.default_rng(human_seed),
        options.human,
        board,
        lambda: set(drone_cells(sim, arena)),
        human_choosers(seed),
    )
    rig = _assemble(
        options,
        clock=clock,
        arena=arena,
        mocap=sim.mocap,
        radio=sim.radio,
        camera=camera,
        reader=rig_reader,
        records=records,
        extra_cues=extra_cues,
        on_event=attendant,
        extra_stages=extra_stages,
        record_extra={"clock": "sim", "seed": seed, "human_skill": options.human.skill},
        resting_xy=lambda d: sim.positions_m[d, :2],
        human=human,
        first_cues=(human,),
    )
    rig.sim = sim
    rig.board = board
    rig_ref.append(rig)
    # One frame rendered and read at start-up builds the renderer's and the reader's lookup maps,
    # so the first frame of the first game is no slower than the others.
    camera.request()
    frame = camera.latest()
    if frame is not None:
        rig_reader.read(frame.image)
    return rig


def _utc_stamp() -> dict[str, Any]:
    """When a game on the real rig was recorded (UTC). Simulated records never carry this."""
    import datetime

    return {"recorded_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}


def build_hardware_rig(
    options: SimOptions,
    calib_dir: Path,
    *,
    camera_source: str | int | None = None,
    records: RecordsPort | None = None,
    extra_cues: Sequence[CuePort] = (),
    on_event: Callable[[str, Session, Match], None] | None = None,
    extra_stages: Sequence[Stage] = (),
) -> Rig:
    """The real rig (cflib radio, motion capture, webcam) on the wall clock. `rig.hardware.close()`
    must be called at the end (the kiosk does)."""
    from swarmplay_rt.adapters.hardware import build_hardware_ports
    from swarmplay_rt.rt.clock import WallClock
    from swarmplay_rt.vision.calibration import load_calibration
    from swarmplay_rt.vision.reader import BoardReader

    clock = WallClock()
    calibration = load_calibration(Path(calib_dir) / "camera.toml")
    ports = build_hardware_ports(Path(calib_dir), clock, camera_source=camera_source)
    try:
        if ports.n_drones != options.n_drones:
            options = replace(options, n_drones=ports.n_drones)
        flight_ref: list[Rig] = []
        rig = _assemble(
            options,
            clock=clock,
            arena=ports.arena,
            mocap=ports.mocap,
            radio=ports.radio,
            camera=ports.camera,
            reader=BoardReader(calibration),
            records=records,
            extra_cues=extra_cues,
            on_event=on_event,
            extra_stages=extra_stages,
            record_extra={"clock": "wall"},
            resting_xy=lambda d: flight_ref[0].flight.estimate(d)[:2],
            record_stamp=_utc_stamp,
        )
        flight_ref.append(rig)
    except BaseException:
        ports.close()
        raise
    rig.hardware = ports
    return rig


__all__ = [
    "LoopContext",
    "RecordedCues",
    "Rig",
    "SimOptions",
    "SimWorld",
    "build_hardware_rig",
    "build_sim_world",
    "drone_cells",
]
