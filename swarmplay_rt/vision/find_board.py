"""Find the 3 x 3 grid in a photo of the empty board: the calibration `calibrate-camera` writes.

1. Dark lines: an adaptive threshold (local mean), so uneven light does not matter.
2. Candidates: every contour that simplifies to a large convex quadrilateral. Each is tried as
   the whole grid (a bordered grid's frame) and as its middle cell grown to three cells (the
   middle cell is closed by the four inner lines in every grid, borderless "#" grids included).
3. Score: warp each guess top-down and count the cell-edge segments that show a line where the
   grid says one must be (12 inner, 12 outer); at least 10 inner ones, the most in all wins.
4. Refine: measure where the four inner lines really are (their dark centres) at three places
   each, fit the lines, intersect them, and place the outer corners from those crossings and
   the lines' spacing (a projective map of the middle cell); three times at most.
Cell 1 is the corner nearest a chosen image corner (the top-left by default); the others follow
clockwise in the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.calibration import DEFAULT_GRID_SIZE_M, CameraCalibration, Lens, quad_problem
from swarmplay_rt.vision.canonical import MARGIN_PX
from swarmplay_rt.vision.reader import BoardReader, as_bgr_or_grey

LINE_INKS = (0.5, 0.7)  # of the local white: the reader's ink, and fainter (thin blurred lines) too
MIN_INNER_SEGMENTS = 10  # of 12: the four inner lines, which every grid has, bordered or not
IMAGE_CORNERS = {
    "top-left": (0.0, 0.0),
    "top-right": (1.0, 0.0),
    "bottom-right": (1.0, 1.0),
    "bottom-left": (0.0, 1.0),
}


@dataclass(frozen=True)
class FoundBoard:
    calibration: CameraCalibration
    visible_segments: int  # of 24 cell-edge segments (12 inner, 12 outer; a borderless grid has no outer)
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
        if area < 0.004 * w * h:
            continue
        for eps in (0.01, 0.02, 0.04):
            approx = cv2.approxPolyDP(contour, eps * cv2.arcLength(contour, True), True)
            if len(approx) == 4 and cv2.isContourConvex(approx):
                quads.append(approx.reshape(4, 2).astype(np.float64))
                break
    return quads


def _score(grey: np.ndarray, cal: CameraCalibration) -> tuple[int, int]:
    """(inner, outer): how many of the 12 inner and 12 outer cell-edge segments show a grid line
    where `cal` says they are (a borderless grid has no outer ones)."""
    reader = BoardReader(cal)
    norm = reader.top_down_normalised(grey)
    seen = np.zeros(24, bool)
    for ink in LINE_INKS:
        seen |= reader.visible_segments(norm, ink=ink)
    outer = [3 * k + j for k in (0, 3) for j in range(3)]
    outer += [12 + i for i in outer]
    inner = [i for i in range(24) if i not in outer]
    return int(seen[inner].sum()), int(seen[outer].sum())


def _line_centre(band: np.ndarray, search: int) -> float:
    """Offset of a line's centre from the middle of a band profile (rows across the line): the
    centroid of its darkness, so a wide line's flat bottom gives its middle."""
    darkness = np.clip(1.0 - band / max(float(np.max(band)), 1e-6), 0.0, None)
    darkness = np.where(darkness >= 0.5 * float(darkness.max()), darkness, 0.0)
    total = float(darkness.sum())
    if total <= 0:
        return 0.0
    return float((darkness * np.arange(len(band))).sum() / total) - search


def _refine(grey: np.ndarray, cal: CameraCalibration) -> CameraCalibration:
    """Measure where the four inner lines really are, and place the outer corners from their
    crossings and spacing (a bordered grid and a borderless "#" alike)."""
    reader = BoardReader(cal)
    norm = reader.top_down_normalised(grey)
    geo = reader.geometry
    search = 9
    lines = []  # (point, direction) in canonical pixels: horizontal k=1, 2, then vertical k=1, 2
    for transposed in (False, True):
        view = norm.T if transposed else norm
        for k in (1, 2):
            across = round(geo.line_x(k) if transposed else geo.line_y(k))
            span = geo.cell_h if transposed else geo.cell_w
            points = []
            for j in range(3):
                lo = round(MARGIN_PX + (j + 0.2) * span)
                hi = round(MARGIN_PX + (j + 0.8) * span)
                band = view[across - search : across + search + 1, lo:hi].mean(axis=1)
                position = across + _line_centre(band, search)
                along = (lo + hi - 1) / 2
                points.append((position, along) if transposed else (along, position))
            vx, vy, x0, y0 = cv2.fitLine(np.array(points, np.float32), cv2.DIST_L2, 0, 0.01, 0.01).ravel()
            lines.append((np.array([x0, y0]), np.array([vx, vy])))
    h1, h2, v1, v2 = lines
    measured = np.array([_intersect(h1, v1), _intersect(h1, v2), _intersect(h2, v2), _intersect(h2, v1)])
    nominal = np.array(
        [[geo.line_x(a), geo.line_y(b)] for a, b in ((1, 1), (2, 1), (2, 2), (1, 2))], dtype=np.float64
    )
    to_measured = cv2.getPerspectiveTransform(nominal.astype(np.float32), measured.astype(np.float32))
    outer = np.array([[geo.line_x(a), geo.line_y(b)] for a, b in ((0, 0), (3, 0), (3, 3), (0, 3))])
    moved = cv2.perspectiveTransform(outer.reshape(-1, 1, 2), to_measured).reshape(-1, 2)
    corners_m = (moved + 0.5 - MARGIN_PX) / geo.px_per_m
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


def _hypotheses(quad: np.ndarray) -> list[np.ndarray]:
    """The grid a quadrilateral may outline: the whole grid (a bordered grid's frame), or its
    middle cell (inside the four lines of any grid, "#" included), grown to three cells."""
    centre_cell = np.array([[1, 1], [2, 1], [2, 2], [1, 2]], np.float32)
    ordered = order_clockwise(quad)
    to_image = cv2.getPerspectiveTransform(centre_cell, ordered.astype(np.float32))
    grown = cv2.perspectiveTransform(
        np.array([[0, 0], [3, 0], [3, 3], [0, 3]], np.float32).reshape(-1, 1, 2), to_image
    ).reshape(-1, 2)
    return [quad, grown.astype(np.float64)]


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
    best: tuple[tuple[int, int], CameraCalibration] | None = None
    for quad in quads:
        for guess in _hypotheses(quad):
            ordered = order_clockwise(guess, cell1_near, (w, h))
            if quad_problem(ordered, "corners") is not None:
                continue
            try:
                cal = CameraCalibration(
                    (w, h), tuple(map(tuple, ordered)), grid_size_m=grid_size_m, lens=lens
                )
            except InputError:
                continue
            inner, outer = _score(grey, cal)
            key = (inner >= MIN_INNER_SEGMENTS, inner + outer, inner)
            if best is None or key > (best[0][0] >= MIN_INNER_SEGMENTS, sum(best[0]), best[0][0]):
                best = ((inner, outer), cal)
    if best is None or best[0][0] < MIN_INNER_SEGMENTS:
        found = "no quadrilateral" if best is None else f"at best {best[0][0]} of 12 inner grid line segments"
        raise InputError(
            f"no 3 x 3 grid found ({found}); photograph the empty board, fully in view, or give --corners"
        )
    score, cal = best
    for _ in range(3):
        try:
            refined = _refine(grey, cal)
        except (InputError, np.linalg.LinAlgError, cv2.error):
            break
        refined_score = _score(grey, refined)
        if refined_score[0] < score[0]:  # the inner lines decide (a board's edge may pass for a frame)
            break
        score, cal = refined_score, refined
    return FoundBoard(calibration=cal, visible_segments=sum(score), candidates=len(quads))
