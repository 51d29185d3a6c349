"""Second looks at a cell: an O partly under a neighbour's card, a drone whose light battery parts
its frame, two marks run together; on boards of the independent model (`vision/world.py`, tuning
seeds below the held-out ones) and the simulator's hard images, never a wrong cell."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.vision.dataset import make_sample
from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.world import LEVELS, random_world, render_world

WORDS = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}


def world_reading(seed: int, level: str):
    rng = np.random.default_rng([seed, LEVELS.index(level), 0])
    world = random_world(rng, level, (1280, 720))
    image, _ = render_world(world, rng)
    return world, BoardReader(world.camera).read(image)


@pytest.mark.parametrize(
    ("seed", "level", "cell"), [(70, "moderate", 7), (0, "moderate", 4), (20, "clean", 2)]
)
def test_an_o_partly_under_a_neighbours_card_is_an_o(seed: int, level: str, cell: int) -> None:
    world, reading = world_reading(seed, level)
    assert world.cells[cell - 1] == -1
    assert reading.cells[cell - 1] is CellState.HUMAN
    for i, state in enumerate(reading.cells):
        assert state in (WORDS[world.cells[i]], CellState.UNKNOWN)


@pytest.mark.parametrize(("seed", "level", "cell"), [(81, "clean", 3), (106, "hard", 3), (79, "hard", 1)])
def test_a_drone_whose_light_battery_parts_its_frame_is_a_drone(seed: int, level: str, cell: int) -> None:
    world, reading = world_reading(seed, level)
    assert world.cells[cell - 1] == 1
    assert reading.cells[cell - 1] is CellState.DRONE


def test_a_large_disc_under_two_neighbours_cards_is_an_o() -> None:
    """Its outline hidden on two sides, one by each neighbour's card (two runs of directions)."""
    world, reading = world_reading(228, "moderate")
    card = next(c for c in world.cards if c.cell == 1)
    assert card.ring_m is None and card.mark_m > 0.7 * world.cell_m  # a disc, 75-95% of the cell
    assert reading.cells[0] is CellState.HUMAN
    for i, state in enumerate(reading.cells):
        assert state in (WORDS[world.cells[i]], CellState.UNKNOWN)


@pytest.mark.parametrize(("seed", "cell", "over"), [(502, 2, 3), (443, 6, 9), (462, 7, 8)])
def test_an_o_partly_under_a_coloured_neighbours_card_is_an_o(seed: int, cell: int, over: int) -> None:
    """The cover is as coloured as skin, yet one region of one colour ending on the board, as
    full as its outline, with the neighbour's own mark printed inside it: that cell's card."""
    world, reading = world_reading(seed, "clean")
    assert world.cells[cell - 1] == -1
    neighbour = next(c for c in world.cards if c.cell == over)
    assert neighbour.card_bgr != (238, 240, 241)  # a kraft or grey card, not white
    assert reading.cells[cell - 1] is CellState.HUMAN
    for i, state in enumerate(reading.cells):
        assert state in (WORDS[world.cells[i]], CellState.UNKNOWN)


def test_an_o_under_a_neighbours_card_that_reaches_the_floor_is_an_o() -> None:
    """The neighbour's card runs on over the grid's outer line, so what hides this ring is joined
    to the edge of the view, as an arm would be; yet it is a card, its own mark inside it."""
    world, reading = world_reading(571, "clean")
    assert world.cells[1] == -1
    assert reading.cells[1] is CellState.HUMAN
    for i, state in enumerate(reading.cells):
        assert state in (WORDS[world.cells[i]], CellState.UNKNOWN)


def test_a_drone_whose_light_battery_parts_its_frame_into_pieces_is_a_drone() -> None:
    """Dark mounts, light battery and light propellers: the frame falls into pieces at every
    ink level, and its thin arms reach beyond the pieces' box; joined, it is one drone."""
    rng = np.random.default_rng([38, 12, LEVELS.index("moderate")])
    world = random_world(rng, "moderate", (1280, 720), cells=(1,) * 9)
    image, _ = render_world(world, rng)
    reading = BoardReader(world.camera).read(image)
    drone = next(d for d in world.drones if d.cell == 8)
    assert drone.battery_light and not drone.mounts_light
    assert reading.cells == (CellState.DRONE,) * 9


def test_two_marks_run_together_are_never_read_empty() -> None:
    world, reading = world_reading(102, "clean")  # the discs of cells 7 and 8 touch
    assert world.cells[6] == world.cells[7] == -1
    assert reading.cells[7] in (CellState.HUMAN, CellState.UNKNOWN)


def test_blurred_drones_with_propeller_discs_are_never_read_as_o() -> None:
    """On the simulator's hard level a drone's dark cross and grey propellers blur into a roundish
    blob: most of its outline lies on a circle, but it dents between the arms on several sides."""
    for seed in (28, 3, 5):  # 28: a drone on cell 9 that a test without the dents would call an O
        sample = make_sample(np.random.default_rng(seed), "hard", (1280, 720))
        reading = BoardReader(sample.camera).read(sample.image)
        for cell, state in enumerate(reading.cells):
            if sample.scene.cells[cell] == 1:
                assert state is not CellState.HUMAN


def test_a_drone_too_faint_for_ink_is_never_read_empty() -> None:
    world, reading = world_reading(88, "hard")  # light battery and mounts, blurred: 5 px of ink
    assert world.cells[6] == 1
    assert reading.cells[6] in (CellState.DRONE, CellState.UNKNOWN)
