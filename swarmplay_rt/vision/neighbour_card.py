"""What covers a partly hidden O's ring, when it is coloured: a neighbour's card, or fingers?

A kraft (or other coloured) card looks like skin by its colour alone. It is told apart by what a
card is: one region of one colour (under the local white) that ends on the board (a hand goes on
into an arm or a sleeve), about as full as its outline (a square, askew: a hand spreads into
fingers with gaps between them), no larger than a large card, with its own printed mark inside
it: the ink of a mark centred in another cell lies within the region's outline.
"""

from __future__ import annotations

import cv2
import numpy as np

SAME_COLOUR = 0.1  # of the local white, in colour space: the cover's own colour
MAX_CARD_CELLS = 2.2  # of a cell's area: a card 1.35 x 95% of a cell across, askew, is under 1.7
MIN_SOLIDITY = 0.9  # region / its convex hull: a card, not a spread hand
WINDOW_CELLS = 2.0  # of a cell beyond the mark each side: the window looked in (a neighbour's whole card)


def is_card(
    top: np.ndarray,
    white: np.ndarray,
    points: tuple[np.ndarray, np.ndarray],
    *,
    window: tuple[int, int, int, int],
    marks_elsewhere: list[tuple[float, float]],
    cell_area_px: float,
) -> bool:
    """Whether the cover at `points` (ys, xs: its pixels over the ring) is a card: see above.
    `window` (x0, y0, x1, y1) bounds the look; `marks_elsewhere` are the centres (x, y) of ink
    blobs centred in other cells."""
    x0, y0, x1, y1 = window
    ys, xs = points
    if ys.size == 0 or not marks_elsewhere:
        return False
    crop = top[y0:y1, x0:x1].astype(np.float32) / white[y0:y1, x0:x1, None]
    cover = np.median(top[ys, xs].astype(np.float32) / white[ys, xs][:, None], axis=0)
    off = crop - cover
    same = (np.einsum("ijk,ijk->ij", off, off) <= SAME_COLOUR**2).astype(np.uint8)
    _, labels = cv2.connectedComponents(same, connectivity=8)
    ids = np.unique(labels[ys - y0, xs - x0])
    ids = ids[ids > 0]
    if ids.size == 0:
        return False
    region = np.isin(labels, ids).astype(np.uint8)
    if region[0].any() or region[-1].any() or region[:, 0].any() or region[:, -1].any():
        return False  # runs on beyond the window: not a card's size (an arm goes on)
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    outline = max(contours, key=cv2.contourArea)
    filled = np.zeros_like(region)
    cv2.drawContours(filled, [outline], -1, 1, thickness=-1)  # its own mark's hole filled in
    area = float(np.count_nonzero(filled))
    hull = float(cv2.contourArea(cv2.convexHull(outline)))
    if area > MAX_CARD_CELLS * cell_area_px or hull <= 0 or area < MIN_SOLIDITY * hull:
        return False
    h, w = filled.shape
    for mx, my in marks_elsewhere:
        x, y = round(mx) - x0, round(my) - y0
        if 0 <= x < w and 0 <= y < h and filled[y, x]:
            return True  # a mark printed on it, centred in another cell: that cell's card
    return False
