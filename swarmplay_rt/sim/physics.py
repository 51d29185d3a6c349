"""Quadrotor physics for N Crazyflie 2.x drones, vectorised over the drone axis (numpy).

Input is exactly what cflib's `send_setpoint` carries: roll and pitch in degrees (pitch positive =
nose up), yaw rate in degrees per second, thrust 0..65535. The model (DESIGN.md section 8):
- mass 0.027-0.034 kg per drone (seeded), the same motors on all, so the thrust-to-weight ratio is
  about 2.2 on average and the hover thrust differs from drone to drone;
- the onboard attitude loop tracks the roll/pitch set-points as a first-order lag, the motors as a
  shorter one; yaw follows the yaw-rate set-point;
- firmware behaviour: thrust is locked until a zero-thrust setpoint arrives; without setpoints for
  0.5 s the drone levels (thrust kept), after 2 s the motors stop and thrust locks again; an
  emergency stop cuts and locks the motors;
- linear air drag; resting on whatever lies below (pad, board, floor): no sinking, static friction
  while the thrust cannot lift the drone.
Frame: world z up. With yaw 0 the body x axis is world x; nose-up pitch accelerates towards -x and
positive roll (right side down) towards -y.
"""

from __future__ import annotations

import numpy as np

from swarmplay_rt.arena import Arena

GRAVITY_M_S2 = 9.81
THRUST_MAX_RAW = 65535
NOMINAL_MASS_KG = 0.0305
THRUST_TO_WEIGHT = 2.2
WATCHDOG_LEVEL_NS = 500_000_000
WATCHDOG_SHUTDOWN_NS = 2_000_000_000
NEVER_NS = -(2**62)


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
        self.sp_roll_deg = np.zeros(n)
        self.sp_pitch_deg = np.zeros(n)
        self.sp_yaw_rate_dps = np.zeros(n)
        self.sp_thrust = np.zeros(n)
        self.sp_time_ns = np.full(n, NEVER_NS, dtype=np.int64)
        self.thrust_locked = np.ones(n, dtype=bool)
        self.estopped = np.zeros(n, dtype=bool)
        self.in_contact = np.ones(n, dtype=bool)
        self._floor_z = np.zeros(n)
        self._dir = np.zeros((n, 3))
        self._cmd_att = np.zeros((n, 3))
        self._cmd_yaw_rate = np.zeros(n)
        self._cmd_thrust = np.zeros(n)
        self._thrust_to_acc = self.max_thrust_n / self.mass_kg
        self._acc = np.zeros((n, 3))

    def place_at_rest(self, drone: int, xyz: np.ndarray) -> None:
        """Put a drone at rest on the surface below (x, y); z of xyz is ignored."""
        floor = float(self.arena.surface_z(np.asarray(xyz[:2])[None, :])[0]) + self.arena.rest_offset_m
        self.pos_m[drone] = (xyz[0], xyz[1], floor)
        self.vel_m_s[drone] = 0.0
        self.att_rad[drone, :2] = 0.0
        self.thrust_frac[drone] = 0.0
        self.in_contact[drone] = True

    def receive(
        self, t_ns: int, drone: int, *, roll_deg: float, pitch_deg: float, yaw_rate_dps: float, thrust: int
    ) -> None:
        """One setpoint packet reaching a drone's firmware."""
        if thrust == 0:
            self.thrust_locked[drone] = False
        self.sp_roll_deg[drone] = roll_deg
        self.sp_pitch_deg[drone] = pitch_deg
        self.sp_yaw_rate_dps[drone] = yaw_rate_dps
        self.sp_thrust[drone] = thrust
        self.sp_time_ns[drone] = t_ns

    def receive_batch(
        self,
        t_ns: int,
        *,
        delivered: np.ndarray,
        motors_off: np.ndarray,
        roll_deg: np.ndarray,
        pitch_deg: np.ndarray,
        yaw_rate_dps: np.ndarray,
        thrust: np.ndarray,
    ) -> None:
        """One setpoint packet for each drone where `delivered`; zero-thrust where `motors_off`."""
        if not delivered.any():
            return
        on = delivered & ~motors_off
        off = delivered & motors_off
        th = np.where(off, 0.0, thrust.astype(float))
        self.thrust_locked[delivered & (th == 0.0)] = False
        self.sp_roll_deg[delivered] = np.where(on, roll_deg, 0.0)[delivered]
        self.sp_pitch_deg[delivered] = np.where(on, pitch_deg, 0.0)[delivered]
        self.sp_yaw_rate_dps[delivered] = np.where(on, yaw_rate_dps, 0.0)[delivered]
        self.sp_thrust[delivered] = th[delivered]
        self.sp_time_ns[delivered] = t_ns

    def motors_on(self) -> np.ndarray:
        return self.thrust_frac > 1e-3

    def latch_commands(self, t_ns: int) -> None:
        """What the firmware flies on from t_ns: the latest setpoint, or what its watchdogs make of
        it. Evaluated once per mocap period (10 ms against watchdog times of 0.5 s and 2 s)."""
        age = t_ns - self.sp_time_ns
        self.thrust_locked |= (age > WATCHDOG_SHUTDOWN_NS) | self.estopped
        fly = age <= WATCHDOG_LEVEL_NS
        np.multiply(np.radians(self.sp_roll_deg), fly, out=self._cmd_att[:, 0])
        np.multiply(np.radians(self.sp_pitch_deg), fly, out=self._cmd_att[:, 1])
        np.multiply(np.radians(self.sp_yaw_rate_dps), fly, out=self._cmd_yaw_rate)
        np.multiply(self.sp_thrust / THRUST_MAX_RAW, ~self.thrust_locked, out=self._cmd_thrust)
        self._thrust_to_acc = self.thrust_scale * self.max_thrust_n / self.mass_kg

    def step(self, dt_s: float) -> None:
        """Integrate one physics step of dt_s (semi-implicit Euler) on the latched commands."""
        att = self.att_rad
        att[:, :2] += (self._cmd_att[:, :2] - att[:, :2]) * (dt_s / self.attitude_tau_s)
        att[:, 2] += self._cmd_yaw_rate * dt_s
        tf = self.thrust_frac
        tf += (self._cmd_thrust - tf) * (dt_s / self.motor_tau_s)
        if self.estopped.any():
            tf[self.estopped] = 0.0
        c = np.cos(att)
        sn = np.sin(att)
        bx = -sn[:, 1] * c[:, 0]
        by = -sn[:, 0]
        d = self._dir
        d[:, 0] = c[:, 2] * bx - sn[:, 2] * by
        d[:, 1] = sn[:, 2] * bx + c[:, 2] * by
        d[:, 2] = c[:, 1] * c[:, 0]
        thrust_acc = tf * self._thrust_to_acc
        acc = self._acc
        np.multiply(d, thrust_acc[:, None], out=acc)
        acc[:, 2] -= GRAVITY_M_S2
        acc -= self.drag_per_s * self.vel_m_s
        acc *= dt_s
        self.vel_m_s += acc
        self.pos_m += self.vel_m_s * dt_s
        self._ground(thrust_acc * d[:, 2])

    def update_floor(self) -> None:
        """Height of the resting surface under each drone; refreshed once per tick (it changes
        only at pad and board edges, which a drone crosses in far more than a tick)."""
        self._floor_z = self.arena.surface_z(self.pos_m[:, :2]) + self.arena.rest_offset_m

    def _ground(self, lift_acc: np.ndarray) -> None:
        """No sinking into the surface below; static friction while the thrust cannot lift."""
        z = self.pos_m[:, 2]
        below = z <= self._floor_z
        self.in_contact = below
        np.maximum(z, self._floor_z, out=z)
        free = ~(below & (lift_acc <= GRAVITY_M_S2))  # resting drones stop and settle level
        vz = self.vel_m_s[:, 2]
        np.maximum(vz, 0.0, out=vz, where=below)
        self.vel_m_s *= free[:, None]
        self.att_rad[:, :2] *= np.where(free, 1.0, 0.9)[:, None]
