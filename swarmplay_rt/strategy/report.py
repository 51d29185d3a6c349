"""The guarantees report of a policy: exhaustive adversary and exact expectations (`swarmplay eval`)."""

from __future__ import annotations

from typing import Any

from swarmplay_rt.strategy.evaluate import (
    FirstMover,
    exhaustive_adversary,
    outcome_probabilities,
    shipping_verdict,
    uniform_random,
)
from swarmplay_rt.strategy.improved_basic import ImprovedBasic
from swarmplay_rt.strategy.minimax import MinimaxStrategy
from swarmplay_rt.strategy.policy import Policy, recipe_of
from swarmplay_rt.strategy.simple import PolicyStrategy

FIRST_MOVERS: tuple[FirstMover, ...] = ("drones", "human")


def policy_report(policy: Policy) -> dict[str, object]:
    """Exhaustive adversary and exact outcome probabilities of the policy's greedy play as the drones,
    against a uniformly random human, Improved Basic and minimax, for both first movers."""
    drones = PolicyStrategy(policy)
    ib = ImprovedBasic(seed=0)
    perfect = MinimaxStrategy()
    report: dict[str, object] = {
        "source": policy.source,
        "metadata": dict(policy.metadata),
        "recipe": recipe_of(policy),
    }
    adversary = {}
    for opponent_name, opponent in (
        ("random", uniform_random),
        ("ib", ib.distribution),
        ("minimax", perfect.distribution),
    ):
        report[f"vs_{opponent_name}"] = {
            fm: outcome_probabilities(drones.distribution, opponent, fm).as_dict() for fm in FIRST_MOVERS
        }
    for fm in FIRST_MOVERS:
        adversary[fm] = exhaustive_adversary(drones.choose, fm).as_dict()
    report["adversary"] = adversary
    report["never_loses"] = not any(a["human_can_force_win"] for a in adversary.values())
    verdict = shipping_verdict(policy.q, episodes=int(policy.metadata["episodes"]))  # type: ignore[call-overload]
    report["fit_to_ship"] = verdict.ok
    report["verdict"] = verdict.reason or "fit to ship"
    reference = {
        fm: outcome_probabilities(perfect.distribution, uniform_random, fm).as_dict() for fm in FIRST_MOVERS
    }
    report["minimax_vs_random"] = reference
    return report


def format_report(report: dict[str, object]) -> str:
    meta: dict[str, object] = report["metadata"]  # type: ignore[assignment]
    lines = [
        f"policy {report['source']} ({meta['algorithm']}, {meta['episodes']} episodes, seed {meta['seed']})"
    ]
    lines.extend(format_recipe(report.get("recipe")))  # type: ignore[arg-type]
    adversary = report["adversary"]
    for fm in FIRST_MOVERS:
        a = adversary[fm]  # type: ignore[index]
        lines.append(
            f"  {fm} first: human can force a win: {'YES' if a['human_can_force_win'] else 'no'}; "
            f"losing lines {a['losing_lines']} of {a['total_lines']}"
        )
    for opponent in ("random", "ib", "minimax"):
        for fm in FIRST_MOVERS:
            p = report[f"vs_{opponent}"][fm]  # type: ignore[index]
            lines.append(
                f"  vs {opponent:7s} {fm:6s} first: win {p['drones']:.2%}  draw {p['draw']:.2%}  "
                f"loss {p['human']:.2%}"
            )
    lines.append(f"  never loses: {report['never_loses']}")
    lines.append(f"  verdict: {report['verdict']}")
    return "\n".join(lines) + "\n"


def format_recipe(recipe: dict[str, Any] | None) -> list[str]:
    """The recorded training recipe, one line for the shared settings and one per phase."""
    if recipe is None:
        return ["  recipe: not recorded in this file (written before recipes were recorded)"]
    lines = [
        f"  recipe: {recipe['algorithm']}, gamma {recipe['gamma']:g}, rewards win {recipe['reward_win']:g} "
        f"loss {recipe['reward_loss']:g} draw {recipe['reward_draw_first']:g} moving first / "
        f"{recipe['reward_draw_second']:g} second"
    ]
    for k, p in enumerate(recipe["phases"], start=1):
        lines.append(
            f"  phase {k}: {p['episodes']} episodes vs {p['opponent']}, seed {p['seed']}, epsilon "
            f"{p['epsilon']:g}, rate {p['rate']}, first mover {p['first_mover']}, learner {p['side']}"
        )
    return lines
