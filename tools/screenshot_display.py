"""Save PNGs of the visitor and operator pages, rendered by headless Chromium.

Without --url it plays one simulated game through the real display feed (the same wiring as
`swarmplay kiosk --sim --display`), keeps every snapshot the feed published, and photographs the
pages at chosen moments of that game, each on its own display server (the figures in
docs/DISPLAY.md are made this way):

    python tools/screenshot_display.py --out-dir docs/figures

  visitor.png           1920x1080, a drone in flight: heat map, reason, arena view with its path
  visitor-result.png    1366x768, the result with the winning line and the tally that counts it
  visitor-portrait.png  1080x1920, the same flight on a portrait screen (German, --lang de)
  visitor-attract.png   1024x768, the attract screen between games
  operator.png          1280x720, the operator page during the flight

With --url it photographs a display that is already running, e.g. during
`swarmplay demo --realtime --display`:

    python tools/screenshot_display.py --url http://127.0.0.1:8321 --out-dir /tmp/shots

Needs Chromium (Debian: apt-get install chromium); exits 2 with one line if there is none.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path

from swarmplay_rt.display.browser import BrowserError, HeadlessChromium, find_chromium
from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.display.snapshot import DisplaySnapshot

PAGES = ("visitor", "operator")

SHOTS = (
    # (file name, scene, page, width, height, language)
    ("visitor.png", "flying", "visitor", 1920, 1080, "en"),
    ("visitor-result.png", "result", "visitor", 1366, 768, "en"),
    ("visitor-portrait.png", "flying", "visitor", 1080, 1920, "de"),
    ("visitor-attract.png", "attract", "visitor", 1024, 768, "en"),
    ("operator.png", "flying", "operator", 1280, 720, "en"),
)

SAMPLE_TALLY = {"drones": 31, "human": 9, "draw": 22, "games": 62}
"""The tally read back from earlier records in the pictures (a session that has run a while)."""


def game_snapshots(seed: int = 6) -> list[DisplaySnapshot]:
    """Every snapshot the display feed publishes during one simulated game (seeded)."""
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.display.feed import DisplayFeed
    from swarmplay_rt.sim.human import HumanConfig

    class Recorder:
        def __init__(self) -> None:
            self.snapshots: list[DisplaySnapshot] = []

        def publish(self, snapshot: DisplaySnapshot) -> None:
            self.snapshots.append(snapshot)

    recorder = Recorder()
    feed = DisplayFeed(recorder, None, base_tally=SAMPLE_TALLY)
    world = build_sim_world(
        SimOptions(seed=seed, games=1, human=HumanConfig(think_s=(0.2, 0.5), react_s=(0.1, 0.3))),
        extra_cues=[feed],
        on_event=feed.on_event,
        extra_stages=[("display", feed.stage)],
    )
    feed.attach(world)
    world.run()
    return recorder.snapshots


def scenes(snapshots: Sequence[DisplaySnapshot]) -> dict[str, DisplaySnapshot]:
    """The moments the figures show: attract, a drone in flight (late in the game), the result."""
    flying = [s for s in snapshots if s.heading_state == "flying" and s.move_reason is not None]
    if not flying:
        raise ValueError("the game had no drone flight to show")
    moves = sorted({s.cue_seq for s in flying})
    late = [s for s in flying if s.cue_seq == moves[-2 if len(moves) > 1 else -1]]
    result = next(s for s in snapshots if s.outcome is not None and s.cue_kind == "result")
    attract = dataclasses.replace(snapshots[0], phase="attract", turn="human", first_mover="human")
    return {"attract": attract, "flying": late[len(late) // 2], "result": result}


def _settle(browser: HeadlessChromium) -> None:
    browser.evaluate("new Promise(r => setTimeout(r, 400))")  # transitions and the text fit done


def capture(base_url: str, out_dir: Path, *, width: int, height: int) -> list[Path]:
    """Open each page of a running display at base_url, wait for its first snapshot, save PNGs."""
    out_dir.mkdir(parents=True, exist_ok=True)
    saved = []
    with HeadlessChromium(width=width, height=height) as browser:
        for page in PAGES:
            browser.open(base_url + ("/" if page == "visitor" else "/operator"))
            browser.wait_for("document.body.dataset.seq !== undefined && document.body.dataset.seq !== '-1'")
            _settle(browser)
            saved.append(browser.screenshot(out_dir / f"{page}.png"))
    return saved


def capture_game(out_dir: Path, *, seed: int = 6) -> list[Path]:
    """The figures of docs/DISPLAY.md from one simulated game (see SHOTS)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    picked = scenes(game_snapshots(seed))
    saved = []
    for name, scene, page, width, height, lang in SHOTS:
        with (
            DisplayServer(port=0, lang=lang) as display,
            HeadlessChromium(width=width, height=height) as browser,
        ):
            display.publish(picked[scene])
            browser.open(display.url(page))
            browser.wait_for(f"document.body.dataset.seq === '{picked[scene].seq}'")
            _settle(browser)
            saved.append(browser.screenshot(out_dir / name))
    return saved


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path("docs/figures"), help="where the PNGs go")
    parser.add_argument("--url", help="a running display (http://HOST:PORT); default: a simulated game")
    parser.add_argument("--seed", type=int, default=6, help="seed of the simulated game (default 6)")
    parser.add_argument("--width", type=int, default=1280, help="viewport width with --url, CSS pixels")
    parser.add_argument("--height", type=int, default=720, help="viewport height with --url, CSS pixels")
    args = parser.parse_args(argv)
    if find_chromium() is None:
        print("screenshot_display: no Chromium on PATH (Debian: apt-get install chromium)", file=sys.stderr)
        return 2
    try:
        if args.url:
            saved = capture(args.url.rstrip("/"), args.out_dir, width=args.width, height=args.height)
        else:
            saved = capture_game(args.out_dir, seed=args.seed)
    except BrowserError as exc:
        print(f"screenshot_display: {exc}", file=sys.stderr)
        return 2
    for path in saved:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
