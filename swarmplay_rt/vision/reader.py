"""The board reader: one camera image in, a reading of the nine cells out (pure, never raises).

Pipeline (all per-cell work happens on a small top-down image, so a 1080p frame costs little more
than a 480p one):
1. warp: one `cv2.remap` through the calibration (lens distortion and homography) to a canonical
   top-down image of the grid, 300 px per metre plus a thin margin;
2. illumination: divide by a background estimate (a max filter of a quarter-size copy, blurred),
   so light gradients and soft shadows leave white board at about 1.0 and ink near 0.1;
3. grid lines: every one of the 24 cell-edge segments must show the dark-line-between-bright
   profile with no coloured (skin, sleeve) pixel on it; a segment that does not is covered (a
   hand or an arm: they always come in over an edge), which makes its cells unknown and sets
   `hand_over_board`;
4. per cell, inside the lines: dark blobs (contours filled, as in the paper) classified by shape:
   an O card is one round blob of the printed circle's size (filled or a ring: the filled
   contour counts), a drone a small non-round blob with four arms around its centre, empty has
   no ink; anything else is unknown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from swarmplay_rt.ports import BoardReading, CellState
from swarmplay_rt.vision.calibration import CameraCalibration
from swarmplay_rt.vision.render import (
    CIRCLE_DIAMETER_M,
    DRONE_ARM_WIDTH_M,
    DRONE_BODY_M,
    MOTOR_RADIUS_M,
    MOTOR_TO_MOTOR_M,
)

CANONICAL_PX_PER_M = 300.0
MARGIN_PX = 12
CELL_INSET_PX = 10  # from a line's centre to the cell crop (line half width, blur, calibration error)
DARK_RATIO = 0.5  # ink: darker than half the local white
LINE_RATIO = 0.6  # a visible line is darker than this fraction of the bright side(s)
SEGMENT_VISIBLE = 0.9  # share of a segment's length that must show the line profile
MIN_BOARD_GREY = 30.0
COLOUR_SATURATION = 64  # of 255: skin and sleeves are above, white board and black ink far below


def unreadable(problem: str) -> BoardReading:
    return BoardReading((CellState.UNKNOWN,) * 9, (0.0,) * 9, False, problem)


def as_bgr_or_grey(image: object) -> tuple[np.ndarray | None, str | None]:
    """The frame as uint8 (h, w) or (h, w, 3); or None and why it cannot be read."""
    if not isinstance(image, np.ndarray):
        return None, f"the frame is not an image array ({type(image).__name__})"
    if image.dtype != np.uint8:
        return None, f"the frame must be 8-bit (uint8), got {image.dtype}"
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        return None, f"the frame must be grey (h, w) or colour (h, w, 3), got shape {image.shape}"
    if image.shape[0] < 16 or image.shape[1] < 16:
        return None, f"the frame is too small ({image.shape[1]}x{image.shape[0]})"
    return image, None


@dataclass(frozen=True)
class CanonicalGeometry:
    """Where the grid lines and cells are in the canonical top-down image."""

    width: int
    height: int
    cell_w: float
    cell_h: float

    def line_x(self, k: int) -> float:
        return MARGIN_PX + k * self.cell_w - 0.5

    def line_y(self, k: int) -> float:
        return MARGIN_PX + k * self.cell_h - 0.5


def canonical_geometry(cal: CameraCalibration) -> CanonicalGeometry:
    gw, gh = cal.grid_size_m
    s = CANONICAL_PX_PER_M
    return CanonicalGeometry(
        width=round(gw * s) + 2 * MARGIN_PX,
        height=round(gh * s) + 2 * MARGIN_PX,
        cell_w=gw * s / 3,
        cell_h=gh * s / 3,
    )


def canonical_maps(cal: CameraCalibration, geo: CanonicalGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-point remap tables: canonical pixel -> raw image pixel (through lens and homography)."""
    s = CANONICAL_PX_PER_M
    u = (np.arange(geo.width, dtype=np.float64) + 0.5 - MARGIN_PX) / s
    v = (np.arange(geo.height, dtype=np.float64) + 0.5 - MARGIN_PX) / s
    gx, gy = np.meshgrid(u, v)
    raw = cal.project(np.stack([gx, gy], axis=-1)).astype(np.float32)
    return cv2.convertMaps(np.ascontiguousarray(raw[..., 0]), np.ascontiguousarray(raw[..., 1]), cv2.CV_16SC2)


class BoardReader:
    """Reads boards seen through one calibration. Frames of another size are read through the
    calibration scaled to that size (same field of view).

    circle_diameter_m / motor_to_motor_m: the printed circle on the O cards and the drones'
    motor spacing, if the real pieces differ from the defaults (0.15 m, 0.092 m).
    """

    def __init__(
        self,
        calibration: CameraCalibration,
        *,
        circle_diameter_m: float = CIRCLE_DIAMETER_M,
        motor_to_motor_m: float = MOTOR_TO_MOTOR_M,
    ) -> None:
        self.calibration = calibration
        self.geometry = canonical_geometry(calibration)
        self._maps: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        s = CANONICAL_PX_PER_M
        self._o_area_px = math.pi * (circle_diameter_m / 2 * s) ** 2
        self._drone_arm_px = motor_to_motor_m / 2 * s
        # the dark parts of a Crazyflie seen from above: body, four arms, four motors (about 280 px)
        body_w, body_h = DRONE_BODY_M
        self._drone_area_px = (
            body_w * body_h + 4 * (motor_to_motor_m / 2 * DRONE_ARM_WIDTH_M + math.pi * MOTOR_RADIUS_M**2)
        ) * (s * s)
        self._lines = _grid_lines(self.geometry)
        # two rings between the body's corners and the motors: each crosses the four arms
        self._arm_probes = tuple(_ring_offsets(f * self._drone_arm_px, 48) for f in (0.55, 0.75))

    def _maps_for(self, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        maps = self._maps.get(size)
        if maps is None:
            cal = (
                self.calibration
                if size == tuple(self.calibration.image_size)
                else self.calibration.scaled_to(size)
            )
            maps = canonical_maps(cal, self.geometry)
            if len(self._maps) >= 4:  # frames of many sizes: keep the cache bounded
                self._maps.clear()
            self._maps[size] = maps
        return maps

    def canonical(self, image: np.ndarray) -> np.ndarray:
        """The grey top-down image of the grid (uint8), for inspection and tools."""
        frame, problem = as_bgr_or_grey(image)
        if frame is None:
            raise ValueError(problem)
        return self._warp(frame)[1]

    def top_down_normalised(self, image: np.ndarray) -> np.ndarray:
        """The top-down grey image divided by the local white (float32, board ~1, ink ~0.1)."""
        return _normalise(self.canonical(image))

    def _warp(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(top-down frame as given, grey or BGR; its grey version) of a checked frame."""
        maps = self._maps_for((frame.shape[1], frame.shape[0]))
        top = cv2.remap(frame, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        return top, (cv2.cvtColor(top, cv2.COLOR_BGR2GRAY) if top.ndim == 3 else top)

    def read(self, image: np.ndarray) -> BoardReading:
        try:
            return self._read(image)
        except Exception as exc:  # a garbage frame must never stop the match
            return unreadable(f"the frame could not be read ({type(exc).__name__}: {exc})")

    def _read(self, image: np.ndarray) -> BoardReading:
        frame, problem = as_bgr_or_grey(image)
        if frame is None:
            return unreadable(problem or "not an image")
        top, grey = self._warp(frame)
        geo = self.geometry
        inner = grey[MARGIN_PX : geo.height - MARGIN_PX, MARGIN_PX : geo.width - MARGIN_PX]
        level = float(np.percentile(inner[::4, ::4], 90))
        if level < MIN_BOARD_GREY:
            return unreadable("the image is too dark to see the board")
        norm = _normalise(grey)
        visible = self.visible_segments(norm, _colourful(top) if top.ndim == 3 else None)
        seen = int(visible.sum())
        if seen < 12:
            # part of the grid in view: something large covers the rest (a person leaning over);
            # none of it: the camera moved, is covered, or the calibration is for another view
            reading = unreadable(
                "most of the grid is hidden or out of view (someone over the board, the camera moved "
                "or covered, or the calibration is wrong)"
            )
            return replace(reading, hand_over_board=seen >= 3)
        covered = _covered_cells(~visible)
        states: list[CellState] = []
        confidence: list[float] = []
        for cell in range(9):
            state, conf = self._classify_cell(norm, cell)
            if cell in covered:
                state, conf = CellState.UNKNOWN, 0.0
            states.append(state)
            confidence.append(conf)
        return BoardReading(tuple(states), tuple(confidence), bool(covered))

    # -- grid lines ---------------------------------------------------------------------------

    def visible_segments(self, norm: np.ndarray, colourful: np.ndarray | None = None) -> np.ndarray:
        """(24,) bool: segments 0..11 horizontal (line k, column j at 3k+j), 12..23 vertical.

        Along a visible segment every position shows a dark centre between bright sides, and no
        coloured pixel lies on the line or its sides: board, lines and ink are grey, skin and
        most sleeves are not (a dark sleeve's edge on a line would look like a line; the skin
        beside it gives it away).
        """
        out = np.zeros(24, bool)
        views = (norm, norm.T)
        colour_views = (colourful, colourful.T) if colourful is not None else None
        for index, line in enumerate(self._lines):
            view = views[line.transposed]
            y = line.across
            centre = view[y - 3 : y + 4].min(axis=0)
            before = (view[y - 9] + view[y - 8] + view[y - 7]) * np.float32(1 / 3)
            after = (view[y + 7] + view[y + 8] + view[y + 9]) * np.float32(1 / 3)
            if line.outer_side:
                bright = after if line.outer_side < 0 else before
            else:
                bright = np.minimum(before, after)
            ok = (centre < LINE_RATIO * bright) & (bright > 0.55)
            if colour_views is not None:  # not beyond a frame line: a wooden table may be coloured
                lo = y - 3 if line.outer_side < 0 else y - 9
                hi = y + 4 if line.outer_side > 0 else y + 10
                ok &= ~colour_views[line.transposed][lo:hi].any(axis=0)
            for j, (lo, hi) in enumerate(line.segments):
                out[index * 3 + j] = np.count_nonzero(ok[lo:hi]) >= SEGMENT_VISIBLE * (hi - lo)
        return out

    # -- cells ------------------------------------------------------------------------------

    def _cell_crop(self, norm: np.ndarray, cell: int) -> np.ndarray:
        geo = self.geometry
        r, c = divmod(cell, 3)
        x0 = round(geo.line_x(c) + CELL_INSET_PX)
        x1 = round(geo.line_x(c + 1) - CELL_INSET_PX)
        y0 = round(geo.line_y(r) + CELL_INSET_PX)
        y1 = round(geo.line_y(r + 1) - CELL_INSET_PX)
        return norm[y0:y1, x0:x1]

    def _classify_cell(self, norm: np.ndarray, cell: int) -> tuple[CellState, float]:
        """State and confidence of one cell from its ink; ink reaching the cell's edge is unknown
        (something lies across it: a card pushed onto the line, a drone landed far off centre)."""
        crop = self._cell_crop(norm, cell)
        dark = (crop < DARK_RATIO).astype(np.uint8)
        h, w = dark.shape
        ink = int(dark.sum())
        if ink < 20:
            return CellState.EMPTY, float(1.0 - ink / 20.0)
        contours, _ = cv2.findContours(dark, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        blobs = [c for c in contours if cv2.contourArea(c) >= 12.0 or len(c) >= 12]
        if not blobs:
            return CellState.EMPTY, 0.6
        biggest = max(blobs, key=cv2.contourArea)
        x, y, bw, bh = cv2.boundingRect(biggest)
        touches = x <= 0 or y <= 0 or x + bw >= w or y + bh >= h
        if touches and cv2.contourArea(biggest) > 30:
            return CellState.UNKNOWN, 0.0
        area = cv2.contourArea(biggest)
        perimeter = cv2.arcLength(biggest, True)
        circularity = 4.0 * math.pi * area / max(perimeter * perimeter, 1e-9)
        other_ink = sum(cv2.contourArea(c) for c in blobs if c is not biggest)
        size_fit = area / self._o_area_px
        if 0.55 <= size_fit <= 1.6 and circularity >= 0.72 and other_ink < 0.15 * area:
            conf = min(1.0, (circularity - 0.72) / 0.15 + 0.5) * min(1.0, 1.0 - abs(size_fit - 1.0) / 0.6)
            return CellState.HUMAN, float(max(0.05, conf))
        arm = self._drone_arm_px
        drone_area = self._drone_area_px
        if 0.3 * drone_area <= area <= 2.5 * drone_area and circularity < 0.7 and other_ink < 0.5 * area:
            m = cv2.moments(biggest)
            if m["m00"] <= 0:
                return CellState.UNKNOWN, 0.0
            cx, cy = m["m10"] / m["m00"], m["m01"] / m["m00"]
            arms = [_dark_runs(dark, cx, cy, probe) for probe in self._arm_probes]
            reach = float(np.max(np.hypot(biggest[:, 0, 0] - cx, biggest[:, 0, 1] - cy)))
            if any(3 <= n <= 5 for n in arms) and 0.6 * arm <= reach <= 1.5 * arm:
                return CellState.DRONE, 1.0 if 4 in arms else 0.6
        return CellState.UNKNOWN, 0.0


def _colourful(top_bgr: np.ndarray) -> np.ndarray:
    """Pixels clearly coloured and not dark (skin, sleeves); the board, its lines and the ink are grey."""
    hsv = cv2.cvtColor(top_bgr, cv2.COLOR_BGR2HSV)
    return (hsv[..., 1] > COLOUR_SATURATION) & (hsv[..., 2] > 80)


def _normalise(grey: np.ndarray) -> np.ndarray:
    """Grey / local white: a max filter on a quarter-size copy (wider than an O card), blurred."""
    h, w = grey.shape
    small = cv2.resize(grey, (w // 4, h // 4), interpolation=cv2.INTER_AREA)
    small = cv2.dilate(small, cv2.getStructuringElement(cv2.MORPH_RECT, (15, 15)))
    small = cv2.blur(small, (7, 7))
    background = cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR).astype(np.float32)
    np.maximum(background, 8.0, out=background)
    return grey.astype(np.float32) / background


@dataclass(frozen=True)
class GridLine:
    """One of the 8 grid lines in the canonical image: where it is across, and its 3 segments along.

    transposed: a vertical line (read on the transposed image, so rows always run across a line).
    outer: a frame line, checked against its inner side only (the white margin outside it may be
    narrow). segments: (start, stop) pixel ranges along the line, the crossings left out.
    """

    transposed: bool
    across: int
    outer_side: int  # -1: the side before the line is outside the grid, +1: after, 0: inner line
    segments: tuple[tuple[int, int], ...]


def _grid_lines(geo: CanonicalGeometry) -> tuple[GridLine, ...]:
    end_gap = 6  # skip where the crossing line passes through the side samples
    lines = []
    for transposed in (False, True):
        for k in range(4):
            across = round(geo.line_x(k) if transposed else geo.line_y(k))
            bounds = [geo.line_y(j) if transposed else geo.line_x(j) for j in range(4)]
            segments = tuple((round(bounds[j] + end_gap), round(bounds[j + 1] - end_gap)) for j in range(3))
            outer = -1 if k == 0 else (1 if k == 3 else 0)
            lines.append(GridLine(transposed, across, outer, segments))
    return tuple(lines)


def _covered_cells(covered_segments: np.ndarray) -> set[int]:
    """0-based cells beside any covered segment."""
    cells: set[int] = set()
    for index in np.flatnonzero(covered_segments):
        if index < 12:
            k, j = divmod(int(index), 3)  # horizontal line k, column j
            if k > 0:
                cells.add((k - 1) * 3 + j)
            if k < 3:
                cells.add(k * 3 + j)
        else:
            k, j = divmod(int(index) - 12, 3)  # vertical line k, row j
            if k > 0:
                cells.add(j * 3 + k - 1)
            if k < 3:
                cells.add(j * 3 + k)
    return cells


def _ring_offsets(radius: float, n: int) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)])


def _dark_runs(dark: np.ndarray, cx: float, cy: float, offsets: np.ndarray) -> int:
    """How many separate dark arcs a circle around (cx, cy) crosses (a drone's X gives 4)."""
    h, w = dark.shape
    xs = np.clip(np.round(cx + offsets[:, 0]).astype(int), 0, w - 1)
    ys = np.clip(np.round(cy + offsets[:, 1]).astype(int), 0, h - 1)
    samples = dark[ys, xs] != 0
    if samples.all() or not samples.any():
        return 0
    starts = np.count_nonzero(samples[1:] & ~samples[:-1])
    return int(starts + (samples[0] and not samples[-1]))
