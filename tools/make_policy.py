"""Regenerate the shipped policy.npz with its documented recipe and check its guarantees.

    python tools/make_policy.py [--out policy.npz]

Same as `swarmplay train --algo ql --curriculum "<recipe>" --seed 0 --out policy.npz` (the recipe
is in swarmplay_rt/strategy/recipe.py), followed by `swarmplay eval`: exits 1 if the new table is
not fit to ship (`shipping_verdict`: beatable by an exhaustive adversary for either first mover, or
untrained) or misses the win rates against a uniformly random person (>= 99% / >= 90%).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmplay_rt.strategy import load_policy, td
from swarmplay_rt.strategy.policy import save_policy
from swarmplay_rt.strategy.recipe import SHIPPED_ALGORITHM, SHIPPED_CURRICULUM, SHIPPED_SEED
from swarmplay_rt.strategy.report import format_report, policy_report

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "policy.npz")
    args = parser.parse_args()
    config = td.TrainConfig(algo=SHIPPED_ALGORITHM, seed=SHIPPED_SEED)
    result = td.train_curriculum(config, td.parse_curriculum(SHIPPED_CURRICULUM))
    save_policy(args.out, result.q_array(), result.metadata())
    report = policy_report(load_policy(args.out))
    print(f"trained {len(result.rewards)} episodes in {result.train_seconds:.2f} s")
    print(format_report(report), end="")
    random_first = report["vs_random"]["drones"]["drones"]  # type: ignore[index]
    random_second = report["vs_random"]["human"]["drones"]  # type: ignore[index]
    ok = bool(report["fit_to_ship"]) and random_first >= 0.99 and random_second >= 0.90
    print("guarantees met" if ok else "GUARANTEES NOT MET")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
