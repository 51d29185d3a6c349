"""calibrate-camera on boards of the independent model (vision/world.py, tuning seeds only; the
benchmark's held-out seeds start at 900000): corners placed precisely, reading through the found
calibration never wrong, and a grid whose lines do not fit a 3 x 3 grid of equal cells refused."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmplay_rt.cli import main
from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.find_board import find_board
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.world import LEVELS, empty_twin, random_world, render_world

WORDS = {0: "empty", 1: "drone", -1: "human"}


def _pair(seed: int, level: str):
    rng = np.random.default_rng([seed, 7])
    world = random_world(rng, level, (1280, 720))
    empty, _ = render_world(empty_twin(world), rng)
    played, _ = render_world(world, rng)
    return world, empty, played


@pytest.mark.parametrize("seed", [2000, 2001, 2002, 2020, 2033, 2047])
def test_the_grid_of_an_unseen_board_is_placed_within_a_pixel_and_a_half(seed: int) -> None:
    world, empty, _ = _pair(seed, LEVELS[seed % 3])
    found = find_board(empty, grid_size_m=world.camera.grid_size_m)
    error = np.abs(np.array(found.calibration.corners_px) - np.array(world.camera.corners_px)).max()
    assert error < 1.5, (world.bordered, error)  # three points a line placed these up to 4.4 px off
    assert found.line_error_cell is not None and found.line_error_cell < 0.01


# 2124 and 3076: two O marks touching across a line became one blob owned by the next cell, and
# the cell they left was read empty; the rest are plain boards of every level.
@pytest.mark.parametrize(
    ("seed", "level"),
    [(2124, "moderate"), (3076, "moderate"), (2003, "clean"), (2004, "moderate"), (2005, "hard")],
)
def test_reading_through_the_found_calibration_is_never_wrong(seed: int, level: str) -> None:
    world, empty, played = _pair(seed, level)
    reader = BoardReader(find_board(empty, grid_size_m=world.camera.grid_size_m).calibration)
    reader.confirm(empty)
    cells = [c.value for c in reader.read(played).cells]
    wrong = [
        (i + 1, WORDS[t], c)
        for i, (t, c) in enumerate(zip(world.cells, cells, strict=True))
        if c not in (WORDS[t], "unknown")
    ]
    assert not wrong
    assert sum(c == WORDS[t] for t, c in zip(world.cells, cells, strict=True)) >= 7


def _drawn_grid(xs: tuple[int, ...], ys: tuple[int, ...], bordered: bool) -> np.ndarray:
    """A printed grid on a light board over a grey floor, lines where `xs`, `ys` say."""
    image = np.full((600, 800, 3), 90, np.uint8)
    cv2.rectangle(image, (130, 40), (670, 560), (235, 235, 235), -1)
    for k in range(4) if bordered else (1, 2):
        cv2.line(image, (xs[k], ys[0]), (xs[k], ys[3]), (30, 30, 30), 6)
        cv2.line(image, (xs[0], ys[k]), (xs[3], ys[k]), (30, 30, 30), 6)
    return cv2.GaussianBlur(image, (0, 0), 1.0)


@pytest.mark.parametrize("bordered", [True, False])
def test_a_grid_of_equal_cells_is_found_where_it_is_drawn(bordered: bool) -> None:
    image = _drawn_grid((180, 327, 473, 620), (80, 213, 347, 480), bordered)
    corners = np.array(find_board(image, grid_size_m=(0.9, 0.9)).calibration.corners_px)
    assert np.abs(corners - np.array([[180, 80], [620, 80], [620, 480], [180, 480]])).max() < 2.0


@pytest.mark.parametrize(
    ("bordered", "words"),
    [(True, "from where a flat 3 x 3 grid's would be"), (False, "short of where cells")],
)
def test_a_grid_whose_middle_column_is_wider_is_refused_not_misplaced(bordered: bool, words: str) -> None:
    image = _drawn_grid((180, 310, 490, 620), (80, 213, 347, 480), bordered)  # middle cell 40% wider
    with pytest.raises(InputError, match=words):
        find_board(image, grid_size_m=(0.9, 0.9))
    # measuring the drift of an uncalibrated view still finds what is there
    assert find_board(image, grid_size_m=(0.9, 0.9), max_line_error=None).calibration is not None


def test_calibrate_camera_refuses_an_imprecise_grid_with_one_line(tmp_path: Path, capsys) -> None:
    photo = tmp_path / "uneven.png"
    cv2.imwrite(str(photo), _drawn_grid((180, 310, 490, 620), (80, 213, 347, 480), False))
    out = tmp_path / "camera.toml"
    assert main(["calibrate-camera", str(photo), "--out", str(out), "--grid-size-m", "0.9,0.9"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--corners" in err
    assert not out.exists()
