"""The fast TD learners against textbook implementations written from Sutton and Barto's update
rules (a list board, dicts keyed by board tuples, lines scanned for a winner), with the same seeded
random stream: SARSA and afterstate values must give the same rewards and the same values, update
for update (Q-learning is checked the same way in test_strategy_train.py)."""

from __future__ import annotations

import random

import pytest

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import td

ALPHA, GAMMA, EPS = 0.2, 0.9, 0.3
LINES = ((0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6))


def winner(board: list[int]) -> int:
    for i, j, k in LINES:
        if board[i] == board[j] == board[k] != 0:
            return board[i]
    return 0


def over(board: list[int]) -> bool:
    return winner(board) != 0 or 0 not in board


def random_reply(board: list[int], rng: random.Random) -> None:
    moves = [i for i in range(9) if board[i] == 0]
    board[moves[int(rng.random() * len(moves))]] = -1


def textbook_sarsa(episodes: int, seed: int) -> tuple[dict, list[float]]:
    """On-policy TD control: Q(s,a) += alpha (r + gamma Q(s',a') - Q(s,a)), a' epsilon-greedy."""
    rng = random.Random(seed)
    q: dict[tuple[tuple[int, ...], int], float] = {}
    rewards = []
    for episode in range(episodes):
        board = [0] * 9
        first = episode % 2 == 0
        draw = 0.1 if first else 0.5
        if not first:
            random_reply(board, rng)
        prev = None
        while True:
            state = tuple(board)
            moves = [i for i in range(9) if board[i] == 0]
            values = [q.get((state, m), 0.0) for m in moves]
            greedy = moves[values.index(max(values))]
            action = moves[int(rng.random() * len(moves))] if rng.random() < EPS else greedy
            key = (state, action)
            if prev is not None:
                q[prev] = q.get(prev, 0.0) + ALPHA * (GAMMA * q.get(key, 0.0) - q.get(prev, 0.0))
            board[action] = 1
            if over(board):
                reward = 1.0 if winner(board) == 1 else draw
                break
            random_reply(board, rng)
            if over(board):
                reward = -1.0 if winner(board) == -1 else draw
                break
            prev = key
        q[key] = q.get(key, 0.0) + ALPHA * (reward - q.get(key, 0.0))
        rewards.append(reward)
    return q, rewards


def textbook_afterstates(episodes: int, seed: int) -> tuple[dict, list[float]]:
    """TD(0) on afterstates: V(A) += alpha (r + gamma V(A') - V(A)); a finished afterstate is worth
    its reward; the move is the one whose afterstate has the largest V (ties to the lowest cell)."""
    rng = random.Random(seed)
    v: dict[tuple[int, ...], float] = {}

    def value(after: tuple[int, ...]) -> float:
        if after not in v:
            w = winner(list(after))
            if w:
                v[after] = 1.0 if w == 1 else -1.0
            elif 0 not in after:
                v[after] = 0.1 if after.count(1) > after.count(-1) else 0.5
            else:
                v[after] = 0.0
        return v[after]

    rewards = []
    for episode in range(episodes):
        board = [0] * 9
        first = episode % 2 == 0
        draw = 0.1 if first else 0.5
        if not first:
            random_reply(board, rng)
        prev = None
        while True:
            moves = [i for i in range(9) if board[i] == 0]
            afters = []
            for m in moves:
                nxt = list(board)
                nxt[m] = 1
                afters.append(tuple(nxt))
            if rng.random() < EPS:
                after = afters[int(rng.random() * len(afters))]
            else:
                scores = [value(a) for a in afters]
                after = afters[scores.index(max(scores))]
            if prev is not None:
                v[prev] = value(prev) + ALPHA * (GAMMA * value(after) - value(prev))
            board = list(after)
            if over(board):
                reward = 1.0 if winner(board) == 1 else draw
                break
            random_reply(board, rng)
            if over(board):
                reward = -1.0 if winner(board) == -1 else draw
                v[after] = value(after) + ALPHA * (reward - value(after))
                break
            prev = after
        rewards.append(reward)
    return v, rewards


@pytest.mark.parametrize("seed", [3, 11])
def test_sarsa_matches_the_textbook_learner(seed: int) -> None:
    plain_q, plain_rewards = textbook_sarsa(2500, seed)
    fast = td.train(td.TrainConfig(algo="sarsa", episodes=2500, seed=seed))
    assert list(fast.rewards) == plain_rewards
    q = fast.q_array()
    for (state, action), value in plain_q.items():
        assert q[b.encode(list(state)), action] == value


@pytest.mark.parametrize("seed", [3, 11])
def test_afterstate_values_match_the_textbook_learner(seed: int) -> None:
    plain_v, plain_rewards = textbook_afterstates(2500, seed)
    fast = td.train(td.TrainConfig(algo="sv", episodes=2500, seed=seed))
    assert list(fast.rewards) == plain_rewards
    table = fast.table
    for after, value in plain_v.items():
        assert table[b.encode(list(after))] == value
