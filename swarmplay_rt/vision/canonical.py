"""The top-down image of the grid the reader works in: its size, where its lines and cells are,
and the remap tables from a camera image to it (through the calibration's lens and homography)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from swarmplay_rt.vision.calibration import CameraCalibration

CELL_PX = 60  # enough for a drone's 7 mm arms on a 0.35 m cell (1.2 px), and fast
MARGIN_PX = 38  # half a cell (up to 1.25 wide high) around the grid: hands are seen coming in


@dataclass(frozen=True)
class CanonicalGeometry:
    """Where the grid lines and cells are in the top-down image (pixels; px_per_m along x)."""

    width: int
    height: int
    cell_w: float
    cell_h: float
    px_per_m: float

    def line_x(self, k: int) -> float:
        return MARGIN_PX + k * self.cell_w - 0.5

    def line_y(self, k: int) -> float:
        return MARGIN_PX + k * self.cell_h - 0.5

    def cell_box(self, cell: int, inset: float = 0.0) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) of 0-based `cell`, `inset` (share of a cell) in from its lines."""
        return _cell_box(self, cell, inset)

    def _box(self, cell: int, inset: float) -> tuple[int, int, int, int]:
        r, c = divmod(cell, 3)
        dx, dy = inset * self.cell_w, inset * self.cell_h
        return (
            round(self.line_x(c) + dx),
            round(self.line_y(r) + dy),
            round(self.line_x(c + 1) - dx),
            round(self.line_y(r + 1) - dy),
        )


def canonical_geometry(cal: CameraCalibration) -> CanonicalGeometry:
    gw, gh = cal.grid_size_m
    s = 3 * CELL_PX / gw
    return CanonicalGeometry(
        width=3 * CELL_PX + 2 * MARGIN_PX,
        height=round(gh * s) + 2 * MARGIN_PX,
        cell_w=float(CELL_PX),
        cell_h=gh * s / 3,
        px_per_m=s,
    )


def canonical_maps(
    cal: CameraCalibration, geo: CanonicalGeometry
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fixed-point remap tables (canonical pixel -> raw image pixel) and where they fall in the image."""
    s = geo.px_per_m
    u = (np.arange(geo.width, dtype=np.float64) + 0.5 - MARGIN_PX) / s
    v = (np.arange(geo.height, dtype=np.float64) + 0.5 - MARGIN_PX) / s
    gx, gy = np.meshgrid(u, v)
    raw = cal.project(np.stack([gx, gy], axis=-1)).astype(np.float32)
    w, h = cal.image_size
    valid = (raw[..., 0] >= 0) & (raw[..., 0] <= w - 1) & (raw[..., 1] >= 0) & (raw[..., 1] <= h - 1)
    m1, m2 = cv2.convertMaps(
        np.ascontiguousarray(raw[..., 0]), np.ascontiguousarray(raw[..., 1]), cv2.CV_16SC2
    )
    return m1, m2, valid


@functools.lru_cache(maxsize=256)
def _cell_box(geo: CanonicalGeometry, cell: int, inset: float) -> tuple[int, int, int, int]:
    return geo._box(cell, inset)  # a few boxes asked for many times a frame
