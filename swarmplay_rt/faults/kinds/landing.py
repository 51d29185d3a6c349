"""Faults that make a flying drone land in place over the board: the radio link lost, and the
shared judgement of every such fault (it is sent home and a spare flies the move)."""

from __future__ import annotations

from typing import ClassVar

from swarmplay_rt.events import EventKind
from swarmplay_rt.faults.kinds.base import DECIDED, Fault, Verdict
from swarmplay_rt.match.flight_port import DronePhase
from swarmplay_rt.units import NS_PER_MS as MS
from swarmplay_rt.units import NS_PER_S

# A drone that lands in place must come down clear of its own cell for the fault to test the swap
# (a cell is 0.32 m x 0.38 m: farther than this from the cell's centre is off the cell).
OFF_CELL_M = 0.25


class SentHomeSpareFlies(Fault):
    """Land in place off the cell (the flight event `landing_kind`), sent home (HOME_ON_PAD), and a
    spare makes the move (DRONE_MOVE by another drone). A drone that came down on its own cell
    does not meet the definition: the trigger avoids it, the judge refuses it."""

    landing_kind: ClassVar[EventKind] = EventKind.LINK_LOST_LAND
    observe_ns = 40 * NS_PER_S
    off_cell_m: ClassVar[float] = OFF_CELL_M

    def apply(self, d: int, t_ns: int) -> None:
        raise NotImplementedError

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT, over_board=True, off_cell_m=self.off_cell_m)
        if d is None:
            return False
        self.run.drone = d
        self.run.cell = self.inj.rig.flight.goal_cell[d]
        self.apply(d, t_ns)
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        d = self.drone
        landed = self.saw(self.landing_kind, d)
        movers = self.moves_since(self.fired_ns)
        home = self.saw(EventKind.HOME_ON_PAD, d)
        if movers and movers[0] == d:
            return False, f"drone {d + 1} made the move itself instead of a spare"
        if landed and movers and home:
            return True, f"drone {d + 1}: landed in place, sent home; drone {movers[0] + 1} flew the move"
        if self.inj.match_phase() in DECIDED and not movers:
            return False, f"drone {d + 1}: no spare flew the move (landed: {landed}, home: {home})"
        return None


class RadioLinkLost(SentHomeSpareFlies):
    name = "radio_link_lost"
    landing_kind = EventKind.LINK_LOST_LAND

    def apply(self, d: int, t_ns: int) -> None:
        link = self.inj.sim.radio.link_up
        link[d] = False
        self._undo.append(lambda: link.__setitem__(d, True))
        self.until_ns = t_ns + 400 * MS
