"""`swarmplay demo --display` serves the pages while a simulated game plays."""

from __future__ import annotations

import json
import re

import pytest

from swarmplay_rt.cli import main


def test_demo_serves_the_display_and_stops_it(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "demo",
            "--games",
            "1",
            "--seed",
            "2",
            "--think",
            "0.2",
            "--display",
            "--display-port",
            "0",
            "--json",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0
    assert re.search(r"display: http://127\.0\.0\.1:\d+/ \(operator: http://127\.0\.0\.1:\d+/operator\)", err)
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["games"] == 1 and summary["collisions"] == 0


def test_display_with_faults_is_refused_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--display", "--faults", "all"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--faults" in err


def test_a_bad_display_port_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--display", "--display-port", "70000"]) == 2
    assert "--display-port" in capsys.readouterr().err


def test_the_drone_coming_warning_is_published_in_the_tick_that_raises_it() -> None:
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.display.feed import DisplayFeed
    from swarmplay_rt.sim.human import HumanConfig

    class RecordingServer:
        def __init__(self) -> None:
            self.published: list = []

        def publish(self, snapshot: object) -> None:
            self.published.append(snapshot)

    server = RecordingServer()
    feed = DisplayFeed(server, None)
    cue_times: list[int] = []

    class CueTimes:
        def cue(self, cue: object) -> None:
            if cue.kind == "drone_coming":
                cue_times.append(cue.t_ns)

    options = SimOptions(seed=4, games=1, first_mover="drones", human=HumanConfig(think_s=(0.2, 0.4)))
    world = build_sim_world(
        options, extra_cues=[feed, CueTimes()], on_event=feed.on_event, extra_stages=[("display", feed.stage)]
    )
    feed.attach(world)
    world.run(max_ticks=3000)
    assert cue_times, "no drone took off in the first 30 s"
    for t_ns in cue_times:
        shown = [s for s in server.published if s.t_ns == t_ns and s.cue_kind == "drone_coming"]
        assert shown, f"the warning raised at {t_ns} ns was not on the screen in that tick"


def test_the_kiosks_tally_survives_a_restart_through_its_records(tmp_path, monkeypatch, capsys) -> None:
    from swarmplay_rt.display.server import DisplayServer

    published: list = []
    original = DisplayServer.publish

    def recording(self: DisplayServer, snapshot: object) -> None:
        published.append(snapshot)
        original(self, snapshot)

    monkeypatch.setattr(DisplayServer, "publish", recording)
    records = tmp_path / "games.jsonl"
    argv = ["kiosk", "--sim", "--fast", "--max-games", "1", "--records", str(records), "--display"]
    argv += ["--display-port", "0", "--think", "0.3", "--lang", "de"]
    for run in (1, 2):
        published.clear()
        assert main(argv) in (0, 1)
        capsys.readouterr()
        outcome = json.loads(records.read_text().splitlines()[-1])["outcome"]
        assert published[0].tally["games"] == run - 1  # read back from the records at start-up
        if outcome in ("drones", "human", "draw"):
            decided = next(s for s in published if s.outcome is not None)
            assert decided.tally["games"] == run  # and this game counted with its result
