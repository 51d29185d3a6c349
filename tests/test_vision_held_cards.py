"""A card still in the hand is not yet an O: boards of the independent model (vision/world.py,
tuning seeds below the held-out ones) with a hand placing a card, whose arm the edge test does
not see (a white or grey sleeve over the white card it holds). The fingers on the card are
neither its ink nor its card, nor a blend of the two: the cell is unknown, never an O."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from swarmplay_rt.vision import hands, held_card
from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.world import LEVELS, random_world, render_world

WORDS = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}


def hand_reading(seed: int, level: str):
    rng = np.random.default_rng([seed, LEVELS.index(level), 1])
    world = random_world(rng, level, (1280, 720), hand=True)
    image, _ = render_world(world, rng)
    return world, BoardReader(world.camera).read(image)


@pytest.mark.parametrize(
    ("seed", "level", "cell"),
    [(218, "hard", 2), (221, "hard", 1), (229, "hard", 9), (31, "clean", 5)],
)
def test_a_card_held_over_a_cell_is_never_read_as_an_o(
    seed: int, level: str, cell: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the edge test missed these arms (229's it now sees, `hands._missed_band`); the cell test
    # must not, so it is asked alone: as if no arm crossed any edge
    monkeypatch.setattr(hands.EdgeWatch, "crossings", lambda self, *args: [])
    world, reading = hand_reading(seed, level)
    assert world.hand is not None and world.hand.card is not None and world.hand.card.cell == cell
    assert world.cells[cell - 1] == 0  # not put down yet
    assert not reading.hand_over_board
    assert reading.cells[cell - 1] is CellState.UNKNOWN
    for i, state in enumerate(reading.cells):
        assert state in (WORDS[world.cells[i]], CellState.UNKNOWN)


def test_a_card_confirmed_as_an_o_stays_an_o_under_fingers(monkeypatch: pytest.MonkeyPatch) -> None:
    """The fingers test keeps a card in the hand from being read as an O before it is let go. A
    card that was let go and confirmed (three unheld frames) is an O whoever touches it: its
    fingers test is not run again (it is the reader's dearest per-card step)."""
    seed, level, cell = 218, "hard", 2
    rng = np.random.default_rng([seed, LEVELS.index(level), 1])
    world = random_world(rng, level, (1280, 720), hand=True)
    image, _ = render_world(world, rng)
    reader = BoardReader(world.camera)
    assert reader.read(image).cells[cell - 1] is CellState.UNKNOWN  # held: not an O
    states = list(reader.read(image).cells)
    states[cell - 1] = CellState.HUMAN
    reader.confirm(image, states)  # as if the card had been let go and confirmed there
    tested = []
    monkeypatch.setattr(held_card, "foreign_share", lambda colours: tested.append(colours) or 1.0)
    reading = reader.read(image)
    assert reading.cells[cell - 1] is CellState.HUMAN
    assert sum(state is CellState.HUMAN for state in reading.cells) >= 2 and tested == []
    reader.forget()  # the same cards, not confirmed: each one's fingers are looked for
    assert reader.read(image).cells[cell - 1] is CellState.UNKNOWN and tested


def test_a_printed_mark_is_only_its_ink_and_its_card() -> None:
    """A ring on a kraft card, blurred, lit unevenly: nothing foreign inside; a patch of skin in
    its hole is."""
    size = 61
    yy, xx = np.mgrid[0:size, 0:size]
    r = np.hypot(xx - 30, yy - 30)
    card, ink = np.array([112, 152, 190], np.float32), np.array([30, 70, 30], np.float32)
    ring = ((r >= 14) & (r <= 22)).astype(np.float32)
    ring = cv2.GaussianBlur(ring, (5, 5), 1.2)
    light = np.linspace(0.8, 1.0, size, dtype=np.float32)[None, :, None]  # a gradient across
    top = (card * (1 - ring[..., None]) + ink * ring[..., None]) * light
    white = np.full((size, size), 240.0, np.float32) * light[..., 0]
    grey = cv2.cvtColor(top.astype(np.uint8), cv2.COLOR_BGR2GRAY).astype(np.float32)
    kraft_grey = float(cv2.cvtColor(card.astype(np.uint8)[None, None], cv2.COLOR_BGR2GRAY)[0, 0])
    norm = grey / white * (240.0 / kraft_grey)  # the card's own level is its local white here
    colours = held_card.mark_colours(top.astype(np.uint8), white, norm, (30.0, 30.0), 22.0, ink=0.5)
    assert held_card.foreign_share(colours) < 0.02
    top[24:36, 24:34] = (170, 190, 235)  # a fingertip in the hole
    colours = held_card.mark_colours(top.astype(np.uint8), white, norm, (30.0, 30.0), 22.0, ink=0.5)
    assert held_card.foreign_share(colours) > held_card.FOREIGN_SHARE
