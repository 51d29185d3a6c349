"""The questionnaire: the paper's wording and anchors, and every display language complete."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from swarmplay_rt.display.messages import LANGUAGES as DISPLAY_LANGUAGES
from swarmplay_rt.study.questions import LANGUAGES, METRICS, QUESTIONS, TRANSLATIONS, UI_TEXT, page_text

# The paper's source, where it is checked out beside the repository (../shared/paper/): look in
# the folders above the repository for it.
PAPER_CANDIDATES = [
    folder / "shared" / "paper" / "swarmplay-paper.tex" for folder in Path(__file__).resolve().parents
]


def _paper_items() -> list[tuple[str, str, str, str]]:
    path = next((p for p in PAPER_CANDIDATES if p.exists()), None)
    if path is None:
        pytest.skip("the paper's source is not beside the repository")
    text = path.read_text(encoding="utf-8")
    items = re.findall(r"\\item\s+([^:]+):\s+(.+?)\s+\((.+?)\s+-\s+(.+?)\)\.", text)
    return [
        (label.strip(), question.strip(), low.strip(), high.strip()) for label, question, low, high in items
    ]


def test_wording_and_anchors_are_the_papers() -> None:
    items = _paper_items()
    assert len(items) == 7
    assert [(q.label, q.text, q.low, q.high) for q in QUESTIONS] == items


def test_seven_metrics_in_the_papers_order() -> None:
    assert METRICS == ("excitement", "engagement", "latency", "challenge", "tiredness", "stress", "turing")


def test_every_display_language_has_the_questionnaire() -> None:
    assert set(DISPLAY_LANGUAGES) <= set(LANGUAGES)
    for lang in LANGUAGES:
        assert set(UI_TEXT[lang]) == set(UI_TEXT["en"]), lang
        if lang != "en":
            assert set(TRANSLATIONS[lang]) == set(METRICS), lang
        page = page_text(lang)
        assert [q["key"] for q in page["questions"]] == list(METRICS)
        assert all(q["text"] and q["low"] and q["high"] for q in page["questions"])
        assert [e["key"] for e in page["experience"]] == ["never", "several", "regular"]


def test_unknown_language_falls_back_to_the_papers_english() -> None:
    page = page_text("xx")
    assert page["language"] == "en"
    assert page["questions"][0]["text"] == "How did you enjoy playing the game? Would you play it again?"
