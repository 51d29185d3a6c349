"""The simulated rig (`swarmplay demo`, `kiosk --sim`, the soak, the tests): physics, simulated mocap,
radio and camera, and a simulated person, on the simulated clock.

    rig = build_sim_world(SimOptions(seed=1, games=3))
    rig.run()                  # ticks until the session is done
    rig.summary()              # the figures of the demo's JSON contract
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from swarmplay_rt.app.options import SimOptions
from swarmplay_rt.app.rig import Rig, SessionHook, assemble
from swarmplay_rt.match.match import Match
from swarmplay_rt.match.session import Session
from swarmplay_rt.ports import CuePort, RecordsPort
from swarmplay_rt.rt.loop import Stage
from swarmplay_rt.sim.board_scene import drone_cells, scene_source
from swarmplay_rt.sim.human import PhysicalBoard, SimHuman


def human_choosers(seed: int) -> dict[str, Callable[[int, int], int]]:
    """The simulated person's move choosers by skill, seeded apart from the drones' strategies."""
    from swarmplay_rt.strategy import make_strategy

    ib = make_strategy("ib", seed=seed + 11)
    perfect = make_strategy("minimax", seed=seed + 13)
    return {"ib": ib.choose, "perfect": perfect.choose}


def sim_clock(*, realtime: bool = False) -> Any:
    """The simulated rig's clock: as fast as the CPU allows, or paced to the wall clock (realtime)."""
    from swarmplay_rt.rt.clock import SimClock

    return paced_sim_clock() if realtime else SimClock()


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


def build_sim_world(
    options: SimOptions,
    *,
    records: RecordsPort | None = None,
    extra_cues: Sequence[CuePort] = (),
    on_event: SessionHook | None = None,
    extra_stages: Sequence[Stage] = (),
    realtime: bool = False,
    clock: Any = None,
) -> Rig:
    """The simulated rig wired to the session and the loop, ready to `run()`.

    clock: a fresh simulated clock (`sim_clock`), when something built before the rig (resilient
    records) must read it; None: one is made (paced to the wall clock when realtime).
    extra_cues, on_event, extra_stages: attached to the built rig (`Rig.attach`).
    """
    from swarmplay_rt.adapters.board_worker import BoardReadWorker
    from swarmplay_rt.adapters.camera_sim import SimCamera
    from swarmplay_rt.arena import load_arena
    from swarmplay_rt.sim import SwarmSim
    from swarmplay_rt.sim.world import BATTERY_FULL_V
    from swarmplay_rt.vision.camera_model import default_sim_calibration
    from swarmplay_rt.vision.reader import BoardReader

    seed = int(options.seed)
    sim_seed, camera_seed, human_seed = np.random.SeedSequence(seed).spawn(3)
    clock = clock if clock is not None else sim_clock(realtime=realtime)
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
    rig_reader = BoardReader(calibration)
    reads = None
    if options.board_reads == "worker":
        reads = BoardReadWorker(rig_reader, handover_after_ns=options.board_read_after_ns)
    elif options.board_reads != "tick":
        raise ValueError(f"board_reads must be 'worker' or 'tick', not {options.board_reads!r}")
    human = SimHuman(
        np.random.default_rng(human_seed),
        options.human,
        board,
        lambda: set(drone_cells(sim, arena)),
        human_choosers(seed),
    )
    rig = assemble(
        options,
        clock=clock,
        arena=arena,
        mocap=sim.mocap,
        radio=sim.radio,
        camera=camera,
        reader=rig_reader,
        records=records,
        record_extra={"clock": "sim", "seed": seed, "human_skill": options.human.skill},
        resting_xy=lambda d: sim.positions_m[d, :2],
        human=human,
        reads=reads,
    )
    rig.sim = sim
    rig.board = board

    def attendant(name: str, session: Session, match: Match) -> None:
        """Between games (every drone on its pad) fresh batteries go into the drones that need one."""
        if name == "game_recorded":
            low = np.flatnonzero(sim.battery_v < options.battery_swap_below_v)
            sim.battery_v[low] = BATTERY_FULL_V  # in place: the simulated radio reads the same array
            rig.battery_swaps += int(low.size)
            sim.new_game()  # a draft, if any, blows from a new direction

    rig.add_event_hook(attendant)
    rig.attach(cues=extra_cues, on_event=on_event, stages=extra_stages)
    # One frame rendered and read at start-up builds the renderer's and the reader's lookup maps,
    # so the first frame of the first game is no slower than the others.
    camera.request()
    frame = camera.latest()
    if frame is not None:
        rig_reader.read(frame.image)
    return rig
