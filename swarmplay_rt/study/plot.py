"""The Likert chart of `swarmplay study --plot`: like the paper's figure, one horizontal bar per
metric and strategy, its answers 1..5 stacked as shares of the answers, diverging around the middle
answer. matplotlib is the `plot` extra; it is imported here only."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from swarmplay_rt.study.questions import LABELS, METRICS

COLOURS = ("#c0392b", "#e59866", "#d5d8dc", "#7fb3d5", "#1f618d")


def likert_chart(result: Mapping[str, Any], path: Path) -> Path:
    """Write the chart as a PNG at `path`. Raises ImportError without matplotlib."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    strategies = list(result["metrics"][METRICS[0]]["by_strategy"])
    rows = [(m, s) for m in METRICS for s in strategies]
    fig, ax = plt.subplots(figsize=(9, 0.42 * len(rows) + 1.6), dpi=100)
    for y, (metric, strategy) in enumerate(reversed(rows)):
        stat = result["metrics"][metric]["by_strategy"][strategy]
        n = stat["n"] or 1
        shares = [100.0 * c / n for c in stat["counts"]]
        left = -(shares[0] + shares[1] + shares[2] / 2)  # the middle answer straddles zero
        for level, share in enumerate(shares):
            ax.barh(
                y,
                share,
                left=left,
                color=COLOURS[level],
                edgecolor="white",
                height=0.8,
                label=str(level + 1) if y == 0 else None,
            )
            left += share
    labels = [f"{LABELS[m]} {s.upper()}" for m, s in reversed(rows)]
    ax.set_yticks(range(len(rows)), labels)
    ax.axvline(0, color="black", linewidth=0.8)
    ax.set_xlim(-100, 100)
    ax.set_xlabel("share of answers (%), answers 1-2 left of 0, 4-5 right")
    ax.set_xticks(range(-100, 101, 25), [f"{abs(x)}" for x in range(-100, 101, 25)])
    fig.legend(title="answer", ncols=5, loc="lower center", frameon=False)
    ax.set_title("Questionnaire feedback on a 5-point Likert scale, per strategy")
    fig.tight_layout(rect=(0, 0.09 * 16 / (len(rows) + 2), 1, 1))
    fig.savefig(path)
    plt.close(fig)
    return path
