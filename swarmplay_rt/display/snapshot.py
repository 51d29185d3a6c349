"""What the display shows: one immutable snapshot of the match and the rig.

The loop builds a `DisplaySnapshot` at a turn boundary (or at a low telemetry rate) and hands it
to `DisplayServer.publish`. Fields are plain Python values (ints, floats, strings, tuples, a small
dict) so that building one costs no more than a few allocations and the server can turn it into
JSON on its own threads without touching any state the loop owns.

Units: times in integer nanoseconds on the loop's clock (`t_ns`), ages in milliseconds, voltages in
volts, positions in metres (world frame), link quality 0..1. Drone and cell numbers shown to people
are 1-based (`heading_cell` 1..9, `heading_drone` 1..n); `DroneStatus.index` is the 0-based drone
index used inside the loop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

TURNS = ("human", "drones", "none")
"""Allowed values of `DisplaySnapshot.turn`."""

HEADING_STATES = ("coming", "taking_off", "flying", "landing", "holding")
"""Allowed values of `DisplaySnapshot.heading_state`: where the heading drone is in its move."""

BOARD_CELLS = 9


def _finite_or_none(value: float | None) -> float | None:
    """JSON has no NaN/inf: unknown numbers (a battery not read yet) become null."""
    if value is None:
        return None
    number = float(value)
    return number if math.isfinite(number) else None


@dataclass(frozen=True, slots=True)
class DroneStatus:
    """Health of one drone as the loop knows it.

    index: 0-based drone index. phase: the drone's state name ("on_pad", "waiting", "taking_off",
    "transit", "descending", "landed", "returning", "holding", "fault", ...).
    battery_v: volts, NaN until known.
    link_quality: 0..1. link_ok: the link answered within the last 100 ms.
    mocap_age_ms: age of the newest mocap pose in milliseconds (inf/NaN when never seen).
    position_m: (x, y, z) world-frame estimate in metres, or None when unknown.
    """

    index: int
    phase: str
    battery_v: float = math.nan
    link_quality: float = 0.0
    link_ok: bool = False
    mocap_age_ms: float = math.inf
    position_m: tuple[float, float, float] | None = None
    path_m: tuple[tuple[float, float], ...] = ()
    """The planned path still ahead, (x, y) points in metres, world frame; () when none."""

    def to_json_dict(self) -> dict[str, Any]:
        position = None
        if self.position_m is not None:
            position = [_finite_or_none(v) for v in self.position_m]
        return {
            "index": int(self.index),
            "number": int(self.index) + 1,
            "phase": str(self.phase),
            "battery_v": _finite_or_none(self.battery_v),
            "link_quality": _finite_or_none(self.link_quality),
            "link_ok": bool(self.link_ok),
            "mocap_age_ms": _finite_or_none(self.mocap_age_ms),
            "position_m": position,
            "path_m": [[_finite_or_none(x), _finite_or_none(y)] for x, y in self.path_m],
        }


@dataclass(frozen=True, slots=True)
class LoopStatus:
    """Tick loop statistics: compute time per tick in milliseconds, overrun and tick counts."""

    p50_ms: float = 0.0
    p99_ms: float = 0.0
    max_ms: float = 0.0
    overruns: int = 0
    ticks: int = 0

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "p50_ms": _finite_or_none(self.p50_ms),
            "p99_ms": _finite_or_none(self.p99_ms),
            "max_ms": _finite_or_none(self.max_ms),
            "overruns": int(self.overruns),
            "ticks": int(self.ticks),
        }


@dataclass(frozen=True, slots=True)
class CameraStatus:
    """The camera's latest board reading.

    cells: nine of "empty", "human", "drone", "unknown" for cells 1..9, or None before any reading.
    hand_over_board: a hand (or anything not a card) was seen over the board.
    frame_age_ms: age of the frame the reading came from, in milliseconds (inf/NaN when none).
    """

    cells: tuple[str, ...] | None = None
    hand_over_board: bool = False
    frame_age_ms: float = math.inf

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "cells": None if self.cells is None else [str(c) for c in self.cells],
            "hand_over_board": bool(self.hand_over_board),
            "frame_age_ms": _finite_or_none(self.frame_age_ms),
        }


def _default_tally() -> dict[str, int]:
    return {"drones": 0, "human": 0, "draw": 0, "games": 0}


@dataclass(frozen=True, slots=True)
class DisplaySnapshot:
    """Everything both pages show, as of loop time `t_ns`.

    seq: increases with every publish (the pages ignore an older one).
    board: nine values for cells 1..9 as the swarm believes them: 0 empty, +1 drone (X), -1 human (O).
    heading_cell / heading_drone: the 1-based cell a drone is heading to and that drone's 1-based
    number, shown highlighted from the cue of intention (before take-off) until it has landed.
    turn: "human", "drones" or "none". phase: the match state name.
    cue_kind / cue_text: the latest cue (`Cue.kind`, `Cue.text`); cue_seq increases once per cue so
    each page plays its sound exactly once.
    tally: the session's results so far: drones, human, draw, games.
    Mutable arguments are copied when the snapshot is made (tally and records become read-only
    mappings, sequences tuples), so a publisher may pass its live objects.
    first_mover: who starts the current game. strategy: the strategy's name.
    faults: the last few fault messages. last_records: short summaries of the last game records.
    game: the game number (1-based, 0 before the first). outcome: "drones", "human", "draw",
    "abandoned", "interrupted" or "out_of_service" once the game is decided, else None; the tally
    counts a decided game from the snapshot that first carries its outcome.
    winning_line: the three cells of the line that won, or None.
    heading_state: the heading drone's progress: "coming" (the cue is up, it has not lifted off),
    "taking_off", "flying", "landing", "holding"; None without a heading drone.
    cue_drone / cue_cell: the drone (1-based) and cell of the latest cue, when it names them.
    move_scores: the strategy's score of each cell 1..9 at the drones' last decision (None for a
    cell that was not free), higher is better for the drones; None before a decision.
    move_reason: why that cell, as `display.explain.move_reason` gives it (kind, cell, line).
    fix_cells: cells where the camera sees something the game does not expect (to be fixed).
    arena: the arena's geometry for the top-down view (board, cells, pads, metres), or None.
    """

    seq: int
    t_ns: int
    board: tuple[int, ...] = (0,) * BOARD_CELLS
    heading_cell: int | None = None
    heading_drone: int | None = None
    turn: str = "none"
    phase: str = "attract"
    cue_kind: str | None = None
    cue_text: str | None = None
    cue_seq: int = 0
    tally: Mapping[str, int] = field(default_factory=_default_tally)
    first_mover: str = ""
    strategy: str = ""
    drones: tuple[DroneStatus, ...] = ()
    loop: LoopStatus = field(default_factory=LoopStatus)
    camera: CameraStatus = field(default_factory=CameraStatus)
    faults: tuple[str, ...] = ()
    last_records: tuple[Mapping[str, Any], ...] = ()
    game: int = 0
    outcome: str | None = None
    winning_line: tuple[int, ...] | None = None
    heading_state: str | None = None
    cue_drone: int | None = None
    cue_cell: int | None = None
    move_scores: tuple[float | None, ...] | None = None
    move_reason: Mapping[str, Any] | None = None
    fix_cells: tuple[int, ...] = ()
    arena: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        # Cheap shape checks only: a wrong snapshot is a programming error in the publisher and
        # must fail where it is built, not later on a server thread.
        if len(self.board) != BOARD_CELLS or any(v not in (-1, 0, 1) for v in self.board):
            raise ValueError(f"board must hold nine values of -1, 0, +1, got {self.board!r}")
        if self.turn not in TURNS:
            raise ValueError(f"turn must be one of {TURNS}, got {self.turn!r}")
        if self.heading_cell is not None and not 1 <= self.heading_cell <= BOARD_CELLS:
            raise ValueError(f"heading_cell must be 1..9 or None, got {self.heading_cell!r}")
        if self.heading_state is not None and self.heading_state not in HEADING_STATES:
            raise ValueError(
                f"heading_state must be one of {HEADING_STATES} or None, got {self.heading_state!r}"
            )
        if self.move_scores is not None and len(self.move_scores) != BOARD_CELLS:
            raise ValueError(f"move_scores must hold nine values, got {self.move_scores!r}")
        # Server threads read a snapshot while the loop goes on: copy what a caller could still
        # mutate (a live tally dict, a list of faults) and make the mappings read-only.
        freeze = object.__setattr__
        freeze(self, "board", tuple(int(v) for v in self.board))
        freeze(self, "tally", MappingProxyType(dict(self.tally)))
        freeze(self, "drones", tuple(self.drones))
        freeze(self, "faults", tuple(self.faults))
        freeze(self, "last_records", tuple(MappingProxyType(dict(r)) for r in self.last_records))
        freeze(self, "fix_cells", tuple(int(c) for c in self.fix_cells))
        if self.winning_line is not None:
            freeze(self, "winning_line", tuple(int(c) for c in self.winning_line))
        if self.move_scores is not None:
            freeze(self, "move_scores", tuple(self.move_scores))
        if self.move_reason is not None:
            freeze(self, "move_reason", MappingProxyType(dict(self.move_reason)))

    def to_json_dict(self) -> dict[str, Any]:
        """A dict of plain JSON values (no NaN: unknown numbers are null)."""
        return {
            "seq": int(self.seq),
            "t_ns": int(self.t_ns),
            "board": [int(v) for v in self.board],
            "heading_cell": None if self.heading_cell is None else int(self.heading_cell),
            "heading_drone": None if self.heading_drone is None else int(self.heading_drone),
            "turn": str(self.turn),
            "phase": str(self.phase),
            "cue_kind": None if self.cue_kind is None else str(self.cue_kind),
            "cue_text": None if self.cue_text is None else str(self.cue_text),
            "cue_seq": int(self.cue_seq),
            "tally": {str(k): int(v) for k, v in self.tally.items()},
            "first_mover": str(self.first_mover),
            "strategy": str(self.strategy),
            "drones": [d.to_json_dict() for d in self.drones],
            "loop": self.loop.to_json_dict(),
            "camera": self.camera.to_json_dict(),
            "faults": [str(f) for f in self.faults],
            "last_records": [_plain(r) for r in self.last_records],
            "game": int(self.game),
            "outcome": self.outcome,
            "winning_line": None if self.winning_line is None else list(self.winning_line),
            "heading_state": self.heading_state,
            "cue_drone": self.cue_drone,
            "cue_cell": self.cue_cell,
            "move_scores": None
            if self.move_scores is None
            else [_finite_or_none(v) for v in self.move_scores],
            "move_reason": None if self.move_reason is None else _plain(self.move_reason),
            "fix_cells": list(self.fix_cells),
            "arena": None if self.arena is None else _plain(self.arena),
        }


def _plain(value: Any) -> Any:
    """A record summary as plain JSON values (tuples to lists, NaN to null, others to str)."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return _finite_or_none(value)
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    try:  # numpy scalars and the like
        return _plain(value.item())
    except (AttributeError, ValueError):
        return str(value)
