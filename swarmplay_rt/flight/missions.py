"""The mission phase machine: take-off, one trajectory step, the next segment, touchdown.

A flight is a list of trajectory segments (climb, transit, descent, touchdown) flown one after
the other by the drone's Ruckig follower. `MissionMachine` starts a scheduled flight when its
time comes, steps the follower once per tick, moves to the next segment, confirms the touchdown
from mocap and leaves the drone LANDED, ON_PAD or DOWN. It also carries the changes of plan the
supervisor and the commands ask for: hold in the air, replan from the current reference, land in
place, set down, fault.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from swarmplay_rt.events import EventKind
from swarmplay_rt.flight.estimation import Health, SwarmEstimator
from swarmplay_rt.flight.scheduling import Scheduler
from swarmplay_rt.flight.state import (
    HOLD_HAND,
    HOLD_KIND,
    HOLD_TEXT,
    MISSION_CELL,
    MISSION_HERE,
    MISSION_PAD,
    DronePhase,
    SwarmState,
)
from swarmplay_rt.flight.trajectory import (
    TOUCHDOWN_DEPTH_M,
    Segment,
    SegmentKind,
    TrajectoryFollower,
    descend_in_place_plan,
    limits_of,
    stopping_distance_m,
)

# Touchdown: this many frames at rest at the resting height confirm it.
CONFIRM_FRAMES = 3
# A touchdown not confirmed after this long, but within this of the resting height, counts as landed.
TOUCHDOWN_TIMEOUT_NS = 3_000_000_000
TOUCHDOWN_TIMEOUT_HEIGHT_M = 0.015
# The touchdown starts once the drone is this close to its spot horizontally (metres) and this
# slow (m/s); after TOUCHDOWN_ALIGN_TIMEOUT_NS it starts anyway. (8 mm: the horizontal integrator
# of flight/control.py takes trim out within a fraction of a second.)
TOUCHDOWN_ALIGN_M = 0.008
TOUCHDOWN_ALIGN_SPEED_M_S = 0.05
TOUCHDOWN_ALIGN_TIMEOUT_NS = 1_500_000_000
# A drone on the surface: below its resting height plus this, slower than LANDED_SPEED_M_S.
LANDED_HEIGHT_M = 0.01
# Pushed this far off the spot (metres) during the touchdown, or drifting so that it would be
# there TOUCHDOWN_DRIFT_AHEAD_S later, while still this high above the resting height: the
# descent stops where it is (it does not climb back) and goes on once aligned again. Below that
# height it is committed: the last 2.5 cm take about 0.1 s, in which a draft's turbulence moves a
# drone a few millimetres (a whole touchdown of 0.3 s: about 1 cm at 0.5 m/s^2). Above
# TOUCHDOWN_ALIGN_M plus the drift a slow drone may have, so an aligned start is not stopped.
TOUCHDOWN_ABORT_M = 0.012
TOUCHDOWN_COMMIT_M = 0.025
TOUCHDOWN_DRIFT_AHEAD_S = 0.15
# The drift's line (metres) lies further out: a touchdown flowing on from its descent starts
# within TOUCHDOWN_ALIGN_M at up to TOUCHDOWN_ALIGN_SPEED_M_S, which may carry it to 8 + 7.5 mm
# 0.15 s ahead; at 12 mm 11 of the 38 touchdowns of demo --seed 11 stopped at once (0.6 s each).
TOUCHDOWN_DRIFT_ABORT_M = 0.014
MAX_REALIGNS = 4
# A drone pushed this far (metres, horizontally) off its reference while it descends, lower than
# PUSHED_CLIMB_M above the touchdown height: it is stopped where it is, climbs there, and comes
# back over its spot before it descends again. A 1 m/s gust moves a drone 15-25 cm before the
# tilt limit stops it; flown back at the height it was pushed to, low over a neighbouring pad, it
# passed within the collision radius of the drone resting there.
PUSHED_OFF_M = 0.06
PUSHED_CLIMB_M = 0.15
# At most this many climbs clear per flight (counted apart from the touchdown's stops: a drone
# that had used those up landed where the next gust took it, 28 cm off its cell).
MAX_PUSHES = 4
LANDED_SPEED_M_S = 0.08
# The horizontal velocity the touchdown decisions judge (over the spot and slow, the drift ahead,
# at rest) is the estimate's, low-passed with this time constant (seconds) while the drone
# descends: at 2 mm of mocap noise the estimate's own horizontal velocity scatters by 5-9 cm/s
# from frame to frame, so a drone at rest over its spot was taken to drift 14 mm off within
# 0.15 s, stopped its touchdown three times and answered 2 s later (`--disturb mocap_noise_mm=2`).
# 50 ms cut that scatter to a third and lag a real drift by less than the 0.15 s looked ahead.
TOUCHDOWN_VXY_TAU_S = 0.05

# A blended climb counts as transit once the reference is this close below the transit altitude.
CLIMBED_M = 0.05
# A take-off goes on to its transit, and a blended one hands over to its descent, only once the
# drone itself (its estimate) is this close below the climb's altitude: a drone that never rose
# stays TAKING_OFF, where the take-off watchdog (match/recovery.py) aborts it, however quick the
# climb's reference is.
CLIMB_SEEN_M = 0.1

_SEGMENT_PHASE = {
    SegmentKind.CLIMB: DronePhase.TAKING_OFF,
    SegmentKind.TRANSIT: DronePhase.TRANSIT,
    SegmentKind.DESCENT: DronePhase.DESCENDING,
    SegmentKind.TOUCHDOWN: DronePhase.DESCENDING,
}


_DOWN = (SegmentKind.DESCENT, SegmentKind.TOUCHDOWN)


class MissionMachine:
    def __init__(
        self,
        state: SwarmState,
        est: SwarmEstimator,
        *,
        traj: TrajectoryFollower,
        scheduler: Scheduler,
        period_s: float,
    ) -> None:
        self.s = state
        self.est = est
        self.traj = traj
        self.scheduler = scheduler
        self.period_s = period_s
        self._realigns = [0] * state.n  # touchdowns started again in this flight
        # Climbing straight up after a push off its descent (PUSHED_OFF), until that climb ends:
        # the lateral return and the descent after it are flown under the separation guard.
        self.recovering = [False] * state.n
        # Coming back over its spot and down after that climb, until its touchdown starts.
        self.coming_back = [False] * state.n
        self._pushes = [0] * state.n  # climbs clear in this flight
        # The low-passed horizontal velocity of each descending drone (m/s; None: not descending).
        self._vxy: list[tuple[float, float] | None] = [None] * state.n
        self._vxy_alpha = min(1.0, period_s / TOUCHDOWN_VXY_TAU_S)

    # ------------------------------------------------------------------------------------------
    # Grounded drones

    def grounded_step(self, i: int, t_ns: int, health: int) -> None:
        s = self.s
        ph = s.phase[i]
        if ph is DronePhase.WAITING:
            self._try_take_off(i, t_ns)
        elif ph is DronePhase.ON_PAD and not s.seen_once[i] and health != Health.LOST:
            self._first_fix(i)

    def _try_take_off(self, i: int, t_ns: int) -> None:
        s = self.s
        if s.hold_takeoffs or t_ns < s.start_after_ns[i]:
            return
        if self.est.health[i] != Health.FRESH or not s.link_ok[i]:
            return
        if not self.scheduler.clear_to_start(i, t_ns):
            return
        seg = s.segs[i].pop(0)
        p = self.est.pos_m[i]
        if seg.kind is SegmentKind.CLIMB and not seg.blended and seg.ends_moving:
            # Straight up from where the drone is, not towards the planned start a millimetre away:
            # the blended climb it hands over to is flown on a straight line over the ground only
            # from a state with no horizontal motion (Ruckig's phase synchronisation), as planned.
            seg = replace(seg, target_m=(float(p[0]), float(p[1]), seg.target_m[2]))
        self.traj.start(i, seg, from_rest_at=p)
        s.cell_of[i] = None
        s.phase[i] = self.phase_for(i, seg)
        s.confirm[i] = 0
        s.touchdown_since_ns[i] = 0  # the last touchdown's timer must not cut this alignment short
        s.takeoff_ns[i] = t_ns
        s.descent_ns[i] = s.over_goal_ns[i] = s.touchdown_start_ns[i] = 0
        self._realigns[i] = 0
        self._pushes[i] = 0
        self.recovering[i] = self.coming_back[i] = False
        s.event(i, EventKind.TAKE_OFF, "take-off")

    def _first_fix(self, i: int) -> None:
        s = self.s
        s.seen_once[i] = True
        p = self.est.pos_m[i]
        s.ref_pos[i] = p
        if not s.near_pad(i, p):
            s.phase[i] = s.resting_phase(i, p)
            s.event(i, EventKind.FOUND_AWAY, "found away from its pad")

    # ------------------------------------------------------------------------------------------
    # Flying drones

    def follow(self, i: int, t_ns: int) -> None:
        """One trajectory step, and the move to the next segment or the landing."""
        s = self.s
        done = self.traj.step(i)
        plan = s.plans[i]
        if plan is not None and s.hold[i]:
            plan.t0_s += self.period_s
        seg = self.traj.segment[i]
        self._smooth_vxy(i, seg is not None and seg.kind in _DOWN)
        if seg is not None and seg.kind in _DOWN and not s.hold[i] and self._pushed_low(i, seg):
            return
        if seg is not None and seg.kind is SegmentKind.CLIMB and s.phase[i] is DronePhase.TAKING_OFF:
            # A straight climb that hands over to a blended one (it sets off over the ground still
            # climbing) is judged in that one: it has the same altitude to reach.
            climbing_on = bool(s.segs[i]) and s.segs[i][0].kind is SegmentKind.CLIMB
            if not climbing_on and self.est.pos_m[i, 2] < seg.target_m[2] - CLIMB_SEEN_M:
                return  # not seen up yet: the reference goes on climbing or waits at the top
            if seg.blended and s.ref_pos[i, 2] > seg.target_m[2] - CLIMBED_M:
                s.phase[i] = DronePhase.TRANSIT  # up at the transit altitude, still moving
        if seg is not None and seg.kind is SegmentKind.HOLD and not s.hold[i]:
            done = True  # the reason to hold is gone: carry on at once
        if not done and self.traj.handoff_due(i) and s.segs[i] and not s.hold[i]:
            # Blend into the next segment from the moving reference, unless a hand over the board
            # holds it: then this one is flown to its end, at altitude, and the drone waits there.
            done = not (s.hold_takeoffs and s.segs[i][0].onto_board)
        if seg is not None and seg.kind is SegmentKind.TOUCHDOWN and not s.segs[i] and not s.hold[i]:
            self._confirm_landing(i, t_ns)
            return
        if not done:
            return
        if s.hold[i]:
            s.phase[i] = DronePhase.HOLDING
            return
        if s.segs[i]:
            nxt = s.segs[i][0]
            if s.hold_takeoffs and nxt.onto_board:
                self.hold_for_hand(i)  # wait over the cell, at least at the cruise altitude
                return
            if nxt.kind is SegmentKind.TOUCHDOWN:
                if s.over_goal_ns[i] == 0:
                    s.over_goal_ns[i] = t_ns
                if seg is not None and seg.ends_moving:
                    # Arrived at the touchdown height still descending: on into the touchdown if
                    # the drone is over its spot, else brake here and align first.
                    if not self._over_spot(i, nxt):
                        self._brake_above(i, nxt)
                        return
                elif not self._aligned(i, nxt, t_ns):
                    return
            s.segs[i].pop(0)
            if self.recovering[i]:  # the climb clear is over: on to the way back
                self.recovering[i], self.coming_back[i] = False, True
            self.traj.start(i, nxt)
            s.phase[i] = self.phase_for(i, nxt)
            if nxt.kind is SegmentKind.DESCENT and s.descent_ns[i] == 0:
                s.descent_ns[i] = t_ns
            if nxt.kind is SegmentKind.TOUCHDOWN:
                s.touchdown_since_ns[i] = 0
                if s.touchdown_start_ns[i] == 0:
                    s.touchdown_start_ns[i] = t_ns
                self.coming_back[i] = False
            return
        # Finished something that does not end on the ground (a hold with nothing after it).
        s.phase[i] = DronePhase.HOLDING

    def _smooth_vxy(self, i: int, descending: bool) -> None:
        """Low-pass the estimate's horizontal velocity while the drone descends."""
        if not descending:
            self._vxy[i] = None
            return
        v = self.est.vel_m_s[i]
        vx, vy = float(v[0]), float(v[1])
        last = self._vxy[i]
        if last is not None:
            a = self._vxy_alpha
            vx, vy = last[0] + a * (vx - last[0]), last[1] + a * (vy - last[1])
        self._vxy[i] = (vx, vy)

    def _vxy_of(self, i: int) -> tuple[float, float]:
        """The low-passed horizontal velocity (the estimate's own before the descent)."""
        vxy = self._vxy[i]
        if vxy is None:
            v = self.est.vel_m_s[i]
            return float(v[0]), float(v[1])
        return vxy

    def _over_spot(self, i: int, touchdown: Segment) -> bool:
        """Within TOUCHDOWN_ALIGN_M of the touchdown's spot horizontally and slow (its estimate)."""
        p = self.est.pos_m[i]
        vx, vy = self._vxy_of(i)
        off = math.hypot(p[0] - touchdown.target_m[0], p[1] - touchdown.target_m[1])
        return off < TOUCHDOWN_ALIGN_M and math.hypot(vx, vy) < TOUCHDOWN_ALIGN_SPEED_M_S

    def _aligned(self, i: int, touchdown: Segment, t_ns: int) -> bool:
        """Above the spot, slow: the touchdown may start (the integrators have had time to take
        out trim and draft). Waits at most TOUCHDOWN_ALIGN_TIMEOUT_NS."""
        s = self.s
        if s.touchdown_since_ns[i] == 0:
            s.touchdown_since_ns[i] = t_ns  # the wait starts
        if self._over_spot(i, touchdown) or t_ns - s.touchdown_since_ns[i] > TOUCHDOWN_ALIGN_TIMEOUT_NS:
            s.touchdown_since_ns[i] = 0
            return True
        return False

    def _brake_above(self, i: int, touchdown: Segment) -> None:
        """A descent that arrived moving, with the drone not over its spot: stop (the shortest
        jerk-limited stop: at the touchdown height), then the touchdown waits for the alignment
        as from rest."""
        s = self.s
        x, y, _ = touchdown.target_m
        v, a, j = limits_of(s.arena)
        vz = float(s.ref_vel[i, 2])
        stop_z = float(s.ref_pos[i, 2]) + math.copysign(stopping_distance_m(vz, a[2], j[2]), vz)
        self.traj.start(
            i, Segment(SegmentKind.DESCENT, (x, y, stop_z), v, a, j, onto_board=touchdown.onto_board)
        )

    def _confirm_landing(self, i: int, t_ns: int) -> None:
        """During the touchdown: once mocap shows the drone stopped at its resting height for a few
        frames, the surface carries it and the motors go off."""
        s = self.s
        seg = self.traj.segment[i]
        assert seg is not None
        if s.touchdown_since_ns[i] == 0:
            s.touchdown_since_ns[i] = t_ns
        rest_z = seg.target_m[2] + TOUCHDOWN_DEPTH_M
        p, v = self.est.pos_m[i], self.est.vel_m_s[i]
        vx, vy = self._vxy_of(i)
        off = math.hypot(p[0] - seg.target_m[0], p[1] - seg.target_m[1])
        # Where the drift would take it by contact (the committed part of the descent).
        ahead = TOUCHDOWN_DRIFT_AHEAD_S
        drift = math.hypot(p[0] + vx * ahead - seg.target_m[0], p[1] + vy * ahead - seg.target_m[1])
        high = p[2] > rest_z + TOUCHDOWN_COMMIT_M
        pushed = off > TOUCHDOWN_ABORT_M or drift > TOUCHDOWN_DRIFT_ABORT_M
        if pushed and high and self._realigns[i] < MAX_REALIGNS:
            self._realign(i, seg, rest_z)  # pushed off the spot before touching: stop, align, again
            return
        slow = abs(v[2]) < LANDED_SPEED_M_S and math.hypot(vx, vy) < LANDED_SPEED_M_S
        on_ground = p[2] < rest_z + LANDED_HEIGHT_M and slow
        s.confirm[i] = s.confirm[i] + 1 if on_ground else 0
        waited = t_ns - s.touchdown_since_ns[i]
        low = p[2] < rest_z + TOUCHDOWN_TIMEOUT_HEIGHT_M
        if s.confirm[i] >= CONFIRM_FRAMES or (waited > TOUCHDOWN_TIMEOUT_NS and low):
            self._landed(i, t_ns)

    def _pushed_low(self, i: int, seg: Segment) -> bool:
        """Pushed far off its reference low in a descent: climb where it is, come back over the
        spot at a height clear of the drones resting around it, descend again (True: replanned)."""
        s = self.s
        touchdown = seg if seg.kind is SegmentKind.TOUCHDOWN else (s.segs[i][0] if s.segs[i] else None)
        if touchdown is None or touchdown.kind is not SegmentKind.TOUCHDOWN:
            return False
        p, r = self.est.pos_m[i], s.ref_pos[i]
        if math.hypot(p[0] - r[0], p[1] - r[1]) < PUSHED_OFF_M or self._pushes[i] >= MAX_PUSHES:
            return False
        x, y, z = touchdown.target_m
        above_z = z + TOUCHDOWN_DEPTH_M + s.arena.touchdown_height_m
        safe_z = above_z + PUSHED_CLIMB_M
        if p[2] > safe_z:
            return False
        v, a, j = limits_of(s.arena)
        board = touchdown.onto_board
        here = np.array([p[0], p[1], max(float(p[2]), float(r[2]))])
        self.traj.start(
            i, Segment(SegmentKind.DESCENT, (float(p[0]), float(p[1]), safe_z), v, a, j), from_rest_at=here
        )
        s.segs[i] = [
            Segment(SegmentKind.DESCENT, (x, y, safe_z), v, a, j, onto_board=board),
            Segment(SegmentKind.DESCENT, (x, y, above_z), v, a, j, onto_board=board),
            touchdown,
        ]
        s.touchdown_since_ns[i] = 0
        s.confirm[i] = 0
        self._pushes[i] += 1
        self._realigns[i] = 0  # a new approach: the touchdown may stop and align again
        self.recovering[i], self.coming_back[i] = True, False
        s.event(i, EventKind.PUSHED_OFF, "pushed off its descent: climbing clear before it comes back")
        return True

    def _realign(self, i: int, touchdown: Segment, rest_z: float) -> None:
        """Stop the descent above the spot (no lower than the committed height); the touchdown
        goes on once aligned."""
        s = self.s
        x, y, _ = touchdown.target_m
        v, a, j = limits_of(s.arena)
        vz = float(s.ref_vel[i, 2])
        stop_z = float(s.ref_pos[i, 2]) + vz * abs(vz) / (2.0 * a[2])
        up = max(stop_z, rest_z + TOUCHDOWN_COMMIT_M)
        s.segs[i].insert(0, touchdown)
        self.traj.start(i, Segment(SegmentKind.DESCENT, (x, y, up), v, a, j, onto_board=touchdown.onto_board))
        s.touchdown_since_ns[i] = 0
        s.confirm[i] = 0
        self._realigns[i] += 1

    def _landed(self, i: int, t_ns: int) -> None:
        s = self.s
        self.traj.stop(i)
        s.plans[i] = None
        s.confirm[i] = 0
        s.hold[i] = 0
        s.mission_end_ns[i] = t_ns
        p = self.est.pos_m[i]
        mission = s.mission[i]
        s.mission[i] = None
        if mission == MISSION_CELL:
            s.cell_of[i] = s.goal_cell[i]
            s.goal_cell[i] = None
            s.phase[i] = DronePhase.LANDED
            s.event(i, EventKind.LANDED_ON_CELL, f"landed on cell {s.cell_of[i]}")
            return
        s.goal_cell[i] = None
        s.phase[i] = s.resting_phase(i, p)
        if s.phase[i] is DronePhase.ON_PAD:
            s.event(i, EventKind.HOME_ON_PAD, "home on its pad")
        elif s.phase[i] is DronePhase.LANDED:
            s.event(i, EventKind.LANDED_ON_CELL, f"landed on cell {s.cell_of[i]}")
        else:
            s.event(i, EventKind.LANDED_AWAY, "landed away from its pad")

    def phase_for(self, i: int, seg: Segment) -> DronePhase:
        if seg.kind is SegmentKind.HOLD:
            return DronePhase.HOLDING
        m = self.s.mission[i]
        if m == MISSION_PAD:
            return DronePhase.RETURNING
        if m == MISSION_HERE:
            return DronePhase.LANDING_IN_PLACE
        return _SEGMENT_PHASE[seg.kind]

    # ------------------------------------------------------------------------------------------
    # Changes of plan

    def hold(self, i: int, reason: int) -> None:
        """Stop in the air; the interrupted segment resumes when every hold reason is gone."""
        s = self.s
        s.hold[i] |= reason
        cur = self.traj.segment[i]
        if cur is not None and cur.kind is not SegmentKind.HOLD:
            # Resumed from rest later: flown to its end before the next segment, not handed over.
            s.segs[i].insert(0, replace(cur, handoff_s=None))
        if cur is None or cur.kind is not SegmentKind.HOLD:
            v, a, j = limits_of(s.arena)
            self.traj.start(i, Segment(SegmentKind.HOLD, self._stop_point(i), v, a, j))
            s.phase[i] = DronePhase.HOLDING
            s.event(i, HOLD_KIND[reason], f"holding ({HOLD_TEXT[reason]})")

    def hold_for_hand(self, i: int) -> None:
        """A hand is over the board: climb back to the transit altitude above the cell (at least the
        cruise altitude) and wait."""
        s = self.s
        s.hold[i] |= HOLD_HAND
        plan = s.plans[i]
        cruise = float(self.scheduler.layers_m[0])
        # Never lower than the cruise altitude: a flight on the low layer waits well above the hand.
        z = max(plan.layer_z_m, cruise) if plan is not None else cruise
        x, y = float(s.ref_pos[i, 0]), float(s.ref_pos[i, 1])
        v, a, j = limits_of(s.arena)
        s.segs[i] = list(s.final_segs[i])
        self.traj.start(i, Segment(SegmentKind.HOLD, (x, y, z), v, a, j))
        s.phase[i] = DronePhase.HOLDING
        s.event(i, EventKind.HOLD_HAND, "holding at altitude: hand over the board")

    def _stop_point(self, i: int) -> tuple[float, float, float]:
        """Where the reference can come to rest soon from its current state (a braking target)."""
        v = self.s.ref_vel[i]
        a = self.s.arena.max_acceleration_m_s2
        p = self.s.ref_pos[i] + v * np.abs(v) / (2.0 * a)
        return (float(p[0]), float(p[1]), float(p[2]))

    def begin_in_air(self, i: int, segs: list[Segment], mission: str) -> None:
        """Replace whatever the drone was flying with segs, from its current reference state."""
        s = self.s
        if (
            len(segs) > 1
            and segs[0].kind is SegmentKind.CLIMB
            and abs(s.ref_pos[i, 2] - segs[0].target_m[2]) < 0.05
        ):
            segs = segs[1:]  # already at the transit altitude: turn towards the new goal at once
        s.mission[i] = mission
        s.hold[i] = 0
        self.recovering[i] = self.coming_back[i] = False
        first, rest = segs[0], segs[1:]
        s.segs[i] = list(rest)
        s.final_segs[i] = list(segs[-2:]) if len(segs) >= 2 else list(segs)
        self.traj.start(i, first)
        s.phase[i] = self.phase_for(i, first)
        plan = s.plans[i]
        if plan is not None:
            try:
                s.plans[i] = self.scheduler.planned(
                    i, s.ref_pos[i].copy(), segs, plan.layer_z_m, s.t_ns * 1e-9
                )
            except ValueError:
                s.plans[i] = None  # the guard still keeps it apart from the others
            self.scheduler.replanned()
        s.mission_start_ns[i] = s.t_ns
        s.event(i, EventKind.REPLANNED, f"replanned ({mission})")

    def land_in_place(self, i: int, *, inside_fence_m: float | None = None) -> None:
        """Straight down onto the surface below where the drone is (its estimate: a drone that did
        not follow its reference, one that never lifted off say, lands where it really is).
        inside_fence_m: land that far inside the geofence's sides at least (a drone a gust pushed
        out lands just inside, not where a second gust would carry it to the hard limit)."""
        s = self.s
        here = np.array([self.est.pos_m[i, 0], self.est.pos_m[i, 1], s.ref_pos[i, 2]])
        if inside_fence_m is not None:
            lo = s.arena.geofence_min_m[:2] + inside_fence_m
            hi = s.arena.geofence_max_m[:2] - inside_fence_m
            here[:2] = np.minimum(np.maximum(here[:2], lo), hi)
        self.begin_in_air(i, descend_in_place_plan(s.arena, here), MISSION_HERE)

    def cancel_wait(self, i: int) -> None:
        s = self.s
        s.plans[i] = None
        s.segs[i] = []
        s.mission[i] = None
        s.goal_cell[i] = None
        s.phase[i] = DronePhase.ON_PAD if s.near_pad(i, self.est.pos_m[i]) else DronePhase.DOWN
        if s.cell_of[i] is not None:
            s.phase[i] = DronePhase.LANDED

    def fault(self, i: int, reason: str, kind: EventKind = EventKind.FAULT) -> None:
        """Motors off for good (until `FlightStack.clear_fault`)."""
        s = self.s
        s.phase[i] = DronePhase.FAULT
        s.fault_reason[i] = reason
        self.traj.stop(i)
        s.clear_mission(i)
        s.blind[i] = False
        s.event(i, kind, f"fault: {reason}")

    def set_down(self, i: int, why: str) -> None:
        s = self.s
        s.blind[i] = False
        self.traj.stop(i)
        s.clear_mission(i)
        s.phase[i] = DronePhase.DOWN
        s.event(i, EventKind.SET_DOWN, why)
