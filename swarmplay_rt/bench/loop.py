"""Benchmark: wall-clock lateness of the fixed-rate loop (empty stages, real clock)."""

from __future__ import annotations

from swarmplay_rt.bench import Figures
from swarmplay_rt.rt.clock import WallClock
from swarmplay_rt.rt.gc_policy import freeze_after_startup, restore
from swarmplay_rt.rt.loop import TickLoop

TITLE = "Tick loop: wall-clock lateness at 100 Hz"


def run(quick: bool) -> Figures:
    ticks = 300 if quick else 3000
    loop = TickLoop(WallClock(), [("idle", lambda tick: None)])
    freeze_after_startup()
    try:
        stats = loop.run(max_ticks=ticks)
    finally:
        restore()
    lateness = stats.lateness()
    return {
        "ticks": stats.ticks,
        "period_ms": loop.period_ns / 1e6,
        "lateness_p50_us": lateness.p50_ns / 1e3,
        "lateness_p99_us": lateness.p99_ns / 1e3,
        "lateness_max_us": lateness.max_ns / 1e3,
        "overruns": stats.overruns,
        "skipped_ticks": stats.skipped_ticks,
    }


def markdown(result: Figures) -> str:
    return "\n".join(
        [
            f"{result['ticks']} ticks of {result['period_ms']:g} ms on the wall clock (sleep, then spin",
            "the last 0.2 ms), garbage collector frozen. Lateness = tick start minus its absolute deadline.",
            "",
            "| lateness p50 | lateness p99 | lateness max | overruns | skipped ticks |",
            "|---:|---:|---:|---:|---:|",
            f"| {result['lateness_p50_us']:.1f} us | {result['lateness_p99_us']:.1f} us | "
            f"{result['lateness_max_us']:.1f} us | {result['overruns']} | {result['skipped_ticks']} |",
        ]
    )
