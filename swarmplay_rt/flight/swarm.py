"""The per-tick flight pipeline for the whole swarm: `FlightStack`.

Every tick `step` runs: filters (one filterpy KalmanFilter per drone) -> phase logic and one Ruckig
step per flying drone -> the vectorised position PID -> the safety pass -> setpoints written into
the caller's preallocated `SetpointBatch`. It never raises: a fault becomes a drone phase with a
safe behaviour, and the setpoint stream never stops for a flying drone.

Commands (turn boundaries): `fly_to_cell`, `return_to_pad`, `return_all_to_pads`, `land_in_place`,
`emergency_stop_all`, `choose_drone_for_cell`, and the `hold_takeoffs` attribute (a hand is over the
board: nothing takes off, and drones descending onto the board climb back and wait at altitude).
Drones are 0-based, drone k belongs to pad k; cells are 1..9.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Collection
from enum import Enum
from functools import partial

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.errors import InputError
from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.flight.control import PidGains, SwarmPositionController
from swarmplay_rt.flight.estimation import Health, SwarmEstimator
from swarmplay_rt.flight.safety import SafetyLimits, raised_conditions, separation_yield
from swarmplay_rt.flight.separation import DT_S, PlannedFlight, first_clear_start
from swarmplay_rt.flight.trajectory import (
    TOUCHDOWN_DEPTH_M,
    Segment,
    SegmentKind,
    TrajectoryFollower,
    descend_in_place_plan,
    landing_plan,
    limits_of,
    plan_duration_s,
    sample_plan,
)
from swarmplay_rt.ports import LinkStatus, MocapFrame, SetpointBatch, SetpointMode


class DronePhase(Enum):
    ON_PAD = "on_pad"  # resting on its pad, motors off
    WAITING = "waiting"  # a flight is scheduled; waiting for its clear start (or a hand to leave)
    TAKING_OFF = "taking_off"
    TRANSIT = "transit"
    DESCENDING = "descending"  # descending onto (and touching down on) the cell
    LANDED = "landed"  # on a cell, motors off, confirmed by mocap
    RETURNING = "returning"  # flying back to its pad
    HOLDING = "holding"  # stopped in the air (hand over the board, stale pose, separation)
    LANDING_IN_PLACE = "landing_in_place"
    DOWN = "down"  # resting away from its pad and the cells (landed in place, or found there)
    FAULT = "fault"  # motors stopped: emergency stop, tumble, geofence breach, lost pose on the ground


# Tuples, not sets: membership by identity, without hashing an Enum member in Python code (the
# tick asks this many times per drone).
GROUNDED = (DronePhase.ON_PAD, DronePhase.WAITING, DronePhase.LANDED, DronePhase.DOWN, DronePhase.FAULT)
# Grounded with nothing scheduled: their attitude and safety conditions are not looked at.
RESTING = (DronePhase.ON_PAD, DronePhase.LANDED, DronePhase.DOWN, DronePhase.FAULT)

# Up to this many drones flying, the control law runs per drone in plain floats.
SCALAR_CONTROL_MAX = 6

# Hold reasons (bit flags).
HOLD_HAND = 1
HOLD_POSE = 2
HOLD_SEPARATION = 4

# A take-off this much later than planned (a hand held it) is checked against the plans again.
RECHECK_SLIP_S = 0.2
# Planned flights keep this much more than the configured separation (tracking error).
PLAN_MARGIN_H_M = 0.04
PLAN_MARGIN_V_M = 0.1

MISSION_CELL = "cell"
MISSION_PAD = "pad"
MISSION_HERE = "here"
MISSION_POINT = "point"


class FlightStack:
    """The flight pipeline for n drones in an arena. See the module docstring."""

    def __init__(
        self,
        arena: Arena,
        n_drones: int,
        *,
        period_ns: int = 10_000_000,
        gains: PidGains | None = None,
        limits: SafetyLimits | None = None,
        estimator: SwarmEstimator | None = None,
        hover_thrust_frac: float | np.ndarray | None = None,
    ) -> None:
        if n_drones < 1 or n_drones > arena.n_pads:
            raise InputError(
                f"{n_drones} drones need as many pads; the arena has {arena.n_pads}", source=arena.source
            )
        self.arena = arena
        self.n = n = int(n_drones)
        self.period_ns = int(period_ns)
        self.period_s = period_ns * 1e-9
        self.limits = lim = limits or SafetyLimits()
        self.min_battery_v = lim.min_battery_v
        self.critical_battery_v = lim.critical_battery_v
        self.max_tilt_fault_rad = np.radians(lim.max_tilt_fault_deg)
        self.geofence_hard_margin_m = lim.geofence_hard_margin_m
        self.est = estimator or SwarmEstimator(n, period_ns=period_ns)
        self.ctrl = SwarmPositionController(n, gains)
        if hover_thrust_frac is not None:
            self.set_hover_thrust(hover_thrust_frac)
        self.ref_pos = np.zeros((n, 3))
        self.ref_vel = np.zeros((n, 3))
        self.ref_acc = np.zeros((n, 3))
        self.ref_jerk = np.zeros((n, 3))
        self.traj = TrajectoryFollower(
            n,
            self.period_s,
            ref_pos=self.ref_pos,
            ref_vel=self.ref_vel,
            ref_acc=self.ref_acc,
            ref_jerk=self.ref_jerk,
        )
        self.layers_m = arena.cruise_layers_m()
        self.rest_z_pad = arena.pads_m[:n, 2] + arena.rest_offset_m
        self.hold_takeoffs = False
        # The integrators learn only clear of every surface (no wind-up against the ground).
        surfaces = [arena.board_surface_z_m, float(arena.pads_m[:, 2].max()), 0.0]
        self._integrate_above_z = max(surfaces) + arena.rest_offset_m + 0.03
        self.t_ns = 0

        self._phase: list[DronePhase] = [DronePhase.ON_PAD] * n
        self.mission: list[str | None] = [None] * n
        self.goal_cell: list[int | None] = [None] * n
        self.cell_of: list[int | None] = [None] * n  # cell the drone rests on
        self.segs: list[list[Segment]] = [[] for _ in range(n)]
        self.final_segs: list[list[Segment]] = [[] for _ in range(n)]
        self.plans: list[PlannedFlight | None] = [None] * n
        self.start_after_ns = np.zeros(n, dtype=np.int64)
        self.hold: list[int] = [0] * n  # hold reasons (bit flags) per drone
        self.blind = np.zeros(n, dtype=bool)
        self.blind_until_ns = np.zeros(n, dtype=np.int64)
        self.confirm = np.zeros(n, dtype=np.int64)
        self.touchdown_since_ns = np.zeros(n, dtype=np.int64)
        self.fault_reason: list[str | None] = [None] * n
        self.mission_start_ns = np.zeros(n, dtype=np.int64)
        self.mission_end_ns = np.zeros(n, dtype=np.int64)
        self.takeoff_ns = np.zeros(n, dtype=np.int64)
        self.planned_duration_s = np.zeros(n)
        self.yaw_rad = np.zeros(n)
        self._acc_prev = np.zeros((n, 3))
        self.tilt_rad = np.zeros(n)
        self.link_ok = np.ones(n, dtype=bool)
        self.battery_v = np.full(n, np.nan)
        self.flying_mask = np.zeros(n, dtype=bool)
        self.integrate_mask = np.zeros(n, dtype=bool)
        self._roll = np.zeros(n)
        self._pitch = np.zeros(n)
        self._yaw_rate = np.zeros(n)
        self._thrust = np.zeros(n, dtype=np.uint16)
        self._seen_once = np.zeros(n, dtype=bool)
        self.events: deque[Event] = deque(maxlen=256)
        self.internal_errors = 0
        for i in range(n):
            self.ref_pos[i] = arena.pads_m[i] + (0.0, 0.0, arena.rest_offset_m)

    # ------------------------------------------------------------------------------------------
    # Queries

    def phase(self, drone: int) -> DronePhase:
        return self._phase[self._check_drone(drone)]

    def flying(self, drone: int) -> bool:
        return bool(self.flying_mask[self._check_drone(drone)])

    def any_flying(self) -> bool:
        return bool(np.count_nonzero(self.flying_mask))

    def all_on_pads(self) -> bool:
        return all(p is DronePhase.ON_PAD for p in self._phase)

    def estimate(self, drone: int) -> np.ndarray:
        """Estimated position (metres, world frame) now: a copy."""
        pos: np.ndarray = self.est.pos_m[self._check_drone(drone)].copy()
        return pos

    def health(self, drone: int) -> Health:
        return Health(int(self.est.health[self._check_drone(drone)]))

    def reference(self, drone: int) -> np.ndarray:
        ref: np.ndarray = self.ref_pos[self._check_drone(drone)].copy()
        return ref

    def idle(self, drone: int) -> bool:
        """On its pad, motors off, nothing scheduled."""
        return self._phase[self._check_drone(drone)] is DronePhase.ON_PAD

    def set_takeoff_hold(self, held: bool) -> None:
        """The hand-over-board interlock (`hold_takeoffs`): while held nothing takes off, and a
        drone descending onto the board climbs back to transit altitude and waits."""
        self.hold_takeoffs = bool(held)

    def can_take_off(self) -> bool:
        return not self.hold_takeoffs

    # ------------------------------------------------------------------------------------------
    # Commands

    def choose_drone_for_cell(self, cell: int, exclude: Collection[int] = ()) -> int | None:
        """Nearest idle drone on its pad with a fresh pose, a link and enough battery (unknown
        battery counts, after every drone with a known good one). Drones in `exclude` (0-based:
        ones that failed earlier in the game) are never chosen."""
        target = self.arena.cell_center(cell)
        best: tuple[int, float, int] | None = None
        for i in range(self.n):
            if i in exclude:
                continue
            if self._phase[i] is not DronePhase.ON_PAD or self.est.health[i] != Health.FRESH:
                continue
            if not self.link_ok[i] or not self._near_pad(i, self.est.pos_m[i]):
                continue
            v = self.battery_v[i]
            if np.isfinite(v) and v < self.min_battery_v:
                continue
            rank = 0 if np.isfinite(v) else 1
            d = float(np.hypot(*(self.est.pos_m[i, :2] - target[:2])))
            key = (rank, d, i)
            if best is None or key < best:
                best = key
        return None if best is None else best[2]

    def fly_to_cell(self, drone: int, cell: int) -> bool:
        """Schedule drone (on its pad) to take off, transit and land on cell. A drone already on its
        way to a cell (not yet descending) is replanned from its current state to the new cell.
        False if refused (drone not idle, cell taken or targeted, no clear start found)."""
        i = self._check_drone(drone)
        goal = self.arena.cell_center(cell)
        if any(self.cell_of[j] == cell or self.goal_cell[j] == cell for j in range(self.n) if j != i):
            return False
        ph = self._phase[i]
        if self.mission[i] == MISSION_CELL and ph in (
            DronePhase.TAKING_OFF,
            DronePhase.TRANSIT,
            DronePhase.HOLDING,
        ):
            plan = self.plans[i]
            layer = plan.layer_z_m if plan is not None else float(self.layers_m[0])
            segs = landing_plan(self.arena, self.ref_pos[i], goal, layer, goal_on_board=True)
            self._begin_in_air(i, segs, MISSION_CELL)
            self.goal_cell[i] = cell
            return True
        if ph is not DronePhase.ON_PAD:
            return False
        start = self.est.pos_m[i].copy() if self._seen_once[i] else self.ref_pos[i].copy()
        ok = self._schedule(i, start, goal, goal_on_board=True, start_on_board=False, mission=MISSION_CELL)
        if ok:
            self.goal_cell[i] = cell
        return ok

    def fly_to(self, drone: int, target_xy_m: tuple[float, float]) -> bool:
        """Schedule drone (idle on its pad) to fly to (x, y) and land on whatever surface is there
        (benchmarks, calibration flights). False if refused."""
        i = self._check_drone(drone)
        if self._phase[i] is not DronePhase.ON_PAD:
            return False
        xy = np.asarray(target_xy_m, dtype=float)
        goal = np.array([xy[0], xy[1], float(self.arena.surface_z(xy[None, :])[0])])
        if not self.arena.inside_geofence(np.array([goal[0], goal[1], goal[2] + self.arena.rest_offset_m])):
            raise InputError(f"target {xy.tolist()} lies outside the geofence")
        start = self.est.pos_m[i].copy() if self._seen_once[i] else self.ref_pos[i].copy()
        on_board = self._on_board(goal)
        return self._schedule(
            i, start, goal, goal_on_board=on_board, start_on_board=False, mission=MISSION_POINT
        )

    def return_to_pad(self, drone: int) -> bool:
        """Send a drone home to its pad: from a cell, from where it was found or landed, or from
        the air (replanned from its current state). False if it cannot go now."""
        i = self._check_drone(drone)
        ph = self._phase[i]
        pad = self.arena.pads_m[i]
        if ph is DronePhase.ON_PAD:
            return True
        if ph is DronePhase.FAULT:
            return False
        if ph in (DronePhase.LANDED, DronePhase.DOWN, DronePhase.WAITING):
            if ph is DronePhase.WAITING and self.mission[i] == MISSION_CELL and self.cell_of[i] is None:
                self._cancel_wait(i)
                return True
            start = self.est.pos_m[i].copy()
            on_board = self.cell_of[i] is not None or bool(self._on_board(start))
            ok = self._schedule(
                i, start, pad, goal_on_board=False, start_on_board=on_board, mission=MISSION_PAD
            )
            return ok
        # In the air: replan from the current reference state at the current layer or higher.
        z = max(float(self.ref_pos[i, 2]), float(self.layers_m[0]))
        layer = float(
            self.layers_m[np.searchsorted(self.layers_m, z - 1e-6).clip(max=len(self.layers_m) - 1)]
        )
        segs = landing_plan(self.arena, self.ref_pos[i], pad, layer, goal_on_board=False)
        self._begin_in_air(i, segs, MISSION_PAD)
        self.goal_cell[i] = None
        return True

    def return_all_to_pads(self) -> int:
        """Send every drone that is not home back to its pad, nearest to its pad first, each at
        the earliest start that keeps the planned flights separated. Returns how many were sent."""
        order = sorted(
            (i for i in range(self.n) if self._phase[i] is not DronePhase.ON_PAD),
            key=lambda i: float(np.hypot(*(self.est.pos_m[i, :2] - self.arena.pads_m[i, :2]))),
        )
        sent = 0
        for i in order:
            if self.mission[i] == MISSION_PAD and self._phase[i] not in GROUNDED:
                continue
            if self.return_to_pad(i):
                sent += 1
        return sent

    def land_in_place(self, drone: int) -> None:
        i = self._check_drone(drone)
        ph = self._phase[i]
        if ph is DronePhase.WAITING:
            self._cancel_wait(i)
            return
        if ph in GROUNDED:
            return
        self._begin_in_air(i, descend_in_place_plan(self.arena, self.ref_pos[i]), MISSION_HERE)

    def hover_thrust(self) -> np.ndarray:
        """Learned hover thrust per drone (fraction of full thrust): worth keeping between runs."""
        return self.ctrl.hover_thrust_frac().copy()

    def set_hover_thrust(self, frac: float | np.ndarray) -> None:
        """Start from known hover thrusts (fraction of full thrust, one per drone or one for all)."""
        f = np.broadcast_to(np.asarray(frac, dtype=float), (self.n,))
        if not np.all((f > 0.1) & (f < 0.9)):
            raise InputError(
                f"hover thrust must be a fraction of full thrust in (0.1, 0.9), got {f.tolist()}"
            )
        self.ctrl.int_z[:] = (f / self.ctrl.g.hover_thrust_frac - 1.0) * 9.81

    def land_all(self) -> None:
        """Every airborne drone lands where it is; scheduled take-offs are cancelled (shutdown)."""
        for i in range(self.n):
            self.land_in_place(i)

    def clear_fault(self, drone: int) -> bool:
        """Accept a drone in FAULT again once mocap shows it resting (after an e-stop, say); it
        becomes ON_PAD, LANDED or DOWN by where it rests. False if it is not resting."""
        i = self._check_drone(drone)
        if self._phase[i] is not DronePhase.FAULT:
            return True
        p, v = self.est.pos_m[i], self.est.vel_m_s[i]
        rest_z = float(self.arena.surface_z(p[None, :2])[0]) + self.arena.rest_offset_m
        if self.est.health[i] != Health.FRESH or abs(p[2] - rest_z) > 0.03 or float(np.linalg.norm(v)) > 0.05:
            return False
        self.fault_reason[i] = None
        self.cell_of[i] = self._cell_under(p)
        if self._near_pad(i, p):
            self._phase[i] = DronePhase.ON_PAD
        elif self.cell_of[i] is not None:
            self._phase[i] = DronePhase.LANDED
        else:
            self._phase[i] = DronePhase.DOWN
        self._event(i, EventKind.FAULT_CLEARED, "fault cleared")
        return True

    def emergency_stop(self, drone: int) -> None:
        self._fault(self._check_drone(drone), "emergency stop", EventKind.EMERGENCY_STOP)

    def emergency_stop_all(self) -> None:
        for i in range(self.n):
            self._fault(i, "emergency stop", EventKind.EMERGENCY_STOP)

    def drones_away_from_pads(self) -> list[int]:
        """Drones resting somewhere other than their pad or a cell (start-up recovery)."""
        return [i for i in range(self.n) if self._phase[i] is DronePhase.DOWN]

    # ------------------------------------------------------------------------------------------
    # The tick

    def step(self, t_ns: int, frame: MocapFrame | None, link: LinkStatus | None, out: SetpointBatch) -> None:
        """One tick: estimate, plan, control, check; fills `out` in place. Never raises."""
        try:
            self._step(int(t_ns), frame, link, out)
        except Exception as exc:  # a bug must not stop the stream: everything airborne descends
            self.internal_errors += 1
            self.events.append(
                Event(int(t_ns), -1, EventKind.INTERNAL_ERROR, f"internal error {type(exc).__name__}: {exc}")
            )
            self._fail_safe(int(t_ns), out)

    def _step(self, t_ns: int, frame: MocapFrame | None, link: LinkStatus | None, out: SetpointBatch) -> None:
        self.t_ns = t_ns
        est = self.est
        acc = self.ctrl.acc_cmd
        if np.count_nonzero(acc):  # zero already while nothing flies
            acc[~self.flying_mask | self.blind] = 0.0
        est.step(t_ns, frame, acc, self._acc_prev)
        np.copyto(self._acc_prev, acc)
        phases = self._phase
        # Drones that fly or may take off in this tick: the per-drone checks look only at them.
        awake = [i for i, ph in enumerate(phases) if ph not in RESTING]
        if frame is not None and awake:
            self._attitude(frame, awake)
        if link is not None:
            np.copyto(self.link_ok, link.link_ok[: self.n])
            np.copyto(self.battery_v, link.battery_v[: self.n])
        health = est.health.tolist()
        flying_now = [i for i, ph in enumerate(phases) if ph not in GROUNDED]
        issue = [False] * self.n
        if len(flying_now) > SCALAR_CONTROL_MAX:
            # Safety conditions, vectorised; the per-drone logic looks closer only where one is raised.
            issue = raised_conditions(
                self.arena,
                self.limits,
                pos_m=est.pos_m,
                tilt_rad=self.tilt_rad,
                link_ok=self.link_ok,
                battery_v=self.battery_v,
            ).tolist()
        elif flying_now:
            # The same conditions for a few drones, in plain floats.
            fence = self.arena.inside_geofence_at
            tilt_max, critical = self.max_tilt_fault_rad, self.critical_battery_v
            for i in flying_now:
                x, y, z = est.pos_m[i].tolist()
                issue[i] = (
                    float(self.tilt_rad[i]) > tilt_max
                    or not fence(x, y, z)
                    or not self.link_ok[i]
                    or float(self.battery_v[i]) < critical
                )
        for i in range(self.n):
            ph = phases[i]
            if ph in GROUNDED:
                if ph is DronePhase.WAITING:
                    self._try_start(i, t_ns)
                elif ph is DronePhase.ON_PAD and not self._seen_once[i] and health[i] != Health.LOST:
                    self._first_fix(i)
                continue
            self._fly_logic(i, t_ns, health[i], issue[i])

        flying = self.flying_mask
        flying_list = [ph not in GROUNDED for ph in phases]
        flying[:] = flying_list
        if not any(flying_list):
            # Everything rests, motors off: no control to compute, and no blind landing.
            out.mode[:] = SetpointMode.MOTORS_OFF
            out.roll_deg.fill(0.0)
            out.pitch_deg.fill(0.0)
            out.yaw_rate_dps.fill(0.0)
            out.thrust.fill(0)
            return
        closed = flying & ~self.blind
        rows = closed.nonzero()[0].tolist()
        if rows:
            integrate = self.integrate_mask
            integrate.fill(False)
            for i in rows:
                integrate[i] = est.pos_m[i, 2] > self._integrate_above_z
            # A few drones: the control law in plain floats; many: vectorised (the same numbers).
            compute = (
                self.ctrl.compute if len(rows) > SCALAR_CONTROL_MAX else partial(self.ctrl.compute_rows, rows)
            )
            compute(
                dt_s=self.period_s,
                ref_p=self.ref_pos,
                ref_v=self.ref_vel,
                ref_a=self.ref_acc,
                ref_j=self.ref_jerk,
                est_p=est.pos_m,
                est_v=est.vel_m_s,
                yaw_rad=self.yaw_rad,
                integrate=self.integrate_mask,
                roll_deg=self._roll,
                pitch_deg=self._pitch,
                yaw_rate_dps=self._yaw_rate,
                thrust=self._thrust,
            )
        if np.count_nonzero(self.blind):
            self._blind_setpoints()
        self._separation_guard(closed)
        # Flying drones get their setpoints, grounded ones motors-off zeros.
        out.mode.fill(SetpointMode.MOTORS_OFF)
        out.roll_deg.fill(0.0)
        out.pitch_deg.fill(0.0)
        out.yaw_rate_dps.fill(0.0)
        out.thrust.fill(0)
        fly = int(SetpointMode.FLY)
        for i, up in enumerate(flying_list):
            if up:
                out.mode[i] = fly
                out.roll_deg[i] = self._roll[i]
                out.pitch_deg[i] = self._pitch[i]
                out.yaw_rate_dps[i] = self._yaw_rate[i]
                out.thrust[i] = self._thrust[i]

    # ------------------------------------------------------------------------------------------
    # Per-drone logic

    def _fly_logic(self, i: int, t_ns: int, health: int, issue: bool) -> None:
        est = self.est
        if self.blind[i]:
            if health == Health.FRESH:
                self.blind[i] = False
                self.ref_pos[i] = est.pos_m[i]
                self.ref_vel[i] = 0.0
                self.ref_acc[i] = 0.0
                self.ctrl.int_xy[i] = 0.0
                self._begin_in_air(i, descend_in_place_plan(self.arena, est.pos_m[i]), MISSION_HERE)
            elif t_ns >= self.blind_until_ns[i]:
                self._set_down(i, "landed blind (no pose)")
            return
        # Safety checks in order of severity.
        if health == Health.LOST:
            self._start_blind(i, t_ns)
            return
        if issue and self._safety_action(i):
            return
        self._follow(i, t_ns, health)

    def _safety_action(self, i: int) -> bool:
        """Act on a raised safety condition; True if the drone's flight was changed."""
        if self.tilt_rad[i] > self.max_tilt_fault_rad:
            self._fault(i, "tumble")
            return True
        p = self.est.pos_m[i]
        if not self.arena.inside_geofence(p, -self.geofence_hard_margin_m):
            self._fault(i, "geofence breach")
            return True
        if self.mission[i] != MISSION_HERE:
            if not self.arena.inside_geofence(p):
                self._event(i, EventKind.GEOFENCE_LAND, "outside the geofence: landing in place")
                self.land_in_place(i)
                return True
            if not self.link_ok[i]:
                self._event(i, EventKind.LINK_LOST_LAND, "link lost: landing in place")
                self.land_in_place(i)
                return True
            if np.isfinite(self.battery_v[i]) and self.battery_v[i] < self.critical_battery_v:
                self._event(i, EventKind.BATTERY_LAND, "battery critical: landing in place")
                self.land_in_place(i)
                return True
        return False

    def _follow(self, i: int, t_ns: int, health: int) -> None:
        """Holds, one trajectory step, and the move to the next segment or the landing."""
        # Holds.
        if health == Health.COASTING:
            if not self.hold[i] & HOLD_POSE:
                self._hold(i, HOLD_POSE)
        elif self.hold[i] & HOLD_POSE:
            self.hold[i] &= ~HOLD_POSE
        seg = self.traj.segment[i]
        if self.hold_takeoffs:
            if (
                seg is not None
                and seg.onto_board
                and seg.kind in (SegmentKind.DESCENT, SegmentKind.TOUCHDOWN)
            ):
                self._hold_for_hand(i)
        elif self.hold[i] & HOLD_HAND:
            self.hold[i] &= ~HOLD_HAND

        done = self.traj.step(i)
        plan = self.plans[i]
        if plan is not None and self.hold[i]:
            plan.t0_s += self.period_s
        seg = self.traj.segment[i]
        if seg is not None and seg.kind is SegmentKind.HOLD and not self.hold[i]:
            done = True  # the reason to hold is gone: carry on at once
        if seg is not None and seg.kind is SegmentKind.TOUCHDOWN and not self.segs[i] and not self.hold[i]:
            self._confirm_landing(i, t_ns)
            return
        if not done:
            return
        if self.hold[i]:
            self._phase[i] = DronePhase.HOLDING
            return
        if self.segs[i]:
            nxt = self.segs[i][0]
            if self.hold_takeoffs and nxt.onto_board:
                self._phase[i] = DronePhase.HOLDING
                return
            self.segs[i].pop(0)
            self.traj.start(i, nxt)
            self._phase[i] = self._phase_for(i, nxt)
            if nxt.kind is SegmentKind.TOUCHDOWN:
                self.touchdown_since_ns[i] = 0
            return
        # Finished something that does not end on the ground (a hold with nothing after it).
        self._phase[i] = DronePhase.HOLDING

    def _confirm_landing(self, i: int, t_ns: int) -> None:
        """During the touchdown: once mocap shows the drone stopped at its resting height for a few
        frames, the surface carries it and the motors go off."""
        seg = self.traj.segment[i]
        assert seg is not None  # called during the touchdown segment
        if self.touchdown_since_ns[i] == 0:
            self.touchdown_since_ns[i] = t_ns
        rest_z = seg.target_m[2] + TOUCHDOWN_DEPTH_M
        p, v = self.est.pos_m[i], self.est.vel_m_s[i]
        on_ground = p[2] < rest_z + 0.01 and abs(v[2]) < 0.08 and float(np.hypot(v[0], v[1])) < 0.08
        self.confirm[i] = self.confirm[i] + 1 if on_ground else 0
        waited = t_ns - self.touchdown_since_ns[i]
        if self.confirm[i] >= 3 or (waited > 3_000_000_000 and p[2] < rest_z + 0.03):
            self._landed(i, t_ns)

    def _landed(self, i: int, t_ns: int) -> None:
        self.traj.stop(i)
        self.plans[i] = None
        self.ctrl.reset(i)
        self.confirm[i] = 0
        self.hold[i] = 0
        self.mission_end_ns[i] = t_ns
        p = self.est.pos_m[i]
        mission = self.mission[i]
        self.mission[i] = None
        if mission == MISSION_CELL:
            self.cell_of[i] = self.goal_cell[i]
            self.goal_cell[i] = None
            self._phase[i] = DronePhase.LANDED
            self._event(i, EventKind.LANDED_ON_CELL, f"landed on cell {self.cell_of[i]}")
            return
        self.goal_cell[i] = None
        self.cell_of[i] = self._cell_under(p)
        if self._near_pad(i, p):
            self._phase[i] = DronePhase.ON_PAD
            self._event(i, EventKind.HOME_ON_PAD, "home on its pad")
        elif self.cell_of[i] is not None:
            self._phase[i] = DronePhase.LANDED
            self._event(i, EventKind.LANDED_ON_CELL, f"landed on cell {self.cell_of[i]}")
        else:
            self._phase[i] = DronePhase.DOWN
            self._event(i, EventKind.LANDED_AWAY, "landed away from its pad")

    def _phase_for(self, i: int, seg: Segment) -> DronePhase:
        if seg.kind is SegmentKind.HOLD:
            return DronePhase.HOLDING
        m = self.mission[i]
        if m == MISSION_PAD:
            return DronePhase.RETURNING
        if m == MISSION_HERE:
            return DronePhase.LANDING_IN_PLACE
        return {
            SegmentKind.CLIMB: DronePhase.TAKING_OFF,
            SegmentKind.TRANSIT: DronePhase.TRANSIT,
            SegmentKind.DESCENT: DronePhase.DESCENDING,
            SegmentKind.TOUCHDOWN: DronePhase.DESCENDING,
        }[seg.kind]

    def _stop_point(self, i: int) -> tuple[float, float, float]:
        """Where the reference can come to rest soon from its current state (a braking target)."""
        v = self.ref_vel[i]
        a = self.arena.max_acceleration_m_s2
        p = self.ref_pos[i] + v * np.abs(v) / (2.0 * a)
        return (float(p[0]), float(p[1]), float(p[2]))

    def _hold(self, i: int, reason: int) -> None:
        """Stop in the air; the interrupted segment resumes when every hold reason is gone."""
        self.hold[i] |= reason
        cur = self.traj.segment[i]
        if cur is not None and cur.kind is not SegmentKind.HOLD:
            self.segs[i].insert(0, cur)
        if cur is None or cur.kind is not SegmentKind.HOLD:
            v, a, j = limits_of(self.arena)
            self.traj.start(i, Segment(SegmentKind.HOLD, self._stop_point(i), v, a, j))
            self._phase[i] = DronePhase.HOLDING
            self._event(i, _HOLD_KIND[reason], f"holding ({_hold_text(reason)})")

    def _hold_for_hand(self, i: int) -> None:
        """A hand is over the board: climb back to the transit altitude above the cell and wait."""
        self.hold[i] |= HOLD_HAND
        plan = self.plans[i]
        z = plan.layer_z_m if plan is not None else float(self.layers_m[0])
        x, y = float(self.ref_pos[i, 0]), float(self.ref_pos[i, 1])
        v, a, j = limits_of(self.arena)
        self.segs[i] = list(self.final_segs[i])
        self.traj.start(i, Segment(SegmentKind.HOLD, (x, y, z), v, a, j))
        self._phase[i] = DronePhase.HOLDING
        self._event(i, EventKind.HOLD_HAND, "holding at altitude: hand over the board")

    def _separation_guard(self, closed: np.ndarray) -> None:
        """Last line behind the planned separation: if two airborne references (looked 0.3 s ahead)
        come inside both separations, the later-scheduled drone stops until they are clear.
        closed: the drones flying on their pose (not blind)."""
        idx = closed.nonzero()[0]
        held = self.hold
        if idx.size < 2:  # nobody to keep apart from
            for i in idx.tolist():
                held[i] &= ~HOLD_SEPARATION
            return
        want = separation_yield(
            self.ref_pos[idx],
            self.ref_vel[idx],
            self.mission_start_ns[idx],
            h_sep_m=self.arena.separation_horizontal_m,
            v_sep_m=self.arena.separation_vertical_m,
            lookahead_s=self.limits.lookahead_s,
        )
        for k, i in enumerate(idx.tolist()):
            has = bool(held[i] & HOLD_SEPARATION)
            if want[k] and not has:
                self._hold(i, HOLD_SEPARATION)
            elif has and not want[k]:
                held[i] &= ~HOLD_SEPARATION

    # ------------------------------------------------------------------------------------------
    # Scheduling

    def _schedule(
        self,
        i: int,
        start: np.ndarray,
        goal_surface: np.ndarray,
        *,
        goal_on_board: bool,
        start_on_board: bool,
        mission: str,
    ) -> bool:
        now_s = self.t_ns * 1e-9
        cands = []
        for z in self.layers_m:
            segs = landing_plan(
                self.arena,
                start,
                goal_surface,
                float(z),
                goal_on_board=goal_on_board,
                start_on_board=start_on_board,
            )
            try:
                cands.append((segs, self._planned(i, start, segs, float(z), now_s)))
            except ValueError as exc:  # Ruckig refused this layer's plan: try the others
                self._event(i, EventKind.NO_PLAN, f"no plan at layer {float(z):.2f} m ({exc})")
        if not cands:
            return False
        others = [p for j, p in enumerate(self.plans) if p is not None and j != i]
        statics = self._static_positions(exclude=i)
        found = first_clear_start([c[1] for c in cands], others, statics, *self._plan_sep(), now_s=now_s)
        if found is None:
            self._event(i, EventKind.NO_CLEAR_START, "no clear start found")
            return False
        k, t0 = found
        segs, plan = cands[k]
        self.plans[i] = plan
        self.segs[i] = list(segs)
        self.final_segs[i] = list(segs[2:])
        self.mission[i] = mission
        self.start_after_ns[i] = round(t0 * 1e9)
        self.mission_start_ns[i] = self.t_ns
        self.mission_end_ns[i] = 0
        # The time-optimal reference: the same path flown rest to rest, touching down at the resting height.
        exact = landing_plan(
            self.arena,
            start,
            goal_surface,
            plan.layer_z_m,
            goal_on_board=goal_on_board,
            touchdown_depth_m=0.0,
        )
        try:
            self.planned_duration_s[i] = plan_duration_s(start, exact)
        except ValueError:
            self.planned_duration_s[i] = np.nan
        self._phase[i] = DronePhase.WAITING
        self._event(
            i,
            EventKind.SCHEDULED,
            f"scheduled ({mission}) at layer {plan.layer_z_m:.2f} m, start in {t0 - now_s:.2f} s",
        )
        return True

    def _planned(
        self, i: int, start: np.ndarray, segs: list[Segment], z: float, t0_s: float
    ) -> PlannedFlight:
        samples = sample_plan(start, segs, DT_S)
        level = [seg for seg in segs if seg.kind is SegmentKind.TRANSIT]
        end = (level[0] if level else segs[-1]).target_m[:2]
        transit = np.array([start[:2], end], dtype=float)
        return PlannedFlight(drone=i, t0_s=t0_s, samples_m=samples, layer_z_m=z, transit_xy=transit)

    def _plan_sep(self) -> tuple[float, float]:
        """Separations the plans keep: the configured ones plus a margin for tracking error."""
        return (
            self.arena.separation_horizontal_m + PLAN_MARGIN_H_M,
            self.arena.separation_vertical_m + PLAN_MARGIN_V_M,
        )

    def _static_positions(self, exclude: int) -> np.ndarray:
        rows = [
            self.est.pos_m[j] if self._seen_once[j] else self.ref_pos[j]
            for j in range(self.n)
            if j != exclude and self.plans[j] is None  # resting, or flying without a recorded plan
        ]
        return np.array(rows) if rows else np.zeros((0, 3))

    def _try_start(self, i: int, t_ns: int) -> None:
        if self.hold_takeoffs or t_ns < self.start_after_ns[i]:
            return
        if self.est.health[i] != Health.FRESH or not self.link_ok[i]:
            return
        plan = self.plans[i]
        now_s = t_ns * 1e-9
        if plan is not None and now_s - plan.t0_s > RECHECK_SLIP_S:
            others = [p for j, p in enumerate(self.plans) if p is not None and j != i]
            found = first_clear_start(
                [plan],
                others,
                self._static_positions(exclude=i),
                *self._plan_sep(),
                now_s=now_s,
                max_delay_s=0.0,
            )
            if found is None:
                self.start_after_ns[i] = t_ns + 250_000_000
                plan.t0_s = now_s + 0.25
                return
        if plan is not None:
            plan.t0_s = now_s  # the others' checks see the flight as it really starts
        seg = self.segs[i].pop(0)
        self.ctrl.reset(i)
        self.traj.start(i, seg, from_rest_at=self.est.pos_m[i])
        self.cell_of[i] = None
        self._phase[i] = self._phase_for(i, seg)
        self.confirm[i] = 0
        self.takeoff_ns[i] = t_ns
        self._event(i, EventKind.TAKE_OFF, "take-off")

    def _begin_in_air(self, i: int, segs: list[Segment], mission: str) -> None:
        """Replace whatever the drone was flying with segs, from its current reference state."""
        if (
            len(segs) > 1
            and segs[0].kind is SegmentKind.CLIMB
            and abs(self.ref_pos[i, 2] - segs[0].target_m[2]) < 0.05
        ):
            segs = segs[1:]  # already at the transit altitude: turn towards the new goal at once
        self.mission[i] = mission
        self.hold[i] = 0
        first, rest = segs[0], segs[1:]
        self.segs[i] = list(rest)
        self.final_segs[i] = list(segs[-2:]) if len(segs) >= 2 else list(segs)
        self.traj.start(i, first)
        self._phase[i] = self._phase_for(i, first)
        plan = self.plans[i]
        if plan is not None:
            try:
                self.plans[i] = self._planned(
                    i, self.ref_pos[i].copy(), segs, plan.layer_z_m, self.t_ns * 1e-9
                )
            except ValueError:
                self.plans[i] = None  # the guard still keeps it apart from the others
        self.mission_start_ns[i] = self.t_ns
        self._event(i, EventKind.REPLANNED, f"replanned ({mission})")

    def _cancel_wait(self, i: int) -> None:
        self.plans[i] = None
        self.segs[i] = []
        self.mission[i] = None
        self.goal_cell[i] = None
        self._phase[i] = DronePhase.ON_PAD if self._near_pad(i, self.est.pos_m[i]) else DronePhase.DOWN
        if self.cell_of[i] is not None:
            self._phase[i] = DronePhase.LANDED

    # ------------------------------------------------------------------------------------------
    # Faults and helpers

    def _fault(self, i: int, reason: str, kind: EventKind = EventKind.FAULT) -> None:
        self._phase[i] = DronePhase.FAULT
        self.fault_reason[i] = reason
        self.traj.stop(i)
        self.plans[i] = None
        self.segs[i] = []
        self.mission[i] = None
        self.goal_cell[i] = None
        self.hold[i] = 0
        self.blind[i] = False
        self._event(i, kind, f"fault: {reason}")

    def _set_down(self, i: int, why: str) -> None:
        self.blind[i] = False
        self.traj.stop(i)
        self.plans[i] = None
        self.segs[i] = []
        self.mission[i] = None
        self.goal_cell[i] = None
        self.hold[i] = 0
        self._phase[i] = DronePhase.DOWN
        self._event(i, EventKind.SET_DOWN, why)

    def _start_blind(self, i: int, t_ns: int) -> None:
        """Pose lost in the air: level, slightly less than hover thrust, motors off after the time
        a fall from the last known height takes at that rate (plus a margin)."""
        self.blind[i] = True
        self._phase[i] = DronePhase.LANDING_IN_PLACE
        self.mission[i] = MISSION_HERE
        self.traj.stop(i)
        p = self.est.pos_m[i]
        h = max(float(p[2] - self.arena.surface_z(p[None, :2])[0]), 0.0)
        self.blind_until_ns[i] = t_ns + int((np.sqrt(2.0 * h / 0.3) + 0.7) * 1e9)
        self._event(i, EventKind.POSE_LOST_BLIND, "pose lost: landing blind")

    def _blind_setpoints(self) -> None:
        b = self.blind
        self._roll[b] = 0.0
        self._pitch[b] = 0.0
        self._yaw_rate[b] = 0.0
        hover = self.ctrl.hover_thrust_frac()[b]
        self._thrust[b] = (np.clip(hover * 0.97, 0.1, 0.9) * 65535).astype(np.uint16)

    def _fail_safe(self, t_ns: int, out: SetpointBatch) -> None:
        try:
            for i in range(self.n):
                if self._phase[i] not in GROUNDED and not self.blind[i]:
                    self._start_blind(i, t_ns)
            self._blind_setpoints()
            flying = np.array([p not in GROUNDED for p in self._phase])
            out.mode[:] = np.where(flying, SetpointMode.FLY, SetpointMode.MOTORS_OFF)
            out.roll_deg[:] = 0.0
            out.pitch_deg[:] = 0.0
            out.yaw_rate_dps[:] = 0.0
            out.thrust[:] = np.where(flying, self._thrust, 0)
        except Exception:
            out.mode[:] = SetpointMode.FLY
            out.roll_deg[:] = 0.0
            out.pitch_deg[:] = 0.0
            out.yaw_rate_dps[:] = 0.0
            out.thrust[:] = int(0.42 * 65535)

    def _attitude(self, frame: MocapFrame, rows: list[int]) -> None:
        """Yaw and tilt of the given drones from the frame's quaternions (where seen)."""
        quats, seen = frame.quaternions_xyzw, frame.seen
        for i in rows:
            x, y, z, w = quats[i].tolist()
            if not seen[i] or not math.isfinite(x + y + z + w):
                continue
            self.yaw_rad[i] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            cos_tilt = 1.0 - 2.0 * (x * x + y * y)  # body z . world z
            self.tilt_rad[i] = math.acos(min(max(cos_tilt, -1.0), 1.0))

    def _first_fix(self, i: int) -> None:
        self._seen_once[i] = True
        p = self.est.pos_m[i]
        self.ref_pos[i] = p
        if not self._near_pad(i, p):
            self.cell_of[i] = self._cell_under(p)
            self._phase[i] = DronePhase.LANDED if self.cell_of[i] is not None else DronePhase.DOWN
            self._event(i, EventKind.FOUND_AWAY, "found away from its pad")

    def _near_pad(self, i: int, p: np.ndarray) -> bool:
        pad = self.arena.pads_m[i]
        return bool(
            np.hypot(*(p[:2] - pad[:2])) <= self.arena.pad_radius_m and abs(p[2] - self.rest_z_pad[i]) < 0.05
        )

    def _on_board(self, p: np.ndarray) -> bool:
        half = self.arena.board_size_m / 2.0
        return bool(np.all(np.abs(p[:2] - self.arena.board_center_m) <= half))

    def _cell_under(self, p: np.ndarray) -> int | None:
        d = np.hypot(*(self.arena.cells_m[:, :2] - p[:2]).T)
        k = int(np.argmin(d))
        return k + 1 if d[k] < 0.1 else None

    def _check_drone(self, drone: int) -> int:
        if not isinstance(drone, int | np.integer) or not 0 <= int(drone) < self.n:
            raise InputError(f"drone index must be 0..{self.n - 1}, got {drone}")
        return int(drone)

    def _event(self, i: int, kind: EventKind, what: str) -> None:
        self.events.append(Event(self.t_ns, i, kind, what))


_HOLD_KIND = {
    HOLD_HAND: EventKind.HOLD_HAND,
    HOLD_POSE: EventKind.HOLD_POSE,
    HOLD_SEPARATION: EventKind.HOLD_SEPARATION,
}


def _hold_text(reason: int) -> str:
    return {HOLD_HAND: "hand over the board", HOLD_POSE: "pose stale", HOLD_SEPARATION: "separation"}.get(
        reason, "hold"
    )
