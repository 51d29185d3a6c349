"""Position control for the swarm: a PID per drone, vectorised over the drone axis.

Desired acceleration = trajectory feed-forward (acceleration, jerk times the attitude lag, drag)
+ Kp (r - p) + Kd (v_r - v) + Ki * integral (x, y).
Two integrators per drone, both kept from flight to flight (they learn the drone and the room,
not the flight):
- vertical: the hover thrust itself (fraction of full thrust), learned from the height error. A
  Crazyflie 2.x hovers at 36k-50k of 65535 (0.55-0.76) depending on mass and battery (J. Förster,
  "System Identification of the Crazyflie 2.0 Nano Quadrocopter", ETH Zurich 2015; the firmware's
  own hover thrust, crazyflie-firmware position_controller_pid.c `thrustBase` 36000), so it may
  range up to 0.85 of full thrust;
- horizontal: the acceleration that trim bias and steady draft take away, learned from the
  position error while the reference is not accelerating hard (tracking lag in a manoeuvre is
  not a disturbance and would wind it up). Its poles with Kp and Kd are at -2, -2, -1.5 /s: a trim
  or draft error is gone about a second into the flight, before the descent.
Anti-windup: both are bounded and run only while the drone is airborne, clear of surfaces. The acceleration is
turned into a tilted thrust vector: tilt limited to `max_tilt_deg`, thrust to [min, max]; the
result is what cflib's `send_setpoint` carries, in cflib's meaning (crazyflie-firmware
crtp_commander_rpyt.c, position_controller_pid.c:251-252; cflib negates pitch on the wire): a
positive pitch is nose down and accelerates +x at yaw 0, a positive roll accelerates -y, a positive
yaw rate turns clockwise seen from above (the firmware negates it); degrees, thrust 0..65535.
Yaw is held at 0 with a proportional yaw-rate command.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY_M_S2 = 9.81


def _clip(x: np.ndarray, lo: float, hi: float, out: np.ndarray | None = None) -> np.ndarray:
    """np.clip without its Python-level overhead (a few microseconds a call on small arrays)."""
    out = np.maximum(x, lo, out=out)
    clipped: np.ndarray = np.minimum(out, hi, out=out)
    return clipped


THRUST_FULL = 65535.0


@dataclass(frozen=True)
class PidGains:
    # Horizontal: s^3 + kd s^2 + kp s + ki = (s + 2)^2 (s + 1.5), poles at -2, -2, -1.5 /s.
    # Stiffer than (s + 1)(s + 2)^2 (kp 8, kd 5, ki 4), which let a draft's 30 % turbulence push
    # a drone 2-3 cm during its half-second touchdown; (s + 2)^3 (kp 12, kd 6, ki 8) tilts a
    # heavy drone near full thrust too hard. The position loop stays well inside the attitude
    # loop's 15 rad/s.
    kp_xy: float = 10.0
    kd_xy: float = 5.5
    ki_xy: float = 6.0
    kp_z: float = 12.0
    kd_z: float = 6.5
    # Hover-thrust learning rate: fraction of full thrust per metre of height error per second.
    ki_hover_per_m_s: float = 0.93
    # The onboard attitude loop lags the set-point by about this much; the trajectory's jerk
    # times it is fed forward so the tilt leads by the same amount. The firmware's cascaded
    # angle/rate PID (platform_defaults_cf2.h:96-118, angle kp 6 /s) answers a step like a
    # second-order lag of wn 15 rad/s, zeta 1.06 (the port in sim/attitude_loop.py, fitted by
    # tools/fit_attitude_loop.py: 63 % in 145-152 ms for motors of 30-50 ms): its mean delay
    # 2 zeta / wn is 0.14 s.
    attitude_lag_s: float = 0.14
    # The same for the vertical axis: the motors' first-order lag, 30-50 ms on a Crazyflie 2.x.
    motor_lag_s: float = 0.04
    # Air drag grows with speed; this much of the reference velocity is fed forward (1/s).
    drag_ff_per_s: float = 0.15
    integral_limit_xy_m_s2: float = 1.5  # about 8 degrees of trim, or a strong draft
    # The horizontal integrator learns only while the reference accelerates less than this.
    integrate_xy_below_acc_m_s2: float = 0.5
    max_tilt_deg: float = 20.0
    # First guess of the hover thrust before a drone has flown; learned from there. The
    # firmware's own hover thrust, position_controller_pid.c `thrustBase` 36000 of 65535 (a
    # lower guess leaves a fresh drone 0.2 m under its take-off reference while it learns).
    hover_thrust_frac: float = 36000.0 / THRUST_FULL
    min_hover_thrust_frac: float = 0.2
    max_hover_thrust_frac: float = 0.85
    min_thrust_frac: float = 0.15
    max_thrust_frac: float = 0.95
    yaw_gain_per_s: float = 2.0
    max_yaw_rate_dps: float = 90.0


class SwarmPositionController:
    def __init__(self, n_drones: int, gains: PidGains | None = None) -> None:
        self.n = n = n_drones
        self.g = g = gains or PidGains()
        self.int_xy = np.zeros((n, 2))
        self.hover = np.full(n, g.hover_thrust_frac)
        self.acc_cmd = np.zeros((n, 3))
        self.tan_max_tilt = float(np.tan(np.radians(g.max_tilt_deg)))
        # Gains per axis (x, y, z), so one array expression serves all three.
        self._kp = np.array([g.kp_xy, g.kp_xy, g.kp_z])
        self._kd = np.array([g.kd_xy, g.kd_xy, g.kd_z])
        self._lag = np.array([g.attitude_lag_s, g.attitude_lag_s, g.motor_lag_s])
        self._a = np.zeros((n, 3))
        self._tmp = np.zeros((n, 3))

    def hover_thrust_frac(self) -> np.ndarray:
        """Current hover-thrust estimate per drone, fraction of full thrust."""
        return self.hover

    def set_hover_thrust_frac(self, frac: np.ndarray) -> None:
        _clip(
            np.asarray(frac, dtype=float),
            self.g.min_hover_thrust_frac,
            self.g.max_hover_thrust_frac,
            self.hover,
        )

    def compute(
        self,
        *,
        dt_s: float,
        ref_p: np.ndarray,
        ref_v: np.ndarray,
        ref_a: np.ndarray,
        ref_j: np.ndarray,
        est_p: np.ndarray,
        est_v: np.ndarray,
        yaw_rad: np.ndarray,
        integrate: np.ndarray,
        roll_deg: np.ndarray,
        pitch_deg: np.ndarray,
        yaw_rate_dps: np.ndarray,
        thrust: np.ndarray,
    ) -> None:
        """Fill the setpoint arrays for every drone (callers pick the rows they fly); the
        integrators of the drones in `integrate` learn."""
        g = self.g
        ep = ref_p - est_p
        a = self._a
        np.multiply(self._kp, ep, out=a)
        tmp = self._tmp
        np.subtract(ref_v, est_v, out=tmp)
        tmp *= self._kd
        a += tmp
        np.multiply(self._lag, ref_j, out=tmp)
        a += tmp
        a += ref_a
        a += g.drag_ff_per_s * ref_v
        m = integrate * dt_s
        self.hover += (g.ki_hover_per_m_s * m) * ep[:, 2]
        _clip(self.hover, g.min_hover_thrust_frac, g.max_hover_thrust_frac, out=self.hover)
        calm = np.hypot(ref_a[:, 0], ref_a[:, 1]) < g.integrate_xy_below_acc_m_s2
        self.int_xy += ((g.ki_xy * m) * calm)[:, None] * ep[:, :2]
        _clip(self.int_xy, -g.integral_limit_xy_m_s2, g.integral_limit_xy_m_s2, out=self.int_xy)
        a[:, :2] += self.int_xy
        # Vertical: total specific force along world z, bounded so the drone neither free-falls nor
        # saturates.
        fz = _clip(GRAVITY_M_S2 + a[:, 2], 0.3 * GRAVITY_M_S2, 1.8 * GRAVITY_M_S2)
        # Horizontal: limit the tilt.
        ax, ay = a[:, 0], a[:, 1]
        ah = np.hypot(ax, ay)
        scale = np.minimum(fz * self.tan_max_tilt / np.maximum(ah, 1e-9), 1.0)
        ax *= scale
        ay *= scale
        # What was asked of the drone (world frame, after the limits), for latency compensation.
        acc = self.acc_cmd
        acc[:, :2] = a[:, :2]
        acc[:, 2] = fz - GRAVITY_M_S2
        cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
        abx = cy * ax + sy * ay
        aby = cy * ay - sy * ax
        f = np.sqrt(abx * abx + aby * aby + fz * fz)
        np.degrees(np.arctan2(abx, fz), out=pitch_deg)
        np.degrees(np.arcsin(_clip(-aby / f, -1.0, 1.0)), out=roll_deg)
        frac = _clip(self.hover * f / GRAVITY_M_S2, g.min_thrust_frac, g.max_thrust_frac)
        thrust[:] = (frac * THRUST_FULL).astype(np.uint16)
        _clip(
            g.yaw_gain_per_s * np.degrees(yaw_rad), -g.max_yaw_rate_dps, g.max_yaw_rate_dps, out=yaw_rate_dps
        )
