"""Camera calibration: file round trip, validation with operator reasons, automatic grid finding."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.calibration import (
    CameraCalibration,
    calibration_from_corners,
    calibration_to_toml,
    load_calibration,
    parse_corners,
    save_calibration,
)
from swarmplay_rt.vision.camera_model import default_sim_calibration, overhead_camera
from swarmplay_rt.vision.find_board import find_board
from swarmplay_rt.vision.render import BoardRenderer, BoardScene

ROOT = Path(__file__).resolve().parents[1]


def test_round_trip_keeps_corners_and_lens(tmp_path: Path) -> None:
    cam = overhead_camera((800, 600), tilt_x_rad=0.1, dist=(-0.1, 0.01, 0.0, 0.0, 0.0))
    path = tmp_path / "camera.toml"
    save_calibration(cam, path)
    back = load_calibration(path)
    assert np.allclose(back.corners_px, cam.corners_px, atol=1e-5)
    assert back.lens is not None and np.allclose(back.lens.dist, cam.lens.dist)
    assert back.image_size == (800, 600)


def test_default_camera_file_matches_the_simulated_camera() -> None:
    shipped = load_calibration(ROOT / "calib" / "camera.toml")
    sim = default_sim_calibration()
    assert shipped.image_size == sim.image_size
    assert np.allclose(shipped.corners_px, sim.corners_px, atol=1e-3)
    assert shipped.grid_size_m == sim.grid_size_m


def test_projection_puts_cell_centres_inside_the_corners() -> None:
    cal = default_sim_calibration()
    centres = cal.cell_centres_px()
    corners = np.array(cal.corners_px)
    assert np.all(centres.min(axis=0) > corners.min(axis=0))
    assert np.all(centres.max(axis=0) < corners.max(axis=0))
    assert centres[0][0] < centres[2][0] and centres[0][1] < centres[6][1]  # 1 left of 3, above 7


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda t: t.replace("format_version = 1", "format_version = 7"), "format_version"),
        (lambda t: t.replace("width = 640", 'width = "wide"'), "width"),
        (lambda t: t.replace("[grid]", "[grid]\nnothing = 1").replace("corners_px", "cornerz"), "corners_px"),
        (lambda t: t.replace("147.2, 34.8", "nan, 34.8"), "finite"),
        (lambda t: t.replace("[[147.2, 34.8], [492.8, 34.8]", "[[492.8, 34.8], [147.2, 34.8]"), "convex"),
        (lambda t: t + "\n[lens]\nfx = -3.0\nfy = 1.0\ncx = 0.0\ncy = 0.0\n", "lens"),
        (lambda t: t.replace("size_m = [0.96, 1.14]", "size_m = [0.0, 1.14]"), "grid size"),
        (lambda t: t + "\n[[[", "TOML"),
    ],
)
def test_bad_files_raise_input_error_naming_the_file(tmp_path: Path, edit, words: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(edit(calibration_to_toml(default_sim_calibration())))
    with pytest.raises(InputError) as info:
        load_calibration(path)
    assert words in str(info.value)
    assert str(path) in str(info.value)


def test_missing_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_calibration(tmp_path / "absent.toml")


def test_corners_must_go_clockwise_and_be_eight_numbers() -> None:
    with pytest.raises(InputError, match="anticlockwise"):
        calibration_from_corners([(0, 0), (0, 100), (100, 100), (100, 0)], (200, 200))
    with pytest.raises(InputError, match="eight"):
        parse_corners("1,2,3,4")
    assert parse_corners("1,2,3,4,5,6,7,8")[3] == (7.0, 8.0)
    assert isinstance(
        calibration_from_corners([(0, 0), (100, 0), (100, 100), (0, 100)], (200, 200)), CameraCalibration
    )


@pytest.mark.parametrize(
    ("size", "tilt_x", "tilt_y", "yaw", "difficulty"),
    [
        ((640, 480), 0.0, 0.0, 0.0, "clean"),
        ((960, 540), 0.18, -0.1, 0.2, "moderate"),
        ((640, 480), 0.1, 0.2, -0.4, "hard"),
    ],
)
def test_the_grid_is_found_in_a_photo_of_the_empty_board(size, tilt_x, tilt_y, yaw, difficulty) -> None:
    cam = overhead_camera(size, tilt_x_rad=tilt_x, tilt_y_rad=tilt_y, yaw_rad=yaw)
    image = BoardRenderer(cam).render(BoardScene((0,) * 9), np.random.default_rng(1), difficulty)
    found = find_board(image)
    assert found.visible_segments == 24
    assert np.abs(np.array(found.calibration.corners_px) - np.array(cam.corners_px)).max() < 3.0


def test_cell_one_is_the_corner_nearest_the_image_top_left() -> None:
    cam = overhead_camera((640, 480), yaw_rad=np.pi)  # board turned half way round: cell 1 bottom-right
    image = BoardRenderer(cam).render(BoardScene((0,) * 9), np.random.default_rng(2), "clean")
    corners = np.array(find_board(image).calibration.corners_px)
    assert np.argmin(np.linalg.norm(corners, axis=1)) == 0
    assert np.abs(corners - np.array(cam.corners_px)[[2, 3, 0, 1]]).max() < 3.0
    right = np.array(find_board(image, cell1_near="bottom-right").calibration.corners_px)
    assert np.abs(right - np.array(cam.corners_px)).max() < 3.0


def test_no_grid_is_an_input_error() -> None:
    with pytest.raises(InputError, match="no 3 x 3 grid"):
        find_board(np.full((480, 640, 3), 200, np.uint8))


def test_recalibrating_keeps_the_webcam_device_table(tmp_path: Path) -> None:
    path = tmp_path / "camera.toml"
    save_calibration(default_sim_calibration(), path)
    path.write_text(
        path.read_text() + '\n[device]\nsource = "/dev/video2"\nwidth = 1280\nmjpg = true\nexposure = 150.5\n'
    )
    save_calibration(overhead_camera((640, 480), tilt_x_rad=0.1), path)
    data = tomllib.loads(path.read_text())
    assert data["device"] == {"source": "/dev/video2", "width": 1280, "mjpg": True, "exposure": 150.5}
    assert np.allclose(
        load_calibration(path).corners_px, overhead_camera((640, 480), tilt_x_rad=0.1).corners_px
    )


def test_unproject_inverts_project_through_a_distorting_lens() -> None:
    cam = overhead_camera((800, 600), tilt_x_rad=0.15, yaw_rad=0.2, dist=(-0.15, 0.02, 0.001, -0.001, 0.0))
    points_m = np.array([[0.0, 0.0], [0.5, 0.3], [0.96, 1.14], [0.1, 0.9]])
    assert np.allclose(cam.unproject(cam.project(points_m)), points_m, atol=1e-4)
