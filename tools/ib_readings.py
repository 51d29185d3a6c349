"""Exact outcome odds of Improved Basic as the drones under both readings of the paper's random factor.

    python tools/ib_readings.py [--markdown]

For `random_factor="develop"` (the default: the 50 % random move where Algorithm 1 lists it) and
`"block"` (also instead of half the blocks), against a uniformly random person, a person who plays
Improved Basic (default reading) and a perfect person (minimax), both first movers: the exact
probabilities of a drone win, a draw and a person win over the whole game tree.
"""

from __future__ import annotations

import argparse
import json

from swarmplay_rt.strategy.evaluate import outcome_probabilities, uniform_random
from swarmplay_rt.strategy.improved_basic import RANDOM_FACTORS, ImprovedBasic
from swarmplay_rt.strategy.minimax import MinimaxStrategy

PEOPLE = {
    "random": uniform_random,
    "ib": ImprovedBasic().distribution,
    "perfect": MinimaxStrategy().distribution,
}


def readings() -> list[dict[str, object]]:
    rows = []
    for factor in RANDOM_FACTORS:
        drones = ImprovedBasic(random_factor=factor).distribution
        for person, dist in PEOPLE.items():
            for fm in ("drones", "human"):
                p = outcome_probabilities(drones, dist, fm)
                rows.append({"random_factor": factor, "person": person, "first_mover": fm, **p.as_dict()})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = parser.parse_args(argv)
    rows = readings()
    if not args.markdown:
        print(json.dumps(rows, sort_keys=True))
        return 0
    print("| reading | person | first | drones win | draw | person wins |")
    print("|---|---|---|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['random_factor']} | {r['person']} | {r['first_mover']} | {r['drones']:.1%} | "
            f"{r['draw']:.1%} | {r['human']:.1%} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
