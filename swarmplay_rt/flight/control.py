"""Position control for the swarm: a PID per drone, computed for the drones flying on their pose.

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
  position error while the reference neither accelerates hard nor moves fast (tracking lag in a
  manoeuvre and drag at cruise speed are not a steady disturbance and would wind it up). With
  the poles of `PidGains` a trim or draft error is gone well before the touchdown.
Anti-windup: both are bounded and run only while the drone is airborne, clear of surfaces. The acceleration is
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


def _norm_below(x: float, y: float, limit: float) -> bool:
    """np.hypot(x, y) < limit, the same verdict: hypot's result is within an ulp of the true norm and
    x * x + y * y within a few ulps of its square, so outside a relative 1e-9 of the limit the
    square decides, and only nearer the limit (or for a NaN) is numpy's hypot taken."""
    sq, lim_sq = x * x + y * y, limit * limit
    if sq < lim_sq * (1.0 - 1e-9):
        return True
    if sq > lim_sq * (1.0 + 1e-9):
        return False
    return bool(np.hypot(x, y) < limit)


THRUST_FULL = 65535.0
# Up to this many rows the results are stored a row at a time, beyond in one indexed assignment.
ROW_STORES_MAX_ROWS = 8


def attitude_response_step(wn_rad_s: float, zeta: float, dt_s: float) -> tuple[float, ...]:
    """The second-order attitude response a'' = wn^2 (u - a) - 2 zeta wn a', discretised exactly
    for a command u held over dt_s (zero-order hold): (A00, A01, A10, A11, B0, B1) with
    a+ = A00 a + A01 a' + B0 u and a'+ = A10 a + A11 a' + B1 u."""
    m = np.zeros((3, 3))
    m[0, 1] = 1.0
    m[1, 0] = -wn_rad_s * wn_rad_s
    m[1, 1] = -2.0 * zeta * wn_rad_s
    m[1, 2] = wn_rad_s * wn_rad_s
    m *= dt_s
    # exp(m) by its Taylor series: |m| is a few tenths for a tick of 10 ms.
    e, term = np.eye(3), np.eye(3)
    for k in range(1, 30):
        term = term @ m / k
        e += term
    return (e[0, 0], e[0, 1], e[1, 0], e[1, 1], e[0, 2], e[1, 2])


@dataclass(frozen=True)
class PidGains:
    # Horizontal: state feedback on position, velocity, their integral and the attitude loop's
    # own state (the acceleration the drone produces and its rate, from the identified second-
    # order response below). With a'' = wn^2 (u - a) - 2 zeta wn a' the closed loop's
    # characteristic polynomial is
    #   s^5 + (2 zeta wn + wn^2 kj) s^4 + wn^2 (1 + ka) s^3 + wn^2 (kd s^2 + kp s + ki),
    # here (s + 5)^3 (s^2 + 30 s + 289): three poles at -5 /s, the attitude pair at -15 +- 8j,
    # with ki 160.6. The integral is added after the attitude terms (the model is driven by the
    # command less the integral, which only cancels trim and draft): it then equals the
    # disturbance it cancels, and ki 160.6 / (1 + ka) = 44.4 keeps the loop as designed.
    # The plain PID of before ((s + 2)^2 (s + 1.5) as if the attitude answered at once; kp 10,
    # kd 5.5, ki 6, no attitude terms) had, with the 0.15 s attitude response, 27 degrees of phase
    # margin and let a draft's turbulence (30 % of the draft, 0.5 s) move a hovering drone 4.7 cm
    # RMS at 1 m/s^2; this law 1.7 cm (poles at -4 /s: 2.4 cm, at -6 /s: 1.4 cm with less margin
    # for latency). It holds with 60 ms of radio latency or 5 mm of mocap noise (2.0, 2.3 cm).
    kp_xy: float = 113.0
    kd_xy: float = 29.82
    ki_xy: float = 44.4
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
    # Feedback on the attitude loop's own state, as the model below predicts it: the horizontal
    # acceleration the drone produces (the command through the identified second-order response)
    # and its rate, against the reference's acceleration and jerk (per m/s^2, per m/s^3). 0, 0:
    # a plain PID.
    ka_xy: float = 2.618
    kj_xy: float = 0.0591
    # The identified attitude response (sim/attitude_loop.py, tools/fit_attitude_loop.py: the
    # firmware's angle PI and rate PID at 500 Hz, gains platform_defaults_cf2.h:96-124).
    attitude_wn_rad_s: float = 15.0
    attitude_zeta: float = 1.06
    integral_limit_xy_m_s2: float = 2.0  # about 11 degrees of trim, or a strong draft
    # The horizontal integrator learns only while the reference accelerates less than this
    # and moves slower than this: at cruise speed it took up 0.17 m/s^2 in a 1.2 m transit at
    # 1 m/s (an error that grows with speed: neither trim nor draft), and carried to the cell that
    # pushed the drone 9 mm past its spot, unlearned only 0.5 s later (far cells' touchdowns
    # waited or stopped; tools/response_breakdown.py).
    integrate_xy_below_acc_m_s2: float = 0.5
    integrate_xy_below_speed_m_s: float = 0.25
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
        self._kp_f, self._kd_f, self._lag_f = self._kp.tolist(), self._kd.tolist(), self._lag.tolist()
        self._a = np.zeros((n, 3))
        self._tmp = np.zeros((n, 3))
        # The attitude model's state per drone: the horizontal acceleration the drone produces
        # from the commands so far (x, y, m/s^2) and its rate (x, y, m/s^3), world frame.
        self.att_model = np.zeros((n, 4))
        # What the drone is expected to accelerate at after this tick's command (world frame,
        # m/s^2): the attitude model's horizontal acceleration less the learned correction (the
        # trim and draft it cancels push the other way), the commanded vertical. The filters'
        # input (flight/estimation.py): the raw command would have them predict a response the
        # attitude loop gives only 0.15 s later, and a steady push by the learned correction
        # that the disturbance it cancels takes away.
        self.acc_expected = np.zeros((n, 3))
        # The tilt limit cut the last command: the horizontal integrator does not learn (wind-up
        # while a gust or a hard manoeuvre saturates the tilt).
        self.tilt_limited = np.zeros(n, dtype=bool)
        self._att_step: tuple[float, tuple[float, ...]] | None = None

    def level(self, mask: np.ndarray) -> None:
        """The drones in mask are not flown by this law (grounded, levelled, blind): the attitude
        model restarts from level when it flies them again."""
        self.att_model[mask] = 0.0
        self.acc_expected[mask] = 0.0
        self.tilt_limited[mask] = False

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
        rows: list[int] | None = None,
    ) -> None:
        """Fill the setpoint arrays (and `acc_cmd`) of the drones in `rows` (None: every drone);
        the integrators of the drones in `integrate` learn, the other rows are left as they are.

        Plain floats per drone: on a swarm of a few drones a loop over floats costs a fraction of
        the array expressions' call overhead. hypot, arctan2 and arcsin stay numpy calls (numpy's
        vectorised versions round differently from `math`'s), one per call over all rows; cos,
        sin, sqrt and degrees are the same in both."""
        g = self.g
        if rows is None:
            rows = list(range(self.n))
        if not rows:
            return
        ki_xy, ki_z, limit_xy = g.ki_xy, g.ki_hover_per_m_s, g.integral_limit_xy_m_s2
        hover_lo, hover_hi = g.min_hover_thrust_frac, g.max_hover_thrust_frac
        kpx, kpy, kpz = self._kp_f
        kdx, kdy, kdz = self._kd_f
        lagx, lagy, lagz = self._lag_f
        drag = g.drag_ff_per_s
        fz_lo, fz_hi = 0.3 * GRAVITY_M_S2, 1.8 * GRAVITY_M_S2
        tan_max = self.tan_max_tilt
        if self._att_step is None or self._att_step[0] != dt_s:
            self._att_step = (dt_s, attitude_response_step(g.attitude_wn_rad_s, g.attitude_zeta, dt_s))
        a00, a01, a10, a11, b0, b1 = self._att_step[1]
        ka, kj = g.ka_xy, g.kj_xy
        att_all = self.att_model.tolist()
        rp, rv, ra, rj = ref_p.tolist(), ref_v.tolist(), ref_a.tolist(), ref_j.tolist()
        ep_all, ev_all = est_p.tolist(), est_v.tolist()
        learn, yaws = integrate.tolist(), yaw_rad.tolist()
        hover, int_xy = self.hover.tolist(), self.int_xy.tolist()
        calm_acc = g.integrate_xy_below_acc_m_s2
        slow2 = g.integrate_xy_below_speed_m_s * g.integrate_xy_below_speed_m_s
        limited = self.tilt_limited.tolist()
        acc_xy, fzs, ints = [], [], []
        for i in rows:
            px, py, pz = rp[i]
            qx, qy, qz = ep_all[i]
            vx, vy, vz = rv[i]
            wx, wy, wz = ev_all[i]
            ax_, ay_, az_ = ra[i]
            jx, jy, jz = rj[i]
            ex, ey, ez = px - qx, py - qy, pz - qz
            # The same operations in the same order as the array form: feed-forward, then PID.
            ax = kpx * ex + (vx - wx) * kdx + lagx * jx + ax_ + drag * vx
            ay = kpy * ey + (vy - wy) * kdy + lagy * jy + ay_ + drag * vy
            mx, my, nx, ny = att_all[i]
            ax += ka * (ax_ - mx) + kj * (jx - nx)
            ay += ka * (ay_ - my) + kj * (jy - ny)
            az = kpz * ez + (vz - wz) * kdz + lagz * jz + az_ + drag * vz
            m = (1.0 if learn[i] else 0.0) * dt_s
            # Clipping as np.maximum then np.minimum do it (conditional expressions: no calls).
            h = hover[i] + (ki_z * m) * ez
            h = hover_lo if hover_lo > h else h
            hover[i] = hover_hi if hover_hi < h else h
            slow = vx * vx + vy * vy < slow2
            calm = _norm_below(ax_, ay_, calm_acc)
            w = (ki_xy * m) * (1.0 if calm and slow and not limited[i] else 0.0)
            ix, iy = int_xy[i]
            ix += w * ex
            iy += w * ey
            ix = -limit_xy if -limit_xy > ix else ix
            ix = limit_xy if limit_xy < ix else ix
            iy = -limit_xy if -limit_xy > iy else iy
            iy = limit_xy if limit_xy < iy else iy
            int_xy[i] = [ix, iy]
            acc_xy.append((ax + ix, ay + iy))
            ints.append((ix, iy))
            # Vertical: total specific force along world z, bounded so the drone neither
            # free-falls nor saturates.
            fz = GRAVITY_M_S2 + az
            fz = fz_lo if fz_lo > fz else fz
            fzs.append(fz_hi if fz_hi < fz else fz)
        hover_out, int_out = self.hover, self.int_xy
        for i in rows:
            hover_out[i] = hover[i]
            int_out[i] = int_xy[i]
        # Horizontal: limit the tilt.
        axy = np.array(acc_xy)
        ahs = np.hypot(axy[:, 0], axy[:, 1]).tolist()
        acc = self.acc_cmd
        abxs, abys, fs = [], [], []
        for k, i in enumerate(rows):
            ax, ay = acc_xy[k]
            fz = fzs[k]
            ah = ahs[k]
            scale = fz * tan_max / (1e-9 if ah < 1e-9 else ah)
            scale = 1.0 if scale > 1.0 else scale
            limited[i] = scale < 1.0
            ax *= scale
            ay *= scale
            # What was asked of the drone (world frame, after the limits), for latency compensation.
            acc[i] = (ax, ay, fz - GRAVITY_M_S2)
            # The model is driven by the command less the learned correction: that part only
            # cancels the trim and draft, and the drone is expected to give the rest.
            mx, my, nx, ny = att_all[i]
            ux, uy = ax - ints[k][0], ay - ints[k][1]
            att_all[i] = [
                a00 * mx + a01 * nx + b0 * ux,
                a00 * my + a01 * ny + b0 * uy,
                a10 * mx + a11 * nx + b1 * ux,
                a10 * my + a11 * ny + b1 * uy,
            ]
            yaw = yaws[i]
            cy, sy = math.cos(yaw), math.sin(yaw)
            abx = cy * ax + sy * ay
            aby = cy * ay - sy * ax
            f = math.sqrt(abx * abx + aby * aby + fz * fz)
            abxs.append(abx)
            c = -aby / f
            c = -1.0 if c < -1.0 else c
            abys.append(1.0 if c > 1.0 else c)
            fs.append(f)
        if len(rows) <= ROW_STORES_MAX_ROWS:  # a few rows: one store each (a fraction of indexing's cost)
            tilt_limited, att_model, acc_expected = self.tilt_limited, self.att_model, self.acc_expected
            for k, i in enumerate(rows):
                tilt_limited[i] = limited[i]
                att = att_model[i] = att_all[i]
                acc_expected[i] = (att[0], att[1], fzs[k] - GRAVITY_M_S2)
        else:  # many: one indexed assignment each for all rows
            self.tilt_limited[rows] = [limited[i] for i in rows]
            self.att_model[rows] = [att_all[i] for i in rows]
            self.acc_expected[rows] = [
                (att_all[i][0], att_all[i][1], fzs[k] - GRAVITY_M_S2) for k, i in enumerate(rows)
            ]
        pitch = np.arctan2(np.array(abxs), np.array(fzs)).tolist()
        roll = np.arcsin(np.array(abys)).tolist()
        degrees = math.degrees  # the same product as np.degrees
        t_lo, t_hi = g.min_thrust_frac, g.max_thrust_frac
        yaw_gain, max_rate = g.yaw_gain_per_s, g.max_yaw_rate_dps
        for k, i in enumerate(rows):
            pitch_deg[i] = degrees(pitch[k])
            roll_deg[i] = degrees(roll[k])
            frac = hover[i] * fs[k] / GRAVITY_M_S2
            frac = t_lo if t_lo > frac else frac
            thrust[i] = int((t_hi if t_hi < frac else frac) * THRUST_FULL)
            rate = yaw_gain * degrees(yaws[i])
            rate = -max_rate if -max_rate > rate else rate
            yaw_rate_dps[i] = max_rate if max_rate < rate else rate
