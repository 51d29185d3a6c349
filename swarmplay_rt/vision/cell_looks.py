"""A cell's look, as the reader keeps it for the board as last confirmed: the normalised image of
its inside shrunk to a thumbnail, and the same of its darkest pixels (an erosion) shrunk too."""

from __future__ import annotations

import cv2
import numpy as np


def cell_looks(
    norm: np.ndarray, boxes: list[tuple[int, int, int, int]], thumb: int, kernel: np.ndarray
) -> list[np.ndarray]:
    """Per box (x0, y0, x1, y1) of `norm` (float32): (2, thumb, thumb), `norm` there averaged to
    thumb x thumb (INTER_AREA), and its erosion by `kernel` (3 x 3) averaged the same way.

    Boxes of one size are done side by side in one row, the values exactly those of each box on
    its own: between boxes a column of +inf, which an erosion never takes (as its own border
    outside a box), and the area average, at the same scale, weighs each output pixel's inputs
    from its own box alone, in the same order."""
    sizes = {(x1 - x0, y1 - y0) for x0, y0, x1, y1 in boxes}
    if len(sizes) != 1 or kernel.shape != (3, 3):
        return [_one_look(norm[y0:y1, x0:x1], thumb, kernel) for x0, y0, x1, y1 in boxes]
    ((w, h),) = sizes
    if w % thumb:  # the area average's columns must not straddle two boxes
        return [_one_look(norm[y0:y1, x0:x1], thumb, kernel) for x0, y0, x1, y1 in boxes]
    n = len(boxes)
    row = np.full((h, n, w + 1), np.inf, np.float32)
    for i, (x0, y0, x1, y1) in enumerate(boxes):
        row[:, i, :w] = norm[y0:y1, x0:x1]
    dark = cv2.erode(row.reshape(h, n * (w + 1)), kernel).reshape(h, n, w + 1)
    side_by_side = np.concatenate((row[:, :, :w], dark[:, :, :w]), axis=1).reshape(h, 2 * n * w)
    small = cv2.resize(side_by_side, (2 * n * thumb, thumb), interpolation=cv2.INTER_AREA)
    small = small.reshape(thumb, 2, n, thumb)
    return [np.stack((small[:, 0, i], small[:, 1, i])) for i in range(n)]


def _one_look(crop: np.ndarray, thumb: int, kernel: np.ndarray) -> np.ndarray:
    dark = cv2.erode(crop, kernel)
    return np.stack(
        [
            cv2.resize(crop, (thumb, thumb), interpolation=cv2.INTER_AREA),
            cv2.resize(dark, (thumb, thumb), interpolation=cv2.INTER_AREA),
        ]
    )
