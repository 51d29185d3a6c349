"""Drones of light parts on hard images of the independent model (vision/world.py, tuning seeds):
a board of nine drones, the empty board confirmed first (as after calibration), never reads a
drone as empty or as an O. These boards once did: a drone under a glare spot showing a few
pixels, its dark parts in pieces, or a light propeller disc in a steep shadow's edge."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.world import empty_twin, random_world, render_world


@pytest.mark.parametrize("seed", [110, 178, 242, 249, 270, 289, 307])
def test_a_faint_drone_is_never_read_empty_or_as_an_o(seed: int) -> None:
    rng = np.random.default_rng([seed, 11])
    world = random_world(rng, "hard", (1280, 720), cells=(1,) * 9)
    empty, _ = render_world(empty_twin(world), rng)  # another frame: the light is drawn again
    played, _ = render_world(world, rng)
    reader = BoardReader(world.camera)
    reader.confirm(empty)
    reading = reader.read(played)
    assert all(state in (CellState.DRONE, CellState.UNKNOWN) for state in reading.cells), reading.cells
    assert sum(state is CellState.DRONE for state in reading.cells) >= 3  # not all given up
