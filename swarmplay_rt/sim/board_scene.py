"""What the simulated camera sees: the drones resting on cells (truth) and the person's cards."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from swarmplay_rt.sim.human import PhysicalBoard

DRONE_ON_CELL_RADIUS_M = 0.12  # a resting drone this close to a cell centre sits on that cell


def drone_cells(sim: Any, arena: Any) -> dict[int, tuple[float, float, float]]:
    """Cells a resting drone sits on (truth), with its offset from the cell centre and its yaw."""
    out: dict[int, tuple[float, float, float]] = {}
    pos = sim.positions_m
    airborne = sim.airborne
    cells = arena.cells_m
    for d in range(pos.shape[0]):
        if airborne[d]:
            continue
        delta = cells[:, :2] - pos[d, :2]
        dist = np.hypot(delta[:, 0], delta[:, 1])
        c = int(np.argmin(dist))
        if dist[c] <= DRONE_ON_CELL_RADIUS_M:
            yaw = float(sim.attitudes_rad[d, 2]) if sim.attitudes_rad.shape[1] > 2 else 0.0
            out[c + 1] = (float(-delta[c, 0]), float(-delta[c, 1]), yaw)
    return out


def scene_source(sim: Any, arena: Any, board: PhysicalBoard) -> Callable[[], Any]:
    """The BoardScene the simulated camera renders: the person's cards and hand, the resting drones."""
    from swarmplay_rt.vision.render import BoardScene

    def scene() -> Any:
        values = [0] * 9
        offsets = [(0.0, 0.0, 0.0)] * 9
        for cell, (dx_world, dy_world, yaw_world) in drone_cells(sim, arena).items():
            values[cell - 1] = 1
            # The board frame runs x from cell 1 to 3 (world +x) and y from cell 1 to 7 (world -y):
            # a reflection, so y offsets and angles change sign.
            offsets[cell - 1] = (dx_world, -dy_world, -yaw_world)
        for cell, offset in board.cards.items():  # a card put on a drone's cell hides that drone
            values[cell - 1] = -1
            offsets[cell - 1] = offset
        return BoardScene(cells=tuple(values), hand_cell=board.hand_cell, card_offsets=tuple(offsets))

    return scene
