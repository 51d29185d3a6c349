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


def _train(tmp_path, *extra: str) -> int:
    from swarmplay_rt.cli import main

    return main(["train", "--episodes", "3000", "--seed", "0", *extra])


def test_train_refuses_to_replace_an_unbeatable_table(tmp_path, capsys) -> None:
    from swarmplay_rt.strategy.policy import default_policy_path

    target = tmp_path / "policy.npz"
    target.write_bytes(default_policy_path().read_bytes())
    before = target.read_bytes()
    assert _train(tmp_path, "--out", str(target)) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not writing" in err[0] and "--force" in err[0]
    assert target.read_bytes() == before
    assert _train(tmp_path, "--out", str(target), "--force") == 0
    assert target.read_bytes() != before


def test_train_refuses_the_shipped_path_itself(tmp_path, monkeypatch, capsys) -> None:
    from swarmplay_rt.strategy.policy import default_policy_path

    shipped = tmp_path / "shipped.npz"
    shipped.write_bytes(b"not a policy yet")  # unreadable, but it is the file the kiosk loads
    monkeypatch.setenv("SWARMPLAY_POLICY", str(shipped))
    assert default_policy_path() == shipped
    assert _train(tmp_path, "--out", str(shipped)) == 1
    assert "is the shipped policy file" in capsys.readouterr().err
    assert shipped.read_bytes() == b"not a policy yet"


def test_train_writes_a_beatable_table_to_a_new_file(tmp_path) -> None:
    out = tmp_path / "beatable.npz"
    assert _train(tmp_path, "--out", str(out)) == 0
    assert not shipping_verdict(load_policy(out).q).ok


@pytest.mark.parametrize("where", ["missing/dir/f.npz", "."])
def test_train_out_into_a_missing_folder_is_one_line(tmp_path, monkeypatch, capsys, where: str) -> None:
    monkeypatch.chdir(tmp_path)
    assert _train(tmp_path, "--out", where) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_eval_require_unbeatable(tmp_path, capsys) -> None:
    from swarmplay_rt.cli import main

    out = tmp_path / "beatable.npz"
    assert _train(tmp_path, "--out", str(out)) == 0
    assert main(["eval", str(out)]) == 0
    assert main(["eval", str(out), "--require-unbeatable"]) == 1
    assert "not fit to ship: a person can force a win" in capsys.readouterr().err
    assert main(["eval", str(load_policy().source), "--require-unbeatable"]) == 0
