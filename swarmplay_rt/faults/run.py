"""A simulated session with faults injected, and the verdict on each fault (see catalogue.py for
what "survived" means).

    session = build_faulted_world(options, names, records=JsonlRecords(path))
    session.rig.run()
    verdict = session.judge()          # FaultVerdicts: per fault and the totals
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from swarmplay_rt.events import EventKind
from swarmplay_rt.faults.injector import FaultInjector, _Tap
from swarmplay_rt.match.recovery import KioskGuards, OperatorLog, ResilientRecords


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

    def __init__(self, rig: Any, operator: OperatorLog) -> None:
        self._rig = rig
        self._taps = [_Tap(rig.session.events), _Tap(operator.events)]
        self.moves: list[int] = []

    def stage(self, tick: Any) -> None:
        for tap in self._taps:
            for ev in tap.fresh():
                if (
                    ev.kind is EventKind.CANNOT_FLY_HOME
                    and ev.drone >= 0
                    and not self._rig.flight.flying(ev.drone)
                ):
                    self._rig.sim.place_drone(ev.drone, self._rig.arena.pads_m[ev.drone, :2])
                    self.moves.append(ev.drone)


@dataclass
class FaultedWorld:
    rig: Any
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
        inner = getattr(inner, "inner", inner)
        if hasattr(inner, "lines"):
            return list(inner.lines)
        path = getattr(inner, "path", None)
        if path is None:
            return None
        from swarmplay_rt.match.records import load_records

        return [json.dumps(r) for r in load_records(path)]

    def judge(self) -> list[FaultVerdict]:
        """The verdict on every fault armed in the run. Call after the records are closed."""
        self.injector.final_check()
        rig = self.rig
        sim = rig.sim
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
    options: Any,
    names: Sequence[str],
    *,
    records: Any = None,
    extra_cues: Sequence[Any] = (),
    on_event: Any = None,
    operator_sink: Any = None,
    realtime: bool = False,
    fault_gap_s: tuple[float, float] = (2.0, 8.0),
    repeat_faults: bool = False,
) -> FaultedWorld:
    """The simulated rig with the kiosk's guards, resilient records and the fault injector."""
    from swarmplay_rt.app import build_sim_world
    from swarmplay_rt.match.records import MemoryRecords
    from swarmplay_rt.vision.reader import BoardReader

    injector = FaultInjector(names, int(options.seed), first_arm_s=fault_gap_s, repeat=repeat_faults)
    operator = OperatorLog(sink=operator_sink)
    clock_ref: list[Any] = []
    resilient = ResilientRecords(
        injector.wrap_records(records if records is not None else MemoryRecords()),
        operator=operator,
        now_ns=lambda: clock_ref[0].now_ns() if clock_ref else 0,
    )
    guards = KioskGuards(operator)

    def hook(name: str, session: Any, match: Any) -> None:
        injector.on_event(name, session, match)
        if on_event is not None:
            on_event(name, session, match)

    attendant_ref: list[SimAttendant] = []
    rig = build_sim_world(
        options,
        records=resilient,
        extra_cues=[injector, *extra_cues],
        on_event=hook,
        extra_stages=[
            guards.stage_entry(),
            ("faults", injector.stage),
            ("attendant", lambda tick: attendant_ref[0].stage(tick) if attendant_ref else None),
        ],
        realtime=realtime,
    )
    clock_ref.append(rig.clock)
    guards.bind(rig, BoardReader(rig.camera.calibration))
    injector.attach(rig, operator)
    attendant_ref.append(SimAttendant(rig, operator))
    return FaultedWorld(
        rig=rig,
        injector=injector,
        guards=guards,
        operator=operator,
        records=resilient,
        attendant=attendant_ref[0],
    )
