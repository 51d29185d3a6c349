"""`swarmplay demo`: simulated games, headless, faster than real time.

Its JSON is a fixed contract (docs/ARCHITECTURE.md, contracts).

The last line of standard output is one JSON object with `--json`; without it, a short summary.
Same seed, same records (`--records FILE`), byte for byte.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from swarmplay_rt.commands._strategy_options import add_strategy_tuning
from swarmplay_rt.errors import InputError

NAME = "demo"
HELP = "play simulated games headless, faster than real time, and report safety and timing figures"
ORDER = 10

STRATEGIES = ("rl", "ib", "adaptive", "minimax", "random", "alternate")
FIRST_MOVERS = ("alternate", "human", "drones")
SKILLS = ("random", "ib", "perfect", "learning")
FAULT_DRONES = 7  # with faults, every pad has a drone: spares take over from failed drones


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--games", type=int, default=3, metavar="N", help="games to play (default 3)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the whole run (default 0)")
    parser.add_argument(
        "--json", action="store_true", help="print the figures as one JSON object (last line)"
    )
    parser.add_argument("--records", type=Path, metavar="FILE", help="write the game records (JSONL) to FILE")
    parser.add_argument(
        "--telemetry", type=Path, metavar="FILE", help="write the telemetry ring (.npz) to FILE"
    )
    parser.add_argument(
        "--strategy",
        default="rl",
        help="drone strategy: rl, ib, adaptive, minimax, random, or alternate (rl/ib every two games)",
    )
    add_strategy_tuning(parser)
    parser.add_argument("--first-mover", default="alternate", help="alternate (default), human or drones")
    parser.add_argument(
        "--drones", type=int, metavar="N", help="number of drones (default 5; 7 with --faults, for spares)"
    )
    parser.add_argument(
        "--human-skill", default="ib", help="simulated person: random, ib (default), perfect, learning"
    )
    parser.add_argument(
        "--think", type=float, default=1.0, metavar="S", help="mean thinking time of the person, seconds"
    )
    parser.add_argument(
        "--mistakes", type=float, default=0.0, metavar="P", help="chance a card goes onto an occupied cell"
    )
    parser.add_argument("--realtime", action="store_true", help="pace the simulation to the wall clock")
    parser.add_argument("--cues", action="store_true", help="print every cue on standard error")
    parser.add_argument(
        "--display",
        action="store_true",
        help="serve the visitor and operator pages (with --realtime to watch)",
    )
    parser.add_argument("--display-port", type=int, default=8321, metavar="P", help="display port (8321)")
    parser.add_argument("--display-host", default="127.0.0.1", metavar="HOST", help="display address")
    parser.add_argument("--lang", default="en", metavar="LANG", help="language of the visitor page: en, de")
    parser.add_argument(
        "--disturb",
        metavar="NAME=VALUE[,...]",
        help="disturb the simulated rig: trim_deg, draft_m_s2, gust_m_s, mocap_noise_mm, mocap_latency_ms, "
        "radio_loss, radio_latency_ms, mass_g, battery_v (see docs/FLIGHT.md)",
    )
    parser.add_argument(
        "--faults",
        metavar="NAME[,NAME...]|all",
        help="inject faults at seeded times, one after the other (see docs/RELIABILITY.md)",
    )


def _check(args: argparse.Namespace) -> None:
    from swarmplay_rt.commands import _validate as valid

    valid.count("--games", args.games, 1, 1_000_000)
    valid.seed("--seed", args.seed)
    if args.strategy not in STRATEGIES:
        raise InputError(f"--strategy must be one of {', '.join(STRATEGIES)}, got {args.strategy!r}")
    from swarmplay_rt.strategy.adaptive import check_human_win_target

    check_human_win_target(args.human_win_target, adaptive=args.strategy == "adaptive")
    if args.first_mover not in FIRST_MOVERS:
        raise InputError(f"--first-mover must be one of {', '.join(FIRST_MOVERS)}, got {args.first_mover!r}")
    if args.human_skill not in SKILLS:
        raise InputError(f"--human-skill must be one of {', '.join(SKILLS)}, got {args.human_skill!r}")
    if args.drones is None:
        args.drones = FAULT_DRONES if args.faults else 5
    needed = 4 if args.first_mover == "human" else 5
    if args.drones < needed:
        raise InputError(f"--drones must be at least {needed} to finish a game ({args.drones} given)")
    pads = valid.pads_in_arena()
    if args.drones > pads:
        raise InputError(f"--drones {args.drones} is more than the {pads} pads of the arena")
    if not (0.0 <= args.mistakes <= 1.0):  # NaN fails too
        raise InputError(f"--mistakes is a probability 0..1, got {args.mistakes}")
    valid.number("--think", args.think, 0.0, 600.0)
    if args.display:
        valid.free_port("--display-port", args.display_host, args.display_port)
    else:
        valid.count("--display-port", args.display_port, 0, 65535)
    from swarmplay_rt.display.messages import check_language

    check_language(args.lang)
    if args.display and args.faults is not None:
        raise InputError("--display and --faults cannot be combined; watch faults with swarmplay kiosk --sim")
    args.disturbances = None
    if args.disturb is not None:
        from swarmplay_rt.sim.disturbances import parse_disturbances

        args.disturbances = parse_disturbances(args.disturb)
    if args.faults is not None:
        from swarmplay_rt.faults import parse_fault_names

        args.fault_names = parse_fault_names(args.faults)


def run(args: argparse.Namespace) -> int:
    _check(args)
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.match.cues import TerminalCues
    from swarmplay_rt.match.records import JsonlRecords, MemoryRecords
    from swarmplay_rt.ports import RecordsPort
    from swarmplay_rt.rt.gc_policy import freeze_after_startup, restore
    from swarmplay_rt.sim.human import HumanConfig

    think = max(0.0, args.think)
    options = SimOptions(
        seed=args.seed,
        games=args.games,
        n_drones=args.drones,
        first_mover=args.first_mover,
        strategy=args.strategy,
        human_win_target=args.human_win_target,
        ib_random_factor=args.ib_random_factor,
        human=HumanConfig(
            skill=args.human_skill, think_s=(0.5 * think, 1.5 * think), mistake_rate=args.mistakes
        ),
        disturbances=args.disturbances,
    )
    records: RecordsPort = JsonlRecords(args.records, truncate=True) if args.records else MemoryRecords()
    extra_cues = [TerminalCues(sys.stderr)] if args.cues else []
    faulted = feed = None
    if args.faults is not None:
        from swarmplay_rt.faults.run import build_faulted_world

        faulted = build_faulted_world(
            options,
            args.fault_names,
            records=records,
            extra_cues=extra_cues,
            operator_sink=(lambda line: print(line, file=sys.stderr)) if args.cues else None,
            realtime=args.realtime,
        )
        world = faulted.rig
        records = faulted.records
    else:
        world = build_sim_world(options, records=records, extra_cues=extra_cues, realtime=args.realtime)
        if args.display:
            from swarmplay_rt.display.feed import DisplayFeed

            feed = DisplayFeed.on_new_server(args.display_host, args.display_port, lang=args.lang)
            feed.attach(world)
            world.attach(cues=[feed], on_event=feed.on_event, stages=[("display", feed.stage)])
            print(feed.serve(), file=sys.stderr)
    freeze_after_startup()
    wall_start = time.perf_counter()
    try:
        if faulted is not None:
            faulted.run()
        else:
            world.run()
    finally:
        wall_s = time.perf_counter() - wall_start
        restore()
        world.stop_workers()
        records.close()
        if feed is not None:
            feed.stop_serving()
    summary = world.summary()
    summary["wall_time_s"] = round(wall_s, 3)
    summary["speedup"] = round(summary["sim_time_s"] / wall_s, 1) if wall_s > 0 else None
    summary["seed"] = args.seed
    summary["games_asked"] = args.games
    if args.disturbances is not None:
        summary["disturbances"] = args.disturbances.asked()
    failed_faults = 0
    if faulted is not None:
        verdicts = faulted.judge()
        summary["faults_injected"] = sum(v.fired for v in verdicts)
        summary["faults_survived"] = sum(v.survived for v in verdicts)
        summary["faults"] = [v.as_dict() for v in verdicts]
        summary["faults_not_fired"] = [
            n for n in args.fault_names if n not in {v.name for v in verdicts if v.fired}
        ]
        summary["records_unwritten"] = len(faulted.records.pending)
        summary["records_dropped"] = faulted.records.dropped
        summary["operator_messages"] = faulted.operator.count
        # Strict: a fault asked for that never fired was not survived, it was not tried.
        failed_faults = sum(not v.survived for v in verdicts)
    if args.telemetry:
        world.telemetry.save(args.telemetry)
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(_human_summary(summary))
    return 1 if summary["out_of_service"] or failed_faults else 0


def _human_summary(s: dict[str, Any]) -> str:
    o = s["outcomes"]
    sep = "n/a" if s["min_separation_m"] is None else f"{s['min_separation_m']:.3f} m"
    land = "n/a" if s["max_landing_error_m"] is None else f"{s['max_landing_error_m'] * 1000:.0f} mm"
    lines = [
        f"Played {s['games']} game(s): drones won {o['drones']}, the person won {o['human']}, "
        f"draws {o['draw']}.",
        f"Simulated {s['sim_time_s']:.1f} s in {s['wall_time_s']:.1f} s of wall time "
        f"({s['speedup']}x real time).",
        f"Collisions {s['collisions']}, geofence violations {s['geofence_violations']}, "
        f"closest approach {sep}, worst landing {land}.",
        f"Tick compute p99 {s['p99_tick_compute_ms']:.2f} ms, max {s['max_tick_compute_ms']:.2f} ms; "
        f"deadline misses {s['deadline_misses']}.",
    ]
    if s["out_of_service"]:
        lines.append("The session went out of service (see the records).")
    return "\n".join(lines)
