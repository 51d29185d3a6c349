"""The camera calibration: where the 3 x 3 grid of cells is in the image, and the lens.

The model is a plane homography from grid coordinates (metres, origin at cell 1's outer corner,
x along cells 1 -> 3, y along cells 1 -> 7) to undistorted image pixels, plus an optional
pinhole lens (fx, fy, cx, cy and OpenCV's k1, k2, p1, p2, k3) for the radial distortion of a
webcam. Corners are raw image pixels as an operator sees them (distorted, if the lens
distorts): the outer corners of the grid, starting at cell 1's and going clockwise in the image,
so the order is the corners of cells 1, 3, 9, 7.

File format (TOML, `calib/camera.toml` by default), validated on load:

    format_version = 1
    [image]
    width = 640
    height = 480
    [grid]
    corners_px = [[x1, y1], [x3, y3], [x9, y9], [x7, y7]]
    size_m = [0.96, 1.14]          # grid width (cells 1 -> 3) and height (cells 1 -> 7)
    [board]
    size_m = [1.0, 1.2]            # the white board around the grid
    grid_offset_m = [0.02, 0.03]   # where cell 1's outer corner sits on the board
    [lens]                         # optional
    fx = 700.0
    fy = 700.0
    cx = 320.0
    cy = 240.0
    dist = [k1, k2, p1, p2, k3]
    [card]                         # optional: the O card, learned by calibrate-camera --card
    mark_cell = 0.82               # the mark's diameter, share of the cell
    ring = 0.12                    # its ring's width, share of the mark's diameter; 0: a disc
    ink = 0.2                      # the ink's darkness under the local white (0 black, 1 board)
Files without [card] load as before: the reader then assumes no card size.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from swarmplay_rt.errors import InputError

FORMAT_VERSION = 1
DEFAULT_GRID_SIZE_M = (0.96, 1.14)
DEFAULT_BOARD_SIZE_M = (1.0, 1.2)
DEFAULT_GRID_OFFSET_M = (0.02, 0.03)
CARD_MARK_CELL = (0.15, 1.2)  # a learned mark's diameter, share of the cell


@dataclass(frozen=True)
class Lens:
    """Pinhole intrinsics in pixels and OpenCV distortion coefficients (k1, k2, p1, p2, k3)."""

    fx: float
    fy: float
    cx: float
    cy: float
    dist: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def coefficients(self) -> np.ndarray:
        return np.array(self.dist + (0.0,) * (5 - len(self.dist)), dtype=np.float64)[:5]

    @property
    def distorts(self) -> bool:
        return any(abs(c) > 1e-12 for c in self.dist)

    def distort(self, undistorted_px: np.ndarray) -> np.ndarray:
        """Map undistorted pixel coordinates (..., 2) to raw image pixels (OpenCV's model)."""
        k1, k2, p1, p2, k3 = self.coefficients()
        x = (undistorted_px[..., 0] - self.cx) / self.fx
        y = (undistorted_px[..., 1] - self.cy) / self.fy
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.stack([xd * self.fx + self.cx, yd * self.fy + self.cy], axis=-1)

    def undistort(self, raw_px: np.ndarray) -> np.ndarray:
        """Map raw image pixels (..., 2) to undistorted pixel coordinates."""
        import cv2

        pts = np.asarray(raw_px, dtype=np.float64).reshape(-1, 1, 2)
        out = cv2.undistortPoints(pts, self.matrix(), self.coefficients(), P=self.matrix())
        return out.reshape(np.shape(raw_px))


@dataclass(frozen=True)
class CardMark:
    """The O card of this board as learned from a photo: the mark's diameter as a share of the
    cell, its ring's width as a share of the mark's diameter (0 for a filled disc), and how dark
    its ink is under the local white (0 black, 1 the board's white)."""

    mark_cell: float
    ring: float
    ink: float

    def problem(self) -> str | None:
        lo, hi = CARD_MARK_CELL
        if not (math.isfinite(self.mark_cell) and lo <= self.mark_cell <= hi):
            return f"[card] mark_cell must be {lo}..{hi} of a cell, got {self.mark_cell}"
        if not (math.isfinite(self.ring) and 0.0 <= self.ring <= 0.5):
            return f"[card] ring must be 0 (a disc) .. 0.5 of the mark, got {self.ring}"
        if not (math.isfinite(self.ink) and 0.0 <= self.ink < 1.0):
            return f"[card] ink must be 0 (black) .. below 1 (the board's white), got {self.ink}"
        return None


@dataclass(frozen=True)
class CameraCalibration:
    """Where the grid is in the camera image. All fields are plain tuples so the value is hashable.

    image_size: (width, height) in pixels of the frames this calibration is for.
    corners_px: the grid's outer corners in raw image pixels, cells 1, 3, 9, 7 (clockwise).
    grid_size_m: (width along cells 1 -> 3, height along cells 1 -> 7) in metres.
    board_size_m / grid_offset_m: the white board around the grid (for rendering and margins).
    lens: optional intrinsics and distortion; None means an ideal pinhole without distortion.
    card: optional, the board's O card as learned by `calibrate-camera --card`.
    """

    image_size: tuple[int, int]
    corners_px: tuple[tuple[float, float], ...]
    grid_size_m: tuple[float, float] = DEFAULT_GRID_SIZE_M
    board_size_m: tuple[float, float] = DEFAULT_BOARD_SIZE_M
    grid_offset_m: tuple[float, float] = DEFAULT_GRID_OFFSET_M
    lens: Lens | None = None
    card: CardMark | None = None

    def __post_init__(self) -> None:
        problem = _geometry_problem(self)
        if problem:
            raise InputError(problem)

    # -- geometry ---------------------------------------------------------------------------

    def corners_undistorted(self) -> np.ndarray:
        corners = np.array(self.corners_px, dtype=np.float64)
        if self.lens is None or not self.lens.distorts:
            return corners
        return self.lens.undistort(corners)

    def grid_corners_m(self) -> np.ndarray:
        w, h = self.grid_size_m
        return np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])

    def homography(self) -> np.ndarray:
        """3x3 matrix from grid metres (x, y, 1) to undistorted image pixels."""
        import cv2

        return cv2.getPerspectiveTransform(
            self.grid_corners_m().astype(np.float32), self.corners_undistorted().astype(np.float32)
        ).astype(np.float64)

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """Grid-plane points (..., 2) in metres -> raw image pixels (..., 2)."""
        pts = np.asarray(points_m, dtype=np.float64)
        H = self.homography()
        hom = pts @ H[:, :2].T + H[:, 2]
        undistorted = hom[..., :2] / hom[..., 2:3]
        if self.lens is None or not self.lens.distorts:
            pixels: np.ndarray = undistorted
            return pixels
        return self.lens.distort(undistorted)

    def unproject(self, raw_px: np.ndarray) -> np.ndarray:
        """Raw image pixels (..., 2) -> grid-plane points in metres (..., 2)."""
        pts = np.asarray(raw_px, dtype=np.float64)
        if self.lens is not None and self.lens.distorts:
            pts = self.lens.undistort(pts)
        Hinv = np.linalg.inv(self.homography())
        hom = pts @ Hinv[:, :2].T + Hinv[:, 2]
        return hom[..., :2] / hom[..., 2:3]

    def cell_centres_px(self) -> np.ndarray:
        """(9, 2) raw image pixels of the cell centres, cells 1..9."""
        w, h = self.grid_size_m
        centres = [((c + 0.5) * w / 3, (r + 0.5) * h / 3) for r in range(3) for c in range(3)]
        return self.project(np.array(centres))

    def scaled_to(self, size: tuple[int, int]) -> CameraCalibration:
        """The same view for frames of another resolution (same field of view, pixels scaled)."""
        w0, h0 = self.image_size
        sx, sy = size[0] / w0, size[1] / h0
        corners = tuple((x * sx, y * sy) for x, y in self.corners_px)
        lens = None
        if self.lens is not None:
            lens = replace(
                self.lens,
                fx=self.lens.fx * sx,
                fy=self.lens.fy * sy,
                cx=self.lens.cx * sx,
                cy=self.lens.cy * sy,
            )
        return replace(self, image_size=(int(size[0]), int(size[1])), corners_px=corners, lens=lens)


def _geometry_problem(cal: CameraCalibration) -> str | None:
    w, h = cal.image_size
    if not (isinstance(w, int) and isinstance(h, int)) or w < 16 or h < 16:
        return f"image size must be two whole numbers of pixels >= 16, got {cal.image_size}"
    if len(cal.corners_px) != 4 or any(len(c) != 2 for c in cal.corners_px):
        return "the grid needs exactly 4 corners, each (x, y) in pixels"
    corners = np.array(cal.corners_px, dtype=np.float64)
    if not np.all(np.isfinite(corners)):
        return "a grid corner is not a finite number"
    if np.any(corners[:, 0] < -0.5 * w) or np.any(corners[:, 0] > 1.5 * w):
        return f"a grid corner lies far outside the {w}x{h} image: {corners.round(1).tolist()}"
    if np.any(corners[:, 1] < -0.5 * h) or np.any(corners[:, 1] > 1.5 * h):
        return f"a grid corner lies far outside the {w}x{h} image: {corners.round(1).tolist()}"
    for name, pair in (("grid size", cal.grid_size_m), ("board size", cal.board_size_m)):
        if len(pair) != 2 or not all(math.isfinite(v) and v > 0 for v in pair):
            return f"{name} must be two positive lengths in metres, got {pair}"
    if len(cal.grid_offset_m) != 2 or not all(math.isfinite(v) for v in cal.grid_offset_m):
        return f"grid offset must be two lengths in metres, got {cal.grid_offset_m}"
    if cal.lens is not None:
        lens = cal.lens
        values = (lens.fx, lens.fy, lens.cx, lens.cy, *lens.dist)
        if not all(math.isfinite(v) for v in values) or lens.fx <= 0 or lens.fy <= 0:
            return "the lens needs finite fx, fy > 0, cx, cy and distortion coefficients"
        if len(lens.dist) not in (4, 5):
            return f"lens dist must hold 4 or 5 coefficients (k1, k2, p1, p2[, k3]), got {len(lens.dist)}"
    if cal.card is not None and cal.card.problem():
        return cal.card.problem()
    return quad_problem(corners, "the grid corners")


def quad_problem(corners: np.ndarray, what: str) -> str | None:
    """Why four points are not a convex quadrilateral going clockwise in the image, or None."""
    turns = []
    for i in range(4):
        a, b, c = corners[i], corners[(i + 1) % 4], corners[(i + 2) % 4]
        turns.append(float((b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])))
    x, y = corners[:, 0], corners[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if not (all(t > 0 for t in turns) or all(t < 0 for t in turns)):
        where = corners.round(1).tolist()
        return f"{what} do not form a convex quadrilateral (crossed or out of order): {where}"
    if abs(area) < 100.0:
        return f"{what} enclose almost no area ({abs(area):.0f} px^2): {corners.round(1).tolist()}"
    if area < 0:
        return (
            f"{what} go anticlockwise in the image; give them clockwise from cell 1's corner "
            f"(cells 1, 3, 9, 7): {corners.round(1).tolist()}"
        )
    return None


def calibration_from_corners(
    corners_px: Sequence[Sequence[float]],
    image_size: tuple[int, int],
    *,
    grid_size_m: tuple[float, float] = DEFAULT_GRID_SIZE_M,
    lens: Lens | None = None,
) -> CameraCalibration:
    """A calibration from four clicked corners (cells 1, 3, 9, 7); raises InputError if they are unusable."""
    corners = tuple((float(x), float(y)) for x, y in corners_px)
    return CameraCalibration(
        image_size=(int(image_size[0]), int(image_size[1])),
        corners_px=corners,
        grid_size_m=grid_size_m,
        lens=lens,
    )


def parse_corners(text: str) -> tuple[tuple[float, float], ...]:
    """'x1,y1,x2,y2,x3,y3,x4,y4' -> four (x, y); InputError when it is not eight numbers."""
    parts = [p for p in text.replace(";", ",").replace(" ", ",").split(",") if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--corners must be eight numbers x1,y1,...,x4,y4, got {text!r}") from None
    if len(values) != 8 or not all(math.isfinite(v) for v in values):
        raise InputError(f"--corners must be eight finite numbers x1,y1,...,x4,y4, got {text!r}")
    return tuple((values[i], values[i + 1]) for i in range(0, 8, 2))


# ---------------------------------------------------------------------------------------------
# File I/O


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise InputError(f"{where} must be finite, got {value!r}")
    return float(value)


def _pair(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise InputError(f"{where} must be a list of two numbers, got {value!r}")
    return (_number(value[0], f"{where}[0]"), _number(value[1], f"{where}[1]"))


def _table(data: dict[str, Any], key: str, required: bool = True) -> dict[str, Any] | None:
    value = data.get(key)
    if value is None:
        if required:
            raise InputError(f"missing [{key}] table")
        return None
    if not isinstance(value, dict):
        raise InputError(f"[{key}] must be a table")
    return value


def calibration_from_dict(data: dict[str, Any]) -> CameraCalibration:
    version = data.get("format_version")
    if version != FORMAT_VERSION:
        raise InputError(f"format_version must be {FORMAT_VERSION}, got {version!r}")
    image = _table(data, "image")
    assert image is not None
    width, height = image.get("width"), image.get("height")
    if not (isinstance(width, int) and isinstance(height, int)) or not all(
        not isinstance(v, bool) and 0 < v <= 16384 for v in (width, height)
    ):
        raise InputError(f"[image] width and height must be whole pixels 1..16384, got {width!r}, {height!r}")
    grid = _table(data, "grid")
    assert grid is not None
    corners = grid.get("corners_px")
    if not isinstance(corners, list) or len(corners) != 4:
        raise InputError("[grid] corners_px must list 4 corners [x, y] (cells 1, 3, 9, 7)")
    corner_values = tuple(_pair(c, f"[grid] corners_px[{i}]") for i, c in enumerate(corners))
    grid_size = _pair(grid.get("size_m", list(DEFAULT_GRID_SIZE_M)), "[grid] size_m")
    board = _table(data, "board", required=False) or {}
    board_size = _pair(board.get("size_m", list(DEFAULT_BOARD_SIZE_M)), "[board] size_m")
    offset = _pair(board.get("grid_offset_m", list(DEFAULT_GRID_OFFSET_M)), "[board] grid_offset_m")
    lens = None
    lens_table = _table(data, "lens", required=False)
    if lens_table is not None:
        dist = lens_table.get("dist", [0.0] * 5)
        if not isinstance(dist, list):
            raise InputError("[lens] dist must be a list of 4 or 5 numbers")
        lens = Lens(
            fx=_number(lens_table.get("fx"), "[lens] fx"),
            fy=_number(lens_table.get("fy"), "[lens] fy"),
            cx=_number(lens_table.get("cx"), "[lens] cx"),
            cy=_number(lens_table.get("cy"), "[lens] cy"),
            dist=tuple(_number(v, f"[lens] dist[{i}]") for i, v in enumerate(dist)),
        )
    card = None
    card_table = _table(data, "card", required=False)
    if card_table is not None:
        card = CardMark(
            mark_cell=_number(card_table.get("mark_cell"), "[card] mark_cell"),
            ring=_number(card_table.get("ring"), "[card] ring"),
            ink=_number(card_table.get("ink"), "[card] ink"),
        )
    return CameraCalibration(
        image_size=(width, height),
        corners_px=corner_values,
        grid_size_m=grid_size,
        board_size_m=board_size,
        grid_offset_m=offset,
        lens=lens,
        card=card,
    )


def load_calibration(path: str | Path) -> CameraCalibration:
    """Read and validate a camera file; InputError (naming the file) when anything is wrong."""
    path = Path(path)
    if not path.exists():
        raise InputError("camera calibration file not found", source=str(path))
    from swarmplay_rt import bounded

    data = bounded.load_toml(path, "camera calibration file")  # bounded: size, UTF-8, depth
    try:
        return calibration_from_dict(data)
    except InputError as exc:
        raise InputError(str(exc), source=str(path)) from None


def _fmt(value: float) -> str:
    return repr(round(float(value), 6))


def calibration_to_toml(cal: CameraCalibration, comment: str = "") -> str:
    lines = [
        "# SwarmPlay-RT camera calibration: where the 3 x 3 grid of cells is in the camera image.",
        "# Read by swarmplay_rt.vision.calibration.load_calibration (validated on load).",
    ]
    if comment:
        lines += [f"# {line}" for line in comment.splitlines()]
    corners = ", ".join(f"[{_fmt(x)}, {_fmt(y)}]" for x, y in cal.corners_px)
    lines += [
        "",
        f"format_version = {FORMAT_VERSION}",
        "",
        "[image]",
        f"width = {cal.image_size[0]}",
        f"height = {cal.image_size[1]}",
        "",
        "[grid]",
        "# Outer corners of the grid in raw image pixels: cells 1, 3, 9, 7 (clockwise in the image).",
        f"corners_px = [{corners}]",
        "# Grid width (cells 1 -> 3) and height (cells 1 -> 7), metres.",
        f"size_m = [{_fmt(cal.grid_size_m[0])}, {_fmt(cal.grid_size_m[1])}]",
        "",
        "[board]",
        f"size_m = [{_fmt(cal.board_size_m[0])}, {_fmt(cal.board_size_m[1])}]",
        f"grid_offset_m = [{_fmt(cal.grid_offset_m[0])}, {_fmt(cal.grid_offset_m[1])}]",
    ]
    if cal.lens is not None:
        lens = cal.lens
        lines += [
            "",
            "[lens]",
            "# Pinhole intrinsics (pixels) and OpenCV distortion k1, k2, p1, p2, k3.",
            f"fx = {_fmt(lens.fx)}",
            f"fy = {_fmt(lens.fy)}",
            f"cx = {_fmt(lens.cx)}",
            f"cy = {_fmt(lens.cy)}",
            f"dist = [{', '.join(_fmt(v) for v in lens.dist)}]",
        ]
    if cal.card is not None:
        card = cal.card
        lines += [
            "",
            "[card]",
            "# The O card, learned from a photo with one card on the board (calibrate-camera --card).",
            "# Mark diameter / cell; ring width / mark diameter (0: a filled disc); ink / local white.",
            f"mark_cell = {_fmt(card.mark_cell)}",
            f"ring = {_fmt(card.ring)}",
            f"ink = {_fmt(card.ink)}",
        ]
    return "\n".join(lines) + "\n"


def _toml_scalar(value: Any) -> str | None:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return None


def _kept_tables(path: Path, names: Sequence[str]) -> str:
    """Tables of an existing file to carry over (the webcam's [device] settings), as TOML text."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return ""
    out = []
    for name in names:
        table = data.get(name)
        if not isinstance(table, dict):
            continue
        lines = [f"[{name}]"]
        for key, value in table.items():
            text = _toml_scalar(value)
            if text is not None:
                lines.append(f"{key} = {text}")
        out.append("\n".join(lines))
    return "".join(f"\n{block}\n" for block in out)


def save_calibration(
    cal: CameraCalibration, path: str | Path, comment: str = "", keep_tables: Sequence[str] = ("device",)
) -> None:
    """Write the camera file; tables named in `keep_tables` of a file already there are kept."""
    path = Path(path)
    try:
        kept = _kept_tables(path, keep_tables) if path.is_file() else ""
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(calibration_to_toml(cal, comment) + kept, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the camera calibration ({exc})", source=str(path)) from None
