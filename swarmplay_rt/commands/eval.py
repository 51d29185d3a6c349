"""`swarmplay eval POLICY`: can a human force a win against the policy, and exact win/draw/loss
probabilities against a uniformly random opponent, Improved Basic and minimax, for both first movers,
and the recipe the table was trained with. `--require-unbeatable` exits 1 when a person can force a
win for either first mover or the table was never trained (the verdict of `shipping_verdict`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

NAME = "eval"
HELP = "check a policy file: exhaustive adversary and exact outcome odds against random and IB players"
ORDER = 40


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("policy", type=Path, metavar="POLICY", help="policy file (.npz), e.g. policy.npz")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    parser.add_argument(
        "--require-unbeatable",
        action="store_true",
        help="exit 1 if a person can force a win for either first mover, or the table is untrained",
    )


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.strategy.policy import load_policy
    from swarmplay_rt.strategy.report import format_report, policy_report

    report = policy_report(load_policy(args.policy))
    if args.json:
        print(json.dumps(report, sort_keys=True))
    else:
        print(format_report(report), end="")
    if args.require_unbeatable and not report["fit_to_ship"]:
        print(f"swarmplay eval: {args.policy}: not fit to ship: {report['verdict']}", file=sys.stderr)
        return 1
    return 0
