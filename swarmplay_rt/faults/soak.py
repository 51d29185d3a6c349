"""A long unattended simulated kiosk session with faults sprinkled in, measured game by game.

    result = run_soak(games=500, seed=1)      # tools/soak.py is the command
    result["memory"]["objects_growth"]         # tracked objects after warm-up, last minus first

Memory is the number of objects the garbage collector tracks (`gc.get_objects()`, everything made
after start-up: the loop freezes the start-up objects) and the process's resident size, sampled
after every game. Loop figures per game come from the simulated clock (ticks, overruns, skipped
ticks); tick compute times are wall-clock and so are machine-dependent (shared VMs steal the CPU).
"""

from __future__ import annotations

import gc
import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmplay_rt.faults.catalogue import FAULTS

if TYPE_CHECKING:
    from swarmplay_rt.match.match import Match
    from swarmplay_rt.match.session import Session

SOAK_FAULTS = tuple(name for name, spec in FAULTS.items() if not spec.ends_session)


KIOSK_ABANDON_AFTER_NS = 180_000_000_000  # `swarmplay kiosk --abandon-after` default, 180 s


def _rss_kb() -> int:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * (os.sysconf("SC_PAGE_SIZE") // 1024)
    except (OSError, ValueError):
        return 0


def run_soak(
    games: int,
    seed: int = 1,
    *,
    records_path: str | os.PathLike[str] | None = None,
    fault_gap_s: tuple[float, float] = (20.0, 60.0),
    warm_up_games: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Play `games` simulated games with the soak faults cycling at a seeded 20-60 s apart."""
    from swarmplay_rt.app import SimOptions
    from swarmplay_rt.faults.run import build_faulted_world
    from swarmplay_rt.match.match import MatchConfig
    from swarmplay_rt.match.records import JsonlRecords, MemoryRecords, read_records
    from swarmplay_rt.rt.gc_policy import freeze_after_startup, restore
    from swarmplay_rt.sim.human import HumanConfig

    warm = warm_up_games if warm_up_games is not None else max(2, min(20, games // 10))
    samples: list[dict[str, Any]] = []
    wall0 = time.perf_counter()

    records = JsonlRecords(records_path, truncate=True) if records_path is not None else MemoryRecords()
    options = SimOptions(
        seed=seed,
        games=games,
        n_drones=7,
        human=HumanConfig(skill="learning", think_s=(0.5, 1.5), mistake_rate=0.05),
        resume_after_out_of_service=3,  # as the kiosk does
        # As the kiosk does too: a game nobody can finish (a drone down on the board that makes a
        # cell unreadable, a person who walked away) is abandoned and the drones go home.
        match=MatchConfig(abandon_after_ns=KIOSK_ABANDON_AFTER_NS),
    )
    world = build_faulted_world(
        options,
        SOAK_FAULTS,
        records=records,
        fault_gap_s=fault_gap_s,
        repeat_faults=True,
    )
    rig = world.rig

    def on_event(name: str, session: Session, match: Match) -> None:
        if name != "game_recorded":
            return
        stats = rig.loop.stats
        tick = stats.tick()
        samples.append(
            {
                "game": session.games_finished,
                "objects": len(gc.get_objects()),
                "rss_kb": _rss_kb(),
                "sim_s": rig.clock.now_ns() / 1e9,
                "ticks": int(stats.ticks),
                "overruns": int(stats.overruns),
                "skipped": int(stats.skipped_ticks),
                "p50_tick_ms": tick.p50_ns / 1e6,
                "p99_tick_ms": tick.p99_ns / 1e6,
                "outcome": match.outcome,
            }
        )
        if progress is not None and session.games_finished % 10 == 0:
            progress(
                f"game {session.games_finished}: objects {samples[-1]['objects']}, "
                f"rss {samples[-1]['rss_kb']} kB, {time.perf_counter() - wall0:.0f} s"
            )

    rig.add_event_hook(on_event)
    freeze_after_startup()
    try:
        world.run()
    finally:
        restore()
        world.records.close()
    wall_s = time.perf_counter() - wall0
    verdicts = world.judge()
    if isinstance(records, MemoryRecords):
        recorded, truncated = len(records.lines), 0
    else:
        read = read_records(records.path)
        recorded, truncated = len(read.records), len(read.truncated_lines)
    session = world.rig.session
    summary = world.rig.summary()
    after = samples[warm - 1 :] if len(samples) >= warm else samples
    objects = np.array([s["objects"] for s in after], dtype=float)
    rss = np.array([s["rss_kb"] for s in after], dtype=float)
    slope = float(np.polyfit(np.arange(len(objects)), objects, 1)[0]) if len(objects) >= 3 else 0.0
    per_game_ticks = np.diff([0] + [s["ticks"] for s in samples])
    per_game_overruns = np.diff([0] + [s["overruns"] for s in samples])
    deciles = [samples[min(len(samples) - 1, round(k * (len(samples) - 1) / 4))] for k in range(5)]
    return {
        "games": session.games_finished,
        "records": recorded,
        "records_truncated": truncated,
        "records_lost": session.games_finished - recorded,
        "records_dropped": world.records.dropped,
        "out_of_service": session.out_of_service,
        "out_of_service_games": session.out_of_service_games,
        "collisions": summary["collisions"],
        "geofence_violations": summary["geofence_violations"],
        "stage_faults": summary["stage_faults"],
        "faults_fired": sum(v.fired for v in verdicts),
        "faults_survived": sum(v.survived for v in verdicts),
        "faults_failed": [v.as_dict() for v in verdicts if v.fired and not v.survived],
        "faults_by_name": {
            name: [
                sum(v.fired for v in verdicts if v.name == name),
                sum(v.survived for v in verdicts if v.name == name),
            ]
            for name in SOAK_FAULTS
        },
        "memory": {
            "warm_up_games": warm,
            "objects_after_warm_up": int(objects[0]) if len(objects) else None,
            "objects_max": int(objects.max()) if len(objects) else None,
            "objects_last": int(objects[-1]) if len(objects) else None,
            "objects_growth": int(objects[-1] - objects[0]) if len(objects) else None,
            "objects_per_game_slope": round(slope, 3),
            "rss_kb_after_warm_up": int(rss[0]) if len(rss) else None,
            "rss_kb_max": int(rss.max()) if len(rss) else None,
            "rss_growth_kb": int(rss[-1] - rss[0]) if len(rss) else None,
        },
        "loop": {
            "ticks": summary["ticks"],
            "deadline_misses": summary["deadline_misses"],
            "skipped_ticks": summary["skipped_ticks"],
            "ticks_per_game_median": float(np.median(per_game_ticks)) if samples else None,
            "overruns_per_game_max": int(per_game_overruns.max()) if samples else None,
            "p99_tick_ms_at_quartiles": [round(s["p99_tick_ms"], 3) for s in deciles] if samples else [],
            "p50_tick_ms_at_quartiles": [round(s["p50_tick_ms"], 3) for s in deciles] if samples else [],
        },
        "operator_messages": world.operator.count,
        "attendant_moves": len(world.attendant.moves) if world.attendant is not None else 0,
        "sim_time_s": summary["sim_time_s"],
        "wall_time_s": round(wall_s, 1),
        "seed": seed,
    }


def soak_lines(result: dict[str, Any]) -> list[str]:
    """A few human-readable lines of a soak result."""
    m, loop = result["memory"], result["loop"]
    return [
        f"{result['games']} games, {result['records']} recorded, {result['records_lost']} lost; "
        f"faults {result['faults_survived']}/{result['faults_fired']} survived",
        f"objects after warm-up {m['objects_after_warm_up']}, last {m['objects_last']} "
        f"(growth {m['objects_growth']}, {m['objects_per_game_slope']}/game); "
        f"rss growth {m['rss_growth_kb']} kB",
        f"ticks {loop['ticks']}, deadline misses {loop['deadline_misses']}, p99 tick ms at quartiles "
        f"{loop['p99_tick_ms_at_quartiles']}",
        f"simulated {result['sim_time_s']} s in {result['wall_time_s']} s",
    ]


__all__ = ["SOAK_FAULTS", "run_soak", "soak_lines"]
