"""Quadrotor physics for N Crazyflie 2.x drones, vectorised over the drone axis (numpy).

Input is the bytes cflib's `send_setpoint` puts on the radio, decoded as the firmware does
(sim.firmware, with its sources): attitude.roll and attitude.pitch in degrees (the firmware's own
sign: pitch positive = nose up, so a positive cflib pitch, which cflib negates, is nose down),
attitudeRate.yaw in degrees per second (counter-clockwise; cflib's yaw rate negated), thrust
0..60000. The drone is the identified model of sim.crazyflie_model (numbers and sources there):
- per drone (seeded): mass, the thrust of its four motors against Bitcraze's measured curve, an
  attitude trim (the IMU not level with the rotors), a motor time constant of 30-50 ms;
- thrust: battery-compensated as in the firmware (the 16-bit thrust means newtons; the PWM that
  gives them is computed from the measured curve and the low-passed battery voltage), so thrust
  falls only when the battery under load cannot supply the motor voltage, or, with compensation
  off (firmware built without it), with the battery voltage directly; each drone's rotor speed
  follows its command with a first-order lag (thrust as the square of rotor speed);
- the onboard attitude loop as a second-order response fitted to the firmware's cascaded PID
  (wn, zeta of crazyflie_model); it acts only while the motors turn; yaw follows the yaw rate;
- rotor drag linear in velocity (Förster), ground effect over whatever lies below (Cheeseman and
  Bennett), the downwash of drones above (`downwash`), an external acceleration per drone (drafts
  and gusts of sim.disturbances);
- firmware behaviour: thrust locked from boot until a zero-thrust setpoint; below 1000 it is 0,
  above 60000 capped; without setpoints for 0.5 s the drone levels (thrust kept); after 2 s a drone
  still thrusting stops its motors and stays locked until rebooted (`estopped`), as after an
  emergency stop;
- resting on whatever lies below (pad, board, floor): no sinking, static friction while the thrust
  cannot lift the drone.
Frame: world z up. With yaw 0 the body x axis is world x; nose-up pitch accelerates towards -x and
positive roll (right side down) towards -y.

Speed: commands are latched once per mocap period; drones at rest are left out; a drone clear of
every surface is integrated over the period in closed form (sim.free_flight: all attitude, motor
and drag recurrences are linear at constant command); a handful of drones is stepped in plain
floats (sim.float_steps). The thrust curve and the firmware's battery compensation are in
sim.thrust.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.sim import crazyflie_model as cf
from swarmplay_rt.sim.firmware import (
    WDT_SHUTDOWN_NS,
    WDT_STABILIZE_NS,
    ZERO_PAYLOAD,
    decode_rpyt,
    setpoint_thrust,
)
from swarmplay_rt.sim.float_steps import LEVEL_REST_RAD, MOTOR_STOP_FRAC, steps_in_floats
from swarmplay_rt.sim.floor import FloorLookup
from swarmplay_rt.sim.free_flight import free_flight
from swarmplay_rt.sim.thrust import FULL_THRUST_N, THRUST_MAX_RAW, thrust_fraction, thrust_fractions

GRAVITY_M_S2 = cf.GRAVITY_M_S2
NEVER_NS = -(2**62)
_ZERO_DECODED = decode_rpyt(ZERO_PAYLOAD)
_ZERO_THRUST = setpoint_thrust(_ZERO_DECODED[3], False)
# Up to this many drones to integrate, each is stepped in plain floats; more, in arrays.
SCALAR_MAX_DRONES = 6
# Downwash is looked for within this box below a thrusting drone (x, y half-widths, depth; m).
DOWNWASH_REACH_M = (0.5, 0.5, 1.5)
# What math.radians multiplies by (mathmodule.c: degToRad = Py_MATH_PI / 180.0), bit for bit.
_DEG_TO_RAD = math.pi / 180.0
# Per-drone rows of an (n, 3) array read out as lists, whose rows the scalar paths replace with tuples.
_Rows = list[Sequence[float]]


class QuadrotorPhysics:
    """State and integrator of the swarm. All arrays have the drone axis first.

    pos_m, vel_m_s: (n, 3). att_rad: (n, 3) roll, pitch (nose up), yaw; att_rate_rad_s: (n, 2) roll
    and pitch rates. thrust_frac: (n,) thrust the motors give, as a fraction of FULL_THRUST_N. The
    latest setpoint per drone lives in sp_* arrays, written by the simulated radio; sp_time_ns is
    when each drone last received one. supply_v: battery voltage under load (set by the world),
    vbat_filtered: the firmware's low-passed reading of it. ext_acc_m_s2: (n, 3) external
    acceleration (drafts, gusts), constant over a latch period.
    """

    def __init__(
        self,
        arena: Arena,
        n_drones: int,
        rng: np.random.Generator,
        *,
        params: cf.DroneParams | None = None,
        variation: cf.DroneVariation | None = None,
        thrust_compensation: bool = True,
        attitude_wn_rad_s: float = cf.ATTITUDE_WN_RAD_S,
        attitude_zeta: float = cf.ATTITUDE_ZETA,
        drag_scale: float = 1.0,
    ) -> None:
        self.arena = arena
        self.n = n = int(n_drones)
        p = params or cf.draw_drones(n, rng, variation)
        self.params = p
        self.mass_kg = p.mass_kg.astype(float).copy()
        self.thrust_gain = p.thrust_gain.astype(float).copy()
        self.trim_rad = p.trim_rad.astype(float).copy()
        self.motor_tau_s = p.motor_tau_s.astype(float).copy()
        self.internal_resistance_ohm = p.internal_resistance_ohm.astype(float).copy()
        self.thrust_compensation = thrust_compensation
        self.wn = float(attitude_wn_rad_s)
        self.zeta = float(attitude_zeta)
        self.drag_scale = float(drag_scale)
        self.pos_m = np.zeros((n, 3))
        self.vel_m_s = np.zeros((n, 3))
        self.att_rad = np.zeros((n, 3))
        self.att_rate_rad_s = np.zeros((n, 2))
        self.thrust_frac = np.zeros(n)
        self.supply_v = np.full(n, cf.BATTERY_FULL_V)
        self.vbat_filtered = np.full(n, cf.BATTERY_FULL_V)
        self.ext_acc_m_s2 = np.zeros((n, 3))
        # Thrust multipliers of the period: ground effect and the downwash of drones above.
        self.ground_factor = np.ones(n)
        self.downwash_factor = np.ones(n)
        # Roll (deg), pitch (deg), yaw rate (deg/s) side by side; the named arrays are its columns.
        self._sp_att = np.zeros((n, 3))
        self.sp_roll_deg = self._sp_att[:, 0]
        self.sp_pitch_deg = self._sp_att[:, 1]
        self.sp_yaw_rate_dps = self._sp_att[:, 2]
        self.sp_thrust = np.zeros(n)
        self.sp_time_ns = np.full(n, NEVER_NS, dtype=np.int64)
        # Every drone's setpoint after the zero-thrust packet (its decode, once).
        self._zero_sp_att = np.array([_ZERO_DECODED[:3]] * n, dtype=float).reshape(n, 3)
        # The firmware's thrust lock (crtp_commander_rpyt.c), set at boot.
        self.thrust_locked = np.ones(n, dtype=bool)
        # The supervisor's "locked" state (emergency stop, or the 2 s watchdog in flight): motors
        # off until the drone is rebooted (cleared by hand).
        self.estopped = np.zeros(n, dtype=bool)
        self.in_contact = np.ones(n, dtype=bool)
        self._floor_z = np.zeros(n)
        self._cmd_att = np.zeros((n, 3))  # roll, pitch targets (with trim), yaw rate (rad/s)
        self._cmd_thrust = np.zeros(n)  # target thrust fraction of the period
        self._torque = np.zeros(n, dtype=bool)  # motors turning: the attitude loop acts
        self._thrust_to_acc = np.zeros(n)
        # (x, y) each drone's floor was last looked up at (plain floats: compared every period).
        self._floor_xy: list[list[float]] = [[math.nan, math.nan] for _ in range(n)]
        self._floor_lookup = FloorLookup(arena, n)
        self._power_cache: dict[tuple[float, int], tuple[np.ndarray, ...]] = {}
        self.drag_per_s = np.zeros((n, 3))
        self.set_mass(self.mass_kg)
        # Set by latch_commands: drones at a fixed point of the integration, and the others.
        self.resting = np.zeros(n, dtype=bool)
        self.active = np.arange(n)
        self._resting_list: list[bool] | None = None  # `resting` as a list (few drones)
        # The bytes of n, 2n, 3n float zeros and of n True: what `_still_at_rest` compares with.
        self._zero_bytes = {k: bytes(8 * k * n) for k in (1, 2, 3)}
        self._all_true_bytes = np.ones(n, dtype=bool).tobytes()

    def set_mass(self, mass_kg: np.ndarray | float) -> None:
        """Drone masses (kg) and what follows from them: the rotor drag at hover (Förster's linear
        drag times the summed rotor speed, per unit mass)."""
        self.mass_kg[:] = mass_kg
        hover_per_motor = self.mass_kg * GRAVITY_M_S2 / 4.0
        omega_sum = 4.0 * cf.rotor_speed_rad_s(hover_per_motor)
        k = np.asarray(cf.ROTOR_DRAG_KG_PER_RAD)
        self.drag_per_s[:] = self.drag_scale * k[None, :] * omega_sum[:, None] / self.mass_kg[:, None]
        self._power_cache.clear()

    def place_at_rest(self, drone: int, xyz: np.ndarray) -> None:
        """Put a drone at rest on the surface below (x, y); z of xyz is ignored."""
        floor = float(self.arena.surface_z(np.asarray(xyz[:2])[None, :])[0]) + self.arena.rest_offset_m
        self.pos_m[drone] = (xyz[0], xyz[1], floor)
        self.vel_m_s[drone] = 0.0
        self.att_rad[drone, :2] = 0.0
        self.att_rate_rad_s[drone] = 0.0
        self.thrust_frac[drone] = 0.0
        self.in_contact[drone] = True
        self._floor_z[drone] = floor
        self._floor_xy[drone] = [float(xyz[0]), float(xyz[1])]
        self._floor_lookup.forget(drone)

    def receive(self, t_ns: int, drone: int, payload: bytes) -> None:
        """One cflib setpoint packet (the payload of header 0x3C) reaching a drone's firmware:
        the firmware's decode (sim.firmware) into the drone's setpoint."""
        roll, pitch, yaw_rate, raw = decode_rpyt(payload)
        if raw == 0:
            self.thrust_locked[drone] = False
        self._sp_att[drone] = (roll, pitch, yaw_rate)
        self.sp_thrust[drone] = setpoint_thrust(raw, bool(self.thrust_locked[drone]))
        self.sp_time_ns[drone] = t_ns

    def receive_batch(self, t_ns: int, payloads: list[bytes | None]) -> None:
        """One setpoint packet for each drone with a payload (None: nothing reached it)."""
        zero = ZERO_PAYLOAD
        if payloads.count(zero) == len(payloads):
            # Motors off for everyone, the usual packet between flights (its decode, once).
            self.thrust_locked.fill(False)
            self._sp_att[:] = self._zero_sp_att
            self.sp_thrust.fill(_ZERO_THRUST)
            self.sp_time_ns.fill(t_ns)
            return
        # rows of (roll, pitch, yaw rate), replaced by decoded tuples below
        att = cast(_Rows, self._sp_att.tolist())
        thrust = self.sp_thrust.tolist()
        times = self.sp_time_ns.tolist()
        locked = self.thrust_locked.tolist()
        zero_att = _ZERO_DECODED[:3]
        for i, payload in enumerate(payloads):
            if payload is None:
                continue
            times[i] = t_ns
            if payload == zero:  # the zero-thrust packet: unlocks, motors off
                locked[i] = False
                att[i] = zero_att
                thrust[i] = _ZERO_THRUST
                continue
            roll, pitch, yaw_rate, raw = decode_rpyt(payload)
            if raw == 0:
                locked[i] = False
            att[i] = (roll, pitch, yaw_rate)
            thrust[i] = setpoint_thrust(raw, locked[i])
        self._sp_att[:] = att
        self.sp_thrust[:] = thrust
        self.sp_time_ns[:] = times
        self.thrust_locked[:] = locked

    def hover_command_frac(self) -> np.ndarray:
        """(n,) the firmware thrust command (fraction of 65535) that holds each drone up far from
        surfaces at its battery's present state: the truth a learned hover thrust is checked on."""
        out = np.empty(self.n)
        for i in range(self.n):
            weight_frac = self.mass_kg[i] * GRAVITY_M_S2 / FULL_THRUST_N
            lo, hi = 0.0, float(THRUST_MAX_RAW)
            for _ in range(40):  # thrust_fraction is monotonic in the command: bisection
                mid = 0.5 * (lo + hi)
                got = thrust_fraction(
                    mid,
                    float(self.vbat_filtered[i]),
                    float(self.supply_v[i]),
                    float(self.thrust_gain[i]),
                    self.thrust_compensation,
                )
                lo, hi = (mid, hi) if got < weight_frac else (lo, mid)
            out[i] = 0.5 * (lo + hi) / THRUST_MAX_RAW
        return out

    def motors_on(self) -> np.ndarray:
        return self.thrust_frac > 1e-3

    def latch_commands(self, t_ns: int) -> None:
        """What the firmware flies on from t_ns: the latest setpoint, or what its watchdogs make of
        it, and the thrust and aerodynamic factors of the period. Evaluated once per mocap period
        (10 ms against watchdog times of 0.5 s and 2 s and motor lags of 30-50 ms).

        It also decides which drones need integrating in the period: a drone resting on a surface,
        level, stopped, motors stopped and commanded to stay so is at a fixed point of `step` (every
        step would give back its state bit for bit), so `advance` leaves it out."""
        if self.n > SCALAR_MAX_DRONES:
            self._latch_many(t_ns)
            return
        if self.active.size == 0 and self._still_at_rest():
            return
        sp_thrust = self.sp_thrust.tolist()
        estopped = self.estopped.tolist()
        sp_att = self._sp_att.tolist()
        trim = self.trim_rad.tolist()
        tf = self.thrust_frac.tolist()
        rad = _DEG_TO_RAD
        cmd_att, cmd_thrust, torque = [], [], []
        vf: list[float] = []  # read only if some drone thrusts
        sv: list[float] = []
        gain: list[float] = []
        level = (0.0, 0.0, 0.0)
        for i, sent_ns in enumerate(self.sp_time_ns.tolist()):
            age = t_ns - sent_ns
            thrust = sp_thrust[i]
            lock = estopped[i] = estopped[i] or (age > WDT_SHUTDOWN_NS and thrust > 0.0)
            roll, pitch, yaw_rate = sp_att[i] if age <= WDT_STABILIZE_NS else level
            trim_roll, trim_pitch = trim[i]
            cmd_att.append((roll * rad + trim_roll, pitch * rad + trim_pitch, yaw_rate * rad))
            if lock or thrust <= 0.0:
                c = 0.0
            else:
                if not vf:
                    vf, sv = self.vbat_filtered.tolist(), self.supply_v.tolist()
                    gain = self.thrust_gain.tolist()
                c = thrust_fraction(thrust, vf[i], sv[i], gain[i], self.thrust_compensation)
            cmd_thrust.append(c)
            torque.append(c > 0.0 or tf[i] > 0.0)
        self.estopped[:] = estopped
        self._cmd_att[:] = cmd_att
        self._cmd_thrust[:] = cmd_thrust
        self._torque[:] = torque
        pos, floor = self.pos_m.tolist(), self._floor_z.tolist()
        self._rest_few(cmd_thrust, tf, pos, floor)
        if self.active.size:
            self._aero_few(pos, floor, tf)

    def _still_at_rest(self) -> bool:
        """Every drone rested through the last period and still does, commanded to stay so: the
        latch would change nothing that is read (estopped needs thrust, the commanded thrust stays
        0, the motors off; the attitude targets of a resting drone are not read, and are latched
        afresh when one wakes)."""
        # Compared as bytes (a fraction of a numpy reduction's cost): all +0.0, all True. A -0.0
        # reads as moving and takes the full latch, which is never wrong.
        zeros = self._zero_bytes
        return (
            self.sp_thrust.tobytes() == zeros[1]
            and self.thrust_frac.tobytes() == zeros[1]
            and self.vel_m_s.tobytes() == zeros[3]
            and self.att_rate_rad_s.tobytes() == zeros[2]
            and self.att_rad[:, :2].tobytes() == zeros[2]
            and self.in_contact.tobytes() == self._all_true_bytes
            and self.pos_m[:, 2].tobytes() == self._floor_z.tobytes()
        )

    def _latch_many(self, t_ns: int) -> None:
        """`latch_commands` in arrays (many drones)."""
        age = t_ns - self.sp_time_ns
        self.estopped |= (age > WDT_SHUTDOWN_NS) & (self.sp_thrust > 0.0)
        fly = age <= WDT_STABILIZE_NS
        np.multiply(np.radians(self._sp_att), fly[:, None], out=self._cmd_att)
        self._cmd_att[:, :2] += self.trim_rad
        c = thrust_fractions(
            self.sp_thrust, self.vbat_filtered, self.supply_v, self.thrust_gain, self.thrust_compensation
        )
        c[self.estopped] = 0.0
        self._cmd_thrust[:] = c
        np.logical_or(c > 0.0, self.thrust_frac > 0.0, out=self._torque)
        self._rest_many()
        if self.active.size:
            self._update_thrust_to_acc()

    def _rest_few(self, c: list[float], tf: list[float], pos: list[list[float]], floor: list[float]) -> None:
        """`_rest_many` in plain floats, on the commanded thrust, thrust, positions and floors."""
        contact = self.in_contact.tolist()
        att = self.att_rad.tolist()
        rate = self.att_rate_rad_s.tolist()
        vel = self.vel_m_s.tolist()
        resting = []
        for i in range(self.n):
            vx, vy, vz = vel[i]
            resting.append(
                contact[i]
                and tf[i] == 0.0
                and c[i] == 0.0
                and pos[i][2] == floor[i]
                and not (att[i][0] or att[i][1] or rate[i][0] or rate[i][1] or vx or vy or vz)
            )
        if resting != self._resting_list:  # new arrays only when the split changes
            self._resting_list = resting
            self.resting = np.array(resting)
            self.active = np.array([i for i, r in enumerate(resting) if not r], dtype=np.intp)

    def _rest_many(self) -> None:
        still = self.in_contact & (self.thrust_frac == 0.0) & (self._cmd_thrust == 0.0)
        still &= self.pos_m[:, 2] == self._floor_z
        if np.count_nonzero(still):
            moving = self.att_rad[:, :2].any(axis=1) | self.att_rate_rad_s.any(axis=1)
            still &= ~(moving | self.vel_m_s.any(axis=1))
        self.resting = still
        self.active = (~still).nonzero()[0]
        self._resting_list = None

    def _update_thrust_to_acc(self) -> None:
        """Ground effect over the surface below and the downwash of the drones above, for the
        period (heights change by millimetres in a period)."""
        if self.n <= SCALAR_MAX_DRONES:
            self._aero_few(self.pos_m.tolist(), self._floor_z.tolist(), self.thrust_frac.tolist())
            return
        height = self.pos_m[:, 2] - self._floor_z
        self.ground_factor = cf.ground_effect_factor(height)
        self.downwash_factor = self._downwash()
        self._thrust_to_acc = FULL_THRUST_N * self.ground_factor * self.downwash_factor / self.mass_kg

    def _aero_few(self, pos: list[list[float]], floor: list[float], tf: list[float]) -> None:
        """`_update_thrust_to_acc` in plain floats for the active drones (a handful), on the
        positions, floors and thrusts."""
        active = self.active.tolist()
        mass = self.mass_kg.tolist()
        uppers = [j for j, f in enumerate(tf) if f > MOTOR_STOP_FRAC]
        r2 = cf.ROTOR_RADIUS_M * cf.ROTOR_RADIUS_M / 16.0
        for i in active:
            z = max(pos[i][2] - floor[i] + cf.ROTOR_HEIGHT_AT_REST_M, cf.GROUND_EFFECT_MIN_Z_M)
            ground = 1.0 / (1.0 - r2 / (z * z))
            inflow = 0.0
            for j in uppers:
                dz = pos[j][2] - pos[i][2]
                dx, dy = pos[j][0] - pos[i][0], pos[j][1] - pos[i][1]
                if (
                    j != i
                    and 0.0 < dz < DOWNWASH_REACH_M[2]
                    and abs(dx) < DOWNWASH_REACH_M[0]
                    and abs(dy) < DOWNWASH_REACH_M[1]
                ):
                    inflow += cf.downwash_velocity_one(dz, math.hypot(dx, dy), tf[j] * FULL_THRUST_N)
            down = 1.0
            if inflow:
                down = cf.downwash_thrust_factor_one(inflow, max(tf[i], 0.2) * FULL_THRUST_N)
            self.ground_factor[i] = ground
            self.downwash_factor[i] = down
            self._thrust_to_acc[i] = FULL_THRUST_N * ground * down / mass[i]

    def _downwash(self) -> np.ndarray:
        """Thrust factor of each drone from the drones above it with their motors on (arrays)."""
        thrusting = (self.thrust_frac > MOTOR_STOP_FRAC).nonzero()[0]
        if thrusting.size == 0:
            return np.ones(self.n)
        p = self.pos_m
        d = p[thrusting][:, None, :] - p[None, :, :]  # (k, n): from each drone to each thrusting one
        dz = d[..., 2]
        reach = DOWNWASH_REACH_M
        near = (dz > 0.0) & (dz < reach[2]) & (np.abs(d[..., 0]) < reach[0]) & (np.abs(d[..., 1]) < reach[1])
        if not near.any():
            return np.ones(self.n)
        dr = np.hypot(d[..., 0], d[..., 1])
        upper_thrust = (self.thrust_frac[thrusting] * FULL_THRUST_N)[:, None]
        inflow = (cf.downwash_velocity_m_s(dz, dr, upper_thrust) * near).sum(axis=0)
        own = np.maximum(self.thrust_frac, 0.2) * FULL_THRUST_N
        return np.where(inflow > 0.0, cf.downwash_thrust_factor(inflow, own), 1.0)

    def advance(self, dt_s: float, steps: int) -> None:
        """Integrate `steps` physics steps of dt_s on the latched commands, the same recurrence as
        `step` (semi-implicit Euler at dt_s), for the drones that are not resting.

        Commands are constant over a latch period, so for a drone clear of every surface the
        attitude (second order), motor and drag recurrences are linear and have closed forms:
        powers of their step matrices, one batched product for velocity and one cumulative sum
        for position, for all drones and steps. A drone that touches a surface during the period
        (take-off, touchdown, resting with motors on) is integrated step by step with the contact
        model."""
        rows = self.active
        if rows.size == 0:
            return
        if rows.size <= SCALAR_MAX_DRONES:
            if rows.size == 1:
                self._steps_of_one(rows.item(0), dt_s, steps)
            else:
                self._steps_of_few(rows.tolist(), dt_s, steps)
            return
        flown = self._free_flight(rows, dt_s, steps)
        if flown is not None:
            rows = rows[~flown]
        if rows.size:
            self._stepwise(rows, dt_s, steps)

    def step(self, dt_s: float) -> None:
        """One physics step of dt_s for every drone, resting or not (the reference recurrence)."""
        self._stepwise(np.arange(self.n), dt_s, 1)

    def _free_flight(self, rows: np.ndarray, dt_s: float, steps: int) -> np.ndarray | None:
        """Closed-form integration of the rows that stay clear of the surface below for the whole
        period (sim.free_flight); returns the mask (over rows) of those integrated, None if none."""
        return free_flight(self, rows, dt_s, steps)

    def _steps_of_one(self, i: int, dt_s: float, steps: int) -> None:
        """`_stepwise` for one drone in plain floats (a few microseconds for a tick of steps,
        against tens for the array version)."""
        got = steps_in_floats(
            (
                self.pos_m[i].tolist(),
                self.vel_m_s[i].tolist(),
                self.att_rad[i].tolist(),
                self.att_rate_rad_s[i].tolist(),
                self.thrust_frac.item(i),
                self.in_contact.item(i),
            ),
            (
                self._cmd_att[i].tolist(),
                self._torque.item(i),
                self._cmd_thrust.item(i),
                self._thrust_to_acc.item(i),
                self.ext_acc_m_s2[i].tolist(),
                self.drag_per_s[i].tolist(),
                self.estopped.item(i),
                self._floor_z.item(i),
                dt_s / self.motor_tau_s.item(i),
            ),
            (self.wn * self.wn, 2.0 * self.zeta * self.wn, dt_s, steps),
        )
        self.pos_m[i], self.vel_m_s[i], self.att_rad[i], self.att_rate_rad_s[i] = got[:4]
        self.thrust_frac[i] = got[4]
        self.in_contact[i] = got[5]

    def _steps_of_few(self, rows: list[int], dt_s: float, steps: int) -> None:
        """`_steps_of_one` for several drones: each array read and written once for all."""
        # rows of three floats each, replaced by the tuples steps_in_floats returns
        pos, vel = cast(_Rows, self.pos_m.tolist()), cast(_Rows, self.vel_m_s.tolist())
        att, rate = cast(_Rows, self.att_rad.tolist()), cast(_Rows, self.att_rate_rad_s.tolist())
        tf, contact = self.thrust_frac.tolist(), self.in_contact.tolist()
        cmd_att, torque = self._cmd_att.tolist(), self._torque.tolist()
        cmd_t, t2a = self._cmd_thrust.tolist(), self._thrust_to_acc.tolist()
        ext, drag = self.ext_acc_m_s2.tolist(), self.drag_per_s.tolist()
        off, floor, tau = self.estopped.tolist(), self._floor_z.tolist(), self.motor_tau_s.tolist()
        timing = (self.wn * self.wn, 2.0 * self.zeta * self.wn, dt_s, steps)
        for i in rows:
            state = (pos[i], vel[i], att[i], rate[i], tf[i], contact[i])
            drive = (
                cmd_att[i],
                torque[i],
                cmd_t[i],
                t2a[i],
                ext[i],
                drag[i],
                off[i],
                floor[i],
                dt_s / tau[i],
            )
            pos[i], vel[i], att[i], rate[i], tf[i], contact[i] = steps_in_floats(state, drive, timing)
        self.pos_m[:], self.vel_m_s[:], self.att_rad[:], self.att_rate_rad_s[:] = pos, vel, att, rate
        self.thrust_frac[:] = tf
        self.in_contact[:] = contact

    def _stepwise(self, rows: np.ndarray, dt_s: float, steps: int) -> None:
        """Step by step with the ground contact, on a copy of the rows' state."""
        p = self.pos_m[rows]
        v = self.vel_m_s[rows]
        att = self.att_rad[rows]
        om = self.att_rate_rad_s[rows]
        rotor = np.sqrt(self.thrust_frac[rows])  # the lag acts on rotor speed
        tf = rotor * rotor
        torque = self._torque[rows][:, None]
        cmd_att = self._cmd_att[rows, :2]
        cmd_yaw = self._cmd_yaw_rate_of(rows) * dt_s
        cmd_t = self._cmd_thrust[rows]
        cmd_rotor = np.sqrt(cmd_t)
        t2a = self._thrust_to_acc[rows]
        ext = self.ext_acc_m_s2[rows]
        drag = self.drag_per_s[rows]
        off = self.estopped[rows]
        any_off = bool(off.any())
        to_stop = cmd_t == 0.0
        floor = self._floor_z[rows]
        a, b = self.wn * self.wn, 2.0 * self.zeta * self.wn
        km = dt_s / self.motor_tau_s[rows]
        d = np.empty_like(p)
        below = self.in_contact[rows]
        for _ in range(steps):
            om += np.where(torque, (a * (cmd_att - att[:, :2]) - b * om) * dt_s, 0.0)
            att[:, :2] += om * dt_s
            att[:, 2] += cmd_yaw
            rotor += (cmd_rotor - rotor) * km
            if any_off:
                rotor[off] = 0.0
            rotor[to_stop & (rotor * rotor < MOTOR_STOP_FRAC)] = 0.0
            tf = rotor * rotor
            c = np.cos(att)
            sn = np.sin(att)
            bx = -sn[:, 1] * c[:, 0]
            by = -sn[:, 0]
            d[:, 0] = c[:, 2] * bx - sn[:, 2] * by
            d[:, 1] = sn[:, 2] * bx + c[:, 2] * by
            d[:, 2] = c[:, 1] * c[:, 0]
            thrust_acc = tf * t2a
            acc = d * thrust_acc[:, None]
            acc += ext
            acc[:, 2] -= GRAVITY_M_S2
            acc -= drag * v
            acc *= dt_s
            v += acc
            p += v * dt_s
            # Ground contact: no sinking into the surface below; static friction while the thrust
            # cannot lift; a resting drone stops and settles level.
            z = p[:, 2]
            below = z <= floor
            np.maximum(z, floor, out=z)
            rest = below & (thrust_acc * d[:, 2] <= GRAVITY_M_S2)
            vz = v[:, 2]
            np.maximum(vz, 0.0, out=vz, where=below)
            if np.count_nonzero(rest):
                v[rest] = 0.0
                om[rest] = 0.0
                settle = att[rest, :2] * 0.9
                settle[np.abs(settle) < LEVEL_REST_RAD] = 0.0
                att[rest, :2] = settle
        self.pos_m[rows] = p
        self.vel_m_s[rows] = v
        self.att_rad[rows] = att
        self.att_rate_rad_s[rows] = om
        self.thrust_frac[rows] = tf
        self.in_contact[rows] = below

    def _cmd_yaw_rate_of(self, rows: np.ndarray) -> np.ndarray:
        rate: np.ndarray = self._cmd_att[rows, 2] * self._torque[rows]
        return rate

    def update_floor(self) -> None:
        """Height of the resting surface under each drone; refreshed once per tick (it changes
        only at pad and board edges, which a drone crosses in far more than a tick), for the
        drones that moved since."""
        xy = self.pos_m[:, :2].tolist()
        seen = self._floor_xy
        if xy == seen:  # nobody moved (NaN before the first time: never equal)
            return
        lookup = self._floor_lookup
        for i, here in enumerate(xy):
            if seen[i] != here:
                lookup.refresh(i, here[0], here[1], self._floor_z)
                seen[i] = here
