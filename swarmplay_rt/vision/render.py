"""Synthetic camera images of the board, rendered from the state of the world.

The board is drawn top-down in board metres (a texture: floor, white board, grid lines, cards,
drones, a hand), then warped into the camera image through the calibration (homography and lens),
then the camera's faults are applied (light gradient, soft shadows, sensor noise, blur, motion
blur, JPEG). Seeded: the same scene, camera, difficulty and generator state give the same bytes.

Physical sizes: O cards are 0.18 m cardboard squares printed with a black circle 0.15 m across
(filled or a ring); a Crazyflie is an X of dark arms 92 mm motor to motor with four 47 mm
propeller discs; grid lines are 15 mm wide.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.calibration import CameraCalibration

LINE_WIDTH_M = 0.015
CARD_SIZE_M = 0.18
CIRCLE_DIAMETER_M = 0.15
RING_WIDTH_M = 0.024
MOTOR_TO_MOTOR_M = 0.092
DRONE_BODY_M = (0.036, 0.028)  # the dark board and battery seen from above
DRONE_ARM_WIDTH_M = 0.007
MOTOR_RADIUS_M = 0.008
PROP_DIAMETER_M = 0.047
ARM_WIDTH_M = 0.085

BOARD_BGR = (228, 233, 236)
FLOOR_BGR = (78, 84, 90)
LINE_BGR = (48, 46, 44)
CARD_BGR = (150, 182, 206)
INK_BGR = (28, 26, 30)
DRONE_BGR = (36, 38, 36)
PROP_BGR = (182, 182, 186)
SKIN_BGR = ((120, 150, 205), (95, 125, 175), (70, 95, 140), (150, 175, 220))
SLEEVE_BGR = ((120, 70, 40), (60, 60, 60), (40, 40, 150), (170, 170, 170))

_NOISE_PAD = 64
_SHIFT = 4  # fixed-point bits for cv2 drawing: sub-pixel positions
_ONE = 1 << _SHIFT


@dataclass(frozen=True)
class BoardScene:
    """What is physically on the board.

    cells: 9 values for cells 1..9: +1 a drone sits there, -1 an O card lies there, 0 empty.
    hand_cell: 1..9 when a hand/arm reaches over that cell from the board edge, else None. When
      that cell is empty the hand holds the card it is about to put down.
    card_offsets: per cell (dx_m, dy_m, angle_rad): the card's offset from the cell centre and its
      rotation, or for a drone cell the drone's landing offset and yaw; board frame (dx along
      cells 1 -> 3, dy along cells 1 -> 7). None gives fixed small offsets.
    card_rings: per cell True for a ring-printed card, False for a filled circle; None: cells 3, 6, 9 rings.
    """

    cells: tuple[int, ...]
    hand_cell: int | None = None
    card_offsets: tuple[tuple[float, float, float], ...] | None = None
    card_rings: tuple[bool, ...] | None = None

    def __post_init__(self) -> None:
        if len(self.cells) != 9 or any(v not in (-1, 0, 1) for v in self.cells):
            raise InputError(f"a board scene needs 9 cells of 0, +1 or -1, got {self.cells}")
        if self.hand_cell is not None and not 1 <= self.hand_cell <= 9:
            raise InputError(f"hand_cell must be 1..9 or None, got {self.hand_cell}")
        if self.card_offsets is not None and len(self.card_offsets) != 9:
            raise InputError("card_offsets must hold 9 (dx_m, dy_m, angle_rad) entries")
        if self.card_rings is not None and len(self.card_rings) != 9:
            raise InputError("card_rings must hold 9 booleans")


# Fixed small placements used when a scene gives none: a few cm and degrees, different per cell.
_DEFAULT_OFFSETS = tuple(
    (
        0.012 * math.sin(2.1 * i + 0.3),
        0.012 * math.cos(1.7 * i + 0.5),
        math.radians(7.0 * math.sin(3.3 * i + 1.0)),
    )
    for i in range(9)
)


@dataclass(frozen=True)
class Difficulty:
    """Camera faults of one difficulty level."""

    light_gradient: float  # +- relative gain across the image
    shadows: int  # soft shadows of things around the board
    shadow_depth: float  # relative darkening at a shadow's centre
    noise_sigma: float  # sensor noise, grey levels
    blur_sigma_px: float  # focus blur
    motion_blur_px: int  # longest motion-blur streak (0: none)
    jpeg_quality: tuple[int, int] | None  # JPEG quality range, None: no compression


DIFFICULTIES: dict[str, Difficulty] = {
    "clean": Difficulty(0.05, 0, 0.0, 1.5, 0.0, 0, None),
    "moderate": Difficulty(0.2, 1, 0.3, 4.0, 0.6, 0, None),
    "hard": Difficulty(0.35, 2, 0.45, 8.0, 0.8, 7, (35, 70)),
}


def difficulty_named(name: str) -> Difficulty:
    try:
        return DIFFICULTIES[name]
    except KeyError:
        raise InputError(f"unknown difficulty {name!r}; choose from {', '.join(DIFFICULTIES)}") from None


@dataclass(frozen=True)
class RenderInfo:
    """Ground truth the image alone does not give: the cells the hand/arm covers (any part)."""

    occluded_cells: tuple[int, ...]


def cell_centre_m(cal: CameraCalibration, cell: int) -> tuple[float, float]:
    w, h = cal.grid_size_m
    r, c = divmod(cell - 1, 3)
    return ((c + 0.5) * w / 3, (r + 0.5) * h / 3)


def _rect(cx: float, cy: float, w: float, h: float, angle: float) -> np.ndarray:
    ca, sa = math.cos(angle), math.sin(angle)
    local = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
    return local @ np.array([[ca, sa], [-sa, ca]]) + np.array([cx, cy])


def hand_outline_m(
    cal: CameraCalibration, cell: int, jitter: Sequence[float] = (0.0, 0.0, 0.0)
) -> list[np.ndarray]:
    """Polygons (board metres) of an arm reaching from the nearest side/bottom board edge over `cell`.

    jitter: (tip dx_m, tip dy_m, arm angle rad). Returns [sleeve, forearm, palm, thumb].
    """
    bx0, by0 = -cal.grid_offset_m[0], -cal.grid_offset_m[1]
    bx1, by1 = bx0 + cal.board_size_m[0], by0 + cal.board_size_m[1]
    cx, cy = cell_centre_m(cal, cell)
    tip = np.array([cx + jitter[0], cy + jitter[1]])
    # the player stands at the bottom edge or walks to a side; the arm enters from the nearest one
    distances = {"bottom": by1 - cy, "left": cx - bx0, "right": bx1 - cx}
    edge = min(distances, key=lambda k: distances[k] - (0.02 if k == "bottom" else 0.0))
    base_dir = {"bottom": (0.0, 1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}[edge]
    ang = math.atan2(base_dir[1], base_dir[0]) + jitter[2]
    direction = np.array([math.cos(ang), math.sin(ang)])  # from the tip towards the shoulder
    normal = np.array([-direction[1], direction[0]])
    elbow = tip + direction * 0.22
    shoulder = tip + direction * 1.6
    half = ARM_WIDTH_M / 2
    forearm = np.array(
        [tip + normal * half * 0.8, elbow + normal * half, elbow - normal * half, tip - normal * half * 0.8]
    )
    sleeve = np.array(
        [
            elbow + normal * half * 1.15,
            shoulder + normal * half * 1.4,
            shoulder - normal * half * 1.4,
            elbow - normal * half * 1.15,
        ]
    )
    palm_centre = tip - direction * 0.02
    palm = _ellipse_points(palm_centre, 0.065, 0.048, ang)
    thumb = _ellipse_points(palm_centre + normal * 0.05 + direction * 0.01, 0.035, 0.014, ang - 0.6)
    return [sleeve, forearm, palm, thumb]


def _ellipse_points(centre: np.ndarray, a: float, b: float, angle: float, n: int = 24) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ca, sa = math.cos(angle), math.sin(angle)
    x, y = a * np.cos(t), b * np.sin(t)
    return np.column_stack([centre[0] + x * ca - y * sa, centre[1] + x * sa + y * ca])


def cells_covered(
    cal: CameraCalibration, polygons: Sequence[np.ndarray], px_per_m: float = 100.0
) -> tuple[int, ...]:
    """Cells 1..9 any part of which the polygons (board metres) cover."""
    gw, gh = cal.grid_size_m
    w, h = round(gw * px_per_m), round(gh * px_per_m)
    mask = np.zeros((h, w), np.uint8)
    for poly in polygons:
        cv2.fillPoly(mask, [np.round(poly * px_per_m).astype(np.int32)], 255)
    cells = []
    for cell in range(1, 10):
        r, c = divmod(cell - 1, 3)
        block = mask[r * h // 3 : (r + 1) * h // 3, c * w // 3 : (c + 1) * w // 3]
        if block.any():
            cells.append(cell)
    return tuple(cells)


class BoardRenderer:
    """Renders scenes for one camera and image size; keeps the static board and the warp."""

    def __init__(
        self,
        camera: CameraCalibration,
        size: tuple[int, int] | None = None,
        *,
        floor_bgr: tuple[int, int, int] = FLOOR_BGR,
    ) -> None:
        self.floor_bgr = floor_bgr
        size = tuple(size) if size is not None else camera.image_size
        if tuple(size) != tuple(camera.image_size):
            camera = camera.scaled_to(size)
        self.camera = camera
        self.size = (int(size[0]), int(size[1]))
        w, h = self.size
        corners = np.array(camera.corners_px)
        grid_px = max(np.linalg.norm(corners[1] - corners[0]), np.linalg.norm(corners[2] - corners[3]))
        self.px_per_m = float(np.clip(grid_px / camera.grid_size_m[0], 100.0, 1500.0))
        # the part of the board plane the camera sees, from the image border
        border = np.concatenate(
            [
                np.column_stack([np.linspace(0, w, 9), np.zeros(9)]),
                np.column_stack([np.linspace(0, w, 9), np.full(9, h)]),
                np.column_stack([np.zeros(9), np.linspace(0, h, 9)]),
                np.column_stack([np.full(9, w), np.linspace(0, h, 9)]),
            ]
        )
        seen = camera.unproject(border)
        bx0, by0 = -camera.grid_offset_m[0], -camera.grid_offset_m[1]
        lo = np.maximum(np.min(seen, axis=0) - 0.05, [bx0 - 1.5, by0 - 1.5])
        hi = np.minimum(
            np.max(seen, axis=0) + 0.05,
            [bx0 + camera.board_size_m[0] + 1.5, by0 + camera.board_size_m[1] + 1.5],
        )
        self.origin_m = lo
        tex_w = math.ceil((hi[0] - lo[0]) * self.px_per_m)
        tex_h = math.ceil((hi[1] - lo[1]) * self.px_per_m)
        self.texture_size = (tex_w, tex_h)
        # texture pixel -> board metres; the image is sampled from the texture through this chain
        s = self.px_per_m
        self._tex_from_board = np.array(
            [[s, 0.0, -lo[0] * s - 0.5], [0.0, s, -lo[1] * s - 0.5], [0.0, 0.0, 1.0]]
        )
        self._tex_from_undistorted = self._tex_from_board @ np.linalg.inv(camera.homography())
        self._maps: tuple[np.ndarray, np.ndarray] | None = None
        if camera.lens is not None and camera.lens.distorts:
            self._maps = self._distorted_maps()
        self._static = self._draw_static()
        # unit sensor noise, drawn once from a fixed seed; each frame takes a random window of it
        pad = _NOISE_PAD
        self._noise_bank = np.random.default_rng(0x5EED).standard_normal((h + pad, w + pad), dtype=np.float32)
        # Per-frame float32 planes, written afresh by every frame (never handed out).
        self._light_buffer = np.empty((h, w, 3), np.float32)
        self._work_buffer = np.empty((h, w, 3), np.float32)
        self._scaled_banks: dict[float, tuple[np.ndarray, np.ndarray]] = {}  # sigma -> scaled, mirrored
        # The last hand-free scene's optics ((scene, blur), image), see `render`.
        self._optics_cache: tuple[tuple[BoardScene, float], np.ndarray] | None = None
        # The last board drawn with its pieces, without a hand (`_board_texture`).
        self._board_cache: tuple[tuple[object, ...], np.ndarray] | None = None
        self.optics_cache_hits = 0

    def _noise(self, rng: np.random.Generator, sigma: float) -> np.ndarray:
        """(h, w, 3) sensor noise of standard deviation sigma, the same in every colour plane: a
        random window of the unit bank, maybe flipped. A view of the bank scaled once per sigma
        (the same float32 products as scaling each window), kept also mirrored left to right, so
        a mirrored window is a plain slice (a reversed axis of three-element pixels would make
        numpy add pixel by pixel)."""
        w, h = self.size
        dx, dy = (int(v) for v in rng.integers(0, _NOISE_PAD, 2))
        banks = self._scaled_banks.get(sigma)
        if banks is None:
            scaled = np.repeat((self._noise_bank * np.float32(sigma))[:, :, None], 3, axis=2)
            banks = self._scaled_banks[sigma] = (scaled, np.ascontiguousarray(scaled[:, ::-1]))
            for bank in banks:
                bank.flags.writeable = False
        flip_rows = rng.random() < 0.5
        if rng.random() < 0.5:  # columns dx + w - 1 ... dx of the bank, from its mirror
            mirrored = banks[1]
            x0 = mirrored.shape[1] - dx - w
            window = mirrored[dy : dy + h, x0 : x0 + w]
        else:
            window = banks[0][dy : dy + h, dx : dx + w]
        return window[::-1] if flip_rows else window

    # -- geometry ---------------------------------------------------------------------------

    def _distorted_maps(self) -> tuple[np.ndarray, np.ndarray]:
        # undistortPoints on a coarse lattice, then bilinear upsampling: the mapping is smooth
        w, h = self.size
        step = 8
        xs = np.arange(0, w + step, step, dtype=np.float64)
        ys = np.arange(0, h + step, step, dtype=np.float64)
        gx, gy = np.meshgrid(xs, ys)
        board = self.camera.unproject(np.stack([gx, gy], axis=-1))
        T = self._tex_from_board  # affine
        tex = (board @ T[:2, :2].T + T[:2, 2]).astype(np.float32)
        full_w, full_h = len(xs) * step, len(ys) * step
        up = cv2.resize(tex, (full_w, full_h), interpolation=cv2.INTER_LINEAR)
        # resize aligns pixel centres; shift so lattice node k sits at pixel k*step
        shift = (step - 1) / 2.0
        idx_x = np.clip(np.arange(w) + shift, 0, full_w - 1).round().astype(int)
        idx_y = np.clip(np.arange(h) + shift, 0, full_h - 1).round().astype(int)
        up = up[idx_y][:, idx_x]
        return cv2.convertMaps(
            np.ascontiguousarray(up[..., 0]), np.ascontiguousarray(up[..., 1]), cv2.CV_16SC2
        )

    def _fx(self, pts_m: np.ndarray) -> np.ndarray:
        """Board metres -> fixed-point texture pixels for cv2 drawing."""
        return np.round((np.asarray(pts_m) - self.origin_m) * self.px_per_m * _ONE).astype(np.int32)

    def _fill(self, tex: np.ndarray, poly_m: np.ndarray, colour: tuple[int, int, int]) -> None:
        cv2.fillPoly(tex, [self._fx(poly_m)], colour, cv2.LINE_AA, _SHIFT)

    def _disc(
        self, tex: np.ndarray, centre_m: Sequence[float], radius_m: float, colour, thickness: int = -1
    ) -> None:
        c = self._fx(np.array(centre_m))
        r = round(radius_m * self.px_per_m * _ONE)
        cv2.circle(tex, (int(c[0]), int(c[1])), r, colour, thickness, cv2.LINE_AA, _SHIFT)

    # -- drawing ------------------------------------------------------------------------------

    def _draw_static(self) -> np.ndarray:
        cam = self.camera
        tex = np.empty((self.texture_size[1], self.texture_size[0], 3), np.uint8)
        tex[:] = self.floor_bgr
        bx0, by0 = -cam.grid_offset_m[0], -cam.grid_offset_m[1]
        bw, bh = cam.board_size_m
        self._fill(tex, _rect(bx0 + bw / 2, by0 + bh / 2, bw, bh, 0.0), BOARD_BGR)
        gw, gh = cam.grid_size_m
        t = LINE_WIDTH_M
        for i in range(4):
            x = i * gw / 3
            self._fill(tex, _rect(x, gh / 2, t, gh + t, 0.0), LINE_BGR)
            y = i * gh / 3
            self._fill(tex, _rect(gw / 2, y, gw + t, t, 0.0), LINE_BGR)
        return tex

    def _draw_card(self, tex: np.ndarray, centre: np.ndarray, angle: float, ring: bool) -> None:
        self._fill(tex, _rect(centre[0], centre[1], CARD_SIZE_M, CARD_SIZE_M, angle), CARD_BGR)
        radius = CIRCLE_DIAMETER_M / 2
        if ring:
            self._disc(
                tex, centre, radius - RING_WIDTH_M / 2, INK_BGR, max(1, round(RING_WIDTH_M * self.px_per_m))
            )
        else:
            self._disc(tex, centre, radius, INK_BGR)

    def _draw_drone(self, tex: np.ndarray, centre: np.ndarray, yaw: float) -> None:
        self._disc(tex, centre + np.array([0.012, 0.016]), 0.055, tuple(int(v * 0.86) for v in BOARD_BGR))
        arm = MOTOR_TO_MOTOR_M / 2
        motors = [
            centre
            + arm
            * np.array(
                [math.cos(yaw + math.pi / 4 + k * math.pi / 2), math.sin(yaw + math.pi / 4 + k * math.pi / 2)]
            )
            for k in range(4)
        ]
        for m in motors:
            self._disc(tex, m, PROP_DIAMETER_M / 2, PROP_BGR)
            self._disc(tex, m, PROP_DIAMETER_M / 2, (150, 150, 154), 1)
        thickness = max(1, round(DRONE_ARM_WIDTH_M * self.px_per_m))
        c0 = self._fx(centre)
        for m in motors:
            c1 = self._fx(m)
            cv2.line(
                tex,
                (int(c0[0]), int(c0[1])),
                (int(c1[0]), int(c1[1])),
                DRONE_BGR,
                thickness,
                cv2.LINE_AA,
                _SHIFT,
            )
            self._disc(tex, m, MOTOR_RADIUS_M, (22, 22, 24))
        self._fill(tex, _rect(centre[0], centre[1], *DRONE_BODY_M, yaw), DRONE_BGR)
        self._disc(tex, centre + np.array([0.01 * math.cos(yaw), 0.01 * math.sin(yaw)]), 0.003, (40, 40, 200))

    def _draw_hand(
        self, tex: np.ndarray, scene: BoardScene, rng: np.random.Generator, *, covered: bool = True
    ) -> tuple[int, ...]:
        """Draw the arm and hand of `scene` on tex; the cells it covers (only when `covered`: the
        camera's frames do not ask, and the lookup draws nothing from the generator)."""
        cell = scene.hand_cell
        assert cell is not None
        jitter = (rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04), rng.uniform(-0.3, 0.3))
        sleeve, forearm, palm, thumb = hand_outline_m(self.camera, cell, jitter)
        skin = SKIN_BGR[int(rng.integers(len(SKIN_BGR)))]
        sleeve_colour = SLEEVE_BGR[int(rng.integers(len(SLEEVE_BGR)))]
        # the arm's soft shadow on whatever lies below
        offset = np.array([0.035, 0.045])
        shadow = [p + offset for p in (sleeve, forearm, palm)]
        pts = self._fx(np.concatenate(shadow)) >> _SHIFT
        x0, y0 = np.maximum(pts.min(axis=0) - 2, 0)
        x1, y1 = np.minimum(pts.max(axis=0) + 2, [tex.shape[1], tex.shape[0]])
        if x1 > x0 and y1 > y0:
            mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
            for p in shadow:
                cv2.fillPoly(mask, [(self._fx(p) >> _SHIFT) - [x0, y0]], 255, cv2.LINE_AA)
            k = max(3, int(0.04 * self.px_per_m) | 1)
            mask = cv2.GaussianBlur(mask, (k, k), 0)
            region = tex[y0:y1, x0:x1].astype(np.float32)
            region *= (1.0 - 0.35 * mask.astype(np.float32) / 255.0)[..., None]
            tex[y0:y1, x0:x1] = region.astype(np.uint8)
        tip = np.mean(palm, axis=0)
        if scene.cells[cell - 1] == 0:  # the card about to be placed, held under the fingers
            self._draw_card(
                tex, tip + rng.uniform(-0.03, 0.03, 2), rng.uniform(-0.5, 0.5), bool(rng.integers(2))
            )
        self._fill(tex, sleeve, sleeve_colour)
        self._fill(tex, forearm, skin)
        self._fill(tex, palm, skin)
        self._fill(tex, thumb, tuple(int(v * 0.92) for v in skin))
        return cells_covered(self.camera, [sleeve, forearm, palm, thumb]) if covered else ()

    def draw_texture(
        self, scene: BoardScene, rng: np.random.Generator, *, covered: bool = True
    ) -> tuple[np.ndarray, tuple[int, ...]]:
        """The scene drawn top-down (read-only when no hand is drawn on it) and the cells the hand
        covers (with `covered`; else ())."""
        tex = self._board_texture(scene)
        occluded: tuple[int, ...] = ()
        if scene.hand_cell is not None:
            tex = tex.copy()
            occluded = self._draw_hand(tex, scene, rng, covered=covered)
        return tex, occluded

    def _board_texture(self, scene: BoardScene) -> np.ndarray:
        """The board with its cards and drones (no hand), kept for the next frame of the same board:
        a hand reaching over it is drawn on a copy (the same drawing calls on the same pixels, so
        the same bytes)."""
        key = (scene.cells, scene.card_offsets, scene.card_rings)
        cached = self._board_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        tex = self._static.copy()
        offsets = scene.card_offsets or _DEFAULT_OFFSETS
        rings = scene.card_rings or tuple(cell % 3 == 0 for cell in range(1, 10))
        for i, value in enumerate(scene.cells):
            if value == 0:
                continue
            cx, cy = cell_centre_m(self.camera, i + 1)
            dx, dy, angle = offsets[i]
            centre = np.array([cx + dx, cy + dy])
            if value < 0:
                self._draw_card(tex, centre, angle, bool(rings[i]))
            else:
                self._draw_drone(tex, centre, angle)
        tex.flags.writeable = False
        self._board_cache = (key, tex)
        return tex

    # -- camera ------------------------------------------------------------------------------

    def _light_field(self, level: Difficulty, rng: np.random.Generator) -> np.ndarray:
        """(h, w, 3) relative gain over the image, the same in every colour plane."""
        w, h = self.size
        lw, lh = max(4, w // 16), max(4, h // 16)
        ang = rng.uniform(0, 2 * math.pi)
        yy, xx = np.mgrid[0:lh, 0:lw].astype(np.float32)
        ramp = (xx / lw - 0.5) * math.cos(ang) + (yy / lh - 0.5) * math.sin(ang)
        field = 1.0 + 2.0 * level.light_gradient * ramp * rng.uniform(0.5, 1.0)
        field = field.astype(np.float32)
        if level.shadows:
            shade = np.zeros((lh, lw), np.float32)
            for _ in range(level.shadows):
                centre = (int(rng.integers(0, lw)), int(rng.integers(0, lh)))
                axes = (int(rng.integers(lw // 8, lw // 3)), int(rng.integers(lh // 8, lh // 3)))
                cv2.ellipse(
                    shade, centre, axes, float(rng.uniform(0, 180)), 0, 360, float(level.shadow_depth), -1
                )
            k = max(3, (lw // 6) | 1)
            shade = cv2.GaussianBlur(shade, (k, k), 0)
            field *= 1.0 - shade
        # Resized with its planes side by side: each plane interpolates as alone.
        light = self._light_buffer
        cv2.resize(cv2.merge((field, field, field)), (w, h), dst=light, interpolation=cv2.INTER_LINEAR)
        return light

    def _optics(
        self, scene: BoardScene, rng: np.random.Generator, level: Difficulty, *, covered: bool = True
    ) -> tuple[np.ndarray, tuple[int, ...]]:
        """The scene drawn, seen through the lens and focus-blurred (read-only: it may be cached),
        and the cells the hand covers (with `covered`)."""
        tex, occluded = self.draw_texture(scene, rng, covered=covered)
        w, h = self.size
        if self._maps is not None:
            image = cv2.remap(
                tex, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
            )
        else:
            image = cv2.warpPerspective(
                tex,
                self._tex_from_undistorted,
                (w, h),
                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                borderMode=cv2.BORDER_REPLICATE,
            )
        if level.blur_sigma_px > 0:
            image = cv2.GaussianBlur(image, (0, 0), level.blur_sigma_px)
        image.flags.writeable = False
        return image, occluded

    def render(
        self,
        scene: BoardScene,
        rng: np.random.Generator,
        difficulty: str = "clean",
        *,
        with_info: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, RenderInfo]:
        level = difficulty_named(difficulty)
        # Without a hand the scene draws nothing from the generator until the camera's faults, so
        # its warped, focus-blurred image is a function of the scene alone: a board that has not
        # changed since the last frame is not drawn again (the same bytes; the faults that follow
        # still take their fresh draws).
        key = (scene, level.blur_sigma_px) if scene.hand_cell is None else None
        cached = self._optics_cache
        if key is not None and cached is not None and cached[0] == key:
            image, occluded = cached[1], ()
            self.optics_cache_hits += 1
        else:
            image, occluded = self._optics(scene, rng, level, covered=with_info)
            if key is not None:  # a hand's frame leaves the board's last one in place
                self._optics_cache = (key, image)
        if level.motion_blur_px >= 3 and rng.random() < 0.5:
            k = int(rng.integers(3, level.motion_blur_px + 1))
            kernel = np.zeros((k, k), np.float32)
            a = rng.uniform(0, math.pi)
            c = (k - 1) / 2
            d = (k - 1) / 2
            cv2.line(
                kernel,
                (round(c - d * math.cos(a)), round(c - d * math.sin(a))),
                (round(c + d * math.cos(a)), round(c + d * math.sin(a))),
                1.0,
                1,
            )
            image = cv2.filter2D(image, -1, kernel / kernel.sum())
        light = self._light_field(level, rng)
        noise = self._noise(rng, level.noise_sigma) if level.noise_sigma > 0 else None
        # The float32 products and sums of the image's planes with the gain and the noise (cv2's
        # mixed-depth multiply converts the bytes to float32 first, as astype does), saturated
        # back to bytes; ink stays far above the noise.
        work = cv2.multiply(image, light, dst=self._work_buffer, dtype=cv2.CV_32F)
        if noise is not None:
            np.add(work, noise, out=work)
        image = cv2.convertScaleAbs(work)
        if level.jpeg_quality is not None:
            q = int(rng.integers(level.jpeg_quality[0], level.jpeg_quality[1] + 1))
            ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, q])
            if ok:
                image = cv2.imdecode(data, cv2.IMREAD_COLOR)
        if with_info:
            return image, RenderInfo(occluded_cells=occluded)
        return image


@lru_cache(maxsize=8)
def _renderer(camera: CameraCalibration, size: tuple[int, int]) -> BoardRenderer:
    return BoardRenderer(camera, size)


def render_board(
    scene: BoardScene,
    camera: CameraCalibration,
    rng: np.random.Generator,
    difficulty: str = "clean",
    size: tuple[int, int] | None = None,
) -> np.ndarray:
    """One BGR uint8 camera image (h, w, 3) of `scene`, as `camera` sees it at `size` (default: its own)."""
    size = tuple(size) if size is not None else tuple(camera.image_size)
    image = _renderer(camera, (int(size[0]), int(size[1]))).render(scene, rng, difficulty)
    assert isinstance(image, np.ndarray)
    return image
