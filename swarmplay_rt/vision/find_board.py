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

import math
from dataclasses import dataclass

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.calibration import DEFAULT_GRID_SIZE_M, CameraCalibration, Lens, quad_problem
from swarmplay_rt.vision.canonical import CELL_PX
from swarmplay_rt.vision.reader import BoardReader, as_bgr_or_grey

LINE_INKS = (0.5, 0.7)  # of the local white: the reader's ink, and fainter (thin blurred lines) too
MIN_INNER_SEGMENTS = 10  # of 12: the four inner lines, which every grid has, bordered or not
SEARCH_CELLS = 0.15  # of a cell each side of where an inner line should be, when measuring it
OUTER_SEARCH_CELLS = 0.45  # the frame: a grid of unequal cells shows it far from its place
SAMPLE_STEP_CELLS = 0.03  # along a line between measurements
MAX_FINE_FACTOR = 4.0  # the measuring view: 60 to 240 px a cell, about the photo's own
CROSSING_CLEAR = 0.15  # of a cell each side of a crossing, left out (the other line is there)
MIN_LINE_DARKNESS = 0.3  # below the local white: a line shows there
MAX_LINE_WIDTH_CELLS = 0.12  # 20 mm lines on 0.25 m cells, blurred, fit
REFINE_ROUNDS = 5
EXTENT_WINDOW_CELLS = 0.4  # a borderless grid's line ends looked for this far either side of the edge
EXTENT_AGREEMENT_CELLS = 0.05  # both inner lines end alike: what they show is the grid's edge
MAX_EXTENT_MISMATCH_CELLS = 0.08  # lines ending farther from where equal cells end: refused
# The reader reads right with corners 4 px off at 720p (about 3% of a cell); refuse well before.
MAX_LINE_ERROR_CELL = 0.02
MIN_SEGMENT_SAMPLES = 0.6  # of a segment's places showing a line: the segment is used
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
    line_error_cell: float | None = None  # the worst segment's line from its place, share of a cell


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


def _line_centre(band: np.ndarray, search: int) -> float | None:
    """Offset of a line's centre from the middle of a band profile (rows across the line): the
    centroid of the darkness of the darkest thin run, so a wide line's flat bottom gives its
    middle. None where no line shows (a borderless grid's outer edge, a blank stretch) or the
    darkest run reaches the band's end (the board's edge, the floor beyond it)."""
    darkness = np.clip(1.0 - band / max(float(np.max(band)), 1e-6), 0.0, None)
    top = int(np.argmax(darkness))
    peak = float(darkness[top])
    if peak < MIN_LINE_DARKNESS:
        return None
    dark = darkness >= 0.5 * peak
    lo, hi = top, top
    while lo > 0 and dark[lo - 1]:
        lo -= 1
    while hi < len(band) - 1 and dark[hi + 1]:
        hi += 1
    if lo == 0 or hi == len(band) - 1 or hi - lo + 1 > MAX_LINE_WIDTH_CELLS * search / SEARCH_CELLS:
        return None  # light on both sides and thin: a line, not the board's edge or a card
    # weights that fade in above a quarter of the peak, not a hard cut: a hard cut moves the
    # centroid in steps with the line's sub-pixel phase, the same all along an aligned line
    lo, hi = max(0, lo - 2), min(len(band), hi + 3)
    weight = np.clip(darkness[lo:hi] - 0.25 * peak, 0.0, None)
    total = float(weight.sum())
    return float((weight * np.arange(lo, hi)).sum() / total) - search


@dataclass(frozen=True)
class _LineSamples:
    """Measured points of the grid lines in the canonical view of a guess: (x, y) canonical pixels,
    which line each lies on (axis 0: a horizontal line, its y known; axis 1: vertical, x known)
    and that line's nominal canonical position."""

    points: np.ndarray  # (n, 2)
    axis: np.ndarray  # (n,) 0 or 1
    nominal: np.ndarray  # (n,)
    segment: np.ndarray  # (n,) 0..23 as BoardReader.visible_segments numbers them


@dataclass(frozen=True)
class _FineGeometry:
    """The measuring view: the grid top-down, `margin` pixels around it, cells of `cell_w` x
    `cell_h` pixels (pixel i covers grid metres (i + 0.5 - margin) / px_per_m)."""

    margin: float
    cell_w: float
    cell_h: float
    px_per_m: float

    def line_x(self, k: int) -> float:
        return self.margin + k * self.cell_w - 0.5

    def line_y(self, k: int) -> float:
        return self.margin + k * self.cell_h - 0.5


def _fine_view(grey: np.ndarray, cal: CameraCalibration) -> tuple[np.ndarray, _FineGeometry]:
    """The grid top-down at about the photo's own resolution (the reader's view has 60 px a cell;
    a line's centre is measured better where its pixels are), with 0.6 of a cell around it (the
    frame is looked for that far out), float32 grey, and its geometry."""
    gw, gh = cal.grid_size_m
    corners = np.asarray(cal.corners_px, np.float64)
    side_px = float(np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1).mean()) / 3.0
    cell_w = float(np.clip(side_px, CELL_PX, MAX_FINE_FACTOR * CELL_PX))
    s = 3 * cell_w / gw
    geo = _FineGeometry(margin=round(0.6 * cell_w), cell_w=cell_w, cell_h=gh * s / 3, px_per_m=s)
    u = (np.arange(round(3 * cell_w) + 2 * geo.margin) + 0.5 - geo.margin) / s
    v = (np.arange(round(3 * geo.cell_h) + 2 * geo.margin) + 0.5 - geo.margin) / s
    gx, gy = np.meshgrid(u, v)
    raw = cal.project(np.stack([gx, gy], axis=-1)).astype(np.float32)
    view = cv2.remap(
        grey,
        np.ascontiguousarray(raw[..., 0]),
        np.ascontiguousarray(raw[..., 1]),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return view.astype(np.float32), geo


def _sample_lines(view_yx: np.ndarray, geo: _FineGeometry) -> _LineSamples:
    """Every few pixels along each of the 24 cell-edge segments (clear of the crossings), the
    measured centre of the line across it."""
    step = max(1, round(SAMPLE_STEP_CELLS * geo.cell_w))
    points, axes, nominals, segments = [], [], [], []
    for axis in (0, 1):
        view = view_yx if axis == 0 else view_yx.T
        span = geo.cell_w if axis == 0 else geo.cell_h
        for k in range(4):
            across = geo.line_y(k) if axis == 0 else geo.line_x(k)
            search = round((OUTER_SEARCH_CELLS if k in (0, 3) else SEARCH_CELLS) * geo.cell_w)
            a = round(across)
            if a - search < 0 or a + search + 1 > view.shape[0]:
                continue
            for j in range(3):
                lo = geo.margin + (j + CROSSING_CLEAR) * span
                hi = geo.margin + (j + 1 - CROSSING_CLEAR) * span
                for along in range(round(lo), round(hi) - step + 1, step):
                    band = view[a - search : a + search + 1, along : along + step].mean(axis=1)
                    offset = _line_centre(band, search)
                    if offset is None:
                        continue
                    position = a + offset
                    centre = along + (step - 1) / 2
                    points.append((centre, position) if axis == 0 else (position, centre))
                    axes.append(axis)
                    nominals.append(across)
                    segments.append(3 * k + j + 12 * axis)
    return _LineSamples(
        np.array(points, np.float64).reshape(-1, 2),
        np.array(axes, np.int64),
        np.array(nominals, np.float64),
        np.array(segments, np.int64),
    )


def _fit_homography(samples: _LineSamples, keep: np.ndarray) -> np.ndarray:
    """The homography G (3x3) from the guess's canonical pixels to the true grid's, so that each
    kept sample's coordinate across its line becomes the line's nominal position (least squares
    in the linearised form, rows of G: x' = (g1 x + g2 y + g3) / (g7 x + g8 y + 1), y' likewise)."""
    pts, axis, c = samples.points[keep], samples.axis[keep], samples.nominal[keep]
    # centred and scaled coordinates keep the system well conditioned
    origin = pts.mean(axis=0)
    scale = float(np.abs(pts - origin).max()) or 1.0
    q = (pts - origin) / scale
    cq = c - np.where(axis == 1, origin[0], origin[1])
    cq = cq / scale
    rows = np.zeros((len(q), 8))
    vertical = axis == 1  # x known
    rows[vertical, 0:3] = np.column_stack([q[vertical], np.ones(vertical.sum())])
    rows[~vertical, 3:6] = np.column_stack([q[~vertical], np.ones((~vertical).sum())])
    rows[:, 6] = -cq * q[:, 0]
    rows[:, 7] = -cq * q[:, 1]
    g, *_ = np.linalg.lstsq(rows, cq, rcond=None)
    normalised = np.array([[g[0], g[1], g[2]], [g[3], g[4], g[5]], [g[6], g[7], 1.0]])
    to_unit = np.array([[1 / scale, 0, -origin[0] / scale], [0, 1 / scale, -origin[1] / scale], [0, 0, 1]])
    homography: np.ndarray = np.linalg.inv(to_unit) @ normalised @ to_unit
    return homography


def _residuals(samples: _LineSamples, G: np.ndarray) -> np.ndarray:
    """Each sample's distance (canonical pixels, after G) from its line's nominal position."""
    moved = cv2.perspectiveTransform(samples.points.reshape(-1, 1, 2), G).reshape(-1, 2)
    across = np.where(samples.axis == 1, moved[:, 0], moved[:, 1])
    residuals: np.ndarray = across - samples.nominal
    return residuals


def _usable(samples: _LineSamples) -> np.ndarray:
    """Samples of segments that show their line along most of their length: the four inner lines
    always, the frame only where a bordered grid has one (a board's edge is not a line)."""
    counts = np.bincount(samples.segment, minlength=24)
    per_segment = (1 - 2 * CROSSING_CLEAR) / SAMPLE_STEP_CELLS
    usable: np.ndarray = counts[samples.segment] >= MIN_SEGMENT_SAMPLES * per_segment
    return usable


def _refine(grey: np.ndarray, cal: CameraCalibration) -> tuple[CameraCalibration, float]:
    """Measure the grid lines along their whole length and move the guess so that they lie where a
    3 x 3 grid's would: the four inner lines (which every grid has) and, when it shows, the frame;
    the outer corners of a borderless grid then follow from the inner lines' spacing. Returns the
    new calibration and how far, at worst, a segment's line then lies from its place (share of a
    cell, the median of its samples)."""
    view, geo = _fine_view(grey, cal)
    samples = _sample_lines(view, geo)
    keep = _usable(samples)
    if np.count_nonzero(keep & (samples.axis == 0)) < 8 or np.count_nonzero(keep & (samples.axis == 1)) < 8:
        raise InputError("too few grid line samples to place the grid")
    G = np.eye(3)
    for _ in range(3):  # drop what is no line (a smudge, a shadow's edge), fit again
        G = _fit_homography(samples, keep)
        error = np.abs(_residuals(samples, G))
        limit = max(0.5, 3.0 * float(np.median(error[keep])))
        keep = _usable(samples) & (error <= limit)
    residual = _residuals(samples, G)
    usable = _usable(samples)
    worst = 0.0
    for segment in np.unique(samples.segment[usable]):  # the dropped ones too: a frame out of place
        on = usable & (samples.segment == segment)
        worst = max(worst, abs(float(np.median(residual[on]))))
    outer = np.array([[geo.line_x(a), geo.line_y(b)] for a, b in ((0, 0), (3, 0), (3, 3), (0, 3))])
    moved = cv2.perspectiveTransform(outer.reshape(-1, 1, 2), np.linalg.inv(G)).reshape(-1, 2)
    corners_m = (moved + 0.5 - geo.margin) / geo.px_per_m
    raw = cal.project(corners_m)
    refined = CameraCalibration(
        image_size=cal.image_size,
        corners_px=tuple((float(x), float(y)) for x, y in raw),
        grid_size_m=cal.grid_size_m,
        board_size_m=cal.board_size_m,
        grid_offset_m=cal.grid_offset_m,
        lens=cal.lens,
    )
    return refined, worst / math.sqrt(geo.cell_w * geo.cell_h)


def extent_mismatch(grey: np.ndarray, cal: CameraCalibration) -> float:
    """For a grid without a frame: how far (share of a cell, signed: + beyond) its inner lines end
    from the grid's outer edge that their spacing puts there, where both inner lines at an edge end
    alike within the view; 0 where no end is seen (lines running on, a bordered grid). Lines that
    end consistently away from the edge mean outer cells of another size than the middle one (or
    lines drawn past the cells): the spacing cannot then place the outer corners."""
    view, geo = _fine_view(grey, cal)
    band = max(1, round(0.02 * geo.cell_w))
    reach = round(EXTENT_WINDOW_CELLS * geo.cell_w)
    worst = 0.0
    for axis in (0, 1):
        rows = view if axis == 0 else view.T
        span = geo.cell_w if axis == 0 else geo.cell_h
        for edge in (0, 3):
            at = geo.line_x(edge) if axis == 0 else geo.line_y(edge)
            outward = -1 if edge == 0 else 1
            ends = []
            for k in (1, 2):
                across = round(geo.line_y(k) if axis == 0 else geo.line_x(k))
                line = rows[across - band : across + band + 1].mean(axis=0)
                board = rows[across - 4 * band : across - 2 * band].mean(axis=0)
                darkness = 1.0 - line / np.maximum(board, 1.0)
                centre = darkness[round(geo.margin + 1.2 * span) : round(geo.margin + 1.8 * span)]
                middle = float(np.median(centre))
                if middle < MIN_LINE_DARKNESS:
                    break
                steps = [round(at + outward * d) for d in range(-reach, reach + 1)]
                if min(steps) < 0 or max(steps) >= len(darkness):
                    break
                on = darkness[steps] >= 0.5 * middle
                last = int(np.argmin(on)) if not on.all() else len(on)
                if last == 0 or last == len(on) or on[last:].any():
                    break  # no clean end in the window: the line runs on, stops short, or is broken
                ends.append((last - 0.5 - reach) / span)
            if len(ends) == 2 and abs(ends[0] - ends[1]) <= EXTENT_AGREEMENT_CELLS:
                mean = 0.5 * (ends[0] + ends[1])
                worst = mean if abs(mean) > abs(worst) else worst
    return worst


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
    max_line_error: float | None = MAX_LINE_ERROR_CELL,
) -> FoundBoard:
    """The calibration of the grid seen in `image` (an empty board is best); InputError if none is
    found, or (unless `max_line_error` is None) if its lines do not lie within `max_line_error` of
    a cell of where the calibration puts them: a reading through it would not be safe."""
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
    line_error = None
    for _ in range(REFINE_ROUNDS):
        try:
            refined, error = _refine(grey, cal)
        except (InputError, np.linalg.LinAlgError, cv2.error):
            break
        refined_score = _score(grey, refined)
        if refined_score[0] < score[0]:  # the inner lines decide (a board's edge may pass for a frame)
            break
        step = float(np.abs(np.array(refined.corners_px) - np.array(cal.corners_px)).max())
        score, cal, line_error = refined_score, refined, error
        if step < 0.05:
            break
    if max_line_error is not None and (line_error is None or line_error > max_line_error):
        how = (
            "could not be measured precisely"
            if line_error is None
            else f"lie up to {line_error:.1%} of a cell from where a flat 3 x 3 grid's would be"
        )
        raise InputError(
            f"the grid was found, but its lines {how} (at most {max_line_error:.1%} reads safely); "
            "flatten the board, focus the camera, give "
            "--lens for a distorting lens, or give --corners"
        )
    if max_line_error is not None:
        extent = extent_mismatch(grey, cal)
        if abs(extent) > MAX_EXTENT_MISMATCH_CELLS:
            where = "beyond" if extent > 0 else "short of"
            raise InputError(
                f"the grid's lines end {abs(extent):.2f} of a cell {where} where cells as wide as the "
                "middle one would end (outer cells of another size, or lines drawn past the cells); "
                "give --corners (the outer corners of the cells)"
            )
    return FoundBoard(
        calibration=cal, visible_segments=sum(score), candidates=len(quads), line_error_cell=line_error
    )
