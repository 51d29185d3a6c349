"""`swarmplay study` end to end: text, JSON contract, CSV, chart, Table II and bad input."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import pytest

from swarmplay_rt.cli import main
from swarmplay_rt.study.questions import METRICS


def _survey(i: int, strategy: str, first_mover: str, answers: dict[str, int], **extra: Any) -> dict[str, Any]:
    line = {
        "survey_version": 1,
        "t": f"2026-05-01T10:{i // 60:02d}:{i % 60:02d}.000Z",
        "game": i + 1,
        "strategy": strategy,
        "first_mover": first_mover,
        "outcome": "draw",
        "experience": "several",
        "answers": answers,
    }
    line.update(extra)
    return line


def _dataset() -> list[dict[str, Any]]:
    lines = []
    for i in range(12):
        strategy = "rl" if i % 2 == 0 else "ib"
        base = 5 if strategy == "rl" else 3
        answers = {m: min(5, base - (i % 3 == 0) + (m == "turing")) for m in METRICS}
        lines.append(_survey(i, strategy, "drones" if i % 4 < 2 else "human", answers))
    return lines


def _write(path: Path, lines: list[dict[str, Any]], tail: str = "") -> Path:
    path.write_text("".join(json.dumps(line) + "\n" for line in lines) + tail, encoding="utf-8")
    return path


def test_json_contract(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    surveys = _write(tmp_path / "surveys.jsonl", _dataset())
    assert main(["study", str(surveys), "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(result) == {"participants", "answers", "metrics", "chi2_experience"}
    assert result["participants"] == 12 and result["answers"] == 12
    assert set(result["metrics"]) == set(METRICS)
    for metric in METRICS:
        entry = result["metrics"][metric]
        assert set(entry) == {"by_strategy", "chi2_strategy", "anova"}
        assert set(entry["by_strategy"]) == {"rl", "ib"}
        for stat in entry["by_strategy"].values():
            assert set(stat) == {"n", "mean", "sd", "ci95", "counts"} and len(stat["counts"]) == 5
        assert set(entry["chi2_strategy"]) == {"chi2", "p", "dof"}
        assert set(entry["anova"]) == {"strategy", "first_mover", "interaction"}
        assert all(set(v) == {"F", "p"} for v in entry["anova"].values())
    assert set(result["chi2_experience"]) == {"rl", "ib"}
    assert set(result["chi2_experience"]["rl"]) == set(METRICS)


def test_text_reads_like_the_results_paragraph(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    surveys = _write(tmp_path / "surveys.jsonl", _dataset())
    assert main(["study", str(surveys)]) == 0
    text = capsys.readouterr().out
    assert "12 participant(s) answered the questionnaire" in text
    assert "We conducted a chi-square analysis" in text
    assert "two-way ANOVA" in text
    assert "Excitement: mean score RL" in text and "95% CI" in text
    assert "Turing test" in text


def test_csv_is_tidy(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = _dataset()
    del lines[0]["answers"]["latency"]  # a skipped question has no row
    surveys = _write(tmp_path / "surveys.jsonl", lines)
    out = tmp_path / "answers.csv"
    assert main(["study", str(surveys), "--csv", str(out)]) == 0
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert len(rows) == 12 * 7 - 1
    assert rows[0]["participant"] == "1" and rows[0]["metric"] == "excitement"
    assert {r["strategy"] for r in rows} == {"rl", "ib"}
    assert all(1 <= int(r["answer"]) <= 5 for r in rows)


def test_plot(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="the Likert chart needs the plot extra (matplotlib)")
    surveys = _write(tmp_path / "surveys.jsonl", _dataset())
    chart = tmp_path / "likert.png"
    assert main(["study", str(surveys), "--plot", str(chart)]) == 0
    assert chart.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table_ii_beside_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    surveys = _write(tmp_path / "surveys.jsonl", _dataset())
    games = [
        {
            "game": 1,
            "first_mover": "drones",
            "strategy": "rl",
            "outcome": "draw",
            "durations": {"game_s": 70.0},
        },
        {
            "game": 2,
            "first_mover": "human",
            "strategy": "ib",
            "outcome": "human",
            "durations": {"game_s": 30.0},
        },
    ]
    records = _write(tmp_path / "games.jsonl", games)
    assert main(["study", str(surveys), "--records", str(records)]) == 0
    text = capsys.readouterr().out
    assert "Table II" in text and "SwarmPlay won" in text and "2 finished games" in text
    assert main(["study", str(surveys), "--records", str(records), "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["table_ii"]["games"] == 2


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ({"answers": {"excitement": 6}}, "line 3: answer to excitement must be an integer 1..5, got 6"),
        ({"answers": {"excitement": 0}}, "line 3: answer to excitement must be an integer 1..5, got 0"),
        ({"answers": {"excitement": "5"}}, 'line 3: answer to excitement must be an integer 1..5, got "5"'),
        ({"answers": {"excitement": 4.5}}, "line 3: answer to excitement must be an integer 1..5"),
        ({"answers": {"excitement": True}}, "line 3: answer to excitement must be an integer 1..5"),
        ({"answers": {"fun": 3}}, "line 3: unknown question 'fun'"),
        ({"age": 30}, "line 3: unknown key 'age'"),
        ({"first_mover": "nobody"}, "line 3: first_mover must be drones or human"),
        ({"experience": "often"}, "line 3: experience must be never, several, regular or null"),
        ({"survey_version": 2}, "line 3: survey_version must be 1"),
        ({"t": "yesterday"}, "line 3: t is not an ISO-8601 time"),
        ({"t": "2026-05-01T10:00:00"}, "line 3: t is not in UTC"),
    ],
)
def test_bad_lines_exit_2_naming_the_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bad: dict[str, Any], message: str
) -> None:
    lines = _dataset()[:4]
    lines[2].update(bad)
    surveys = _write(tmp_path / "surveys.jsonl", lines)
    assert main(["study", str(surveys)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and str(surveys) in err


def test_malformed_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    surveys = tmp_path / "surveys.jsonl"
    text = (
        json.dumps(_dataset()[0])
        + "\n"
        + '{"survey_version": 1,, "t": 2}\n'
        + json.dumps(_dataset()[1])
        + "\n"
    )
    surveys.write_text(text)
    assert main(["study", str(surveys)]) == 2
    assert "line 2 is not JSON" in capsys.readouterr().err
    surveys.write_text(json.dumps(_dataset()[0]) + "\n[1, 2]\n")
    assert main(["study", str(surveys)]) == 2
    assert "line 2: not a JSON object" in capsys.readouterr().err


def test_torn_last_line_skipped_and_reported(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = _dataset()
    torn = json.dumps(_dataset()[0])[:40]  # a write cut short: no newline after it
    surveys = _write(tmp_path / "surveys.jsonl", lines, tail=torn)
    assert main(["study", str(surveys), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out.strip().splitlines()[-1])["answers"] == 12
    assert f"line {len(lines) + 1} was cut short" in captured.err and "skipped" in captured.err


def test_missing_file_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["study", str(tmp_path / "none.jsonl")]) == 2
    assert "cannot read the survey file" in capsys.readouterr().err


def test_empty_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    surveys = tmp_path / "surveys.jsonl"
    surveys.write_text("")
    assert main(["study", str(surveys)]) == 0
    assert "No survey answers" in capsys.readouterr().out


def test_torn_line_before_later_ones_after_a_restart(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The writer leaves a torn line as it is and starts the next record on a line of its own."""
    from swarmplay_rt.match.records import JsonlRecords

    surveys = tmp_path / "surveys.jsonl"
    lines = _dataset()
    surveys.write_text(json.dumps(lines[0]) + "\n" + json.dumps(lines[1])[:50], encoding="utf-8")
    writer = JsonlRecords(surveys)  # the kiosk restarting after a crash
    writer.append(lines[2])
    writer.close()
    assert main(["study", str(surveys), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out.strip().splitlines()[-1])["answers"] == 2
    assert "line 2 was cut short" in captured.err


# Answer sets consistent with what the paper reports for its 10 + 10 respondents (two games each):
# Turing test RL 95% CI (3.82, 4.78), IB (2.32, 4.68); Excitement RL mean 4.6 with 70% 5s, IB 3.9
# with 30% 5s. The paper gives only those summaries; these sets are one way to have them.
PAPER_LIKE = {
    "rl": {"turing": [5, 5, 5, 5, 4, 4, 4, 4, 4, 3], "excitement": [5, 5, 5, 5, 5, 5, 5, 4, 4, 3]},
    "ib": {"turing": [5, 5, 5, 5, 5, 3, 2, 2, 2, 1], "excitement": [5, 5, 5, 4, 4, 4, 3, 3, 3, 3]},
}


def test_the_papers_figures_from_answers_consistent_with_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines = []
    for p in range(20):
        strategy = "rl" if p < 10 else "ib"
        answers = {m: PAPER_LIKE[strategy][m][p % 10] for m in ("turing", "excitement")}
        for game, first_mover in ((2 * p + 1, "drones"), (2 * p + 2, "human")):  # answered once for two
            lines.append(_survey(p, strategy, first_mover, answers, game=game))
    surveys = _write(tmp_path / "surveys.jsonl", lines)
    assert main(["study", str(surveys)]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "20 participant(s) answered the questionnaire for 40 game(s)" in text
    assert "Turing test: mean score RL 4.30, 95% CI (3.82, 4.78)" in text
    assert "IB 3.50, 95% CI (2.32, 4.68)" in text
    assert "Excitement: mean score RL 4.60, 95% CI" in text and "70% put 5" in text
    assert "IB 3.90, 95% CI" in text and "30% put 5" in text
    assert "Caution: 20 of its 40 lines repeat" in text
