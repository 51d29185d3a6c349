"""Reproduce the paper's training experiment: QL, SARSA and SV, 50K episodes each.

Writes docs/figures/accumulated_reward.png (accumulated reward per episode, one line per learner,
for the figure's opponent) and docs/figures/reproduction.json, and prints the Markdown table of
seconds per 10K episodes, reward per episode and win rate while learning, for every training
opponent (several seeds each; medians of times, means of the rest).

    .venv/bin/python tools/reproduce_paper.py [--episodes 50000] [--seeds 3]
        [--opponents random,ib,minimax,self] [--figure-opponents self,random]

matplotlib is used here only (the package never imports it).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from swarmplay_rt.strategy import td

ROOT = Path(__file__).resolve().parents[1]
ALGOS = ("ql", "sarsa", "sv")
LABELS = {"ql": "Q-learning (QL)", "sarsa": "SARSA", "sv": "State value (SV)"}
PAPER = {"seconds_per_10k": {"ql": 38.8, "sarsa": 39.4, "sv": 87.6}, "ql_win_rate": 0.32}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50_000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--opponents", default="random,ib,minimax,self")
    parser.add_argument("--figure-opponents", default="self,random", help="one figure panel per opponent")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "figures")
    args = parser.parse_args()
    opponents = [o.strip() for o in args.opponents.split(",") if o.strip()]
    results: dict[str, dict[str, dict[str, float]]] = {}
    panels = [o.strip() for o in args.figure_opponents.split(",") if o.strip()]
    curves: dict[str, dict[str, np.ndarray]] = {}
    for opponent in opponents:
        results[opponent] = {}
        for algo in ALGOS:
            runs = [
                td.train(td.TrainConfig(algo=algo, episodes=args.episodes, seed=seed, opponent=opponent))
                for seed in range(args.seeds)
            ]
            summaries = [r.summary() for r in runs]
            results[opponent][algo] = {
                "seconds_per_10k": statistics.median(r.train_seconds * 10_000 / args.episodes for r in runs),
                "reward_per_episode": float(np.mean([s["reward_per_episode"] for s in summaries])),
                "win_rate": float(np.mean([s["win_rate"] for s in summaries])),
                "draw_rate": float(np.mean([s["draw_rate"] for s in summaries])),
                "loss_rate": float(np.mean([s["loss_rate"] for s in summaries])),
            }
            if opponent in panels:
                curves.setdefault(opponent, {})[algo] = np.cumsum(
                    np.asarray(runs[0].rewards, dtype=np.float64)
                )
            print(f"{opponent:8s} {algo:5s} {results[opponent][algo]}", flush=True)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    (args.out_dir / "reproduction.json").write_text(
        json.dumps(
            {"episodes": args.episodes, "seeds": args.seeds, "paper": PAPER, "results": results}, indent=2
        )
        + "\n"
    )
    if curves:
        _figure(curves, args.out_dir / "accumulated_reward.png")
    print()
    print(markdown_table(results, args.episodes, args.seeds))
    return 0


def _figure(curves: dict[str, dict[str, np.ndarray]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(curves), figsize=(6 * len(curves), 4), dpi=110, squeeze=False)
    for ax, (opponent, by_algo) in zip(axes[0], curves.items(), strict=True):
        for algo, curve in by_algo.items():
            ax.plot(np.arange(1, curve.size + 1), curve, label=LABELS[algo], linewidth=1.4)
        n = next(iter(by_algo.values())).size
        ax.set_xlabel("episode")
        ax.set_ylabel("accumulated reward")
        ax.set_title(f"{n // 1000}K episodes, training opponent: {opponent}")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("Accumulated reward of QL, SARSA and SV (seed 0)")
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def markdown_table(results: dict, episodes: int, seeds: int) -> str:
    lines = [
        f"{episodes} episodes per run, {seeds} seeds per cell (time: median; rates: mean). Win rate and "
        "reward are those earned while learning (epsilon-greedy, epsilon 0.3).",
        "",
        "| opponent | learner | s per 10K (ours) | s per 10K (paper) | reward per episode | win rate | "
        "draw rate | loss rate | QL reward above this |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for opponent, by_algo in results.items():
        ql_reward = by_algo["ql"]["reward_per_episode"]
        for algo in ALGOS:
            r = by_algo[algo]
            other = r["reward_per_episode"]
            rel = "-" if algo == "ql" else f"{(ql_reward - other) / abs(other):+.0%}"
            lines.append(
                f"| {opponent} | {algo} | {r['seconds_per_10k']:.3f} | {PAPER['seconds_per_10k'][algo]} | "
                f"{r['reward_per_episode']:.3f} | {r['win_rate']:.1%} | {r['draw_rate']:.1%} | "
                f"{r['loss_rate']:.1%} | {rel} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
