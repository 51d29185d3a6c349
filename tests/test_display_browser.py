"""The display pages in a real headless Chromium, driven over the DevTools pipe.

Each test serves snapshots from a scripted sequence and reads the page's DOM as it updates live
(no reload: a marker set in the page at the start must survive). Skips only where no Chromium is
installed (Debian: apt-get install chromium).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import time
from collections.abc import Iterator
from typing import Any

import pytest

from swarmplay_rt.display.browser import HeadlessChromium, find_chromium
from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.display.snapshot import CameraStatus, DisplaySnapshot, DroneStatus, LoopStatus

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        find_chromium() is None, reason="no Chromium on PATH (Debian package: apt-get install chromium)"
    ),
]


@pytest.fixture(scope="module")
def browser() -> Iterator[HeadlessChromium]:
    with HeadlessChromium(width=1280, height=800, timeout_s=15.0) as chromium:
        yield chromium


@pytest.fixture
def server() -> Iterator[DisplayServer]:
    with DisplayServer(port=0) as display:
        yield display


@pytest.fixture(autouse=True)
def _no_script_errors(browser: HeadlessChromium) -> Iterator[None]:
    browser.exceptions.clear()
    yield
    assert browser.exceptions == [], "the page threw script errors"


def _board(browser: HeadlessChromium) -> list[str]:
    return browser.evaluate(
        "Array.from(document.querySelectorAll('.cell')).map(c => c.dataset.value +"
        " (c.classList.contains('heading') ? '*' : '') + ':' + c.querySelector('.mark').textContent)"
    )


def _text(browser: HeadlessChromium, element_id: str) -> str:
    return browser.evaluate(f"document.getElementById({json.dumps(element_id)}).textContent")


def _wait_seq(browser: HeadlessChromium, seq: int) -> None:
    browser.wait_for(f"document.body.dataset.seq === '{seq}'")


def _open_live(browser: HeadlessChromium, url: str, seq: int) -> None:
    browser.open(url)
    _wait_seq(browser, seq)
    browser.evaluate("window.__sameDocument = true")


def _still_same_document(browser: HeadlessChromium) -> bool:
    return browser.evaluate("window.__sameDocument === true")


@dataclasses.dataclass
class Script:
    """Builds the snapshots of a game move by move, as the match would publish them."""

    seq: int = 0
    cue_seq: int = 0
    cue_kind: str | None = None
    cue_text: str | None = None
    board: list[int] = dataclasses.field(default_factory=lambda: [0] * 9)
    tally: dict[str, int] = dataclasses.field(
        default_factory=lambda: {"drones": 0, "human": 0, "draw": 0, "games": 0}
    )

    def next(self, *, cue: tuple[str, str] | None = None, **fields: Any) -> DisplaySnapshot:
        """The next snapshot; a new cue (kind, text) bumps cue_seq, otherwise the last cue stays."""
        self.seq += 1
        if cue is not None:
            self.cue_seq += 1
            self.cue_kind, self.cue_text = cue
        return DisplaySnapshot(
            seq=self.seq,
            t_ns=self.seq * 250_000_000,
            board=tuple(self.board),
            cue_kind=self.cue_kind,
            cue_text=self.cue_text,
            cue_seq=self.cue_seq,
            tally=dict(self.tally),
            **fields,
        )


def test_a_cue_sounds_once_however_often_it_is_republished(
    browser: HeadlessChromium, server: DisplayServer
) -> None:
    game = Script()
    server.publish(game.next(turn="human", cue=("your_turn", "Your turn")))
    _open_live(browser, server.url(), game.seq)
    server.publish(game.next(turn="drones", heading_cell=9, heading_drone=1, cue=("drone_coming", "Drone 1")))
    _wait_seq(browser, game.seq)
    for _ in range(4):  # telemetry-rate republishes of the same cue
        server.publish(
            game.next(turn="drones", heading_cell=9, heading_drone=1, loop=LoopStatus(ticks=game.seq))
        )
        _wait_seq(browser, game.seq)
    assert browser.evaluate("window.swarmplayDisplay.cuesPlayed") == 1
    server.publish(game.next(turn="human", cue=("your_turn", "Your turn")))
    _wait_seq(browser, game.seq)
    assert browser.evaluate("window.swarmplayDisplay.cuesPlayed") == 2
    assert browser.evaluate("window.swarmplayDisplay.lastSound") == "your_turn"


def test_the_page_reconnects_by_itself_when_the_process_restarts(browser: HeadlessChromium) -> None:
    first = DisplayServer(port=0)
    port = first.start()
    try:
        first.publish(
            DisplaySnapshot(seq=40, t_ns=0, turn="human", cue_kind="your_turn", cue_text="Your turn")
        )
        _open_live(browser, first.url(), 40)
        first_boot = browser.evaluate("document.body.dataset.boot")
    finally:
        first.stop()

    # A new process on the same port starts counting again from 1: the new boot id says so.
    with DisplayServer(port=port) as second:
        second.publish(
            DisplaySnapshot(
                seq=1,
                t_ns=0,
                board=(0, 0, 0, 0, 1, 0, 0, 0, 0),
                turn="human",
                cue_kind="start",
                cue_text="Place an O card to start",
                cue_seq=1,
            )
        )
        browser.wait_for("document.body.dataset.seq === '1'")
        assert browser.evaluate("document.body.dataset.boot") == second.boot_id != first_boot
        assert _text(browser, "cue-text") == "Place an O card on any cell to start"  # the catalogue's words
        assert _board(browser)[4] == "drone:X"
        assert _still_same_document(browser)
        browser.wait_for("document.body.dataset.connection === 'live'")


def test_the_page_polls_when_event_streams_are_refused(browser: HeadlessChromium) -> None:
    with DisplayServer(port=0, max_event_streams=0) as display:
        game = Script()
        display.publish(game.next(turn="human", cue=("your_turn", "Your turn")))
        _open_live(browser, display.url(), game.seq)
        game.board[8] = -1
        display.publish(
            game.next(turn="drones", heading_cell=2, heading_drone=4, cue=("drone_coming", "Drone 4"))
        )
        _wait_seq(browser, game.seq)
        assert _board(browser)[8] == "human:O"
        assert _board(browser)[1] == "empty*:"
        assert browser.evaluate("document.body.dataset.connection") == "polling"
        assert _still_same_document(browser)


def test_operator_page_shows_rig_health_and_offers_no_controls(
    browser: HeadlessChromium, server: DisplayServer
) -> None:
    hostile = '<img src=x onerror="window.__pwned=1">'
    server.publish(
        DisplaySnapshot(
            seq=3,
            t_ns=12_340_000_000,
            turn="drones",
            phase="drone_turn",
            strategy="q_table",
            first_mover="human",
            drones=(
                DroneStatus(0, "landed", 3.95, 0.98, True, 3.0, (0.25, -0.5, 0.0)),
                DroneStatus(1, "transit", 3.25, 0.62, True, 150.0, (0.0, 0.1, 0.4)),
                DroneStatus(2, "on_pad", float("nan"), 0.0, False, float("inf"), None),
            ),
            loop=LoopStatus(p50_ms=0.42, p99_ms=1.8, max_ms=12.5, overruns=2, ticks=4321),
            camera=CameraStatus(("drone", "empty", "human", *("empty",) * 5, "unknown"), True, 41.0),
            faults=("drone 2: mocap stale 150 ms", hostile),
            last_records=({"game": 1, "winner": "drones", "moves": 7},),
        )
    )
    browser.open(server.url("operator"))
    browser.wait_for("document.getElementById('op-seq').textContent === '3'")
    rows = browser.evaluate(
        "Array.from(document.querySelectorAll('#op-drones tr')).map(r =>"
        " Array.from(r.cells).map(c => c.textContent + '|' + (c.dataset.level || '')))"
    )
    assert rows[0][:6] == ["1|", "on its cell|", "3.95 V|ok", "ok|ok", "98 %|ok", "3 ms|ok"]
    assert rows[1][1] == "flying|"
    assert rows[1][2:6] == ["3.25 V|bad", "ok|ok", "62 %|warn", "150 ms|bad"]
    assert rows[2][2:7] == ["?|unknown", "lost|bad", "0 %|bad", "?|bad", "-|"]
    assert _text(browser, "op-loop-p99") == "1.80 ms"
    assert _text(browser, "op-loop-max") == "12.50 ms"
    assert _text(browser, "op-loop-overruns") == "2"
    assert _text(browser, "op-hand") == "HAND OVER THE BOARD"
    assert _text(browser, "op-camera-age") == "41 ms (not read while drones fly)"
    assert _text(browser, "op-phase") == "drones' turn: a drone flies its move"
    assert browser.evaluate(
        "document.querySelector('#op-camera-cells [data-value=\"unknown\"]').textContent"
    ) == ("9 unknown")
    faults = browser.evaluate(
        "Array.from(document.querySelectorAll('#op-faults li')).map(li => li.textContent)"
    )
    assert faults == [hostile, "drone 2: mocap stale 150 ms"]  # newest first, shown as text
    assert browser.evaluate("document.querySelectorAll('#op-faults img').length") == 0
    assert browser.evaluate("window.__pwned === undefined")
    assert _text(browser, "op-records") == "game 1 · winner drones · moves 7"
    controls = browser.evaluate(
        "document.querySelectorAll('button, input, select, textarea, form, a[href]').length"
    )
    assert controls == 0


# --- a simulated game through the real feed -----------------------------------------------------

SPEED = 2.0
"""The simulated game runs at most this many times faster than the wall clock, as the paced kiosk
clock runs it at 1x: the page keeps up through the server alone, the loop never waits for it."""


def _pacer(speed: float):
    origin: list[float] = []

    def stage(tick: Any) -> None:
        sim_s = tick.start_ns / 1e9
        if not origin:
            origin.append(time.monotonic() - sim_s / speed)
        ahead = origin[0] + sim_s / speed - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)

    return stage


@pytest.fixture(scope="module")
def played_game(browser: HeadlessChromium) -> dict[str, Any]:
    """One simulated game (real feed, real server) watched by the visitor page; what each saw."""
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.display.feed import DisplayFeed
    from swarmplay_rt.sim.human import HumanConfig

    published: list[DisplaySnapshot] = []

    class Recording(DisplayServer):
        def publish(self, snapshot: DisplaySnapshot) -> None:
            published.append(snapshot)
            super().publish(snapshot)

    display = Recording(port=0)
    display.start()
    try:
        browser.open(display.url())
        browser.evaluate("window.__sameDocument = true")
        feed = DisplayFeed(display, None, base_tally={"drones": 4, "human": 2, "draw": 3, "games": 9})
        quick_person = HumanConfig(think_s=(0.2, 0.5), react_s=(0.1, 0.3))
        world = build_sim_world(
            SimOptions(seed=6, games=1, human=quick_person),
            extra_cues=[feed],
            on_event=feed.on_event,
            extra_stages=[("display", feed.stage), ("pace", _pacer(SPEED))],
        )
        feed.attach(world)
        world.run()
        _wait_seq(browser, display.latest.seq)
        log = browser.evaluate("window.swarmplayDisplay.log")
        same = _still_same_document(browser)
    finally:
        display.stop()
    return {"world": world, "published": published, "log": log, "same": same}


def test_the_page_shows_each_intention_before_take_off_then_taking_off(played_game: dict[str, Any]) -> None:
    log, published = played_game["log"], played_game["published"]
    assert played_game["same"] and played_game["world"].stage_faults == []
    (record,) = played_game["world"].records.records
    drone_moves = [m for m in record["moves"] if m["player"] == "drones"]
    assert len(drone_moves) >= 3
    by_seq = {s.seq: s for s in published}
    for move in drone_moves:
        cell, drone = move["cell"], move["drone"]
        seen = [e for e in log if e["heading_cell"] == cell and by_seq[e["seq"]].heading_drone == drone]
        assert seen, f"the page never showed drone {drone} heading to cell {cell}"
        first = seen[0]
        assert first["marks"] == sum(v != 0 for v in by_seq[first["seq"]].board)
        assert by_seq[first["seq"]].board[cell - 1] == 0  # announced on an empty cell
        assert any(e["cue"] == f"Drone {drone} is taking off for cell {cell}" for e in seen)
        states = [e["heading_state"] for e in seen]
        # A short hop blends its climb into its descent and may never cruise ("flying"); whatever
        # the page shows comes in flight order.
        order = [state for state in ("taking_off", "flying", "landing") if state in states]
        assert order[0] == "taking_off" and order[-1] == "landing", states
        assert [states.index(state) for state in order] == sorted(states.index(state) for state in order)


def test_the_result_and_its_tally_reach_the_page_together(played_game: dict[str, Any]) -> None:
    log = played_game["log"]
    (record,) = played_game["world"].records.records
    ended = [e for e in log if e["outcome"]]
    assert ended, "the page never showed the result"
    before = [4, 2, 3, 9]
    after = list(before)
    after[{"drones": 0, "human": 1, "draw": 2}[record["outcome"]]] += 1
    after[3] += 1
    assert all(e["tally"] == before for e in log[: log.index(ended[0])] if e["seq"] > 0)
    assert ended[0]["tally"] == after and ended[0]["outcome"] == record["outcome"]
    words = {"drones": "The drones win", "human": "You win!", "draw": "Draw"}[record["outcome"]]
    assert ended[0]["cue"] == words and ended[0]["turn"] == "Game over"
    assert log[-1]["cue"] == "Please take the O cards off the board" and log[-1]["turn"] == words


def test_the_page_follows_the_flight_at_10_hz_on_the_simulated_clock(played_game: dict[str, Any]) -> None:
    log, published = played_game["log"], played_game["published"]
    by_seq = {s.seq: s for s in published}
    flying = [e for e in log if e["heading_state"] in ("flying", "landing")]
    assert len(flying) > 20
    gaps = [b["t_ns"] - a["t_ns"] for a, b in itertools.pairwise(flying) if b["seq"] == a["seq"] + 1]
    assert gaps and max(gaps) <= 110_000_000
    assert any(d.path_m for e in flying for d in by_seq[e["seq"]].drones)


def test_the_warning_leads_the_lift_off_by_at_least_0_8_s(played_game: dict[str, Any]) -> None:
    published, log = played_game["published"], played_game["log"]
    by_seq = {s.seq: s for s in published}
    for s in published:
        if s.heading_state == "taking_off":
            shown = [
                e
                for e in log
                if e["seq"] in by_seq
                and by_seq[e["seq"]].cue_seq == s.cue_seq
                and e["heading_cell"] is not None
            ]
            assert shown and shown[0]["t_ns"] < s.t_ns  # the page showed the intention before lift-off
    for s in published:
        if s.cue_kind == "drone_coming" and s.heading_cell is not None:
            lift = next(p for p in published if p.cue_seq == s.cue_seq and p.heading_state == "taking_off")
            first = next(p for p in published if p.cue_seq == s.cue_seq and p.heading_cell is not None)
            assert lift.t_ns - first.t_ns >= 800_000_000


# --- layouts ------------------------------------------------------------------------------------

VIEWPORTS = [(1920, 1080), (1366, 768), (1024, 768), (1080, 1920), (800, 1280)]
AREAS = ("#turn", "#cue", "#reason", "#arena", "#tally", "#board")


def _layout_scenes(played: dict[str, Any]) -> dict[str, DisplaySnapshot]:
    published = played["published"]
    flying = next(s for s in published if s.heading_state == "flying" and s.move_reason is not None)
    result = next(s for s in published if s.outcome is not None)
    big = {"drones": 12034, "human": 3881, "draw": 9507, "games": 25422}
    paused = dataclasses.replace(
        flying, phase="paused", turn="human", heading_cell=None, heading_state=None, fix_cells=(4, 8)
    )
    return {
        "flying": dataclasses.replace(flying, tally=big),
        "result": dataclasses.replace(result, tally=big),
        "paused": dataclasses.replace(paused, tally=big),
    }


@pytest.mark.parametrize(("width", "height"), VIEWPORTS)
def test_each_layout_keeps_every_area_on_screen_apart_and_its_text_inside(
    played_game: dict[str, Any], width: int, height: int
) -> None:
    scenes = _layout_scenes(played_game)
    for lang in ("en", "de"):
        with (
            DisplayServer(port=0, lang=lang) as display,
            HeadlessChromium(width=width, height=height, timeout_s=15.0) as page,
        ):
            for name, snap in scenes.items():
                display.publish(dataclasses.replace(snap, seq=snap.seq + 10_000))
                page.open(display.url())
                _wait_seq(page, snap.seq + 10_000)
                boxes = page.evaluate(
                    "(" + json.dumps(AREAS) + ").map(q => { const r = document.querySelector(q)"
                    ".getBoundingClientRect(); return [q, r.left, r.top, r.right, r.bottom]; })"
                )
                where = f"{name} {lang} {width}x{height}"
                for q, left, top, right, bottom in boxes:
                    assert left >= 0 and top >= 0 and right <= width + 0.5 and bottom <= height + 0.5, (
                        where,
                        q,
                    )
                for i, a in enumerate(boxes):
                    for b in boxes[i + 1 :]:
                        apart = (
                            a[3] <= b[1] + 0.5
                            or b[3] <= a[1] + 0.5
                            or a[4] <= b[2] + 0.5
                            or b[4] <= a[2] + 0.5
                        )
                        assert apart, (where, a[0], b[0])
                overflowing = page.evaluate(
                    "Array.from(document.querySelectorAll('.fit, .tally div, .cue'))"
                    ".filter(n => n.scrollWidth >"
                    " n.clientWidth + 1 || n.scrollHeight > n.clientHeight + 1)"
                    ".map(n => n.id || n.textContent)"
                )
                assert overflowing == [], where
                assert page.evaluate("document.body.dataset.attract") == "false"
                if name == "paused":
                    marked = page.evaluate(
                        "Array.from(document.querySelectorAll('.cell.fix')).map(c => c.dataset.cell)"
                    )
                    assert marked == ["4", "8"]
                    assert "4, 8" in page.evaluate("document.getElementById('cue-text').textContent")
                texts = [
                    page.evaluate(f"document.querySelector('{q}').textContent")
                    for q in ("#turn", "#cue-text")
                ]
                assert texts[0] != texts[1], where  # no text twice


# --- sound --------------------------------------------------------------------------------------


def test_a_cue_is_heard_with_the_audio_context_running(
    browser: HeadlessChromium, server: DisplayServer
) -> None:
    game = Script()
    server.publish(game.next(turn="human", phase="human_turn", cue=("your_turn", "Your turn")))
    _open_live(browser, server.url(), game.seq)
    browser.wait_for("window.SwarmplaySounds.state() === 'running'")
    assert browser.evaluate("document.getElementById('sound-hint').hidden")
    server.publish(
        game.next(
            turn="drones", heading_cell=3, heading_drone=2, heading_state="coming", cue=("drone_coming", "x")
        )
    )
    _wait_seq(browser, game.seq)
    peak = browser.wait_for(
        "(() => { const v = window.SwarmplaySounds.level(); return v > 0.01 ? v : 0; })()",
        timeout_s=5.0,
        interval_s=0.01,
    )
    assert peak > 0.01
    assert browser.evaluate("window.swarmplayDisplay.lastSound") == "drone_coming"


def test_blocked_audio_shows_the_hint_until_a_tap_unlocks_it(server: DisplayServer) -> None:
    server.publish(DisplaySnapshot(seq=2, t_ns=0, turn="human", phase="human_turn", cue_kind="your_turn"))
    with HeadlessChromium(width=1024, height=768, timeout_s=15.0, autoplay=False) as page:
        page.open(server.url())
        _wait_seq(page, 2)
        page.wait_for("!document.getElementById('sound-hint').hidden")
        assert (
            page.evaluate("document.getElementById('sound-hint').textContent") == "Tap the screen for sound"
        )
        assert page.evaluate("window.SwarmplaySounds.state()") == "suspended"
        page.click(500, 400)
        page.wait_for("window.SwarmplaySounds.state() === 'running'")
        page.wait_for("document.getElementById('sound-hint').hidden")


def test_each_ending_has_its_own_look_and_the_winning_line_is_drawn(
    browser: HeadlessChromium, server: DisplayServer
) -> None:
    boards = {
        "human": ((-1, 1, 1, 0, -1, 1, 0, 0, -1), (1, 5, 9)),
        "drones": ((1, -1, 0, 1, -1, 0, 1, 0, 0), (1, 4, 7)),
        "draw": ((1, -1, 1, 1, -1, -1, -1, 1, 1), None),
    }
    looks = {}
    for seq, (outcome, (board, line)) in enumerate(boards.items(), start=1):
        server.publish(
            DisplaySnapshot(
                seq=seq,
                t_ns=seq,
                board=board,
                phase="game_over",
                outcome=outcome,
                winning_line=line,
                cue_kind="result",
                cue_seq=seq,
            )
        )
        if seq == 1:
            browser.open(server.url())
        _wait_seq(browser, seq)
        looks[outcome] = browser.evaluate(
            "[getComputedStyle(document.getElementById('cue-text')).color,"
            " getComputedStyle(document.getElementById('cue')).backgroundColor,"
            " getComputedStyle(document.getElementById('celebration')).display,"
            " document.getElementById('win-line').classList.contains('shown'),"
            " Array.from(document.querySelectorAll('.cell.win')).map(c => Number(c.dataset.cell))]"
        )
        assert looks[outcome][3] == (line is not None)
        assert looks[outcome][4] == (list(line) if line else [])
    person = browser.evaluate("getComputedStyle(document.querySelector('.legend-o')).color")
    assert looks["human"][0] == person  # "You win" in the person's colour, with a celebration
    assert looks["human"][2] == "block" and looks["drones"][2] == looks["draw"][2] == "none"
    assert len({tuple(v[:2]) for v in looks.values()}) == 3  # three endings, three looks


def test_reduced_motion_stops_the_pulse_and_the_celebration(server: DisplayServer) -> None:
    server.publish(
        DisplaySnapshot(
            seq=1,
            t_ns=0,
            turn="drones",
            phase="drone_turn",
            heading_cell=2,
            heading_drone=1,
            heading_state="coming",
            board=(0, 0, 0, 0, -1, 0, 0, 0, 0),
        )
    )
    with HeadlessChromium(width=1024, height=768, timeout_s=15.0) as page:
        page.send(
            "Emulation.setEmulatedMedia",
            {"features": [{"name": "prefers-reduced-motion", "value": "reduce"}]},
        )
        page.open(server.url())
        _wait_seq(page, 1)
        assert (
            page.evaluate("getComputedStyle(document.querySelector('.cell.heading')).animationName") == "none"
        )
    with HeadlessChromium(width=1024, height=768, timeout_s=15.0) as page:
        page.open(server.url())
        _wait_seq(page, 1)
        assert (
            page.evaluate("getComputedStyle(document.querySelector('.cell.heading')).animationName")
            == "pulse"
        )


@pytest.mark.parametrize(("width", "height"), VIEWPORTS)
def test_the_attract_screen_fits_each_layout(width: int, height: int) -> None:
    with DisplayServer(port=0, lang="de") as display:
        display.publish(
            DisplaySnapshot(
                seq=1,
                t_ns=0,
                phase="attract",
                turn="human",
                first_mover="human",
                tally={"drones": 1234, "human": 567, "draw": 890, "games": 2691},
            )
        )
        with HeadlessChromium(width=width, height=height, timeout_s=15.0) as page:
            page.open(display.url())
            _wait_seq(page, 1)
            assert page.evaluate("document.body.dataset.attract") == "true"
            boxes = page.evaluate(
                "Array.from(document.querySelectorAll("
                "'.attract-title, .steps li, .attract-cue, .attract-tally')).map(n => {"
                " const r = n.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })"
            )
            assert len(boxes) == 6
            for left, top, right, bottom in boxes:
                assert left >= 0 and top >= 0 and right <= width + 0.5 and bottom <= height + 0.5
            assert "1234" in page.evaluate("document.getElementById('attract-tally').textContent")


def test_the_arena_view_puts_each_drone_where_the_snapshot_says(played_game: dict[str, Any]) -> None:
    snap = _layout_scenes(played_game)["flying"]
    arena = snap.arena
    with DisplayServer(port=0) as display, HeadlessChromium(width=1366, height=768, timeout_s=15.0) as page:
        page.send(
            "Emulation.setEmulatedMedia",
            {"features": [{"name": "prefers-reduced-motion", "value": "reduce"}]},
        )
        display.publish(snap)
        page.open(display.url())
        _wait_seq(page, snap.seq)
        board, circles, paths = page.evaluate(
            "(() => { const box = e => { const r = e.getBoundingClientRect();"
            " return [r.left, r.top, r.width, r.height]; };"
            " return [box(document.querySelector('.a-board')),"
            " Array.from(document.querySelectorAll('.a-drone circle')).map(box),"
            " Array.from(document.querySelectorAll('.a-path')).map(p => p.points.numberOfItems)]; })()"
        )
    (cx, cy), (sx, sy) = arena["board_center_m"], arena["board_size_m"]
    assert len(circles) == len(snap.drones)
    for drone, (left, top, width, height) in zip(snap.drones, circles, strict=True):
        x = cx - sx / 2 + (left + width / 2 - board[0]) / board[2] * sx
        y = cy + sy / 2 - (top + height / 2 - board[1]) / board[3] * sy
        assert abs(x - drone.position_m[0]) < 0.02 and abs(y - drone.position_m[1]) < 0.02, drone.number
    assert paths == [len(d.path_m) for d in snap.drones]
    assert any(paths)
