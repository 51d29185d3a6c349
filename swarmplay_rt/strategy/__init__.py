"""Strategies for both sides: the shipped Q table ("rl"), Improved Basic, minimax, adaptive, random;
the TD trainers (Q-learning, SARSA, state values) and exact evaluation over the game tree."""

from swarmplay_rt.strategy.base import (
    OUTCOMES,
    STRATEGY_NAMES,
    Strategy,
    default_policy_path,
    load_policy,
    make_strategy,
)
from swarmplay_rt.strategy.policy import Policy

__all__ = [
    "OUTCOMES",
    "STRATEGY_NAMES",
    "Policy",
    "Strategy",
    "default_policy_path",
    "load_policy",
    "make_strategy",
]
