"""Benchmark: CPU time of the flight pipeline per tick (mocap in -> setpoints out), 1 to 49 drones.

The simulated swarm flies in a 7 x 7 grid of pads; every drone takes off, transits 0.2 m and lands,
all at once, and `FlightStack.step` is timed on every tick while all of them are airborne (filters,
trajectories, PID, safety, setpoints), by the stage meter of the product's tick loop (rt/loop.py).
The same seeded run is repeated; because it is deterministic
the work of tick k is identical in every repetition, so the per-tick minimum over repetitions
strips the time this shared VM loses to its host (the raw p99 of each repetition is reported
too). Physics (1 kHz integration, mocap and radio simulation) is timed apart, per tick.
The garbage collector is frozen during measurement, as in the loop.
"""

from __future__ import annotations

import time
import tomllib

import numpy as np

from swarmplay_rt.arena import DEFAULT_ARENA_PATH, Arena, arena_from_mapping
from swarmplay_rt.bench import Figures
from swarmplay_rt.rt.gc_policy import freeze_after_startup, restore

TITLE = "Flight pipeline: CPU time per tick"


def grid_arena(n_pads: int = 49, spacing_m: float = 0.5) -> Arena:
    """The default arena with a square grid of pads beside the board (for many-drone runs)."""
    with DEFAULT_ARENA_PATH.open("rb") as f:
        data = tomllib.load(f)
    side = int(np.ceil(np.sqrt(n_pads)))
    pads = [[-1.0 - spacing_m * (k % side), -1.5 + spacing_m * (k // side), 0.05] for k in range(n_pads)]
    data["pads"]["positions_m"] = pads
    data["geofence"]["min_m"] = [-1.5 - spacing_m * side, -2.5, -0.05]
    data["geofence"]["max_m"] = [1.0, 2.5, 2.5]
    return arena_from_mapping(data, source="<grid arena>")


def _one_run(arena: Arena, n: int, seed: int, flight_ticks: int) -> tuple[np.ndarray, np.ndarray, float]:
    """One seeded run on the product's tick loop (sim.runner.FlightRun); the loop meters each stage."""
    from swarmplay_rt.sim.runner import FlightRun

    run = FlightRun(arena, n, seed=seed, time_physics=True)
    run.run_s(0.6)  # filters converge
    t0 = time.perf_counter()
    for i in range(n):
        p = arena.pads_m[i]
        if not run.stack.fly_to(i, (float(p[0]), float(p[1]) + 0.2)):
            raise RuntimeError(f"drone {i} refused its benchmark flight")
    schedule_ms = (time.perf_counter() - t0) * 1e3
    freeze_after_startup()
    try:
        run.run_ticks(flight_ticks)
    finally:
        restore()
    if int(run.stack.flying_mask.sum()) != n:
        raise RuntimeError("not every drone was airborne during the measurement")
    stats = run.loop.stats
    # The step: mocap frame and link status in, setpoints out (the inputs and flight stages).
    step_ns = stats.stage_series("inputs", flight_ticks) + stats.stage_series("flight", flight_ticks)
    # The simulation: physics integrated up to the tick (before its stages) and the radio hand-over.
    physics = np.asarray(run.physics_ns[-flight_ticks:], dtype=np.int64)
    phys_ns = physics + stats.stage_series("radio", flight_ticks)
    return step_ns, phys_ns, schedule_ms


def run(quick: bool) -> Figures:
    arena = grid_arena()
    counts = [1, 5] if quick else [1, 5, 10, 25, 49]
    reps = 2 if quick else 5
    flight_ticks = 40 if quick else 150
    rows: list[dict[str, float]] = []
    for n in counts:
        steps, phys, sched = [], [], []
        for _ in range(reps):
            s, p, ms = _one_run(arena, n, seed=7, flight_ticks=flight_ticks)
            steps.append(s)
            phys.append(p)
            sched.append(ms)
        steps_a = np.array(steps)
        best = steps_a.min(axis=0)  # per-tick minimum over identical repetitions
        raw_p99 = [float(np.percentile(s, 99)) for s in steps_a]
        rows.append(
            {
                "drones": n,
                "ticks": flight_ticks,
                "repetitions": reps,
                "step_p50_ms": float(np.percentile(best, 50)) / 1e6,
                "step_p99_ms": float(np.percentile(best, 99)) / 1e6,
                "step_max_ms": float(best.max()) / 1e6,
                "raw_step_p99_ms_median": float(np.median(raw_p99)) / 1e6,
                "per_drone_p50_us": float(np.percentile(best, 50)) / 1e3 / n,
                "physics_p50_ms": float(np.percentile(np.array(phys).min(axis=0), 50)) / 1e6,
                "schedule_all_ms_median": float(np.median(sched)),
            }
        )
    by_n = {r["drones"]: r for r in rows}
    result: Figures = {"rows": rows, "budget_ms": {"5": 0.5, "49": 3.0}}
    if 5 in by_n:
        result["p99_5_drones_ms"] = by_n[5]["step_p99_ms"]
    if 49 in by_n:
        result["p99_49_drones_ms"] = by_n[49]["step_p99_ms"]
        result["growth_49_over_1"] = by_n[49]["step_p50_ms"] / by_n[1]["step_p50_ms"]
    return result


def markdown(result: Figures) -> str:
    lines = [
        "`FlightStack.step` (filterpy Kalman filter per drone, one Ruckig step per drone, PID per drone,",
        "safety pass, setpoints) timed on every tick while all drones fly; per-tick minimum over identical",
        "seeded repetitions (the raw p99 of single runs, which include the VM's stolen time, beside it).",
        "Budget: p99 <= 0.5 ms with 5 drones, <= 3 ms with 49. Physics is timed apart.",
        "",
        "| drones | step p50 | step p99 | step max | raw p99 (median run) | per drone p50 | physics p50 "
        "| schedule all |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['drones']} | {r['step_p50_ms']:.3f} ms | {r['step_p99_ms']:.3f} ms "
            f"| {r['step_max_ms']:.3f} ms | {r['raw_step_p99_ms_median']:.3f} ms "
            f"| {r['per_drone_p50_us']:.1f} us | {r['physics_p50_ms']:.3f} ms "
            f"| {r['schedule_all_ms_median']:.1f} ms |"
        )
    if "growth_49_over_1" in result:
        lines += ["", f"Median step time grows {result['growth_49_over_1']:.1f}x from 1 to 49 drones."]
    return "\n".join(lines)
