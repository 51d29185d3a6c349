"""The session's tally read back from the game records, so that a restart does not reset it.

Reads the records file (JSONL, one game per line, as `match.records.JsonlRecords` writes it) and
counts the decided games; lines that are not a record (a line cut short by a crash, a blank one)
are skipped, as the records reader does.
"""

from __future__ import annotations

import json
from pathlib import Path

OUTCOMES = ("drones", "human", "draw")


def empty_tally() -> dict[str, int]:
    return {"drones": 0, "human": 0, "draw": 0, "games": 0}


def tally_from_records(path: str | Path) -> dict[str, int]:
    """drones / human / draw / games counted over the records in `path`; all 0 if it is absent."""
    tally = empty_tally()
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        return tally
    for line in text.splitlines():
        try:
            record = json.loads(line)
        except ValueError:
            continue
        outcome = record.get("outcome") if isinstance(record, dict) else None
        if outcome in OUTCOMES:
            tally[outcome] += 1
            tally["games"] += 1
    return tally


def add_tallies(a: dict[str, int], b: dict[str, int]) -> dict[str, int]:
    return {key: int(a.get(key, 0)) + int(b.get(key, 0)) for key in ("drones", "human", "draw", "games")}
