"""tools/screenshot_display.py saves a PNG of each page; the headless-browser driver under it."""

from __future__ import annotations

import importlib.util
import struct
import sys
from pathlib import Path
from types import ModuleType

import pytest

from swarmplay_rt.display.browser import find_chromium

TOOL = Path(__file__).resolve().parents[1] / "tools" / "screenshot_display.py"


def _load_tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("screenshot_display", TOOL)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.browser
@pytest.mark.skipif(
    find_chromium() is None, reason="no Chromium on PATH (Debian package: apt-get install chromium)"
)
def test_the_tool_saves_a_png_of_each_page_at_the_asked_size(tmp_path: Path) -> None:
    tool = _load_tool()
    assert tool.main(["--out-dir", str(tmp_path), "--width", "800", "--height", "450"]) == 0
    for page in ("visitor", "operator"):
        data = (tmp_path / f"{page}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = struct.unpack(">II", data[16:24])
        assert (width, height) == (800, 450)


def test_the_sample_snapshot_is_a_plausible_mid_game() -> None:
    snap = _load_tool().sample_snapshot()
    assert snap.board[snap.heading_cell - 1] == 0  # the drone heads to an empty cell
    assert snap.turn == "drones"
    assert snap.tally["games"] == sum(snap.tally[k] for k in ("drones", "human", "draw"))


def test_a_browser_that_cannot_start_says_so_and_leaves_nothing_behind(tmp_path: Path) -> None:
    from swarmplay_rt.display.browser import BrowserError, HeadlessChromium

    fake = tmp_path / "not-a-browser"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    browser = HeadlessChromium(str(fake), timeout_s=5.0)
    with pytest.raises(BrowserError, match="closed the DevTools pipe"):
        browser.start()
    assert browser._process is None and browser._profile is None
