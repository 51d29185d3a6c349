"""Temporal-difference learners of the paper: Q-learning, SARSA and state values over afterstates.

Faithful sequential semantics: one episode (game) after another, every update applied at once, one
seeded `random.Random` stream for exploration and the random opponents, so a seed gives the same
table bit for bit.

Tables are kept in the learner's view: the learner's pieces are digit 1 ("the drones" of the
table), the opponent's digit 2. A table learned for the human side is therefore read with roles
swapped, exactly as the "rl" strategy reads it. Rewards: win `reward_win`, loss `reward_loss`, draw
`reward_draw_first` when the learner moved first and `reward_draw_second` when it moved second.

Updates (alpha = learning rate, gamma = discount, s' = the learner's next board after the reply):
- Q-learning: Q(s,a) += alpha (r + gamma max_a' Q(s',a') - Q(s,a)) (off-policy);
- SARSA: Q(s,a) += alpha (r + gamma Q(s',a') - Q(s,a)) with a' the epsilon-greedy move taken;
- SV: V(A) += alpha (r + gamma V(A') - V(A)) over afterstates A (the board right after the
  learner's move); the value of a finished afterstate is its reward. Moves are chosen by the
  largest V of the resulting afterstate. Exported as q[s, a] = V(afterstate of a on s).
r is 0 until the game ends; a terminal transition uses its reward as the whole target.

Speed comes from tables over codes (legal moves, winner, terminal) as plain lists, integer code
arithmetic and one episode loop (`_run_episodes`) for every learner and opponent, parameterised by
the update rule (`q_rule`, `q_visits_rule`, `afterstate_rule`); no numpy inside the loop.
"""

from __future__ import annotations

import json
import random
import time
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.opponents import OpponentMix, make_move_function, parse_opponent
from swarmplay_rt.strategy.policy import FORMAT_VERSION

Algorithm = Literal["ql", "sarsa", "sv"]
ALGORITHMS: tuple[str, ...] = ("ql", "sarsa", "sv")
FIRST_MOVER_MODES = ("alternate", "learner", "opponent", "random")
SIDES = ("drones", "human", "both")
Progress = Callable[[int, int], None]

_P1 = tuple(b.POW3)
_P2 = tuple(2 * p for p in b.POW3)
_SWAP: list[int] = b.SWAP_ROLES.tolist()
_LEGAL = b.LEGAL_INDICES
_TERMINAL = b.TERMINAL_LIST
_WINNER = b.WINNER_LIST


@dataclass(frozen=True)
class TrainConfig:
    """Hyper-parameters; the defaults are the paper's (Table "Parameters for the RL learning")."""

    algo: str = "ql"
    episodes: int = 50_000
    seed: int = 0
    alpha: float = 0.2
    gamma: float = 0.9
    epsilon: float = 0.3
    reward_win: float = 1.0
    reward_loss: float = -1.0
    reward_draw_first: float = 0.1
    reward_draw_second: float = 0.5
    opponent: str = "random"
    first_mover: str = "alternate"  # who opens each episode: alternate | learner | opponent | random
    # "constant": every update uses alpha (the paper). "visits": the k-th update of a pair (s, a)
    # in this run uses max(alpha, 1/k), a sample average floored at alpha (QL and SARSA only).
    alpha_mode: str = "constant"
    # Which side learns: "drones" or "human" (one learner against `opponent`), or "both" (self-play,
    # the same as opponent "self"). The game is symmetric apart from who opens, so a learner of the
    # human side is the same computation with its pieces as digit 1; its table is read with roles
    # swapped, which is how the "rl" strategy plays the human side.
    side: str = "drones"

    def check(self) -> None:
        if self.algo not in ALGORITHMS:
            raise InputError(f"algorithm '{self.algo}' is not one of {', '.join(ALGORITHMS)}")
        if self.episodes < 0:
            raise InputError(f"episodes must be >= 0, got {self.episodes}")
        if not 0.0 < self.alpha <= 1.0:
            raise InputError(f"learning rate alpha must be in (0, 1], got {self.alpha}")
        if not 0.0 <= self.gamma <= 1.0:
            raise InputError(f"discount gamma must be in [0, 1], got {self.gamma}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise InputError(f"epsilon must be in [0, 1], got {self.epsilon}")
        if self.first_mover not in FIRST_MOVER_MODES:
            raise InputError(f"first mover '{self.first_mover}' is not one of {', '.join(FIRST_MOVER_MODES)}")
        if self.side not in SIDES:
            raise InputError(f"side '{self.side}' is not one of {', '.join(SIDES)}")
        if self.alpha_mode not in ("constant", "visits"):
            raise InputError(f"alpha mode '{self.alpha_mode}' is not 'constant' or 'visits'")
        parse_opponent(self.opponent)


@dataclass
class TrainResult:
    """A trained table and what happened while learning (rewards are the learner's, per episode)."""

    config: TrainConfig
    table: list[list[float]] | list[float]  # Q rows, or V over afterstate codes for "sv"
    rewards: array[float]  # learner's reward of each episode (self-play: the side that opens when first_mover
    # says the learner opens, i.e. "the drones" alternate between opening and answering)
    outcomes: array[int]  # +1 learner won, 0 draw, -1 learner lost (same side as rewards)
    train_seconds: float
    phases: list[dict[str, object]] = field(default_factory=list)

    def q_array(self) -> np.ndarray:
        """The table in the policy-file layout (19683, 9), float64; illegal entries 0."""
        if self.config.algo != "sv":
            return np.array(self.table, dtype=np.float64)
        return afterstate_to_q(self.table)  # type: ignore[arg-type]

    def summary(self, points: int = 50) -> dict[str, object]:
        return reward_summary(self.rewards, self.outcomes, points=points)

    def recipe(self) -> dict[str, object]:
        """Every parameter of the run, phase by phase: what a policy file records as `recipe`.

        Per phase: opponent, episodes, seed, epsilon, alpha and alpha_mode ("constant": alpha on every
        update; "visits": max(alpha, 1/k) on the k-th update of a pair), first_mover, side and
        first_episode (where "alternate" counts from). Shared: algorithm, gamma and the rewards."""
        c = self.config
        phases = self.phases or [phase_parameters(c, 0)]
        return {
            "algorithm": c.algo,
            "gamma": c.gamma,
            "reward_win": c.reward_win,
            "reward_loss": c.reward_loss,
            "reward_draw_first": c.reward_draw_first,
            "reward_draw_second": c.reward_draw_second,
            "phases": [{k: p[k] for k in _PHASE_KEYS} for p in phases],
        }

    def metadata(self, opponent: str | None = None) -> dict[str, object]:
        c = self.config
        return {
            "format_version": FORMAT_VERSION,
            "algorithm": c.algo,
            "episodes": len(self.rewards),
            "alpha": c.alpha,
            "gamma": c.gamma,
            "epsilon": c.epsilon,
            "reward_win": c.reward_win,
            "reward_loss": c.reward_loss,
            "reward_draw_first": c.reward_draw_first,
            "reward_draw_second": c.reward_draw_second,
            "seed": c.seed,
            "opponent": opponent if opponent is not None else ("self" if c.side == "both" else c.opponent),
            "recipe": json.dumps(self.recipe(), sort_keys=True),
        }


_PHASE_KEYS = (
    "opponent",
    "episodes",
    "seed",
    "epsilon",
    "alpha",
    "alpha_mode",
    "rate",
    "first_mover",
    "side",
    "first_episode",
)


def phase_parameters(config: TrainConfig, first_episode: int) -> dict[str, object]:
    return {
        "opponent": "self" if config.side == "both" else config.opponent,
        "episodes": config.episodes,
        "seed": config.seed,
        "epsilon": config.epsilon,
        "alpha": config.alpha,
        "alpha_mode": config.alpha_mode,
        "rate": (
            f"max({config.alpha:g}, 1/k) for the k-th update of a pair"
            if config.alpha_mode == "visits"
            else f"{config.alpha:g} on every update"
        ),
        "first_mover": config.first_mover,
        "side": config.side,
        "first_episode": first_episode,
    }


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


def afterstate_to_q(values: Sequence[float]) -> np.ndarray:
    """q[s, a] = V(s + a), the afterstate value, on legal moves; 0 elsewhere."""
    v = np.asarray(values, dtype=np.float64)
    child = np.arange(b.N_CODES)[:, None] + np.array(_P1)[None, :]
    child = np.where(b.LEGAL_MASK, child, 0)
    return np.where(b.LEGAL_MASK, v[child], 0.0)


def new_q_table(initial: float = 0.0) -> list[list[float]]:
    return [[initial] * b.N_CELLS for _ in range(b.N_CODES)]


def new_v_table(config: TrainConfig, initial: float = 0.0) -> list[float]:
    """Afterstate values; finished afterstates of the learner hold their fixed reward."""
    values = [initial] * b.N_CODES
    for code in np.flatnonzero(b.TERMINAL).tolist():
        if b.WINNER_LIST[code] == b.DRONE:
            values[code] = config.reward_win
        elif b.WINNER_LIST[code] == b.HUMAN:
            values[code] = config.reward_loss
        elif b.COUNT_DRONE[code] > b.COUNT_HUMAN[code]:
            values[code] = config.reward_draw_first  # the learner filled the board: it opened
        else:
            values[code] = config.reward_draw_second
    return values


def _first_flags(mode: str, episodes: int, rng: random.Random, offset: int) -> list[bool]:
    if mode == "alternate":
        return [(offset + k) % 2 == 0 for k in range(episodes)]
    if mode == "learner":
        return [True] * episodes
    if mode == "opponent":
        return [False] * episodes
    return [rng.random() < 0.5 for _ in range(episodes)]


def _opponent_schedule(
    mix: OpponentMix, episodes: int, rng: random.Random, seed: int
) -> list[Callable[[int], int] | None]:
    movers = [make_move_function(t, rng, seed + 1 + k) for k, t in enumerate(mix.terms)]
    if len(movers) == 1:
        return movers * episodes
    weights = [t.weight for t in mix.terms]
    return rng.choices(movers, weights=weights, k=episodes)


def train(
    config: TrainConfig,
    *,
    table: list[list[float]] | list[float] | None = None,
    progress: Progress | None = None,
    episode_offset: int = 0,
) -> TrainResult:
    """Run `config.episodes` episodes; continue from `table` if given (it is updated in place)."""
    config.check()
    rng = random.Random(config.seed)
    mix = parse_opponent("self" if config.side == "both" else config.opponent)
    if config.alpha_mode == "visits" and (config.algo == "sv" or mix.is_self_play):
        raise InputError(
            "the visit-count learning rate is for QL and SARSA against an opponent, not sv or self-play"
        )
    if table is None:
        table = new_v_table(config) if config.algo == "sv" else new_q_table()
    firsts = _first_flags(config.first_mover, config.episodes, rng, episode_offset)
    schedule = _opponent_schedule(mix, config.episodes, rng, config.seed)
    rewards = array("d", bytes(8 * config.episodes))
    outcomes = array("b", bytes(config.episodes))
    counts = [[0] * b.N_CELLS for _ in range(b.N_CODES)] if config.alpha_mode == "visits" else []
    rule = make_rule(config, table, rng.random, counts)
    start = time.perf_counter()
    chunk = max(1, min(config.episodes, 1000))
    done = 0
    while done < config.episodes:
        n = min(chunk, config.episodes - done)
        sl = slice(done, done + n)
        _run_episodes(
            config,
            rule,
            firsts=firsts[sl],
            opponents=None if mix.is_self_play else schedule[sl],
            rewards=rewards,
            outcomes=outcomes,
            offset=done,
        )
        done += n
        if progress is not None:
            progress(done, config.episodes)
    seconds = time.perf_counter() - start
    return TrainResult(config=config, table=table, rewards=rewards, outcomes=outcomes, train_seconds=seconds)


# An update rule is two functions over the learner's table that keep each side's pending entry
# (its last move, not yet updated) themselves; they are closures, whose variables the hot loop reads
# faster than attributes, and they allocate nothing per move:
#   move(view, side) -> afterstate: choose the epsilon-greedy move on `view` for `side` (0 opens),
#       apply the bootstrapped update of that side's pending entry, keep the move as pending;
#   finish(side, mover_r, other_r): the game ended on `side`'s move; update both sides' pending
#       entries with their final rewards and clear them for the next game.
UpdateRule = tuple[Callable[[int, int], int], Callable[[int, float, float], None]]


def q_rule(
    config: TrainConfig, Q: list[list[float]], rnd: Callable[[], float], counts: list[list[int]] | None = None
) -> UpdateRule:
    """Q-learning (bootstrap from the greedy value) or SARSA (from the move taken). With `counts`
    (visit counts per pair) the k-th update of a pair in this run uses max(alpha, 1/k), the sample
    average floored at alpha; else alpha is constant. Pending: the row and move index per side."""
    legal, p1 = _LEGAL, _P1
    alpha, gamma, eps = config.alpha, config.gamma, config.epsilon
    sarsa = config.algo == "sarsa"
    rows: list[list[float] | None] = [None, None]
    moves = [0, 0]
    views = [0, 0]

    def move(view: int, side: int) -> int:
        acts = legal[view]
        row = Q[view]
        last = rows[side]
        if rnd() < eps:  # explore; the greedy move is looked for only when Q-learning bootstraps
            a = acts[int(rnd() * len(acts))]
            if last is not None:
                nxt = row[a] if sarsa else max(map(row.__getitem__, acts))
                i = moves[side]
                last[i] += alpha * (gamma * nxt - last[i])
        else:
            a = max(acts, key=row.__getitem__)
            if last is not None:
                i = moves[side]
                last[i] += alpha * (gamma * row[a] - last[i])
        rows[side] = row
        moves[side] = a
        return view + p1[a]

    def finish(side: int, mover_r: float, other_r: float) -> None:
        row = rows[side]  # None when an opponent's move ended the game
        if row is not None:
            i = moves[side]
            row[i] += alpha * (mover_r - row[i])
        row = rows[1 - side]
        if row is not None:
            i = moves[1 - side]
            row[i] += alpha * (other_r - row[i])
        rows[0] = rows[1] = None

    if counts is None:
        return move, finish
    floor = alpha

    def move_visits(view: int, side: int) -> int:
        acts = legal[view]
        row = Q[view]
        if rnd() < eps:
            a = acts[int(rnd() * len(acts))]
            nxt = row[a] if sarsa else max(map(row.__getitem__, acts))
        else:
            a = max(acts, key=row.__getitem__)
            nxt = row[a]
        last = rows[side]
        if last is not None:
            i = moves[side]
            n_row = counts[views[side]]
            n = n_row[i] + 1
            n_row[i] = n
            rate = 1.0 / n if n * floor < 1.0 else floor
            last[i] += rate * (gamma * nxt - last[i])
        rows[side] = row
        moves[side] = a
        views[side] = view
        return view + p1[a]

    def finish_visits(side: int, mover_r: float, other_r: float) -> None:
        for who, r in ((side, mover_r), (1 - side, other_r)):
            row = rows[who]
            if row is not None:
                i = moves[who]
                n_row = counts[views[who]]
                n = n_row[i] + 1
                n_row[i] = n
                rate = 1.0 / n if n * floor < 1.0 else floor
                row[i] += rate * (r - row[i])
        rows[0] = rows[1] = None

    return move_visits, finish_visits


def afterstate_rule(config: TrainConfig, V: list[float], rnd: Callable[[], float]) -> UpdateRule:
    """State values over afterstates: the move with the largest V of the resulting board (ties to
    the lowest cell). Pending: each side's last afterstate code (-1: none). A finished afterstate
    holds its reward and is never updated, so only the side that did not end the game learns then."""
    legal, p1 = _LEGAL, _P1
    alpha, gamma, eps = config.alpha, config.gamma, config.epsilon
    pending = [-1, -1]

    def move(view: int, side: int) -> int:
        acts = legal[view]
        if rnd() < eps:
            after = view + p1[acts[int(rnd() * len(acts))]]
        else:
            best_v = -1e300
            after = -1
            for a in acts:
                c = view + p1[a]
                v = V[c]
                if v > best_v:
                    best_v = v
                    after = c
        last = pending[side]
        if last >= 0:
            V[last] += alpha * (gamma * V[after] - V[last])
        pending[side] = after
        return after

    def finish(side: int, mover_r: float, other_r: float) -> None:
        last = pending[1 - side]  # the mover's afterstate is finished: it holds its reward
        if last >= 0:
            V[last] += alpha * (other_r - V[last])
        pending[0] = pending[1] = -1

    return move, finish


def make_rule(
    config: TrainConfig,
    table: list[list[float]] | list[float],
    rnd: Callable[[], float],
    counts: list[list[int]],
) -> UpdateRule:
    """The update rule of `config`: afterstate values for "sv", else Q / SARSA, visit-count or not."""
    if config.algo == "sv":
        return afterstate_rule(config, table, rnd)  # type: ignore[arg-type]
    return q_rule(config, table, rnd, counts if config.alpha_mode == "visits" else None)  # type: ignore[arg-type]


def _run_episodes(
    config: TrainConfig,
    rule: UpdateRule,
    *,
    firsts: list[bool],
    opponents: list[Callable[[int], int] | None] | None,
    rewards: array[float],
    outcomes: array[int],
    offset: int,
) -> None:
    """The episode loop of every learner: sides take turns from the empty board until it ends.

    Side 0 opens. The board is kept in the view of the side to move (its pieces digit 1), so one
    rule serves both sides of self-play (`opponents` None: both sides are the learner, one table);
    against an opponent the learner is side 0 when `firsts[k]`, and the opponent's move function
    sees the board in its own view too. The recorded side ("the drones") is side 0 when `firsts[k]`,
    else side 1.
    """
    terminal = _TERMINAL
    winner = _WINNER
    swap = _SWAP
    p1 = _P1
    move, finish = rule
    r_win, r_loss = config.reward_win, config.reward_loss
    r_first, r_second = config.reward_draw_first, config.reward_draw_second
    for k, first in enumerate(firsts):
        tracked = 0 if first else 1
        opp = None if opponents is None else opponents[k]
        rule_0 = opp is None or first  # side 0 (who opens) plays by the rule
        rule_1 = opp is None or not first
        view = 0
        # two plies per pass, side 0 then side 1, so no side bookkeeping per ply
        while True:
            after = move(view, 0) if rule_0 else view + p1[opp(view)]  # type: ignore[misc]
            if terminal[after]:
                side = 0
                break
            view = swap[after]
            after = move(view, 1) if rule_1 else view + p1[opp(view)]  # type: ignore[misc]
            if terminal[after]:
                side = 1
                break
            view = swap[after]
        won = winner[after] == 1
        mover_r = r_win if won else (r_first if side == 0 else r_second)
        other_r = r_loss if won else (r_second if side == 0 else r_first)
        finish(side, mover_r, other_r)
        rewards[offset + k] = mover_r if side == tracked else other_r
        outcomes[offset + k] = (1 if side == tracked else -1) if won else 0
