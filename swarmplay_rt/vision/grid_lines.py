"""The grid's lines in the top-down image: which ink is line (and is taken out before the cells
are read), and which of the 24 cell-edge segments show their line.

Ink in a band around each line that runs on along it for LINE_RUN of a cell, is thin across it,
and lies in the rows where the line runs elsewhere, is line; where less than 0.6 of a cell of
line shows in a band there is no line (a borderless grid has no frame). A card covers the line
under its mark, so a mark over a line is thick there and keeps its outline.
"""

from __future__ import annotations

import cv2
import numpy as np

LINE_BAND = 0.07  # of a cell each side of a line's centre: lines up to 20 mm on 0.28 m cells, plus error
LINE_RUN = 0.7  # of a cell: ink running on this long along a line's band is the line


class GridLines:
    """The line bands of one canonical geometry (`canonical.CanonicalGeometry`), built once."""

    def __init__(self, geo) -> None:
        self.geometry = geo
        self._open_h = cv2.getStructuringElement(cv2.MORPH_RECT, (round(LINE_RUN * geo.cell_w), 1))
        self._open_v = cv2.getStructuringElement(cv2.MORPH_RECT, (1, round(LINE_RUN * geo.cell_h)))
        self.bands = np.zeros((geo.height, geo.width), bool)
        bh, bw = round(LINE_BAND * geo.cell_h) + 1, round(LINE_BAND * geo.cell_w) + 1
        for k in range(4):
            y, x = round(geo.line_y(k)), round(geo.line_x(k))
            self.bands[y - bh - 1 : y + bh + 2] = True
            self.bands[:, x - bw - 1 : x + bw + 2] = True
        # the four bands of the horizontal (vertical) lines, as row (column) numbers; the crossings
        self._thick_v = cv2.getStructuringElement(cv2.MORPH_RECT, (1, 2 * bh + 4))
        self._thick_h = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * bw + 4, 1))
        ys = [round(geo.line_y(k)) for k in range(4)]
        xs = [round(geo.line_x(k)) for k in range(4)]
        self._band_len, self._band_len_v = 2 * bh + 1, 2 * bw + 1
        self._band_rows = np.concatenate([np.arange(y - bh, y + bh + 1) for y in ys])
        self._band_cols = np.concatenate([np.arange(x - bw, x + bw + 1) for x in xs])
        self._segment_x = np.array([round(geo.line_x(j)) for j in range(4)])
        self._segment_y = np.array([round(geo.line_y(j)) for j in range(4)])
        self._pad = pad = 2 * max(bh, bw) + 5  # more than an opening across a band reaches
        self._wide_rows = np.concatenate([np.arange(y - bh - pad, y + bh + 1 + pad) for y in ys])
        self._wide_cols = np.concatenate([np.arange(x - bw - pad, x + bw + 1 + pad) for x in xs])
        self._wide_rows = np.clip(self._wide_rows, 0, geo.height - 1)
        self._wide_cols = np.clip(self._wide_cols, 0, geo.width - 1)
        self._open_h_v = self._open_v.T.copy()  # the vertical run, on the transposed image
        self._thick_h_t = self._thick_h.T.copy()
        self._crossings = np.zeros((geo.height, geo.width), np.uint8)
        for y in ys:
            for x in xs:
                self._crossings[y - bh : y + bh + 1, x - bw : x + bw + 1] = 1

    def mask(self, ink: np.ndarray) -> np.ndarray:
        """Grid-line ink: in a line's band, running on along it, and thin across it (a mark that
        lies over the band is thick there: a card covers the line under its mark); the crossings.
        The four bands of each direction are gathered into one array and judged together."""
        # openings on the bands only: runs along a line need only its band's own rows (columns);
        # thickness across it the rows (columns) around the band as well (`_wide_*`: the band
        # with `pad` on each side, so the openings there are those of the whole image)
        geo = self.geometry
        rows, cols, pad = self._band_rows, self._band_cols, self._pad
        run_h = cv2.morphologyEx(ink[rows], cv2.MORPH_OPEN, self._open_h)
        thick_v = _unpadded(
            cv2.morphologyEx(ink[self._wide_rows], cv2.MORPH_OPEN, self._thick_v), self._band_len, pad
        )
        lines = np.zeros_like(ink)
        lines[rows] = _at_the_lines(run_h & ~thick_v, self._band_len, geo.cell_w)
        # the columns as rows: the same code for both directions (gathering whole rows of the
        # transposed image, and scattering them back, costs a fraction of column indexing)
        ink_t = cv2.transpose(ink)
        run_v = cv2.morphologyEx(ink_t[cols], cv2.MORPH_OPEN, self._open_h_v)
        thick_h = _unpadded(
            cv2.morphologyEx(ink_t[self._wide_cols], cv2.MORPH_OPEN, self._thick_h_t),
            self._band_len_v,
            pad,
        )
        lines_t = np.zeros_like(ink_t)
        lines_t[cols] = _at_the_lines(run_v & ~thick_h, self._band_len_v, geo.cell_h)
        lines |= cv2.transpose(lines_t)  # the bands are apart: the same as `lines[:, cols] |= ...`
        lines |= ink & self._crossings  # crossings: thick both ways by construction
        return lines

    def segments(self, lines: np.ndarray) -> np.ndarray:
        """(24,) bool: segments 0..11 horizontal (line k, column j at 3k+j), 12..23 vertical,
        each showing its line in `lines` over 60% of its length."""
        band, band_v = self._band_len, self._band_len_v
        rows = lines[self._band_rows].reshape(4, band, -1).any(axis=1)  # (4 lines, x)
        cols = lines[:, self._band_cols].reshape(-1, 4, band_v).any(axis=2).T  # (4 lines, y)
        xs, ys = self._segment_x, self._segment_y
        seen_h = np.add.reduceat(rows, xs, axis=1, dtype=np.int32)[:, :3] >= 0.6 * np.diff(xs)
        seen_v = np.add.reduceat(cols, ys, axis=1, dtype=np.int32)[:, :3] >= 0.6 * np.diff(ys)
        return np.concatenate([seen_h.ravel(), seen_v.ravel()])


def _at_the_lines(run: np.ndarray, band: int, cell_px: float) -> np.ndarray:
    """Only the rows of each band (`band` rows each, stacked) where the line itself runs: a
    ring's edge that touches the band runs along it too, but curves across it, so it fills other
    rows less. No line at all in a band where less than 0.6 of a cell of one shows (a borderless
    grid has no frame)."""
    counts = np.add.reduce(run, axis=1, dtype=np.int32).reshape(-1, band)
    top = np.maximum.reduce(counts, axis=1, keepdims=True)
    keep = (counts >= 0.4 * top) & (top >= 0.6 * cell_px)
    grown = keep.copy()  # and the rows beside (as np.roll by 1 and -1 within each band)
    grown[:, 1:] |= keep[:, :-1]
    grown[:, 0] |= keep[:, -1]
    grown[:, :-1] |= keep[:, 1:]
    grown[:, -1] |= keep[:, 0]
    return run * grown.reshape(-1, 1).astype(run.dtype)


def _unpadded(wide: np.ndarray, band: int, pad: int) -> np.ndarray:
    """The bands' own rows out of stacked bands each widened by `pad` rows on both sides."""
    n = wide.shape[0] // (band + 2 * pad)
    return wide.reshape(n, band + 2 * pad, -1)[:, pad : pad + band].reshape(n * band, -1)
