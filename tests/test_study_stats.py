"""The study's statistics against values worked by hand, and against their definitions computed
independently (numpy least squares and expected counts) on random data."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sps

from swarmplay_rt.study.stats import (
    anova_two_way,
    chi2_independence,
    describe,
    repeated_lines,
    study_statistics,
)

T_975_3 = 3.182446305284263  # Student t, 97.5th percentile, 3 degrees of freedom (printed tables: 3.182)


def _line(i: int, strategy: str, first_mover: str, excitement: int, experience: str | None) -> dict[str, Any]:
    return {
        "survey_version": 1,
        "t": f"2026-05-01T10:00:{i:02d}.000Z",
        "game": i + 1,
        "strategy": strategy,
        "first_mover": first_mover,
        "outcome": "draw",
        "experience": experience,
        "answers": {"excitement": excitement},
    }


# A balanced 2 x 2 design, two answers per cell:
#   rl/drones 5 5, rl/human 4 5, ib/drones 3 4, ib/human 2 3.
HAND = [
    _line(0, "rl", "drones", 5, "never"),
    _line(1, "rl", "drones", 5, "never"),
    _line(2, "rl", "human", 4, "regular"),
    _line(3, "rl", "human", 5, "regular"),
    _line(4, "ib", "drones", 3, "several"),
    _line(5, "ib", "drones", 4, None),
    _line(6, "ib", "human", 2, "several"),
    _line(7, "ib", "human", 3, None),
]


def test_descriptives_worked_by_hand() -> None:
    result = study_statistics(HAND)["metrics"]["excitement"]["by_strategy"]
    rl, ib = result["rl"], result["ib"]
    # rl 5 5 4 5: mean 4.75; squared deviations 3 x 0.0625 + 0.5625 = 0.75, / 3 -> sd 0.5.
    assert rl["n"] == 4 and rl["mean"] == pytest.approx(4.75) and rl["sd"] == pytest.approx(0.5)
    half = T_975_3 * 0.5 / 2
    assert rl["ci95"] == pytest.approx([4.75 - half, 4.75 + half])  # 3.954 .. 5.546
    assert rl["counts"] == [0, 0, 0, 1, 3]
    # ib 3 4 2 3: mean 3, squared deviations 0 + 1 + 1 + 0 = 2, / 3 -> sd sqrt(2/3).
    assert ib["mean"] == pytest.approx(3.0) and ib["sd"] == pytest.approx(math.sqrt(2 / 3))
    assert ib["ci95"] == pytest.approx(
        [3 - T_975_3 * math.sqrt(2 / 3) / 2, 3 + T_975_3 * math.sqrt(2 / 3) / 2]
    )
    assert ib["counts"] == [0, 1, 2, 1, 0]


def test_chi2_strategy_worked_by_hand() -> None:
    # rl 0 0 0 1 3, ib 0 1 2 1 0 -> answer 1 dropped; expected per row 0.5 1 1 1.5;
    # each row contributes 0.5 + 1 + 0 + 1.5 = 3 -> chi2 6, dof (2-1)(4-1) = 3, p = 0.1116.
    chi = study_statistics(HAND)["metrics"]["excitement"]["chi2_strategy"]
    assert chi["chi2"] == pytest.approx(6.0)
    assert chi["dof"] == 3
    assert chi["p"] == pytest.approx(0.11161, abs=1e-5)


def test_chi2_experience_without_continuity_correction() -> None:
    # rl: never 5 5, regular 4 5 -> columns 4, 5: never 0 2, regular 1 1; expected 0.5 1.5 per row;
    # chi2 = 2 x (0.25/0.5 + 0.25/1.5) = 4/3, dof 1 (Yates' correction would give 0.083).
    by_experience = study_statistics(HAND)["chi2_experience"]
    rl = by_experience["rl"]["excitement"]
    assert rl["chi2"] == pytest.approx(4 / 3)
    assert rl["dof"] == 1
    assert rl["p"] == pytest.approx(0.24821, abs=1e-5)
    # ib: lines without experience are left out; only "several" is left: less than 2 x 2.
    assert by_experience["ib"]["excitement"] == {"chi2": None, "p": None, "dof": 0}
    assert by_experience["rl"]["turing"] == {"chi2": None, "p": None, "dof": 0}


def test_anova_worked_by_hand() -> None:
    # Grand mean 3.875. SS strategy = 8 x 0.875^2 = 6.125; SS first mover = 8 x 0.375^2 = 1.125;
    # cells 5, 4.5, 3.5, 2.5 -> SS cells 7.375 -> SS interaction 0.125; within 4 x... = 1.5 on 4 df,
    # mean square 0.375. F = 16.33, 3.0, 0.333 on (1, 4) df.
    anova = study_statistics(HAND)["metrics"]["excitement"]["anova"]
    assert anova["strategy"]["F"] == pytest.approx(6.125 / 0.375)
    assert anova["first_mover"]["F"] == pytest.approx(3.0)
    assert anova["interaction"]["F"] == pytest.approx(0.125 / 0.375)
    # p of F(1, 4) = p of a two-sided t on 4 df at sqrt(F); t(0.975, 4) = 2.776 so F = 7.71 is p 0.05.
    assert anova["first_mover"]["p"] == pytest.approx(2 * sps.t.sf(math.sqrt(3.0), 4))
    assert anova["strategy"]["p"] < 0.05 < anova["first_mover"]["p"]


def test_json_shape_and_counts() -> None:
    result = study_statistics(HAND)
    assert result["participants"] == 8 and result["answers"] == 8
    assert set(result["metrics"]) == {
        "excitement",
        "engagement",
        "latency",
        "challenge",
        "tiredness",
        "stress",
        "turing",
    }
    # A question nobody answered: n 0 and nothing computed.
    turing = result["metrics"]["turing"]
    assert turing["by_strategy"]["rl"] == {"n": 0, "mean": None, "sd": None, "ci95": None, "counts": [0] * 5}
    assert turing["chi2_strategy"]["chi2"] is None
    assert turing["anova"]["strategy"] == {"F": None, "p": None}


def test_one_submission_for_two_games_is_one_participant() -> None:
    lines = [
        _line(0, "rl", "drones", 5, None),
        _line(0, "rl", "human", 5, None),
        _line(1, "ib", "drones", 3, None),
    ]
    lines[1]["game"] = 2
    result = study_statistics(lines)
    assert result["participants"] == 2 and result["answers"] == 3
    # The respondent's answer counts once in the descriptives, as in the paper (n = respondents).
    excitement = result["metrics"]["excitement"]
    assert excitement["by_strategy"]["rl"]["n"] == 1 and excitement["by_strategy"]["rl"]["counts"] == [
        0,
        0,
        0,
        0,
        1,
    ]
    assert repeated_lines(lines) == 1


def test_the_anova_takes_every_game_and_the_descriptives_every_respondent() -> None:
    # Each HAND line answered twice more, for two further games with the other first mover.
    lines = []
    for line in HAND:
        lines.append(line)
        again = dict(line, game=line["game"] + 100)
        lines.append(again)
    result = study_statistics(lines)["metrics"]["excitement"]
    assert result["by_strategy"]["rl"]["n"] == 4  # as without the repeats
    assert (
        result["by_strategy"]["rl"]["ci95"]
        == study_statistics(HAND)["metrics"]["excitement"]["by_strategy"]["rl"]["ci95"]
    )
    assert result["chi2_strategy"] == study_statistics(HAND)["metrics"]["excitement"]["chi2_strategy"]
    # The ANOVA sees 16 lines: the same sums of squares doubled, residual df 12 instead of 4.
    assert result["anova"]["strategy"]["F"] == pytest.approx((2 * 6.125) / (2 * 1.5 / 12))


def test_describe_small_samples() -> None:
    assert describe([4]) == {"n": 1, "mean": 4.0, "sd": None, "ci95": None, "counts": [0, 0, 0, 1, 0]}


def test_anova_with_an_empty_cell_reports_no_interaction() -> None:
    rows = [
        ("rl", "drones", 5),
        ("rl", "drones", 4),
        ("ib", "drones", 3),
        ("ib", "human", 2),
        ("ib", "human", 3),
    ]
    anova = anova_two_way(rows)
    assert anova["interaction"] == {"F": None, "p": None}
    assert anova["strategy"]["F"] is not None


def _rss(design: np.ndarray, y: np.ndarray) -> tuple[float, int]:
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    rank = int(np.linalg.matrix_rank(design))
    return float(np.sum((y - design @ coef) ** 2)), rank


def _anova_by_definition(rows: list[tuple[str, str, int]]) -> dict[str, float]:
    """Type II sums of squares by comparing least-squares fits (one contrast column per factor)."""
    y = np.array([r[2] for r in rows], dtype=float)
    a = np.array([1.0 if r[0] == "ib" else 0.0 for r in rows])
    b = np.array([1.0 if r[1] == "human" else 0.0 for r in rows])
    one = np.ones_like(y)
    rss_a, _ = _rss(np.column_stack([one, a]), y)
    rss_b, _ = _rss(np.column_stack([one, b]), y)
    rss_ab, _ = _rss(np.column_stack([one, a, b]), y)
    rss_full, rank = _rss(np.column_stack([one, a, b, a * b]), y)
    mse = rss_full / (len(y) - rank)
    return {
        "strategy": (rss_b - rss_ab) / mse,
        "first_mover": (rss_a - rss_ab) / mse,
        "interaction": (rss_ab - rss_full) / mse,
    }


cell_answers = st.lists(st.integers(1, 5), min_size=2, max_size=6)


@settings(max_examples=40, deadline=None)
@given(cell_answers, cell_answers, cell_answers, cell_answers)
def test_anova_matches_the_definition_on_unbalanced_data(
    rl_d: list[int], rl_h: list[int], ib_d: list[int], ib_h: list[int]
) -> None:
    rows = (
        [("rl", "drones", v) for v in rl_d]
        + [("rl", "human", v) for v in rl_h]
        + [("ib", "drones", v) for v in ib_d]
        + [("ib", "human", v) for v in ib_h]
    )
    got = anova_two_way(rows)
    expected = _anova_by_definition(rows)
    y = np.array([r[2] for r in rows], dtype=float)
    cells = [rl_d, rl_h, ib_d, ib_h]
    within = sum(float(np.sum((np.array(c, dtype=float) - np.mean(c)) ** 2)) for c in cells)
    total = float(np.sum((y - y.mean()) ** 2))
    if within <= 1e-9 * max(total, 1.0) or got["strategy"]["F"] is None:
        # Every answer the same, or no residual variance within the cells (F is then a ratio of
        # rounding errors): nothing to compare.
        return
    df_resid = len(rows) - 4
    for term, f_value in expected.items():
        assert got[term]["F"] == pytest.approx(f_value, rel=1e-6, abs=1e-9)
        assert got[term]["p"] == pytest.approx(sps.f.sf(f_value, 1, df_resid), rel=1e-6, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.integers(0, 6), min_size=5, max_size=5), min_size=2, max_size=3))
def test_chi2_matches_the_definition(table: list[list[int]]) -> None:
    got = chi2_independence(table)
    counts = np.array(table, dtype=float)
    counts = counts[counts.sum(axis=1) > 0]
    counts = counts[:, counts.sum(axis=0) > 0] if counts.size else counts
    if counts.shape[0] < 2 or counts.shape[1] < 2:
        assert got == {"chi2": None, "p": None, "dof": 0}
        return
    expected = np.outer(counts.sum(axis=1), counts.sum(axis=0)) / counts.sum()
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    dof = (counts.shape[0] - 1) * (counts.shape[1] - 1)
    assert got["dof"] == dof
    assert got["chi2"] == pytest.approx(chi2)
    assert got["p"] == pytest.approx(sps.chi2.sf(chi2, dof))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(1, 5), min_size=2, max_size=30))
def test_describe_matches_the_definition(values: list[int]) -> None:
    got = describe(values)
    n = len(values)
    mean = sum(values) / n
    sd = float(np.std(values, ddof=1))
    half = sps.t.ppf(0.975, n - 1) * sd / math.sqrt(n)
    assert got["mean"] == pytest.approx(mean)
    assert got["sd"] == pytest.approx(sd)
    assert got["ci95"] == pytest.approx([mean - half, mean + half])
    assert sum(got["counts"]) == n
