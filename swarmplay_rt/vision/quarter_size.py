"""A grey image shrunk to a quarter of its width and height by area averaging: the values of
`cv2.resize(..., INTER_AREA)`, computed the way OpenCV computes them, in less of the time.

The top-down image is 256 pixels wide (four to a quarter pixel exactly) and mostly not a
multiple of four high, where OpenCV takes its general area path: per row, the mean of each four
pixels (sums of bytes times 0.25, exact in float32), then per output row the weighted sum of the
rows it covers (a partial one at each end), in that order, rounded to the nearest byte. The same
float32 products and sums here, on whole rows at once. An image of another shape goes to OpenCV.
"""

from __future__ import annotations

import functools
import math

import cv2
import numpy as np

_LOW_BYTES = np.uint32(0x00FF00FF)


def quarter_size(grey: np.ndarray) -> np.ndarray:
    """cv2.resize(grey, (w // 4, h // 4), interpolation=cv2.INTER_AREA) of a uint8 (h, w) image."""
    h, w = grey.shape
    if w % 4 or not h % 4 or h < 8 or not grey.flags.c_contiguous:
        # another width, or a height OpenCV shrinks by its integer path (rounded sums)
        return cv2.resize(grey, (w // 4, h // 4), interpolation=cv2.INTER_AREA)
    words = grey.view(np.uint32)  # each four pixels of a row in one word
    pairs = words & _LOW_BYTES
    pairs += (words >> 8) & _LOW_BYTES  # two sums of two bytes each, in the low and high halves
    sums = (pairs & 0xFFFF) + (pairs >> 16)
    rows = sums.astype(np.float32)
    rows *= np.float32(0.25)
    index, weight = _row_weights(h, h // 4)
    out = rows[index[:, 0]] * weight[:, 0:1]
    for k in range(1, index.shape[1]):  # zero weights past a row's last: adding 0.0 changes nothing
        out += rows[index[:, k]] * weight[:, k : k + 1]
    np.rint(out, out=out)  # as cvRound: to nearest, halves to even
    np.clip(out, 0, 255, out=out)
    return out.astype(np.uint8)


@functools.lru_cache(maxsize=16)
def _row_weights(size: int, out_size: int) -> tuple[np.ndarray, np.ndarray]:
    """Per output row, the input rows it covers and their weights (float32), as OpenCV's
    `computeResizeAreaTab` makes them (imgproc/src/resize.cpp), padded with zero weights."""
    scale = size / out_size
    rows = []
    for d in range(out_size):
        f1 = d * scale
        f2 = f1 + scale
        cell = min(scale, size - f1)
        s1, s2 = math.ceil(f1), math.floor(f2)
        s2 = min(s2, size - 1)
        s1 = min(s1, s2)
        row = []
        if s1 - f1 > 1e-3:
            row.append((s1 - 1, (s1 - f1) / cell))
        row += [(s, 1.0 / cell) for s in range(s1, s2)]
        if f2 - s2 > 1e-3:
            row.append((s2, min(f2 - s2, 1.0, cell) / cell))
        rows.append(row)
    width = max(len(row) for row in rows)
    index = np.zeros((out_size, width), np.intp)
    weight = np.zeros((out_size, width), np.float32)
    for d, row in enumerate(rows):
        for k, (s, w) in enumerate(row):
            index[d, k], weight[d, k] = s, w
    index.flags.writeable = weight.flags.writeable = False
    return index, weight
