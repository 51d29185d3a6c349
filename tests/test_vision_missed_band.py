"""An arm that one of the hand test's four bands misses: a grey sleeve passing over the board's
edge as the mix of board and floor, a white sleeve over the white margin. Seen in the other
bands (the farthest over an arm's width), it is a hand, and nothing under it is read: before,
a dark fist under such an arm read as an O, and a drone under a white sleeve as an empty cell.
A card lying over the edge still is no hand (vision/world.py boards, tuning seeds)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.vision import hands
from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.world import LEVELS, random_world, render_world

WORDS = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}


def _read(seed: int, level: str, hand: bool):
    rng = np.random.default_rng([seed, LEVELS.index(level), int(hand)])
    world = random_world(rng, level, (1280, 720), hand=hand)
    image, covered = render_world(world, rng)
    return world, covered, BoardReader(world.camera).read(image)


@pytest.mark.parametrize(
    ("seed", "level", "cell"),
    [
        (180, "moderate", 4),  # a dark fist in a grey sleeve over a grey floor: once an O
        (160, "hard", 5),  # a white sleeve over the white margin, a drone under the hand: once empty
    ],
)
def test_an_arm_one_band_misses_is_a_hand_and_its_cells_are_not_read(
    seed: int, level: str, cell: int
) -> None:
    world, covered, reading = _read(seed, level, hand=True)
    assert cell in covered
    assert reading.hand_over_board
    assert reading.cells[cell - 1] is CellState.UNKNOWN
    for state, truth in zip(reading.cells, world.cells, strict=True):
        assert state in (WORDS[truth], CellState.UNKNOWN)  # nothing read wrong


@pytest.mark.parametrize("seed", [163, 266, 188])
def test_a_card_over_the_edge_of_a_borderless_grid_is_no_hand(seed: int) -> None:
    # an askew card's corner over the edge, the inner lines crossing the inner band: once flagged
    # by a rule that counted the lines and an unwidened farthest band's corner
    for level in ("clean", "moderate"):
        _, _, reading = _read(seed, level, hand=False)
        assert not reading.hand_over_board, level


def test_the_farthest_band_must_differ_over_an_arms_width_of_its_own() -> None:
    inside = np.zeros(30, bool)
    inside[10:16] = True
    outside, further = inside.copy(), np.zeros(30, bool)
    corner = np.zeros(30, bool)
    corner[13] = True  # a card's corner reaching the farthest band: one bin
    assert not hands._missed_band(inside, [outside, further, corner], 2, 3).any()
    arm = np.zeros(30, bool)
    arm[14:18] = True  # an arm over the floor, slanting: further along, as wide as it is
    hits = hands._missed_band(inside, [outside, further, arm], 2, 3)
    assert hits[11:16].all() and not hits[:11].any() and not hits[16:].any()
    assert hands._missed_band(inside, [further, outside, arm], 2, 3)[11:16].all()  # either middle band
    assert not hands._missed_band(inside, [further, further, arm], 2, 3).any()  # neither: no arm
    far = np.zeros(30, bool)
    far[22:26] = True  # beyond the slant: another thing on the floor
    assert not hands._missed_band(inside, [outside, further, far], 2, 3).any()
