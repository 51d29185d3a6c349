"""The adaptive-play and Improved Basic options that `demo` and `kiosk` share (not a command)."""

from __future__ import annotations

import argparse


def add_strategy_tuning(parser: argparse.ArgumentParser) -> None:
    """`--human-win-target P` and `--ib-random-factor develop|block`."""
    parser.add_argument(
        "--human-win-target",
        type=float,
        metavar="P",
        help="with --strategy adaptive: the human win rate to aim at per visitor, 0..1 (default 0.3)",
    )
    parser.add_argument(
        "--ib-random-factor",
        choices=("develop", "block"),
        default="develop",
        help="the drones' Improved Basic: the 50%% random move only where Algorithm 1 lists it "
        "(develop, default) or also instead of half the blocks (block)",
    )
