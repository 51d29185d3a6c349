"""Which pixels are clearly coloured (skin, sleeves, kraft card): the board, lines and ink are grey."""

from __future__ import annotations

import cv2
import numpy as np

COLOUR_SATURATION = 70  # of 255: skin and sleeves are above, white board and black ink far below


def colourful(top_bgr: np.ndarray) -> np.ndarray:
    """Pixels clearly coloured and not dark (skin, sleeves, kraft); the board, lines and ink are grey."""
    hsv = cv2.cvtColor(top_bgr, cv2.COLOR_BGR2HSV)
    # (S > COLOUR_SATURATION) & (V > 60) in one pass, as 0/1 bytes viewed as bool
    mask = cv2.inRange(hsv, (0, COLOUR_SATURATION + 1, 61), (255, 255, 255))
    return cv2.min(mask, 1, dst=mask).view(bool)
