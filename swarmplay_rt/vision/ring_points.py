"""Points over the hidden part of a partly seen ring: where whatever hides it must lie."""

from __future__ import annotations

import numpy as np

from swarmplay_rt.vision import marks

ACROSS = (-1 / 3, 0.0, 1 / 3)  # of a sector, around its middle direction
ON_RING = (0.9, 0.97)  # of the radius: on the ring, however thin (8% of the mark or more)
SHARES = (0.8, 0.9, 1.0, 1.1, 1.2)  # of the radius: over the ring and just beyond its outline


def hidden_ring_points(
    circle: marks.PartialCircle, cell_px: float, norm: np.ndarray, ink: float
) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) in `norm` (grey under the local white) over the ring's hidden sectors, from
    0.8 to 1.2 of its radius, three directions per sector; only of sectors where no ink lies on
    the ring (where dark ink, a grid line or the ring's own part beyond one, is still there, the
    ring is cut by a line, not hidden: a dark sleeve over it is found reaching in, elsewhere)."""
    step = 2 * np.pi / marks.SECTORS
    cx, cy = circle.centre
    r = circle.radius * cell_px
    h, w = norm.shape[:2]
    rows, cols = [], []
    for sector in circle.hidden:
        angles = marks.sector_angle(sector) + np.array(ACROSS) * step
        ring_x = np.rint(cx + np.outer(np.cos(angles), np.array(ON_RING) * r)).astype(np.intp).ravel()
        ring_y = np.rint(cy + np.outer(np.sin(angles), np.array(ON_RING) * r)).astype(np.intp).ravel()
        inside = (ring_x >= 0) & (ring_y >= 0) & (ring_x < w) & (ring_y < h)
        if bool((norm[ring_y[inside], ring_x[inside]] < ink).any()):
            continue  # ink still on the ring there: not hidden by anything light
        xs = np.rint(cx + np.outer(np.cos(angles), np.array(SHARES) * r)).astype(np.intp).ravel()
        ys = np.rint(cy + np.outer(np.sin(angles), np.array(SHARES) * r)).astype(np.intp).ravel()
        keep = (xs >= 0) & (ys >= 0) & (xs < w) & (ys < h)
        rows.append(ys[keep])
        cols.append(xs[keep])
    if not rows:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    return np.concatenate(rows), np.concatenate(cols)
