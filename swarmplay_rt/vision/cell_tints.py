"""Which share of each cell's inside is skin or clothes coloured, tested on every third pixel each
way (enough for a share): the samples of all nine cells gathered into one image and tested at
once, exactly the pixels `top[y0:y1:3, x0:x1:3]` of each cell's box."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


class CellTints:
    """The sampled pixels of the nine cells' boxes (x0, y0, x1, y1; rows of cells share their
    rows, columns their columns, as the grid's cells do)."""

    def __init__(self, boxes: list[tuple[int, int, int, int]]) -> None:
        self._rows = [np.arange(boxes[3 * r][1], boxes[3 * r][3], 3) for r in range(3)]
        self._cols = [np.arange(boxes[c][0], boxes[c][2], 3) for c in range(3)]
        if any(boxes[3 * r + c][1::2] != boxes[3 * r][1::2] for r in range(3) for c in range(3)) or any(
            boxes[3 * r + c][::2] != boxes[c][::2] for r in range(3) for c in range(3)
        ):
            raise ValueError("the cells' boxes are not a grid's")
        self._at_rows = np.concatenate(self._rows)
        self._at_cols = np.concatenate(self._cols)
        self._r0 = np.cumsum([0] + [len(r) for r in self._rows]).tolist()
        self._c0 = np.cumsum([0] + [len(c) for c in self._cols]).tolist()

    def counts(
        self, top_bgr: np.ndarray, coloured: Callable[[np.ndarray], np.ndarray]
    ) -> list[tuple[int, int]]:
        """Per cell: (samples `coloured` says are coloured, samples)."""
        mask = coloured(
            top_bgr.take(self._at_rows, axis=0).take(self._at_cols, axis=1)
        )  # a quarter of np.ix_'s time
        r0, c0 = self._r0, self._c0
        return [
            (
                int(np.count_nonzero(mask[r0[r] : r0[r + 1], c0[c] : c0[c + 1]])),
                len(self._rows[r]) * len(self._cols[c]),
            )
            for r in range(3)
            for c in range(3)
        ]

    def one(
        self, top_bgr: np.ndarray, cell: int, coloured: Callable[[np.ndarray], np.ndarray]
    ) -> tuple[int, int]:
        """`counts` of one cell alone (for a frame with few cells to test)."""
        rows, cols = self._rows[cell // 3], self._cols[cell % 3]
        sample = top_bgr[rows[0] : rows[-1] + 1 : 3, cols[0] : cols[-1] + 1 : 3]
        return int(np.count_nonzero(coloured(sample))), len(rows) * len(cols)
