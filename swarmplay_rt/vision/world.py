"""An independent model of boards the reader has never seen, for held-out benchmarks.

Nothing here comes from the reader: this module has its own card, grid, drone and hand models and
draws them wider than the reader is built for, so its images can disagree with the reader.
- Grids: square cells 0.25-0.35 m, lines 5-20 mm wide in a dark colour (black, blue, green,
  brown, red), with an outer border or without ("#": four lines ending one cell beyond the
  crossings), a white or off-white board 3-20 cm beyond the grid.
- O cards: a dark round mark 35-95% of the cell across, a ring (width 8-30% of the mark) or a
  disc, on a white, grey or kraft card 1.02-1.35 times the mark, askew up to 45 degrees and off
  centre, so cards overlap grid lines.
- Crazyflie 2.x seen from above: the dark PCB cross 92 mm motor to motor (Bitcraze's datasheet),
  motors at its ends in light or dark mounts, a light or dark battery on top, and two-bladed
  45 mm propellers (none, dark or light) at rest at random angles.
- Hands: a forearm and hand coming in over the board's edge from outside the image, skin of many
  tones, a sleeve of any colour (also black, grey or white) from 12-40 cm behind the fingertips
  or bare, a soft shadow beside it; sometimes holding a card.
- Camera and light: tilt up to 15 degrees, any yaw up to 25 degrees; light gradients, soft
  shadows, ceiling lamps reflected as broad highlights, small saturated glare spots, focus and
  motion blur, sensor noise, JPEG.
Every sample records its factors (the values drawn) so accuracy can be reported per factor.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import cv2
import numpy as np
import numpy.typing as npt

from swarmplay_rt.vision.calibration import CameraCalibration
from swarmplay_rt.vision.camera_model import overhead_camera

T = TypeVar("T")
# A colour as OpenCV draws it: blue, green, red (0..255).
BGR = tuple[int, ...]

LEVELS = ("clean", "moderate", "hard")
LINE_INKS = ((20, 20, 20), (70, 30, 20), (30, 60, 25), (25, 40, 70), (30, 30, 110), (60, 60, 60))
CARD_COLOURS = {"white": (238, 240, 241), "grey": (170, 172, 172), "kraft": (112, 152, 190)}
MARK_INKS = ((18, 18, 20), (90, 30, 20), (25, 25, 120), (30, 70, 30), (40, 55, 80))
SKINS = ((170, 190, 235), (130, 160, 215), (95, 130, 190), (70, 100, 150), (45, 65, 100), (35, 45, 70))
SLEEVES = ((20, 20, 20), (120, 120, 120), (235, 235, 235), (140, 60, 30), (40, 40, 170), (60, 120, 60))
CF_MOTOR_TO_MOTOR_M = 0.092  # Crazyflie 2.1 datasheet: 92 x 92 x 29 mm
CF_PROP_M = 0.045  # 45 mm propellers


@dataclass(frozen=True)
class Card:
    cell: int  # 1..9
    offset_m: tuple[float, float]
    angle_rad: float
    mark_m: float  # diameter of the mark
    ring_m: float | None  # ring width; None: a filled disc
    card_m: float  # side of the square card
    card_bgr: tuple[int, int, int]
    ink_bgr: tuple[int, int, int]


@dataclass(frozen=True)
class Drone:
    cell: int
    offset_m: tuple[float, float]
    yaw_rad: float
    battery_light: bool
    mounts_light: bool
    props: str  # "none", "dark", "light"
    prop_angles: tuple[float, ...]


@dataclass(frozen=True)
class Hand:
    tip_m: tuple[float, float]  # fingertips, grid metres
    direction_rad: float  # from the tip towards the shoulder
    width_m: float
    skin_bgr: tuple[int, int, int]
    sleeve_bgr: tuple[int, int, int] | None
    sleeve_from_m: float
    card: Card | None  # a card held under the fingers


@dataclass(frozen=True)
class Light:
    gradient: float
    shadows: int
    ceiling_lamps: int
    glare_spots: int
    blur_px: float
    motion_px: int
    noise: float
    jpeg: int | None


@dataclass(frozen=True)
class World:
    cell_m: float
    line_m: float
    line_bgr: tuple[int, int, int]
    bordered: bool
    board_bgr: tuple[int, int, int]
    margin_m: tuple[float, float, float, float]  # left, top, right, bottom beyond the grid
    cells: tuple[int, ...]  # 0 empty, +1 drone, -1 O card
    cards: tuple[Card, ...]
    drones: tuple[Drone, ...]
    hand: Hand | None
    tilt_deg: float
    camera: CameraCalibration
    light: Light
    factors: dict[str, str] = field(default_factory=dict, hash=False, compare=False)


def _choice(rng: np.random.Generator, items: Sequence[T]) -> T:
    return items[int(rng.integers(0, len(items)))]


def random_cells(rng: np.random.Generator, max_pieces: int = 9) -> tuple[int, ...]:
    pieces = int(rng.integers(0, max_pieces + 1))
    order = rng.permutation(9)
    first = 1 if rng.random() < 0.5 else -1
    cells = [0] * 9
    for k in range(pieces):
        cells[int(order[k])] = first if k % 2 == 0 else -first
    return tuple(cells)


def random_card(rng: np.random.Generator, cell: int, cell_m: float) -> Card:
    mark = float(rng.uniform(0.35, 0.95)) * cell_m
    ring = None if rng.random() < 0.3 else float(rng.uniform(0.08, 0.3)) * mark
    card = mark * float(rng.uniform(1.02, 1.35))
    slack = max(0.0, (cell_m - mark) / 2)  # the mark's centre stays within its cell
    reach = min(0.06, slack + 0.2 * cell_m) if rng.random() < 0.5 else min(0.015, slack)
    off = (float(rng.uniform(-reach, reach)), float(rng.uniform(-reach, reach)))
    # keep the mark's centre inside the cell with a fifth of the mark to spare
    lim = cell_m / 2 - 0.05 * cell_m
    off = (float(np.clip(off[0], -lim, lim)), float(np.clip(off[1], -lim, lim)))
    name = _choice(rng, tuple(CARD_COLOURS))
    return Card(
        cell,
        off,
        float(rng.uniform(-math.pi / 4, math.pi / 4)),
        mark,
        ring,
        card,
        CARD_COLOURS[name],
        _choice(rng, MARK_INKS),
    )


def random_world(
    rng: np.random.Generator,
    level: str,
    size: tuple[int, int],
    *,
    hand: bool = False,
    cells: tuple[int, ...] | None = None,
) -> World:
    cell_m = float(rng.uniform(0.25, 0.35))
    line_m = float(rng.uniform(0.005, 0.020))
    bordered = bool(rng.random() < 0.5)
    left, top, right, bottom = (float(rng.uniform(0.03, 0.2)) for _ in range(4))
    margin = (left, top, right, bottom)
    blue, green, red = (int(v) for v in np.clip(np.array([232, 236, 238]) + rng.integers(-18, 8, 3), 0, 255))
    board = (blue, green, red)
    cells = random_cells(rng) if cells is None else cells
    cards = tuple(random_card(rng, i + 1, cell_m) for i, v in enumerate(cells) if v == -1)
    drones = tuple(
        Drone(
            i + 1,
            (float(rng.uniform(-0.03, 0.03)), float(rng.uniform(-0.03, 0.03))),
            float(rng.uniform(0, 2 * math.pi)),
            bool(rng.random() < 0.5),
            bool(rng.random() < 0.5),
            _choice(rng, ("none", "dark", "light")),
            tuple(float(a) for a in rng.uniform(0, math.pi, 4)),
        )
        for i, v in enumerate(cells)
        if v == 1
    )
    max_tilt = {"clean": 3.0, "moderate": 8.0, "hard": 15.0}[level]
    tilt = float(rng.uniform(0, max_tilt))
    heading = float(rng.uniform(0, 2 * math.pi))
    grid = (3 * cell_m, 3 * cell_m)
    board_size = (grid[0] + margin[0] + margin[2], grid[1] + margin[1] + margin[3])
    camera = overhead_camera(
        size,
        tilt_x_rad=math.radians(tilt) * math.cos(heading),
        tilt_y_rad=math.radians(tilt) * math.sin(heading),
        yaw_rad=float(rng.uniform(-0.44, 0.44)),
        fill=float(rng.uniform(0.82, 0.95)),
        grid_size_m=grid,
        board_size_m=board_size,
        grid_offset_m=(margin[0], margin[1]),
    )
    light = {
        "clean": Light(0.05, 0, 0, 0, 0.0, 0, 1.5, None),
        "moderate": Light(0.2, 1, int(rng.integers(0, 2)), 0, 0.6, 0, 3.0, int(rng.integers(80, 96))),
        "hard": Light(
            0.35,
            2,
            int(rng.integers(0, 3)),
            int(rng.integers(0, 3)),
            float(rng.uniform(0.5, 1.3)),
            7 if rng.random() < 0.4 else 0,
            float(rng.uniform(5.0, 8.0)),
            int(rng.integers(40, 80)),
        ),
    }[level]
    the_hand = random_hand(rng, cell_m, margin) if hand else None
    world = World(
        cell_m,
        line_m,
        _choice(rng, LINE_INKS),
        bordered,
        board,
        margin,
        cells,
        cards,
        drones,
        the_hand,
        tilt,
        camera,
        light,
    )
    world.factors.update(_factors(world))
    return world


def random_hand(rng: np.random.Generator, cell_m: float, margin: tuple[float, float, float, float]) -> Hand:
    g = 3 * cell_m
    cell = int(rng.integers(1, 10))
    r, c = divmod(cell - 1, 3)
    tip = ((c + float(rng.uniform(0.2, 0.8))) * cell_m, (r + float(rng.uniform(0.2, 0.8))) * cell_m)
    # the arm comes from the nearest board edge, mostly the player's (bottom) side
    distances = {"bottom": g - tip[1], "left": tip[0], "right": g - tip[0], "top": tip[1] + 0.4}
    edge = min(distances, key=lambda k: distances[k] + float(rng.uniform(0, 0.25)))
    base = {"bottom": math.pi / 2, "left": math.pi, "right": 0.0, "top": -math.pi / 2}[edge]
    sleeve = None if rng.random() < 0.25 else _choice(rng, SLEEVES)
    card = random_card(rng, cell, cell_m) if rng.random() < 0.4 else None
    return Hand(
        tip,
        base + float(rng.uniform(-0.5, 0.5)),
        float(rng.uniform(0.065, 0.1)),
        _choice(rng, SKINS),
        sleeve,
        float(rng.uniform(0.12, 0.4)),
        card,
    )


def _factors(world: World) -> dict[str, str]:
    """The drawn values, in bins, for reporting accuracy per factor."""
    f: dict[str, str] = {
        "grid": "bordered" if world.bordered else "borderless",
        "line_mm": "5-10" if world.line_m < 0.010 else ("10-15" if world.line_m < 0.015 else "15-20"),
        "tilt_deg": "0-5" if world.tilt_deg < 5 else ("5-10" if world.tilt_deg < 10 else "10-15"),
        "ceiling_lamps": "yes" if world.light.ceiling_lamps else "no",
        "glare": "yes" if world.light.glare_spots else "no",
        "hand": "yes" if world.hand is not None else "no",
    }
    return f


def card_factors(card: Card, cell_m: float, line_m: float) -> dict[str, str]:
    """Per-cell factors of an O card."""
    size = card.mark_m / cell_m
    askew = abs(math.degrees(card.angle_rad))
    half_diag = card.card_m / 2 * (abs(math.cos(card.angle_rad)) + abs(math.sin(card.angle_rad)))
    overlap = any(abs(o) + half_diag > cell_m / 2 - line_m / 2 for o in card.offset_m)
    colour = next(name for name, bgr in CARD_COLOURS.items() if bgr == card.card_bgr)
    return {
        "mark_size": "35-55%" if size < 0.55 else ("55-75%" if size < 0.75 else "75-95%"),
        "mark": "disc" if card.ring_m is None else "ring",
        "card": colour,
        "askew_deg": "0-15" if askew < 15 else ("15-30" if askew < 30 else "30-45"),
        "card_over_line": "yes" if overlap else "no",
    }


def drone_factors(drone: Drone) -> dict[str, str]:
    return {
        "battery": "light" if drone.battery_light else "dark",
        "motor_mounts": "light" if drone.mounts_light else "dark",
        "props": drone.props,
    }


# ---------------------------------------------------------------------------------------------
# Drawing


class _Canvas:
    """A texture of the board plane in grid metres, drawn with sub-pixel anti-aliased shapes."""

    SHIFT = 4

    def __init__(self, world: World, px_per_m: float) -> None:
        m = world.margin_m
        self.lo = np.array([-m[0] - 0.6, -m[1] - 0.6])
        hi = np.array([3 * world.cell_m + m[2] + 0.6, 3 * world.cell_m + m[3] + 0.6])
        self.s = px_per_m
        w, h = (math.ceil(float(v)) for v in (hi - self.lo) * px_per_m)
        self.tex = np.empty((h, w, 3), np.uint8)

    def fx(self, pts: npt.ArrayLike) -> np.ndarray:
        """Grid metres -> texture pixels in OpenCV's fixed point (SHIFT fractional bits)."""
        fixed: np.ndarray = np.round((np.asarray(pts, float) - self.lo) * self.s * (1 << self.SHIFT))
        return fixed.astype(np.int32)

    def poly(self, pts: npt.ArrayLike, colour: BGR) -> None:
        cv2.fillPoly(self.tex, [self.fx(pts)], colour, cv2.LINE_AA, self.SHIFT)

    def disc(self, centre: npt.ArrayLike, radius_m: float, colour: BGR, width_m: float | None = None) -> None:
        c = self.fx(centre)
        if width_m is None:
            r, t = round(radius_m * self.s * 16), -1
        else:
            r, t = round((radius_m - width_m / 2) * self.s * 16), max(1, round(width_m * self.s))
        cv2.circle(self.tex, (int(c[0]), int(c[1])), max(r, 1), colour, t, cv2.LINE_AA, self.SHIFT)

    def from_grid(self) -> np.ndarray:
        """3x3 affine: grid metres -> texture pixels (centres)."""
        s = self.s
        return np.array([[s, 0, -self.lo[0] * s - 0.5], [0, s, -self.lo[1] * s - 0.5], [0, 0, 1.0]])


def rect(cx: float, cy: float, w: float, h: float, angle: float = 0.0) -> np.ndarray:
    ca, sa = math.cos(angle), math.sin(angle)
    local = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
    corners: np.ndarray = local @ np.array([[ca, sa], [-sa, ca]]) + np.array([cx, cy])
    return corners


def centre_of(world: World, cell: int, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    r, c = divmod(cell - 1, 3)
    return np.array([(c + 0.5) * world.cell_m + offset[0], (r + 0.5) * world.cell_m + offset[1]])


def _draw_grid(cv: _Canvas, world: World) -> None:
    m, g, t = world.margin_m, 3 * world.cell_m, world.line_m
    cv.tex[:] = (70, 78, 86)
    cv.poly(
        rect((g + m[2] - m[0]) / 2, (g + m[3] - m[1]) / 2, g + m[0] + m[2], g + m[1] + m[3]), world.board_bgr
    )
    ks = range(4) if world.bordered else (1, 2)
    for k in ks:
        p = k * world.cell_m
        cv.poly(rect(p, g / 2, t, g + (t if world.bordered else 0.0)), world.line_bgr)
        cv.poly(rect(g / 2, p, g + (t if world.bordered else 0.0), t), world.line_bgr)


def _draw_card(cv: _Canvas, world: World, card: Card, centre: np.ndarray | None = None) -> None:
    c = centre_of(world, card.cell, card.offset_m) if centre is None else centre
    shadow = tuple(int(v * 0.8) for v in world.board_bgr)
    cv.poly(rect(c[0] + 0.002, c[1] + 0.003, card.card_m, card.card_m, card.angle_rad), shadow)
    cv.poly(rect(c[0], c[1], card.card_m, card.card_m, card.angle_rad), card.card_bgr)
    cv.disc(c, card.mark_m / 2, card.ink_bgr, card.ring_m)


def _draw_drone(cv: _Canvas, world: World, d: Drone) -> None:
    c = centre_of(world, d.cell, d.offset_m)
    half = CF_MOTOR_TO_MOTOR_M / 2
    pcb = (28, 28, 30)
    cv.disc(c + np.array([0.006, 0.008]), 0.05, tuple(int(v * 0.85) for v in world.board_bgr))  # shadow
    motors = [
        c
        + half
        * np.array(
            [
                math.cos(d.yaw_rad + math.pi / 4 + k * math.pi / 2),
                math.sin(d.yaw_rad + math.pi / 4 + k * math.pi / 2),
            ]
        )
        for k in range(4)
    ]
    for mpos in motors:
        mid = (c + mpos) / 2
        ang = math.atan2(mpos[1] - c[1], mpos[0] - c[0])
        cv.poly(rect(mid[0], mid[1], half, 0.007, ang), pcb)
    cv.poly(rect(c[0], c[1], 0.034, 0.034, d.yaw_rad), pcb)
    mount = (200, 200, 196) if d.mounts_light else (35, 35, 38)
    for mpos in motors:
        cv.disc(mpos, 0.0065, mount)
        cv.disc(mpos, 0.0035, (90, 90, 95))
    battery = (190, 196, 200) if d.battery_light else (50, 52, 56)
    cv.poly(rect(c[0], c[1], 0.03, 0.02, d.yaw_rad + math.pi / 2), battery)
    if d.props != "none":
        colour = (40, 40, 44) if d.props == "dark" else (205, 210, 212)
        for mpos, a in zip(motors, d.prop_angles, strict=True):
            cv.poly(rect(mpos[0], mpos[1], CF_PROP_M, 0.006, a), colour)
            cv.disc(mpos, 0.004, colour)


def _hand_polygons(hand: Hand) -> list[tuple[np.ndarray, tuple[int, int, int]]]:
    tip = np.array(hand.tip_m)
    d = np.array([math.cos(hand.direction_rad), math.sin(hand.direction_rad)])
    n = np.array([-d[1], d[0]])
    w = hand.width_m
    shoulder = tip + d * 2.0
    out = []
    wrist = tip + d * 0.17
    arm = np.array(
        [wrist + n * w * 0.5, shoulder + n * w * 0.75, shoulder - n * w * 0.75, wrist - n * w * 0.5]
    )
    out.append((arm, hand.skin_bgr))
    palm_c = tip + d * 0.09
    t = np.linspace(0, 2 * math.pi, 28, endpoint=False)
    a, b = 0.085, w * 0.62
    palm = np.column_stack(
        [
            palm_c[0] + a * np.cos(t) * d[0] + b * np.sin(t) * n[0],
            palm_c[1] + a * np.cos(t) * d[1] + b * np.sin(t) * n[1],
        ]
    )
    out.append((palm, hand.skin_bgr))
    for k in range(4):  # fingers
        base = tip + d * 0.05 + n * w * (k - 1.5) * 0.27
        bx, by = base - d * 0.02
        out.append((rect(bx, by, 0.015, 0.055, hand.direction_rad + math.pi / 2), hand.skin_bgr))
    if hand.sleeve_bgr is not None:
        s0 = tip + d * hand.sleeve_from_m
        sleeve = np.array(
            [s0 + n * w * 0.75, shoulder + n * w * 0.95, shoulder - n * w * 0.95, s0 - n * w * 0.75]
        )
        out.append((sleeve, hand.sleeve_bgr))
    return out


def hand_mask_m(world: World, px_per_m: float = 100.0) -> tuple[int, ...]:
    """Cells 1..9 any part of which the hand (or the card it holds) covers."""
    if world.hand is None:
        return ()
    g = 3 * world.cell_m
    n = round(g * px_per_m)
    mask = np.zeros((n, n), np.uint8)
    polys = [p for p, _ in _hand_polygons(world.hand)]
    if world.hand.card is not None:
        card = world.hand.card
        polys.append(rect(*_held_card_centre(world.hand), card.card_m, card.card_m, card.angle_rad))
    for poly in polys:
        cv2.fillPoly(mask, [np.round(poly * px_per_m).astype(np.int32)], 255)
    cells = []
    for cell in range(1, 10):
        r, c = divmod(cell - 1, 3)
        if mask[r * n // 3 : (r + 1) * n // 3, c * n // 3 : (c + 1) * n // 3].any():
            cells.append(cell)
    return tuple(cells)


def _held_card_centre(hand: Hand) -> tuple[float, float]:
    d = np.array([math.cos(hand.direction_rad), math.sin(hand.direction_rad)])
    c = np.array(hand.tip_m) + d * 0.02
    return float(c[0]), float(c[1])


def _draw_hand(cv: _Canvas, world: World, hand: Hand) -> None:
    polys = _hand_polygons(hand)
    shade = np.zeros(cv.tex.shape[:2], np.uint8)
    for poly, _ in polys:
        cv2.fillPoly(shade, [cv.fx(np.asarray(poly) + np.array([0.03, 0.04]))], 255, cv2.LINE_AA, cv.SHIFT)
    k = max(3, int(0.05 * cv.s) | 1)
    shade = cv2.GaussianBlur(shade, (k, k), 0).astype(np.float32) / 255.0
    cv.tex[:] = (cv.tex * (1.0 - 0.35 * shade[..., None])).astype(np.uint8)
    if hand.card is not None:
        _draw_card(cv, world, hand.card, np.array(_held_card_centre(hand)))
    for poly, colour in polys:
        cv.poly(poly, colour)


def render_world(world: World, rng: np.random.Generator) -> tuple[np.ndarray, tuple[int, ...]]:
    """(BGR uint8 image, cells the hand covers) of `world` through its camera."""
    cam = world.camera
    w, h = cam.image_size
    corners = np.array(cam.corners_px)
    grid_px = float(np.max(np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1)))
    cv = _Canvas(world, 1.5 * grid_px / (3 * world.cell_m))
    _draw_grid(cv, world)
    for card in world.cards:
        _draw_card(cv, world, card)
    for drone in world.drones:
        _draw_drone(cv, world, drone)
    if world.hand is not None:
        _draw_hand(cv, world, world.hand)
    image_from_tex = cam.homography() @ np.linalg.inv(cv.from_grid())
    image = cv2.warpPerspective(
        cv.tex, image_from_tex, (w, h), flags=cv2.INTER_AREA, borderMode=cv2.BORDER_REPLICATE
    )
    return _camera_faults(image, world.light, rng), hand_mask_m(world)


def _camera_faults(image: np.ndarray, light: Light, rng: np.random.Generator) -> np.ndarray:
    h, w = image.shape[:2]
    lw, lh = max(8, w // 16), max(8, h // 16)
    yy, xx = np.mgrid[0:lh, 0:lw].astype(np.float32)
    a = rng.uniform(0, 2 * math.pi)
    gain = 1.0 + 2 * light.gradient * rng.uniform(0.5, 1.0) * (
        (xx / lw - 0.5) * math.cos(a) + (yy / lh - 0.5) * math.sin(a)
    )
    for _ in range(light.shadows):
        shade = np.zeros((lh, lw), np.float32)
        cv2.ellipse(
            shade,
            (int(rng.integers(0, lw)), int(rng.integers(0, lh))),
            (int(rng.integers(lw // 8, lw // 3)), int(rng.integers(lh // 8, lh // 3))),
            float(rng.uniform(0, 180)),
            0,
            360,
            float(rng.uniform(0.2, 0.45)),
            -1,
        )
        gain *= 1.0 - cv2.GaussianBlur(shade, (0, 0), lw / 14)
    add: np.ndarray = np.zeros((lh, lw), np.float32)
    for _ in range(light.ceiling_lamps):  # a lamp's broad reflection on the matte board
        cx, cy, r = rng.uniform(0, lw), rng.uniform(0, lh), rng.uniform(lw / 10, lw / 5)
        add += float(rng.uniform(25, 60)) * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * r * r))
    gain = cv2.resize(gain.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    add = np.asarray(cv2.resize(add, (w, h), interpolation=cv2.INTER_LINEAR), dtype=np.float32)  # no copy
    for _ in range(light.glare_spots):  # small specular spots (a glossy card, the board's laminate)
        spot = np.zeros((h, w), np.float32)
        r = float(rng.uniform(0.01, 0.03)) * w
        cv2.circle(spot, (int(rng.integers(0, w)), int(rng.integers(0, h))), int(r), 1.0, -1)
        add += float(rng.uniform(60, 120)) * cv2.GaussianBlur(spot, (0, 0), r / 2)
    if light.blur_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), light.blur_px)
    if light.motion_px >= 3:
        k = int(rng.integers(3, light.motion_px + 1))
        kernel = np.zeros((k, k), np.float32)
        ang = rng.uniform(0, math.pi)
        c = (k - 1) / 2
        cv2.line(
            kernel,
            (round(c - c * math.cos(ang)), round(c - c * math.sin(ang))),
            (round(c + c * math.cos(ang)), round(c + c * math.sin(ang))),
            1.0,
            1,
        )
        image = cv2.filter2D(image, -1, kernel / kernel.sum())
    work = image.astype(np.float32) * gain[..., None] + add[..., None]
    work += rng.standard_normal(work.shape[:2], dtype=np.float32)[..., None] * np.float32(light.noise)
    out: np.ndarray = cv2.convertScaleAbs(work)
    if light.jpeg is not None:
        ok, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(light.jpeg)])
        decoded = cv2.imdecode(data, cv2.IMREAD_COLOR) if ok else None
        if decoded is not None:  # (a JPEG of our own never fails to decode; None would be no image)
            out = decoded
    return out


def empty_twin(world: World) -> World:
    """The same board and camera with nothing on it (the calibration photo of a game's board)."""
    twin = World(
        world.cell_m,
        world.line_m,
        world.line_bgr,
        world.bordered,
        world.board_bgr,
        world.margin_m,
        (0,) * 9,
        (),
        (),
        None,
        world.tilt_deg,
        world.camera,
        world.light,
    )
    twin.factors.update(world.factors)
    return twin
