"""The per-tick flight pipeline for the whole swarm: `FlightStack`.

`step` is one pass of a loop shaped like the Crazyflie firmware's stabilizer
(crazyflie-firmware src/modules/src/stabilizer.c, `stabilizerTask`):
estimator (a filterpy Kalman filter per drone, attitude and link) -> supervisor update (every
drone's safety conditions as flags) -> commander (per drone: a take-off when its time comes, or
the supervisor's take-over, or one Ruckig step of its mission) -> separation guard -> controller
(the position PID per flying drone) -> supervisor override (blind landings, motors off) into the
caller's preallocated `SetpointBatch`. It never raises: a fault becomes a drone phase with a safe
behaviour, and the setpoint stream never stops for a flying drone.

The stages live in their own modules: `scheduling` (assignment and start times), `missions` (the
phase machine), `supervisor` (every safety rule), `control`, `estimation`, `trajectory`.

Commands (turn boundaries): `fly_to_cell`, `return_to_pad`, `return_all_to_pads`, `land_in_place`,
`emergency_stop_all`, `choose_drone_for_cell`, and the `hold_takeoffs` attribute (a hand is over the
board: nothing takes off, and drones descending onto the board climb back and wait at altitude).
Drones are 0-based, drone k belongs to pad k; cells are 1..9.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.errors import InputError
from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.flight.control import PidGains, SwarmPositionController
from swarmplay_rt.flight.estimation import Health, SwarmEstimator
from swarmplay_rt.flight.missions import MissionMachine
from swarmplay_rt.flight.safety import SafetyLimits
from swarmplay_rt.flight.scheduling import Scheduler
from swarmplay_rt.flight.state import (
    GROUNDED,
    MISSION_CELL,
    MISSION_PAD,
    MISSION_POINT,
    RESTING,
    DronePhase,
    SwarmState,
)
from swarmplay_rt.flight.supervisor import Supervisor
from swarmplay_rt.flight.trajectory import TrajectoryFollower, landing_plan
from swarmplay_rt.ports import LinkStatus, MocapFrame, SetpointBatch

__all__ = ["DronePhase", "FlightStack"]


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
        self.est = estimator or SwarmEstimator(n, period_ns=period_ns)
        self.ctrl = SwarmPositionController(n, gains)
        if hover_thrust_frac is not None:
            self.set_hover_thrust(hover_thrust_frac)
        self.state = st = SwarmState(arena, n)
        self.traj = TrajectoryFollower(
            n, self.period_s, ref_pos=st.ref_pos, ref_vel=st.ref_vel, ref_acc=st.ref_acc, ref_jerk=st.ref_jerk
        )
        self.scheduler = Scheduler(st, self.est, lim.min_battery_v)
        self.missions = MissionMachine(
            st, self.est, traj=self.traj, scheduler=self.scheduler, period_s=self.period_s
        )
        self.supervisor = Supervisor(st, self.est, self.ctrl, self.missions, lim, period_s=self.period_s)
        # The per-drone state, under the names callers and tools read.
        self.ref_pos, self.ref_vel, self.ref_acc, self.ref_jerk = (
            st.ref_pos,
            st.ref_vel,
            st.ref_acc,
            st.ref_jerk,
        )
        self.layers_m = self.scheduler.layers_m
        self.rest_z_pad = st.rest_z_pad
        self.mission, self.goal_cell, self.cell_of = st.mission, st.goal_cell, st.cell_of
        self.segs, self.plans, self.hold = st.segs, st.plans, st.hold
        self.blind, self.fault_reason = st.blind, st.fault_reason
        self.mission_start_ns, self.mission_end_ns = st.mission_start_ns, st.mission_end_ns
        self.takeoff_ns, self.planned_duration_s = st.takeoff_ns, st.planned_duration_s
        self.descent_ns, self.over_goal_ns = st.descent_ns, st.over_goal_ns
        self.touchdown_start_ns = st.touchdown_start_ns
        self.yaw_rad, self.tilt_rad = st.yaw_rad, st.tilt_rad
        self.link_ok, self.battery_v = st.link_ok, st.battery_v
        self.flying_mask = st.flying_mask
        self.events = st.events
        self.internal_errors = 0
        # The integrators learn only clear of every surface (no wind-up against the ground).
        surfaces = [arena.board_surface_z_m, float(arena.pads_m[:, 2].max()), 0.0]
        self._integrate_above_z = max(surfaces) + arena.rest_offset_m + 0.03
        self._integrate = np.zeros(n, dtype=bool)
        # The drones the controller has commanded since it last levelled them: every other drone's
        # command and attitude model are at rest already (zero), and need no levelling again.
        self._commanded = np.zeros(n, dtype=bool)
        self._acc_prev = np.zeros((n, 3))
        self._roll = np.zeros(n)
        self._pitch = np.zeros(n)
        self._yaw_rate = np.zeros(n)
        self._thrust = np.zeros(n, dtype=np.uint16)

    @property
    def hold_takeoffs(self) -> bool:
        """A hand is over the board: nothing takes off, descents onto the board climb back."""
        return self.state.hold_takeoffs

    @hold_takeoffs.setter
    def hold_takeoffs(self, value: bool) -> None:
        self.state.hold_takeoffs = bool(value)

    @property
    def t_ns(self) -> int:
        """Loop time of the last step (ns)."""
        return self.state.t_ns

    # ------------------------------------------------------------------------------------------
    # Queries

    def phase(self, drone: int) -> DronePhase:
        return self.state.phase[self._check_drone(drone)]

    def flying(self, drone: int) -> bool:
        return bool(self.flying_mask[self._check_drone(drone)])

    def any_flying(self) -> bool:
        return bool(np.count_nonzero(self.flying_mask))

    def all_on_pads(self) -> bool:
        return all(p is DronePhase.ON_PAD for p in self.state.phase)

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
        return self.state.phase[self._check_drone(drone)] is DronePhase.ON_PAD

    def set_takeoff_hold(self, held: bool) -> None:
        """The hand-over-board interlock (`hold_takeoffs`): while held nothing takes off, and a
        drone descending onto the board climbs back to transit altitude and waits."""
        self.hold_takeoffs = bool(held)

    def can_take_off(self) -> bool:
        return not self.hold_takeoffs

    def drones_away_from_pads(self) -> list[int]:
        """Drones resting somewhere other than their pad or a cell (start-up recovery)."""
        return [i for i in range(self.n) if self.state.phase[i] is DronePhase.DOWN]

    def hover_thrust(self) -> np.ndarray:
        """Learned hover thrust per drone (fraction of full thrust): worth keeping between runs."""
        return self.ctrl.hover_thrust_frac().copy()

    # ------------------------------------------------------------------------------------------
    # Commands

    def choose_drone_for_cell(self, cell: int, exclude: Collection[int] = ()) -> int | None:
        """Nearest idle drone on its pad with a fresh pose, a link and enough battery (unknown
        battery counts, after every drone with a known good one). Drones in `exclude` (0-based:
        ones that failed earlier in the game) are never chosen."""
        return self.scheduler.choose_drone_for_cell(cell, exclude)

    def fly_to_cell(self, drone: int, cell: int, *, warned_ns: int | None = None) -> bool:
        """Schedule drone (on its pad) to take off, transit and land on cell. A drone already on its
        way to a cell (not yet descending) is replanned from its current state to the new cell.
        False if refused (drone not idle, cell taken or targeted, no clear start found).
        The take-off comes no sooner than `TAKEOFF_WARNING_S` after warned_ns (loop time the
        "drone coming" cue was given; None: now)."""
        i = self._check_drone(drone)
        st = self.state
        goal = self.arena.cell_center(cell)
        if any(st.cell_of[j] == cell or st.goal_cell[j] == cell for j in range(self.n) if j != i):
            return False
        if st.firmware_locked[i]:
            return False  # restarted first (flight/supervisor.py)
        ph = st.phase[i]
        if st.mission[i] == MISSION_CELL and ph in (
            DronePhase.TAKING_OFF,
            DronePhase.TRANSIT,
            DronePhase.HOLDING,
        ):
            plan = st.plans[i]
            layer = plan.layer_z_m if plan is not None else float(self.layers_m[0])
            segs = landing_plan(self.arena, self.ref_pos[i], goal, layer, goal_on_board=True)
            self.missions.begin_in_air(i, segs, MISSION_CELL)
            st.goal_cell[i] = cell
            return True
        if ph is not DronePhase.ON_PAD:
            return False
        start = self.scheduler.start_point(i)
        ok = self.scheduler.schedule(
            i,
            start,
            goal,
            goal_on_board=True,
            start_on_board=False,
            mission=MISSION_CELL,
            warned_ns=warned_ns,
        )
        if ok:
            st.goal_cell[i] = cell
        return ok

    def fly_to(self, drone: int, target_xy_m: tuple[float, float]) -> bool:
        """Schedule drone (idle on its pad) to fly to (x, y) and land on whatever surface is there
        (benchmarks, calibration flights). False if refused."""
        i = self._check_drone(drone)
        if self.state.phase[i] is not DronePhase.ON_PAD or self.state.firmware_locked[i]:
            return False
        xy = np.asarray(target_xy_m, dtype=float)
        goal = np.array([xy[0], xy[1], float(self.arena.surface_z(xy[None, :])[0])])
        if not self.arena.inside_geofence(np.array([goal[0], goal[1], goal[2] + self.arena.rest_offset_m])):
            raise InputError(f"target {xy.tolist()} lies outside the geofence")
        start = self.scheduler.start_point(i)
        on_board = self.state.on_board(goal)
        return self.scheduler.schedule(
            i, start, goal, goal_on_board=on_board, start_on_board=False, mission=MISSION_POINT
        )

    def return_to_pad(self, drone: int) -> bool:
        """Send a drone home to its pad: from a cell, from where it was found or landed, or from
        the air (replanned from its current state). False if it cannot go now."""
        i = self._check_drone(drone)
        st = self.state
        ph = st.phase[i]
        pad = self.arena.pads_m[i]
        if ph is DronePhase.ON_PAD:
            return True
        if ph is DronePhase.FAULT or st.firmware_locked[i]:
            return False
        if ph in (DronePhase.LANDED, DronePhase.DOWN, DronePhase.WAITING):
            if ph is DronePhase.WAITING and st.mission[i] == MISSION_CELL and st.cell_of[i] is None:
                self.missions.cancel_wait(i)
                return True
            start = self.est.pos_m[i].copy()
            if not self.arena.inside_geofence_at(float(start[0]), float(start[1]), float(self.layers_m[0])):
                return False  # came down outside the fence (a drop): carried home, never flown
            on_board = st.cell_of[i] is not None or st.on_board(start)
            return self.scheduler.schedule(
                i, start, pad, goal_on_board=False, start_on_board=on_board, mission=MISSION_PAD
            )
        # In the air: replan from the current reference state at the current layer or higher.
        z = max(float(self.ref_pos[i, 2]), float(self.layers_m[0]))
        layer = float(
            self.layers_m[np.searchsorted(self.layers_m, z - 1e-6).clip(max=len(self.layers_m) - 1)]
        )
        segs = landing_plan(self.arena, self.ref_pos[i], pad, layer, goal_on_board=False)
        self.missions.begin_in_air(i, segs, MISSION_PAD)
        st.goal_cell[i] = None
        return True

    def return_all_to_pads(self) -> int:
        """Send every drone that is not home back to its pad, nearest to its pad first, each at
        the earliest start that keeps the planned flights separated. Returns how many were sent."""
        st = self.state
        order = sorted(
            (i for i in range(self.n) if st.phase[i] is not DronePhase.ON_PAD),
            key=lambda i: float(np.hypot(*(self.est.pos_m[i, :2] - self.arena.pads_m[i, :2]))),
        )
        sent = 0
        for i in order:
            if st.mission[i] == MISSION_PAD and st.phase[i] not in GROUNDED:
                continue
            if self.return_to_pad(i):
                sent += 1
        return sent

    def land_in_place(self, drone: int) -> None:
        i = self._check_drone(drone)
        ph = self.state.phase[i]
        if ph is DronePhase.WAITING:
            self.missions.cancel_wait(i)
            return
        if ph in GROUNDED:
            return
        self.missions.land_in_place(i)

    def land_all(self) -> None:
        """Every airborne drone lands where it is; scheduled take-offs are cancelled (shutdown)."""
        for i in range(self.n):
            self.land_in_place(i)

    def set_hover_thrust(self, frac: float | np.ndarray) -> None:
        """Start from known hover thrusts (fraction of full thrust, one per drone or one for all)."""
        f = np.broadcast_to(np.asarray(frac, dtype=float), (self.n,))
        if not np.all((f > 0.1) & (f < 0.9)):
            raise InputError(
                f"hover thrust must be a fraction of full thrust in (0.1, 0.9), got {f.tolist()}"
            )
        self.ctrl.set_hover_thrust_frac(f)

    def clear_fault(self, drone: int) -> bool:
        """Accept a drone in FAULT again once mocap shows it resting (after an e-stop, say); it
        becomes ON_PAD, LANDED or DOWN by where it rests. False if it is not resting."""
        i = self._check_drone(drone)
        st = self.state
        if st.phase[i] is not DronePhase.FAULT:
            return True
        p, v = self.est.pos_m[i], self.est.vel_m_s[i]
        rest_z = float(self.arena.surface_z(p[None, :2])[0]) + self.arena.rest_offset_m
        if self.est.health[i] != Health.FRESH or abs(p[2] - rest_z) > 0.03 or float(np.linalg.norm(v)) > 0.05:
            return False
        st.fault_reason[i] = None
        st.phase[i] = st.resting_phase(i, p)
        st.event(i, EventKind.FAULT_CLEARED, "fault cleared")
        return True

    def emergency_stop(self, drone: int) -> None:
        self.missions.fault(self._check_drone(drone), "emergency stop", EventKind.EMERGENCY_STOP)

    def emergency_stop_all(self) -> None:
        for i in range(self.n):
            self.missions.fault(i, "emergency stop", EventKind.EMERGENCY_STOP)

    # ------------------------------------------------------------------------------------------
    # The tick

    def step(self, t_ns: int, frame: MocapFrame | None, link: LinkStatus | None, out: SetpointBatch) -> None:
        """One tick: estimate, supervise, command, control, override; fills `out` in place. Never raises."""
        try:
            self._step(int(t_ns), frame, link, out)
        except Exception as exc:  # a bug must not stop the stream: everything airborne descends
            self.internal_errors += 1
            self.ctrl.acc_cmd.fill(0.0)  # everything airborne lands blind: nothing commanded
            self.ctrl.level(np.ones(self.n, dtype=bool))
            self._commanded.fill(False)
            self.events.append(
                Event(int(t_ns), -1, EventKind.INTERNAL_ERROR, f"internal error {type(exc).__name__}: {exc}")
            )
            self.supervisor.fail_safe(int(t_ns), out)

    def _step(self, t_ns: int, frame: MocapFrame | None, link: LinkStatus | None, out: SetpointBatch) -> None:
        st, sup, missions = self.state, self.supervisor, self.missions
        st.t_ns = t_ns
        self._estimate(t_ns, frame, link)
        health = self.est.health.tolist()
        flags = sup.update(health)
        for i in range(self.n):
            if st.phase[i] in GROUNDED:
                missions.grounded_step(i, t_ns, health[i])
            elif not sup.take_over(i, t_ns, flags[i], health[i]):
                missions.follow(i, t_ns)
        flying = [ph not in GROUNDED for ph in st.phase]
        self.flying_mask[:] = flying
        if not any(flying):
            # Everything rests, motors off: nothing to guard, control or command.
            acc = self.ctrl.acc_cmd
            if np.count_nonzero(acc):
                acc.fill(0.0)
                self.ctrl.level(~self.flying_mask)
                self._commanded.fill(False)
            self._output(flying, out)
            return
        closed = self.flying_mask & ~st.blind
        sup.keep_apart(closed)
        self._control(closed)
        self._output(flying, out)

    def _output(self, flying: list[bool], out: SetpointBatch) -> None:
        self.supervisor.override(
            flying,
            roll_deg=self._roll,
            pitch_deg=self._pitch,
            yaw_rate_dps=self._yaw_rate,
            thrust=self._thrust,
            out=out,
        )

    def _estimate(self, t_ns: int, frame: MocapFrame | None, link: LinkStatus | None) -> None:
        """Filters (with the accelerations the last commands are expected to give: zero for every
        drone the controller did not fly last tick), attitude of the drones awake, link."""
        acc = self.ctrl.acc_expected
        locked = self.state.firmware_locked
        if np.count_nonzero(locked):  # commands that cannot reach a locked firmware: no input to its filter
            acc[locked] = 0.0
        self.est.step(t_ns, frame, acc, self._acc_prev)
        np.copyto(self._acc_prev, acc)
        if frame is not None:
            self._attitude(frame)
        if link is not None:
            np.copyto(self.link_ok, link.link_ok[: self.n])
            np.copyto(self.battery_v, link.battery_v[: self.n])

    def _attitude(self, frame: MocapFrame) -> None:
        """Yaw and tilt from the frame's quaternions, for drones that fly or may take off."""
        awake = [i for i, ph in enumerate(self.state.phase) if ph not in RESTING]
        if not awake:
            return
        quats, seen = frame.quaternions_xyzw.tolist(), frame.seen.tolist()
        for i in awake:
            if not seen[i]:
                continue
            x, y, z, w = quats[i]
            if not math.isfinite(x + y + z + w):
                continue
            self.yaw_rad[i] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            cos_tilt = 1.0 - 2.0 * (x * x + y * y)  # body z . world z
            self.tilt_rad[i] = math.acos(min(max(cos_tilt, -1.0), 1.0))

    def _control(self, closed: np.ndarray) -> None:
        """The position PID for every drone flying on its pose; integrators only clear of surfaces."""
        rows = closed.nonzero()[0].tolist()
        # The others are commanded nothing by the controller: those it commanded until now are
        # levelled (the rest are already).
        stale = self._commanded & ~closed
        if np.count_nonzero(stale):
            self.ctrl.acc_cmd[stale] = 0.0
            self.ctrl.level(stale)
        np.copyto(self._commanded, closed)
        if not rows:
            return
        est = self.est
        np.greater(est.pos_m[:, 2], self._integrate_above_z, out=self._integrate)
        self._integrate &= closed
        # Learn only from flight the commands shape: with the link down the drone flies its last
        # setpoint (the firmware levels it, then cuts it), so what the error shows then is not the
        # hover thrust (learning it wound a dropped drone's hover down to its floor, and after its
        # restart it could not lift).
        self._integrate &= self.state.link_ok
        self.ctrl.compute(
            dt_s=self.period_s,
            ref_p=self.ref_pos,
            ref_v=self.ref_vel,
            ref_a=self.ref_acc,
            ref_j=self.ref_jerk,
            est_p=est.pos_m,
            est_v=est.vel_m_s,
            yaw_rad=self.yaw_rad,
            integrate=self._integrate,
            roll_deg=self._roll,
            pitch_deg=self._pitch,
            yaw_rate_dps=self._yaw_rate,
            thrust=self._thrust,
            rows=rows,
        )

    def _check_drone(self, drone: int) -> int:
        if not isinstance(drone, int | np.integer) or not 0 <= int(drone) < self.n:
            raise InputError(f"drone index must be 0..{self.n - 1}, got {drone}")
        return int(drone)
