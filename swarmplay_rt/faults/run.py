"""A simulated session with faults injected, and the verdict on each fault (see catalogue.py for
what "survived" means).

    session = build_faulted_world(options, names, records=JsonlRecords(path))
    session.rig.run()
    verdict = session.judge()          # FaultVerdicts: per fault and the totals
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from swarmplay_rt.events import EventKind
from swarmplay_rt.faults.injector import DiskFullRecords, FaultInjector, _Tap
from swarmplay_rt.match.durable import OperatorLog, ResilientRecords
from swarmplay_rt.match.records import JsonlRecords, MemoryRecords, load_records
from swarmplay_rt.match.recovery import KioskGuards

if TYPE_CHECKING:
    from swarmplay_rt.app.options import SimOptions
    from swarmplay_rt.app.rig import Rig, SessionHook
    from swarmplay_rt.match.match import Match
    from swarmplay_rt.match.session import Session
    from swarmplay_rt.ports import CuePort, RecordsPort
    from swarmplay_rt.rt.loop import Tick


@dataclass
class FaultVerdict:
    name: str
    fired: bool
    observed: bool
    survived: bool
    detail: str
    why_not: list[str] = field(default_factory=list)
    fired_s: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "fired": self.fired,
            "observed": self.observed,
            "survived": self.survived,
            "detail": self.detail,
            "why_not": self.why_not,
            "fired_s": self.fired_s,
        }


class SimAttendant:
    """The exhibition's attendant in the simulation: told that a drone cannot fly home from where
    it came down (CANNOT_FLY_HOME, from the match or the start-up recovery), they put it back on its
    pad by hand. The only help a faulted run gets; `moves` lists the drones carried (0-based)."""

    def __init__(self, rig: Rig, operator: OperatorLog) -> None:
        if rig.sim is None:
            raise ValueError("the attendant carries drones on a simulated rig only")
        self._rig = rig
        self._sim = rig.sim
        self._taps = [_Tap(rig.session.events), _Tap(operator.events)]
        self.moves: list[int] = []

    def stage(self, tick: Tick) -> None:
        for tap in self._taps:
            for ev in tap.fresh():
                if (
                    ev.kind is EventKind.CANNOT_FLY_HOME
                    and ev.drone >= 0
                    and not self._rig.flight.flying(ev.drone)
                ):
                    self._sim.place_drone(ev.drone, self._rig.arena.pads_m[ev.drone, :2])
                    self.moves.append(ev.drone)


@dataclass
class FaultedWorld:
    rig: Rig
    injector: FaultInjector
    guards: KioskGuards
    operator: OperatorLog
    records: ResilientRecords
    attendant: SimAttendant | None = None

    def run(self, max_ticks: int | None = None) -> None:
        try:
            self.rig.run(max_ticks=max_ticks)
        finally:
            self.injector.finish()

    def record_lines(self) -> list[str] | None:
        """The records as written by the innermost port (None when they cannot be read back)."""
        inner = self.records.inner
        if isinstance(inner, DiskFullRecords):
            inner = inner.inner
        if isinstance(inner, MemoryRecords):
            return list(inner.lines)
        if isinstance(inner, JsonlRecords):
            return [json.dumps(r) for r in load_records(inner.path)]
        return None

    def judge(self) -> list[FaultVerdict]:
        """The verdict on every fault armed in the run. Call after the records are closed."""
        self.injector.final_check()
        rig = self.rig
        sim = self.injector.sim
        session = rig.session
        problems: list[str] = []
        if rig.loop.stats.stage_faults or rig.stage_faults:
            problems.append(f"{rig.loop.stats.stage_faults} stage fault(s) escaped")
        if rig.flight.internal_errors:
            problems.append(f"{rig.flight.internal_errors} flight-stack internal error(s)")
        if sim.collisions:
            problems.append(f"{sim.collisions} collision(s)")
        if sim.geofence_violations:
            problems.append(f"{sim.geofence_violations} geofence violation(s)")
        lines = self.record_lines()
        if lines is None:
            problems.append("records cannot be read back")
        elif len(lines) != session.games_finished:
            problems.append(f"{len(lines)} record(s) for {session.games_finished} finished game(s)")
        if self.records.pending or self.records.dropped:
            problems.append(
                f"{len(self.records.pending)} unwritten, {self.records.dropped} dropped record(s)"
            )
        ended_cleanly = session.done and not rig.flight.any_flying()
        verdicts = []
        events = self.injector.events
        for run in self.injector.runs:
            why = list(problems)
            if not run.fired:
                why.append("never fired (its trigger did not come): it was not tried, so not survived")
            elif not run.observed:
                why.append(f"the defined behaviour was not observed ({run.detail})")
            end = run.ended_ns if run.ended_ns is not None else run.fired_ns
            later = end is not None and any(ev.t_ns > end for ev in events)
            if run.fired and not (later or ended_cleanly):
                why.append("the session neither kept playing nor ended cleanly")
            verdicts.append(
                FaultVerdict(
                    name=run.name,
                    fired=run.fired,
                    observed=run.observed,
                    survived=not why,
                    detail=run.detail,
                    why_not=why,
                    fired_s=None if run.fired_ns is None else round(run.fired_ns / 1e9, 2),
                )
            )
        armed = {run.name for run in self.injector.runs}
        for name in self.injector.names:
            if name not in armed:  # the run ended before this fault's turn came
                verdicts.append(
                    FaultVerdict(
                        name=name,
                        fired=False,
                        observed=False,
                        survived=False,
                        detail="",
                        why_not=[*problems, "never armed: the run ended before its turn (play more games)"],
                    )
                )
        return verdicts


def build_faulted_world(
    options: SimOptions,
    names: Sequence[str],
    *,
    records: RecordsPort | None = None,
    extra_cues: Sequence[CuePort] = (),
    on_event: SessionHook | None = None,
    operator_sink: Callable[[str], None] | None = None,
    realtime: bool = False,
    fault_gap_s: tuple[float, float] = (2.0, 8.0),
    repeat_faults: bool = False,
) -> FaultedWorld:
    """The simulated rig with the kiosk's guards, resilient records and the fault injector."""
    from swarmplay_rt.adapters.camera_sim import SimCamera
    from swarmplay_rt.app import build_sim_world, sim_clock
    from swarmplay_rt.vision.reader import BoardReader

    injector = FaultInjector(names, int(options.seed), first_arm_s=fault_gap_s, repeat=repeat_faults)
    operator = OperatorLog(sink=operator_sink)
    # The clock comes first: the resilient records stamp their operator messages with it.
    clock = sim_clock(realtime=realtime)
    resilient = ResilientRecords(
        injector.wrap_records(records if records is not None else MemoryRecords()),
        operator=operator,
        now_ns=clock.now_ns,
    )
    guards = KioskGuards(operator)

    def hook(name: str, session: Session, match: Match) -> None:
        injector.on_event(name, session, match)
        if on_event is not None:
            on_event(name, session, match)

    rig = build_sim_world(options, records=resilient, clock=clock)
    if not isinstance(rig.camera, SimCamera):
        raise TypeError("a simulated rig renders its board with a SimCamera")
    rig.bind_guards(guards, BoardReader(rig.camera.calibration))  # its hand guard off the tick
    injector.attach(rig, operator)
    attendant = SimAttendant(rig, operator)
    rig.attach(
        cues=[injector, *extra_cues],
        on_event=hook,
        stages=[guards.stage_entry(), ("faults", injector.stage), ("attendant", attendant.stage)],
    )
    return FaultedWorld(
        rig=rig,
        injector=injector,
        guards=guards,
        operator=operator,
        records=resilient,
        attendant=attendant,
    )
