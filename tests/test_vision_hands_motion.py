"""The motion cue for hands: over a sequence of frames an arm moves and stays a hand; a card
lying over the grid's edge does not move and stops counting as one (vision/world.py boards,
tuning seeds)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from swarmplay_rt.vision.hands import STILL_FRAMES
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.world import LEVELS, random_world, render_world


def _world(seed: int, level: str, hand: bool):
    rng = np.random.default_rng([seed, LEVELS.index(level), int(hand)])
    return random_world(rng, level, (1280, 720), hand=hand), rng


def _noisy(image: np.ndarray, rng: np.random.Generator, sigma: float = 2.0) -> np.ndarray:
    """The same scene again: another frame of the same camera, fresh sensor noise."""
    noise = rng.normal(0.0, sigma, image.shape)
    return np.clip(image.astype(np.float64) + noise, 0, 255).astype(np.uint8)


def test_a_card_over_the_grids_edge_stops_counting_as_a_hand_when_nothing_moves() -> None:
    world, rng = _world(5026, "clean", hand=False)  # a kraft card hangs over the top edge
    image, _ = render_world(world, rng)
    reader = BoardReader(world.camera)
    assert reader.read(image).hand_over_board  # one frame alone: it passes for an arm
    flags = [reader.read(_noisy(image, rng)).hand_over_board for _ in range(STILL_FRAMES + 4)]
    assert all(flags[: STILL_FRAMES - 1])  # a still arm stays a hand for all those frames
    assert not any(flags[STILL_FRAMES:])  # still for STILL_FRAMES frames: a thing lying there
    assert BoardReader(world.camera).read(image).hand_over_board  # a new reader has no history


def test_a_moving_arm_stays_a_hand_frame_after_frame() -> None:
    seen = 0
    for seed in range(5000, 5006):
        world, _ = _world(seed, "moderate", hand=True)
        reader = BoardReader(world.camera)
        hand = world.hand
        assert hand is not None
        flags = []
        for step in range(12):
            wobble = 0.004 * np.sin(step)  # a reaching arm moves by millimetres between frames
            moved = replace(world, hand=replace(hand, tip_m=(hand.tip_m[0] + wobble, hand.tip_m[1] - wobble)))
            # the same light and noise every frame: only the arm moves
            image, _ = render_world(moved, np.random.default_rng([seed, 0]))
            flags.append(reader.read(image).hand_over_board)
        if flags[0]:
            seen += 1
            assert all(flags), (seed, flags)
    assert seen >= 3


def test_a_still_crossing_that_moves_again_is_a_hand_at_once() -> None:
    world, rng = _world(5026, "clean", hand=False)
    image, _ = render_world(world, rng)
    reader = BoardReader(world.camera)
    for _ in range(STILL_FRAMES + 2):
        reader.read(_noisy(image, rng))
    assert not reader.read(_noisy(image, rng)).hand_over_board
    shifted = np.roll(image, 6, axis=1)  # what lies over the edge moves
    assert reader.read(shifted).hand_over_board
