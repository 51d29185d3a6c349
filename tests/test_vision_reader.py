"""The board reader on rendered images: every cell right on clean/moderate frames, a hand makes
its cells unknown and raises the flag, garbage frames give all-unknown instead of raising."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.vision.baseline import BaselineReader
from swarmplay_rt.vision.camera_model import default_sim_calibration, overhead_camera
from swarmplay_rt.vision.reader import BoardReader, BoardReading, CellState
from swarmplay_rt.vision.render import BoardRenderer, BoardScene

CAL = default_sim_calibration()
READER = BoardReader(CAL)
RENDERER = BoardRenderer(CAL)
STATE = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}


def random_cells(rng: np.random.Generator) -> tuple[int, ...]:
    return tuple(int(v) for v in rng.choice([-1, 0, 1], size=9))


@pytest.mark.parametrize("difficulty", ["clean", "moderate"])
def test_every_cell_is_read_right_without_a_hand(difficulty: str) -> None:
    rng = np.random.default_rng(7)
    for _ in range(8):
        cells = random_cells(rng)
        reading = READER.read(RENDERER.render(BoardScene(cells), rng, difficulty))
        assert reading.cells == tuple(STATE[v] for v in cells)
        assert not reading.hand_over_board
        assert reading.problem is None


def test_tilted_distorted_camera_is_read_through_its_calibration() -> None:
    rng = np.random.default_rng(3)
    cam = overhead_camera(
        (800, 600), tilt_x_rad=0.2, tilt_y_rad=-0.12, yaw_rad=0.2, dist=(-0.12, 0.02, 0, 0, 0)
    )
    cells = (1, -1, 0, 0, 1, -1, -1, 0, 1)
    image = BoardRenderer(cam).render(BoardScene(cells), rng, "moderate")
    assert BoardReader(cam).read(image).cells == tuple(STATE[v] for v in cells)


@pytest.mark.parametrize(
    ("hand_cell", "difficulty"),
    [(c, "clean") for c in (1, 2, 5, 8, 9)] + [(c, "hard") for c in (1, 2, 5, 8, 9)],
)
def test_a_hand_makes_its_cells_unknown_and_never_wrong(hand_cell: int, difficulty: str) -> None:
    rng = np.random.default_rng(hand_cell)
    cells = (1, -1, 0, 0, 1, -1, -1, 0, 1)
    for _ in range(1):
        image, info = RENDERER.render(BoardScene(cells, hand_cell=hand_cell), rng, difficulty, with_info=True)
        reading = READER.read(image)
        assert reading.hand_over_board
        assert reading.cells[hand_cell - 1] is CellState.UNKNOWN
        for i, state in enumerate(reading.cells):
            assert state in (STATE[cells[i]], CellState.UNKNOWN)
            if i + 1 in info.occluded_cells:
                assert state is CellState.UNKNOWN


@pytest.mark.parametrize(
    "frame",
    [
        np.zeros((480, 640, 3), np.uint8),
        np.full((480, 640), 255, np.uint8),
        np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8),
        np.zeros((480, 640, 3), np.float32),
        np.zeros((5, 5), np.uint8),
        "not an image",
    ],
)
def test_garbage_frames_read_as_all_unknown(frame: object) -> None:
    reading = READER.read(frame)  # type: ignore[arg-type]
    assert isinstance(reading, BoardReading)
    assert reading.cells == (CellState.UNKNOWN,) * 9
    assert reading.problem


def test_grey_frames_are_read_too() -> None:
    import cv2

    rng = np.random.default_rng(11)
    cells = (0, 0, -1, 0, 1, 0, -1, 0, 0)
    grey = cv2.cvtColor(RENDERER.render(BoardScene(cells), rng, "clean"), cv2.COLOR_BGR2GRAY)
    assert READER.read(grey).cells == tuple(STATE[v] for v in cells)


def test_baseline_reads_clean_frames_with_the_same_interface() -> None:
    rng = np.random.default_rng(5)
    cells = (1, -1, 0, 0, 1, -1, -1, 0, 1)
    reading = BaselineReader(CAL).read(RENDERER.render(BoardScene(cells), rng, "clean"))
    assert reading.cells == tuple(STATE[v] for v in cells)


def test_a_coloured_table_around_the_board_is_no_hand() -> None:
    renderer = BoardRenderer(CAL, floor_bgr=(60, 110, 160))  # wood
    rng = np.random.default_rng(12)
    cells = (1, -1, 0, 0, 1, -1, -1, 0, 1)
    for difficulty in ("clean", "hard"):
        reading = READER.read(renderer.render(BoardScene(cells), rng, difficulty))
        assert not reading.hand_over_board
        for state, v in zip(reading.cells, cells, strict=True):
            assert state in (STATE[v], CellState.UNKNOWN)


def test_a_drone_landed_off_centre_and_turned_is_still_a_drone() -> None:
    rng = np.random.default_rng(13)
    cells = (1, 0, 1, 0, 1, 0, 1, 0, 1)
    for yaw in (0.0, 0.4, 1.1, 2.0):
        offsets = tuple((0.04 * np.cos(i + yaw), 0.04 * np.sin(i + yaw), yaw + i) for i in range(9))
        image = RENDERER.render(BoardScene(cells, card_offsets=offsets), rng, "moderate")
        assert READER.read(image).cells == tuple(STATE[v] for v in cells)


def test_someone_leaning_over_most_of_the_board_is_a_hand_and_all_unknown() -> None:
    rng = np.random.default_rng(14)
    image = RENDERER.render(BoardScene((1, -1, 0, 0, 1, -1, -1, 0, 1)), rng, "clean")
    image[:, : int(0.75 * image.shape[1])] = (110, 140, 190)  # a torso and arms in skin and shirt tones
    reading = READER.read(image)
    assert reading.hand_over_board
    assert reading.cells == (CellState.UNKNOWN,) * 9
