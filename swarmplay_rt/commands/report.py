"""`swarmplay report RECORDS`: the paper's Table II from game records (outcomes by first mover and
strategy, average times); `--json` prints the same figures as one JSON object."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

NAME = "report"
HELP = "print outcomes by first mover and strategy, and average game times, from game records"
ORDER = 80


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "records", type=Path, metavar="RECORDS", help="game records (JSONL) from demo or kiosk"
    )
    parser.add_argument("--json", action="store_true", help="print the table as one JSON object")


def finite(value: Any) -> Any:
    """The table with every NaN or infinite figure (an average over no games) as null: the JSON
    printed is always valid JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.match.records import load_records
    from swarmplay_rt.match.report import format_table_ii, table_ii

    table = table_ii(load_records(args.records))
    if args.json:
        print(json.dumps(finite(table), sort_keys=True, allow_nan=False))
    else:
        print(format_table_ii(table), end="")
    return 0
