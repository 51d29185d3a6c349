"""`swarmplay report RECORDS`: the paper's Table II from game records (outcomes by first mover and
strategy, average times); `--json` prints the same figures as one JSON object."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "report"
HELP = "print outcomes by first mover and strategy, and average game times, from game records"
ORDER = 80


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "records", type=Path, metavar="RECORDS", help="game records (JSONL) from demo or kiosk"
    )
    parser.add_argument("--json", action="store_true", help="print the table as one JSON object")


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.match.records import load_records
    from swarmplay_rt.match.report import format_table_ii, table_ii

    table = table_ii(load_records(args.records))
    if args.json:
        print(json.dumps(table, sort_keys=True))
    else:
        print(format_table_ii(table), end="")
    return 0
