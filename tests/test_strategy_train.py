"""TD trainers: determinism, learning on small runs, self-play, curricula, and the train command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt.cli import main
from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import curriculum, load_policy, td
from swarmplay_rt.strategy.evaluate import outcome_probabilities, uniform_random
from swarmplay_rt.strategy.opponents import parse_opponent
from swarmplay_rt.strategy.policy import Policy
from swarmplay_rt.strategy.simple import PolicyStrategy


def _greedy(result: td.TrainResult) -> PolicyStrategy:
    return PolicyStrategy(Policy(q=result.q_array(), metadata=result.metadata()))


def _random_opponent_win_rate(result: td.TrainResult, first_mover: str) -> float:
    s = _greedy(result)
    return outcome_probabilities(s.distribution, uniform_random, first_mover).drones  # type: ignore[arg-type]


def test_paper_defaults() -> None:
    c = td.TrainConfig()
    assert (c.episodes, c.alpha, c.gamma, c.epsilon) == (50_000, 0.2, 0.9, 0.3)
    assert (c.reward_win, c.reward_loss, c.reward_draw_first, c.reward_draw_second) == (1, -1, 0.1, 0.5)


@pytest.mark.parametrize("algo", ["ql", "sarsa", "sv"])
def test_same_seed_same_table_and_learning_beats_random_play(algo: str) -> None:
    config = td.TrainConfig(algo=algo, episodes=6000, seed=3)
    first = td.train(config)
    again = td.train(config)
    assert np.array_equal(first.q_array(), again.q_array())
    assert first.rewards == again.rewards
    other = td.train(td.TrainConfig(algo=algo, episodes=6000, seed=4))
    assert not np.array_equal(first.q_array(), other.q_array())
    # an untrained greedy player (always the lowest cell) wins far less often than this
    assert _random_opponent_win_rate(first, "drones") > 0.85
    assert len(first.rewards) == 6000
    summary = first.summary()
    assert summary["episodes"] == 6000
    assert summary["curve"][-1][0] == 6000
    assert summary["curve"][-1][1] == pytest.approx(sum(first.rewards))


def test_q_learning_finds_an_immediate_win_and_a_block() -> None:
    result = td.train(td.TrainConfig(algo="ql", episodes=20_000, seed=1))
    s = _greedy(result)
    assert s.choose(b.encode([1, 1, 0, -1, -1, 0, 0, 0, 0]), 1) == 3  # take the win
    assert s.choose(b.encode([-1, -1, 0, 0, 1, 0, 0, 0, 0]), 1) == 3  # block
    # the values converge toward the rewards: a winning move is worth about reward_win
    assert result.q_array()[b.encode([1, 1, 0, -1, -1, 0, 0, 0, 0]), 2] == pytest.approx(1.0, abs=0.05)


def test_rewards_follow_who_moved_first() -> None:
    config = td.TrainConfig(algo="ql", episodes=400, seed=0, epsilon=1.0, opponent="minimax")
    result = td.train(config)
    allowed = {1.0, -1.0, 0.1, 0.5}
    assert set(result.rewards) <= allowed
    # with a perfect opponent the random learner never wins
    assert 1 not in set(result.outcomes)
    firsts = result.rewards[0::2]
    seconds = result.rewards[1::2]
    assert 0.5 not in set(firsts) and 0.1 not in set(seconds)


def test_self_play_and_mixtures_run_and_learn() -> None:
    selfplay = td.train(td.TrainConfig(algo="ql", episodes=8000, seed=2, opponent="self"))
    assert _random_opponent_win_rate(selfplay, "drones") > 0.8
    sv_self = td.train(td.TrainConfig(algo="sv", episodes=3000, seed=2, opponent="self"))
    assert len(sv_self.rewards) == 3000
    mixed = td.train(td.TrainConfig(algo="sarsa", episodes=3000, seed=2, opponent="random*0.7+ib*0.3"))
    assert len(mixed.rewards) == 3000


def test_curriculum_trains_phase_after_phase() -> None:
    phases = curriculum.parse_curriculum("random:3000,minimax@0.5:3000::0.01:visits")
    assert phases[1] == curriculum.TrainPhase("minimax@0.5", 3000, None, 0.01, "visits")
    assert phases[1].spec() == "minimax@0.5:3000::0.01:visits"
    result = curriculum.train_curriculum(td.TrainConfig(seed=5), phases)
    assert len(result.rewards) == 6000
    assert result.config.opponent == "random:3000,minimax@0.5:3000::0.01:visits"
    assert len(result.phases) == 2
    assert _random_opponent_win_rate(result, "drones") > 0.85


def test_bad_settings_are_refused() -> None:
    with pytest.raises(InputError, match="algorithm"):
        td.TrainConfig(algo="dqn").check()
    with pytest.raises(InputError, match="alpha"):
        td.TrainConfig(alpha=0).check()
    with pytest.raises(InputError, match="not one of"):
        parse_opponent("grandmaster")
    with pytest.raises(InputError, match="mixed"):
        parse_opponent("self+random")
    with pytest.raises(InputError, match="curriculum"):
        curriculum.parse_curriculum("random")


def test_train_command_writes_a_valid_policy_and_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "p.npz"
    code = main(["train", "--algo", "sv", "--episodes", "2000", "--seed", "1", "--out", str(out), "--json"])
    assert code == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    lines = captured.out.strip().splitlines()
    assert len(lines) == 1
    report = json.loads(lines[0])
    assert report["episodes"] == 2000 and report["algorithm"] == "sv"
    assert report["train_seconds"] > 0
    assert "accumulated_reward" in report and report["curve"]
    policy = load_policy(out)
    assert policy.metadata["algorithm"] == "sv" and policy.metadata["episodes"] == 2000
    assert main(["train", "--algo", "ql", "--episodes", "10", "--opponent", "nobody"]) == 2


def test_the_shipped_recipe_is_the_documented_one() -> None:
    from swarmplay_rt.strategy import recipe

    shipped = load_policy(Path(__file__).resolve().parents[1] / "policy.npz")
    assert shipped.metadata["opponent"] == recipe.SHIPPED_CURRICULUM
    assert shipped.metadata["seed"] == recipe.SHIPPED_SEED
    assert shipped.metadata["episodes"] == sum(
        p.episodes for p in curriculum.parse_curriculum(recipe.SHIPPED_CURRICULUM)
    )


def test_fast_q_learning_matches_the_plain_dict_learner_exactly() -> None:
    from swarmplay_rt.bench.strategy import plain_dict_q_learning

    plain_q, plain_rewards = plain_dict_q_learning(3000, seed=8)
    fast = td.train(td.TrainConfig(algo="ql", episodes=3000, seed=8))
    assert list(fast.rewards) == plain_rewards
    q = fast.q_array()
    for (state, action), value in plain_q.items():
        assert q[b.encode(list(state)), action] == value


def test_self_play_records_the_drones_side_alternating() -> None:
    result = td.train(td.TrainConfig(algo="ql", episodes=4000, seed=0, opponent="self"))
    wins = sum(1 for o in result.outcomes if o == 1)
    losses = sum(1 for o in result.outcomes if o == -1)
    # the tracked side opens every other game, so its wins and losses roughly balance
    assert abs(wins - losses) < 0.1 * len(result.outcomes)


def test_side_both_is_self_play_and_side_human_is_the_same_learner() -> None:
    both = td.train(td.TrainConfig(algo="ql", episodes=1500, seed=4, side="both"))
    selfplay = td.train(td.TrainConfig(algo="ql", episodes=1500, seed=4, opponent="self"))
    assert np.array_equal(both.q_array(), selfplay.q_array())
    assert both.metadata()["opponent"] == "self"
    human = td.train(td.TrainConfig(algo="ql", episodes=1500, seed=4, side="human"))
    drones = td.train(td.TrainConfig(algo="ql", episodes=1500, seed=4))
    assert np.array_equal(human.q_array(), drones.q_array())
    with pytest.raises(InputError, match="side"):
        td.TrainConfig(side="left").check()


def test_opponents_choose_the_same_cell_in_either_view() -> None:
    """The episode loop hands an opponent the board in its own view (its pieces digit 1); perfect
    play and Improved Basic are symmetric in the roles, so that is the same cell they pick as O."""
    from swarmplay_rt.game import board as gb
    from swarmplay_rt.strategy.improved_basic import rule_distribution
    from swarmplay_rt.strategy.minimax import BEST_INDEX_LIST

    swap = gb.SWAP_ROLES.tolist()
    live = [c for c in range(gb.N_CODES) if not gb.TERMINAL_LIST[c]]
    assert all(BEST_INDEX_LIST[gb.HUMAN][c] == BEST_INDEX_LIST[gb.DRONE][swap[c]] for c in live)
    assert all(rule_distribution(c, gb.HUMAN) == rule_distribution(swap[c], gb.DRONE) for c in live)


def test_shipped_file_records_its_recipe_phase_by_phase() -> None:
    from swarmplay_rt.strategy import recipe
    from swarmplay_rt.strategy.policy import recipe_of

    shipped = load_policy(Path(__file__).resolve().parents[1] / "policy.npz")
    recorded = recipe_of(shipped)
    assert recorded is not None
    phases = curriculum.parse_curriculum(recipe.SHIPPED_CURRICULUM)
    assert [p["opponent"] for p in recorded["phases"]] == [p.opponent for p in phases]
    assert [p["episodes"] for p in recorded["phases"]] == [p.episodes for p in phases]
    # the second phase's rate is the visit-count rule floored at 0.0005, not the file's alpha 0.2
    second = recorded["phases"][1]
    assert (second["alpha_mode"], second["alpha"], second["seed"]) == ("visits", 0.0005, 1000)
    assert second["first_mover"] == "alternate" and second["first_episode"] == 100_000
    assert recorded["phases"][0]["alpha_mode"] == "constant" and shipped.metadata["alpha"] == 0.2


def test_recorded_recipe_retrains_the_same_table() -> None:
    """The recipe in the file is enough to train the table again, value for value."""
    from swarmplay_rt.strategy.policy import recipe_of

    result = curriculum.train_curriculum(
        td.TrainConfig(seed=4, gamma=0.8),
        curriculum.parse_curriculum("ib:800:0.2,random@0.1:700::0.01:visits"),
    )
    written = recipe_of(Policy(q=result.q_array(), metadata=result.metadata()))
    table = None
    for phase in written["phases"]:  # type: ignore[union-attr]
        config = td.TrainConfig(
            algo=written["algorithm"],  # type: ignore[index]
            gamma=written["gamma"],  # type: ignore[index]
            **{k: phase[k] for k in ("opponent", "episodes", "seed", "epsilon", "alpha", "alpha_mode")},
            first_mover=phase["first_mover"],
            side=phase["side"],
        )
        table = td.train(config, table=table, episode_offset=phase["first_episode"]).table
    assert table == result.table


def test_a_broken_recipe_is_refused_in_one_line(tmp_path) -> None:
    from swarmplay_rt.errors import InputError
    from swarmplay_rt.strategy.policy import npz_bytes, policy_arrays

    shipped = load_policy(Path(__file__).resolve().parents[1] / "policy.npz")
    arrays = policy_arrays(shipped.q, shipped.metadata)
    arrays["recipe"] = np.array("{not json")
    path = tmp_path / "p.npz"
    path.write_bytes(npz_bytes(arrays))
    with pytest.raises(InputError, match="recipe"):
        load_policy(path)


def test_eval_prints_the_recipe(capsys) -> None:
    from swarmplay_rt.cli import main

    assert main(["eval", str(Path(__file__).resolve().parents[1] / "policy.npz")]) == 0
    out = capsys.readouterr().out
    assert "phase 2: 400000 episodes vs minimax@0.5, seed 1000, epsilon 0.3, rate max(0.0005, 1/k)" in out
