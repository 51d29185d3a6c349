"""Study mode: the assignment is balanced and deterministic by seed; the kiosk's session plays each
participant's games with their group's strategy, alternating the first mover, and asks once after
the last one; the answers land one line per game."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.cli import main
from swarmplay_rt.display.survey import SurveyDesk
from swarmplay_rt.match.records import JsonlRecords, MemoryRecords
from swarmplay_rt.sim.human import HumanConfig
from swarmplay_rt.study.assign import GroupAssignment
from swarmplay_rt.study.mode import StudyPlan, SurveyRounds
from swarmplay_rt.study.records import make_record, read_surveys
from swarmplay_rt.study.stats import study_statistics


@settings(max_examples=50, deadline=None)
@given(
    st.integers(0, 2**31),
    st.lists(st.sampled_from(["rl", "ib", "minimax", "random"]), min_size=1, max_size=4, unique=True),
    st.integers(1, 3),
)
def test_every_complete_block_is_balanced(seed: int, groups: list[str], repeats: int) -> None:
    assignment = GroupAssignment(groups, seed=seed, block_repeats=repeats)
    size = len(groups) * repeats
    sequence = assignment.first(size * 5)
    for start in range(0, len(sequence), size):
        assert Counter(sequence[start : start + size]) == dict.fromkeys(groups, repeats)
    # Any prefix is within one block of balance.
    for k in range(len(sequence)):
        counts = Counter(sequence[:k])
        assert max(counts.values(), default=0) - min((counts[g] for g in groups), default=0) <= repeats


def test_deterministic_by_seed_and_independent_of_the_order_of_asking() -> None:
    a = GroupAssignment(("rl", "ib"), seed=42).first(40)
    b = GroupAssignment(("rl", "ib"), seed=42)
    assert [b.group_of(p) for p in reversed(range(40))] == a[::-1]
    assert GroupAssignment(("rl", "ib"), seed=43).first(40) != a  # another seed, another draw
    assert Counter(a) == {"rl": 20, "ib": 20}
    # Not a fixed alternation: both orders occur among the blocks.
    blocks = {tuple(a[i : i + 2]) for i in range(0, 40, 2)}
    assert blocks == {("rl", "ib"), ("ib", "rl")}


def test_the_plan_repeats_each_group_for_its_matches() -> None:
    plan = StudyPlan(groups=("rl", "ib"), matches=2, seed=5)
    schedule = plan.strategy_schedule(7).split(",")
    groups = plan.assignment.first(4)
    assert schedule == [g for g in groups for _ in range(2)]
    assert [plan.participant_of(game) for game in range(1, 8)] == [0, 0, 1, 1, 2, 2, 3]


class _Tablet:
    """Answers every survey as soon as it opens, through the desk's POST handler."""

    def __init__(self, desk: SurveyDesk) -> None:
        self.desk = desk
        self.statuses: list[int] = []

    def on_event(self, name: str, session: Any, match: Any) -> None:
        pending = self.desk.pending()
        if name != "game_recorded" or not pending["open"]:
            return
        answers = {"excitement": 5 if match.strategy_name == "rl" else 3, "turing": 4}
        body = json.dumps({"token": pending["token"], "answers": answers, "experience": "never"}).encode()
        headers = {
            "Host": "127.0.0.1:8321",
            "Origin": "http://127.0.0.1:8321",
            "Content-Type": "application/json",
            "Content-Length": str(len(body)),
        }
        status, _ = self.desk.handle_post(headers, lambda n: body[:n], "127.0.0.1")
        self.statuses.append(int(status))


@pytest.mark.slow  # four (two) simulated games: 10-20 s on two cores
def test_study_session_plays_groups_alternates_first_mover_and_asks_after_the_last_match(
    tmp_path: Path,
) -> None:
    plan = StudyPlan(groups=("rl", "ib"), matches=2, seed=3)
    path = tmp_path / "surveys.jsonl"
    writer = JsonlRecords(path)
    desk = SurveyDesk(writer)
    told: list[str] = []
    rounds = SurveyRounds(desk, plan=plan, tell=told.append)
    tablet = _Tablet(desk)
    records = MemoryRecords()

    def hooks(name: str, session: Any, match: Any) -> None:
        rounds.on_event(name, session, match)
        tablet.on_event(name, session, match)

    rig = build_sim_world(
        SimOptions(
            seed=3,
            games=4,
            first_mover="alternate",
            strategy=plan.strategy_schedule(4),
            human=HumanConfig(think_s=(0.2, 0.4)),
        ),
        records=records,
        on_event=hooks,
    )
    rig.run()
    writer.close()

    games = records.records
    groups = plan.assignment.first(2)
    assert [g["strategy"] for g in games] == [groups[0], groups[0], groups[1], groups[1]]
    assert [g["first_mover"] for g in games] == ["drones", "human", "drones", "human"]
    finished = [g for g in games if g["outcome"] in ("drones", "human", "draw")]
    assert len(finished) == 4
    assert tablet.statuses == [200, 200]  # asked twice: after games 2 and 4, not after 1 and 3
    assert len(told) == 2 and "game(s) 1, 2" in told[0]
    surveys = read_surveys(path).records
    assert [s["game"] for s in surveys] == [1, 2, 3, 4]
    for survey, game in zip(surveys, games, strict=True):
        assert (survey["strategy"], survey["first_mover"], survey["outcome"]) == (
            game["strategy"],
            game["first_mover"],
            game["outcome"],
        )
    assert surveys[0]["t"] == surveys[1]["t"] != surveys[2]["t"]
    result = study_statistics(surveys)
    assert result["participants"] == 2 and result["answers"] == 4
    assert desk.study_status is not None
    assert desk.study_status["groups"] == dict(Counter(groups)) | {
        g: 0 for g in ("rl", "ib") if g not in groups
    }


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--study"], "add --display"),
        (["--study", "--display", "--groups", "rl,chess"], "'chess' is not a strategy"),
        (["--study", "--display", "--groups", "rl,rl"], "names a strategy twice"),
        (["--study", "--display", "--matches", "0", "--records", "r.jsonl"], "--matches must be at least 1"),
        (["--study", "--display"], "add --records FILE or --surveys FILE"),
        (["--study", "--display", "--schedule", "alternate", "--records", "r.jsonl"], "drop --schedule"),
        (["--study", "--display", "--first-mover", "human", "--records", "r.jsonl"], "drop --first-mover"),
        (["--surveys", "s.jsonl"], "add --display"),
    ],
)
def test_kiosk_study_options_checked(
    capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    assert main(["kiosk", "--sim", "--fast", "--max-games", "1", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.slow  # four (two) simulated games: 10-20 s on two cores
def test_kiosk_study_serves_the_survey_and_opens_it_after_the_participants_games(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    records = tmp_path / "games.jsonl"
    argv = ["kiosk", "--sim", "--fast", "--study", "--display", "--display-port", "0", "--max-games", "2"]
    assert main([*argv, "--records", str(records), "--think", "0.3", "--seed", "4"]) == 0
    out = capsys.readouterr().out
    assert "survey page: http://127.0.0.1:" in out and "/survey (answers to" in out
    assert "survey open on the tablet for game(s) 1, 2" in out
    assert (tmp_path / "games.surveys.jsonl").exists()  # beside the records
    group = StudyPlan(seed=4).assignment.group_of(0)
    assert {json.loads(line)["strategy"] for line in records.read_text().splitlines()} == {group}


@pytest.mark.slow  # three one-game kiosk runs: 15-30 s on two cores
def test_a_restarted_kiosk_goes_on_numbering_participants_from_what_is_stored(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The kiosk stopped and started again on the same files: the second participant plays game 2
    with the second participant's group (the records re-read from disk at start-up). With a survey
    file alone, the games its answers name are where the numbering goes on."""
    plan = StudyPlan(matches=1, seed=4)
    argv = ["kiosk", "--sim", "--fast", "--study", "--display", "--display-port", "0", "--matches", "1"]
    argv += ["--max-games", "1", "--think", "0.3", "--seed", "4"]
    records = tmp_path / "games.jsonl"
    for _ in range(2):
        assert main([*argv, "--records", str(records)]) == 0
    games = [json.loads(line) for line in records.read_text().splitlines()]
    assert [g["game"] for g in games] == [1, 2]
    assert [g["strategy"] for g in games] == plan.assignment.first(2)  # a block of two: both groups
    capsys.readouterr()

    surveys = tmp_path / "answers.jsonl"
    writer = JsonlRecords(surveys)  # as the survey desk writes an answer (a real file, re-read)
    writer.append(
        make_record(
            t="2026-05-01T14:03:12.250Z",
            game=5,
            strategy=plan.assignment.group_of(4),
            first_mover="drones",
            outcome="draw",
            experience=None,
            answers={"excitement": 4},
        )
    )
    writer.close()
    assert main([*argv, "--surveys", str(surveys)]) == 0
    out = capsys.readouterr().out
    assert "game 6:" in out and "game 1:" not in out
    assert f" first, {plan.assignment.group_of(5)})" in out  # game 6 with participant 6's group


def test_the_study_panel_counts_the_participants_begun_before_a_restart() -> None:
    plan = StudyPlan(matches=2, seed=4)
    rounds = SurveyRounds(SurveyDesk(MemoryRecords()), plan=plan)
    rounds.continue_from(8)  # games 1..7 played before: participants 0..3 have begun
    status = rounds.desk.study_status
    assert status["groups"] == dict(Counter(plan.assignment.first(4)))
    assert sum(status["groups"].values()) == 4
