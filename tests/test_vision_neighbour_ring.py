"""A large O askew or off centre runs its ring over the grid line well into the next cell: that
ink is the neighbour's whole O, and the cell it reaches into still reads empty (before, any ink
of a blob centred elsewhere well inside a cell made it unknown). Ink there that is not such an
O, or more than a mark's least ink besides it, still makes the cell unknown (vision/world.py
boards, tuning seeds)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.vision import marks, neighbour_ring
from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.world import LEVELS, random_world, render_world

WORDS = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}


@pytest.mark.parametrize(
    ("seed", "level", "cell"),
    [
        (241, "clean", 5),  # cell 2's large ring on a white card, askew over the line into cell 5
        (275, "moderate", 8),  # a borderless grid, cell 5's ring over the line into cell 8
    ],
)
def test_a_neighbours_ring_over_the_line_leaves_the_cell_empty(seed: int, level: str, cell: int) -> None:
    rng = np.random.default_rng([seed, LEVELS.index(level), 0])
    world = random_world(rng, level, (1280, 720), hand=False)
    image, _ = render_world(world, rng)
    reading = BoardReader(world.camera).read(image)
    assert world.cells[cell - 1] == 0
    assert reading.cells[cell - 1] is CellState.EMPTY
    assert [WORDS[v] for v in world.cells] == list(reading.cells)  # every cell right


def _ring_and_blob(extra: int) -> tuple[np.ndarray, np.ndarray]:
    """Labels over a 120 x 60 strip of two 60-pixel cells: a ring centred in cell 0 reaching into
    cell 1, and `extra` pixels of another blob (label 2) in cell 1."""
    yy, xx = np.mgrid[0:60, 0:120]
    r = np.hypot(xx - 40.0, yy - 30.0)
    labels = np.zeros((60, 120), np.uint16)
    labels[(r > 22) & (r < 28)] = 1
    ys, xs = np.nonzero(labels[:, 90:] == 0)
    labels[ys[:extra], xs[:extra] + 90] = 2
    return labels, labels > 0


def test_only_ink_of_a_whole_o_elsewhere_is_let_through() -> None:
    cell_px = 60.0
    least = marks.MIN_INK_SHARE * cell_px * cell_px
    box = (62, 0, 120, 60)  # cell 1's inside
    for extra, owners, ring_is_o, want in (
        (0, [[1], []], True, True),  # only the ring reaches in
        (int(least) - 1, [[1], []], True, True),  # and a few pixels of something, less than a mark
        (int(least) + 1, [[1], []], True, False),  # more than a mark's least ink besides it
        (0, [[1], []], False, False),  # the O centred in cell 0 has fingers on it: no whole O
        (0, [[], []], True, False),  # the ink is no cell's blob (the floor, a piece of a line)
    ):
        labels, ink = _ring_and_blob(extra)
        rows = [[0, 0, 0, 0, 0], [12, 2, 57, 57, int(np.count_nonzero(labels == 1))], [90, 0, 30, 60, extra]]
        view = (labels, rows, owners, cell_px, None)

        def held(points, shape, fingers=not ring_is_o):
            return fingers

        got = neighbour_ring.only_neighbours_o(view, held, ink, box, 1)
        assert got is want, (extra, owners, ring_is_o)
