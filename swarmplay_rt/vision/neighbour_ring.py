"""Ink reaching into a cell from a neighbour's O: a large mark (up to 95% of the cell) askew or
off centre runs over the grid line, its ring well inside the next cell.

The reader never reads a cell empty while ink of a blob centred elsewhere lies well inside it
(two marks run together). That ink is let through only where all of it, but for less than a
mark's least ink, belongs to blobs that make a whole O in the cell they are centred in (one
round mark, no fingers on it): ink of a thing in this cell run into that mark would not leave
it round. Asked only of a cell that would otherwise be unknown for that stray ink.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from swarmplay_rt.vision import marks
from swarmplay_rt.vision.calibration import CardMark

# What the reader has found in a frame: the ink's blob labels, their (x, y, w, h, area) rows,
# per cell the blobs centred in it, the cell's size in pixels and the learned card (or None).
Blobs = tuple[np.ndarray, Sequence[Sequence[int]], Sequence[Sequence[int]], float, CardMark | None]
Held = Callable[[tuple[np.ndarray, np.ndarray], marks.MarkShape], bool]


def only_neighbours_o(
    view: Blobs, held: Held, ink: np.ndarray, box: tuple[int, int, int, int], cell: int
) -> bool:
    """Whether the ink inside `box` (x0, y0, x1, y1) of `cell` is, but for fewer pixels than a
    mark's least ink, blobs of other cells that each read as a whole O (`whole_o`)."""
    labels, _, owner, cell_px, _ = view
    x0, y0, x1, y1 = box
    ids = labels[y0:y1, x0:x1][ink[y0:y1, x0:x1].astype(bool)]
    found, counts = np.unique(ids, return_counts=True)
    cell_of = {int(label): other for other, blobs in enumerate(owner) if other != cell for label in blobs}
    rings = {cell_of[int(label)] for label in found if int(label) in cell_of}
    rings = {other for other in rings if whole_o(view, held, other)}
    left = sum(int(n) for label, n in zip(found, counts, strict=True) if cell_of.get(int(label)) not in rings)
    return bool(rings) and left < marks.MIN_INK_SHARE * cell_px * cell_px


def whole_o(view: Blobs, held: Held, cell: int) -> bool:
    """Whether the blobs centred in `cell` are one round mark the reader reads as an O
    (`marks.is_o`, of the learned card's size if any) with no fingers on it (`held`, given the
    ink's points and the shape)."""
    labels, stat_rows, owner, cell_px, card = view
    blobs = owner[cell]
    if not blobs:
        return False
    own = [stat_rows[b] for b in blobs]
    if sum(row[4] for row in own) < marks.MIN_INK_SHARE * cell_px * cell_px:
        return False
    x0, y0 = min(row[0] for row in own), min(row[1] for row in own)
    x1, y1 = max(row[0] + row[2] for row in own), max(row[1] + row[3] for row in own)
    ys, xs = np.nonzero(np.isin(labels[y0:y1, x0:x1], np.array(blobs)))
    shape = marks.measure(xs, ys, cell_px)
    return marks.is_o(shape, card) and not held((xs + x0, ys + y0), shape)
