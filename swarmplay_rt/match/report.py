"""The paper's Table II from game records: outcomes by first mover and strategy, and average times.

Rows: drones won, draw, human won, then the average game time. Column groups: drones first, human
first (game counts per strategy), and the average time in seconds per strategy for each outcome.
A game's time is `durations.game_s` (from the start cue to the result cue). Records whose outcome is
not a finished game (interrupted, out of service) are counted in `skipped` and left out of the table.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

OUTCOMES = ("drones", "draw", "human")
OUTCOME_LABELS = {"drones": "SwarmPlay won", "draw": "Draw", "human": "Human won"}
FIRST_MOVERS = ("drones", "human")
CORNER_LABEL = "Result \\ Start"
STRATEGY_ORDER = ("rl", "ib", "minimax", "adaptive", "random")


def _mean(values: list[float]) -> float | None:
    return round(sum(values) / len(values), 3) if values else None


def table_ii(records: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Aggregate finished games. Returns a JSON-serialisable dict (see module docstring)."""
    finished: list[Mapping[str, Any]] = []
    skipped = 0
    for record in records:
        if record.get("outcome") in OUTCOMES and record.get("first_mover") in FIRST_MOVERS:
            finished.append(record)
        else:
            skipped += 1
    present = {str(r.get("strategy")) for r in finished}
    strategies = [s for s in STRATEGY_ORDER if s in present] + sorted(present - set(STRATEGY_ORDER))

    counts = {fm: {s: dict.fromkeys(OUTCOMES, 0) for s in strategies} for fm in FIRST_MOVERS}
    by_outcome: dict[str, dict[str, list[float]]] = {s: {o: [] for o in OUTCOMES} for s in strategies}
    by_start: dict[str, dict[str, list[float]]] = {fm: {s: [] for s in strategies} for fm in FIRST_MOVERS}
    by_strategy: dict[str, list[float]] = {s: [] for s in strategies}
    for r in finished:
        fm, s, o = r["first_mover"], str(r.get("strategy")), r["outcome"]
        counts[fm][s][o] += 1
        t = (r.get("durations") or {}).get("game_s")
        if isinstance(t, int | float):
            by_outcome[s][o].append(float(t))
            by_start[fm][s].append(float(t))
            by_strategy[s].append(float(t))
    return {
        "games": len(finished),
        "skipped": skipped,
        "strategies": strategies,
        "counts": counts,
        "avg_time_s": {
            "by_outcome": {s: {o: _mean(v) for o, v in d.items()} for s, d in by_outcome.items()},
            "by_start": {fm: {s: _mean(v) for s, v in d.items()} for fm, d in by_start.items()},
            "by_strategy": {s: _mean(v) for s, v in by_strategy.items()},
        },
    }


def _fmt_time(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def format_table_ii(table: Mapping[str, Any]) -> str:
    """Text layout of Table II (one column per strategy in each of the three groups)."""
    strategies: list[str] = list(table["strategies"])
    if not strategies:
        return f"No finished games in the records ({table['skipped']} skipped).\n"
    width = 7
    label_width = 14
    titles = ("Drones first", "Human first", "Average time (s)")
    group_width = max(width * len(strategies), max(len(t) for t in titles) + 2)

    def row(label: str, groups: list[list[str]]) -> str:
        cells = ["".join(f"{v:>{width}}" for v in values).rjust(group_width) for values in groups]
        return f"{label:<{label_width}}|" + "|".join(cells) + "|"

    header = f"{CORNER_LABEL:<{label_width}}|" + "|".join(f"{t:^{group_width}}" for t in titles) + "|"
    rule = "-" * len(header)
    lines = [header, rule, row("", [[s.upper() for s in strategies]] * 3), rule]
    counts = table["counts"]
    avg = table["avg_time_s"]
    for outcome in OUTCOMES:
        groups = [[str(counts[fm][s][outcome]) for s in strategies] for fm in FIRST_MOVERS]
        groups.append([_fmt_time(avg["by_outcome"][s][outcome]) for s in strategies])
        lines.append(row(OUTCOME_LABELS[outcome], groups))
    lines.append(rule)
    groups = [[_fmt_time(avg["by_start"][fm][s]) for s in strategies] for fm in FIRST_MOVERS]
    groups.append([_fmt_time(avg["by_strategy"][s]) for s in strategies])
    lines.append(row("Time (s)", groups))
    skipped = f", {table['skipped']} skipped" if table["skipped"] else ""
    lines.append(f"{table['games']} finished games{skipped}")
    return "\n".join(lines) + "\n"
