"""The fault injector: a loop stage that fires the chosen faults one after the other at seeded
times on the simulated rig, and collects the typed events their verdicts are judged by.

    injector = FaultInjector(names, seed)
    rig = build_sim_world(options, records=injector.wrap_records(records))
    injector.attach(rig, operator)
    rig.attach(cues=[injector], on_event=injector.on_event, stages=[("faults", injector.stage)])
    rig.run()

Faults are fired in sequence: fault k is armed a seeded 2-8 s after fault k-1 has ended (the first
a seeded 2-8 s into the run), and fires at the first tick after arming at which its trigger holds
(a drone in transit, the person's turn, a take-off, ...). Same seed, same faults at the same ticks.
Each fault is an object of `faults/kinds/` (its `fire` and `judge`); the injector only sequences them,
passes the mocap and camera outputs through, and merges the rig's typed events.
"""

from __future__ import annotations

import errno
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmplay_rt.events import Event
from swarmplay_rt.faults.catalogue import FAULTS
from swarmplay_rt.faults.kinds import FAULT_CLASSES, Fault
from swarmplay_rt.match.config import Phase
from swarmplay_rt.match.flight_port import DronePhase
from swarmplay_rt.ports import CameraFrame, Cue, MocapFrame, RecordsPort
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.units import NS_PER_MS as MS
from swarmplay_rt.units import NS_PER_S


@dataclass(slots=True)
class FaultRun:
    """One fault's life: when it was armed, fired and ended, and its verdict."""

    name: str
    arm_ns: int
    fired_ns: int | None = None
    ended_ns: int | None = None
    observed: bool = False
    detail: str = ""
    drone: int | None = None  # 0-based drone concerned, when one is
    cell: int | None = None

    @property
    def fired(self) -> bool:
        return self.fired_ns is not None


if TYPE_CHECKING:
    from swarmplay_rt.app.rig import Rig
    from swarmplay_rt.match.durable import OperatorLog
    from swarmplay_rt.match.match import Match
    from swarmplay_rt.match.session import Session
    from swarmplay_rt.rt.loop import Tick
    from swarmplay_rt.sim import SwarmSim
    from swarmplay_rt.sim.human import PhysicalBoard


class DiskFullRecords:
    """RecordsPort wrapper: while `failures_left` > 0 every append raises OSError(ENOSPC)."""

    def __init__(self, inner: RecordsPort) -> None:
        self.inner = inner
        self.failures_left = 0
        self.raised = 0

    def append(self, record: dict[str, Any]) -> None:
        if self.failures_left > 0:
            self.failures_left -= 1
            self.raised += 1
            raise OSError(errno.ENOSPC, "No space left on device")
        self.inner.append(record)

    def close(self) -> None:
        self.inner.close()


class _Tap:
    """New entries of a bounded ring of events owned by someone else (by identity of the last)."""

    def __init__(self, ring: deque[Event]) -> None:
        self.ring = ring
        self.last: Event | None = None

    def fresh(self) -> list[Event]:
        ring = self.ring
        if not ring or ring[-1] is self.last:
            return []
        out = []
        for ev in reversed(ring):
            if ev is self.last:
                break
            out.append(ev)
        self.last = ring[-1]
        out.reverse()
        return out


class FaultInjector:
    """Fires `names` (catalogue names) on the simulated rig; a loop stage, a cue sink, an event hook."""

    def __init__(
        self,
        names: Sequence[str],
        seed: int,
        *,
        first_arm_s: tuple[float, float] = (2.0, 8.0),
        repeat: bool = False,
        resume_after_stop: bool = True,
    ) -> None:
        """repeat: start the list again once it is done (soaks), leaving out faults that end the
        session. resume_after_stop: after the stop fault, play on as a restarted kiosk does."""
        for name in names:
            if name not in FAULTS or name not in FAULT_CLASSES:
                raise ValueError(f"unknown fault {name!r}")
        self.names = tuple(names)
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xFA17]))
        self._gap_s = first_arm_s
        self.runs: list[FaultRun] = []
        self.faults: list[Fault] = []
        self._queue = list(self.names)
        self._current: Fault | None = None
        self._next_arm_ns = self._gap_ns()
        self._rig: Rig | None = None
        self.disk: DiskFullRecords | None = None
        self.repeat = repeat
        self.resume_after_stop = resume_after_stop
        # Every typed event of the rig, merged in arrival order; bounded (a soak runs for hours,
        # and a verdict looks back one fault at a time).
        self.events: deque[Event] = deque(maxlen=2048)
        self._taps: list[_Tap] = []
        self.last_coming: Cue | None = None  # the latest "drone coming" cue (take-off faults)
        # What the faults set to pass the mocap and camera outputs through:
        self.frame_hook: Callable[[MocapFrame], MocapFrame] | None = None
        self.camera_mode: str | None = None  # None, "none" (no frames) or "black"
        self.slow_requests = 0  # camera requests still to take 25 ms each
        self._black_seq = 1 << 40
        self._black: CameraFrame | None = None
        self._mocap_latest: Callable[[], MocapFrame | None] | None = None

    # -- wiring ------------------------------------------------------------------------------

    def wrap_records(self, records: RecordsPort) -> DiskFullRecords:
        self.disk = DiskFullRecords(records)
        return self.disk

    def attach(self, rig: Rig, operator: OperatorLog | None = None) -> None:
        """Bind to the built simulated rig; the simulated mocap's and camera's outputs pass through
        here, and the typed events of flight, session and the operator channel are merged."""
        if rig.sim is None or rig.board is None or not isinstance(rig.clock, SimClock):
            raise ValueError("faults are injected into a simulated rig only (build_sim_world)")
        self._rig = rig
        self.sim: SwarmSim = rig.sim
        self.board: PhysicalBoard = rig.board
        self.clock: SimClock = rig.clock
        # The injector sits between the simulated adapters and the loop's stages, which call the
        # adapters' methods: those methods are replaced on the instances (and restored by nothing:
        # a faulted rig is thrown away after its run).
        mocap = rig.sim.mocap
        self._mocap_latest = mocap.latest
        mocap.latest = self._latest_frame  # type: ignore[method-assign]
        camera = rig.camera
        self._camera_request = camera.request
        self._camera_latest = camera.latest
        camera.request = self._request_frame  # type: ignore[method-assign]
        camera.latest = self._latest_camera_frame  # type: ignore[method-assign]
        rings = [rig.flight.events, rig.session.events]
        if operator is not None:
            rings.append(operator.events)
        self._taps = [_Tap(ring) for ring in rings]

    @property
    def rig(self) -> Rig:
        """The rig faults are fired on (once attached)."""
        if self._rig is None:
            raise RuntimeError("the fault injector is not attached to a rig")
        return self._rig

    @property
    def now_ns(self) -> int:
        return self.clock.now_ns()

    def _gap_ns(self) -> int:
        lo, hi = self._gap_s
        return round(float(self.rng.uniform(lo, hi)) * NS_PER_S)

    # -- the hooks the rig calls -------------------------------------------------------------

    def cue(self, cue: Cue) -> None:
        if cue.kind == "drone_coming":
            self.last_coming = cue

    def on_event(self, name: str, session: Session, match: Match) -> None:
        """The session's hook (kept for the wiring; verdicts read the typed events)."""

    def stage(self, tick: Tick) -> None:
        t = int(tick.start_ns)
        self._collect_events()
        fault = self._current
        if fault is None:
            if not self._queue and self.repeat:
                self._queue = [n for n in self.names if not FAULTS[n].ends_session]
            if not self._queue or t < self._next_arm_ns:
                return
            run = FaultRun(self._queue.pop(0), arm_ns=t)
            fault = self._current = FAULT_CLASSES[run.name](self, run)
            self.runs.append(run)
            self.faults.append(fault)
        run = fault.run
        if not run.fired:
            if fault.fire(t):
                run.fired_ns = t
            return
        fault.step(t)
        verdict = fault.judge(t)
        if verdict is None and t - fault.fired_ns > fault.observe_ns:
            verdict = (
                False,
                f"its defined behaviour did not show within {fault.observe_ns / NS_PER_S:.0f} s",
            )
        if verdict is not None:
            run.observed, run.detail = bool(verdict[0]), verdict[1]
            self._end(fault, t)

    def final_check(self) -> None:
        """Verdicts that can only be given once the records are closed (retried one last time)."""
        self._collect_events()
        for fault in self.faults:
            if fault.run.fired:
                verdict = fault.final_judge()
                if verdict is not None:
                    fault.run.observed, fault.run.detail = bool(verdict[0]), verdict[1]

    def finish(self) -> None:
        """After the run: judge what is still on (the run is over), then undo it."""
        self._collect_events()
        fault = self._current
        if fault is not None and fault.run.fired and fault.run.ended_ns is None:
            verdict = fault.judge(self.now_ns)
            if verdict is not None:
                fault.run.observed, fault.run.detail = bool(verdict[0]), verdict[1]
            else:
                fault.run.detail = "the run ended before its defined behaviour could show"
            self._end(fault, self.now_ns)
        elif fault is not None:
            fault.release()

    # -- what the faults use -----------------------------------------------------------------

    def _collect_events(self) -> None:
        if self._rig is None:
            return
        fresh: list[Event] = []
        for tap in self._taps:
            fresh.extend(tap.fresh())
        fresh.sort(key=lambda ev: ev.t_ns)  # stable: within a tick, flight before match
        self.events.extend(fresh)

    def phase(self, d: int) -> DronePhase:
        return self.rig.flight.phase(d)

    def drone_in(self, *phases: DronePhase, over_board: bool = False, off_cell_m: float = 0.0) -> int | None:
        """A drone on its way to a cell in one of `phases` (over_board: above the board, so that a
        landing in place puts it on the board, clear of the pads and their neighbours; off_cell_m:
        at least this far from its goal cell's centre, so that it does not land on its own cell)."""
        flight = self.rig.flight
        arena = self.rig.arena
        for d in range(flight.n):
            cell = flight.goal_cell[d]
            if self.phase(d) not in phases or cell is None:
                continue
            xy = flight.est.pos_m[d, :2]
            if over_board and not bool(
                np.all(np.abs(xy - arena.board_center_m) <= arena.board_size_m / 2.0 - 0.1)
            ):
                continue
            if off_cell_m > 0.0 and float(np.hypot(*(xy - arena.cell_center(cell)[:2]))) < off_cell_m:
                continue
            return d
        return None

    def match_phase(self) -> Phase | None:
        match = self.rig.session.match
        return None if match is None else match.phase

    def _end(self, fault: Fault, t: int) -> None:
        fault.release()
        self.frame_hook = None
        self.camera_mode = None
        self.slow_requests = 0
        fault.run.ended_ns = t
        self._current = None
        self._next_arm_ns = t + self._gap_ns()

    # -- the mocap and camera pass-throughs --------------------------------------------------

    def _latest_frame(self) -> MocapFrame | None:
        assert self._mocap_latest is not None
        frame = self._mocap_latest()
        if frame is None or self.frame_hook is None:
            return frame
        return self.frame_hook(frame)

    def _request_frame(self) -> None:
        if self.camera_mode == "none":
            return
        if self.camera_mode == "black":
            self._black_seq += 1
            image = np.zeros((240, 320, 3), dtype=np.uint8)
            self._black = CameraFrame(timestamp_ns=self.now_ns, seq=self._black_seq, image=image)
            return
        self._camera_request()
        if self.slow_requests > 0:
            self.slow_requests -= 1
            self.clock.advance(25 * MS)  # the turn-boundary work took 25 ms

    def _latest_camera_frame(self) -> CameraFrame | None:
        if self.camera_mode == "none":
            return None
        if self.camera_mode == "black":
            return self._black
        return self._camera_latest()
