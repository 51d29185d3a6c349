"""Measure adaptive play: the human win rate it gives simulated people, per target and person.

    python tools/adaptive_play.py [--games 100] [--seeds 5] [--visit 4] [--json FILE] [--markdown]

For every target P (0.1 .. 0.6) and simulated person it plays, with the shipped policy.npz and
first movers alternating:
- "one person": one person plays `--games` games in a row (one visit, no reset);
- "visitors": `--games` games by a stream of people of the same kind, `--visit` games each, with
  `new_visitor()` between them (the kiosk's case);
- the first-game rate: how often the person wins the first game of a visit (the prior's aim).
over `--seeds` seeds each (seed k: drones seed k, people seeds 1000 k + i). People: "random", "ib"
(Improved Basic), "perfect" (minimax), which the acceptance figures are about, and two the
controller's model does not contain as such: "sloppy" (perfect, a random cell 30% of the time, in
the model's family at skill 0.7) and "learning" (skill rising from 0 to 1 over a visit's games,
outside it). Exit 1 if a mean over seeds misses P by more than 10 points for random, ib or perfect.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
from pathlib import Path

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import make_strategy
from swarmplay_rt.strategy.minimax import BEST_CELL_LIST
from swarmplay_rt.strategy.simulate import first_movers, play_game

TARGETS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
ACCEPTANCE_PEOPLE = ("random", "ib", "perfect")
PEOPLE = (*ACCEPTANCE_PEOPLE, "sloppy", "learning")
TOLERANCE = 0.10


class SkilledPerson:
    """Plays O: the perfect move with probability `skill`, else a random cell; `skill_step` is added
    after every game (the "learning" person)."""

    name = "skilled"

    def __init__(self, skill: float, seed: int, skill_step: float = 0.0) -> None:
        self.skill = skill
        self.step = skill_step
        self._rng = random.Random(seed)

    def choose(self, code: int, player: int) -> int:
        if self._rng.random() < self.skill:
            return BEST_CELL_LIST[player][code]
        legal = b.legal_cells(code)
        return legal[self._rng.randrange(len(legal))]

    def observe_game(self, outcome: str) -> None:
        self.skill = min(1.0, self.skill + self.step)


def make_person(kind: str, seed: int, visit_games: int):
    if kind == "perfect":
        return make_strategy("minimax", seed=seed)
    if kind == "sloppy":
        return SkilledPerson(0.7, seed)
    if kind == "learning":
        return SkilledPerson(0.0, seed, skill_step=1.0 / max(1, visit_games - 1))
    return make_strategy(kind, seed=seed)


def run(kind: str, target: float, seed: int, games: int, visit: int | None) -> tuple[float, list[int]]:
    """(human win rate over `games`, 0/1 human win of each visit's first game)."""
    drones = make_strategy("adaptive", seed=seed, target_human_win_rate=target)
    wins = 0
    firsts: list[int] = []
    person = None
    for i, fm in enumerate(first_movers("alternate", games)):
        start = i == 0 if visit is None else i % visit == 0
        if start:
            drones.new_visitor()  # type: ignore[attr-defined]
            person = make_person(kind, 1000 * seed + i, visit or games)
        outcome, _ = play_game(drones, person, fm)  # type: ignore[arg-type]
        wins += outcome == "human"
        if start:
            firsts.append(int(outcome == "human"))
    return wins / games, firsts


def measure(games: int, seeds: int, visit: int) -> dict[str, object]:
    rows = []
    for kind in PEOPLE:
        for target in TARGETS:
            one = [run(kind, target, s, games, None)[0] for s in range(seeds)]
            visits = [run(kind, target, s, games, visit) for s in range(seeds)]
            first_games = [x for _, f in visits for x in f]
            rows.append(
                {
                    "person": kind,
                    "target": target,
                    "one_person_mean": statistics.fmean(one),
                    "one_person_worst": max(one, key=lambda r: abs(r - target)),
                    "visitors_mean": statistics.fmean(r for r, _ in visits),
                    "visitors_worst": max((r for r, _ in visits), key=lambda r: abs(r - target)),
                    "first_game_rate": statistics.fmean(first_games),
                    "first_games": len(first_games),
                }
            )
    return {"games": games, "seeds": seeds, "visit_games": visit, "rows": rows}


def markdown(result: dict[str, object]) -> str:
    lines = [
        f"{result['games']} games per run, {result['seeds']} seeds, visits of {result['visit_games']} games; "
        "human win rate, mean over seeds (worst seed)",
        "",
        "| person | target | one person | visitors | first game of a visit |",
        "|---|---:|---:|---:|---:|",
    ]
    for r in result["rows"]:  # type: ignore[attr-defined]
        lines.append(
            f"| {r['person']} | {r['target']:.1f} | "
            f"{r['one_person_mean']:.3f} ({r['one_person_worst']:.2f}) | "
            f"{r['visitors_mean']:.3f} ({r['visitors_worst']:.2f}) | {r['first_game_rate']:.2f} "
            f"(n={r['first_games']}) |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", type=int, default=100)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--visit", type=int, default=4, help="games per visitor (default 4)")
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = parser.parse_args(argv)
    if args.games < 1 or args.seeds < 1 or args.visit < 1:
        print("adaptive_play: --games, --seeds and --visit must be >= 1", file=sys.stderr)
        return 2
    result = measure(args.games, args.seeds, args.visit)
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(markdown(result) if args.markdown else json.dumps(result, sort_keys=True))
    misses = [
        r
        for r in result["rows"]  # type: ignore[attr-defined]
        if r["person"] in ACCEPTANCE_PEOPLE
        and max(abs(r["one_person_mean"] - r["target"]), abs(r["visitors_mean"] - r["target"])) > TOLERANCE
    ]
    return 1 if misses else 0


if __name__ == "__main__":
    raise SystemExit(main())
