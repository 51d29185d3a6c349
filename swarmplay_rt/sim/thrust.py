"""The thrust a Crazyflie's motors give for a firmware thrust command (sources in
sim.crazyflie_model): battery compensation as in the firmware, Bitcraze's measured curve."""

from __future__ import annotations

import numpy as np

from swarmplay_rt.sim import crazyflie_model as cf

THRUST_MAX_RAW = 65535
# Full thrust of four motors (N): what a 16-bit thrust of 65535 means with battery compensation.
FULL_THRUST_N = 4.0 * cf.THRUST_MAX_N

# The motor voltage the compensated firmware computes for a thrust command depends on the command
# alone (a 16-bit integer on the radio): solved once per command. Bounded: cleared when full.
MOTOR_V_CACHE_MAX = 65536
_MOTOR_V_OF_COMMAND: dict[float, float] = {}


def _motor_voltage_one(wanted_n: float) -> float:
    """Motor voltage for a thrust per motor (N): Newton on the measured cubic from above the root
    (monotonic there), as `crazyflie_model.motor_voltage_for` but in plain floats."""
    c0, c1, c2, c3 = cf.VMOTOR2THRUST
    v = 3.0
    for _ in range(6):
        v -= (c0 + v * (c1 + v * (c2 + v * c3)) - wanted_n) / (c1 + v * (2.0 * c2 + v * 3.0 * c3))
    return v


def thrust_fraction(
    command: float, vbat_filtered: float, supply_v: float, gain: float, compensated: bool
) -> float:
    """Thrust of four motors as a fraction of FULL_THRUST_N for a firmware thrust command.

    Compensated (motors.c:180-222): newtons per motor = command / 65535 * THRUST_MAX, zero below
    THRUST_MIN; the motor voltage for it from the measured curve, PWM = that over the filtered
    battery voltage, capped at full (powerDistributionCap). The motors then get PWM times the
    true voltage under load and give `gain` times the measured curve at it."""
    if command <= 0.0:
        return 0.0
    if compensated:
        v = _MOTOR_V_OF_COMMAND.get(command)
        if v is None:
            wanted = command / THRUST_MAX_RAW * cf.THRUST_MAX_N
            if wanted < cf.THRUST_MIN_N:
                return 0.0
            v = _motor_voltage_one(wanted)
            if len(_MOTOR_V_OF_COMMAND) >= MOTOR_V_CACHE_MAX:
                _MOTOR_V_OF_COMMAND.clear()
            _MOTOR_V_OF_COMMAND[command] = v
        pwm = min(v / max(vbat_filtered, 2.0), 1.0)
    else:
        pwm = min(command / THRUST_MAX_RAW, 1.0)
    v_motor = pwm * supply_v
    c0, c1, c2, c3 = cf.VMOTOR2THRUST
    per_motor = max(c0 + v_motor * (c1 + v_motor * (c2 + v_motor * c3)), 0.0)
    return gain * per_motor / cf.THRUST_MAX_N


def thrust_fractions(
    command: np.ndarray, vbat_filtered: np.ndarray, supply_v: np.ndarray, gain: np.ndarray, compensated: bool
) -> np.ndarray:
    """`thrust_fraction` for arrays of drones (the same steps, vectorised)."""
    c0, c1, c2, c3 = cf.VMOTOR2THRUST
    if compensated:
        wanted = command / THRUST_MAX_RAW * cf.THRUST_MAX_N
        v = np.full_like(wanted, 3.0)
        for _ in range(6):
            v -= (c0 + v * (c1 + v * (c2 + v * c3)) - wanted) / (c1 + v * (2.0 * c2 + v * 3.0 * c3))
        pwm = np.minimum(v / np.maximum(vbat_filtered, 2.0), 1.0)
        off = (command <= 0.0) | (wanted < cf.THRUST_MIN_N)
    else:
        pwm = np.minimum(command / THRUST_MAX_RAW, 1.0)
        off = command <= 0.0
    v_motor = pwm * supply_v
    per_motor = np.maximum(c0 + v_motor * (c1 + v_motor * (c2 + v_motor * c3)), 0.0)
    return np.where(off, 0.0, gain * per_motor / cf.THRUST_MAX_N)
