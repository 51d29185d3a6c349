"""`swarmplay train`: train a Q-learning, SARSA or state-value table and write a policy file.

Defaults are the paper's (50K episodes, alpha 0.2, gamma 0.9, epsilon 0.3, rewards 1 / -1 / 0.1 or
0.5 for a draw moving first or second). `--curriculum` trains phase after phase on one table (the
recipe of the shipped policy.npz is in `swarmplay_rt.strategy.recipe`). A progress line goes to
standard error when it is a terminal; `--json` prints one JSON object and nothing else.

Shipping safety: `--out` never replaces the shipped policy.npz, or any file holding a table that
never loses, with a table a person can beat (or an untrained one) unless `--force`; the refusal is
one line on standard error, exit 1, and the old file stays as it was. An `--out` whose folder does
not exist is refused before training (exit 2).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

NAME = "train"
HELP = "train a Q-learning, SARSA or state-value tic-tac-toe table and write a policy file"
ORDER = 30


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algo", choices=("ql", "sarsa", "sv"), default="ql", help="learner (default ql)")
    parser.add_argument("--episodes", type=int, default=50_000, help="episodes (games), default 50000")
    parser.add_argument("--seed", type=int, default=0, help="random seed (same seed, same table)")
    parser.add_argument("--out", type=Path, help="write the table as a policy file (.npz)")
    parser.add_argument("--json", action="store_true", help="print a JSON summary only")
    parser.add_argument("--alpha", type=float, default=0.2, help="learning rate (default 0.2)")
    parser.add_argument("--gamma", type=float, default=0.9, help="discount (default 0.9)")
    parser.add_argument("--epsilon", type=float, default=0.3, help="exploration rate (default 0.3)")
    parser.add_argument("--alpha-mode", choices=("constant", "visits"), default="constant")
    parser.add_argument("--reward-win", type=float, default=1.0)
    parser.add_argument("--reward-loss", type=float, default=-1.0)
    parser.add_argument("--reward-draw-first", type=float, default=0.1, help="draw reward moving first")
    parser.add_argument("--reward-draw-second", type=float, default=0.5, help="draw reward moving second")
    parser.add_argument(
        "--opponent",
        default="random",
        help="opponent: random, ib, minimax, self, NAME@SLOPPINESS, mixtures A*W+B*W (default random)",
    )
    parser.add_argument(
        "--first-mover",
        choices=("alternate", "learner", "opponent", "random"),
        default="alternate",
        help="who opens each episode (default alternate)",
    )
    parser.add_argument(
        "--side",
        choices=("drones", "human", "both"),
        default="drones",
        help="which side learns; both = self-play (default drones)",
    )
    parser.add_argument(
        "--curriculum",
        metavar="PHASES",
        help="OPPONENT:EPISODES[:EPSILON[:ALPHA[:ALPHA_MODE]]],... (replaces --opponent/--episodes)",
    )
    parser.add_argument("--float64", action="store_true", help="store q as float64 (default float32)")
    parser.add_argument(
        "--force",
        action="store_true",
        help="write --out even over the shipped policy.npz (or another unbeatable table) with a beatable one",
    )


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from swarmplay_rt.commands import _validate as valid
    from swarmplay_rt.strategy import curriculum, td
    from swarmplay_rt.strategy.policy import save_policy

    valid.seed("--seed", args.seed)
    valid.count("--episodes", args.episodes, 1, 100_000_000)
    for option in ("alpha", "gamma", "epsilon", "reward_win", "reward_loss", "reward_draw_first"):
        valid.number(f"--{option.replace('_', '-')}", getattr(args, option), -1e6, 1e6)
    valid.number("--reward-draw-second", args.reward_draw_second, -1e6, 1e6)

    config = td.TrainConfig(
        algo=args.algo,
        episodes=args.episodes,
        seed=args.seed,
        alpha=args.alpha,
        gamma=args.gamma,
        epsilon=args.epsilon,
        reward_win=args.reward_win,
        reward_loss=args.reward_loss,
        reward_draw_first=args.reward_draw_first,
        reward_draw_second=args.reward_draw_second,
        opponent=args.opponent,
        first_mover=args.first_mover,
        alpha_mode=args.alpha_mode,
        side=args.side,
    )
    config.check()
    if args.out is not None:
        _check_out_path(args.out)
    show = not args.json and sys.stderr.isatty()
    progress = _progress_line if show else None
    if args.curriculum:
        result = curriculum.train_curriculum(
            config, curriculum.parse_curriculum(args.curriculum), progress=progress
        )
    else:
        result = td.train(config, progress=progress)
    if show:
        print(file=sys.stderr)
    summary = result.summary()
    report = {
        "algorithm": result.config.algo,
        "episodes": len(result.rewards),
        "seed": result.config.seed,
        "opponent": result.config.opponent,
        "train_seconds": result.train_seconds,
        "seconds_per_10k_episodes": result.train_seconds * 10_000 / max(1, len(result.rewards)),
        **{k: v for k, v in summary.items() if k != "episodes"},
    }
    if result.phases:
        report["phases"] = result.phases
    if args.out is not None:
        dtype = np.float64 if args.float64 else np.float32
        refusal = None if args.force else _overwrite_refusal(args.out, result.q_array(), len(result.rewards))
        if refusal is not None:
            print(f"swarmplay train: {refusal}", file=sys.stderr)
            return 1
        save_policy(args.out, result.q_array(), result.metadata(), dtype=dtype)
        report["out"] = str(args.out)
    if args.json:
        print(json.dumps(report, sort_keys=True))
    else:
        print(
            f"{report['algorithm']}: {report['episodes']} episodes in {report['train_seconds']:.2f} s "
            f"({report['seconds_per_10k_episodes']:.3f} s per 10K); reward per episode "
            f"{report['reward_per_episode']:.3f}, wins {report['win_rate']:.1%}, "
            f"losses {report['loss_rate']:.1%}" + (f"; wrote {args.out}" if args.out is not None else "")
        )
    return 0


def _check_out_path(out: Path) -> None:
    from swarmplay_rt.errors import InputError

    if out.is_dir():
        raise InputError(f"--out {out}: is a folder; give a file name such as {out / 'policy.npz'}")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"--out {out}: folder {parent} does not exist")


def _overwrite_refusal(out: Path, q: object, episodes: int) -> str | None:
    """Why writing `q` to `out` is refused, or None: the target is the shipped policy file or holds a
    table that never loses, and the new table is beatable or untrained."""
    from swarmplay_rt.errors import InputError
    from swarmplay_rt.strategy.evaluate import shipping_verdict
    from swarmplay_rt.strategy.policy import default_policy_path, load_policy

    target = out.resolve()
    shipped = target == default_policy_path().resolve()
    guarded = shipped
    if not guarded and target.is_file():
        try:
            old = load_policy(target)
        except InputError:
            return None  # an unreadable file holds nothing worth keeping
        guarded = shipping_verdict(old.q, episodes=int(old.metadata["episodes"])).ok  # type: ignore[call-overload]
    if not guarded:
        return None
    verdict = shipping_verdict(q, episodes=episodes)
    if verdict.ok:
        return None
    what = "is the shipped policy file" if shipped else "holds a table that never loses"
    return (
        f"not writing {out}: it {what} and the new table is not fit to ship ({verdict.reason}); "
        "choose another --out, or --force"
    )


def _progress_line(done: int, total: int) -> None:
    if done % 10_000 and done != total:
        return
    print(
        f"\rtraining: {done}/{total} episodes ({done / max(1, total):.0%})",
        end="",
        file=sys.stderr,
        flush=True,
    )
