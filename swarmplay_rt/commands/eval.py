"""`swarmplay eval POLICY`: can a human force a win against the policy, and exact win/draw/loss
probabilities against a uniformly random opponent, Improved Basic and minimax, for both first movers."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "eval"
HELP = "check a policy file: exhaustive adversary and exact outcome odds against random and IB players"
ORDER = 40


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("policy", type=Path, metavar="POLICY", help="policy file (.npz), e.g. policy.npz")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.strategy.policy import load_policy
    from swarmplay_rt.strategy.report import format_report, policy_report

    report = policy_report(load_policy(args.policy))
    if args.json:
        print(json.dumps(report, sort_keys=True))
    else:
        print(format_report(report), end="")
    return 0
