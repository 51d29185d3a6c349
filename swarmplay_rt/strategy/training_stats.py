"""Figures of a training run: the accumulated-reward curve and the outcome rates of its episodes
(rewards and outcomes as `td.train` records them: +1 learner won, 0 draw, -1 learner lost)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def reward_summary(rewards: Sequence[float], outcomes: Sequence[int], points: int = 50) -> dict[str, object]:
    """Accumulated-reward curve summary: totals, rates, and the curve sampled at `points` episodes."""
    n = len(rewards)
    if n == 0:
        return {"episodes": 0, "accumulated_reward": 0.0, "reward_per_episode": 0.0, "curve": []}
    acc = np.cumsum(np.asarray(rewards, dtype=np.float64))
    out = np.asarray(outcomes, dtype=np.int8)
    marks = sorted({max(1, round(n * k / points)) for k in range(1, points + 1)})
    last_tenth = out[-max(1, n // 10) :]
    return {
        "episodes": n,
        "accumulated_reward": float(acc[-1]),
        "reward_per_episode": float(acc[-1] / n),
        "win_rate": float(np.mean(out == 1)),
        "draw_rate": float(np.mean(out == 0)),
        "loss_rate": float(np.mean(out == -1)),
        "last_tenth_win_rate": float(np.mean(last_tenth == 1)),
        "last_tenth_loss_rate": float(np.mean(last_tenth == -1)),
        "curve": [[int(m), float(acc[m - 1])] for m in marks],
    }


def outcome_rates(outcomes: Sequence[int]) -> dict[str, float]:
    out = np.asarray(outcomes, dtype=np.int8)
    if out.size == 0:
        return {"win_rate": 0.0, "loss_rate": 0.0}
    return {"win_rate": float(np.mean(out == 1)), "loss_rate": float(np.mean(out == -1))}
