"""Second looks for a drone whose ink is faint: a small object whose ink falls apart at the
reader's ink level (a drone of light parts, its thin arms blurred), and, in a cell read empty,
something compact darker than the soft ink level (a drone under glare shows no more).

Both work on the frame's normalised image (board ~1, ink ~0.1) and its grid-line mask, around
one cell of the canonical geometry; pure functions of the frame."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from swarmplay_rt.ports import CellState
from swarmplay_rt.vision import marks
from swarmplay_rt.vision.canonical import CanonicalGeometry
from swarmplay_rt.vision.colour import colourful

SOFT_INK = 0.7  # a second look at a small object that falls apart at INK
SOFT_LOOKS = (SOFT_INK, 0.8)  # and a third, softer still (light mounts and battery under a lamp)
FAINT_OBJECT = 3  # pixels darker than SOFT_INK in one piece (a drone under glare shows no more): not empty
FAINT_CORE = 0.6  # of the local white: the darkest of such an object (a soft shadow stays above)
FAINT_AREA = 0.4  # of the cell's area darker than FAINT_CORE, clear of the lines: never an empty cell
FAINT_INSET = 0.03  # of a cell in from its lines: up to there a drone may reach, no further
FAINT_JOIN_PX = 5  # pieces of it up to 4 pixels apart are one (a light battery parts a drone's frame)
DRONE_ONE_PIECE_SOFT = 0.8  # of the softer ink in the largest piece
JOINED_GROW = 0.2  # of a cell beyond the ink's box, for a drone seen in joined pieces
FAINT_DRONE_INSET = 0.08  # of a cell in from its lines: as far as a drone's softer look is sought


@dataclass(frozen=True)
class FrameView:
    """What the second looks need of one frame: the normalised top-down image (float32), the grid
    lines found in it (uint8 mask), the top-down frame as given (grey or BGR) and the geometry."""

    norm: np.ndarray
    lines: np.ndarray
    top: np.ndarray
    geometry: CanonicalGeometry
    cell_px: float


def faint_drone(
    view: FrameView,
    box: tuple[int, int, int, int],
    cell: int,
    soft_ink: float = SOFT_INK,
    *,
    joined: bool = False,
) -> tuple[CellState, float]:
    """A small object whose ink falls apart (a drone of light parts, its thin arms blurred):
    judged again on what is darker than `soft_ink` of the local white around it, in one piece;
    `joined`: pieces up to FAINT_JOIN_PX - 1 apart are one, in a box grown further (a light
    battery parts the frame into pieces, and the thin arms beyond them reach out of the box)."""
    geo = view.geometry
    grow = round((JOINED_GROW if joined else 0.1) * view.cell_px)
    cx0, cy0, cx1, cy1 = geo.cell_box(cell, FAINT_DRONE_INSET)
    x0, y0 = max(box[0] - grow, cx0), max(box[1] - grow, cy0)
    x1, y1 = min(box[2] + grow, cx1), min(box[3] + grow, cy1)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return CellState.UNKNOWN, 0.0
    soft = _soft_off_lines(view, (x0, y0, x1, y1), soft_ink)
    pieces = cv2.dilate(soft, np.ones((FAINT_JOIN_PX, FAINT_JOIN_PX), np.uint8)) if joined else soft
    count, labels, stats, _ = cv2.connectedComponentsWithStats(pieces, connectivity=8)
    if count < 2:
        return CellState.UNKNOWN, 0.0
    if joined:  # the object's own pixels, not the joining margin; its box as joined
        labels = labels * soft
        stats[:, cv2.CC_STAT_AREA] = np.bincount(labels.ravel(), minlength=count)
    area = stats[1:, cv2.CC_STAT_AREA]
    biggest = 1 + int(np.argmax(area))
    touches = stats[biggest, 0] == 0 or stats[biggest, 1] == 0
    touches |= stats[biggest, 0] + stats[biggest, 2] >= x1 - x0
    touches |= stats[biggest, 1] + stats[biggest, 3] >= y1 - y0
    if touches:
        return CellState.UNKNOWN, 0.0  # runs on beyond the object's box
    if area.max() >= DRONE_ONE_PIECE_SOFT * area.sum():
        ys, xs = np.nonzero(labels == biggest)
    else:  # a light battery over the middle parts the frame into two halves facing each other
        halves = 1 + np.argsort(area)[-2:]
        a, b = area[halves - 1]
        if len(area) < 2 or min(a, b) < 0.6 * max(a, b) or a + b < DRONE_ONE_PIECE_SOFT * area.sum():
            return CellState.UNKNOWN, 0.0
        ys, xs = np.nonzero((labels == halves[0]) | (labels == halves[1]))
    shape = marks.measure(xs, ys, view.cell_px)
    if not marks.is_drone(shape):
        return CellState.UNKNOWN, 0.0
    if view.top.ndim == 3 and np.count_nonzero(colourful(view.top[y0:y1, x0:x1])) > 0.1 * soft.size:
        return CellState.UNKNOWN, 0.0
    return CellState.DRONE, 0.6


def faint_drone_looks(view: FrameView, box: tuple[int, int, int, int], cell: int) -> tuple[CellState, float]:
    """`faint_drone` at each of SOFT_LOOKS (the lighter its parts, the softer the look it needs),
    in one piece, then in joined pieces (a light battery parts the frame)."""
    for joined in (False, True):
        for soft in SOFT_LOOKS:
            state, conf = faint_drone(view, box, cell, soft, joined=joined)
            if state is not CellState.UNKNOWN:
                return state, conf
    return CellState.UNKNOWN, 0.0


def faint_drone_in_cell(view: FrameView, cell: int) -> tuple[CellState, float]:
    """A faint object in a cell that shows no ink of it, or too little to judge (a drone of light
    battery and propellers over dark mounts, its thin arms blurred): a drone when its softer looks
    over the whole cell, FAINT_DRONE_INSET in from its lines, show one; else unknown."""
    return faint_drone_looks(view, view.geometry.cell_box(cell, FAINT_DRONE_INSET), cell)


def faint_object(view: FrameView, cell: int) -> bool:
    """Something darker than SOFT_INK of the local white, compact and well inside the cell (a
    light gradient, a lamp's highlight around it or a card's shadow runs on to the cell's
    sides)."""
    x0, y0, x1, y1 = view.geometry.cell_box(cell, FAINT_INSET)
    if float(view.norm[y0:y1, x0:x1].min()) >= FAINT_CORE:
        return False  # nothing there as dark as such an object's core
    norm = view.norm[y0:y1, x0:x1]
    soft = _soft_off_lines(view, (x0, y0, x1, y1), SOFT_INK)
    if not np.logical_and(soft, norm < FAINT_CORE).any():
        return False  # no core that dark away from the lines: no piece below can have one
    near = cv2.dilate(soft, np.ones((FAINT_JOIN_PX, FAINT_JOIN_PX), np.uint8))  # pieces: one
    _, labels, stats, _ = cv2.connectedComponentsWithStats(near, connectivity=8)
    x, y, w, h = (stats[:, i] for i in range(4))
    half = FAINT_JOIN_PX // 2
    inside = (x > half) & (y > half) & (x + w < soft.shape[1] - half) & (y + h < soft.shape[0] - half)
    inside[0] = False
    for k in np.flatnonzero(inside):
        piece = (labels == k) & (soft > 0)
        # more than a speck, with a core clearly darker than a soft shadow's
        if np.count_nonzero(piece) >= FAINT_OBJECT and float(norm[piece].min()) < FAINT_CORE:
            return True
    # reaching the sides, yet much of it as dark as a core: no gradient, highlight or shadow, but
    # a mark too light for ink (a disc of brown ink under a lamp) over most of the cell
    dark = np.count_nonzero(np.logical_and(soft, norm < FAINT_CORE))
    return dark >= FAINT_AREA * view.cell_px * view.cell_px


def _soft_off_lines(view: FrameView, box: tuple[int, int, int, int], soft_ink: float) -> np.ndarray:
    """In box (x0, y0, x1, y1), the pixels darker than `soft_ink` of the local white and more
    than 2 pixels from every grid-line pixel (0/1 bytes)."""
    x0, y0, x1, y1 = box
    near_lines = cv2.dilate(view.lines[y0 - 2 : y1 + 2, x0 - 2 : x1 + 2], np.ones((5, 5), np.uint8))
    return ((view.norm[y0:y1, x0:x1] < soft_ink) & (near_lines[2:-2, 2:-2] == 0)).astype(np.uint8)
