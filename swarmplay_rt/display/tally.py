"""The session's tally read back from the game records, so that a restart does not reset it.

The kiosk itself carries its tally on from the records (`Session.continue_from`), so its feed
needs no base; this is for a display started beside records written by another run.
"""

from __future__ import annotations

from pathlib import Path

from swarmplay_rt.match.records import restore_history

OUTCOMES = ("drones", "human", "draw")


def empty_tally() -> dict[str, int]:
    return {"drones": 0, "human": 0, "draw": 0, "games": 0}


def tally_from_records(path: str | Path) -> dict[str, int]:
    """drones / human / draw / games counted over the records in `path`; all 0 if it is absent.

    Read with the records' own bounded reader (`match.records.restore_history`): a torn last line
    is skipped as the kiosk skips it; a file that is not a records file raises `InputError`."""
    return dict(restore_history(path).tally)


def add_tallies(a: dict[str, int], b: dict[str, int]) -> dict[str, int]:
    return {key: int(a.get(key, 0)) + int(b.get(key, 0)) for key in ("drones", "human", "draw", "games")}
