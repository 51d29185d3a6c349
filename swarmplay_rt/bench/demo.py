"""Benchmark: the headless demo, end to end (simulation, flight, vision at turn boundaries, match).

Target: 100 games in at most 3 minutes on this machine, at least 40 times faster than real time.
quick=True plays 2 games (a smoke run).

The run is the one `swarmplay demo --games N --seed 1 --json` makes (the same options, the same
window of wall time: `world.run()` alone), so its `speedup` is the figure the command prints on
the same host. Wall time on a shared machine measures the other work on it as much as this code,
so each run also gives the host's load average over it and the speedup on the process's CPU time
(simulated time over the CPU time of all its threads: the tick and the board reader, which the
tick waits for in simulation). On a quiet host the two speedups agree; a wall figure well below
the CPU one was made on a busy host.
"""

from __future__ import annotations

import os
import time

from swarmplay_rt.bench import Figures

TITLE = "Demo: simulated games end to end"


def _play(games: int, seed: int) -> Figures:
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.rt.gc_policy import freeze_after_startup, restore
    from swarmplay_rt.sim.human import HumanConfig

    think = 1.0  # the demo's default thinking time
    world = build_sim_world(
        SimOptions(seed=seed, games=games, human=HumanConfig(think_s=(0.5 * think, 1.5 * think)))
    )
    freeze_after_startup()
    load_before = os.getloadavg()[0]
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        world.run()
    finally:
        wall_s, cpu_s = time.perf_counter() - wall0, time.process_time() - cpu0
        restore()
        world.stop_workers()
    s = world.summary()
    stats = world.loop.stats
    stages_p50_us = {name: round(stats.stage(name).p50_ns / 1e3, 1) for name in stats.stage_names}
    match = stats.stage("match")
    return {
        "games": s["games"],
        "outcomes": s["outcomes"],
        "collisions": s["collisions"],
        "sim_time_s": s["sim_time_s"],
        "wall_time_s": round(wall_s, 2),
        "cpu_time_s": round(cpu_s, 2),
        "speedup": round(s["sim_time_s"] / wall_s, 1),
        "cpu_speedup": round(s["sim_time_s"] / cpu_s, 1) if cpu_s > 0 else None,
        # the host's 1-minute load average at the start and at the end (2 cores: above 2, this
        # run shared them)
        "load_avg": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "ticks": s["ticks"],
        "wall_us_per_tick": round(wall_s / max(1, s["ticks"]) * 1e6, 1),
        "p99_tick_compute_ms": s["p99_tick_compute_ms"],
        "max_tick_compute_ms": s["max_tick_compute_ms"],
        "match_stage_p99_ms": round(match.p99_ns / 1e6, 3),
        "stage_p50_us": stages_p50_us,
        # what the stages do not cover is mostly the physics, integrated on the clock's listener
        "outside_stages_us_per_tick": round(
            (wall_s * 1e6 - sum(stages_p50_us.values()) * s["ticks"]) / max(1, s["ticks"]), 1
        ),
        "deadline_misses": s["deadline_misses"],
    }


def run(quick: bool) -> Figures:
    sizes = (2,) if quick else (10, 100)
    return {"runs": [_play(games, seed=1) for games in sizes]}


def _x(speedup: float | None) -> str:
    return "n/a" if speedup is None else f"{speedup:.1f}x"


def _load(load: list[float] | None) -> str:
    return "n/a" if not load else " - ".join(f"{v:.1f}" for v in load)


def markdown(result: Figures) -> str:
    lines = [
        "`swarmplay demo` in process (seed 1, strategy rl, alternating first mover, simulated person of",
        "Improved Basic skill thinking 0.5-1.5 s), garbage collector frozen. Wall and CPU time of the",
        "loop only (start-up excluded); tick compute from the loop's own meter (wall clock, so it",
        "includes time the VM lost to other work). The same run as `swarmplay demo --games N --seed 1`:",
        "its wall speedup is what the command prints on the same host. On CPU: simulated time over the",
        "CPU time of the process's threads (the tick and the board reader it waits for), what a quiet",
        "host gives on the wall; the host's load average at the start and end of the run says how",
        "busy it was (2 cores).",
        "",
        "| games | sim time | wall time | CPU time | faster than real time | on CPU | host load | "
        "us per tick | tick p99 | tick max | collisions |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in result["runs"]:
        lines.append(
            f"| {r['games']} | {r['sim_time_s']:.0f} s | {r['wall_time_s']:.1f} s | "
            f"{r['cpu_time_s']:.1f} s | "
            f"{r['speedup']:.1f}x | {_x(r.get('cpu_speedup'))} | {_load(r.get('load_avg'))} | "
            f"{r['wall_us_per_tick']:.0f} | {r['p99_tick_compute_ms']:.2f} ms | "
            f"{r['max_tick_compute_ms']:.1f} ms | {r['collisions']} |"
        )
    last = result["runs"][-1]
    names = list(last["stage_p50_us"])
    lines += [
        "",
        f"Per-tick compute by stage (median, microseconds, {last['games']}-game run). The rest of the",
        "average tick is the physics (integrated on the simulated clock's listener, outside the stages),",
        "the loop's bookkeeping and the occasional camera tick above the medians:",
        "",
        "| " + " | ".join(names) + " | rest |",
        "|" + "---:|" * (len(names) + 1),
        "| "
        + " | ".join(f"{last['stage_p50_us'][n]:.0f}" for n in names)
        + f" | {last['outside_stages_us_per_tick']:.0f} |",
    ]
    return "\n".join(lines)
