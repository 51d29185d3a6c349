"""The supervisor: every safety rule of the flight step, in one place.

It works like the Crazyflie firmware's supervisor in its stabilizer loop (crazyflie-firmware
src/modules/src/stabilizer.c, `stabilizerTask`: `supervisorUpdate` looks at the situation,
`supervisorOverrideSetpoint` changes the setpoint in exceptional conditions, and
`supervisorAreMotorsAllowedToRun` gates the motors at the very end):
- `update`: the conditions of every drone as bit flags (`safety.condition_flags`, written once);
- `take_over`: per flying drone, before its trajectory step, the reaction to its flags in order of
  severity: tumble or far outside the geofence -> motors off (FAULT); outside the geofence, link
  lost or battery critical -> land in place; pose lost -> blind landing; pose stale -> hold;
  a hand over the board -> climb back and wait above the cell;
- `keep_apart`: the separation guard behind the planned separation (the later-scheduled drone
  holds);
- `override`: the one point where setpoints are overridden after the controller: blind landings
  fly level just under hover thrust, and every drone not flying gets motors off;
- `fail_safe`: what the step sends if it failed (everything airborne lands blind);
- the firmware's watchdog: a drone silent in flight past the firmware's 2 s is taken to be locked
  (its motors cut), set down once mocap shows it resting, restarted over the radio, and flown
  again only once it answers (`SwarmState.firmware_locked`).
"""

from __future__ import annotations

import numpy as np

from swarmplay_rt.events import EventKind
from swarmplay_rt.flight.control import THRUST_FULL, SwarmPositionController
from swarmplay_rt.flight.estimation import Health, SwarmEstimator
from swarmplay_rt.flight.missions import MissionMachine
from swarmplay_rt.flight.safety import (
    BATTERY_CRITICAL,
    FENCE_BREACH,
    LINK_LOST,
    OUTSIDE_FENCE,
    POSE_LOST,
    POSE_STALE,
    TAKE_OVER,
    TUMBLE,
    SafetyLimits,
    closing_in_on_a_neighbour,
    condition_flag_list,
    separation_yield,
    separation_yield_floats,
)
from swarmplay_rt.flight.state import (
    GROUNDED,
    HOLD_HAND,
    HOLD_POSE,
    HOLD_SEPARATION,
    MISSION_CELL,
    MISSION_HERE,
    MISSION_PAD,
    DronePhase,
    SwarmState,
)
from swarmplay_rt.flight.trajectory import SegmentKind, descend_in_place_plan, landing_plan
from swarmplay_rt.ports import SetpointBatch, SetpointMode

# Blind landing: this fraction of the learned hover thrust sinks the drone at about
# BLIND_SINK_M_S2; the motors stop after the fall from the last known height plus a margin.
BLIND_THRUST_OF_HOVER = 0.97
# Up to this many drones flying on their pose, the separation guard runs in plain floats.
SEPARATION_IN_FLOATS_MAX_DRONES = 8
BLIND_SINK_M_S2 = 0.3
BLIND_MARGIN_S = 0.7
# If even the fail-safe fails: level, about hover thrust of a light drone.
LAST_RESORT_THRUST_FRAC = 0.42
BLIND_MAX_THRUST_FRAC = 0.9
# Segments that bring a drone down onto the board (held while a hand is over it).
_DOWNWARD = (SegmentKind.DESCENT, SegmentKind.TOUCHDOWN)
# The firmware's setpoint watchdog (crazyflie-firmware 2026.08): a setpoint older than 2000 ms
# (supervisor.c:59 COMMANDER_WDT_TIMEOUT_SHUTDOWN, 485-487) takes a flying drone to "exception free
# fall", motors off (supervisor_state_machine.c:195-207; supervisor.c:637-640, the null setpoint),
# and on to "locked", which has no way out (supervisor_state_machine.c:326-333; supervisor.c:434-436
# "Locked, reboot required"). Nothing sent before the loss can prevent it: every setpoint of the
# attitude stream (priority COMMANDER_PRIORITY_CRTP) outranks the onboard high-level commander and
# stops its planner (commander.c:74-91), so no onboard landing can wait armed behind the stream,
# and only setpoints made on board (stabilizer.c:335-337) would keep feeding the watchdog through
# a silence. A drone the radio reports silent this long in flight is therefore taken to be locked.
FIRMWARE_LOCK_AFTER_S = 2.0
# Resting, as mocap sees it: on the surface below (rest height plus this), slower than this.
RESTING_ABOVE_REST_M = 0.03
RESTING_SPEED_M_S = 0.05
# A restart that has not taken the link down within this long is asked for again.
RESTART_RETRY_NS = 5_000_000_000
# Outside the geofence (a gust: a 1 m/s gust carries a drone 30-35 cm before the 20 degree tilt
# limit stops it), the drone lands at least this far inside the fence's sides, not where it was
# pushed to: landing there, the next gust took it past the hard limit, where its motors are cut.
GEOFENCE_LAND_INSIDE_M = 0.15
_RESTART_NONE, _RESTART_ASKED, _RESTART_UNDER_WAY = 0, 1, 2


class Supervisor:
    def __init__(
        self,
        state: SwarmState,
        est: SwarmEstimator,
        ctrl: SwarmPositionController,
        missions: MissionMachine,
        limits: SafetyLimits,
        *,
        period_s: float = 0.01,
    ) -> None:
        self.s = state
        self.est = est
        self.ctrl = ctrl
        self.missions = missions
        self.limits = limits
        self.flags = [0] * state.n
        # Ticks each drone's battery has read critical in a row; the flag counts after the hold.
        self._low_ticks = [0] * state.n
        self._hold_ticks = max(1, round(limits.critical_battery_hold_s / period_s))
        # The mission a blind landing interrupted, resumed if the pose comes back in the air.
        self._resume: list[str | None] = [None] * state.n
        # Ticks each drone has been reported silent since it was last heard in flight, and where
        # each locked drone's restart stands (and since when).
        self._silent_ticks = [0] * state.n
        self._lock_ticks = max(1, round(FIRMWARE_LOCK_AFTER_S / period_s))
        self._restart = [_RESTART_NONE] * state.n
        self._restart_ns = [0] * state.n

    def update(self, health: list[int] | None = None) -> list[int]:
        """This tick's conditions per drone (bit flags of `safety`); health: the estimator's
        health as a list, if the caller has it already."""
        s = self.s
        flags = condition_flag_list(
            s.arena,
            self.limits,
            pos_m=self.est.pos_m.tolist(),
            tilt_rad=s.tilt_rad.tolist(),
            link_ok=s.link_ok.tolist(),
            battery_v=s.battery_v.tolist(),
            health=self.est.health.tolist() if health is None else health,
        )
        # A critical battery counts once it has read critical for the hold time in a row.
        low_ticks, hold = self._low_ticks, self._hold_ticks
        for i, f in enumerate(flags):
            if f & BATTERY_CRITICAL:
                low_ticks[i] += 1
                if low_ticks[i] < hold:
                    flags[i] = f & ~BATTERY_CRITICAL
            else:
                low_ticks[i] = 0
        self.flags = flags
        if np.count_nonzero(s.link_ok) != s.link_ok.size or any(self._silent_ticks):
            self._watch_links()
        return flags

    def _watch_links(self) -> None:
        """Count each drone's silence from a tick it was flying; at the firmware's watchdog time it
        is taken to be locked."""
        s = self.s
        for i, ok in enumerate(s.link_ok.tolist()):
            if ok:
                self._silent_ticks[i] = 0
                continue
            if self._silent_ticks[i] == 0 and s.phase[i] in GROUNDED:
                continue  # silent on the ground: not thrusting, the watchdog does not lock it
            self._silent_ticks[i] += 1
            if self._silent_ticks[i] == self._lock_ticks and not s.firmware_locked[i]:
                s.firmware_locked[i] = True
                s.event(
                    i,
                    EventKind.FIRMWARE_LOCKED,
                    f"no link for {FIRMWARE_LOCK_AFTER_S:g} s in flight: the firmware's watchdog has cut "
                    "the motors and locked it until restarted",
                )

    def resting(self, i: int) -> bool:
        """Mocap shows the drone on the surface below it, still."""
        if self.est.health[i] != Health.FRESH:
            return False
        p, v = self.est.pos_m[i], self.est.vel_m_s[i]
        rest_z = float(self.s.arena.surface_z(p[None, :2])[0]) + self.s.arena.rest_offset_m
        return bool(p[2] < rest_z + RESTING_ABOVE_REST_M and float(np.linalg.norm(v)) < RESTING_SPEED_M_S)

    def take_over(self, i: int, t_ns: int, flags: int, health: int) -> bool:
        """React to a flying drone's conditions; True if its flight was taken over this tick (the
        mission machine then leaves it alone)."""
        s, m = self.s, self.missions
        if s.firmware_locked[i] and self.resting(i):
            m.set_down(i, "came down: motors cut by the firmware's watchdog")
            return True
        if s.blind[i]:
            if health == Health.FRESH:
                self._end_blind(i)
            elif t_ns >= s.blind_until_ns[i]:
                m.set_down(i, "landed blind (no pose)")
            return True
        if flags & POSE_LOST:
            self._start_blind(i, t_ns)
            return True
        if flags & TAKE_OVER and self._act(i, flags):
            return True
        self._holds(i, flags)
        return False

    def _act(self, i: int, flags: int) -> bool:
        s, m = self.s, self.missions
        if flags & TUMBLE:
            m.fault(i, "tumble")
            return True
        if flags & FENCE_BREACH and not flags & LINK_LOST:
            m.fault(i, "geofence breach")
            return True
        # Far outside with no link: the motors-off would not arrive. It stays landing in place; the
        # firmware cuts it after 2 s of silence, and if the link comes back first, this cuts it.
        if s.mission[i] == MISSION_HERE:
            return False  # already landing in place
        if flags & OUTSIDE_FENCE:
            s.event(i, EventKind.GEOFENCE_LAND, "outside the geofence: landing just inside it")
            m.land_in_place(i, inside_fence_m=GEOFENCE_LAND_INSIDE_M)
            return True
        if flags & LINK_LOST:
            s.event(i, EventKind.LINK_LOST_LAND, "link lost: landing in place")
        elif flags & BATTERY_CRITICAL:
            s.event(i, EventKind.BATTERY_LAND, "battery critical: landing in place")
        else:
            return False
        m.land_in_place(i)
        return True

    def _holds(self, i: int, flags: int) -> None:
        """Hold on a stale pose; climb back and wait while a hand is over the board."""
        s, m = self.s, self.missions
        if flags & POSE_STALE:
            if not s.hold[i] & HOLD_POSE:
                m.hold(i, HOLD_POSE)
        elif s.hold[i] & HOLD_POSE:
            s.hold[i] &= ~HOLD_POSE
        if s.hold_takeoffs:
            seg = m.traj.segment[i]
            if (
                seg is not None
                and seg.onto_board
                and seg.kind in (SegmentKind.DESCENT, SegmentKind.TOUCHDOWN)
            ):
                m.hold_for_hand(i)
        elif s.hold[i] & HOLD_HAND:
            s.hold[i] &= ~HOLD_HAND

    def _start_blind(self, i: int, t_ns: int) -> None:
        """Pose lost in the air: level, slightly less than hover thrust, motors off after the time
        a fall from the last known height takes at that rate (plus a margin)."""
        s = self.s
        s.blind[i] = True
        s.phase[i] = DronePhase.LANDING_IN_PLACE
        self._resume[i] = s.mission[i]
        s.mission[i] = MISSION_HERE
        self.missions.traj.stop(i)
        p = self.est.pos_m[i]
        h = max(float(p[2] - s.arena.surface_z(p[None, :2])[0]), 0.0)
        s.blind_until_ns[i] = t_ns + int((np.sqrt(2.0 * h / BLIND_SINK_M_S2) + BLIND_MARGIN_S) * 1e9)
        s.event(i, EventKind.POSE_LOST_BLIND, "pose lost: landing blind")

    def _end_blind(self, i: int) -> None:
        """The pose is back during a blind landing: the drone flies on from where it is to the
        goal the loss interrupted (its cell, or its pad), else it descends in place.

        Coming down where the pose returned is no safe default: a drone that drifted blind may be
        over a spot within the planned separation of a drone resting on the next cell, and from
        there neither can it take off again nor can a spare land on that cell (no clear start)."""
        s = self.s
        s.blind[i] = False
        p = self.est.pos_m[i]
        s.ref_pos[i] = p
        s.ref_vel[i] = 0.0
        s.ref_acc[i] = 0.0
        resume, self._resume[i] = self._resume[i], None
        cell = s.goal_cell[i]
        goal = None
        if resume == MISSION_CELL and cell is not None:
            goal, on_board = s.arena.cell_center(cell), True
        elif resume == MISSION_PAD:
            goal, on_board = s.arena.pads_m[i], False
        if goal is None or resume is None:
            self.missions.begin_in_air(i, descend_in_place_plan(s.arena, p), MISSION_HERE)
            return
        plan = s.plans[i]
        layer = plan.layer_z_m if plan is not None else float(self.missions.scheduler.layers_m[0])
        segs = landing_plan(s.arena, s.ref_pos[i], goal, layer, goal_on_board=on_board)
        self.missions.begin_in_air(i, segs, resume)

    def keep_apart(self, closed: np.ndarray) -> None:
        """Last line behind the planned separation: if two airborne references (looked ahead) come
        inside both separations, the later-scheduled drone stops until they are clear.
        closed: the drones flying on their pose (not blind)."""
        s = self.s
        idx = closed.nonzero()[0]
        held = s.hold
        if idx.size < 2:  # nobody to keep apart from
            for i in idx.tolist():
                held[i] &= ~HOLD_SEPARATION
            return
        geometry = {
            "h_sep_m": s.arena.separation_horizontal_m,
            "v_sep_m": s.arena.separation_vertical_m,
            "lookahead_s": self.limits.lookahead_s,
        }
        want: list[bool] | np.ndarray | None = None
        rows = idx.tolist()
        if len(rows) <= SEPARATION_IN_FLOATS_MAX_DRONES:
            ref_all, vel_all, est_all = s.ref_pos.tolist(), s.ref_vel.tolist(), self.est.pos_m.tolist()
            est_vel_all, start_all = self.est.vel_m_s.tolist(), s.mission_start_ns.tolist()
            want = separation_yield_floats(
                [ref_all[i] for i in rows],
                [vel_all[i] for i in rows],
                [start_all[i] for i in rows],
                est_pos_m=[est_all[i] for i in rows],
                est_vel_m_s=[est_vel_all[i] for i in rows],
                **geometry,
            )
        if want is None:  # many drones, or a verdict too near its threshold for the floats
            want = separation_yield(
                s.ref_pos[idx],
                s.ref_vel[idx],
                s.mission_start_ns[idx],
                est_pos_m=self.est.pos_m[idx],
                est_vel_m_s=self.est.vel_m_s[idx],
                **geometry,
            )
        recovering, coming_back = self.missions.recovering, self.missions.coming_back
        for k, i in enumerate(rows):
            has = bool(held[i] & HOLD_SEPARATION)
            if recovering[i]:  # pushed off low: its straight climb where it is keeps it apart
                want[k] = False
            elif want[k] and coming_back[i]:
                # Back over its spot and down after that climb: held while it and a neighbour
                # close in (exempt there, a gust blew it into a neighbour held in its touchdown,
                # pad beside pad; a held drone keeps its reference over its own spot), not kept
                # stopped beside one that does not (it is going home, away from it).
                e_pos, e_vel = self.est.pos_m[idx], self.est.vel_m_s[idx]
                want[k] = closing_in_on_a_neighbour(k, e_pos, e_vel, **geometry)
            if want[k] and not has:
                self.missions.hold(i, HOLD_SEPARATION)
            elif has and not want[k]:
                held[i] &= ~HOLD_SEPARATION

    def override(
        self,
        flying: list[bool],
        *,
        roll_deg: np.ndarray,
        pitch_deg: np.ndarray,
        yaw_rate_dps: np.ndarray,
        thrust: np.ndarray,
        out: SetpointBatch,
    ) -> None:
        """The controller's setpoints into `out`, overridden where the supervisor says: blind
        landings level at just under hover thrust, motors off for every drone not flying."""
        b = self.s.blind
        if np.count_nonzero(b):
            roll_deg[b] = 0.0
            pitch_deg[b] = 0.0
            yaw_rate_dps[b] = 0.0
            thrust[b] = self._blind_thrust(b)
        out.mode.fill(SetpointMode.MOTORS_OFF)
        out.roll_deg.fill(0.0)
        out.pitch_deg.fill(0.0)
        out.yaw_rate_dps.fill(0.0)
        out.thrust.fill(0)
        fly = int(SetpointMode.FLY)
        for i, up in enumerate(flying):
            if up:
                out.mode[i] = fly
                out.roll_deg[i] = roll_deg[i]
                out.pitch_deg[i] = pitch_deg[i]
                out.yaw_rate_dps[i] = yaw_rate_dps[i]
                out.thrust[i] = thrust[i]
        if np.count_nonzero(self.s.firmware_locked):
            self._restarts(out)

    def _restarts(self, out: SetpointBatch) -> None:
        """Each locked drone, once it rests with its link back, is restarted over the radio (mode
        RESTART until the link goes down); it counts as restarted when the link is back."""
        s = self.s
        for i in np.flatnonzero(s.firmware_locked).tolist():
            stage, link = self._restart[i], bool(s.link_ok[i])
            if stage == _RESTART_NONE:
                if not (s.phase[i] in GROUNDED and link and self.resting(i)):
                    continue
                stage = self._restart[i] = _RESTART_ASKED
                self._restart_ns[i] = s.t_ns
                s.event(i, EventKind.RESTART_SENT, "restarting its flight computer over the radio")
            if stage == _RESTART_ASKED:
                if not link:
                    self._restart[i] = _RESTART_UNDER_WAY
                elif s.t_ns - self._restart_ns[i] > RESTART_RETRY_NS:
                    self._restart[i] = _RESTART_NONE  # one tick of motors off, then asked again
                else:
                    out.mode[i] = SetpointMode.RESTART
            elif stage == _RESTART_UNDER_WAY and link:
                self._restart[i] = _RESTART_NONE
                s.firmware_locked[i] = False
                s.event(i, EventKind.RESTARTED, "answering again after its restart")

    def _blind_thrust(self, b: np.ndarray) -> np.ndarray:
        hover = self.ctrl.hover_thrust_frac()[b]
        frac = np.clip(hover * BLIND_THRUST_OF_HOVER, 0.1, BLIND_MAX_THRUST_FRAC)
        thrust: np.ndarray = (frac * THRUST_FULL).astype(np.uint16)
        return thrust

    def fail_safe(self, t_ns: int, out: SetpointBatch) -> None:
        """The step failed: every airborne drone lands blind; the stream goes on."""
        s = self.s
        try:
            for i in range(s.n):
                if s.phase[i] not in GROUNDED and not s.blind[i]:
                    self._start_blind(i, t_ns)
            flying = np.array([p not in GROUNDED for p in s.phase])
            out.mode[:] = np.where(flying, SetpointMode.FLY, SetpointMode.MOTORS_OFF)
            out.roll_deg[:] = 0.0
            out.pitch_deg[:] = 0.0
            out.yaw_rate_dps[:] = 0.0
            out.thrust[:] = np.where(flying & s.blind, self._blind_thrust(np.ones(s.n, dtype=bool)), 0)
        except Exception:
            out.mode[:] = SetpointMode.FLY
            out.roll_deg[:] = 0.0
            out.pitch_deg[:] = 0.0
            out.yaw_rate_dps[:] = 0.0
            out.thrust[:] = int(LAST_RESORT_THRUST_FRAC * THRUST_FULL)
