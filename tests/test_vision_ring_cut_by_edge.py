"""An O card hanging over the grid's outer line onto the floor beyond the board: its ring is cut
by the line, and the card is joined to the view's edge through the floor as an arm would be. It
reads as an O (nothing hides the ring); a light arm over a ring's hidden part still makes it
unknown (vision/world.py boards, tuning seeds)."""

from __future__ import annotations

import numpy as np

from swarmplay_rt.vision import marks
from swarmplay_rt.vision.reader import INK, BoardReader, CellState
from swarmplay_rt.vision.ring_points import hidden_ring_points
from swarmplay_rt.vision.world import LEVELS, random_world, render_world


def test_a_card_over_the_grids_edge_onto_the_floor_reads_as_an_o() -> None:
    rng = np.random.default_rng([157, LEVELS.index("clean"), 0])
    world = random_world(rng, "clean", (1280, 720), hand=False)
    image, _ = render_world(world, rng)
    assert world.cells[8] == -1  # a grey card with a large ring, over the bottom and right lines
    reading = BoardReader(world.camera).read(image)
    assert reading.cells[8] is CellState.HUMAN
    assert not reading.hand_over_board


def test_a_ring_hidden_by_something_light_keeps_its_points_and_one_cut_by_ink_does_not() -> None:
    norm = np.ones((100, 100), np.float32)
    circle = marks.PartialCircle(
        centre=(50.0, 50.0), radius=0.3, round_directions=20, hidden=(0, 6), outside=1.0, fill=0.3
    )
    ys, xs = hidden_ring_points(circle, 100.0, norm, INK)
    assert ys.size == 2 * 3 * 5  # both sectors, light over the ring: whatever lies there counts
    norm[:, :50] = 0.2  # sector 0 (pointing left) has ink on the ring: a line cuts it there
    ys, xs = hidden_ring_points(circle, 100.0, norm, INK)
    assert ys.size == 3 * 5 and bool((xs >= 50).all())
