"""A hand or an arm over the board: something that comes in over the grid's edge from outside.

A person's arm always reaches in from beyond the board, so it crosses the grid's outer edge and
goes on outward; a card, even one pushed over an outer line, ends a short way out. Along each
outer edge four bands are read: inside the grid (7-17% of a cell in), just outside (12-22% out),
further out (32-45% out) and furthest (50-60% out, where a card pushed over the edge has ended;
an arm slanting in crosses it up to 0.3 of a cell further along). In each band the colour along
the edge is compared with the band's own running median over 1.3 cells (the board margin or the
floor beyond it, whichever is there, changes slowly along an edge; an arm is at most a third of a
cell wide), in each colour channel and in hue (red less blue: skin over a board shaded to
skin's own brightness differs only there). Where all four bands differ at the same place over
15% of a cell or more, an arm crosses the edge.
The cells it covers: every cell reached by the non-board region connected to the crossing (cards
and drones it touches included: under a hand nothing is read).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from swarmplay_rt.vision.arrays import any_of, mean

BIN_PX = 4
BANDS = (
    (-0.17, -0.07),
    (0.12, 0.22),
    (0.32, 0.45),
    (0.5, 0.6),
)  # cells outward from the edge (negative: inside)
DEVIATION = 0.16  # of the board's grey level, in any colour channel, inside the grid
OUTER_DEVIATION = 0.1  # outside: an arm over a floor of nearly its own shade
FAINT_DEVIATION = 0.05  # just outside: a sleeve over the board's edge, as the mix of board and floor
MIN_RUN = 0.15  # of a cell along the edge
END_TRIM = 0.08  # of a cell at each end of an edge
END_BINS = 2  # at each end of an edge, where a missed band is not looked for
SLANT_ALONG = 0.3  # of a cell: how far along the edge a slanting arm moves across the outer bands
WINDOW_CELLS = 1.3  # running median window along the edge
# Frames in a row a crossing keeps every colour before it counts as lying there: 40 is 10 s at the
# match's 4 frames a second. An arm resting still on the board's edge must not become "no hand" soon
# (the hand interlock holds take-offs on that flag), so a card over the edge stalls the game for
# those 10 s rather than a drone ever flying under a still arm.
STILL_FRAMES = 40
STILL_CHANGE = 0.04  # of the local white, in any channel of any band: more is motion (noise is ~1%)
STILL_MARGIN_BINS = 2  # motion beside a crossing counts for it (an arm's side, its shadow)


def _profile(top: np.ndarray, white: np.ndarray, valid: np.ndarray, where: tuple[slice, slice], across: bool):
    """Mean colour under the local white (x 255) per bin along an edge band (bins, channels), and
    whether the band is in the image there. Under the local white a soft shadow over board and
    floor divides out. `across`: the band of a left or right edge, whose width runs across the
    image's rows."""
    return _band_means(top, white, where, across), _band_good(valid, where, across)


def _band_means(top: np.ndarray, white: np.ndarray, where: tuple[slice, slice], across: bool) -> np.ndarray:
    """`_profile`'s colours. The products and sums are numpy's as in `region.mean(axis)`, in the
    same order, but each over long rows (a colour band across is summed transposed: a fraction of
    the time)."""
    region, white_part = top[where], white[where]
    axis = 1 if across else 0
    if across and region.ndim == 3:
        region, white_part, axis = cv2.transpose(region), cv2.transpose(white_part), 0
    values = region.astype(np.float32)
    scale = 255.0 / white_part
    values *= scale[..., None] if values.ndim == 3 else scale  # each pixel's channels by its white
    prof = mean(values, axis)
    prof = prof.reshape(prof.shape[0], -1)
    n = len(prof) // BIN_PX
    return mean(prof[: n * BIN_PX].reshape(n, BIN_PX, prof.shape[1]), 1)


def _band_good(valid: np.ndarray, where: tuple[slice, slice], across: bool) -> np.ndarray:
    """`_profile`'s bins where the band lies in the image."""
    good = np.logical_and.reduce(valid[where], axis=1 if across else 0)
    n = len(good) // BIN_PX
    return np.logical_and.reduce(good[: n * BIN_PX].reshape(n, BIN_PX), axis=1)


_GOOD: dict[int, tuple[np.ndarray, object, list[list[np.ndarray]]]] = {}


def _goods(valid: np.ndarray, geo) -> list[list[np.ndarray]]:
    """Per edge, per band: `_band_good`, made once per remap (the same `valid` frame after frame)."""
    key = id(valid)
    cached = _GOOD.get(key)
    if cached is not None and cached[0] is valid and cached[1] == geo:
        return cached[2]
    goods = [
        [_band_good(valid, where, edge >= 2) for where in regions] for edge, _, regions in _edge_bands(geo)
    ]
    if len(_GOOD) >= 8:  # a few views at a time: keep it bounded
        _GOOD.clear()
    _GOOD[key] = (valid, geo, goods)  # holds `valid`: its id stays its own while cached
    return goods


def _deviates(prof: np.ndarray, good: np.ndarray, window: int, threshold: float) -> np.ndarray:
    """Bins that differ from the running median along the edge (windows kept inside the edge,
    so an arm at an edge's end is compared with the board beside it, not with itself)."""
    return (_deviation(prof, window) > threshold) & good


def _deviation(prof: np.ndarray, window: int) -> np.ndarray:
    """Per bin, the largest difference of a channel (or the hue) from its running median."""
    n = len(prof)
    window = max(3, min(window, n))
    along = np.ascontiguousarray(prof.T)  # (channels, bins): each channel's windows along a row
    if along.shape[0] == 3:
        # and the hue (red less blue, of the band's means: the mean of each pixel's): skin over a
        # board shaded to skin's brightness differs in it, where no grey channel differs enough
        along = np.concatenate((along, along[2:3] - along[0:1]))
    full = _running_median(along, window)  # (channels, n - window + 1)
    off = np.abs(along - full[:, _centred_index(n, window)])
    return np.maximum.reduce(off, axis=0)


def _running_median(along: np.ndarray, window: int) -> np.ndarray:
    """np.median(sliding_window_view(along, window, axis=1), axis=-1) of contiguous NaN-free rows:
    the same values (the same order statistics, the same mean of the middle two), without the
    general-purpose wrapping (which took a third of the hand test's time on these small rows).
    Each window sorted whole: on a board's profiles (runs of nearly equal values) numpy's sort
    takes half the time of selecting the middle two with `np.partition`."""
    channels, n = along.shape
    step = along.strides[1]
    windows = np.ndarray(
        (channels, n - window + 1, window), along.dtype, along, 0, (along.strides[0], step, step)
    )
    half = window // 2
    part = np.sort(windows, axis=-1)
    if window % 2:
        return part[..., half]
    middle = np.add(part[..., half - 1], part[..., half])
    return np.true_divide(middle, np.intp(2), out=middle, casting="unsafe")  # as np.mean of the two


@functools.lru_cache(maxsize=64)
def _centred_index(n: int, window: int) -> np.ndarray:
    """For each bin, the running median's window centred on it, kept inside the edge."""
    return np.clip(np.arange(n) - window // 2, 0, n - window)


@functools.lru_cache(maxsize=16)
def _edge_bands(geo) -> list[tuple[int, int, list[tuple[slice, slice]]]]:
    """Per outer edge (0 top, 1 bottom, 2 left, 3 right): the first canonical pixel along it and
    the regions of its bands (rows, columns). Along the edge short of the corners (where the
    frame's other line crosses band A); empty when the view is too small for the bands."""
    out = []
    for edge in range(4):
        transposed = edge >= 2
        cell = geo.cell_w if transposed else geo.cell_h
        along_cell = geo.cell_h if transposed else geo.cell_w
        pos = geo.line_x(0 if edge == 2 else 3) if transposed else geo.line_y(0 if edge == 0 else 3)
        outward = -1 if edge in (0, 2) else 1
        trim = END_TRIM * along_cell
        a0 = round((geo.line_y(0) if transposed else geo.line_x(0)) + trim)
        a1 = round((geo.line_y(3) if transposed else geo.line_x(3)) - trim)
        regions = []
        for lo, hi in BANDS:
            p0, p1 = pos + outward * lo * cell, pos + outward * hi * cell
            limit = geo.width if transposed else geo.height
            r0, r1 = max(0, round(min(p0, p1))), min(limit, round(max(p0, p1)) + 1)
            if r1 <= r0:
                return []
            regions.append((slice(a0, a1), slice(r0, r1)) if transposed else (slice(r0, r1), slice(a0, a1)))
        out.append((edge, a0, regions))
    return out


def crossings(top: np.ndarray, white: np.ndarray, valid: np.ndarray, geo) -> list[tuple[int, int, int]]:
    """Where an arm crosses the grid's outer edge: (edge 0 top / 1 bottom / 2 left / 3 right,
    first and last canonical pixel along the edge)."""
    return _crossings(top, white, valid, geo)[0]


def _inner_bands(top: np.ndarray, white: np.ndarray, geo, goods) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per edge, its inner band's profile and deviating bins (`_band_means`, `_deviates`), which
    every frame reads for all four edges: opposite edges (top and bottom, left and right) side by
    side (`_side_by_side`). A grey image: each edge on its own."""
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    bands = _edge_bands(geo)
    if top.ndim != 3 or len(bands) != 4:
        return out
    for first, second in ((0, 1), (2, 3)):
        across = first >= 2
        window = round(WINDOW_CELLS * (geo.cell_h if across else geo.cell_w) / BIN_PX)
        wheres = [bands[first][2][0], bands[second][2][0]]
        prof, dev = _side_by_side(top, white, wheres, across, window=window, threshold=DEVIATION * 255.0)
        for k, edge in enumerate((first, second)):
            out[edge] = prof[k], dev[k] & goods[edge][0]
    return out


def _side_by_side(
    top: np.ndarray,
    white: np.ndarray,
    wheres: list[tuple[slice, slice]],
    across: bool,
    *,
    window: int,
    threshold: float,
) -> tuple[np.ndarray, np.ndarray]:
    """`_band_means` and `_deviates` (without the in-view bins) of colour bands of one length,
    stacked: (bands, bins, channels) and (bands, bins); the same values in the same order, in
    a little over the time of one band (`_side_by_side_off`)."""
    prof, off = _side_by_side_off(top, white, wheres, across, window=window)
    return prof, off > threshold


def _side_by_side_off(
    top: np.ndarray, white: np.ndarray, wheres: list[tuple[slice, slice]], across: bool, *, window: int
) -> tuple[np.ndarray, np.ndarray]:
    """`_side_by_side`'s profiles, and per bin the largest difference from the running median
    (`_deviation`). A band thinner than the thickest gets last rows of zeros, which leave its
    sums as they were; each is divided by its own thickness."""
    length = wheres[0][0 if across else 1].stop - wheres[0][0 if across else 1].start
    thick = [w[1 if across else 0].stop - w[1 if across else 0].start for w in wheres]
    count = len(wheres)
    values = np.zeros((count, max(thick), length, 3), np.float32)
    whites = np.ones((count, max(thick), length), np.float32)
    for k, where in enumerate(wheres):  # (thickness, length) rows: summed over long rows
        values[k, : thick[k]] = cv2.transpose(top[where]) if across else top[where]
        whites[k, : thick[k]] = cv2.transpose(white[where]) if across else white[where]
    scale = 255.0 / whites
    values *= scale[..., None]
    prof = np.add.reduce(values, axis=1)  # (bands, length, channels)
    np.true_divide(prof, np.array(thick, np.intp).reshape(count, 1, 1), out=prof, casting="unsafe")
    n = length // BIN_PX
    prof = mean(prof[:, : n * BIN_PX].reshape(count, n, BIN_PX, 3), 2)
    along = np.ascontiguousarray(prof.transpose(0, 2, 1))  # (bands, channels, bins)
    along = np.concatenate((along, along[:, 2:3] - along[:, 0:1]), axis=1)  # and the hue
    window = max(3, min(window, n))
    rows = along.reshape(-1, n)
    full = _running_median(rows, window)
    off = np.abs(rows - full[:, _centred_index(n, window)]).reshape(count, -1, n)
    return prof, np.maximum.reduce(off, axis=1)


def _crossings(
    top: np.ndarray, white: np.ndarray, valid: np.ndarray, geo
) -> tuple[list[tuple[int, int, int]], dict[int, np.ndarray]]:
    """The crossings, and the colour profiles (bands, bins, channels) of each edge that has one."""
    level = 255.0  # colours are under the local white
    out = []
    seen: dict[int, np.ndarray] = {}
    goods = _goods(valid, geo)
    inner = _inner_bands(top, white, geo, goods)
    for (edge, a0, regions), edge_goods in zip(_edge_bands(geo), goods, strict=True):
        transposed = edge >= 2
        cell = geo.cell_w if transposed else geo.cell_h
        along_cell = geo.cell_h if transposed else geo.cell_w
        min_bins = max(2, round(MIN_RUN * along_cell / BIN_PX))
        devs, seen_devs, profiles = [], [], []
        running = np.ones(0, bool)  # where every band so far differs
        outer = None
        for index, where in enumerate(regions):
            good = edge_goods[index]
            if index == 0 and edge in inner:
                prof, dev = inner[edge]
            elif index > 1 and top.ndim == 3:  # an arm that crosses two bands most often crosses all
                if outer is None:
                    window = round(WINDOW_CELLS * along_cell / BIN_PX)
                    outer = _side_by_side(
                        top, white, regions[2:], transposed, window=window, threshold=OUTER_DEVIATION * level
                    )
                prof, dev = outer[0][index - 2], outer[1][index - 2] & good
            else:
                prof = _band_means(top, white, where, transposed)
                off = _deviation(prof, round(WINDOW_CELLS * along_cell / BIN_PX))
                dev = (off > (DEVIATION if index == 0 else OUTER_DEVIATION) * level) & good
                near = (off > FAINT_DEVIATION * level) & good  # the second band, nearly missing an arm
            if index == 0:
                lines = _perpendicular_lines(len(dev), a0, geo, transposed)
                slant = round(SLANT_ALONG * cell / BIN_PX)
            if index == 0 and not _has_run(dev & ~lines, min_bins):
                break  # nothing comes in over this edge: the outer bands need no look
            seen_dev = dev
            if index >= 2:
                dev = dev | ~good  # the image may end before the far bands: the nearer ones decide
            if index == len(BANDS) - 1:
                # an arm slanting in (up to 30 degrees) crosses the farthest band further along
                dev = _widened(dev, slant)
            devs.append(dev)
            seen_devs.append(seen_dev)
            profiles.append(prof)
            running = dev.copy() if index == 0 else running & dev
            if (
                index == 1
                and not _has_run(running, min_bins)
                and (
                    top.ndim != 3
                    or not _has_run(devs[0] & _inward(len(dev), lines) & _widened(near, slant), min_bins)
                )
            ):
                break  # no place differs in every band so far, nor nearly (`_missed_band`)
            if index == 2 and not _has_run(running, min_bins) and not (devs[0] & (devs[1] | seen_dev)).any():
                break  # nor does any differ inside and in a middle band
        if len(devs) < len(BANDS):
            continue
        hits = np.logical_and.reduce(devs)
        found = _sharp_runs(hits, profiles[1:], min_bins, OUTER_DEVIATION * level)
        if not found:  # an edge where every band differs keeps its crossings as they are
            hits |= _missed_band(devs[0] & ~lines, seen_devs[1:], min_bins, slant)
            found = _sharp_runs(hits, profiles[1:], min_bins, OUTER_DEVIATION * level)
        for k, j in found:
            out.append((edge, a0 + k * BIN_PX, a0 + j * BIN_PX))
            seen[edge] = np.stack(profiles)
    return out, seen


class EdgeWatch:
    """The motion cue, for a reader that sees a sequence of frames: an arm moves between frames, a
    card lying over the grid's edge does not. Along an edge that shows a crossing frame after
    frame, each place counts the frames its colours stayed (within STILL_CHANGE, in every band);
    a crossing whose every place has stayed for STILL_FRAMES frames is a thing lying there and is
    dropped; any change there counts it again from nothing, and an edge with no crossing forgets.
    The profiles are those the single-frame test has already made: no cost without a crossing.
    Bounded state: per edge one profile set and one counter per bin."""

    def __init__(self, still_frames: int = STILL_FRAMES) -> None:
        self.still_frames = int(still_frames)
        self._previous: dict[int, np.ndarray] = {}
        self._still: dict[int, np.ndarray] = {}

    def forget(self) -> None:
        self._previous, self._still = {}, {}

    def crossings(
        self, top: np.ndarray, white: np.ndarray, valid: np.ndarray, geo
    ) -> list[tuple[int, int, int]]:
        found, profiles = _crossings(top, white, valid, geo)
        if self.still_frames <= 0:
            return found
        still: dict[int, np.ndarray] = {}
        for edge, now in profiles.items():
            before = self._previous.get(edge)
            if before is None or before.shape != now.shape:
                still[edge] = np.zeros(now.shape[1], np.int32)
                continue
            moved = np.abs(now - before).max(axis=(0, 2)) > STILL_CHANGE * 255.0
            moved = _widened(moved, STILL_MARGIN_BINS)
            still[edge] = np.where(moved, 0, self._still[edge] + 1)
        self._previous, self._still = profiles, still
        starts = {edge: a0 for edge, a0, _ in _edge_bands(geo)}
        kept = []
        for edge, lo, hi in found:
            count = still[edge][(lo - starts[edge]) // BIN_PX : (hi - starts[edge]) // BIN_PX]
            if count.size == 0 or int(count.min()) < self.still_frames:
                kept.append((edge, lo, hi))
        return kept


def _sharp_runs(
    hits: np.ndarray, profiles: list[np.ndarray], min_bins: int, threshold: float
) -> list[tuple[int, int]]:
    """The runs (first bin, bin past the last) of `min_bins` or more hits with sharp sides (mostly
    none is set: said at once; else one plain pass over the flags as Python booleans)."""
    out: list[tuple[int, int]] = []
    if not hits.any():
        return out
    flags = hits.tolist()
    n, k = len(flags), 0
    while k < n:
        if flags[k]:
            j = k
            while j < n and flags[j]:
                j += 1
            if j - k >= min_bins and _sharp(profiles, k, j, threshold):
                out.append((k, j))
            k = j
        else:
            k += 1
    return out


def _inward(n: int, lines: np.ndarray) -> np.ndarray:
    """An edge's bins but its inner grid lines and its two bins at each end, where the frame's
    other line and the board's corner cross the bands: where a missed band is looked for."""
    out = ~lines
    out[:END_BINS] = out[n - END_BINS :] = False
    return out


def _missed_band(inside: np.ndarray, seen: list[np.ndarray], min_bins: int, slant: int) -> np.ndarray:
    """Where an arm crosses though one middle band misses it: a sleeve of the floor's own colour,
    or one passing over the board's edge as the mix of board and floor, or a white sleeve over
    the white margin. `inside`: the inner band's differing bins (the grid's own lines left out);
    `seen`: the three outer bands' differing bins where they are in the image, the farthest not
    yet widened. The farthest must differ over an arm's width (`min_bins`) of its own: a card
    lying over the edge has ended before it, or reaches it with a corner only; then, up to
    `slant` bins along, the inner band and one of the middle ones."""
    outside, further, farthest = seen
    near = inside & (outside | further)
    if not near.any() or not _has_run(farthest, min_bins):
        return np.zeros(len(near), bool)  # most edges: said without the runs
    return near & _widened(_runs_of(farthest, min_bins), slant)


def _runs_of(flags: np.ndarray, length: int) -> np.ndarray:
    """The flags that lie in runs of `length` or more."""
    out = np.zeros(len(flags), bool)
    k, n = 0, len(flags)
    values = flags.tolist()
    while k < n:
        if values[k]:
            j = k
            while j < n and values[j]:
                j += 1
            if j - k >= length:
                out[k:j] = True
            k = j
        else:
            k += 1
    return out


def _widened(flags: np.ndarray, bins: int) -> np.ndarray:
    if bins <= 0:
        return flags.astype(bool)
    return np.convolve(flags.astype(np.int32), np.ones(2 * bins + 1, np.int32), mode="same") > 0


def _has_run(flags: np.ndarray, length: int) -> bool:
    """`length` (or more) True flags in a row. Mostly none is set (no place differs): said at
    once; else counted in one plain pass over a few dozen bins (a convolution's set-up took
    longer than the count)."""
    if not flags.any():
        return False
    run = 0
    for flag in flags.tolist():
        run = run + 1 if flag else 0
        if run >= length:
            return True
    return False


@functools.lru_cache(maxsize=64)
def _perpendicular_lines(n: int, a0: int, geo, transposed: bool) -> np.ndarray:
    """Bins of an edge's inner band where the two inner grid lines cross it (they always differ)."""
    out = np.zeros(n, bool)
    half = 0.08 * (geo.cell_h if transposed else geo.cell_w)
    for k in (1, 2):
        at = geo.line_y(k) if transposed else geo.line_x(k)
        lo, hi = int((at - half - a0) // BIN_PX), int((at + half - a0) // BIN_PX) + 1
        out[max(0, lo) : max(0, hi)] = True
    return out


def _sharp(profiles: list[np.ndarray], k: int, j: int, threshold: float) -> bool:
    """An arm's sides are sharp; a shadow's fade over a third of a cell or more. True when, in an
    outer band, the colour changes by the threshold within two bins at either end of the run."""
    for prof in profiles:
        n = len(prof)
        if k - 2 >= 0 and float(np.abs(prof[k] - prof[k - 2]).max()) > threshold:
            return True
        if j + 1 < n and float(np.abs(prof[j - 1] - prof[j + 1]).max()) > threshold:
            return True
    return False


def covered_cells(
    foreign: np.ndarray, found: list[tuple[int, int, int]], geo, *, min_share: float = 0.02
) -> set[int]:
    """0-based cells reached by the foreign region connected to any crossing."""
    pixels = foreign.view(np.uint8) if foreign.dtype == bool else foreign.astype(np.uint8)  # bool: 0/1 bytes
    _, labels = cv2.connectedComponents(pixels, connectivity=8, ltype=cv2.CV_16U)
    hit: set[int] = set()
    for edge, lo, hi in found:
        if edge in (0, 1):
            y = (
                round(geo.line_y(0) + 0.1 * geo.cell_h)
                if edge == 0
                else round(geo.line_y(3) - 0.1 * geo.cell_h)
            )
            ids = labels[max(0, y - 3) : y + 4, lo:hi]
        else:
            x = (
                round(geo.line_x(0) + 0.1 * geo.cell_w)
                if edge == 2
                else round(geo.line_x(3) - 0.1 * geo.cell_w)
            )
            ids = labels[lo:hi, max(0, x - 3) : x + 4]
        hit.update(int(v) for v in np.unique(ids) if v != 0)
        # the cell at the crossing itself, whatever its colours
        mid = (lo + hi) / 2
        if edge in (0, 1):
            c = int(np.clip((mid - geo.line_x(0)) // geo.cell_w, 0, 2))
            hit_cell = (0 if edge == 0 else 6) + c
        else:
            r = int(np.clip((mid - geo.line_y(0)) // geo.cell_h, 0, 2))
            hit_cell = r * 3 + (0 if edge == 2 else 2)
        hit.add(-1 - hit_cell)
    cells = {-1 - v for v in hit if v < 0}
    pieces = sorted(v for v in hit if v > 0)
    if pieces:
        gy0, gx0 = round(geo.line_y(0)), round(geo.line_x(0))
        region = any_of(labels[gy0 : round(geo.line_y(3)), gx0 : round(geo.line_x(3))], np.array(pieces))
        for cell in range(9):
            r, c = divmod(cell, 3)
            y0, y1 = round(geo.line_y(r)) - gy0, round(geo.line_y(r + 1)) - gy0
            x0, x1 = round(geo.line_x(c)) - gx0, round(geo.line_x(c + 1)) - gx0
            if np.count_nonzero(region[y0:y1, x0:x1]) >= min_share * (y1 - y0) * (x1 - x0):
                cells.add(cell)
    return cells
