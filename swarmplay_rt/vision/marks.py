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


def measure(xs: np.ndarray, ys: np.ndarray, cell_px: float) -> MarkShape:
    """Measures of the ink points (xs, ys in canonical pixels) of one cell of `cell_px` pixels."""
    n = len(xs)
    pts = np.column_stack([xs, ys]).astype(np.float64)
    centre = pts.mean(axis=0)
    d = pts - centre
    cov = d.T @ d / max(n, 1)
    evals, evecs = np.linalg.eigh(cov)
    evals = np.maximum(evals, 1e-6)
    aspect = float(math.sqrt(evals[1] / evals[0]))
    if aspect <= O_MAX_ASPECT:  # whiten: an ellipse becomes a circle of the same area
        scale = math.sqrt(math.sqrt(evals[0] * evals[1]))
        d = (d @ evecs) / np.sqrt(evals) * scale
    r = np.hypot(d[:, 0], d[:, 1])
    sector = ((np.arctan2(d[:, 1], d[:, 0]) + math.pi) * (SECTORS / (2 * math.pi))).astype(np.int64) % SECTORS
    far = np.zeros(SECTORS)
    np.maximum.at(far, sector, r)
    radius = float(np.percentile(far, 75))
    if radius <= 0:
        return MarkShape(n, 0.0, 0.0, 0, 1.0, 0.0, aspect, SECTORS, 0, 1.0, 0.0)
    round_dirs = int(np.count_nonzero(np.abs(far - radius) <= 0.15 * radius))
    spread = float(np.std(far) / max(np.mean(far), 1e-9))
    top = float(far.max())
    reach = far >= 0.7 * top
    runs = int(np.count_nonzero(reach & ~np.roll(reach, 1)))
    if reach.all():
        runs = 1
    return MarkShape(
        ink_px=n,
        radius=radius / cell_px,
        reach=float(far.max()) / cell_px,
        round_directions=round_dirs,
        spread=spread,
        fill=float(n / (math.pi * radius * radius)),
        aspect=aspect,
        arm_gaps=int(np.count_nonzero(far < 0.55 * top)),
        arm_runs=runs,
        asymmetry=float(np.mean(np.abs(far - np.roll(far, SECTORS // 2))) / max(top, 1e-9)),
        core=float(np.count_nonzero(r <= 0.4 * top) / max(n, 1)),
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


def _like_card(shape: MarkShape, card: CardMark) -> bool:
    """The learned card's size (within CARD_SIZE) and, for a ring, not far more ink than its ring
    holds (a disc where a ring is expected is something else); a disc card is mostly ink."""
    radius = card.mark_cell / 2.0
    if not CARD_SIZE[0] * radius <= shape.radius <= CARD_SIZE[1] * radius:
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
