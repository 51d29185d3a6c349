"""Where the drones' answer time goes: each answer split into its stages, on the simulated clock.

    .venv/bin/python tools/response_breakdown.py [--games 10] [--seed 4] [--disturb NAME=VALUE,...]

Plays the same games as `swarmplay demo --games N --seed S` (same options, same seed, so the same
records) and splits every drone answer to a human move into:

  confirm   the hand leaves the board -> the debouncer confirms the move (camera frames, debounce)
  choose    confirmed -> the strategy's choice (one lookup, in the same tick today)
  cue       the hand leaves the board -> the "drone coming" cue (may come before "confirm")
  lift_off  the last of those moments -> the drone lifts off (the warning the person is given)
  flight    lift-off -> touchdown (confirmed by mocap), split into
    transit   lift-off -> the descent begins (climb and transit)
    descent   -> the drone is over its cell, its descent's reference at rest
    align     -> the touchdown begins (the drone within 8 mm of its spot and slow)
    touchdown -> the touchdown confirmed by mocap, motors off
  response  the hand leaves the board -> touchdown (the demo's response_s_p50 / response_s_max)
  warning   the cue -> lift-off (the demo's warning_lead_s_min)

and prints, per stage, the median, the smallest and the largest over the answers (seconds).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

STAGES = (
    "confirm",
    "choose",
    "cue",
    "lift_off",
    "flight",
    "transit",
    "descent",
    "align",
    "touchdown",
    "response",
    "warning",
)


def breakdown(games: int, seed: int, disturb: str | None) -> list[dict[str, float]]:
    """The stages (seconds) of every answer of `swarmplay demo --games games --seed seed`."""
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.sim.disturbances import parse_disturbances
    from swarmplay_rt.sim.human import HumanConfig

    options = SimOptions(
        seed=seed,
        games=games,
        n_drones=5,
        human=HumanConfig(skill="ib", think_s=(0.5, 1.5), mistake_rate=0.0),
        disturbances=parse_disturbances(disturb) if disturb else None,
    )
    world = build_sim_world(options)
    world.run()
    return [a.stages_s() for a in world.answers]


def table(rows: list[dict[str, float]]) -> str:
    lines = [
        f"{len(rows)} answers",
        "| stage | median | min | max |",
        "|---|---:|---:|---:|",
    ]
    for name in STAGES:
        v = np.array([r[name] for r in rows])
        lines.append(f"| {name} | {np.median(v):.2f} s | {v.min():.2f} s | {v.max():.2f} s |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--games", type=int, default=10)
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--disturb", default=None, metavar="NAME=VALUE[,...]")
    parser.add_argument("--rows", action="store_true", help="also print every answer")
    args = parser.parse_args(argv)
    rows = breakdown(args.games, args.seed, args.disturb)
    if not rows:
        print("no answers to a human move were played", file=sys.stderr)
        return 1
    if args.rows:
        for r in rows:
            print(" ".join(f"{k}={r[k]:.2f}" for k in STAGES))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
