"""The board reader: one camera image in, a reading of the nine cells out (pure, never raises).

Everything is measured relative to the cell, so no card size, mark size, line width or drone
look is assumed:
1. warp: one `cv2.remap` through the calibration (lens and homography) to a top-down image of
   the grid, 60 pixels per cell, with half a cell of margin around it;
2. illumination: divide by the local white (a max filter wider than a cell, blurred), so light
   gradients and soft shadows leave the board at about 1.0 and any dark ink near 0.1-0.3, on any
   light card (white, grey, kraft);
3. grid lines: ink in a band around each line that runs on along the line for half a cell is line,
   and is taken out (a mark that overlaps a line keeps the rest of its outline);
4. hands: an arm crossing the grid's outer edge (`hands`): its cells are unknown and the flag set;
5. cells: the ink blobs whose centres lie in a cell are that cell's content, judged by
   `marks`: one round mark is an O, a compact object with arms a drone, no ink is empty,
   anything else unknown, after a second look for an O partly hidden (most of its outline on
   one circle, what hides it neither skin nor an arm) and for a drone whose ink falls apart
   (on softer ink); a cell with ink of a blob centred elsewhere is never empty;
6. the board as last confirmed: at calibration (`confirm`) and whenever a cell has read the
   same for `confirm_frames` frames with no hand over the board, the cell's look is kept; a cell
   that looks the same as then, where no O or drone is clearly seen now, keeps its confirmed
   state (a piece the shape test cannot name, a drone of light parts that shows little ink).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from swarmplay_rt.ports import BoardReading, CellState
from swarmplay_rt.vision import hands, held_card, line_ends, marks, neighbour_card, neighbour_ring
from swarmplay_rt.vision.arrays import any_of, labels_on_ring, percentile
from swarmplay_rt.vision.calibration import CameraCalibration
from swarmplay_rt.vision.canonical import (
    MARGIN_PX,
    canonical_geometry,
    canonical_maps,
)
from swarmplay_rt.vision.cell_looks import cell_looks
from swarmplay_rt.vision.cell_tints import CellTints
from swarmplay_rt.vision.colour import colourful
from swarmplay_rt.vision.faint_cores import faint_cores
from swarmplay_rt.vision.faint_drones import (
    FAINT_CORE,
    FAINT_INSET,
    SOFT_INK,
    FrameView,
    faint_drone_in_cell,
    faint_drone_looks,
    faint_object,
)
from swarmplay_rt.vision.grid_lines import GridLines
from swarmplay_rt.vision.illumination import local_whites
from swarmplay_rt.vision.ring_points import hidden_ring_points

INK = 0.5  # ink: darker than half the local white
MIN_BOARD_GREY = 30.0
MIN_SEGMENTS = 3  # of the 24 cell-edge segments, showing their line where the calibration says
THUMB = 12  # a cell's look, kept as THUMB x THUMB of the normalised image
SAME_MEAN = 0.035  # mean absolute change of a cell's look still counted as unchanged
SAME_MAX = 0.22
_DARK_KERNEL = np.ones((3, 3), np.uint8)
STRAY_INSET = 0.15  # of a cell in from its lines: ink there belongs to the cell, not a line
TINTED_EMPTY = 0.5  # of a cell's inside in skin or clothes colours: not an empty cell
HIDDEN_SATURATION = 35  # of 255, over a hidden ring: white and grey cards below, the palest skin above


def unreadable(problem: str) -> BoardReading:
    return BoardReading.unreadable(problem)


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


@dataclass
class _CellMemory:
    """A cell's look and state when last confirmed, and the streak towards the next confirmation."""

    look: np.ndarray | None = None
    state: CellState | None = None
    candidate: CellState | None = None
    streak: int = 0
    pending: tuple[_Lazy, int] | None = None  # the confirming frame's looks (of its image, not the reader)

    def confirmed_look(self) -> np.ndarray | None:
        """The look when last confirmed (made only when compared: a cell is confirmed again each frame)."""
        if self.pending is not None:
            looks, cell = self.pending
            self.look, self.pending = looks()[cell], None
        return self.look


class BoardReader:
    """Reads boards seen through one calibration. Frames of another size are read through the
    calibration scaled to that size (same field of view).

    confirm_frames: frames a cell must read the same, no hand over the board, before its look is
    kept as confirmed (0: only `confirm` sets it).
    """

    def __init__(self, calibration: CameraCalibration, *, confirm_frames: int = 3) -> None:
        self.calibration = calibration
        self.geometry = canonical_geometry(calibration)
        self.confirm_frames = int(confirm_frames)
        self._maps: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._memory = [_CellMemory() for _ in range(9)]
        self._edges = hands.EdgeWatch()  # frame to frame: an arm moves, a card over the edge does not
        geo = self.geometry
        self._cell_px = math.sqrt(geo.cell_w * geo.cell_h)
        self._grid_lines = GridLines(geo)
        self._bands = self._grid_lines.bands  # whole rows and whole columns: band rows, band columns
        self._look_boxes = [geo.cell_box(cell, 0.1) for cell in range(9)]
        self._faint_boxes = [geo.cell_box(cell, FAINT_INSET) for cell in range(9)]
        self._arm_boxes = [geo.cell_box(cell, 0.15) for cell in range(9)]
        self._tint_samples = CellTints([geo.cell_box(cell, STRAY_INSET) for cell in range(9)])
        self._band_cum = tuple(np.concatenate([[0], np.cumsum(self._bands.all(axis=k))]) for k in (1, 0))

    # -- warp -------------------------------------------------------------------------------

    def _maps_for(self, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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

    def _warp(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(top-down frame as given, its grey version, where it lies in the image)."""
        m1, m2, valid = self._maps_for((frame.shape[1], frame.shape[0]))
        top = cv2.remap(frame, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return top, (cv2.cvtColor(top, cv2.COLOR_BGR2GRAY) if top.ndim == 3 else top), valid

    def canonical(self, image: np.ndarray) -> np.ndarray:
        """The grey top-down image of the grid (uint8), for inspection and tools."""
        frame, problem = as_bgr_or_grey(image)
        if frame is None:
            raise ValueError(problem)
        return self._warp(frame)[1]

    def top_down_normalised(self, image: np.ndarray) -> np.ndarray:
        """The top-down grey image divided by the local white (float32, board ~1, ink ~0.1)."""
        return self._normalise(self.canonical(image))

    def _normalise(self, grey: np.ndarray) -> np.ndarray:
        return grey.astype(np.float32) / self._whites(grey)[1]

    def _whites(self, grey: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return local_whites(grey, self.geometry.cell_w)

    # -- the board as last confirmed -------------------------------------------------------------

    def _looks(self, norm: np.ndarray) -> list[np.ndarray]:
        """Per cell, its look: (2, THUMB, THUMB), the normalised image averaged, and its darkest
        3 x 3 pixels averaged (a small faint thing, a drone of light parts, averages away in the
        first and not in the second)."""
        return cell_looks(norm, self._look_boxes, THUMB, _DARK_KERNEL)

    def confirm(self, image: np.ndarray, cells: Sequence[CellState | str] = (CellState.EMPTY,) * 9) -> None:
        """Keep `image` as the board in the given state (the empty board at calibration)."""
        frame, problem = as_bgr_or_grey(image)
        if frame is None:
            raise ValueError(problem)
        looks = self._looks(self._normalise(self._warp(frame)[1]))
        for memory, look, state in zip(self._memory, looks, cells, strict=True):
            memory.look, memory.state, memory.pending = look, CellState(state), None
            memory.candidate, memory.streak = None, 0

    def forget(self) -> None:
        """Drop every confirmed look (a new game on a cleared board, or the camera moved)."""
        self._memory = [_CellMemory() for _ in range(9)]
        self._edges.forget()

    # -- reading ------------------------------------------------------------------------------

    def read(self, image: np.ndarray) -> BoardReading:
        try:
            return self._read(image)
        except Exception as exc:  # a garbage frame must never stop the match
            return unreadable(f"the frame could not be read ({type(exc).__name__}: {exc})")

    def _read(self, image: np.ndarray) -> BoardReading:
        frame, problem = as_bgr_or_grey(image)
        if frame is None:
            return unreadable(problem or "not an image")
        top, grey, valid = self._warp(frame)
        geo = self.geometry
        inner = grey[MARGIN_PX : geo.height - MARGIN_PX, MARGIN_PX : geo.width - MARGIN_PX]
        level = percentile(inner[::4, ::4], 90)
        if level < MIN_BOARD_GREY:
            return unreadable("the image is too dark to see the board")
        envelope, white = self._whites(grey)
        norm = grey / white  # float32: the bytes taken as float32, as astype makes them
        foreign = _Lazy(lambda: self._foreign(top, grey / envelope, lines, valid))
        ink = ((norm < INK) & valid).astype(np.uint8)
        dark = ((grey < INK * envelope) & valid).astype(np.uint8)  # ink under the envelope: more
        lines = self._grid_lines.mask(dark)  # the lines and a dark arm as they were found before
        seen = int(self._grid_lines.segments(lines).sum())  # cards may hide most lines, a wrong view all
        if seen < MIN_SEGMENTS:  # thin light lines, blurred, may stay above INK: look again softer
            soft_lines = self._grid_lines.mask(((norm < SOFT_INK) & valid).astype(np.uint8))
            soft_seen = int(self._grid_lines.segments(soft_lines).sum())
            if soft_seen >= MIN_SEGMENTS:
                lines, seen = soft_lines, soft_seen
        crossing = self._edges.crossings(top, envelope, valid, geo)
        covered: set[int] = set()
        if crossing:
            covered = hands.covered_cells(foreign(), crossing, geo)
        if seen < MIN_SEGMENTS:
            # part of the grid in view under something large (a person leaning over), or none of it
            reading = unreadable(
                "the grid is hidden or not where the calibration says (someone over the board, the "
                "camera moved or covered, or the calibration is for another view)"
            )
            grid = (slice(MARGIN_PX, geo.height - MARGIN_PX), slice(MARGIN_PX, geo.width - MARGIN_PX))
            tinted = float(np.mean(colourful(top)[grid])) if top.ndim == 3 else 0.0  # skin, clothes
            return replace(reading, hand_over_board=tinted > 0.3)
        off_lines = ~cv2.dilate(lines, np.ones((3, 3), np.uint8))  # for the blobs and for an arm
        blobs = ink & off_lines
        _, labels, stats, centroids = cv2.connectedComponentsWithStats(
            blobs, connectivity=8, ltype=cv2.CV_16U
        )  # 16-bit labels: less than half the time of 32-bit ones, and enough for any view
        owner = self._owners(stats, centroids, labels, lines)
        self._bare_cells = sum(1 for blobs_of in owner if not blobs_of)  # likely empty: the skin test's
        self._owner, self._centroids, self._labels = owner, centroids, labels
        self._stat_rows = stats.tolist()
        # a dark arm from beyond the board, under the envelope (the board's white fills a wide sleeve)
        dark &= off_lines
        reaching = self._reaching_in(dark)
        if reaching:
            covered |= reaching
            crossing = crossing or [(-1, 0, 0)]
        looks = _Lazy(functools.partial(cell_looks, norm, self._look_boxes, THUMB, _DARK_KERNEL))
        cores = _Lazy(
            functools.partial(faint_cores, norm, lines, self._faint_boxes, FAINT_CORE)
        )  # or no faint object
        self._norm, self._lines, self._white = norm, lines, white
        self._outside = None
        self._tints = _Lazy(functools.partial(self._tint_samples.counts, top, colourful))
        self._top = top
        self._view = FrameView(norm, lines, top, geo, self._cell_px)
        self._foreign_now = foreign
        states: list[CellState] = []
        confidence: list[float] = []
        for cell in range(9):
            if cell in covered:
                states.append(CellState.UNKNOWN)
                confidence.append(0.0)
                continue
            state, conf = self._classify(labels, stats, owner[cell], top, cell)
            if state is CellState.EMPTY and self._stray_ink(blobs, cell):  # two marks run together
                state, conf = CellState.UNKNOWN, 0.0
            elif state is CellState.EMPTY and cores()[cell] and faint_object(self._view, cell):
                # too faint for ink (a drone of light parts, blurred): a drone if its softer look is one
                state, conf = faint_drone_in_cell(self._view, cell)
            memory = self._memory[cell]
            if (
                memory.state is not None
                and state is not CellState.HUMAN
                and state is not CellState.DRONE
                and state is not memory.state
                and (look := memory.confirmed_look()) is not None
                and _same(look, looks()[cell])
            ):
                # the cell looks as when it was confirmed and nothing clear is seen: still so
                # (a piece the shape test cannot name, a drone of light parts that shows little ink)
                state, conf = memory.state, 0.9
            if state is CellState.EMPTY and self._tinted_cell(top, cell):
                # an empty cell is white board; one mostly skin or clothes coloured is under someone
                # leaning over the board (divided by its own brightness, as even as the board was)
                state, conf = CellState.UNKNOWN, 0.0
                covered.add(cell)
                crossing = crossing or [(-1, 0, 0)]
            states.append(state)
            confidence.append(conf)
        if not covered:
            self._remember(looks, states)
        else:
            for memory in self._memory:
                memory.candidate, memory.streak = None, 0
        return BoardReading(tuple(states), tuple(confidence), bool(crossing))

    def visible_segments(self, norm: np.ndarray, ink: float = INK) -> np.ndarray:
        """(24,) bool: segments 0..11 horizontal (line k, column j at 3k+j), 12..23 vertical,
        each showing its line (darker than `ink` of the local white) over 60% of its length."""
        return self._grid_lines.segments(self._grid_lines.mask((norm < ink).astype(np.uint8)))

    def _foreign(self, top: np.ndarray, norm: np.ndarray, lines: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Not white board: coloured, dark or grey (lines left out), for following a hand inward."""
        out = (norm < 0.78) | (norm > 1.25)
        if top.ndim == 3:
            out |= colourful(top)
        out &= valid
        out &= ~cv2.dilate(lines, np.ones((5, 5), np.uint8)).astype(bool)
        return out

    def _reaching_in(self, dark: np.ndarray) -> set[int]:
        """0-based cells into which dark ink (uint8 0/1) reaches from the edge of the view: a dark
        arm or sleeve (the floor and the grid's frame stop at the grid's edge; a card's mark never
        gets that far)."""
        boxes = self._arm_boxes
        gx0, gy0 = boxes[0][:2]
        gx1, gy1 = boxes[8][2:]
        # a piece joined to the view's edge with pixels in the cells' insides crosses the ring of
        # their bounding box (a path from outside into a box steps onto its outermost pixels): no
        # ink on that ring, no such piece (most frames: the pieces are labelled only otherwise)
        inside = dark[gy0:gy1, gx0:gx1]
        if not (inside[0].any() or inside[-1].any() or inside[:, 0].any() or inside[:, -1].any()):
            return set()
        _, labels = cv2.connectedComponents(dark, connectivity=8, ltype=cv2.CV_16U)  # no stats: a third
        grid = labels[gy0:gy1, gx0:gx1]  # the cells' insides only: the floor is far from them
        wanted = (labels_on_ring(labels) & labels_on_ring(grid)) - {0}
        if not wanted:
            return set()
        reaching = any_of(grid, np.array(sorted(wanted)))
        cells: set[int] = set()
        for cell, (x0, y0, x1, y1) in enumerate(boxes):
            inside = reaching[y0 - gy0 : y1 - gy0, x0 - gx0 : x1 - gx0]
            if np.count_nonzero(inside) >= 0.02 * (x1 - x0) * (y1 - y0):
                cells.add(cell)
        return cells

    def _owners(
        self, stats: np.ndarray, centroids: np.ndarray, labels: np.ndarray, lines: np.ndarray
    ) -> list[list[int]]:
        """Per cell, the blobs (label numbers) whose centre lies in it; not the floor beyond the
        board (it reaches the image's margin, where no mark does) nor pieces of a line (blobs
        lying mostly in a line's band, cut off where a card covers the line)."""
        geo = self.geometry
        min_area = 0.1 * marks.MIN_INK_SHARE * geo.cell_w * geo.cell_h
        h, w = labels.shape
        x, y, bw, bh, area = (stats[:, i] for i in range(5))
        keep = (area >= min_area) & (x > 0) & (y > 0) & (x + bw < w) & (y + bh < h)
        keep[0] = False  # the background
        c = np.floor((centroids[:, 0] - geo.line_x(0)) / geo.cell_w)
        r = np.floor((centroids[:, 1] - geo.line_y(0)) / geo.cell_h)
        keep &= (c >= 0) & (c < 3) & (r >= 0) & (r < 3)
        owner: list[list[int]] = [[] for _ in range(9)]
        rows, cols = self._band_cum  # a blob whose box meets no line's band has no pixel in one
        clear = (rows[y + bh] == rows[y]) & (cols[x + bw] == cols[x])
        for label in np.flatnonzero(keep):
            if clear[label]:
                owner[int(r[label]) * 3 + int(c[label])].append(int(label))
                continue
            x0, y0 = int(x[label]), int(y[label])
            box = (slice(y0, y0 + int(bh[label])), slice(x0, x0 + int(bw[label])))
            if np.count_nonzero((labels[box] == label) & self._bands[box]) < 0.8 * area[label]:
                owner[int(r[label]) * 3 + int(c[label])].append(int(label))
        return owner

    def _classify(
        self, labels: np.ndarray, stats: np.ndarray, blobs: list[int], top: np.ndarray, cell: int
    ) -> tuple[CellState, float]:
        geo = self.geometry
        least = marks.MIN_INK_SHARE * geo.cell_w * geo.cell_h
        own = [self._stat_rows[b] for b in blobs]  # (x, y, w, h, area) as ints: a few blobs
        areas = [row[cv2.CC_STAT_AREA] for row in own]
        area = sum(areas)
        if area < least:
            return CellState.EMPTY, 1.0 - area / least
        x0, y0 = min(row[0] for row in own), min(row[1] for row in own)
        x1, y1 = max(row[0] + row[2] for row in own), max(row[1] + row[3] for row in own)
        crop = labels[y0:y1, x0:x1]
        if len(blobs) > 1:
            mine = np.zeros(len(stats), bool)
            mine[blobs] = True
            ys, xs = np.nonzero(mine[crop])
        else:
            ys, xs = np.nonzero(crop == blobs[0])
        shape = marks.measure(xs, ys, self._cell_px)
        if marks.is_o(shape, self.calibration.card):  # the learned card, when calibrated with one
            # Fingers on the card: still in the hand. A card confirmed here (three unheld frames)
            # was let go, and is an O whoever touches it now: its fingers test is not run again.
            if self._memory[cell].state is not CellState.HUMAN and self._held((xs + x0, ys + y0), shape):
                return CellState.UNKNOWN, 0.0
            return CellState.HUMAN, float(min(1.0, shape.round_directions / marks.SECTORS))
        largest = max(areas)
        if marks.is_drone(shape) and largest >= marks.DRONE_ONE_PIECE * area:
            # skin or a coloured card among the dark parts: fingers over a card, never a drone
            tinted = top.ndim == 3 and np.count_nonzero(colourful(top[y0:y1, x0:x1])) > 0.1 * crop.size
            return (CellState.UNKNOWN, 0.0) if tinted else (CellState.DRONE, 0.8)
        state, conf = self._partly_hidden_o(xs + x0, ys + y0, cell)
        if state is CellState.UNKNOWN and len(blobs) == 1:  # the short end of a line joined to it
            off = line_ends.off_line_bands(xs + x0, ys + y0, self._bands)
            if least <= off[0].size < xs.size:
                state, conf = self._partly_hidden_o(*off, cell)
        if state is CellState.UNKNOWN and shape.reach <= marks.DRONE_RADIUS[1]:
            state, conf = faint_drone_looks(self._view, (x0, y0, x1, y1), cell)
        return state, conf

    def _held(self, points: tuple[np.ndarray, np.ndarray], shape: marks.MarkShape) -> bool:
        """Fingers on an O card (`held_card`): something neither ink nor card inside its mark."""
        xs, ys = points
        centre = (float(xs.mean()), float(ys.mean()))
        radius = shape.radius * self._cell_px
        colours = held_card.mark_colours(self._top, self._white, self._norm, centre, radius, ink=INK)
        return held_card.foreign_share(colours) > held_card.FOREIGN_SHARE

    def _tinted_cell(self, top: np.ndarray, cell: int) -> bool:
        """Most of the cell's inside skin or clothes coloured (a neighbour's kraft card: a side);
        with three or more cells bare of ink, all nine tested at once on the first asked about."""
        if top.ndim != 3:
            return False
        tints = self._tints()[cell] if self._bare_cells >= 3 else self._tint_samples.one(top, cell, colourful)
        return tints[0] > TINTED_EMPTY * tints[1]

    def _stray_ink(self, blobs: np.ndarray, cell: int) -> bool:
        """Ink well inside the cell that no blob of its own, nor a neighbour's O (`neighbour_ring`), is."""
        x0, y0, x1, y1 = self.geometry.cell_box(cell, STRAY_INSET)
        stray = np.count_nonzero(blobs[y0:y1, x0:x1]) >= marks.MIN_INK_SHARE * self._cell_px**2
        view = (self._labels, self._stat_rows, self._owner, self._cell_px, self.calibration.card)
        return stray and not neighbour_ring.only_neighbours_o(view, self._held, blobs, (x0, y0, x1, y1), cell)

    def _partly_hidden_o(self, xs: np.ndarray, ys: np.ndarray, cell: int) -> tuple[CellState, float]:
        """An O card partly under a neighbour's card, or its ring cut where a line runs: most of
        its outline on one circle centred in this cell, nothing beyond it."""
        circle = marks.partial_circle(xs, ys, self._cell_px)
        if not marks.is_partial_o(circle):
            return CellState.UNKNOWN, 0.0
        if not marks.card_sized(circle.radius, self.calibration.card):
            return CellState.UNKNOWN, 0.0  # not the size of this board's learned card
        x0, y0, x1, y1 = self.geometry.cell_box(cell)
        cx, cy = circle.centre
        if not (x0 <= cx < x1 and y0 <= cy < y1):
            return CellState.UNKNOWN, 0.0
        if self._from_outside(circle) and not (
            self._top.ndim == 3 and self._neighbours_card(self._cover_points(circle), circle, cell)
        ):  # what hides it comes from beyond the board (an arm), not a card on it (over the floor)
            return CellState.UNKNOWN, 0.0
        colours = held_card.mark_colours(
            self._top,
            self._white,
            self._norm,
            circle.centre,
            circle.radius * self._cell_px,
            ink=INK,
            hidden=circle.hidden,
        )
        if self._top.ndim == 3 and self._tinted_where_hidden(circle, colours, cell):
            return CellState.UNKNOWN, 0.0  # skin (or a kraft card) over it: maybe fingers
        if held_card.foreign_share(colours) > held_card.FOREIGN_SHARE:
            return CellState.UNKNOWN, 0.0  # fingers on the card where it is seen: still in the hand
        return CellState.HUMAN, 0.6

    def _tinted_where_hidden(
        self, circle: marks.PartialCircle, colours: held_card.MarkColours | None, cell: int
    ) -> bool:
        """Whether the ring's hidden part is covered by something coloured (skin: fingers
        holding the card), and not a neighbour's card (a kraft one is as coloured as skin)."""
        ys, xs = self._cover_points(circle)
        if ys.size == 0:
            return False
        pixels = self._top[ys, xs].reshape(-1, 1, 3)
        hsv = cv2.cvtColor(pixels, cv2.COLOR_BGR2HSV)
        coloured = (hsv[..., 1] > HIDDEN_SATURATION) & (hsv[..., 2] > 60)
        if colours is not None:  # the mark's own ink blurred into its card is no cover
            under_white = pixels[:, 0, :].astype(np.float32) / self._white[ys, xs][:, None]
            coloured &= ~colours.ink_blend(under_white)[:, None]
        if np.count_nonzero(coloured) < max(2, 0.2 * ys.size):
            return False
        tinted = coloured[:, 0]
        return not self._neighbours_card((ys[tinted], xs[tinted]), circle, cell)

    def _cover_points(self, circle: marks.PartialCircle) -> tuple[np.ndarray, np.ndarray]:
        """(ys, xs) on the ring's hidden part where something light covers it (not its own ink)."""
        r = circle.radius * self._cell_px
        cx, cy = circle.centre
        h, w = self._top.shape[:2]
        points = []
        for sector in circle.hidden:
            a = marks.sector_angle(sector)
            for share in (0.9, 0.97):  # on the ring, however thin (8% of the mark or more)
                x, y = round(cx + share * r * math.cos(a)), round(cy + share * r * math.sin(a))
                if 0 <= x < w and 0 <= y < h:
                    points.append((y, x))
        if not points:
            return np.zeros(0, np.intp), np.zeros(0, np.intp)
        ys, xs = np.array(points).T
        light = self._norm[ys, xs] >= INK  # what covers it, not the mark's own (coloured) ink
        return ys[light], xs[light]

    def _neighbours_card(
        self, points: tuple[np.ndarray, np.ndarray], circle: marks.PartialCircle, cell: int
    ) -> bool:
        """Whether the coloured cover at `points` is a neighbour's card (`neighbour_card`)."""
        h, w = self._norm.shape
        cx, cy = circle.centre
        half = (circle.radius + neighbour_card.WINDOW_CELLS) * self._cell_px
        window = (
            max(0, int(cx - half)),
            max(0, int(cy - half)),
            min(w, int(cx + half)),
            min(h, int(cy + half)),
        )
        elsewhere = [
            (float(self._centroids[b][0]), float(self._centroids[b][1]))
            for other, blobs in enumerate(self._owner)
            if other != cell
            for b in blobs
        ]
        return neighbour_card.is_card(
            self._top,
            self._white,
            points,
            window=window,
            marks_elsewhere=elsewhere,
            cell_area_px=self._cell_px**2,
        )

    def _from_outside(self, circle: marks.PartialCircle) -> bool:
        """Whether anything not white board over the ring's hidden part is joined to the edge of
        the view (an arm or a sleeve over it; a card on the board never gets that far, though one
        hanging over the board's edge onto the floor does, its ring cut only by the grid's line)."""
        if self._outside is None:
            count, labels = cv2.connectedComponents(self._foreign_now().astype(np.uint8), connectivity=8)
            edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
            joined = np.zeros(count, bool)  # per piece: joined to the edge of the view
            joined[edge[edge > 0]] = True
            self._outside = (labels, joined)
        labels, joined = self._outside
        if not joined.any() or not circle.hidden:
            return False
        ys, xs = hidden_ring_points(circle, self._cell_px, self._norm, INK)
        return bool(ys.size and joined[labels[ys, xs]].any())

    def _remember(self, looks: _Lazy, states: Iterable[CellState]) -> None:
        if self.confirm_frames <= 0:
            return
        for cell, (memory, state) in enumerate(zip(self._memory, states, strict=True)):
            if state is CellState.UNKNOWN:
                memory.candidate, memory.streak = None, 0
                continue
            if state is memory.candidate:
                memory.streak += 1
            else:
                memory.candidate, memory.streak = state, 1
            if memory.streak >= self.confirm_frames:
                memory.look, memory.state, memory.pending = None, state, (looks, cell)


class _Lazy:
    """A value computed on first call, then kept."""

    def __init__(self, make) -> None:
        self._make, self._value = make, None

    def __call__(self):
        if self._value is None:
            self._value, self._make = self._make(), None  # and what it was made from let go
        return self._value


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    diff = np.abs(a - b)
    return float(diff.mean()) <= SAME_MEAN and float(diff.max()) <= SAME_MAX


def with_problem(reading: BoardReading, problem: str) -> BoardReading:
    return replace(reading, problem=problem)


def empty_board_photo(camera_file: Path) -> Path:
    """Where calibrate-camera keeps the photo of the empty board beside the camera file."""
    return camera_file.with_suffix(".empty.png")


def reader_for(calibration: CameraCalibration, camera_file: Path | None = None) -> BoardReader:
    """A reader that starts from the empty board as confirmed, when calibrate-camera kept its photo."""
    reader = BoardReader(calibration)
    photo = empty_board_photo(camera_file) if camera_file is not None else None
    if photo is not None and photo.is_file():
        image = cv2.imdecode(np.fromfile(str(photo), dtype=np.uint8), cv2.IMREAD_COLOR)
        if image is not None:
            reader.confirm(image)
    return reader
