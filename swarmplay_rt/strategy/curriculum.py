"""Curriculum training: phase after phase of `td.train` on one table, each phase with its own
opponent mixture and optional epsilon / alpha overrides (`swarmplay train --curriculum`)."""

from __future__ import annotations

from array import array
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.strategy.opponents import parse_opponent
from swarmplay_rt.strategy.td import Progress, TrainConfig, TrainResult, phase_parameters, train


@dataclass(frozen=True)
class TrainPhase:
    """One stage of a curriculum: an opponent mixture for some episodes, optional epsilon/alpha overrides."""

    opponent: str
    episodes: int
    epsilon: float | None = None
    alpha: float | None = None
    alpha_mode: str | None = None

    def spec(self) -> str:
        fields = [
            self.opponent,
            str(self.episodes),
            "" if self.epsilon is None else f"{self.epsilon:g}",
            "" if self.alpha is None else f"{self.alpha:g}",
            self.alpha_mode or "",
        ]
        while fields[-1] == "":
            fields.pop()
        return ":".join(fields)


def parse_curriculum(text: str) -> list[TrainPhase]:
    """Phases `OPPONENT:EPISODES[:EPSILON[:ALPHA[:ALPHA_MODE]]]` separated by commas; an empty field
    keeps the base value. Example: `random:100000,minimax@0.5:400000::0.0005:visits`."""
    phases = []
    for item in text.split(","):
        parts = item.strip().split(":")
        if not 2 <= len(parts) <= 5:
            raise InputError(
                f"curriculum item '{item}' is not OPPONENT:EPISODES[:EPSILON[:ALPHA[:ALPHA_MODE]]]"
            )
        parts += [""] * (5 - len(parts))
        try:
            episodes = int(parts[1])
            epsilon = float(parts[2]) if parts[2] else None
            alpha = float(parts[3]) if parts[3] else None
        except ValueError as exc:
            raise InputError(f"curriculum item '{item}': episodes, epsilon or alpha is not a number") from exc
        mode = parts[4].strip() or None
        if mode not in (None, "constant", "visits"):
            raise InputError(f"curriculum item '{item}': alpha mode must be 'constant' or 'visits'")
        parse_opponent(parts[0])
        phases.append(
            TrainPhase(
                opponent=parts[0].strip(), episodes=episodes, epsilon=epsilon, alpha=alpha, alpha_mode=mode
            )
        )
    return phases


def train_curriculum(
    base: TrainConfig, phases: Sequence[TrainPhase], *, progress: Progress | None = None
) -> TrainResult:
    """Train phase after phase on one table; phase k uses seed `base.seed + 1000 * k`."""
    if not phases:
        raise InputError("a curriculum needs at least one phase")
    table = None
    all_rewards = array("d")
    all_outcomes = array("b")
    seconds = 0.0
    info = []
    total = sum(p.episodes for p in phases)
    done = 0
    for k, phase in enumerate(phases):
        config = replace(
            base,
            opponent=phase.opponent,
            episodes=phase.episodes,
            seed=base.seed + 1000 * k,
            epsilon=base.epsilon if phase.epsilon is None else phase.epsilon,
            alpha=base.alpha if phase.alpha is None else phase.alpha,
            alpha_mode=base.alpha_mode if phase.alpha_mode is None else phase.alpha_mode,
        )

        def phase_progress(n: int, _total: int, _done: int = done) -> None:
            if progress is not None:
                progress(_done + n, total)

        result = train(config, table=table, progress=phase_progress, episode_offset=done)
        table = result.table
        all_rewards.extend(result.rewards)
        all_outcomes.extend(result.outcomes)
        seconds += result.train_seconds
        info.append(
            {
                **phase_parameters(config, done),
                "train_seconds": result.train_seconds,
                **_rates(result.outcomes),
            }
        )
        done += phase.episodes
    spec = ",".join(p.spec() for p in phases)
    return TrainResult(
        config=replace(base, opponent=spec, episodes=total),
        table=table,  # type: ignore[arg-type]
        rewards=all_rewards,
        outcomes=all_outcomes,
        train_seconds=seconds,
        phases=info,
    )


def _rates(outcomes: Sequence[int]) -> dict[str, float]:
    out = np.asarray(outcomes, dtype=np.int8)
    if out.size == 0:
        return {"win_rate": 0.0, "loss_rate": 0.0}
    return {"win_rate": float(np.mean(out == 1)), "loss_rate": float(np.mean(out == -1))}
