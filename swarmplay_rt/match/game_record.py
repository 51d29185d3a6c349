"""One game as its record: the dict the records file holds, one JSON line per game (match/records.py
formats it). Times in seconds from the start cue, on the loop's clock."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from swarmplay_rt.game import board as rules
from swarmplay_rt.units import NS_PER_S

if TYPE_CHECKING:
    from swarmplay_rt.match.match import Match


def game_record(match: Match) -> dict[str, Any]:
    """The record of `match` as it stands (a finished game's is what the records file keeps)."""
    t0 = match.started_ns or 0

    def rel(t: int | None) -> float | None:
        return None if t is None else (t - t0) / NS_PER_S

    moves = []
    for m in match.moves:
        entry: dict[str, Any] = {"player": m.player, "cell": m.cell, "t_s": rel(m.t_ns)}
        if m.drone is not None:
            entry["drone"] = m.drone
            entry["decided_s"] = rel(m.decided_ns)
        moves.append(entry)
    durations: dict[str, Any] = {
        "game_s": rel(match.result_ns),
        "human_s": match.human_ns / NS_PER_S,
        "drones_s": match.drones_ns / NS_PER_S,
        "total_s": rel(match.finished_ns),
    }
    if match.result_ns is not None and match.returned_ns is not None:
        durations["return_s"] = (match.returned_ns - match.result_ns) / NS_PER_S
    if match.returned_ns is not None and match.finished_ns is not None:
        durations["clear_s"] = (match.finished_ns - match.returned_ns) / NS_PER_S
    return {
        "game": match.game,
        "first_mover": match.first_mover,
        "strategy": match.strategy_name,
        "start_s": t0 / NS_PER_S,  # loop time of the start cue
        "outcome": match.outcome,
        "board": rules.format_board(match.code),
        "moves": moves,
        "durations": durations,
        "faults": [{"t_s": rel(f.t_ns), "kind": f.kind, "detail": f.detail} for f in match.faults],
        "counters": {
            "frames_read": match.counters.frames_read,
            "lookups": match.counters.lookups,
            "drone_moves": match.counters.drone_moves,
        },
    }
