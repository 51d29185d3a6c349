"""The renderer's cache of an unchanged board: the same bytes as drawing it again, fresh noise."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.vision.camera_model import default_sim_calibration
from swarmplay_rt.vision.render import BoardRenderer, BoardScene

SIZE = (640, 480)
CELLS = (1, -1, 0, 0, 0, -1, 0, 1, 0)
DRONE_AT = tuple((0.004 * i, -0.003 * i, 0.1 * i) for i in range(9))
# A board watched over a turn: unchanged, a hand over it, a card put down, unchanged again.
SEQUENCE = (
    BoardScene(CELLS, card_offsets=DRONE_AT),
    BoardScene(CELLS, card_offsets=DRONE_AT),
    BoardScene(CELLS, hand_cell=5, card_offsets=DRONE_AT),
    BoardScene(CELLS, card_offsets=DRONE_AT),
    BoardScene((1, -1, 0, 0, -1, -1, 0, 1, 0), card_offsets=DRONE_AT),
    BoardScene((1, -1, 0, 0, -1, -1, 0, 1, 0), card_offsets=DRONE_AT),
    # a drone set down a tenth of a millimetre elsewhere is a new board
    BoardScene((1, -1, 0, 0, -1, -1, 0, 1, 0), card_offsets=((0.0001, 0.0, 0.0), *DRONE_AT[1:])),
)


@pytest.mark.parametrize("difficulty", ["clean", "moderate", "hard"])
def test_cached_frames_are_the_bytes_a_fresh_renderer_draws(difficulty: str) -> None:
    camera = default_sim_calibration(SIZE)
    cached = BoardRenderer(camera, SIZE)
    rng_cached, rng_fresh = np.random.default_rng(9), np.random.default_rng(9)
    images = []
    for scene in SEQUENCE:
        image = cached.render(scene, rng_cached, difficulty)
        fresh = BoardRenderer(camera, SIZE).render(scene, rng_fresh, difficulty)
        assert isinstance(image, np.ndarray) and isinstance(fresh, np.ndarray)
        assert image.tobytes() == fresh.tobytes()
        images.append(image)
    # frames 2 and 4 (the unchanged board) and 6 (the new board again) come from the cache
    assert cached.optics_cache_hits == 3
    # ... and still differ from the frame before: the sensor noise is drawn afresh for each
    assert images[1].tobytes() != images[0].tobytes()
    # the generator was drawn from exactly as without the cache
    assert rng_cached.random() == rng_fresh.random()


def test_a_returned_frame_can_be_written_without_touching_the_cache() -> None:
    renderer = BoardRenderer(default_sim_calibration(SIZE), SIZE)
    first = renderer.render(SEQUENCE[0], np.random.default_rng(1), "moderate")
    assert isinstance(first, np.ndarray)
    first[:] = 0  # a consumer scribbling on its frame
    again = renderer.render(SEQUENCE[0], np.random.default_rng(1), "moderate")
    fresh = BoardRenderer(default_sim_calibration(SIZE), SIZE).render(
        SEQUENCE[0], np.random.default_rng(1), "moderate"
    )
    assert isinstance(again, np.ndarray) and isinstance(fresh, np.ndarray)
    assert renderer.optics_cache_hits == 1 and again.tobytes() == fresh.tobytes()
