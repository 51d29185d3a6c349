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

import math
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

    def compute_rows(
        self,
        rows: list[int],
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
        """`compute` for the given drones only, in plain floats: for a few drones a tenth of the
        cost of the array version (whose every numpy call costs microseconds), same law. The
        other rows of the outputs, integrals and acc_cmd are left as they were."""
        g = self.g
        grav = GRAVITY_M_S2
        lim_xy, lim_z = g.integral_limit_xy_m_s2, g.integral_limit_z_m_s2
        int_xy, int_z, acc = self.int_xy, self.int_z, self.acc_cmd
        for i in rows:
            rpx, rpy, rpz = ref_p[i].tolist()
            rvx, rvy, rvz = ref_v[i].tolist()
            rax, ray, raz = ref_a[i].tolist()
            rjx, rjy, rjz = ref_j[i].tolist()
            px, py, pz = est_p[i].tolist()
            vx, vy, vz = est_v[i].tolist()
            epx, epy, epz = rpx - px, rpy - py, rpz - pz
            evx, evy, evz = rvx - vx, rvy - vy, rvz - vz
            m = dt_s if integrate[i] else 0.0
            ix, iy = int_xy[i].tolist()
            ix = min(max(ix + g.ki_xy * m * epx, -lim_xy), lim_xy)
            iy = min(max(iy + g.ki_xy * m * epy, -lim_xy), lim_xy)
            iz = min(max(float(int_z[i]) + g.ki_z * m * epz, -lim_z), lim_z)
            int_xy[i] = (ix, iy)
            int_z[i] = iz
            ax = rax + g.attitude_lag_s * rjx + g.drag_ff_per_s * rvx + g.kp_xy * epx + g.kd_xy * evx + ix
            ay = ray + g.attitude_lag_s * rjy + g.drag_ff_per_s * rvy + g.kp_xy * epy + g.kd_xy * evy + iy
            az = raz + g.motor_lag_s * rjz + g.drag_ff_per_s * rvz + g.kp_z * epz + g.kd_z * evz
            fz = min(max(grav + az, 0.3 * grav), 1.8 * grav)
            ah = math.hypot(ax, ay)
            lim = fz * self.tan_max_tilt
            if ah > lim:
                scale = lim / max(ah, 1e-9)
                ax *= scale
                ay *= scale
            acc[i] = (ax, ay, fz - grav)
            yaw = float(yaw_rad[i])
            cy, sy = math.cos(yaw), math.sin(yaw)
            abx = cy * ax + sy * ay
            aby = -sy * ax + cy * ay
            f = math.sqrt(abx * abx + aby * aby + fz * fz)
            pitch_deg[i] = math.degrees(math.atan2(abx, fz))
            roll_deg[i] = math.degrees(math.asin(min(max(-aby / f, -1.0), 1.0)))
            hover = g.hover_thrust_frac * (1.0 + iz / grav)
            frac = min(max(hover * f / grav, g.min_thrust_frac), g.max_thrust_frac)
            thrust[i] = int(frac * THRUST_FULL)
            yaw_rate_dps[i] = min(
                max(g.yaw_gain_per_s * math.degrees(yaw), -g.max_yaw_rate_dps), g.max_yaw_rate_dps
            )
