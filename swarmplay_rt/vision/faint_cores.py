"""Which cells hold a pixel darker than a faint object's core away from the grid lines: the board
reader's faint-object test (a drone of light parts in a cell that reads empty) needs one, so a
cell without one skips it. All nine cells at once, on the grid's inside."""

from __future__ import annotations

import cv2
import numpy as np

_NEAR_LINES = np.ones((5, 5), np.uint8)  # within 2 pixels of a line pixel: the test's own reach


def faint_cores(
    norm: np.ndarray, lines: np.ndarray, boxes: list[tuple[int, int, int, int]], core: float
) -> list[bool]:
    """Per box (x0, y0, x1, y1; at least 2 pixels inside the image): whether some pixel of `norm`
    (float32, under the local white) is darker than `core` and more than 2 pixels from every
    pixel of `lines`. The lines are dilated once over all boxes with 2 pixels around them, which
    for each box is its own dilation."""
    x0, y0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
    x1, y1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
    near = cv2.dilate(lines[y0 - 2 : y1 + 2, x0 - 2 : x1 + 2], _NEAR_LINES)[2:-2, 2:-2]
    dark = (norm[y0:y1, x0:x1] < core) & (near == 0)
    return [bool(dark[b[1] - y0 : b[3] - y0, b[0] - x0 : b[2] - x0].any()) for b in boxes]
