"""`swarmplay study SURVEYS`: the statistics of the paper's user study from survey records.

Per metric and strategy n, mean, sd, 95% CI and answer counts; chi-square by strategy; chi-square
by experience within each strategy; two-way ANOVA strategy x first mover (a fixed contract).
The text reads like the paper's results paragraph; `--json` prints the figures as one JSON object
(its last line); `--csv FILE` writes a tidy table; `--plot FILE.png` a Likert chart (the `plot`
extra); `--records FILE` adds the paper's Table II from the game records.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarmplay_rt.errors import InputError

NAME = "study"
HELP = "the user study's statistics (the paper's questionnaire) from survey records"
ORDER = 85


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("surveys", type=Path, metavar="SURVEYS", help="survey records (JSONL) from kiosk")
    parser.add_argument("--records", type=Path, metavar="FILE", help="game records: add Table II")
    parser.add_argument("--json", action="store_true", help="print the statistics as one JSON object")
    parser.add_argument("--csv", type=Path, metavar="FILE", help="write a tidy CSV (one row per answer)")
    parser.add_argument("--plot", type=Path, metavar="FILE.png", help="write a Likert chart (plot extra)")


def run(args: argparse.Namespace) -> int:
    try:
        import pandas  # noqa: F401
        import scipy  # noqa: F401
        import statsmodels  # noqa: F401
    except ImportError as exc:
        raise InputError(
            f"needs scipy, statsmodels and pandas ({exc.name} is missing): pip install -e '.[study]'"
        ) from None
    from swarmplay_rt.study.records import read_surveys
    from swarmplay_rt.study.report import format_study, tidy_csv
    from swarmplay_rt.study.stats import repeated_lines, study_statistics

    read = read_surveys(args.surveys)
    for number in read.torn_lines:
        print(
            f"swarmplay study: {args.surveys}: line {number} was cut short (a write interrupted); skipped",
            file=sys.stderr,
        )
    result = study_statistics(read.records)
    table = None
    if args.records is not None:
        from swarmplay_rt.match.records import load_records
        from swarmplay_rt.match.report import table_ii

        table = table_ii(load_records(args.records))
    if args.csv is not None:
        _write(args.csv, tidy_csv(read.records))
    if args.plot is not None and not read.records:
        print(f"swarmplay study: no answers to chart; {args.plot} not written", file=sys.stderr)
    elif args.plot is not None:
        try:
            from swarmplay_rt.study.plot import likert_chart
        except ImportError:
            raise InputError("--plot needs matplotlib: pip install -e '.[plot]'") from None
        try:
            likert_chart(result, args.plot)
        except ImportError:
            raise InputError("--plot needs matplotlib: pip install -e '.[plot]'") from None
        except OSError as exc:
            raise InputError(f"cannot write the chart: {exc.strerror}", source=str(args.plot)) from exc
    if args.json:
        if table is not None:
            result = {**result, "table_ii": table}
        print(json.dumps(result, sort_keys=True, allow_nan=False))
        return 0
    print(format_study(result, repeated_lines(read.records)), end="")
    if table is not None:
        from swarmplay_rt.match.report import format_table_ii

        print("\nTable II: relation between first move and game results\n")
        print(format_table_ii(table), end="")
    return 0


def _write(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8", newline="")
    except OSError as exc:
        raise InputError(f"cannot write the CSV: {exc.strerror}", source=str(path)) from exc
