"""Find the 3 x 3 grid in a photo of the empty board: the calibration `calibrate-camera` writes.

1. Dark lines: an adaptive threshold (local mean), so uneven light does not matter.
2. Candidates: every contour that simplifies to a large convex quadrilateral (the outer edge of
   the grid's frame is one; the white board's outline and the cells' insides are others).
3. Score: warp each candidate top-down and count the cell-edge segments that show a dark line
   between bright sides where the grid says one must be (24 at best); the best candidate wins.
4. Refine: measure where each outer line really is (its dark centre) at three places along it,
   fit the four lines and intersect them; twice.
Cell 1 is the corner nearest a chosen image corner (the top-left by default); the others follow
clockwise in the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.calibration import DEFAULT_GRID_SIZE_M, CameraCalibration, Lens, quad_problem
from swarmplay_rt.vision.reader import CANONICAL_PX_PER_M, MARGIN_PX, BoardReader, as_bgr_or_grey

IMAGE_CORNERS = {
    "top-left": (0.0, 0.0),
    "top-right": (1.0, 0.0),
    "bottom-right": (1.0, 1.0),
    "bottom-left": (0.0, 1.0),
}


@dataclass(frozen=True)
class FoundBoard:
    calibration: CameraCalibration
    visible_segments: int  # of 24 cell-edge segments, after refinement
    candidates: int


def order_clockwise(
    points: np.ndarray, cell1_near: str = "top-left", size: tuple[int, int] = (1, 1)
) -> np.ndarray:
    """Four points clockwise in the image, starting at the one nearest the named image corner."""
    pts = np.asarray(points, dtype=np.float64).reshape(4, 2)
    centre = pts.mean(axis=0)
    pts = pts[np.argsort(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))]  # y down: clockwise
    fx, fy = IMAGE_CORNERS[cell1_near]
    target = np.array([fx * size[0], fy * size[1]])
    first = int(np.argmin(np.linalg.norm(pts - target, axis=1)))
    return np.roll(pts, -first, axis=0)


def _candidates(grey: np.ndarray) -> list[np.ndarray]:
    h, w = grey.shape
    block = max(15, (min(w, h) // 24) | 1)
    blurred = cv2.GaussianBlur(grey, (5, 5), 0)
    dark = cv2.adaptiveThreshold(blurred, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, block, 10)
    contours, _ = cv2.findContours(dark, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    quads = []
    for contour in contours:
        area = cv2.contourArea(contour)
        if area < 0.02 * w * h:
            continue
        for eps in (0.01, 0.02, 0.04):
            approx = cv2.approxPolyDP(contour, eps * cv2.arcLength(contour, True), True)
            if len(approx) == 4 and cv2.isContourConvex(approx):
                quads.append(approx.reshape(4, 2).astype(np.float64))
                break
    return quads


def _score(grey: np.ndarray, cal: CameraCalibration) -> int:
    """How many of the 24 cell-edge segments show a grid line where `cal` says they are."""
    reader = BoardReader(cal)
    return int(reader.visible_segments(reader.top_down_normalised(grey)).sum())


def _refine(grey: np.ndarray, cal: CameraCalibration) -> CameraCalibration:
    """Move each outer line to where its dark centre really is; corners = the lines' intersections."""
    reader = BoardReader(cal)
    norm = reader.top_down_normalised(grey)
    geo = reader.geometry
    search = 6
    lines = []  # each as (point, direction) in canonical pixels
    for transposed, k in ((False, 0), (False, 3), (True, 0), (True, 3)):
        view = norm.T if transposed else norm
        across = round(geo.line_x(k) if transposed else geo.line_y(k))
        span = geo.cell_h if transposed else geo.cell_w
        points = []
        for j in range(3):
            lo = round(MARGIN_PX + (j + 0.2) * span)
            hi = round(MARGIN_PX + (j + 0.8) * span)
            band = view[across - search : across + search + 1, lo:hi].mean(axis=1)
            i = int(np.argmin(band))
            offset = float(i - search)
            if 0 < i < len(band) - 1:  # sub-pixel: parabola through the minimum and its neighbours
                a, b, c = band[i - 1], band[i], band[i + 1]
                denom = a - 2 * b + c
                if denom > 1e-6:
                    offset += 0.5 * (a - c) / denom
            along = (lo + hi - 1) / 2
            position = across + offset
            points.append((position, along) if transposed else (along, position))
        pts = np.array(points)
        vx, vy, x0, y0 = cv2.fitLine(pts.astype(np.float32), cv2.DIST_L2, 0, 0.01, 0.01).ravel()
        lines.append((np.array([x0, y0]), np.array([vx, vy])))
    top, bottom, left, right = lines
    corners_canonical = [
        _intersect(top, left),
        _intersect(top, right),
        _intersect(bottom, right),
        _intersect(bottom, left),
    ]
    corners_m = (np.array(corners_canonical) + 0.5 - MARGIN_PX) / CANONICAL_PX_PER_M
    raw = cal.project(corners_m)
    return CameraCalibration(
        image_size=cal.image_size,
        corners_px=tuple((float(x), float(y)) for x, y in raw),
        grid_size_m=cal.grid_size_m,
        board_size_m=cal.board_size_m,
        grid_offset_m=cal.grid_offset_m,
        lens=cal.lens,
    )


def _intersect(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    (p, d), (q, e) = a, b
    matrix = np.array([[d[0], -e[0]], [d[1], -e[1]]])
    t = np.linalg.solve(matrix, q - p)
    return p + t[0] * d


def find_board(
    image: np.ndarray,
    *,
    cell1_near: str = "top-left",
    grid_size_m: tuple[float, float] = DEFAULT_GRID_SIZE_M,
    lens: Lens | None = None,
) -> FoundBoard:
    """The calibration of the grid seen in `image` (an empty board is best); InputError if none is found."""
    frame, problem = as_bgr_or_grey(image)
    if frame is None:
        raise InputError(problem or "not an image")
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    h, w = grey.shape
    if cell1_near not in IMAGE_CORNERS:
        raise InputError(f"cell 1 must be nearest one of {', '.join(IMAGE_CORNERS)}, got {cell1_near!r}")
    quads = _candidates(grey)
    best: tuple[int, CameraCalibration] | None = None
    for quad in quads:
        ordered = order_clockwise(quad, cell1_near, (w, h))
        if quad_problem(ordered, "corners") is not None:
            continue
        try:
            cal = CameraCalibration((w, h), tuple(map(tuple, ordered)), grid_size_m=grid_size_m, lens=lens)
        except InputError:
            continue
        score = _score(grey, cal)
        if best is None or score > best[0]:
            best = (score, cal)
    if best is None or best[0] < 16:
        found = "no quadrilateral" if best is None else f"at best {best[0]} of 24 grid line segments"
        raise InputError(
            f"no 3 x 3 grid found ({found}); photograph the empty board, fully in view, or give --corners"
        )
    score, cal = best
    for _ in range(2):
        try:
            refined = _refine(grey, cal)
        except (InputError, np.linalg.LinAlgError):
            break
        refined_score = _score(grey, refined)
        if refined_score < score:
            break
        score, cal = refined_score, refined
    return FoundBoard(calibration=cal, visible_segments=score, candidates=len(quads))
