"""A mark joined to the short end of a grid line: on a borderless grid an inner line ends at the
grid's edge, and where a card lies over it near that end, the piece of line left between the
line's end and the card is too short to be found as line (less than 0.6 of a cell shows), so it
stays joined to the mark's ink and the mark is not round. The second look: the mark's points
without those in the grid lines' bands (where the calibration says the lines run), for the
partly-hidden-O test (a ring cut where a line runs is one of its cases). Asked only of a cell
that would otherwise be unknown.
"""

from __future__ import annotations

import numpy as np


def off_line_bands(xs: np.ndarray, ys: np.ndarray, bands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points (image columns and rows) that lie in no grid line's band (`bands`: bool, the
    canonical image's shape)."""
    keep = ~bands[ys, xs]
    return xs[keep], ys[keep]
