"""Drones of light parts on hard images of the independent model (vision/world.py, tuning seeds):
a board of nine drones, the empty board confirmed first (as after calibration), never reads a
drone as empty or as an O. These boards once did: a drone under a glare spot showing a few
pixels, its dark parts in pieces, or a light propeller disc in a steep shadow's edge."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from swarmplay_rt.vision.find_board import find_board
from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.world import LEVELS, empty_twin, random_world, render_world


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


def _faint_look(world):
    """Every drone of the look that shows the least ink: light battery and propellers over dark
    motor mounts (its thin dark arms alone, blurred, break into specks or vanish at the ink level)."""
    faint = tuple(replace(d, battery_light=True, mounts_light=False, props="light") for d in world.drones)
    return replace(world, drones=faint)


@pytest.mark.parametrize(("seed", "level"), [(3, "hard"), (8, "hard"), (12, "clean"), (32, "moderate")])
def test_a_drone_showing_specks_of_ink_or_none_is_a_drone(seed: int, level: str) -> None:
    """Nine drones of that look: each cell reads drone, none unknown. Seeds 3 and 8 once read a
    cell unknown: no ink of the drone at all, only a faint object, and no softer look was taken;
    12 and 32 did too before the joined look (specks or one half of the frame, their box smaller
    than the drone)."""
    rng = np.random.default_rng([seed, 23, LEVELS.index(level)])
    world = _faint_look(random_world(rng, level, (1280, 720), cells=(1,) * 9))
    empty, _ = render_world(empty_twin(world), rng)
    played, _ = render_world(world, rng)
    reader = BoardReader(world.camera)
    reader.confirm(empty)
    assert reader.read(played).cells == (CellState.DRONE,) * 9


def test_calibrated_on_the_empty_board_a_faint_drone_reads_right() -> None:
    """calibrate-camera's grid finding on the empty board, then the played board read through it
    (as `swarmplay bench --only vision_heldout` pairs them, on a tuning seed): every cell right,
    the faint drone on cell 8 too."""
    rng = np.random.default_rng([107, 7])
    world = random_world(rng, "hard", (1280, 720))
    empty, _ = render_world(empty_twin(world), rng)
    played, _ = render_world(world, rng)
    found = find_board(empty, grid_size_m=world.camera.grid_size_m)
    reader = BoardReader(found.calibration)
    reader.confirm(empty)
    words = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}
    assert world.cells[7] == 1
    assert reader.read(played).cells == tuple(words[v] for v in world.cells)


def test_a_mark_too_light_for_ink_over_most_of_a_cell_is_never_empty() -> None:
    """A large disc of brown ink under a lamp, on a white card over the grid's edge, stays just
    above half the local white: no ink, and it reaches the cell's sides, as a gradient or a
    shadow would, so the faint-object test once passed it over and the cell read empty (tuning
    seed 599, hard). Much of it is as dark as a core (FAINT_AREA): not empty."""
    rng = np.random.default_rng([599, LEVELS.index("hard"), 0])
    world = random_world(rng, "hard", (1280, 720), hand=False)
    image, _ = render_world(world, rng)
    assert world.cells[6] == -1
    reading = BoardReader(world.camera).read(image)
    assert reading.cells[6] is CellState.UNKNOWN
    words = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}
    assert all(
        state in (words[v], CellState.UNKNOWN) for state, v in zip(reading.cells, world.cells, strict=True)
    )
