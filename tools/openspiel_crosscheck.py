"""Cross-check our Q-learner with OpenSpiel's tabular Q-learner on its tic_tac_toe (optional extra).

    pip install open_spiel
    python tools/openspiel_crosscheck.py [--episodes 50000] [--seeds 3] [--json FILE] [--markdown]

Both learn with the paper's parameters (alpha 0.2, gamma 0.9, epsilon 0.3; rewards 1 win, -1 loss,
a draw 0.1 moving first and 0.5 moving second) against a uniformly random opponent, once as the
first mover and once as the second (an OpenSpiel agent plays one seat, so the two seats are two
runs; our learner the same with `--first-mover learner` / `opponent`). OpenSpiel's own parts are
used as they are: `pyspiel.load_game("tic_tac_toe")`, `rl_environment.Environment`,
`tabular_qlearner.QLearner` (its keys are the observation tensors, its greedy ties are broken at
random) and `random_agent.RandomAgent`; only the draw reward at the end of an episode is replaced
by the paper's (OpenSpiel scores a draw 0).

Reported per seat, mean over seeds: the learning curve (reward per episode in tenths of the run),
win / draw / loss rates while learning, seconds per 10K episodes, and the exact outcome odds of the
final greedy table against a uniformly random person (OpenSpiel's ties: each tied move equally
likely, as its agent plays them) with whether a person can force a win. `--lowest-ties` adds a run
of OpenSpiel's learner whose greedy ties go to the lowest cell as ours do (a diagnosis of where the
two differ).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import td
from swarmplay_rt.strategy.evaluate import exhaustive_adversary, outcome_probabilities, uniform_random
from swarmplay_rt.strategy.policy import Policy
from swarmplay_rt.strategy.simple import PolicyStrategy

ALPHA, GAMMA, EPSILON = 0.2, 0.9, 0.3
DRAW_FIRST, DRAW_SECOND = 0.1, 0.5
SEATS = ("first", "second")
BLOCKS = 10


def _openspiel():
    try:
        import pyspiel
        from open_spiel.python import rl_environment, rl_tools
        from open_spiel.python.algorithms import random_agent, tabular_qlearner
    except ImportError:
        return None
    return pyspiel, rl_environment, rl_tools, random_agent, tabular_qlearner


def lowest_tie_learner(tabular_qlearner):
    """OpenSpiel's QLearner with one change, for a diagnosis: its greedy move among equal values is
    the lowest cell (ours), not one drawn at random."""

    class LowestTieQLearner(tabular_qlearner.QLearner):
        def _epsilon_greedy(self, info_state, legal_actions, epsilon):
            probs = np.zeros(self._num_actions)
            q = self._q_values[info_state]
            best = max(q[a] for a in legal_actions)
            greedy = min(a for a in legal_actions if q[a] == best)
            probs[legal_actions] = epsilon / len(legal_actions)
            probs[greedy] += 1 - epsilon
            return np.random.choice(range(self._num_actions), p=probs), probs  # noqa: NPY002

    return LowestTieQLearner


def train_openspiel(
    seat: str, episodes: int, seed: int, modules, *, lowest_ties: bool = False
) -> dict[str, object]:
    pyspiel, rl_environment, rl_tools, random_agent, tabular_qlearner = modules
    np.random.seed(seed)  # noqa: NPY002  OpenSpiel's agents draw from numpy's global generator
    game = pyspiel.load_game("tic_tac_toe")
    env = rl_environment.Environment(game, seed=seed)
    me = 0 if seat == "first" else 1
    learner_class = lowest_tie_learner(tabular_qlearner) if lowest_ties else tabular_qlearner.QLearner
    learner = learner_class(
        player_id=me,
        num_actions=env.action_spec()["num_actions"],
        step_size=ALPHA,
        epsilon_schedule=rl_tools.ConstantSchedule(EPSILON),
        discount_factor=GAMMA,
    )
    other = random_agent.RandomAgent(player_id=1 - me, num_actions=env.action_spec()["num_actions"])
    agents = [learner, other] if me == 0 else [other, learner]
    draw = DRAW_FIRST if seat == "first" else DRAW_SECOND
    rewards = np.zeros(episodes)
    outcomes = np.zeros(episodes, dtype=np.int8)
    start = time.perf_counter()
    for k in range(episodes):
        step = env.reset()
        while not step.last():
            step = env.step([agents[step.observations["current_player"]].step(step).action])
        mine = step.rewards[me]
        if mine == 0.0:  # a draw: the paper's draw reward for this seat
            step = step._replace(rewards=[draw, draw])
        for agent in agents:
            agent.step(step)
        rewards[k] = step.rewards[me]
        outcomes[k] = int(np.sign(mine))
    seconds = time.perf_counter() - start

    def key(code: int) -> str:
        """OpenSpiel's key for our board `code` (the learner's pieces digit 1, its turn)."""
        digits = b.DIGITS[code]
        mine_cells = [i for i in range(b.N_CELLS) if digits[i] == 1]
        theirs = [i for i in range(b.N_CELLS) if digits[i] == 2]
        first, second = (mine_cells, theirs) if me == 0 else (theirs, mine_cells)
        state = game.new_initial_state()
        for i in range(len(first) + len(second)):
            state.apply_action((first if i % 2 == 0 else second)[i // 2])
        return str(state.observation_tensor(me))

    q = learner._q_values

    def distribution(code: int, player: int) -> list[tuple[int, float]]:
        row = q[key(code)]
        legal = b.LEGAL_INDICES[code]
        best = max(row[a] for a in legal)
        tied = [a for a in legal if row[a] == best]
        return [(a + 1, 1.0 / len(tied)) for a in tied]

    def lowest(code: int, player: int) -> int:
        return distribution(code, player)[0][0]

    return _figures(rewards, outcomes, seconds, distribution, lowest, seat=seat)


def train_ours(seat: str, episodes: int, seed: int) -> dict[str, object]:
    config = td.TrainConfig(
        algo="ql",
        episodes=episodes,
        seed=seed,
        alpha=ALPHA,
        gamma=GAMMA,
        epsilon=EPSILON,
        first_mover="learner" if seat == "first" else "opponent",
    )
    result = td.train(config)
    player = PolicyStrategy(Policy(q=result.q_array(), metadata=result.metadata()))
    return _figures(
        np.asarray(result.rewards),
        np.asarray(result.outcomes),
        result.train_seconds,
        player.distribution,
        player.choose,
        seat=seat,
    )


def _figures(rewards, outcomes, seconds, distribution, choose, *, seat: str) -> dict[str, object]:
    fm = "drones" if seat == "first" else "human"
    odds = outcome_probabilities(distribution, uniform_random, fm)
    blocks = np.array_split(rewards, BLOCKS)
    return {
        "curve": [float(x.mean()) for x in blocks],
        "win_rate": float(np.mean(outcomes == 1)),
        "draw_rate": float(np.mean(outcomes == 0)),
        "loss_rate": float(np.mean(outcomes == -1)),
        "seconds_per_10k": seconds * 10_000 / len(rewards),
        "vs_random": odds.as_dict(),
        "person_can_force_a_win": exhaustive_adversary(choose, fm).human_can_force_win,
    }


def _mean(runs: list[dict[str, object]]) -> dict[str, object]:
    out: dict[str, object] = {}
    for name in ("win_rate", "draw_rate", "loss_rate", "seconds_per_10k"):
        out[name] = statistics.fmean(float(r[name]) for r in runs)  # type: ignore[arg-type]
    out["curve"] = [statistics.fmean(r["curve"][i] for r in runs) for i in range(BLOCKS)]  # type: ignore[index]
    out["vs_random"] = {
        k: statistics.fmean(r["vs_random"][k] for r in runs)  # type: ignore[index]
        for k in ("drones", "draw", "human")
    }
    out["beatable_runs"] = sum(bool(r["person_can_force_a_win"]) for r in runs)
    out["runs"] = len(runs)
    return out


def crosscheck(episodes: int, seeds: int, modules, *, lowest_ties: bool = False) -> dict[str, object]:
    result: dict[str, object] = {"episodes": episodes, "seeds": seeds}
    for seat in SEATS:
        ours = [train_ours(seat, episodes, s) for s in range(seeds)]
        theirs = [train_openspiel(seat, episodes, s, modules) for s in range(seeds)]
        result[seat] = {"ours": _mean(ours), "openspiel": _mean(theirs)}
        if lowest_ties:
            low = [train_openspiel(seat, episodes, s, modules, lowest_ties=True) for s in range(seeds)]
            result[seat]["openspiel_lowest_ties"] = _mean(low)  # type: ignore[index]
    return result


def markdown(result: dict[str, object]) -> str:
    lines = [
        f"{result['episodes']} episodes per run, {result['seeds']} seeds per learner and seat (means)",
        "",
        "| seat | learner | s per 10K | win / draw / loss while learning | reward per episode, "
        "first and last tenth | greedy table vs random person: win / draw / loss | beatable runs |",
        "|---|---|---:|---|---|---|---:|",
    ]
    for seat in SEATS:
        for name in result[seat]:  # type: ignore[attr-defined]
            r = result[seat][name]  # type: ignore[index]
            odds = r["vs_random"]
            lines.append(
                f"| {seat} | {name} | {r['seconds_per_10k']:.2f} | "
                f"{r['win_rate']:.1%} / {r['draw_rate']:.1%} / {r['loss_rate']:.1%} | "
                f"{r['curve'][0]:.3f} -> {r['curve'][-1]:.3f} | "
                f"{odds['drones']:.2%} / {odds['draw']:.2%} / {odds['human']:.2%} | "
                f"{r['beatable_runs']} of {r['runs']} |"
            )
    lines.append("")
    lines.append("Reward per episode by tenth of the run (ours | OpenSpiel):")
    for seat in SEATS:
        a = " ".join(f"{x:.3f}" for x in result[seat]["ours"]["curve"])  # type: ignore[index]
        o = " ".join(f"{x:.3f}" for x in result[seat]["openspiel"]["curve"])  # type: ignore[index]
        lines.append(f"- {seat}: {a} | {o}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50_000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    parser.add_argument("--markdown", action="store_true", help="print Markdown tables")
    parser.add_argument(
        "--lowest-ties",
        action="store_true",
        help="also run OpenSpiel's learner with its greedy ties broken to the lowest cell, as ours",
    )
    args = parser.parse_args(argv)
    if args.episodes < BLOCKS or args.seeds < 1:
        print(f"openspiel_crosscheck: --episodes must be >= {BLOCKS} and --seeds >= 1", file=sys.stderr)
        return 2
    modules = _openspiel()
    if modules is None:
        print("openspiel_crosscheck: OpenSpiel is not installed (pip install open_spiel)", file=sys.stderr)
        return 2
    result = crosscheck(args.episodes, args.seeds, modules, lowest_ties=args.lowest_ties)
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(markdown(result) if args.markdown else json.dumps(result, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
