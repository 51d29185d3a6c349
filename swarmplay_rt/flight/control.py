"""Position control for the swarm: a PID per drone, vectorised over the drone axis.

Desired acceleration = trajectory feed-forward (acceleration, jerk times the attitude lag, drag)
+ Kp (r - p) + Kd (v_r - v) + Ki * integral (x, y).
The vertical integral is the hover-thrust estimate (it absorbs mass and battery differences).
Anti-windup: integrals are clamped and run only while the drone is airborne. The acceleration is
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
    return np.minimum(out, hi, out=out)


THRUST_FULL = 65535.0


@dataclass(frozen=True)
class PidGains:
    kp_xy: float = 8.0
    kd_xy: float = 5.0
    ki_xy: float = 1.0
    kp_z: float = 12.0
    kd_z: float = 6.5
    ki_z: float = 20.0
    # The onboard attitude loop lags the set-point by about this much; the trajectory's jerk
    # times it is fed forward so the tilt leads by the same amount.
    attitude_lag_s: float = 0.03
    motor_lag_s: float = 0.015  # the same for the vertical axis and the motors' lag
    # Air drag grows with speed; this much of the reference velocity is fed forward (1/s).
    drag_ff_per_s: float = 0.15
    integral_limit_xy_m_s2: float = 1.0
    integral_limit_z_m_s2: float = 3.0
    max_tilt_deg: float = 20.0
    hover_thrust_frac: float = 1.0 / 2.2
    min_thrust_frac: float = 0.15
    max_thrust_frac: float = 0.95
    yaw_gain_per_s: float = 2.0
    max_yaw_rate_dps: float = 90.0


class SwarmPositionController:
    def __init__(self, n_drones: int, gains: PidGains | None = None) -> None:
        self.n = n = n_drones
        self.g = gains or PidGains()
        self.int_xy = np.zeros((n, 2))
        self.int_z = np.zeros(n)
        self._a = np.zeros((n, 3))
        self.acc_cmd = np.zeros((n, 3))
        self.tan_max_tilt = np.tan(np.radians(self.g.max_tilt_deg))

    def reset(self, drone: int) -> None:
        """Clear the horizontal integral; the vertical one is the drone's learned hover thrust and
        carries over from flight to flight."""
        self.int_xy[drone] = 0.0

    def hover_thrust_frac(self) -> np.ndarray:
        """Current hover-thrust estimate per drone, fraction of full thrust."""
        return self.g.hover_thrust_frac * (1.0 + self.int_z / GRAVITY_M_S2)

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
        """Fill the setpoint arrays for every drone (callers pick the rows they fly)."""
        g = self.g
        ep = ref_p - est_p
        ev = ref_v - est_v
        m = integrate.astype(float) * dt_s
        self.int_xy += (g.ki_xy * m)[:, None] * ep[:, :2]
        self.int_z += g.ki_z * m * ep[:, 2]
        _clip(self.int_xy, -g.integral_limit_xy_m_s2, g.integral_limit_xy_m_s2, out=self.int_xy)
        _clip(self.int_z, -g.integral_limit_z_m_s2, g.integral_limit_z_m_s2, out=self.int_z)
        a = self._a
        a[:, :2] = (
            ref_a[:, :2]
            + g.attitude_lag_s * ref_j[:, :2]
            + g.drag_ff_per_s * ref_v[:, :2]
            + g.kp_xy * ep[:, :2]
            + g.kd_xy * ev[:, :2]
            + self.int_xy
        )
        a[:, 2] = (
            ref_a[:, 2]
            + g.motor_lag_s * ref_j[:, 2]
            + g.drag_ff_per_s * ref_v[:, 2]
            + g.kp_z * ep[:, 2]
            + g.kd_z * ev[:, 2]
        )
        # Vertical: total specific force along world z, bounded so the drone neither free-falls nor
        # saturates; the integral scales the hover thrust.
        fz = _clip(GRAVITY_M_S2 + a[:, 2], 0.3 * GRAVITY_M_S2, 1.8 * GRAVITY_M_S2)
        # Horizontal: limit the tilt.
        ax, ay = a[:, 0], a[:, 1]
        ah = np.hypot(ax, ay)
        lim = fz * self.tan_max_tilt
        scale = np.where(ah > lim, lim / np.maximum(ah, 1e-9), 1.0)
        ax = ax * scale
        ay = ay * scale
        # What was asked of the drone (world frame, after the limits), for latency compensation.
        acc = self.acc_cmd
        acc[:, 0] = ax
        acc[:, 1] = ay
        acc[:, 2] = fz - GRAVITY_M_S2
        cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
        abx = cy * ax + sy * ay
        aby = -sy * ax + cy * ay
        f = np.sqrt(abx * abx + aby * aby + fz * fz)
        np.degrees(np.arctan2(abx, fz), out=pitch_deg)
        np.degrees(np.arcsin(_clip(-aby / f, -1.0, 1.0)), out=roll_deg)
        hover = self.hover_thrust_frac()
        frac = _clip(hover * f / GRAVITY_M_S2, g.min_thrust_frac, g.max_thrust_frac)
        thrust[:] = (frac * THRUST_FULL).astype(np.uint16)
        _clip(
            g.yaw_gain_per_s * np.degrees(yaw_rad), -g.max_yaw_rate_dps, g.max_yaw_rate_dps, out=yaw_rate_dps
        )
