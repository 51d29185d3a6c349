"""A virtual overhead camera: the calibration a pinhole camera above the board would have.

Used by the simulated camera, the synthetic data sets and the default `calib/camera.toml`. Board
frame: metres, origin at cell 1's outer grid corner, x along cells 1 -> 3, y along cells 1 -> 7,
z into the board (so a camera looking down with no rotation sees cell 1 top-left).
"""

from __future__ import annotations

import math

import numpy as np

from swarmplay_rt.vision.calibration import (
    DEFAULT_BOARD_SIZE_M,
    DEFAULT_GRID_OFFSET_M,
    DEFAULT_GRID_SIZE_M,
    CameraCalibration,
    Lens,
)

DEFAULT_SIM_SIZE = (640, 480)
CAMERA_HEIGHT_M = 2.2


def _rotation(tilt_x_rad: float, tilt_y_rad: float, yaw_rad: float) -> np.ndarray:
    cx, sx = math.cos(tilt_x_rad), math.sin(tilt_x_rad)
    cy, sy = math.cos(tilt_y_rad), math.sin(tilt_y_rad)
    cz, sz = math.cos(yaw_rad), math.sin(yaw_rad)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    rotation: np.ndarray = rz @ rx @ ry
    return rotation


def overhead_camera(
    size: tuple[int, int] = DEFAULT_SIM_SIZE,
    *,
    tilt_x_rad: float = 0.0,
    tilt_y_rad: float = 0.0,
    yaw_rad: float = 0.0,
    dist: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0),
    fill: float = 0.9,
    height_m: float = CAMERA_HEIGHT_M,
    grid_size_m: tuple[float, float] = DEFAULT_GRID_SIZE_M,
    board_size_m: tuple[float, float] = DEFAULT_BOARD_SIZE_M,
    grid_offset_m: tuple[float, float] = DEFAULT_GRID_OFFSET_M,
) -> CameraCalibration:
    """The calibration of a camera aimed at the board centre, tilted/yawed by the given angles.

    The focal length is chosen so the white board fills `fill` of the image in its tighter
    direction. `dist` are OpenCV's k1, k2, p1, p2, k3; with all zeros the calibration has no lens.
    """
    w, h = size
    R = _rotation(tilt_x_rad, tilt_y_rad, yaw_rad)
    centre = np.array([board_size_m[0] / 2 - grid_offset_m[0], board_size_m[1] / 2 - grid_offset_m[1], 0.0])
    position = centre - height_m * R[:, 2]

    def normalised(points_xy: np.ndarray) -> np.ndarray:
        pts = np.column_stack([points_xy, np.zeros(len(points_xy))])
        cam = (pts - position) @ R
        on_plane: np.ndarray = cam[:, :2] / cam[:, 2:3]
        return on_plane

    bx0, by0 = -grid_offset_m[0], -grid_offset_m[1]
    board = np.array(
        [
            [bx0, by0],
            [bx0 + board_size_m[0], by0],
            [bx0 + board_size_m[0], by0 + board_size_m[1]],
            [bx0, by0 + board_size_m[1]],
        ]
    )
    uv = normalised(board)
    f = min(fill * w / 2 / np.max(np.abs(uv[:, 0])), fill * h / 2 / np.max(np.abs(uv[:, 1])))
    gw, gh = grid_size_m
    grid = normalised(np.array([[0.0, 0.0], [gw, 0.0], [gw, gh], [0.0, gh]]))
    lens = Lens(fx=float(f), fy=float(f), cx=w / 2, cy=h / 2, dist=tuple(float(d) for d in dist))
    undistorted = grid * f + np.array([w / 2, h / 2])
    raw = lens.distort(undistorted) if lens.distorts else undistorted
    return CameraCalibration(
        image_size=(int(w), int(h)),
        corners_px=tuple((float(x), float(y)) for x, y in raw),
        grid_size_m=grid_size_m,
        board_size_m=board_size_m,
        grid_offset_m=grid_offset_m,
        lens=lens if lens.distorts else None,
    )


def default_sim_calibration(size: tuple[int, int] = DEFAULT_SIM_SIZE) -> CameraCalibration:
    """The simulated ceiling camera: straight down, no distortion. `calib/camera.toml` holds it at 640x480."""
    return overhead_camera(size)
