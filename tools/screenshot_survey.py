"""Save a PNG of the survey page at tablet size (800 x 1280 CSS px), rendered by headless Chromium,
with a survey open and two answers tapped. The figure in docs/STUDY.md is made this way:

    python tools/screenshot_survey.py --out docs/figures/survey.png

Nothing is stored: the survey desk writes to memory. Needs Chromium (Debian: apt-get install
chromium); exits 2 with one line if there is none.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from swarmplay_rt.display.browser import BrowserError, HeadlessChromium, find_chromium
from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.display.survey import PlayedGame, SurveyDesk
from swarmplay_rt.match.records import MemoryRecords


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/survey.png"))
    args = parser.parse_args(argv)
    if find_chromium() is None:
        print("screenshot_survey: no Chromium on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    desk = SurveyDesk(MemoryRecords())
    try:
        with DisplayServer(port=0) as server:
            server.attach_survey(desk)
            desk.open([PlayedGame(1, "rl", "drones", "draw"), PlayedGame(2, "rl", "human", "drones")])
            with HeadlessChromium(width=800, height=1280) as browser:
                browser.open(server.url("survey"))
                browser.wait_for("document.body.dataset.view === 'form'")
                for key, value in (("excitement", 5), ("engagement", 4)):
                    selector = f'.question[data-key="{key}"] button[data-value="{value}"]'
                    browser.evaluate(f"document.querySelector({selector!r}).click()")
                args.out.parent.mkdir(parents=True, exist_ok=True)
                browser.screenshot(args.out)
    except BrowserError as exc:
        print(f"screenshot_survey: {exc}", file=sys.stderr)
        return 2
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
