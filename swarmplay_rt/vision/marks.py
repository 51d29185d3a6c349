"""What lies in one cell, judged relative to the cell: one round dark mark (an O card), a compact
dark object with arms (a drone), nothing, or something else (unknown).

Works on the ink of a cell (pixels darker than half the local white, grid lines taken out) as a
point set, so it assumes no card size, ring width, ink colour or card colour:
- O: the ink's outline is round. The points are whitened by their covariance (a circle seen
  through a grid of slightly wrong aspect is an ellipse), then in each of 24 directions from the
  centre the farthest ink must lie near the same radius R; ring or disc alike. R from 14% to 53%
  of the cell (marks of 28-106% of the cell across).
- Drone: not round, reaching 8% to 42% of the cell from its centre, the farthest ink in some
  directions (arms, motors, propellers: 3 to 8 runs of them) and far less in others (between the
  arms), the same seen turned by 180 degrees (a hand's fingers and thumb are not), with its body
  at the centre (a ring cut by fingers has none there).
Anything else with ink is unknown: a wrong state is never guessed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmplay_rt.vision.calibration import CardMark

SECTORS = 24
MIN_INK_SHARE = 0.003  # of the cell's area: less is dust, noise or a thin line's fringe
O_RADIUS = (0.14, 0.53)  # of the cell's size (geometric mean of width and height)
DRONE_RADIUS = (0.08, 0.42)
O_ROUND_SHARE = 21  # directions (of 24) whose farthest ink is within 15% of R
MAX_DRONE_ASYMMETRY = 0.45  # a drone is an X, point-symmetric; a hand's fingers and thumb are not
DRONE_ONE_PIECE = 0.4  # of the ink in one blob: a drone's frame is one piece, a cut ring is not
MIN_DRONE_CORE = 0.1  # a drone has its body at the centre; a ring broken by fingers has nothing there
O_MAX_ASPECT = 1.5  # a round mark through a grid of somewhat wrong aspect
CARD_SIZE = (0.8, 1.25)  # of the learned card's radius: an O on this board
CARD_FILL_SLACK = 0.3  # ink share of the circle, against the learned ring's (lines cut rings)


@dataclass(frozen=True)
class MarkShape:
    """Measures of a cell's ink (for tools and tests)."""

    ink_px: int
    radius: float  # R / cell size (the farthest ink in the median-upper direction)
    reach: float  # the farthest ink in any direction / cell size
    round_directions: int  # of SECTORS
    spread: float  # std / mean of the farthest ink per direction
    fill: float  # ink / (pi R^2)
    aspect: float
    arm_gaps: int  # directions whose farthest ink is under 55% of R
    arm_runs: int  # separate runs of directions reaching 70% of R
    asymmetry: float  # mean |far(a) - far(a + 180 deg)| / the farthest: 0 for an X, a disc, a ring
    core: float  # share of the ink within 40% of the farthest from the centre (a drone's body)


_OPPOSITE = np.roll(np.arange(SECTORS), SECTORS // 2)


def _sectors(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The direction sector (0..SECTORS-1) of each point from the centre."""
    angle = np.arctan2(dy, dx)
    angle += math.pi
    angle *= SECTORS / (2 * math.pi)
    sector = angle.astype(np.intp)
    sector[sector >= SECTORS] = 0  # exactly pi: the first sector, as a modulo would
    sectors: np.ndarray = sector
    return sectors


def sectors_of(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The direction sector (0..SECTORS-1) of each offset from a mark's centre."""
    return _sectors(dx.astype(np.float64), dy.astype(np.float64))


def measure(xs: np.ndarray, ys: np.ndarray, cell_px: float) -> MarkShape:
    """Measures of the ink points (xs, ys in canonical pixels) of one cell of `cell_px` pixels."""
    n = len(xs)
    dx = xs.astype(np.float64)
    dy = ys.astype(np.float64)
    dx -= np.add.reduce(dx) / n  # dx.mean(), without its wrapping
    dy -= np.add.reduce(dy) / n
    a, b, c = float(dx @ dx) / max(n, 1), float(dx @ dy) / max(n, 1), float(dy @ dy) / max(n, 1)
    # the covariance's eigenvalues and axes in closed form (a 2 x 2 symmetric matrix)
    mid, half = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
    major, minor = max(mid + half, 1e-6), max(mid - half, 1e-6)
    aspect = math.sqrt(major / minor)
    if aspect <= O_MAX_ASPECT:  # whiten: an ellipse becomes a circle of the same area
        phi = 0.5 * math.atan2(2.0 * b, a - c)  # the major axis
        cos, sin = math.cos(phi), math.sin(phi)
        scale = math.sqrt(math.sqrt(major * minor))
        ku, kv = scale / math.sqrt(major), scale / math.sqrt(minor)
        # (dx cos + dy sin) ku and (dy cos - dx sin) kv, the same operations in place
        u = dx * cos
        u += dy * sin
        u *= ku
        v = dy * cos
        v -= dx * sin
        v *= kv
        dx, dy = u, v
    r2 = dx * dx
    r2 += dy * dy  # squared: one square root per direction, not per point
    # the farthest ink per direction; an angle of exactly pi lands in a 25th sector, folded onto
    # the first (as `_sectors` maps it there)
    wide = np.zeros(SECTORS + 1)
    angle = np.arctan2(dy, dx)
    angle += math.pi
    angle *= SECTORS / (2 * math.pi)
    np.maximum.at(wide, angle.astype(np.intp), r2)
    wide[0] = max(wide[0], wide[SECTORS])
    far = wide[:SECTORS]
    np.sqrt(far, out=far)
    ordered = np.sort(far).tolist()  # plain floats: the same doubles, without numpy's scalars
    k = 0.75 * (SECTORS - 1)  # the 75th percentile (linear, as numpy's default)
    lo = int(k)
    radius = ordered[lo] + (k - lo) * (ordered[min(lo + 1, SECTORS - 1)] - ordered[lo])
    if radius <= 0:
        return MarkShape(n, 0.0, 0.0, 0, 1.0, 0.0, aspect, SECTORS, 0, 1.0, 0.0)
    mean = float(np.add.reduce(far)) / SECTORS
    off = far - mean
    spread = math.sqrt(float(np.add.reduce(off * off)) / SECTORS) / max(mean, 1e-9)  # as np.std
    top = ordered[-1]
    # the counts over the 24 directions in one plain Python pass (the same comparisons, a fraction
    # of the time of numpy's on 24 values): round, gaps between arms, runs of arms (cyclic)
    round_dirs = gaps = runs = 0
    near, gap, arm = 0.15 * radius, 0.55 * top, 0.7 * top
    directions = far.tolist()
    before = directions[-1] >= arm
    every = True
    for v in directions:
        if abs(v - radius) <= near:
            round_dirs += 1
        if v < gap:
            gaps += 1
        reach = v >= arm
        if reach and not before:
            runs += 1
        every = every and reach
        before = reach
    if every:
        runs = 1
    return MarkShape(
        ink_px=n,
        radius=radius / cell_px,
        reach=top / cell_px,
        round_directions=round_dirs,
        spread=spread,
        fill=float(n / (math.pi * radius * radius)),
        aspect=aspect,
        arm_gaps=gaps,
        arm_runs=runs,
        asymmetry=float(np.add.reduce(np.abs(far - far[_OPPOSITE]))) / SECTORS / max(top, 1e-9),
        core=float(np.count_nonzero(r2 <= (0.4 * top) ** 2) / max(n, 1)),
    )


def is_o(shape: MarkShape, card: CardMark | None = None) -> bool:
    """One round mark of an O's size; with the board's learned `card` (calibrate-camera --card),
    of that card's size and kind instead (ring or disc), whatever the general size range says."""
    if card is not None:
        return is_round(shape) and _like_card(shape, card)
    return O_RADIUS[0] <= shape.radius <= O_RADIUS[1] and is_round(shape) and shape.fill >= 0.2


def is_round(shape: MarkShape) -> bool:
    """The ink's outline is one circle (through a grid of somewhat wrong aspect, an ellipse)."""
    return shape.aspect <= O_MAX_ASPECT and shape.round_directions >= O_ROUND_SHARE and shape.spread <= 0.1


def card_sized(radius: float, card: CardMark | None) -> bool:
    """A mark of `radius` (share of the cell) is the size of the learned card (True without one)."""
    return (
        card is None or CARD_SIZE[0] * card.mark_cell / 2.0 <= radius <= CARD_SIZE[1] * card.mark_cell / 2.0
    )


def _like_card(shape: MarkShape, card: CardMark) -> bool:
    """The learned card's size (within CARD_SIZE) and, for a ring, not far more ink than its ring
    holds (a disc where a ring is expected is something else); a disc card is mostly ink."""
    if not card_sized(shape.radius, card):
        return False
    expected_fill = 1.0 if card.ring <= 0.0 else 1.0 - (1.0 - 2.0 * card.ring) ** 2
    return abs(shape.fill - expected_fill) <= CARD_FILL_SLACK


def is_drone(shape: MarkShape) -> bool:
    return (
        DRONE_RADIUS[0] <= shape.reach <= DRONE_RADIUS[1]
        and shape.arm_gaps >= 3
        and 3 <= shape.arm_runs <= 8
        and shape.asymmetry <= MAX_DRONE_ASYMMETRY
        and shape.core >= MIN_DRONE_CORE
        and shape.round_directions < O_ROUND_SHARE - 3
    )


@dataclass(frozen=True)
class PartialCircle:
    """A round mark partly hidden (a neighbour's card over it, its ring cut where a line runs):
    the circle fitted to its outline, in canonical pixels."""

    centre: tuple[float, float]
    radius: float  # / cell size
    round_directions: int  # of SECTORS seen from the fitted centre whose farthest ink is on it
    hidden: tuple[int, ...]  # the directions (sectors) where the outline is not on the circle
    outside: float  # the farthest ink from the fitted centre / its radius
    fill: float  # ink / (pi R^2)


def _per_sector_far(dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(squared distance of each point, the farthest squared distance per direction)."""
    r2 = dx * dx + dy * dy
    sector = _sectors(dx, dy)
    far2 = np.zeros(SECTORS)
    np.maximum.at(far2, sector, r2)
    return r2, far2[sector]


def _fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float] | None:
    """Least-squares circle through points (Kasa's algebraic fit): centre x, y and radius."""
    if len(x) < 3:
        return None
    a = np.empty((len(x), 3))  # np.column_stack([x, y, 1]), the same matrix
    a[:, 0], a[:, 1], a[:, 2] = x, y, 1.0
    sol, *_ = np.linalg.lstsq(a, -(x * x + y * y), rcond=None)
    cx, cy = -0.5 * sol[0], -0.5 * sol[1]
    rr = cx * cx + cy * cy - sol[2]
    return (float(cx), float(cy), math.sqrt(rr)) if rr > 0 else None


def partial_circle(xs: np.ndarray, ys: np.ndarray, cell_px: float) -> PartialCircle | None:
    """The circle the ink's outline follows, found from its outline alone: the farthest ink per
    direction from the centre of mass (the outline, and where the mark is cut, the cut), a circle
    fitted to it, then again to the outline seen from that circle's centre, keeping what lies
    near it (a cut never lies on the circle: it is inside it)."""
    x = xs.astype(np.float64)
    y = ys.astype(np.float64)
    cx, cy = float(np.add.reduce(x) / len(x)), float(np.add.reduce(y) / len(y))  # the means
    fit = None
    for _ in range(3):
        dx, dy = x - cx, y - cy
        r2, far2 = _per_sector_far(dx, dy)
        edge = r2 >= far2 * 0.97  # the outline seen from (cx, cy)
        if fit is not None:  # and near the last circle
            edge &= np.abs(np.sqrt(r2) - fit[2]) <= 0.12 * fit[2]
        fit = _fit_circle(x[edge], y[edge])
        if fit is None:
            return None
        cx, cy = fit[0], fit[1]
    assert fit is not None  # every pass above fitted one (or returned)
    dx, dy = x - cx, y - cy
    r2 = dx * dx + dy * dy
    far = np.zeros(SECTORS)
    np.maximum.at(far, _sectors(dx, dy), r2)
    np.sqrt(far, out=far)
    radius = fit[2]
    on = np.abs(far - radius) <= 0.1 * radius
    return PartialCircle(
        centre=(cx, cy),
        radius=radius / cell_px,
        round_directions=int(np.count_nonzero(on)),
        hidden=tuple(np.flatnonzero(~on).tolist()),
        outside=float(far.max()) / radius,
        fill=float(len(x) / (math.pi * radius * radius)),
    )


PARTIAL_ROUND = 15  # of 24 directions on the circle: up to a third of the mark hidden
PARTIAL_SIDES = 2  # separate runs of hidden directions: two neighbours' cards over it, or a line each side


def is_partial_o(circle: PartialCircle | None) -> bool:
    return (
        circle is not None
        and O_RADIUS[0] <= circle.radius <= O_RADIUS[1]
        and circle.round_directions >= PARTIAL_ROUND
        and _runs(circle.hidden) <= PARTIAL_SIDES  # a drone's outline dents between all its arms
        and circle.outside <= 1.12
        and circle.fill >= 0.15
    )


def _runs(sectors: tuple[int, ...]) -> int:
    """How many separate runs of directions (cyclic) the given sectors make."""
    present = set(sectors)
    return sum(1 for k in present if (k - 1) % SECTORS not in present)


def sector_angle(sector: int) -> float:
    """The middle of a direction sector, radians in the image (as arctan2(dy, dx))."""
    return (sector + 0.5) * (2 * math.pi / SECTORS) - math.pi
