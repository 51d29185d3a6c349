"""A mark joined to a short piece of a grid line: where a card lies over a line near the line's
end (a borderless grid's inner line ends at the grid's edge) or next to another card over it,
the piece of line left between them is too short to be found as line and stays joined to the
mark's ink. The mark is tried again without its points in the lines' bands (vision/world.py
boards, tuning seeds)."""

from __future__ import annotations

import numpy as np

from swarmplay_rt.vision import line_ends
from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.world import LEVELS, random_world, render_world

WORDS = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}


def test_a_ring_joined_to_a_short_piece_of_line_reads_as_an_o() -> None:
    # cell 8's ring on a grey card over the bottom line, the kraft card of cell 9 beside it over
    # the same line: the line's piece between the two cards was joined to the ring (unknown)
    rng = np.random.default_rng([625, LEVELS.index("moderate"), 0])
    world = random_world(rng, "moderate", (1280, 720), hand=False)
    image, _ = render_world(world, rng)
    reading = BoardReader(world.camera).read(image)
    assert world.cells[7] == -1
    assert reading.cells[7] is CellState.HUMAN
    assert list(reading.cells) == [WORDS[v] for v in world.cells]


def test_only_the_points_in_no_lines_band_are_kept() -> None:
    bands = np.zeros((10, 10), bool)
    bands[:, 4:6] = True
    xs, ys = np.array([1, 4, 5, 8]), np.array([2, 3, 4, 5])
    kept_x, kept_y = line_ends.off_line_bands(xs, ys, bands)
    assert kept_x.tolist() == [1, 8] and kept_y.tolist() == [2, 5]
