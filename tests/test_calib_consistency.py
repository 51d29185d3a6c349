"""The shipped calibration files describe one physical board."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmplay_rt.arena import load_arena
from swarmplay_rt.vision.calibration import load_calibration

CALIB = Path(__file__).resolve().parents[1] / "calib"


def test_arena_cells_sit_at_the_centres_of_the_camera_files_grid() -> None:
    arena = load_arena(CALIB / "arena.toml")
    camera = load_calibration(CALIB / "camera.toml")
    assert np.allclose(arena.board_size_m, camera.board_size_m)
    grid_w, grid_h = camera.grid_size_m
    off_x, off_y = camera.grid_offset_m
    board_w, board_h = camera.board_size_m
    for cell in range(1, 10):
        row, col = divmod(cell - 1, 3)
        # Board frame: x from cell 1 towards cell 3, y from cell 1 towards cell 7, origin at the
        # board's corner beside cell 1. World: x along the board frame's x, y against its y.
        bx = off_x + (col + 0.5) * grid_w / 3
        by = off_y + (row + 0.5) * grid_h / 3
        expected = arena.board_center_m + np.array([bx - board_w / 2, board_h / 2 - by])
        assert np.allclose(arena.cell_center(cell)[:2], expected, atol=1e-3), cell
