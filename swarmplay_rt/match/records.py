"""Game records: one JSON object per line, deterministic bytes.

Floats are rounded to a fixed number of decimals and keys are sorted, so the same seeded simulation
writes the same bytes. Records are appended and flushed at turn boundaries only (one line per game),
so a crash loses at most the game in play. Simulation runs never put wall-clock figures in records.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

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
    """RecordsPort adapter: appends one JSON line per record to a file and flushes it at once."""

    def __init__(self, path: str | os.PathLike[str], *, truncate: bool = False) -> None:
        self.path = Path(path)
        try:
            self._file: IO[str] | None = open(  # noqa: SIM115 - kept open for the session
                self.path, "w" if truncate else "a", encoding="utf-8", newline="\n"
            )
            # A record half-written when the last run died (power cut, kill) stays as it is; the
            # next record starts on a line of its own.
            self.repaired_tail = not truncate and _ends_mid_line(self.path)
            if self.repaired_tail:
                self._file.write("\n")
                self._file.flush()
        except OSError as exc:
            reason = f"cannot open the records file for writing: {exc.strerror}"
            raise InputError(reason, source=str(path)) from exc
        self.count = 0

    def append(self, record: Mapping[str, Any]) -> None:
        if self._file is None:
            raise RuntimeError("records file already closed")
        self._file.write(format_record(record) + "\n")
        self._file.flush()
        self.count += 1

    def close(self) -> None:
        if self._file is not None:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self._file = None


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


def read_records(path: str | os.PathLike[str]) -> RecordsRead:
    """Read a JSONL records file. A half-written record (a line that is the start of a JSON object
    cut short) is flagged in `truncated_lines` and skipped; any other bad line raises InputError
    naming it."""
    records: list[dict[str, Any]] = []
    truncated: list[int] = []
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read the records file: {exc.strerror}", source=str(path)) from exc
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            value = json.loads(line)
        except json.JSONDecodeError as exc:
            if _is_cut_short(line, exc):
                truncated.append(number)
                continue
            raise InputError(f"line {number} is not JSON ({exc.msg})", source=str(path)) from exc
        if not isinstance(value, dict):
            raise InputError(f"line {number} is not a JSON object", source=str(path))
        records.append(value)
    return RecordsRead(records, truncated)


def load_records(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a JSONL file (half-written records skipped, see `read_records`). Raises
    InputError naming a line that is not a JSON object."""
    return read_records(path).records
