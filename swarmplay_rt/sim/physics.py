"""Quadrotor physics for N Crazyflie 2.x drones, vectorised over the drone axis (numpy).

Input is the bytes cflib's `send_setpoint` puts on the radio, decoded as the firmware does
(sim.firmware, with its sources): attitude.roll and attitude.pitch in degrees (the firmware's own
sign: pitch positive = nose up, so a positive cflib pitch, which cflib negates, is nose down),
attitudeRate.yaw in degrees per second (counter-clockwise; cflib's yaw rate negated), thrust
0..60000. The model (docs/FLIGHT.md, the simulated rig):
- mass 0.027-0.034 kg per drone (seeded), the same motors on all, so the thrust-to-weight ratio is
  about 2.2 on average and the hover thrust differs from drone to drone;
- the onboard attitude loop tracks the roll/pitch set-points as a first-order lag, the motors as a
  shorter one; yaw follows the yaw-rate set-point;
- firmware behaviour: thrust is locked from boot until a zero-thrust setpoint arrives; below 1000
  it is 0, above 60000 capped; without setpoints for 0.5 s the drone levels (thrust kept), after 2 s
  a drone still thrusting stops its motors and stays locked until rebooted (`estopped`), as after an
  emergency stop;
- linear air drag; resting on whatever lies below (pad, board, floor): no sinking, static friction
  while the thrust cannot lift the drone.
Frame: world z up. With yaw 0 the body x axis is world x; nose-up pitch accelerates towards -x and
positive roll (right side down) towards -y.
"""

from __future__ import annotations

import math

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.sim.firmware import (
    WDT_SHUTDOWN_NS,
    WDT_STABILIZE_NS,
    ZERO_PAYLOAD,
    decode_rpyt,
    setpoint_thrust,
)

GRAVITY_M_S2 = 9.81
THRUST_MAX_RAW = 65535
NOMINAL_MASS_KG = 0.0305
THRUST_TO_WEIGHT = 2.2
NEVER_NS = -(2**62)
# A motor commanded to zero thrust has stopped once it spins this slowly (fraction of full thrust).
MOTOR_STOP_FRAC = 1e-3
_ZERO_DECODED = decode_rpyt(ZERO_PAYLOAD)
# Up to this many drones to integrate, each is stepped in plain floats; more, in arrays.
SCALAR_MAX_DRONES = 6
# A resting drone's roll and pitch this close to level are level (radians).
LEVEL_REST_RAD = 1e-6


class QuadrotorPhysics:
    """State and integrator of the swarm. All arrays have the drone axis first.

    pos_m, vel_m_s: (n, 3). att_rad: (n, 3) roll, pitch (nose up), yaw. thrust_frac: (n,) actual
    motor thrust as a fraction of full thrust. The latest setpoint per drone lives in sp_* arrays,
    written by the simulated radio; sp_time_ns is when each drone last received one.
    """

    def __init__(
        self,
        arena: Arena,
        n_drones: int,
        rng: np.random.Generator,
        *,
        attitude_tau_s: float = 0.03,
        motor_tau_s: float = 0.015,
        drag_per_s: float = 0.15,
        mass_range_kg: tuple[float, float] = (0.027, 0.034),
    ) -> None:
        self.arena = arena
        self.n = n = int(n_drones)
        self.mass_kg = rng.uniform(*mass_range_kg, size=n)
        self.max_thrust_n = THRUST_TO_WEIGHT * NOMINAL_MASS_KG * GRAVITY_M_S2
        self.attitude_tau_s = attitude_tau_s
        self.motor_tau_s = motor_tau_s
        self.drag_per_s = drag_per_s
        self.pos_m = np.zeros((n, 3))
        self.vel_m_s = np.zeros((n, 3))
        self.att_rad = np.zeros((n, 3))
        self.thrust_frac = np.zeros(n)
        # Thrust available relative to a full battery (the sim's battery model lowers it).
        self.thrust_scale = np.ones(n)
        # Roll (deg), pitch (deg), yaw rate (deg/s) side by side; the named arrays are its columns.
        self._sp_att = np.zeros((n, 3))
        self.sp_roll_deg = self._sp_att[:, 0]
        self.sp_pitch_deg = self._sp_att[:, 1]
        self.sp_yaw_rate_dps = self._sp_att[:, 2]
        self.sp_thrust = np.zeros(n)
        self.sp_time_ns = np.full(n, NEVER_NS, dtype=np.int64)
        # The firmware's thrust lock (crtp_commander_rpyt.c), set at boot.
        self.thrust_locked = np.ones(n, dtype=bool)
        # The supervisor's "locked" state (emergency stop, or the 2 s watchdog in flight): motors
        # off until the drone is rebooted (cleared by hand).
        self.estopped = np.zeros(n, dtype=bool)
        self.in_contact = np.ones(n, dtype=bool)
        self._floor_z = np.zeros(n)
        self._cmd_att = np.zeros((n, 3))
        self._cmd_yaw_rate = self._cmd_att[:, 2]  # the third column holds the yaw rate (rad/s)
        self._cmd_thrust = np.zeros(n)
        self._thrust_to_acc = self.max_thrust_n / self.mass_kg
        self._floor_xy = np.full((n, 2), np.nan)
        self._power_cache: dict[tuple[float, int], tuple[np.ndarray, ...]] = {}
        # Set by latch_commands: drones at a fixed point of the integration, and the others.
        self.resting = np.zeros(n, dtype=bool)
        self.active = np.arange(n)

    def place_at_rest(self, drone: int, xyz: np.ndarray) -> None:
        """Put a drone at rest on the surface below (x, y); z of xyz is ignored."""
        floor = float(self.arena.surface_z(np.asarray(xyz[:2])[None, :])[0]) + self.arena.rest_offset_m
        self.pos_m[drone] = (xyz[0], xyz[1], floor)
        self.vel_m_s[drone] = 0.0
        self.att_rad[drone, :2] = 0.0
        self.thrust_frac[drone] = 0.0
        self.in_contact[drone] = True
        self._floor_z[drone] = floor
        self._floor_xy[drone] = xyz[:2]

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
        if all(p == ZERO_PAYLOAD for p in payloads):
            # Motors off for everyone, the usual packet between flights (its decode, once).
            roll, pitch, yaw_rate, raw = _ZERO_DECODED
            self.thrust_locked.fill(False)
            self._sp_att[:] = (roll, pitch, yaw_rate)
            self.sp_thrust.fill(setpoint_thrust(raw, False))
            self.sp_time_ns.fill(t_ns)
            return
        for i, payload in enumerate(payloads):
            if payload is not None:
                self.receive(t_ns, i, payload)

    def motors_on(self) -> np.ndarray:
        return self.thrust_frac > 1e-3

    def latch_commands(self, t_ns: int) -> None:
        """What the firmware flies on from t_ns: the latest setpoint, or what its watchdogs make of
        it. Evaluated once per mocap period (10 ms against watchdog times of 0.5 s and 2 s).

        It also decides which drones need integrating in the period: a drone resting on a surface,
        level, stopped, motors stopped and commanded to stay so is at a fixed point of `step` (every
        step would give back its state bit for bit), so `advance` leaves it out."""
        if self.n <= SCALAR_MAX_DRONES:
            self._latch_few(t_ns)
            return
        age = t_ns - self.sp_time_ns
        self.estopped |= (age > WDT_SHUTDOWN_NS) & (self.sp_thrust > 0.0)
        fly = age <= WDT_STABILIZE_NS
        np.multiply(np.radians(self._sp_att), fly[:, None], out=self._cmd_att)
        np.multiply(self.sp_thrust / THRUST_MAX_RAW, ~self.estopped, out=self._cmd_thrust)
        still = self.in_contact & (self.thrust_frac == 0.0) & (self._cmd_thrust == 0.0)
        still &= self.pos_m[:, 2] == self._floor_z
        if np.count_nonzero(still):
            moving = self.att_rad[:, :2].any(axis=1) | self._cmd_att.any(axis=1)
            still &= ~(moving | self.vel_m_s.any(axis=1))
        self.resting = still
        self.active = (~still).nonzero()[0]
        if self.active.size:
            self._thrust_to_acc = self.thrust_scale * self.max_thrust_n / self.mass_kg

    def _latch_few(self, t_ns: int) -> None:
        """`latch_commands` in plain floats (a handful of drones: a fraction of the array calls)."""
        estopped = self.estopped.tolist()
        sp_att = self._sp_att.tolist()
        sp_thrust = self.sp_thrust.tolist()
        contact = self.in_contact.tolist()
        tf = self.thrust_frac.tolist()
        z = self.pos_m[:, 2].tolist()
        floor = self._floor_z.tolist()
        att = self.att_rad.tolist()
        vel = self.vel_m_s.tolist()
        rad = math.radians
        cmd_att, cmd_thrust, resting = [], [], []
        for i, sent_ns in enumerate(self.sp_time_ns.tolist()):
            age = t_ns - sent_ns
            lock = estopped[i] = estopped[i] or (age > WDT_SHUTDOWN_NS and sp_thrust[i] > 0.0)
            roll, pitch, yaw_rate = sp_att[i]
            cmd = (rad(roll), rad(pitch), rad(yaw_rate)) if age <= WDT_STABILIZE_NS else (0.0, 0.0, 0.0)
            thrust = 0.0 if lock else sp_thrust[i] / THRUST_MAX_RAW
            cmd_att.append(cmd)
            cmd_thrust.append(thrust)
            vx, vy, vz = vel[i]
            resting.append(
                contact[i]
                and tf[i] == 0.0
                and thrust == 0.0
                and z[i] == floor[i]
                and not (att[i][0] or att[i][1] or cmd[0] or cmd[1] or cmd[2] or vx or vy or vz)
            )
        self.estopped[:] = estopped
        self._cmd_att[:] = cmd_att
        self._cmd_thrust[:] = cmd_thrust
        self.resting = np.array(resting)
        self.active = np.array([i for i, r in enumerate(resting) if not r], dtype=np.intp)
        if self.active.size:
            self._thrust_to_acc = self.thrust_scale * self.max_thrust_n / self.mass_kg

    def advance(self, dt_s: float, steps: int) -> None:
        """Integrate `steps` physics steps of dt_s on the latched commands, the same recurrence as
        `step` (semi-implicit Euler at dt_s), for the drones that are not resting.

        Commands are constant over a latch period, so for a drone clear of every surface the
        attitude and motor lags have the closed form c + (x0 - c) (1 - dt/tau)^k, and velocity and
        position over the k steps follow from sums over the per-step forces (one matrix product
        and one cumulative sum for all drones and steps, instead of some thirty numpy calls per
        step). A drone that touches a surface during the period (take-off, touchdown, resting
        with motors on) is integrated step by step with the contact model."""
        rows = self.active
        if rows.size == 0:
            return
        if rows.size <= SCALAR_MAX_DRONES:
            for i in rows.tolist():
                self._steps_of_one(i, dt_s, steps)
            return
        flown = self._free_flight(rows, dt_s, steps)
        if flown is not None:
            rows = rows[~flown]
        if rows.size:
            self._stepwise(rows, dt_s, steps)

    def step(self, dt_s: float) -> None:
        """One physics step of dt_s for every drone, resting or not (the reference recurrence)."""
        self._stepwise(np.arange(self.n), dt_s, 1)

    def _powers(self, dt_s: float, steps: int) -> tuple[np.ndarray, ...]:
        key = (dt_s, steps)
        got = self._power_cache.get(key)
        if got is None:
            k = np.arange(1, steps + 1, dtype=float)
            q = 1.0 - self.drag_per_s * dt_s
            lower = np.tril(q ** np.subtract.outer(k, k))
            ra = (1.0 - dt_s / self.attitude_tau_s) ** k
            # att_k = att_0 * keep + command * take: the lags for roll and pitch, yaw integrates.
            keep = np.stack([ra, ra, np.ones_like(k)], axis=1)
            take = np.stack([1.0 - ra, 1.0 - ra, k * dt_s], axis=1)
            rm = (1.0 - dt_s / self.motor_tau_s) ** k
            got = (keep, take, rm, 1.0 - rm, q**k, lower * dt_s)
            self._power_cache[key] = got
        return got

    def _free_flight(self, rows: np.ndarray, dt_s: float, steps: int) -> np.ndarray | None:
        """Closed-form integration of the rows that stay clear of the surface below for the whole
        period; returns the mask (over rows) of those integrated, None if there were none."""
        floor = self._floor_z[rows]
        z0 = self.pos_m[rows, 2]
        if not (z0 > floor).any():
            return None
        keep, take, rm, rm_take, qk, weights = self._powers(dt_s, steps)
        att = self.att_rad[rows, None, :] * keep
        att += self._cmd_att[rows, None, :] * take
        cmd_t = self._cmd_thrust[rows]
        tf = self.thrust_frac[rows, None] * rm
        tf += cmd_t[:, None] * rm_take
        off = self.estopped[rows]
        if np.count_nonzero(off):
            tf[off] = 0.0
        stopped = (cmd_t == 0.0)[:, None] & (tf < MOTOR_STOP_FRAC)
        if np.count_nonzero(stopped):
            tf[stopped] = 0.0
        n = rows.size
        c = np.cos(att)
        sn = np.sin(att)
        bx = -sn[:, :, 1] * c[:, :, 0]
        by = -sn[:, :, 0]
        force = np.empty((n, steps, 3))
        force[:, :, 0] = c[:, :, 2] * bx - sn[:, :, 2] * by
        force[:, :, 1] = sn[:, :, 2] * bx + c[:, :, 2] * by
        force[:, :, 2] = c[:, :, 1] * c[:, :, 0]
        force *= (tf * self._thrust_to_acc[rows, None])[:, :, None]
        force[:, :, 2] -= GRAVITY_M_S2
        vel = np.matmul(weights, force)
        vel += qk[None, :, None] * self.vel_m_s[rows, None, :]
        pos = np.cumsum(vel, axis=1)
        pos *= dt_s
        pos += self.pos_m[rows, None, :]
        clear = (pos[:, :, 2] > floor[:, None]).all(axis=1) & (z0 > floor)
        if clear.all():
            done, last = rows, slice(None)
        elif np.count_nonzero(clear):
            done, last = rows[clear], clear
        else:
            return None
        self.pos_m[done] = pos[last, -1]
        self.vel_m_s[done] = vel[last, -1]
        self.att_rad[done] = att[last, -1]
        self.thrust_frac[done] = tf[last, -1]
        self.in_contact[done] = False
        return clear

    def _steps_of_one(self, i: int, dt_s: float, steps: int) -> None:
        """`_stepwise` for one drone in plain floats (a few microseconds for a tick of steps,
        against tens for the array version)."""
        px, py, pz = self.pos_m[i].tolist()
        vx, vy, vz = self.vel_m_s[i].tolist()
        roll, pitch, yaw = self.att_rad[i].tolist()
        cmd_roll, cmd_pitch, cmd_yaw = self._cmd_att[i].tolist()
        tf = float(self.thrust_frac[i])
        cmd_t = float(self._cmd_thrust[i])
        t2a = float(self._thrust_to_acc[i])
        off = bool(self.estopped[i])
        floor = float(self._floor_z[i])
        ka = dt_s / self.attitude_tau_s
        km = dt_s / self.motor_tau_s
        drag = self.drag_per_s
        g = GRAVITY_M_S2
        cos, sin = math.cos, math.sin
        below = bool(self.in_contact[i])
        for _ in range(steps):
            roll += (cmd_roll - roll) * ka
            pitch += (cmd_pitch - pitch) * ka
            yaw += cmd_yaw * dt_s
            tf += (cmd_t - tf) * km
            if off or (cmd_t == 0.0 and tf < MOTOR_STOP_FRAC):
                tf = 0.0
            c0, s0 = cos(roll), sin(roll)
            c1, s1 = cos(pitch), sin(pitch)
            c2, s2 = cos(yaw), sin(yaw)
            bx = -s1 * c0
            by = -s0
            dz = c1 * c0
            thrust_acc = tf * t2a
            vx += ((c2 * bx - s2 * by) * thrust_acc - drag * vx) * dt_s
            vy += ((s2 * bx + c2 * by) * thrust_acc - drag * vy) * dt_s
            vz += ((dz * thrust_acc - g) - drag * vz) * dt_s
            px += vx * dt_s
            py += vy * dt_s
            pz += vz * dt_s
            below = pz <= floor
            if below:
                pz = floor
                if vz < 0.0:
                    vz = 0.0
                if thrust_acc * dz <= g:  # resting: stops and settles level
                    vx = vy = vz = 0.0
                    roll *= 0.9
                    pitch *= 0.9
                    if abs(roll) < LEVEL_REST_RAD:
                        roll = 0.0
                    if abs(pitch) < LEVEL_REST_RAD:
                        pitch = 0.0
        self.pos_m[i] = (px, py, pz)
        self.vel_m_s[i] = (vx, vy, vz)
        self.att_rad[i] = (roll, pitch, yaw)
        self.thrust_frac[i] = tf
        self.in_contact[i] = below

    def _stepwise(self, rows: np.ndarray, dt_s: float, steps: int) -> None:
        """Step by step with the ground contact, on a copy of the rows' state."""
        p = self.pos_m[rows]
        v = self.vel_m_s[rows]
        att = self.att_rad[rows]
        tf = self.thrust_frac[rows]
        cmd_att = self._cmd_att[rows, :2]
        cmd_yaw = self._cmd_yaw_rate[rows] * dt_s
        cmd_t = self._cmd_thrust[rows]
        t2a = self._thrust_to_acc[rows]
        off = self.estopped[rows]
        any_off = bool(off.any())
        to_stop = cmd_t == 0.0
        floor = self._floor_z[rows]
        ka = dt_s / self.attitude_tau_s
        km = dt_s / self.motor_tau_s
        drag = self.drag_per_s
        d = np.empty_like(p)
        below = self.in_contact[rows]
        for _ in range(steps):
            att[:, :2] += (cmd_att - att[:, :2]) * ka
            att[:, 2] += cmd_yaw
            tf += (cmd_t - tf) * km
            if any_off:
                tf[off] = 0.0
            tf[to_stop & (tf < MOTOR_STOP_FRAC)] = 0.0
            c = np.cos(att)
            sn = np.sin(att)
            bx = -sn[:, 1] * c[:, 0]
            by = -sn[:, 0]
            d[:, 0] = c[:, 2] * bx - sn[:, 2] * by
            d[:, 1] = sn[:, 2] * bx + c[:, 2] * by
            d[:, 2] = c[:, 1] * c[:, 0]
            thrust_acc = tf * t2a
            acc = d * thrust_acc[:, None]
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
                settle = att[rest, :2] * 0.9
                settle[np.abs(settle) < LEVEL_REST_RAD] = 0.0
                att[rest, :2] = settle
        self.pos_m[rows] = p
        self.vel_m_s[rows] = v
        self.att_rad[rows] = att
        self.thrust_frac[rows] = tf
        self.in_contact[rows] = below

    def update_floor(self) -> None:
        """Height of the resting surface under each drone; refreshed once per tick (it changes
        only at pad and board edges, which a drone crosses in far more than a tick), for the
        drones that moved since."""
        xy = self.pos_m[:, :2].tolist()
        seen = self._floor_xy.tolist()
        surface = self.arena.surface_z_at
        offset = self.arena.rest_offset_m
        for i, (x, y) in enumerate(xy):
            if seen[i] != [x, y]:  # NaN before the first time: never equal
                self._floor_z[i] = surface(x, y) + offset
                self._floor_xy[i] = (x, y)
