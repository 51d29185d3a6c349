"""The display pages in a real headless Chromium, driven over the DevTools pipe.

Each test serves snapshots from a scripted sequence and reads the page's DOM as it updates live
(no reload: a marker set in the page at the start must survive). Skips only where no Chromium is
installed (Debian: apt-get install chromium).
"""

from __future__ import annotations

import dataclasses
import json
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


def test_visitor_page_follows_a_scripted_game_live(browser: HeadlessChromium, server: DisplayServer) -> None:
    game = Script()
    server.publish(game.next(turn="human", phase="human_turn", cue=("your_turn", "Your turn")))
    _open_live(browser, server.url(), game.seq)
    assert _board(browser) == ["empty:"] * 9
    assert _text(browser, "turn") == "Your turn"
    assert _text(browser, "cue-text") == "Your turn"
    assert browser.evaluate("window.swarmplayDisplay.cuesPlayed") == 0  # the cue already showing stays quiet

    # The person puts an O on cell 5; the swarm answers with drone 3 to cell 1 (highlighted before take-off).
    game.board[4] = -1
    server.publish(
        game.next(
            turn="drones",
            phase="drone_turn",
            heading_cell=1,
            heading_drone=3,
            cue=("drone_coming", "Drone 3 is coming to cell 1"),
        )
    )
    _wait_seq(browser, game.seq)
    board = _board(browser)
    assert board[4] == "human:O"
    assert board[0] == "empty*:"
    assert (
        browser.evaluate("document.querySelector('[data-cell=\"1\"] .heading-label').textContent")
        == "Drone 3"
    )
    assert _text(browser, "cue-text") == "Drone 3 is coming to cell 1"
    assert _text(browser, "turn") == "Drones' turn"
    assert browser.evaluate("window.swarmplayDisplay.lastSound") == "drone_coming"
    # three beeps through the Web Audio API (the page has no audio files)
    assert browser.evaluate("window.SwarmplaySounds.counts.notesScheduled") == 3

    # Drone 3 has landed on cell 1: an X, no highlight, the person's turn again.
    game.board[0] = 1
    server.publish(game.next(turn="human", phase="human_turn", cue=("your_turn", "Your turn")))
    _wait_seq(browser, game.seq)
    board = _board(browser)
    assert (board[0], board[4]) == ("drone:X", "human:O")
    assert not any("*" in cell for cell in board)
    assert _text(browser, "turn") == "Your turn"

    # The person completes a line: the result, the tally, and then the request to clear the board.
    game.board = [1, 0, -1, 1, -1, -1, -1, 0, 1]  # O on 3, 5, 7: the person's diagonal
    game.tally.update(human=1, games=1)
    server.publish(game.next(turn="none", phase="game_over", cue=("result", "You win!")))
    _wait_seq(browser, game.seq)
    assert _text(browser, "cue-text") == "You win!"
    assert _text(browser, "turn") == ""
    assert (_text(browser, "tally-human"), _text(browser, "tally-games")) == ("1", "1")
    assert _text(browser, "tally-drones") == "0"
    assert browser.evaluate("window.swarmplayDisplay.lastSound") == "result_win"

    server.publish(game.next(turn="none", phase="clear_board", cue=("clear_board", "Please clear the board")))
    _wait_seq(browser, game.seq)
    assert _text(browser, "cue-text") == "Please clear the board"
    assert browser.evaluate("window.swarmplayDisplay.cuesPlayed") == 4
    assert browser.evaluate("document.body.dataset.connection") == "live"
    assert _still_same_document(browser)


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
        assert _text(browser, "cue-text") == "Place an O card to start"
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
                DroneStatus(0, "on_cell", 3.95, 0.98, True, 3.0, (0.25, -0.5, 0.0)),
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
    assert rows[0][:6] == ["1|", "on_cell|", "3.95 V|ok", "ok|ok", "98 %|ok", "3 ms|ok"]
    assert rows[1][2:6] == ["3.25 V|bad", "ok|ok", "62 %|warn", "150 ms|bad"]
    assert rows[2][2:7] == ["?|unknown", "lost|bad", "0 %|bad", "?|bad", "-|"]
    assert _text(browser, "op-loop-p99") == "1.80 ms"
    assert _text(browser, "op-loop-max") == "12.50 ms"
    assert _text(browser, "op-loop-overruns") == "2"
    assert _text(browser, "op-hand") == "HAND OVER THE BOARD"
    assert _text(browser, "op-camera-age") == "41 ms"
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


class _WatchedDisplay(DisplayServer):
    """A display that, on each new cue, waits until the page shows that very snapshot.

    The simulated game runs on simulated time, so holding the loop here changes nothing in the
    game; it makes every turn boundary observable in the browser, deterministically.
    """

    def __init__(self, browser: HeadlessChromium) -> None:
        super().__init__(port=0)
        self.browser = browser
        self.seen: list[tuple[DisplaySnapshot, list[str], str, str]] = []
        self.failures: list[str] = []
        self._cue_seq = -1

    def publish(self, snapshot: DisplaySnapshot) -> None:
        super().publish(snapshot)
        if snapshot.cue_seq == self._cue_seq:
            return
        self._cue_seq = snapshot.cue_seq
        try:
            _wait_seq(self.browser, snapshot.seq)
            self.seen.append(
                (snapshot, _board(self.browser), _text(self.browser, "cue-text"), _text(self.browser, "turn"))
            )
        except Exception as exc:  # raised here it would become a loop stage fault: keep it for the test
            self.failures.append(f"seq {snapshot.seq}: {exc}")


def test_a_simulated_game_plays_out_on_the_visitor_page(browser: HeadlessChromium) -> None:
    # Wired as `swarmplay kiosk --sim --display` wires it: the match's feed publishes to the server.
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.display.feed import DisplayFeed
    from swarmplay_rt.sim.human import HumanConfig

    display = _WatchedDisplay(browser)
    display.start()
    try:
        browser.open(display.url())
        _wait_seq(browser, -1)
        browser.evaluate("window.__sameDocument = true")
        feed = DisplayFeed(display, None)
        quick_person = HumanConfig(think_s=(0.2, 0.5), react_s=(0.1, 0.3))  # a shorter game, same rules
        world = build_sim_world(
            SimOptions(seed=6, games=1, human=quick_person),
            extra_cues=[feed],
            on_event=feed.on_event,
            extra_stages=[("display", feed.stage)],
        )
        feed.attach(world)
        world.run()
        _wait_seq(browser, display.latest.seq)  # the last one, with the tally after the game
        visitor_cues_played = browser.evaluate("window.swarmplayDisplay.cuesPlayed")
        visitor_tally = _text(browser, "tally-games")
        still_same = _still_same_document(browser)
        # The operator page shows the same rig: a row per drone, the loop's figures, the tally.
        browser.open(display.url("operator"))
        browser.wait_for(f"document.getElementById('op-seq').textContent === '{display.latest.seq}'")
        operator_rows = browser.evaluate("document.querySelectorAll('#op-drones tr').length")
        operator_ticks = int(_text(browser, "op-loop-ticks"))
        operator_tally = _text(browser, "op-tally")
    finally:
        display.stop()

    assert display.failures == []
    assert world.stage_faults == []
    assert world.session.games_finished == 1
    marks = {0: "empty:", 1: "drone:X", -1: "human:O"}
    for snap, board, cue_text, turn in display.seen:
        expected = [marks[v] for v in snap.board]
        if snap.heading_cell is not None:
            expected[snap.heading_cell - 1] = expected[snap.heading_cell - 1].replace(":", "*:", 1)
        assert board == expected, f"seq {snap.seq}"
        assert cue_text == snap.cue_text
        assert turn == {"human": "Your turn", "drones": "Drones' turn", "none": ""}[snap.turn]

    kinds = [snap.cue_kind for snap, *_ in display.seen]
    assert kinds[0] == "start" and "result" in kinds and kinds[-1] == "clear_board"
    comings = [(snap, board) for snap, board, *_ in display.seen if snap.cue_kind == "drone_coming"]
    assert len(comings) >= 2
    for snap, board in comings:  # with the intention cue: the target highlighted, still empty
        assert board[snap.heading_cell - 1] == "empty*:"
        assert snap.cue_text == f"Drone {snap.heading_drone} is coming to cell {snap.heading_cell}"
    filled = [sum(cell != "empty:" for cell in board) for _, board, *_ in display.seen]
    assert filled == sorted(filled) and filled[-1] >= 5  # moves accumulate until the board is cleared
    (record,) = world.records.records  # the game record agrees with what the page showed last
    assert sum(v == 1 for v in display.seen[-1][0].board) == sum(
        m["player"] == "drones" for m in record["moves"]
    )
    assert visitor_cues_played == len(display.seen)
    assert still_same
    assert visitor_tally == "1"
    assert operator_rows == world.options.n_drones
    assert operator_ticks > 0
    assert operator_tally.endswith("of 1")
