"""The seed paper's board reader, kept as a selectable baseline (`read-board --baseline`).

Grey, one global threshold, erosion with a 5 x 5 kernel, an axis-aligned crop of the grid split
into nine equal cell images, external contours per cell filled black, then the density of black
pixels per cell separates O cards (high), drones (lower) and empty cells. No perspective removal,
no illumination correction, no notion of a hand: what it reads is what it says.
"""

from __future__ import annotations

import cv2
import numpy as np

from swarmplay_rt.ports import BoardReading, CellState
from swarmplay_rt.vision.calibration import CameraCalibration
from swarmplay_rt.vision.canonical import MARGIN_PX
from swarmplay_rt.vision.reader import BoardReader, as_bgr_or_grey, unreadable

THRESHOLD = 100  # grey level: darker is "black"
HUMAN_DENSITY = 0.18  # midway between a drone (about 0.08) and an O card (about 0.28) on clean images
DRONE_DENSITY = 0.03
CELL_INSET = 0.1  # share of a cell's width/height dropped at each edge (the grid lines)


class BaselineReader:
    """Same `read(image) -> BoardReading` as BoardReader; never reports unknown or a hand.

    top_down=True runs the same pipeline on the reader's perspective-free top-down image instead
    of an axis-aligned crop (a benchmark variant that separates what the warp alone brings).
    """

    def __init__(self, calibration: CameraCalibration, *, top_down: bool = False) -> None:
        self.calibration = calibration
        self._kernel = np.ones((5, 5), np.uint8)
        self._warp = BoardReader(calibration) if top_down else None

    def densities(self, image: np.ndarray) -> np.ndarray | None:
        frame, _ = as_bgr_or_grey(image)
        if frame is None:
            return None
        if self._warp is not None:
            return self._densities_of(
                self._warp.canonical(frame)[MARGIN_PX:-MARGIN_PX, MARGIN_PX:-MARGIN_PX], None
            )
        grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
        return self._densities_of(grey, self.calibration)

    def _densities_of(self, grey: np.ndarray, cal: CameraCalibration | None) -> np.ndarray | None:
        """Densities of the paper's pipeline on `grey`: the grid's bounding box if `cal`, else all of it."""
        _, binary = cv2.threshold(grey, THRESHOLD, 255, cv2.THRESH_BINARY)
        binary = cv2.erode(binary, self._kernel)  # the board is white: eroding it grows the dark marks
        if cal is None:
            board = 255 - binary  # ink = 255
        else:
            if (grey.shape[1], grey.shape[0]) != tuple(cal.image_size):
                cal = cal.scaled_to((grey.shape[1], grey.shape[0]))
            corners = np.array(cal.corners_px)
            x0, y0 = np.clip(np.floor(corners.min(axis=0)).astype(int), 0, None)
            x1, y1 = np.ceil(corners.max(axis=0)).astype(int)
            board = 255 - binary[y0:y1, x0:x1]
        h, w = board.shape
        if h < 9 or w < 9:
            return None
        out = np.zeros(9)
        for cell in range(9):
            r, c = divmod(cell, 3)
            cy0, cy1 = round((r + CELL_INSET) * h / 3), round((r + 1 - CELL_INSET) * h / 3)
            cx0, cx1 = round((c + CELL_INSET) * w / 3), round((c + 1 - CELL_INSET) * w / 3)
            crop = np.ascontiguousarray(board[cy0:cy1, cx0:cx1])
            contours, _ = cv2.findContours(crop, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            filled = np.zeros_like(crop)
            cv2.drawContours(filled, contours, -1, 255, cv2.FILLED)
            out[cell] = float(np.count_nonzero(filled)) / max(filled.size, 1)
        return out

    def read(self, image: np.ndarray) -> BoardReading:
        try:
            density = self.densities(image)
        except Exception as exc:  # same promise as the main reader: never raise on a frame
            return unreadable(f"the frame could not be read ({type(exc).__name__})")
        if density is None:
            return unreadable("not an image, or the grid corners lie outside it")
        cells: list[CellState] = []
        confidence: list[float] = []
        for d in density:
            if d >= HUMAN_DENSITY:
                cells.append(CellState.HUMAN)
                confidence.append(min(1.0, (d - HUMAN_DENSITY) / HUMAN_DENSITY + 0.5))
            elif d >= DRONE_DENSITY:
                cells.append(CellState.DRONE)
                confidence.append(0.5)
            else:
                cells.append(CellState.EMPTY)
                confidence.append(min(1.0, 1.0 - d / DRONE_DENSITY + 0.5))
        return BoardReading(tuple(cells), tuple(confidence), False)
