"""Learn the board's O card from a photo with one card on the otherwise empty board
(`calibrate-camera --card PHOTO`): the mark's size relative to the cell, ring or disc, and how dark
its ink is. The reader then knows this board's card (`marks.is_o(shape, card)`).

The card photo is compared with the empty board's photo through the same calibration: ink that
is in the card photo and not in the empty one is the card's mark (the grid's lines cancel out;
inside the mark's outline, where both show ink, the line is hidden by the card and the ink is
the mark's). That ink, gathered into objects (pieces closer than a quarter of a cell are one: a
ring cut by the line under it is one mark), must be exactly one round mark; anything else is
refused with the reason, so a wrong card never reaches the camera file.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.vision import marks
from swarmplay_rt.vision.calibration import CARD_MARK_CELL, CameraCalibration, CardMark
from swarmplay_rt.vision.reader import INK, BoardReader

JOIN_CELLS = 0.25  # of a cell: ink pieces closer than this are one object (a ring cut by a line)
DISC_HOLE = 0.25  # a mark whose ink comes closer to its centre than this share of R is a disc


def learn_card(empty: np.ndarray, card_photo: np.ndarray, calibration: CameraCalibration) -> CardMark:
    """The O card seen in `card_photo` (one card on the board of `empty`, the same camera);
    InputError saying what was seen instead when there is not exactly one round mark."""
    if card_photo.shape[:2] != empty.shape[:2]:
        raise InputError(
            f"the card photo is {card_photo.shape[1]}x{card_photo.shape[0]}, the empty board's "
            f"{empty.shape[1]}x{empty.shape[0]}: take both with the mounted camera"
        )
    reader = BoardReader(calibration)
    geo = reader.geometry
    before = reader.top_down_normalised(empty)
    after = reader.top_down_normalised(card_photo)
    old_ink = cv2.dilate((before < INK).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    new_ink = (after < INK) & ~old_ink
    cell_area = geo.cell_w * geo.cell_h
    join = max(1, round(JOIN_CELLS * geo.cell_w))
    grown = cv2.dilate(new_ink.astype(np.uint8), np.ones((join, join), np.uint8))
    count, labels, _, centroids = cv2.connectedComponentsWithStats(grown, connectivity=8)
    objects = []
    for label in range(1, count):
        ink = new_ink & (labels == label)
        area = int(np.count_nonzero(ink))
        cx, cy = centroids[label]
        inside = geo.line_x(0) <= cx <= geo.line_x(3) and geo.line_y(0) <= cy <= geo.line_y(3)
        if area >= marks.MIN_INK_SHARE * cell_area and inside:
            cell = int((cy - geo.line_y(0)) // geo.cell_h) * 3 + int((cx - geo.line_x(0)) // geo.cell_w) + 1
            objects.append((area, cell, ink))
    if not objects:
        raise InputError(
            "no O card found in the card photo (nothing there that is not on the empty board); "
            "put one O card on the board and photograph it with the mounted camera"
        )
    if len(objects) > 1:
        cells = ", ".join(str(cell) for _, cell, _ in sorted(objects, key=lambda o: o[1]))
        raise InputError(
            f"{len(objects)} things found on the board (on cells {cells}); put exactly one O card in "
            "the middle of a cell of the otherwise empty board"
        )
    _, cell, ink = objects[0]
    # where the mark lies over a grid line both photos show ink: inside the mark's outline it is
    # the mark's (the card hides the line under it)
    hull = cv2.convexHull(np.column_stack(np.nonzero(ink)[::-1]).astype(np.int32))
    outline = np.zeros(ink.shape, np.uint8)
    cv2.fillConvexPoly(outline, hull, 1)
    ink = ink | ((after < INK) & old_ink & outline.astype(bool))
    ys, xs = np.nonzero(ink)
    cell_px = math.sqrt(cell_area)
    shape = marks.measure(xs, ys, cell_px)
    if not marks.is_round(shape):
        raise InputError(
            f"what lies on cell {cell} is not a round mark ({shape.round_directions} of "
            f"{marks.SECTORS} directions at one radius); photograph one O card, flat, unhidden and "
            "in the middle of a cell"
        )
    mark_cell = 2.0 * shape.radius
    if not CARD_MARK_CELL[0] <= mark_cell <= CARD_MARK_CELL[1]:
        raise InputError(
            f"the mark on cell {cell} is {mark_cell:.2f} of a cell across, outside "
            f"{CARD_MARK_CELL[0]}..{CARD_MARK_CELL[1]}; is this the board's O card?"
        )
    centre = np.array([xs.mean(), ys.mean()])
    r = np.hypot(xs - centre[0], ys - centre[1]) / cell_px
    hole = float(np.percentile(r, 3)) / shape.radius
    ring = 0.0 if hole < DISC_HOLE else float(np.clip((1.0 - hole) / 2.0, 0.0, 0.5))
    return CardMark(
        mark_cell=round(mark_cell, 4), ring=round(ring, 4), ink=round(float(np.median(after[ink])), 4)
    )
