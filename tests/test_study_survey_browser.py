"""The survey page in a real headless Chromium: a tablet-sized page answers, submits, thanks and
goes back to waiting; the page's own second submit for the same game is refused; the stored lines
are what `swarmplay study` reads. Skips only where no Chromium is installed."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from swarmplay_rt.display.browser import HeadlessChromium, find_chromium
from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.display.survey import PlayedGame, SurveyDesk
from swarmplay_rt.match.records import JsonlRecords
from swarmplay_rt.study.questions import QUESTIONS
from swarmplay_rt.study.records import read_surveys

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        find_chromium() is None, reason="no Chromium on PATH (Debian package: apt-get install chromium)"
    ),
]


@pytest.fixture(scope="module")
def browser() -> Iterator[HeadlessChromium]:
    with HeadlessChromium(width=800, height=1280, timeout_s=15.0) as chromium:  # a portrait tablet
        yield chromium


@pytest.fixture
def served(tmp_path: Path) -> Iterator[tuple[DisplayServer, SurveyDesk, Path]]:
    path = tmp_path / "surveys.jsonl"
    writer = JsonlRecords(path)
    desk = SurveyDesk(writer)
    server = DisplayServer(port=0)
    server.attach_survey(desk)
    server.start()
    try:
        yield server, desk, path
    finally:
        server.stop()
        writer.close()


def _view(browser: HeadlessChromium) -> str:
    return browser.evaluate("document.body.dataset.view")


def _tap(browser: HeadlessChromium, selector: str) -> None:
    browser.evaluate(f"document.querySelector({json.dumps(selector)}).click()")


def test_answer_submit_thanks_then_second_submit_refused(browser: HeadlessChromium, served: Any) -> None:
    server, desk, path = served
    browser.exceptions.clear()
    browser.open(server.url("survey"))
    browser.wait_for("document.body.dataset.view === 'waiting'")
    token = desk.open([PlayedGame(11, "ib", "drones", "draw"), PlayedGame(12, "ib", "human", "drones")])
    browser.wait_for("document.body.dataset.view === 'form'", timeout_s=10.0)

    # The paper's wording and anchors, and large touch targets.
    page = browser.evaluate(
        "Array.from(document.querySelectorAll('#questions .question')).map(q => ({key: q.dataset.key,"
        " text: q.querySelector('legend').textContent, anchors: q.querySelector('.anchors').textContent}))"
    )
    assert [p["key"] for p in page] == [q.key for q in QUESTIONS]
    for shown, q in zip(page, QUESTIONS, strict=True):
        assert q.text in shown["text"] and q.label in shown["text"]
        assert f"1: {q.low}" in shown["anchors"] and f"5: {q.high}" in shown["anchors"]
    smallest = browser.evaluate(
        "Math.min(...Array.from(document.querySelectorAll('.choices button, .send')).map(b => {"
        " const r = b.getBoundingClientRect(); return Math.min(r.width, r.height); }))"
    )
    assert smallest >= 48  # finger-sized (WCAG 2.5.5 asks 44 CSS px)

    wanted = {"excitement": 5, "engagement": 4, "latency": 3, "challenge": 2, "tiredness": 1, "turing": 4}
    for key, value in wanted.items():  # stress is skipped
        _tap(browser, f'.question[data-key="{key}"] button[data-value="{value}"]')
    _tap(browser, '.question[data-key="latency"] button[data-value="2"]')  # a change of mind
    wanted["latency"] = 2
    _tap(browser, '#experience-choices button[data-value="regular"]')
    _tap(browser, "#submit")
    browser.wait_for("document.body.dataset.view === 'thanks'", timeout_s=10.0)

    read = read_surveys(path)
    assert [r["game"] for r in read.records] == [11, 12]
    for record in read.records:
        assert record["answers"] == wanted and record["experience"] == "regular"
        assert record["strategy"] == "ib"
    assert [r["first_mover"] for r in read.records] == ["drones", "human"]

    # The same page tries to send again for the same game: the server refuses it.
    status = browser.evaluate(
        "fetch('/api/survey', {method: 'POST', headers: {'Content-Type': 'application/json'}, body:"
        f" JSON.stringify({{token: {json.dumps(token)}, answers: {{excitement: 1}}}})}}).then(r => r.status)"
    )
    assert status == 409
    assert len(read_surveys(path).records) == 2
    # Back to waiting after the thank-you (the page's own timer, 8 s).
    browser.wait_for("document.body.dataset.view === 'waiting'", timeout_s=20.0)
    assert browser.exceptions == []


def test_nothing_answered_is_not_sent(browser: HeadlessChromium, served: Any) -> None:
    server, desk, path = served
    browser.exceptions.clear()
    browser.open(server.url("survey"))
    desk.open([PlayedGame(1, "rl", "drones", "draw")])
    browser.wait_for("document.body.dataset.view === 'form'", timeout_s=10.0)
    _tap(browser, "#submit")
    browser.wait_for("!document.getElementById('error').hidden")
    assert _view(browser) == "form"
    assert read_surveys(path).records == []
    assert browser.exceptions == []


def test_operator_page_shows_the_groups_counts(browser: HeadlessChromium, served: Any) -> None:
    server, desk, _ = served
    browser.exceptions.clear()
    browser.open(server.url("operator"))
    assert browser.evaluate("document.getElementById('panel-study').hidden") is True  # no study yet
    desk.study_status = {"groups": {"rl": 3, "ib": 2}, "matches": 2, "seed": 0, "participant": 5}
    browser.wait_for("!document.getElementById('panel-study').hidden", timeout_s=10.0)
    text = browser.evaluate("document.getElementById('op-study').textContent")
    assert "Group RL3 participant(s)" in text and "Group IB2 participant(s)" in text
    assert "Surveys answered0" in text
    assert browser.exceptions == []


def test_the_page_speaks_the_kiosks_language(browser: HeadlessChromium, tmp_path: Path) -> None:
    writer = JsonlRecords(tmp_path / "s.jsonl")
    desk = SurveyDesk(writer, lang="de")
    server = DisplayServer(port=0, lang="de")
    server.attach_survey(desk)
    server.start()
    try:
        browser.exceptions.clear()
        browser.open(server.url("survey"))
        desk.open([PlayedGame(1, "rl", "drones", "draw")])
        browser.wait_for("document.body.dataset.view === 'form'", timeout_s=10.0)
        assert browser.evaluate("document.documentElement.lang") == "de"
        first = browser.evaluate("document.querySelector('#questions .question legend').textContent")
        assert "Wie hat dir das Spiel gefallen?" in first
        assert browser.evaluate("document.getElementById('submit').textContent") == "Antworten senden"
        assert browser.exceptions == []
    finally:
        server.stop()
        writer.close()
