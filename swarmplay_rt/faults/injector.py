"""The fault injector: a loop stage that fires the chosen faults one after the other at seeded
times on the simulated rig, and watches for each fault's defined safe behaviour.

    injector = FaultInjector(names, seed)
    rig = build_sim_world(options, records=injector.wrap_records(records),
                          extra_cues=[injector], on_event=injector.on_event,
                          extra_stages=[..., ("faults", injector.stage)])
    injector.attach(rig)
    rig.run()
    report = judge(rig, injector, records_lines)

Faults are fired in sequence: fault k is armed a seeded 2-8 s after fault k-1 has ended (the first
a seeded 2-8 s into the run), and fires at the first tick after arming at which its trigger holds
(a drone in transit, the person's turn, a take-off, ...). Same seed, same faults at the same ticks.
"""

from __future__ import annotations

import errno
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.faults.catalogue import FAULTS
from swarmplay_rt.game import board as rules
from swarmplay_rt.ports import CameraFrame, Cue, MocapFrame
from swarmplay_rt.units import NS_PER_MS as MS
from swarmplay_rt.units import NS_PER_S

OBSERVE_NS = 20 * NS_PER_S  # the defined behaviour must show within this of the fault firing
LOW_BATTERY_V = 3.6


@dataclass(slots=True)
class FaultRun:
    """One fault's life: when it was armed, fired and ended, and what was observed."""

    name: str
    arm_ns: int
    fired_ns: int | None = None
    ended_ns: int | None = None
    observed: bool = False
    detail: str = ""
    drone: int | None = None  # 0-based drone concerned, when one is
    cell: int | None = None
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def fired(self) -> bool:
        return self.fired_ns is not None


class DiskFullRecords:
    """RecordsPort wrapper: while `failures_left` > 0 every append raises OSError(ENOSPC)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.failures_left = 0
        self.raised = 0

    def append(self, record: Any) -> None:
        if self.failures_left > 0:
            self.failures_left -= 1
            self.raised += 1
            raise OSError(errno.ENOSPC, "No space left on device")
        self.inner.append(record)

    def close(self) -> None:
        self.inner.close()


class FaultInjector:
    """Fires `names` (catalogue names) on the simulated rig; a loop stage, a cue sink, an event hook."""

    def __init__(
        self,
        names: Sequence[str],
        seed: int,
        *,
        first_arm_s: tuple[float, float] = (2.0, 8.0),
        repeat: bool = False,
    ) -> None:
        """repeat: start the list again once it is done (soaks), leaving out faults that end the session."""
        for name in names:
            if name not in FAULTS:
                raise ValueError(f"unknown fault {name!r}")
        self.names = tuple(names)
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xFA17]))
        self._gap_s = first_arm_s
        self.runs: list[FaultRun] = []
        self._queue = list(self.names)
        self._current: FaultRun | None = None
        self._next_arm_ns = self._gap_ns()
        self.rig: Any = None
        self.disk: DiskFullRecords | None = None
        # Bounded: a soak runs for hours; verdicts look back one fault at a time.
        self.cues: deque[Cue] = deque(maxlen=64)
        self.events: deque[tuple[int, str]] = deque(maxlen=256)
        self._last_flight_event: Any = None
        self.flight_events: deque[Event] = deque(maxlen=512)
        self.repeat = repeat
        self._restore: list[Callable[[], None]] = []
        self._black_seq = 1 << 40
        self._mocap_latest: Callable[[], MocapFrame | None] | None = None
        self._frame_hook: Callable[[MocapFrame], MocapFrame] | None = None
        self._camera_mode: str | None = None
        self._slow_requests = 0

    # -- wiring ------------------------------------------------------------------------------

    def wrap_records(self, records: Any) -> Any:
        self.disk = DiskFullRecords(records)
        return self.disk

    def attach(self, rig: Any) -> None:
        """Bind to the built rig; the simulated mocap's and camera's outputs pass through here."""
        self.rig = rig
        mocap = rig.sim.mocap
        self._mocap_latest = mocap.latest
        mocap.latest = self._latest_frame
        camera = rig.camera
        self._camera_request = camera.request
        self._camera_latest = camera.latest
        camera.request = self._request_frame
        camera.latest = self._latest_camera_frame

    @property
    def now_ns(self) -> int:
        return int(self.rig.clock.now_ns())

    def _gap_ns(self) -> int:
        lo, hi = self._gap_s
        return round(float(self.rng.uniform(lo, hi)) * NS_PER_S)

    # -- the hooks the rig calls -------------------------------------------------------------

    def cue(self, cue: Cue) -> None:
        self.cues.append(cue)
        run = self._current
        if run is not None and run.fired and cue.kind == "fix_board":
            run.data.setdefault("fix_cue_ns", cue.t_ns)
        if run is not None and cue.kind == "your_turn" and "fix_cue_ns" in run.data:
            run.data.setdefault("resumed_ns", cue.t_ns)
        if run is not None and run.name == "takeoff_failure" and not run.fired and cue.kind == "drone_coming":
            run.data["coming"] = (cue.drone, cue.cell)

    def on_event(self, name: str, session: Any, match: Any) -> None:
        self.events.append((self.now_ns if self.rig is not None else 0, name))
        run = self._current
        if run is not None and run.fired and name == "drone_move" and match.moves:
            run.data.setdefault("next_move_drone", (match.moves[-1].drone or 0) - 1)

    def stage(self, tick: Any) -> None:
        t = int(tick.start_ns)
        self._collect_flight_events()
        run = self._current
        if run is None:
            if not self._queue and self.repeat:
                self._queue = [n for n in self.names if not FAULTS[n].ends_session]
            if not self._queue or t < self._next_arm_ns:
                return
            run = self._current = FaultRun(self._queue.pop(0), arm_ns=t)
            self.runs.append(run)
        if not run.fired:
            if self._try_fire(run, t):
                run.fired_ns = t
        else:
            self._step(run, t)
            if run.ended_ns is None and t - run.fired_ns > OBSERVE_NS:
                self._end(run, t)  # gave up waiting: whatever was seen is the verdict
        if run.ended_ns is not None:
            keep = {k: run.data[k] for k in ("failures_before",) if k in run.data}
            run.data = keep  # the verdict is given: drop the working state
            self._current = None
            self._next_arm_ns = t + self._gap_ns()

    def final_check(self) -> None:
        """Verdicts that can only be given once the records are closed (retried one last time)."""
        resilient = self._resilient()
        for run in self.runs:
            if run.name == "records_disk_full" and run.fired and not run.observed and resilient is not None:
                failures = resilient.failures - run.data["failures_before"]
                ok = failures >= 1 and not resilient.pending and resilient.dropped == 0
                run.observed = ok
                run.detail = f"{failures} failed write(s); written at the last retry: {ok}"

    def finish(self) -> None:
        """After the run: undo whatever is still applied."""
        for undo in self._restore:
            undo()
        self._restore.clear()
        run = self._current
        if run is not None and run.fired and run.ended_ns is None:
            if run.name == "sigterm_in_flight":
                self._judge_stop(run, self.now_ns)
            run.ended_ns = self.now_ns

    # -- helpers -----------------------------------------------------------------------------

    def _collect_flight_events(self) -> None:
        events = self.rig.flight.events
        if not events or events[-1] is self._last_flight_event:
            return
        fresh = []
        for ev in reversed(events):
            if ev is self._last_flight_event:
                break
            fresh.append(ev)
        self._last_flight_event = events[-1]
        self.flight_events.extend(reversed(fresh))

    def _saw(self, run: FaultRun, drone: int | None, kind: EventKind) -> bool:
        t0 = run.fired_ns or 0
        return any(
            ev.t_ns >= t0 and (drone is None or ev.drone == drone) and ev.kind is kind
            for ev in self.flight_events
        )

    def _phase(self, d: int) -> str:
        return str(self.rig.flight.phase(d).value)

    def _drone_in(self, *phases: str, over_board: bool = False) -> int | None:
        """A drone on its way to a cell in one of `phases` (over_board: above the board, so that a
        landing in place puts it on the board, clear of the pads and their neighbours)."""
        flight = self.rig.flight
        arena = self.rig.arena
        for d in range(flight.n):
            if self._phase(d) in phases and flight.goal_cell[d] is not None:
                if over_board:
                    xy = flight.est.pos_m[d, :2] - arena.board_center_m
                    if not bool(np.all(np.abs(xy) <= arena.board_size_m / 2.0 - 0.1)):
                        continue
                return d
        return None

    def _match_phase(self) -> str | None:
        match = self.rig.session.match
        return None if match is None else str(match.phase.value)

    def _end(self, run: FaultRun, t: int) -> None:
        for undo in self._restore:
            undo()
        self._restore.clear()
        self._frame_hook = None
        self._camera_mode = None
        self._slow_requests = 0
        if "undo" in run.data and "undone" not in run.data:
            self._undo_board(run)
            run.data["undone"] = t
        if run.name.startswith("hand_") and self.rig.board.hand_cell == run.cell:
            self.rig.board.hand_cell = None
        run.ended_ns = t

    # -- the mocap and camera pass-throughs --------------------------------------------------

    def _latest_frame(self) -> MocapFrame | None:
        assert self._mocap_latest is not None
        frame = self._mocap_latest()
        if frame is None or self._frame_hook is None:
            return frame
        return self._frame_hook(frame)

    def _request_frame(self) -> None:
        if self._camera_mode == "none":
            return
        if self._camera_mode == "black":
            self._black_seq += 1
            image = np.zeros((240, 320, 3), dtype=np.uint8)
            self._black = CameraFrame(timestamp_ns=self.now_ns, seq=self._black_seq, image=image)
            return
        self._camera_request()
        if self._slow_requests > 0:
            self._slow_requests -= 1
            self.rig.clock.advance(25 * MS)  # the turn-boundary work took 25 ms

    def _latest_camera_frame(self) -> CameraFrame | None:
        if self._camera_mode == "none":
            return None
        if self._camera_mode == "black":
            return self._black
        return self._camera_latest()

    # -- firing ------------------------------------------------------------------------------

    def _try_fire(self, run: FaultRun, t: int) -> bool:
        rig = self.rig
        sim = rig.sim
        name = run.name
        if name in ("mocap_dropout_one", "mocap_dropout_all", "mocap_lost_one"):
            d = self._drone_in("transit", over_board=name == "mocap_lost_one")
            if d is None:
                return False
            run.drone = d
            blocked = sim.mocap.blocked
            if name == "mocap_dropout_all":
                blocked[:] = True
            else:
                blocked[d] = True
            run.data["until"] = t + (800 if name == "mocap_lost_one" else 200) * MS
            self._restore.append(lambda: blocked.__setitem__(slice(None), False))
            return True
        if name in ("mocap_outlier", "mocap_nan"):
            d = self._drone_in("transit")
            if d is None:
                return False
            run.drone = d
            run.data["frames_left"] = 3 if name == "mocap_outlier" else 15
            run.data["rejected_before"] = int(rig.flight.est.outliers_rejected)
            run.data["errors_before"] = int(rig.flight.internal_errors)
            run.data["last_seq"] = None
            self._frame_hook = lambda frame: self._corrupt(run, frame)
            return True
        if name == "radio_link_lost":
            d = self._drone_in("transit", over_board=True)
            if d is None:
                return False
            run.drone = d
            link = sim.radio.link_up
            link[d] = False
            run.data["until"] = t + 400 * MS
            self._restore.append(lambda: link.__setitem__(d, True))
            return True
        if name == "battery_low":
            return self._fire_battery_low(run)
        if name == "takeoff_failure":
            coming = run.data.get("coming")
            if coming is None or coming[0] is None:
                return False
            d = int(coming[0]) - 1
            if self._phase(d) not in ("waiting", "taking_off"):
                run.data.pop("coming")
                return False
            run.drone, run.cell = d, coming[1]
            stopped = sim.physics.estopped
            stopped[d] = True  # the motors do not spin
            self._restore.append(lambda: stopped.__setitem__(d, False))
            return True
        if name in ("camera_no_frames", "camera_black"):
            if self._match_phase() != "human_turn":
                return False
            self._camera_mode = "none" if name == "camera_no_frames" else "black"
            run.data["until"] = t + 3 * NS_PER_S
            run.data["alarms_before"] = self._watchdog_alarms()
            return True
        if name in ("hand_during_takeoff", "hand_during_descent"):
            phase = "taking_off" if name == "hand_during_takeoff" else "descending"
            d = self._drone_in(phase)
            if d is None:
                return False
            run.drone, run.cell = d, rig.flight.goal_cell[d]
            rig.board.hand_cell = run.cell
            run.data["until"] = t + (3000 if phase == "taking_off" else 1500) * MS
            run.data["holds_before"] = self._guard_holds()
            return True
        if name in ("illegal_occupied", "illegal_two_cards", "card_removed", "card_moved"):
            return self._fire_board(run)
        if name == "slow_turn_work":
            if self._match_phase() != "human_turn":
                return False
            run.data["overruns_before"] = int(rig.loop.stats.overruns)
            self._slow_requests = 5
            return True
        if name == "records_disk_full":
            if self.disk is None:
                return False
            self.disk.failures_left = 2
            run.data["failures_before"] = self._records_failures()
            return True
        if name == "sigterm_in_flight":
            d = self._drone_in("transit")
            if d is None:
                return False
            run.drone = d
            rig.session.request_stop()
            return True
        raise AssertionError(name)

    def _corrupt(self, run: FaultRun, frame: MocapFrame) -> MocapFrame:
        if run.data["frames_left"] <= 0:
            return frame
        if run.data["last_seq"] != frame.seq:
            run.data["last_seq"] = frame.seq
            run.data["frames_left"] -= 1
        d = run.drone
        pos = frame.positions_m.copy()
        quat = frame.quaternions_xyzw.copy()
        seen = frame.seen.copy()
        if run.name == "mocap_outlier":
            pos[d, 0] += 0.25
        else:
            pos[d] = np.nan
            quat[d] = np.nan
            seen[d] = True  # a broken source that claims to see the body
        return MocapFrame(
            timestamp_ns=frame.timestamp_ns, seq=frame.seq, positions_m=pos, quaternions_xyzw=quat, seen=seen
        )

    def _fire_battery_low(self, run: FaultRun) -> bool:
        rig = self.rig
        match = rig.session.match
        if match is None or str(match.phase.value) != "human_turn":
            return False
        flight = rig.flight
        legal = rules.legal_cells(match.code)
        if len(legal) < 2:
            return False
        picks = [flight.choose_drone_for_cell(c) for c in legal]
        picks = [int(d) for d in picks if d is not None]
        idle = [d for d in range(flight.n) if self._phase(d) == "on_pad"]
        moves_left = (len(legal) + 1) // 2
        if not picks or len(idle) - 1 < moves_left:
            return False
        low = [max(sorted(set(picks)), key=picks.count)]  # the drone next in line for most cells
        battery = rig.sim.battery_v
        battery[low] = LOW_BATTERY_V
        run.data["low"] = low
        return True

    def _fire_board(self, run: FaultRun) -> bool:
        rig = self.rig
        match = rig.session.match
        board = rig.board
        if match is None or str(match.phase.value) != "human_turn" or board.hand_cell is not None:
            return False
        if rig.human is not None and rig.human.busy:
            return False
        believed = match.board
        drones = [c for c in range(1, 10) if believed[c - 1] == 1]
        cards = [c for c in range(1, 10) if believed[c - 1] == -1 and c in board.cards]
        free = [c for c in range(1, 10) if believed[c - 1] == 0 and c not in board.cards]
        name = run.name
        if name == "illegal_occupied":
            if not drones:
                return False
            c = drones[int(self.rng.integers(len(drones)))]
            board.cards[c] = (0.0, 0.0, 0.0)
            run.data["undo"] = [("remove", c)]
        elif name == "illegal_two_cards":
            if len(free) < 3:
                return False
            a, b = (int(x) for x in self.rng.choice(free, size=2, replace=False))
            board.cards[a] = (0.0, 0.0, 0.0)
            board.cards[b] = (0.0, 0.0, 0.0)
            run.data["undo"] = [("remove", a), ("remove", b)]
        else:
            if not cards or (name == "card_moved" and len(free) < 2):
                return False
            c = cards[int(self.rng.integers(len(cards)))]
            placed = board.cards.pop(c)
            run.data["undo"] = [("put", c, placed)]
            if name == "card_moved":
                f = free[int(self.rng.integers(len(free)))]
                board.cards[f] = placed
                run.data["undo"].append(("remove", f))
        run.cell = run.data["undo"][0][1]
        return True

    # -- while a fault is on -----------------------------------------------------------------

    def _step(self, run: FaultRun, t: int) -> None:
        name = run.name
        rig = self.rig
        d = run.drone
        until = run.data.get("until")
        if until is not None and t >= until and not run.data.get("released"):
            run.data["released"] = t
            for undo in self._restore:
                undo()
            self._restore.clear()
            self._camera_mode = None
            if name.startswith("hand_") and rig.board.hand_cell == run.cell:
                rig.board.hand_cell = None
        released = run.data.get("released")
        if name in ("mocap_dropout_one", "mocap_dropout_all", "mocap_nan"):
            if name == "mocap_nan" and run.data["frames_left"] <= 0 and released is None:
                run.data["released"] = released = t
                self._frame_hook = None
            if released is not None and self._saw(run, d, EventKind.HOLD_POSE):
                ok = int(rig.flight.internal_errors) == run.data.get(
                    "errors_before", rig.flight.internal_errors
                )
                self._finish(run, t, ok, f"drone {d + 1} held on its prediction and carried on")
            elif released is not None and t - released > 2 * NS_PER_S:
                self._finish(run, t, False, f"drone {d + 1} did not hold")
        elif name == "mocap_outlier":
            if run.data["frames_left"] <= 0:
                rejected = int(rig.flight.est.outliers_rejected) - run.data["rejected_before"]
                self._finish(run, t, rejected >= 3, f"{rejected} outlier frame(s) gated out")
        elif name in ("mocap_lost_one", "radio_link_lost"):
            lost = name == "mocap_lost_one"
            kind = EventKind.POSE_LOST_BLIND if lost else EventKind.LINK_LOST_LAND
            words = "pose lost: landing blind" if lost else "link lost: landing in place"
            if released is not None and self._phase(d) in ("down", "landed", "on_pad", "returning"):
                run.data.setdefault("grounded_ns", t)
            if "grounded_ns" in run.data:
                nxt = run.data.get("next_move_drone")
                if nxt is not None or self._match_phase() != "drone_turn":
                    # The move is made by a spare, or by the drone itself if it came down on its cell.
                    ok = self._saw(run, d, kind) and nxt is not None
                    if nxt is None:
                        flew = "nobody made the move"
                    elif nxt == d:
                        flew = "it came down on its own cell, which counts as the move"
                    else:
                        flew = f"the move was flown by drone {nxt + 1}"
                    self._finish(run, t, ok, f"drone {d + 1}: {words}; {flew}")
        elif name == "battery_low":
            nxt = run.data.get("next_move_drone")
            if nxt is not None:
                low = run.data["low"]
                self._finish(
                    run,
                    t,
                    nxt not in low,
                    f"drone {', '.join(str(x + 1) for x in low)} low; drone {nxt + 1} flew the move",
                )
            elif self._match_phase() in ("game_over", "returning", "clearing", None):
                self._finish(run, t, False, "no drone move after the batteries went low")
        elif name == "takeoff_failure":
            if self._phase(d) in ("on_pad", "down", "fault") and t - run.fired_ns > 100 * MS:
                aborted = any(a[1] == d for a in self._watchdog_aborts())
                for undo in self._restore:
                    undo()
                self._restore.clear()
                run.data.setdefault("released", t)
                run.observed = aborted
                run.detail = f"drone {d + 1} take-off aborted" if aborted else f"drone {d + 1} not aborted"
                nxt = run.data.get("next_move_drone")
                if nxt is not None or self._match_phase() != "drone_turn":
                    swapped = nxt is not None and nxt != d
                    self._finish(
                        run, t, aborted and swapped, run.detail + (", a spare flew" if swapped else "")
                    )
        elif name in ("camera_no_frames", "camera_black"):
            if released is not None:
                took_off = self._saw_between(run.fired_ns, released, EventKind.TAKE_OFF)
                alarmed = self._watchdog_alarms() > run.data["alarms_before"]
                self._finish(
                    run, t, not took_off and alarmed, f"take-offs in the outage: {took_off}, told: {alarmed}"
                )
        elif name in ("hand_during_takeoff", "hand_during_descent"):
            if released is not None:
                landed_at = self._landed_at(run, d)
                if landed_at is not None:
                    held = self._guard_holds() > run.data["holds_before"]
                    ok = held and landed_at >= released
                    self._finish(
                        run,
                        t,
                        ok,
                        f"held: {held}, landed {(landed_at - released) / 1e9:+.2f} s after the hand left",
                    )
        elif name in ("illegal_occupied", "illegal_two_cards", "card_removed", "card_moved"):
            fix = run.data.get("fix_cue_ns")
            if fix is not None and "undone" not in run.data and t - fix > 1 * NS_PER_S:
                self._undo_board(run)
                run.data["undone"] = t
            if "resumed_ns" in run.data:
                self._finish(run, t, True, "paused with a fix_board cue, resumed after the fix")
        elif name == "slow_turn_work":
            if self._slow_requests == 0 and "done_ns" not in run.data:
                run.data["done_ns"] = t  # the last slow tick's overrun is counted after its stages
            elif "done_ns" in run.data:
                overruns = int(rig.loop.stats.overruns) - run.data["overruns_before"]
                self._finish(run, t, overruns >= 5, f"{overruns} overrun(s) counted")
        elif name == "records_disk_full":
            failures = self._records_failures() - run.data["failures_before"]
            resilient = self._resilient()
            if failures >= 1 and resilient is not None and not resilient.pending:
                self._finish(run, t, resilient.dropped == 0, f"{failures} failed write(s), all written later")
        elif name == "sigterm_in_flight":
            self._judge_stop(run, t)

    def _judge_stop(self, run: FaultRun, t: int) -> None:
        rig = self.rig
        if rig.session.done:
            landed = not rig.flight.any_flying() and not bool(rig.sim.motors_on.any())
            match_outcomes = [r.get("outcome") for r in getattr(rig.records, "pending", ())]
            self._finish(
                run,
                t,
                landed,
                "every drone landed, motors off, the session ended"
                if landed
                else f"still flying at the end ({match_outcomes})",
            )

    def _finish(self, run: FaultRun, t: int, ok: bool, detail: str) -> None:
        run.observed = bool(ok)
        run.detail = detail
        self._end(run, t)

    def _undo_board(self, run: FaultRun) -> None:
        cards = self.rig.board.cards
        for step in run.data["undo"]:
            if step[0] == "remove":
                cards.pop(step[1], None)
            else:
                cards[step[1]] = step[2]

    def _saw_between(self, t0: int, t1: int, kind: EventKind) -> bool:
        return any(t0 <= ev.t_ns <= t1 and ev.kind is kind for ev in self.flight_events)

    def _landed_at(self, run: FaultRun, d: int) -> int | None:
        for ev in self.flight_events:
            if ev.drone == d and ev.t_ns >= (run.fired_ns or 0) and ev.kind is EventKind.LANDED_ON_CELL:
                return ev.t_ns
        return None

    def _stage_obj(self, kind: type) -> Any:
        return next((o for o in getattr(self.rig, "guards", ()) if isinstance(o, kind)), None)

    def _guard_holds(self) -> int:
        from swarmplay_rt.match.recovery import HandGuard

        guard = self._stage_obj(HandGuard)
        return guard.holds if guard is not None else 0

    def _watchdog_aborts(self) -> list[tuple[int, int]]:
        from swarmplay_rt.match.recovery import TakeoffWatchdog

        dog = self._stage_obj(TakeoffWatchdog)
        return dog.aborted if dog is not None else []

    def _watchdog_alarms(self) -> int:
        from swarmplay_rt.match.recovery import CameraWatchdog

        dog = self._stage_obj(CameraWatchdog)
        return dog.alarms if dog is not None else 0

    def _resilient(self) -> Any:
        records = self.rig.records
        return records if hasattr(records, "pending") else None

    def _records_failures(self) -> int:
        resilient = self._resilient()
        return resilient.failures if resilient is not None else 0
