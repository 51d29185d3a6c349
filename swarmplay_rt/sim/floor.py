"""The surface each simulated drone would rest on, looked up again only when it can have changed.

`Arena.surface_z_at` answers for one point (the nearest pad within the pad radius, else the board
inside its rectangle, else the floor). Around the point of the last lookup there is a circle within
which that answer cannot change: no pad edge, no change of the nearest pad while on one, and no
board edge is closer than its radius. A drone moving inside its circle keeps its floor height;
leaving it, the arena is asked again. The circle is drawn short of the nearest edge by
CLEARANCE_MARGIN_M, far above the rounding of the distances (1e-16 relative), so the heights are
the arena's own, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from swarmplay_rt.arena import Arena

CLEARANCE_MARGIN_M = 1e-6


class FloorLookup:
    """Per drone: the floor height (the arena's surface plus its rest offset) and the circle
    (centre, squared radius) it holds in."""

    def __init__(self, arena: Arena, n_drones: int) -> None:
        self.arena = arena
        self._pads = [(float(p[0]), float(p[1])) for p in arena.pads_m]
        self._pad_r = float(arena.pad_radius_m)
        self._board = (
            float(arena.board_center_m[0]),
            float(arena.board_center_m[1]),
            float(arena.board_size_m[0]) / 2.0,
            float(arena.board_size_m[1]) / 2.0,
        )
        self._circles = [(0.0, 0.0, -1.0)] * n_drones  # none yet: every point is outside

    def forget(self, drone: int) -> None:
        """The drone's floor height was set from elsewhere: look it up at its next move."""
        self._circles[drone] = (0.0, 0.0, -1.0)

    def refresh(self, drone: int, x: float, y: float, floor_z: np.ndarray) -> None:
        """The drone moved to (x, y): keep floor_z[drone] inside its circle, else look it up."""
        cx, cy, r2 = self._circles[drone]
        if (x - cx) * (x - cx) + (y - cy) * (y - cy) < r2:
            return
        floor_z[drone] = self.arena.surface_z_at(x, y) + self.arena.rest_offset_m
        c = self.clearance_m(x, y)
        self._circles[drone] = (x, y, c * c if c > 0.0 else -1.0)

    def clearance_m(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) within which the surface below cannot change, less the margin."""
        r = self._pad_r
        dist = sorted(math.hypot(x - px, y - py) for px, py in self._pads)
        c = math.inf
        for d in dist:
            c = min(c, abs(d - r))
        if len(dist) > 1:  # the nearest pad stays the nearest (it matters on a pad)
            c = min(c, (dist[1] - dist[0]) / 2.0)
        bx, by, hx, hy = self._board
        c = min(c, abs(abs(x - bx) - hx), abs(abs(y - by) - hy))
        return c - CLEARANCE_MARGIN_M
