"""The options a rig is built from (`swarmplay demo`, `kiosk`, `kiosk --sim`, the soak, the tests)."""

from __future__ import annotations

from dataclasses import dataclass, field

from swarmplay_rt.match.match import MatchConfig
from swarmplay_rt.sim.disturbances import Disturbances
from swarmplay_rt.sim.human import HumanConfig


@dataclass(frozen=True, slots=True)
class SimOptions:
    """Everything a session needs. Times in seconds of simulated time.

    The real rig reads the same options; the simulation-only ones (seed of the world, the person,
    the camera's size and difficulty, battery swaps, the physics step) are ignored there.
    """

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
    # The adaptive strategy's target human win rate per visitor (None: its default, 0.3).
    human_win_target: float | None = None
    # Improved Basic's reading of the paper's random factor, "develop" or "block" (docs/STRATEGY.md).
    ib_random_factor: str = "develop"
    # A person waited for longer than this (seconds) is taken for a new visitor (app/visitors.py).
    visitor_gap_s: float = 60.0
    # A study's participants play this many games each; each is a new visitor (None: not a study).
    games_per_visitor: int | None = None
    telemetry_capacity: int = 1 << 14
    # Between games the attendant swaps the battery of every drone below this voltage (simulation).
    battery_swap_below_v: float = 3.85
    physics_dt_ns: int = 1_000_000  # 1 kHz: 10 physics steps per tick, 15 per motor time constant
    # Fresh games after a game that went out of service, in a row, before the session ends (kiosk).
    resume_after_out_of_service: int = 0
    # Disturbances of the simulated rig (`--disturb`; None: the default rig).
    disturbances: Disturbances | None = None
    # Board reading off the tick: "worker" (a thread, adapters/board_worker.py) or "tick" (read on
    # the tick thread). In simulation a frame's reading is handed over this long (ns) after the
    # frame reached the reader, waiting for the worker then, so a seed replays tick for tick: the
    # next tick, as on the real rig, whose reader takes about 6 ms of a 10 ms tick (BENCHMARKS.md).
    board_reads: str = "worker"
    board_read_after_ns: int = 10_000_000
