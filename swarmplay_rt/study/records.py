"""Survey records (the contracts of docs/ARCHITECTURE.md): one JSON line per participant and game.

    {"survey_version": 1, "t": "2026-05-01T14:03:12.250Z", "game": 7, "strategy": "rl",
     "first_mover": "drones", "outcome": "draw", "experience": "several" | null,
     "answers": {"excitement": 5, ..., "turing": 4}}

A participant who played several games (study mode: two) answers once; the answers are written once
per game played, every line of one submission with the same `t` (milliseconds, unique per
submission), so statistics by first mover see each game and `participants` counts submissions.
A skipped question is absent from `answers`. Lines are written with the game records' writer
(`match.records`): sorted keys, one line per record, flushed.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from swarmplay_rt.errors import InputError
from swarmplay_rt.match.records import _is_cut_short as is_cut_short
from swarmplay_rt.study.questions import EXPERIENCE, METRICS, SCALE

SURVEY_VERSION = 1
KEYS = frozenset(
    {"survey_version", "t", "game", "strategy", "first_mover", "outcome", "experience", "answers"}
)
FIRST_MOVERS = ("drones", "human")
OUTCOMES = ("drones", "human", "draw")


def iso_utc_ms(epoch_ms: int) -> str:
    """Milliseconds since the epoch as ISO-8601 UTC with milliseconds: 2026-05-01T14:03:12.250Z."""
    seconds, ms = divmod(int(epoch_ms), 1000)
    return datetime.fromtimestamp(seconds, tz=UTC).strftime("%Y-%m-%dT%H:%M:%S") + f".{ms:03d}Z"


@dataclass(frozen=True, slots=True)
class PlayedGame:
    """A finished game a survey asks about (as in its game record)."""

    game: int | str
    strategy: str
    first_mover: str
    outcome: str


def check_answers(answers: Any) -> dict[str, int]:
    """The answers of a record or a submission, checked: known keys, integers 1..5. Raises ValueError."""
    if not isinstance(answers, Mapping):
        raise ValueError("answers is not an object")
    checked: dict[str, int] = {}
    for key, value in answers.items():
        if key not in METRICS:
            raise ValueError(f"unknown question {key!r}")
        if isinstance(value, bool) or not isinstance(value, int) or value not in SCALE:
            raise ValueError(f"answer to {key} must be an integer 1..5, got {json.dumps(value)}")
        checked[key] = value
    return checked


def check_record(value: Any) -> dict[str, Any]:
    """One survey record, checked against the format. Raises ValueError saying what is wrong."""
    if not isinstance(value, dict):
        raise ValueError("not a JSON object")
    unknown = sorted(set(value) - KEYS)
    if unknown:
        raise ValueError(f"unknown key {unknown[0]!r}")
    missing = sorted(KEYS - set(value))
    if missing:
        raise ValueError(f"missing key {missing[0]!r}")
    if value["survey_version"] != SURVEY_VERSION or isinstance(value["survey_version"], bool):
        raise ValueError(
            f"survey_version must be {SURVEY_VERSION}, got {json.dumps(value['survey_version'])}"
        )
    t = value["t"]
    if not isinstance(t, str):
        raise ValueError("t is not an ISO-8601 string")
    try:
        parsed = datetime.fromisoformat(t)
    except ValueError:
        raise ValueError(f"t is not an ISO-8601 time: {t!r}") from None
    if parsed.utcoffset() is None or parsed.utcoffset().total_seconds() != 0:  # type: ignore[union-attr]
        raise ValueError(f"t is not in UTC: {t!r}")
    game = value["game"]
    if isinstance(game, bool) or not (isinstance(game, int) or (isinstance(game, str) and game)):
        raise ValueError(f"game must be a game id as in the records, got {json.dumps(game)}")
    if not isinstance(value["strategy"], str) or not value["strategy"]:
        raise ValueError(f"strategy must be a strategy name, got {json.dumps(value['strategy'])}")
    if value["first_mover"] not in FIRST_MOVERS:
        raise ValueError(f"first_mover must be drones or human, got {json.dumps(value['first_mover'])}")
    if value["outcome"] not in OUTCOMES:
        raise ValueError(f"outcome must be drones, human or draw, got {json.dumps(value['outcome'])}")
    if value["experience"] is not None and value["experience"] not in EXPERIENCE:
        raise ValueError(
            f"experience must be never, several, regular or null, got {json.dumps(value['experience'])}"
        )
    check_answers(value["answers"])
    return value


def make_record(
    *,
    t: str,
    game: int | str,
    strategy: str,
    first_mover: str,
    outcome: str,
    experience: str | None,
    answers: Mapping[str, int],
) -> dict[str, Any]:
    """A checked survey record."""
    return check_record(
        {
            "survey_version": SURVEY_VERSION,
            "t": t,
            "game": game,
            "strategy": strategy,
            "first_mover": first_mover,
            "outcome": outcome,
            "experience": experience,
            "answers": dict(answers),
        }
    )


@dataclass
class SurveysRead:
    """What a survey file holds: the checked records (with their line numbers) and the numbers of
    lines cut short by a crash (the start of a JSON object that stops early), which are skipped,
    never removed. The writer starts the next record on a line of its own after a restart, so such
    a line can sit before later ones."""

    records: list[dict[str, Any]]
    lines: list[int]
    torn_lines: list[int]


def read_surveys(path: str | os.PathLike[str]) -> SurveysRead:
    """Read and check a survey file. Any bad line but a torn one raises InputError naming it."""
    try:
        text = Path(path).read_bytes().decode("utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read the survey file: {exc.strerror}", source=str(path)) from exc
    records: list[dict[str, Any]] = []
    numbers: list[int] = []
    torn: list[int] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            value = json.loads(line)
        except json.JSONDecodeError as exc:
            if is_cut_short(line, exc):
                torn.append(number)
                continue
            raise InputError(f"line {number} is not JSON ({exc.msg})", source=str(path)) from exc
        try:
            records.append(check_record(value))
        except ValueError as exc:
            raise InputError(f"line {number}: {exc}", source=str(path)) from exc
        numbers.append(number)
    return SurveysRead(records, numbers, torn)
