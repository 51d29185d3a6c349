"""Shipping safety: a beatable or untrained table is refused by the pure verdict, `check`, `train`
and `eval --require-unbeatable`; the shipped table passes."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import load_policy, td
from swarmplay_rt.strategy.evaluate import policy_is_unbeatable, shipping_verdict


@pytest.fixture(scope="module")
def beatable_q() -> np.ndarray:
    # 3000 episodes against a random opponent: a table a careful person beats (issue found by hand).
    return td.train(td.TrainConfig(episodes=3000, seed=0)).q_array()


def test_shipped_table_passes() -> None:
    policy = load_policy()
    verdict = shipping_verdict(policy.q, episodes=int(policy.metadata["episodes"]))
    assert verdict.ok and verdict.reason == ""
    assert [r.first_mover for r in verdict.adversary] == ["drones", "human"]
    assert policy_is_unbeatable(policy.q)


def test_beatable_table_fails_with_the_losing_lines(beatable_q: np.ndarray) -> None:
    verdict = shipping_verdict(beatable_q)
    assert not verdict.ok
    assert "a person can force a win" in verdict.reason and "lines lose" in verdict.reason
    assert not policy_is_unbeatable(beatable_q)


@pytest.mark.parametrize("fill", [0.0, 0.5])
def test_untrained_tables_fail(fill: float) -> None:
    verdict = shipping_verdict(np.full((b.N_CODES, b.N_CELLS), fill))
    assert not verdict.ok and "never trained" in verdict.reason


def test_zero_episodes_fails_even_with_values() -> None:
    verdict = shipping_verdict(load_policy().q, episodes=0)
    assert not verdict.ok and "0 episodes" in verdict.reason


def test_one_changed_move_makes_the_shipped_table_beatable() -> None:
    # After the drones' opening and any answer of the person, the drones' second move becomes "the
    # lowest free cell" (all values 0): some of those answers then lead to a forced win.
    q = np.array(load_policy().q, dtype=np.float64)
    greedy_first = int(np.argmax(np.where(b.LEGAL_MASK[0], q[0], -np.inf)))
    code = b.POW3[greedy_first]
    for o in b.LEGAL_INDICES[code]:
        after = code + 2 * b.POW3[o]
        q[after] = 0.0
    verdict = shipping_verdict(q)
    assert not verdict.ok and "drones first" in verdict.reason
