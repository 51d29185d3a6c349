"""The statistics of `swarmplay study`, exactly as the contracts of docs/ARCHITECTURE.md defines them.

A participant who played N games answers once, and the answers are written once per game (lines
sharing `t`). The descriptives and the chi-square tests count each answer once: one observation per
submission (the lines of one `t` with the same strategy, experience and answers), so n is the number
of respondents as in the paper (10 per group, not 20), and no answer is counted twice. The ANOVA
needs the first mover, a property of a game, so it takes every line; when a submission covers
several games its lines repeat one answer (`repeated_lines`; the text warns).
`participants` counts submissions (distinct `t`), `answers` the lines.
- per metric and strategy: n, mean, sd (ddof 1), ci95 = mean +- t(0.975, n-1) sd / sqrt(n) and the
  counts of answers 1..5 (sd and ci95 null below two answers, mean null with none);
- chi2_strategy: chi-square test of independence without continuity correction on the
  strategies x answers 1..5 table, all-zero answer columns dropped (and a strategy with no answer to
  the metric: an all-zero row has no expected counts); null below a 2 x 2 table;
- anova: two-way ANOVA, type II sums of squares, `answer ~ C(strategy) * C(first_mover)` by ordinary
  least squares (statsmodels). A term is null where the data cannot estimate it: a factor with one
  level, no residual degrees of freedom, or (for the interaction) an empty strategy x first mover
  cell, where the main effects come from the additive model;
- chi2_experience: the chi-square test above on experience x answers within each strategy (lines
  without experience left out).
scipy and statsmodels are imported here only, so the rest of the product never needs them.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from swarmplay_rt.study.questions import EXPERIENCE, METRICS, SCALE

STRATEGY_ORDER = ("rl", "ib", "minimax", "adaptive", "random")
FIRST_MOVERS = ("drones", "human")

Stat = dict[str, Any]


def _finite(value: Any) -> float | None:
    number = float(value)
    return number if math.isfinite(number) else None


def strategies_of(records: Iterable[Mapping[str, Any]]) -> list[str]:
    """The strategies present, the paper's first (rl, ib), then the others by name."""
    present = {str(r["strategy"]) for r in records}
    return [s for s in STRATEGY_ORDER if s in present] + sorted(present - set(STRATEGY_ORDER))


def describe(values: Sequence[int]) -> Stat:
    """n, mean, sd (ddof 1), ci95 (Student t) and the counts of answers 1..5."""
    from scipy import stats

    n = len(values)
    counts = [sum(1 for v in values if v == level) for level in SCALE]
    if n == 0:
        return {"n": 0, "mean": None, "sd": None, "ci95": None, "counts": counts}
    mean = sum(values) / n
    if n < 2:
        return {"n": n, "mean": mean, "sd": None, "ci95": None, "counts": counts}
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return {"n": n, "mean": mean, "sd": sd, "ci95": [mean - half, mean + half], "counts": counts}


def chi2_independence(table: Sequence[Sequence[int]]) -> Stat:
    """Chi-square test of independence (no continuity correction) on a count table, all-zero
    columns and rows dropped; chi2 and p null, dof 0, when less than a 2 x 2 table is left."""
    from scipy import stats

    rows = [list(row) for row in table if any(row)]
    keep = [j for j in range(len(rows[0]) if rows else 0) if any(row[j] for row in rows)]
    rows = [[row[j] for j in keep] for row in rows]
    if len(rows) < 2 or len(keep) < 2:
        return {"chi2": None, "p": None, "dof": 0}
    result = stats.chi2_contingency(rows, correction=False)
    return {"chi2": _finite(result.statistic), "p": _finite(result.pvalue), "dof": int(result.dof)}


def _answer_table(
    records: Sequence[Mapping[str, Any]], metric: str, key: str, levels: Sequence[Any]
) -> list[list[int]]:
    table = [[0] * len(SCALE) for _ in levels]
    index = {level: i for i, level in enumerate(levels)}
    for r in records:
        answer = r["answers"].get(metric)
        if answer is not None and r[key] in index:
            table[index[r[key]]][answer - 1] += 1
    return table


_NULL_ANOVA: Stat = {"F": None, "p": None}


def anova_two_way(rows: Sequence[tuple[str, str, int]]) -> dict[str, Stat]:
    """Type II two-way ANOVA of (strategy, first_mover, answer) rows, OLS (see module docstring)."""
    import pandas as pd
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    result = {
        "strategy": dict(_NULL_ANOVA),
        "first_mover": dict(_NULL_ANOVA),
        "interaction": dict(_NULL_ANOVA),
    }
    frame = pd.DataFrame(rows, columns=["strategy", "first_mover", "answer"])
    if frame.empty or frame["strategy"].nunique() < 2 or frame["first_mover"].nunique() < 2:
        return result
    cells = frame.groupby(["strategy", "first_mover"]).size()
    full = len(cells) == frame["strategy"].nunique() * frame["first_mover"].nunique()
    formula = "answer ~ C(strategy) * C(first_mover)" if full else "answer ~ C(strategy) + C(first_mover)"
    frame["answer"] = frame["answer"].astype(float)
    with warnings.catch_warnings():
        # A perfect fit (no residual variance) divides by zero; the F is then null, not a warning.
        warnings.simplefilter("ignore", RuntimeWarning)
        model = smf.ols(formula, data=frame).fit()
        if model.df_resid <= 0:
            return result
        table = anova_lm(model, typ=2)
    terms = {"strategy": "C(strategy)", "first_mover": "C(first_mover)"}
    if full:
        terms["interaction"] = "C(strategy):C(first_mover)"
    for name, term in terms.items():
        result[name] = {"F": _finite(table.loc[term, "F"]), "p": _finite(table.loc[term, "PR(>F)"])}
    return result


def participants(records: Iterable[Mapping[str, Any]]) -> int:
    """Submissions: the lines of one participant's answers share their `t`."""
    return len({r["t"] for r in records})


def _key(record: Mapping[str, Any]) -> tuple[Any, ...]:
    return (record["t"], record["strategy"], record["experience"], tuple(sorted(record["answers"].items())))


def repeated_lines(records: Sequence[Mapping[str, Any]]) -> int:
    """Lines that repeat a submission's answers for a further game of the same participant."""
    return len(records) - len(observations(records))


def observations(records: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """One line per submission: the first of the lines that share t, strategy, experience, answers."""
    seen: set[tuple[Any, ...]] = set()
    kept = []
    for record in records:
        key = _key(record)
        if key not in seen:
            seen.add(key)
            kept.append(record)
    return kept


def study_statistics(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The `swarmplay study --json` object (a fixed contract) of checked survey records."""
    strategies = strategies_of(records)
    once = observations(records)
    metrics: dict[str, Any] = {}
    for metric in METRICS:
        answered = [r for r in once if metric in r["answers"]]
        every_line = [r for r in records if metric in r["answers"]]
        by_strategy = {
            s: describe([r["answers"][metric] for r in answered if r["strategy"] == s]) for s in strategies
        }
        metrics[metric] = {
            "by_strategy": by_strategy,
            "chi2_strategy": chi2_independence(_answer_table(answered, metric, "strategy", strategies)),
            "anova": anova_two_way(
                [(str(r["strategy"]), str(r["first_mover"]), int(r["answers"][metric])) for r in every_line]
            ),
        }
    chi2_experience = {
        s: {
            metric: chi2_independence(
                _answer_table([r for r in once if r["strategy"] == s], metric, "experience", EXPERIENCE)
            )
            for metric in METRICS
        }
        for s in strategies
    }
    return {
        "participants": participants(records),
        "answers": len(records),
        "metrics": metrics,
        "chi2_experience": chi2_experience,
    }
