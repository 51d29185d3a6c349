"""Save a PNG of the visitor page and of the operator page, rendered by headless Chromium.

Without --url it starts its own display server on a free loopback port and publishes one
representative mid-game snapshot (the figures in docs/DISPLAY.md are made this way):

    python tools/screenshot_display.py --out-dir docs/figures

With --url it photographs a display that is already running, e.g. during
`swarmplay demo --realtime --display`:

    python tools/screenshot_display.py --url http://127.0.0.1:8321 --out-dir /tmp/shots

Needs Chromium (Debian: apt-get install chromium); exits 2 with one line if there is none.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from swarmplay_rt.display.browser import BrowserError, HeadlessChromium, find_chromium
from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.display.snapshot import CameraStatus, DisplaySnapshot, DroneStatus, LoopStatus

PAGES = ("visitor", "operator")


def sample_snapshot() -> DisplaySnapshot:
    """A game in progress: O on 5 and 3, X on 1, drone 2 about to fly to cell 7."""
    return DisplaySnapshot(
        seq=12,
        t_ns=84_250_000_000,
        board=(1, 0, -1, 0, -1, 0, 0, 0, 0),
        heading_cell=7,
        heading_drone=2,
        turn="drones",
        phase="drone_turn",
        cue_kind="drone_coming",
        cue_text="Drone 2 is coming to cell 7",
        cue_seq=9,
        tally={"drones": 3, "human": 1, "draw": 2, "games": 6},
        first_mover="human",
        strategy="q_table",
        drones=(
            DroneStatus(0, "on_cell", 3.92, 0.97, True, 2.0, (0.17, 0.2, 0.0)),
            DroneStatus(1, "takeoff", 3.81, 0.95, True, 3.0, (-0.62, -0.45, 0.05)),
            DroneStatus(2, "on_pad", 3.58, 0.91, True, 2.0, (-0.62, -0.25, 0.0)),
            DroneStatus(3, "on_pad", 4.05, 0.74, True, 12.0, (-0.62, -0.05, 0.0)),
            DroneStatus(4, "on_pad", math.nan, 0.0, False, math.inf, None),
        ),
        loop=LoopStatus(p50_ms=0.61, p99_ms=2.4, max_ms=14.8, overruns=1, ticks=8425),
        camera=CameraStatus(
            ("drone", "empty", "human", "empty", "human", "empty", "empty", "empty", "empty"), False, 36.0
        ),
        faults=("84.1 s drone 5: no link, replaced by a spare",),
        last_records=(
            {"game": 5, "winner": "drones", "moves": 7, "first": "drones"},
            {"game": 6, "winner": "draw", "moves": 9, "first": "human"},
        ),
    )


def _base_url(url: str) -> str:
    return url.rstrip("/")


def capture(base_url: str, out_dir: Path, *, width: int, height: int) -> list[Path]:
    """Open each page of the display at base_url, wait for its first snapshot, save PNGs."""
    out_dir.mkdir(parents=True, exist_ok=True)
    saved = []
    with HeadlessChromium(width=width, height=height) as browser:
        for page in PAGES:
            browser.open(base_url + ("/" if page == "visitor" else "/operator"))
            browser.wait_for("document.body.dataset.seq !== undefined && document.body.dataset.seq !== '-1'")
            browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            saved.append(browser.screenshot(out_dir / f"{page}.png"))
    return saved


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path("docs/figures"), help="where the PNGs go")
    parser.add_argument(
        "--url", help="a running display (http://HOST:PORT); default: a sample on its own server"
    )
    parser.add_argument("--width", type=int, default=1280, help="viewport width, CSS pixels")
    parser.add_argument("--height", type=int, default=720, help="viewport height, CSS pixels")
    args = parser.parse_args(argv)
    if find_chromium() is None:
        print("screenshot_display: no Chromium on PATH (Debian: apt-get install chromium)", file=sys.stderr)
        return 2
    try:
        if args.url:
            saved = capture(_base_url(args.url), args.out_dir, width=args.width, height=args.height)
        else:
            with DisplayServer(port=0) as display:
                display.publish(sample_snapshot())
                saved = capture(_base_url(display.url()), args.out_dir, width=args.width, height=args.height)
    except BrowserError as exc:
        print(f"screenshot_display: {exc}", file=sys.stderr)
        return 2
    for path in saved:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
