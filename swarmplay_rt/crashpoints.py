"""Crash points: places between the system calls of a durable write where a test can kill the process.

`SWARMPLAY_CRASH_AT=NAME:N` makes the process SIGKILL itself the N-th time (1-based) it reaches the
crash point NAME, so a test can prove that a record survives a kill at every step of being written
(the kill is real: no handler, no flush, no atexit runs). Unset, a crash point costs one dict lookup.
"""

from __future__ import annotations

import os
import signal

ENV = "SWARMPLAY_CRASH_AT"

# Every crash point of the records path, in the order a record passes them.
POINTS = (
    "journal.tmp_written",  # the journal's temporary file written, not yet fsync'd
    "journal.renamed",  # the journal renamed into place, its directory not yet fsync'd
    "record.before_write",  # a finished game about to be appended
    "record.short_write",  # a write cut short by a full disk, not yet truncated back
    "record.written",  # the line written, not yet fsync'd
    "record.synced",  # the line durable, the journal not yet removed
    "journal.parked",  # an unwritable game's journal set aside
    "journal.removed",  # the journal of a durable game removed
)


def _parse(value: str | None) -> tuple[str, int] | None:
    if not value:
        return None
    name, _, count = value.partition(":")
    try:
        return name, max(1, int(count or "1"))
    except ValueError:
        return None


_TARGET = _parse(os.environ.get(ENV))
_seen: dict[str, int] = {}


def crash_point(name: str) -> None:
    """Reach crash point `name`: the process is killed here when the environment asks for it."""
    if _TARGET is None or _TARGET[0] != name:
        return
    _seen[name] = _seen.get(name, 0) + 1
    if _seen[name] == _TARGET[1]:
        os.kill(os.getpid(), signal.SIGKILL)
