"""Benchmark: training speed of the TD learners against a plain dict-based Q-learner, side by side.

All learners do the same work: faithful sequential episodes against a uniformly random opponent,
first movers alternating, the paper's settings (alpha 0.2, gamma 0.9, epsilon 0.3, rewards 1 / -1 /
0.1 / 0.5). The plain learner is the textbook implementation: a list board, a dict Q keyed by
(board tuple, cell), winner found by scanning the eight lines, legal moves by a list comprehension.
Runs are interleaved (plain, ql, sarsa, sv, plain, ...) and medians are quoted.
"""

from __future__ import annotations

import random
import statistics
import time
from collections.abc import Callable

from swarmplay_rt.bench import Figures
from swarmplay_rt.strategy import td
from swarmplay_rt.strategy.minimax import MinimaxStrategy
from swarmplay_rt.strategy.simple import PolicyStrategy

TITLE = "Strategy: TD training speed and move lookup"
PAPER_SECONDS_PER_10K = {"ql": 38.8, "sarsa": 39.4, "sv": 87.6}
_LINES = ((0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6))


def _plain_winner(board: list[int]) -> int:
    for a, b_, c in _LINES:
        s = board[a] + board[b_] + board[c]
        if s == 3:
            return 1
        if s == -3:
            return -1
    return 0


# The plain learner's table: (board as a tuple of +1/-1/0, cell index 0..8) -> value.
PlainQ = dict[tuple[tuple[int, ...], int], float]


def plain_dict_q_learning(episodes: int, seed: int) -> tuple[PlainQ, list[float]]:
    """The reference implementation the fast trainer is measured against (same semantics)."""
    rng = random.Random(seed)
    alpha, gamma, eps = 0.2, 0.9, 0.3
    q: PlainQ = {}
    rewards = []
    for episode in range(episodes):
        board = [0] * 9
        learner_first = episode % 2 == 0
        draw_reward = 0.1 if learner_first else 0.5
        if not learner_first:
            moves = [i for i in range(9) if board[i] == 0]
            board[moves[int(rng.random() * len(moves))]] = -1
        prev: tuple[tuple[int, ...], int] | None = None
        while True:
            state = tuple(board)
            moves = [i for i in range(9) if board[i] == 0]
            values = [q.get((state, m), 0.0) for m in moves]
            best = max(values)
            greedy = moves[values.index(best)]
            action = moves[int(rng.random() * len(moves))] if rng.random() < eps else greedy
            if prev is not None:
                old = q.get(prev, 0.0)
                q[prev] = old + alpha * (gamma * best - old)
            board[action] = 1
            key = (state, action)
            winner = _plain_winner(board)
            if winner or 0 not in board:
                reward = 1.0 if winner == 1 else draw_reward
                break
            moves = [i for i in range(9) if board[i] == 0]
            board[moves[int(rng.random() * len(moves))]] = -1
            winner = _plain_winner(board)
            if winner or 0 not in board:
                reward = -1.0 if winner == -1 else draw_reward
                break
            prev = key
        old = q.get(key, 0.0)
        q[key] = old + alpha * (reward - old)
        rewards.append(reward)
    return q, rewards


def _lookup_ns(choose: Callable[[int, int], int], codes: list[int], repeats: int) -> float:
    start = time.perf_counter_ns()
    for _ in range(repeats):
        for code in codes:
            choose(code, 1)
    return (time.perf_counter_ns() - start) / (repeats * len(codes))


def run(quick: bool) -> Figures:
    episodes = 5_000 if quick else 50_000
    repeats = 1 if quick else 5
    times: dict[str, list[float]] = {"plain": [], "ql": [], "sarsa": [], "sv": []}
    reward: dict[str, float] = {}
    for r in range(repeats):
        start = time.perf_counter()
        _, rewards = plain_dict_q_learning(episodes, seed=r)
        times["plain"].append(time.perf_counter() - start)
        reward["plain"] = sum(rewards) / episodes
        for algo in ("ql", "sarsa", "sv"):
            result = td.train(td.TrainConfig(algo=algo, episodes=episodes, seed=r))
            times[algo].append(result.train_seconds)
            per_episode = result.summary()["reward_per_episode"]
            assert isinstance(per_episode, float)  # reward_summary's figure (a float by construction)
            reward[algo] = per_episode
    medians = {k: statistics.median(v) for k, v in times.items()}
    from swarmplay_rt.game import board as b
    from swarmplay_rt.strategy import load_policy

    codes = [c for c in range(0, b.N_CODES, 7) if not b.TERMINAL_LIST[c]]
    rl = PolicyStrategy(load_policy())
    mm = MinimaxStrategy()
    lookups = 3 if quick else 30
    return {
        "episodes": episodes,
        "repeats": repeats,
        "seconds_median": medians,
        "seconds_all": times,
        "seconds_per_10k": {k: v * 10_000 / episodes for k, v in medians.items()},
        "ql_over_plain": medians["ql"] / medians["plain"],
        "reward_per_episode": reward,
        "paper_seconds_per_10k": PAPER_SECONDS_PER_10K,
        "rl_choose_ns": _lookup_ns(rl.choose, codes, lookups),
        "minimax_choose_ns": _lookup_ns(mm.choose, codes, lookups),
    }


def markdown(result: Figures) -> str:
    m = result["seconds_median"]
    per = result["seconds_per_10k"]
    paper = result["paper_seconds_per_10k"]
    rows = [
        f"Faithful sequential training, {result['episodes']} episodes against a uniformly random",
        f"opponent, median of {result['repeats']} interleaved runs. The plain learner is a dict-based",
        "textbook Q-learner doing the same work; the paper's figures are from an i7-9750H.",
        "",
        "| learner | seconds | s per 10K episodes | paper s per 10K | reward per episode |",
        "|---|---:|---:|---:|---:|",
        f"| plain dict Q-learning | {m['plain']:.3f} | {per['plain']:.3f} | - | "
        f"{result['reward_per_episode']['plain']:.3f} |",
    ]
    for algo, label in (
        ("ql", "Q-learning (tables)"),
        ("sarsa", "SARSA (tables)"),
        ("sv", "state values (tables)"),
    ):
        rows.append(
            f"| {label} | {m[algo]:.3f} | {per[algo]:.3f} | {paper[algo]} | "
            f"{result['reward_per_episode'][algo]:.3f} |"
        )
    rows += [
        "",
        f"Q-learning takes {result['ql_over_plain']:.2f}x the time of the plain learner (target: <= 0.5x).",
        f"Move lookup per choose(): rl {result['rl_choose_ns']:.0f} ns, "
        f"minimax {result['minimax_choose_ns']:.0f} ns.",
    ]
    return "\n".join(rows)
