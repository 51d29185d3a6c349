"""Faults of the service around the game: slow turn work in the loop, a full disk under the
records, a stop signal while a drone flies."""

from __future__ import annotations

from swarmplay_rt.events import EventKind
from swarmplay_rt.faults.kinds.base import Fault, Verdict
from swarmplay_rt.match.config import Phase
from swarmplay_rt.match.flight_port import DronePhase
from swarmplay_rt.units import NS_PER_S


class SlowTurnWork(Fault):
    """Overruns are counted (the loop's counter), one per slow tick, never bursted."""

    name = "slow_turn_work"

    def fire(self, t_ns: int) -> bool:
        if self.inj.match_phase() is not Phase.HUMAN_TURN:
            return False
        self.overruns_before = int(self.inj.rig.loop.stats.overruns)
        self.inj.slow_requests = 5
        return True

    def step(self, t_ns: int) -> None:
        if self.inj.slow_requests == 0 and self.released_ns is None:
            self.released_ns = t_ns  # the last slow tick's overrun is counted after its stages

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None or t_ns == self.released_ns:
            return None
        overruns = int(self.inj.rig.loop.stats.overruns) - self.overruns_before
        return overruns >= 5, f"{overruns} overrun(s) counted for 5 slow ticks"


class RecordsDiskFull(Fault):
    """The operator is told (RECORDS_FAILING), the records wait, and all are written in order once
    the disk takes them (RECORDS_WRITTEN_AGAIN, none dropped)."""

    name = "records_disk_full"
    observe_ns = 10 * 60 * NS_PER_S  # the next two games must end first

    def fire(self, t_ns: int) -> bool:
        if self.inj.disk is None:
            return False
        self.inj.disk.failures_left = 2
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        if self.saw(EventKind.RECORDS_WRITTEN_AGAIN):
            return self._verdict()
        return None

    def final_judge(self) -> Verdict | None:
        if self.run.observed:
            return None
        return self._verdict()

    def _verdict(self) -> Verdict:
        failing = self.saw(EventKind.RECORDS_FAILING)
        again = self.saw(EventKind.RECORDS_WRITTEN_AGAIN)
        dropped = self.saw(EventKind.RECORD_DROPPED)
        ok = failing and again and not dropped
        return ok, f"operator told: {failing}; written again: {again}; dropped: {dropped}"


class StopInFlight(Fault):
    """Every flying drone lands, motors off, the interrupted game is recorded, the session stops
    (SESSION_STOPPED); then, as the service manager restarts a kiosk, play resumes."""

    name = "sigterm_in_flight"
    observe_ns = 60 * NS_PER_S

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT)
        if d is None:
            return False
        self.run.drone = d
        self.inj.rig.session.request_stop()
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        rig = self.inj.rig
        if not self.saw(EventKind.SESSION_STOPPED):
            return None
        recorded = self.saw(EventKind.GAME_RECORDED)
        landed = not rig.flight.any_flying() and not bool(self.inj.sim.motors_on.any())
        if rig.session.done and self.inj.resume_after_stop:
            rig.session.resume()
        ok = landed and recorded
        return ok, f"landed, motors off: {landed}; interrupted game recorded: {recorded}; play resumed"
