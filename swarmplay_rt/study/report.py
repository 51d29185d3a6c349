"""The text of `swarmplay study` (a results paragraph like the paper's, then a table per metric)
and its tidy CSV (one row per survey line and metric, for R or SPSS)."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from typing import Any

from swarmplay_rt.study.questions import LABELS, METRICS

CSV_COLUMNS = (
    "participant",
    "t",
    "game",
    "strategy",
    "first_mover",
    "outcome",
    "experience",
    "metric",
    "answer",
)


def _num(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _p(value: float | None) -> str:
    """ "p = 0.047", "p < 0.001" or "p -"."""
    if value is None:
        return "p -"
    return "p < 0.001" if value < 0.001 else f"p = {value:.3f}"


def _chi(stat: Mapping[str, Any]) -> str:
    if stat["chi2"] is None:
        return "too few answers"
    return f"chi2 = {stat['chi2']:.2f}, {_p(stat['p'])}, dof {stat['dof']}"


def _share(stat: Mapping[str, Any], levels: Sequence[int]) -> float | None:
    if not stat["n"]:
        return None
    return 100.0 * sum(int(stat["counts"][level - 1]) for level in levels) / int(stat["n"])


def format_study(result: Mapping[str, Any], repeated_lines: int = 0) -> str:
    """The results as prose first (the paper's results paragraph), then one table per metric.
    repeated_lines: lines that repeat a submission's answers for a further game (see stats)."""
    metrics = result["metrics"]
    strategies = list(metrics[METRICS[0]]["by_strategy"]) if result["answers"] else []
    if not strategies:
        return "No survey answers.\n"
    names = [s.upper() for s in strategies]
    per = ", ".join(
        f"{name}: {metrics[METRICS[0]]['by_strategy'][s]['n']}"
        for s, name in zip(strategies, names, strict=True)
    )
    paragraphs = [
        f"{result['participants']} participant(s) answered the questionnaire for {result['answers']} game(s) "
        f"(respondents answering excitement: {per}). Every answer is on a 5-point Likert scale; "
        "the means, confidence intervals and chi-square tests count each respondent's answer once."
    ]
    chis = [
        f"{LABELS[m].lower()} ({_chi(metrics[m]['chi2_strategy'])})"
        for m in METRICS
        if metrics[m]["chi2_strategy"]["chi2"] is not None
    ]
    significant = [
        LABELS[m].lower()
        for m in METRICS
        if metrics[m]["chi2_strategy"]["p"] is not None and metrics[m]["chi2_strategy"]["p"] < 0.05
    ]
    if chis:
        verdict = (
            "the answers depend on the strategy for " + ", ".join(significant)
            if significant
            else "no metric's answers depend on the strategy (every p >= 0.05)"
        )
        paragraphs.append(
            "We conducted a chi-square analysis, based on the frequency of answers in each category, "
            f"strategy against answer: {verdict}; " + "; ".join(chis) + "."
        )
    experience = []
    for m in METRICS:
        parts = [
            f"{name}: {_chi(result['chi2_experience'][s][m])}"
            for s, name in zip(strategies, names, strict=True)
            if result["chi2_experience"][s][m]["chi2"] is not None
        ]
        if parts:
            experience.append(f"{LABELS[m].lower()} ({', '.join(parts)})")
    if experience:
        paragraphs.append(
            "The chi-square test of independence of the participants' experience with drones (never, "
            "several times, regularly) and their answers, within each strategy: "
            + "; ".join(experience)
            + "."
        )
    means = []
    for m in METRICS:
        parts = []
        for s, name in zip(strategies, names, strict=True):
            stat = metrics[m]["by_strategy"][s]
            if stat["n"]:
                ci = stat["ci95"]
                ci_text = f", 95% CI ({ci[0]:.2f}, {ci[1]:.2f})" if ci else ""
                top = _share(stat, (5,))
                high = _share(stat, (4, 5))
                parts.append(f"{name} {stat['mean']:.2f}{ci_text}, {top:.0f}% put 5, {high:.0f}% >= 4")
        means.append(f"{LABELS[m]}: mean score " + "; ".join(parts))
    paragraphs.append(". ".join(means) + ".")
    anovas = []
    for m in METRICS:
        a = metrics[m]["anova"]
        if a["strategy"]["F"] is None:
            continue
        text = f"{LABELS[m].lower()} strategy F = {a['strategy']['F']:.2f}, {_p(a['strategy']['p'])}"
        text += f", first mover F = {_num(a['first_mover']['F'])}, {_p(a['first_mover']['p'])}"
        if a["interaction"]["F"] is not None:
            text += f", interaction F = {a['interaction']['F']:.2f}, {_p(a['interaction']['p'])}"
        if a["strategy"]["p"] is not None and a["strategy"]["p"] < 0.05:
            text += " (a statistically significant difference between the strategies)"
        anovas.append(text)
    if anovas:
        caveat = ""
        if repeated_lines:
            caveat = (
                f" Caution: {repeated_lines} of its {result['answers']} lines repeat a participant's one set "
                "of answers for a further game, so its lines are not independent: the strategy's F is "
                "overstated and the first mover cannot show an effect. Ask after every game (--matches 1) "
                "to study the first mover."
            )
        paragraphs.append(
            "The two-way ANOVA (strategy x first mover, type II, one observation per game): "
            + "; ".join(anovas)
            + "."
            + caveat
        )
    lines = [_wrap(p) for p in paragraphs]
    lines.append(_table(metrics, strategies))
    return "\n\n".join(lines) + "\n"


def _wrap(text: str, width: int = 100) -> str:
    import textwrap

    return textwrap.fill(text, width=width)


def _table(metrics: Mapping[str, Any], strategies: Sequence[str]) -> str:
    header = f"{'metric':<14}{'strategy':<9}{'n':>4}{'mean':>7}{'sd':>7}{'95% CI':>16}   counts 1..5"
    rows = [header, "-" * len(header)]
    for m in METRICS:
        for s in strategies:
            stat = metrics[m]["by_strategy"][s]
            ci = stat["ci95"]
            ci_text = f"{ci[0]:.2f}-{ci[1]:.2f}" if ci else "-"
            counts = " ".join(f"{c:>2}" for c in stat["counts"])
            rows.append(
                f"{LABELS[m]:<14}{s.upper():<9}{stat['n']:>4}{_num(stat['mean']):>7}{_num(stat['sd']):>7}"
                f"{ci_text:>16}   {counts}"
            )
    return "\n".join(rows)


def tidy_csv(records: Sequence[Mapping[str, Any]]) -> str:
    """Long format: one row per survey line and answered metric; participant numbers submissions
    (1, 2, ... in the order of their first line)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    numbers: dict[str, int] = {}
    for r in records:
        participant = numbers.setdefault(r["t"], len(numbers) + 1)
        for metric in METRICS:
            if metric in r["answers"]:
                writer.writerow(
                    (
                        participant,
                        r["t"],
                        r["game"],
                        r["strategy"],
                        r["first_mover"],
                        r["outcome"],
                        r["experience"] or "",
                        metric,
                        r["answers"][metric],
                    )
                )
    return out.getvalue()
