"""tools/screenshot_display.py saves a PNG of each page; the headless-browser driver under it."""

from __future__ import annotations

import importlib.util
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


def _pixels_near(image, rgb: tuple[int, int, int], tolerance: int = 30) -> int:
    """How many pixels of a BGR image are within `tolerance` of the colour rgb in every channel."""
    import numpy as np

    target = np.array(rgb[::-1], dtype=np.int16)
    return int((np.abs(image.astype(np.int16) - target) <= tolerance).all(axis=2).sum())


X_BLUE = (0x37, 0xB6, 0xFF)  # the drones' colour in display.css
O_AMBER = (0xFF, 0xB0, 0x20)  # the person's colour
HEADING_GREEN = (0x7C, 0xFF, 0x6B)  # the heading cell and the flying drone's path


@pytest.mark.browser
@pytest.mark.skipif(
    find_chromium() is None, reason="no Chromium on PATH (Debian package: apt-get install chromium)"
)
def test_the_tool_photographs_the_moments_of_a_simulated_game(tmp_path: Path) -> None:
    import cv2

    tool = _load_tool()
    assert tool.main(["--out-dir", str(tmp_path)]) == 0
    for name, _scene, _page, width, height, _lang in tool.SHOTS:
        image = cv2.imread(str(tmp_path / name))
        assert image is not None, name
        assert image.shape[:2] == (height, width), name
        assert image.std() > 20, f"{name} is nearly blank"
    flight = cv2.imread(str(tmp_path / "visitor.png"))
    # marks of both sides on the board and the highlighted target cell of the flying drone
    assert _pixels_near(flight, X_BLUE) > 5000
    assert _pixels_near(flight, O_AMBER) > 5000
    assert _pixels_near(flight, HEADING_GREEN) > 2000
    result = cv2.imread(str(tmp_path / "visitor-result.png"))
    attract = cv2.imread(str(tmp_path / "visitor-attract.png"))
    assert _pixels_near(attract, HEADING_GREEN) < _pixels_near(flight, HEADING_GREEN) / 4  # no heading cell
    assert not (result == flight[:768, :1366]).all()


def test_the_scenes_are_taken_from_the_game_the_feed_published() -> None:
    tool = _load_tool()
    snapshots = tool.game_snapshots(6)
    picked = tool.scenes(snapshots)
    flying = picked["flying"]
    assert flying in snapshots and picked["result"] in snapshots
    assert flying.board[flying.heading_cell - 1] == 0  # the drone heads to an empty cell
    assert flying.move_scores is not None and flying.move_scores[flying.heading_cell - 1] is not None
    result = picked["result"]
    assert result.tally["games"] == tool.SAMPLE_TALLY["games"] + 1  # counted with its result
    assert picked["attract"].board == (0,) * 9


def test_a_browser_that_cannot_start_says_so_and_leaves_nothing_behind(tmp_path: Path) -> None:
    from swarmplay_rt.display.browser import BrowserError, HeadlessChromium

    fake = tmp_path / "not-a-browser"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    browser = HeadlessChromium(str(fake), timeout_s=5.0)
    with pytest.raises(BrowserError, match="closed the DevTools pipe"):
        browser.start()
    assert browser._process is None and browser._profile is None
