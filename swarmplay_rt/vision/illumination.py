"""The local white of the top-down image: what the board's white would be at each pixel, so that
dividing by it leaves the board at about 1.0 and ink near 0.1-0.3 under any light gradient or soft
shadow, on any light card."""

from __future__ import annotations

import cv2
import numpy as np

from swarmplay_rt.vision.quarter_size import quarter_size


def local_whites(grey: np.ndarray, cell_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Local whites (float32, of a quarter-size copy, blurred) of the grey top-down image of cells
    `cell_px` wide: the envelope (a max filter wider than any mark and most cards) and the board's
    white (a closing: that max filter, then as wide a min filter). The envelope carries a steep
    shadow's bright side half its width into the shade (a light propeller disc there looked as
    dark as ink): ink is judged under the board's white (it follows a linear ramp exactly). The
    hand test keeps the envelope (under its own white a sleeve over the floor looks as even as
    the floor)."""
    h, w = grey.shape
    small = quarter_size(grey)  # cv2.resize(grey, (w // 4, h // 4), interpolation=cv2.INTER_AREA)
    k = round(1.3 * cell_px / 4) | 1
    square = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    envelope = cv2.dilate(small, square)
    board = cv2.erode(envelope, square)
    out = []
    for small_white in (envelope, board):
        background = cv2.resize(cv2.blur(small_white, (5, 5)), (w, h), interpolation=cv2.INTER_LINEAR)
        cv2.max(background, 8, dst=background)  # on the bytes: the same, and a tenth of np.maximum's time
        out.append(background.astype(np.float32))
    return out[0], out[1]
