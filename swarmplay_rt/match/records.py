"""Game records: one JSON object per line, deterministic bytes.

Floats are rounded to a fixed number of decimals and keys are sorted, so the same seeded simulation
writes the same bytes. Records are appended and flushed at turn boundaries only (one line per game),
so a crash loses at most the game in play (and that game is in its journal, see
`recovery.GameJournal`). Simulation runs never put wall-clock figures in records.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import stat
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmplay_rt import bounded
from swarmplay_rt.crashpoints import crash_point
from swarmplay_rt.errors import InputError

FLOAT_DECIMALS = 3


def _normalise(value: Any) -> Any:
    """Round floats and turn tuples / numpy scalars into plain JSON values."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        rounded = round(value, FLOAT_DECIMALS)
        return 0.0 if rounded == 0 else rounded
    if isinstance(value, Mapping):
        return {str(k): _normalise(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_normalise(v) for v in value]
    # numpy scalars and arrays
    if hasattr(value, "tolist"):
        return _normalise(value.tolist())
    raise TypeError(f"cannot write {type(value).__name__} in a game record")


def format_record(record: Mapping[str, Any]) -> str:
    """One record as one line of JSON (no newline): sorted keys, floats rounded, compact."""
    return json.dumps(_normalise(record), sort_keys=True, separators=(",", ":"), allow_nan=False)


class JsonlRecords:
    """RecordsPort adapter: a record is durable when `append` returns.

    Each record is one complete line handed to one `os.write` on an O_APPEND descriptor and then
    fsync'd; nothing is buffered in the process, so a retry after a failure writes the line anew
    and never a second copy. A write the disk cuts short (ENOSPC, a short count) is truncated back
    to the file's length before it, so no partial bytes stay behind, and raises OSError: the caller
    keeps the record (see `ResilientRecords`). A file whose last line was cut short by an earlier
    crash keeps that line (readers flag it, see `read_records`); the next record starts on a line
    of its own (the newline goes in the same write as the record).
    """

    def __init__(self, path: str | os.PathLike[str], *, truncate: bool = False) -> None:
        self.path = Path(path)
        flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_CLOEXEC | os.O_NONBLOCK
        if truncate:
            flags |= os.O_TRUNC
        try:
            existing = os.stat(self.path)
        except FileNotFoundError:
            existing = None
        except OSError as exc:
            raise InputError(f"cannot open the records file: {exc.strerror}", source=str(path)) from exc
        if existing is not None and not stat.S_ISREG(existing.st_mode):
            raise InputError("the records file is not a regular file", source=str(path))
        try:
            self._fd: int | None = os.open(self.path, flags, 0o644)
        except OSError as exc:
            reason = f"cannot open the records file for writing: {exc.strerror}"
            raise InputError(reason, source=str(path)) from exc
        if not stat.S_ISREG(os.fstat(self._fd).st_mode):
            os.close(self._fd)
            raise InputError("the records file is not a regular file", source=str(path))
        # A record half-written when the last run died stays as it is; the next record starts on a
        # line of its own.
        self.repaired_tail = not truncate and _ends_mid_line(self.path)
        self._needs_newline = self.repaired_tail
        self.count = 0

    def append(self, record: Mapping[str, Any]) -> None:
        if self._fd is None:
            raise RuntimeError("records file already closed")
        line = format_record(record) + "\n"
        self.write_line(("\n" if self._needs_newline else "") + line)
        self._needs_newline = False
        self.count += 1

    def write_line(self, text: str) -> None:
        """Append `text` (whole lines) durably in one write, or leave the file as it was and raise."""
        assert self._fd is not None
        fd = self._fd
        data = text.encode("utf-8")
        crash_point("record.before_write")
        start = os.fstat(fd).st_size
        try:
            written = os.write(fd, data)
        except OSError:
            self._truncate_back(start)
            raise
        if written != len(data):
            crash_point("record.short_write")
            self._truncate_back(start)
            raise OSError(errno.ENOSPC, f"short write ({written} of {len(data)} bytes)")
        crash_point("record.written")
        try:
            os.fsync(fd)
        except OSError:
            self._truncate_back(start)
            raise
        crash_point("record.synced")

    def _truncate_back(self, length: int) -> None:
        assert self._fd is not None
        with contextlib.suppress(OSError):  # the write already failed; this only tidies it up
            os.ftruncate(self._fd, length)
            os.fsync(self._fd)

    def close(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                os.fsync(fd)
            finally:
                os.close(fd)


class MemoryRecords:
    """RecordsPort that keeps the formatted lines in memory (tests, and demo runs without --records)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def append(self, record: Mapping[str, Any]) -> None:
        self.lines.append(format_record(record))

    @property
    def records(self) -> list[dict[str, Any]]:
        return [json.loads(line) for line in self.lines]

    def text(self) -> str:
        return "".join(line + "\n" for line in self.lines)

    def close(self) -> None:
        pass


class TeeRecords:
    """RecordsPort that writes every record to several ports."""

    def __init__(self, *ports: Any) -> None:
        self.ports = ports

    def append(self, record: Mapping[str, Any]) -> None:
        for port in self.ports:
            port.append(record)

    def close(self) -> None:
        for port in self.ports:
            port.close()


def _ends_mid_line(path: Path) -> bool:
    """The file exists, is not empty and its last byte is not a newline."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return False
            f.seek(-1, os.SEEK_END)
            return f.read(1) != b"\n"
    except OSError:
        return False


@dataclass
class RecordsRead:
    """What a records file holds: the records, and the line numbers of half-written records
    (a write cut short by a crash or a power cut), which are skipped, never removed."""

    records: list[dict[str, Any]]
    truncated_lines: list[int]


def _is_cut_short(line: str, exc: json.JSONDecodeError) -> bool:
    """A JSON object whose text stops early: it starts like one and fails only at its end."""
    text = line.rstrip()
    if not text.startswith("{"):
        return False
    # An unterminated string runs to the end of the text; any other error must sit at the end.
    rest = text[exc.pos :]
    literal = any(word.startswith(rest) for word in ("true", "false", "null"))  # "nu", "fals"
    return exc.msg.startswith("Unterminated string") or exc.pos >= len(text) - 1 or literal


# A records file of years of games is a few hundred MB; a record line is about 1 KB.
MAX_RECORDS_BYTES = 2 * 1024 * bounded.MIB
MAX_RECORD_LINE_BYTES = bounded.MIB


def read_records(path: str | os.PathLike[str]) -> RecordsRead:
    """Read a JSONL records file. A half-written record (a line that is the start of a JSON object
    cut short) is flagged in `truncated_lines` and skipped; any other bad line (not UTF-8, not a
    JSON object, nested too deep, a number out of range, longer than a MiB) raises InputError
    naming it. The file is checked before it is read (a regular file, at most 2 GiB)."""
    records: list[dict[str, Any]] = []
    truncated: list[int] = []
    source = str(path)
    for number, raw in bounded.iter_lines(path, MAX_RECORDS_BYTES, MAX_RECORD_LINE_BYTES, "records file"):
        if not raw.strip():
            continue
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(f"line {number} is not UTF-8 (byte {exc.start})", source=source) from exc
        try:
            value = bounded.parse_json(line)
        except RecursionError as exc:
            raise InputError(f"line {number} is nested too deeply", source=source) from exc
        except json.JSONDecodeError as exc:
            if _is_cut_short(line, exc):
                truncated.append(number)
                continue
            raise InputError(f"line {number} is not JSON ({exc.msg})", source=source) from exc
        except ValueError as exc:
            raise InputError(f"line {number}: {exc}", source=source) from exc
        if not isinstance(value, dict):
            raise InputError(f"line {number} is not a JSON object", source=source)
        if bounded.depth_of(value) > bounded.MAX_DEPTH:
            raise InputError(f"line {number} is nested more than {bounded.MAX_DEPTH} deep", source=source)
        records.append(value)
    return RecordsRead(records, truncated)


def load_records(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a JSONL file (half-written records skipped, see `read_records`). Raises
    InputError naming a line that is not a JSON object."""
    return read_records(path).records


TALLY_OUTCOMES = ("drones", "human", "draw")


def tally_from_records(records: Iterable[Mapping[str, Any]]) -> dict[str, int]:
    """The tally of finished games (`drones`, `human`, `draw`, `games`) the records hold; games
    that did not finish (interrupted, abandoned, out of service) are not counted, as in the kiosk."""
    tally = {"drones": 0, "human": 0, "draw": 0, "games": 0}
    for record in records:
        outcome = record.get("outcome")
        if outcome in TALLY_OUTCOMES:
            tally[str(outcome)] += 1
            tally["games"] += 1
    return tally


def game_ids(records: Iterable[Mapping[str, Any]]) -> set[int]:
    """The game ids (`game`, a positive integer) the records hold."""
    ids: set[int] = set()
    for record in records:
        game = record.get("game")
        if isinstance(game, int) and not isinstance(game, bool) and game > 0:
            ids.add(game)
    return ids


@dataclass(frozen=True)
class RecordsHistory:
    """What a kiosk needs from the records it appends to: the games already recorded, the next
    game id (numbering continues across restarts) and the tally so far."""

    games: frozenset[int]
    tally: dict[str, int]
    truncated_lines: tuple[int, ...]

    @property
    def next_game(self) -> int:
        return max(self.games, default=0) + 1


def restore_history(path: str | os.PathLike[str]) -> RecordsHistory:
    """The history of a records file (an absent file has none). Raises InputError for a bad file."""
    if not os.path.lexists(path):
        return RecordsHistory(frozenset(), tally_from_records(()), ())
    read = read_records(path)
    return RecordsHistory(
        frozenset(game_ids(read.records)), tally_from_records(read.records), tuple(read.truncated_lines)
    )
