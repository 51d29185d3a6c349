"""Faults of the drones themselves: a battery gone low, motors that do not spin at take-off."""

from __future__ import annotations

from swarmplay_rt.events import EventKind
from swarmplay_rt.faults.kinds.base import DECIDED, Fault, Verdict
from swarmplay_rt.game import board as rules
from swarmplay_rt.match.config import Phase
from swarmplay_rt.match.flight_port import DronePhase

LOW_BATTERY_V = 3.6


class BatteryLow(Fault):
    """A spare takes the next move; the low drone does not take off."""

    name = "battery_low"

    def fire(self, t_ns: int) -> bool:
        rig = self.inj.rig
        match = rig.session.match
        if match is None or self.inj.match_phase() is not Phase.HUMAN_TURN:
            return False
        flight = rig.flight
        legal = rules.legal_cells(match.code)
        if len(legal) < 2:
            return False
        chosen = [flight.choose_drone_for_cell(c) for c in legal]
        picks = [int(d) for d in chosen if d is not None]
        idle = [d for d in range(flight.n) if self.inj.phase(d) is DronePhase.ON_PAD]
        moves_left = (len(legal) + 1) // 2
        if not picks or len(idle) - 1 < moves_left:
            return False
        self.low = max(sorted(set(picks)), key=picks.count)  # next in line for the most cells
        self.inj.sim.battery_v[self.low] = LOW_BATTERY_V
        self.run.drone = self.low
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        movers = self.moves_since(self.fired_ns)
        if self.saw(EventKind.TAKE_OFF, self.low):
            return False, f"drone {self.low + 1} took off on a low battery"
        if movers:
            ok = movers[0] != self.low
            return ok, f"drone {self.low + 1} low; drone {movers[0] + 1} flew the move"
        if self.inj.match_phase() in (*DECIDED, None):
            return False, "no drone move after the battery went low"
        return None


class TakeoffFailure(Fault):
    """The take-off is aborted (TAKEOFF_ABORTED) and a spare flies the move."""

    name = "takeoff_failure"

    def fire(self, t_ns: int) -> bool:
        coming = self.inj.last_coming
        if coming is None or coming.drone is None or coming.t_ns < self.run.arm_ns:
            return False
        d = int(coming.drone) - 1
        if self.inj.phase(d) not in (DronePhase.WAITING, DronePhase.TAKING_OFF):
            self.inj.last_coming = None
            return False
        self.run.drone, self.run.cell = d, coming.cell
        stopped = self.inj.sim.physics.estopped
        stopped[d] = True  # the motors do not spin
        self._undo.append(lambda: stopped.__setitem__(d, False))
        return True

    def step(self, t_ns: int) -> None:
        d = self.drone
        if self.released_ns is None and self.saw(EventKind.TAKEOFF_ABORTED, d):
            self.release()  # the attendant would fix the motors; the drone stays benched this game
            self.released_ns = t_ns

    def judge(self, t_ns: int) -> Verdict | None:
        d = self.drone
        aborted = self.saw(EventKind.TAKEOFF_ABORTED, d)
        movers = self.moves_since(self.fired_ns)
        if movers:
            ok = aborted and movers[0] != d
            return ok, f"drone {d + 1} take-off aborted: {aborted}; drone {movers[0] + 1} flew the move"
        if self.inj.match_phase() in (*DECIDED, None):
            return False, f"drone {d + 1} take-off aborted: {aborted}; no spare flew"
        return None
