"""The Crazyflie firmware's roll attitude loop, ported to fit the simulator's second-order model.

Too slow to run inside the simulator (two PIDs at 500 Hz and four motors per drone and axis), it
is run offline (`tools/fit_attitude_loop.py`) on one axis, and its step response gives the
natural frequency and damping of crazyflie_model.ATTITUDE_WN_RAD_S / ATTITUDE_ZETA.

Ported from crazyflie-firmware (tag 2026.08): controller_pid.c (attitude then rate PID every
2 ms, ATTITUDE_RATE = RATE_500_HZ, stabilizer_types.h:372), attitude_pid_controller.c:141-171
(rate output saturated to int16), pid.c `pidUpdate` (derivative on the measurement, integral
clamped to the integration limit; filters off by default, platform_defaults.h:100-113), gains of
platform_defaults_cf2.h:96-124, legacy mixing (power_distribution_quadrotor.c:84-93), battery-
compensated thrust (motors.c:198: thrust / 65535 * THRUST_MAX per motor). The body: Förster's
roll inertia, the motors a first-order lag. The attitude estimate is taken as exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmplay_rt.sim.crazyflie_model import ARM_LENGTH_M, INERTIA_KG_M2, PWM_MAX, THRUST_MAX_N


@dataclass(frozen=True)
class AttitudeGains:
    """platform_defaults_cf2.h:96-100 (roll rate) and 114-118 (roll)."""

    rate_kp: float = 250.0
    rate_ki: float = 500.0
    rate_kd: float = 2.5
    rate_i_limit: float = 33.3
    angle_kp: float = 6.0
    angle_ki: float = 3.0
    angle_i_limit: float = 20.0


@dataclass(frozen=True)
class StepResponse:
    t_s: np.ndarray
    roll_deg: np.ndarray
    peak_rate_output: float  # largest |rate PID output| (int16 saturation at 32767)
    min_motor_command: float  # smallest motor command seen (0 = a motor would stop)
    max_motor_command: float  # largest (65535 = saturated)


def firmware_step_response(
    step_deg: float,
    *,
    motor_tau_s: float = 0.04,
    base_thrust: float = 38000.0,
    duration_s: float = 1.0,
    gains: AttitudeGains | None = None,
) -> StepResponse:
    """Roll response of the ported loop to a step of the roll setpoint, simulated at 1 kHz."""
    g = gains or AttitudeGains()
    dt, pid_dt = 0.001, 0.002
    n = round(duration_s / dt)
    newton_per_unit = THRUST_MAX_N / PWM_MAX
    lever = ARM_LENGTH_M / math.sqrt(2.0)
    roll = rate = 0.0  # degrees, degrees per second
    angle_i = rate_i = 0.0
    prev_rate = 0.0
    output = 0
    forces = np.full(4, base_thrust * newton_per_unit)
    out = np.empty(n)
    peak = 0.0
    lo, hi = math.inf, -math.inf
    for k in range(n):
        if k % 2 == 0:
            err = step_deg - roll
            angle_i = min(max(angle_i + err * pid_dt, -g.angle_i_limit), g.angle_i_limit)
            rate_desired = g.angle_kp * err + g.angle_ki * angle_i
            rate_err = rate_desired - rate
            rate_i = min(max(rate_i + rate_err * pid_dt, -g.rate_i_limit), g.rate_i_limit)
            deriv = -(rate - prev_rate) / pid_dt
            prev_rate = rate
            u = g.rate_kp * rate_err + g.rate_ki * rate_i + g.rate_kd * deriv
            output = int(max(min(u, 32767.0), -32767.0))
            peak = max(peak, abs(u))
        r = int(output / 2.0)
        command = np.array([base_thrust - r, base_thrust - r, base_thrust + r, base_thrust + r])
        lo, hi = min(lo, float(command.min())), max(hi, float(command.max()))
        target = np.clip(command, 0.0, PWM_MAX) * newton_per_unit
        forces += (target - forces) * (dt / motor_tau_s)
        torque = lever * ((forces[2] + forces[3]) - (forces[0] + forces[1]))
        rate += math.degrees(torque / INERTIA_KG_M2[0]) * dt
        roll += rate * dt
        out[k] = roll
    return StepResponse(np.arange(1, n + 1) * dt, out, peak, lo, hi)


def second_order_response(wn: np.ndarray, zeta: np.ndarray, step: float, n: int, dt: float) -> np.ndarray:
    """theta'' = wn^2 (step - theta) - 2 zeta wn theta', semi-implicit Euler at dt, for arrays of
    (wn, zeta) at once: (len, n)."""
    th = np.zeros_like(wn)
    om = np.zeros_like(wn)
    out = np.empty((wn.size, n))
    for k in range(n):
        om += (wn * wn * (step - th) - 2.0 * zeta * wn * om) * dt
        th += om * dt
        out[:, k] = th
    return out


def fit_second_order(response: StepResponse, step_deg: float) -> tuple[float, float, float]:
    """(wn rad/s, zeta, rms error in degrees) of the best second-order fit on a 0.5 rad/s x 0.02 grid."""
    wn, zeta = np.meshgrid(np.arange(5.0, 60.0, 0.5), np.arange(0.3, 1.6, 0.02))
    wn, zeta = wn.ravel(), zeta.ravel()
    dt = float(response.t_s[0])
    model = second_order_response(wn, zeta, step_deg, response.roll_deg.size, dt)
    err = np.sqrt(np.mean((model - response.roll_deg[None, :]) ** 2, axis=1))
    best = int(np.argmin(err))
    return float(wn[best]), float(zeta[best]), float(err[best])
