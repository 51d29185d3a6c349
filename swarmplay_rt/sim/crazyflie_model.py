"""An identified Crazyflie 2.x: the numbers of the simulated drones, each with its source.

Sources
- [FW] bitcraze/crazyflie-firmware, tag 2026.08 (commit 2a18fc29):
  src/platform/interface/platform_defaults_cf2.h:47 ARM_LENGTH 0.046 m; :54 CF_MASS 0.029 kg
  (0.027 kg in tag 2024.10); :57-91 Bitcraze's measured thrust per motor as a cubic in motor voltage,
  v_motor = v_battery * PWM / 65535, THRUST_MAX 0.12 N per motor; :96-130 the attitude and rate PID
  gains. src/drivers/src/motors.c:180-222 and src/modules/src/stabilizer.c:208-219: battery
  compensation (Kconfig ENABLE_THRUST_BAT_COMPENSATED, default y): the 16-bit thrust is read as
  thrust / 65535 * THRUST_MAX newtons per motor and the PWM that gives it is found from the measured
  curve and the low-passed battery voltage (b = 0.01 per 1 kHz step: about 0.1 s).
  power_distribution_quadrotor.c:84-93 (legacy mixing), :160-190 (a motor above 65535 lowers all).
- [FO] J. Förster, "System Identification of the Crazyflie 2.0 Nano Quadrocopter", BSc thesis,
  ETH Zurich, 2015: inertia diag(16.571710, 16.655602, 29.261652) e-6 kg m^2 (the values the
  Crazyswarm2 simulator, crazyflie_sim/backend/np.py, uses); thrust coefficient
  k_F = 3.16e-10 N/rpm^2; linear rotor drag K_aero = diag(-9.1785, -9.1785, -10.311) e-7 kg/rad,
  the drag force being K_aero times the summed rotor speed (rad/s) times the velocity.
- [CS] IMRCLab/crazyswarm2 crazyflie_sim/backend/np.py: mass 0.034 kg (a Crazyflie with markers),
  arm 0.046 m, thrust-to-torque 0.006 m.
- [CB] I. Cheeseman, W. Bennett, "The effect of the ground on a helicopter rotor in forward
  flight", ARC R&M 3021, 1955: T_in_ground_effect / T = 1 / (1 - (R / 4z)^2).
- [BC] Bitcraze Crazyflie 2.1 product data: 250 mAh LiPo, flight time up to 7 min, so about
  0.25 Ah / (7/60 h) = 2.1 A at hover; 45 mm propellers (rotor radius 22.5 mm).
Stated assumptions (no first-hand identification found): motor time constant 30-50 ms (brushed
7x16 mm motors with 45 mm propellers); battery internal resistance plus wiring 0.10-0.20 ohm;
motor-to-motor thrust spread 2 % (sd, capped at 5 %); attitude trim (the IMU not level with the
rotor plane) up to 1 degree; the downwash of a drone above as a round jet (see `downwash_thrust_factor`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GRAVITY_M_S2 = 9.81
AIR_DENSITY_KG_M3 = 1.2

# [FW] platform_defaults_cf2.h
ARM_LENGTH_M = 0.046
CF_MASS_KG = 0.029
# 2.1+ propellers (the default build): thrust (N, per motor) = sum c_i v_motor^i.
VMOTOR2THRUST = (-0.02476537915958403, 0.06523793527519485, -0.026792504967750107, 0.006776789303971145)
THRUST_MIN_N = 0.012817578393224994  # below this the compensated motor is stopped (motors.c:199-202)
THRUST_MAX_N = 0.12  # per motor, what 65535 means when battery compensation is on
PWM_MAX = 65535
# [FW] stabilizer.c:211: first-order low pass of the battery voltage, b = 0.01 per 1 ms step.
VBAT_FILTER_TAU_S = 0.001 / 0.01

# [FO]
INERTIA_KG_M2 = (16.571710e-6, 16.655602e-6, 29.261652e-6)
THRUST_COEFF_N_PER_RPM2 = 3.16e-10
ROTOR_DRAG_KG_PER_RAD = (9.1785e-7, 9.1785e-7, 10.311e-7)  # magnitudes (the force opposes velocity)

# [BC]
ROTOR_RADIUS_M = 0.0225
BATTERY_CAPACITY_AH = 0.25
HOVER_CURRENT_A = 2.1  # at the nominal mass's hover thrust
NOMINAL_HOVER_THRUST_N = CF_MASS_KG * GRAVITY_M_S2
BATTERY_FULL_V = 4.2
BATTERY_EMPTY_V = 3.0
# Open-circuit voltage falls roughly linearly with charge over the usable range: volts per Ah.
BATTERY_V_PER_AH = (BATTERY_FULL_V - BATTERY_EMPTY_V) / BATTERY_CAPACITY_AH

# Rotor plane above the surface the drone rests on (legs and motor mounts), metres.
ROTOR_HEIGHT_AT_REST_M = 0.02
# [CB] is singular at z = R/4; below R/2 the factor is held (the rotor is then on the ground).
GROUND_EFFECT_MIN_Z_M = 0.5 * ROTOR_RADIUS_M

# The firmware's attitude loop (cascaded angle PI and rate PID at 500 Hz, [FW] gains), fitted as a
# second-order response theta'' = wn^2 (theta_cmd - theta) - 2 zeta wn theta' by
# `tools/fit_attitude_loop.py` (the port of the loop is sim/attitude_loop.py). The fit is
# dominated by the angle loop's kp = 6 /s: about 0.15 s to 63 % of a step.
ATTITUDE_WN_RAD_S = 15.0
ATTITUDE_ZETA = 1.06


def motor_thrust_n(v_motor: np.ndarray | float) -> np.ndarray | float:
    """Thrust of one motor (N) at a motor voltage (V), Bitcraze's measured cubic ([FW])."""
    c0, c1, c2, c3 = VMOTOR2THRUST
    v = v_motor
    return np.maximum(c0 + v * (c1 + v * (c2 + v * c3)), 0.0)


def motor_voltage_for(thrust_n: np.ndarray) -> np.ndarray:
    """The motor voltage the firmware computes for a thrust per motor (inverse of the cubic,
    motors.c:205-214; solved here by Newton steps from a start above the root)."""
    c0, c1, c2, c3 = VMOTOR2THRUST
    v = np.full_like(np.asarray(thrust_n, dtype=float), 3.0)
    for _ in range(6):
        f = c0 + v * (c1 + v * (c2 + v * c3)) - thrust_n
        df = c1 + v * (2.0 * c2 + v * 3.0 * c3)
        v = v - f / df
    return v


def rotor_speed_rad_s(thrust_n: np.ndarray) -> np.ndarray:
    """Rotor speed for a thrust per motor ([FO] k_F), rad/s."""
    rpm = np.sqrt(np.maximum(thrust_n, 0.0) / THRUST_COEFF_N_PER_RPM2)
    rad_s: np.ndarray = rpm * (2.0 * math.pi / 60.0)
    return rad_s


def ground_effect_factor(height_above_surface_m: np.ndarray) -> np.ndarray:
    """Thrust multiplier near a surface below the rotors ([CB])."""
    z = np.maximum(height_above_surface_m + ROTOR_HEIGHT_AT_REST_M, GROUND_EFFECT_MIN_Z_M)
    r = ROTOR_RADIUS_M / (4.0 * z)
    factor: np.ndarray = 1.0 / (1.0 - r * r)
    return factor


def induced_velocity_m_s(total_thrust_n: np.ndarray) -> np.ndarray:
    """Momentum-theory induced velocity of the four rotors at a total thrust."""
    area = 4.0 * math.pi * ROTOR_RADIUS_M**2
    v_m_s: np.ndarray = np.sqrt(np.maximum(total_thrust_n, 0.0) / (2.0 * AIR_DENSITY_KG_M3 * area))
    return v_m_s


def downwash_velocity_m_s(dz_m: np.ndarray, dr_m: np.ndarray, upper_thrust_n: np.ndarray) -> np.ndarray:
    """Downward air speed at a point dz below and dr beside a drone (a round jet from its rotor
    disc: velocity held at the induced velocity over the first 6.2 jet diameters, then 6.2 D / dz;
    half-width growing by 0.1 dz; a Gaussian profile). A stated model, not an identification."""
    d_jet = 4.0 * ROTOR_RADIUS_M  # equal-area diameter of the four rotor discs
    w_exit = induced_velocity_m_s(upper_thrust_n)
    dz = np.maximum(dz_m, 1e-3)
    centre = w_exit * np.minimum(1.0, 6.2 * d_jet / dz)
    half_width = np.maximum(0.5 * d_jet, 0.1 * dz)
    w_m_s: np.ndarray = centre * np.exp(-math.log(2.0) * (dr_m / half_width) ** 2) * (dz_m > 0.0)
    return w_m_s


def downwash_velocity_one(dz_m: float, dr_m: float, upper_thrust_n: float) -> float:
    """`downwash_velocity_m_s` of one point, in plain floats."""
    if dz_m <= 0.0:
        return 0.0
    d_jet = 4.0 * ROTOR_RADIUS_M
    area = 4.0 * math.pi * ROTOR_RADIUS_M**2
    w_exit = math.sqrt(max(upper_thrust_n, 0.0) / (2.0 * AIR_DENSITY_KG_M3 * area))
    dz = max(dz_m, 1e-3)
    centre = w_exit * min(1.0, 6.2 * d_jet / dz)
    half_width = max(0.5 * d_jet, 0.1 * dz)
    return centre * math.exp(-math.log(2.0) * (dr_m / half_width) ** 2)


def downwash_thrust_factor_one(inflow_m_s: float, own_thrust_n: float) -> float:
    """`downwash_thrust_factor` of one drone, in plain floats."""
    area = 4.0 * math.pi * ROTOR_RADIUS_M**2
    v_i = max(math.sqrt(max(own_thrust_n, 0.0) / (2.0 * AIR_DENSITY_KG_M3 * area)), 0.5)
    return min(max(1.0 - inflow_m_s / (2.0 * v_i), 0.3), 1.0)


def downwash_thrust_factor(inflow_m_s: np.ndarray, own_thrust_n: np.ndarray) -> np.ndarray:
    """Thrust multiplier of a drone whose rotors take in air moving down at inflow_m_s: at fixed
    rotor speed the thrust falls with the extra inflow, about 1 - w / (2 v_i) for small w
    (momentum theory), here held within [0.3, 1]."""
    v_i = np.maximum(induced_velocity_m_s(own_thrust_n), 0.5)
    factor: np.ndarray = np.clip(1.0 - inflow_m_s / (2.0 * v_i), 0.3, 1.0)
    return factor


@dataclass(frozen=True)
class DroneVariation:
    """How far the drones of a swarm differ from each other (drawn once from a seeded generator)."""

    mass_range_kg: tuple[float, float] = (0.028, 0.031)
    motor_spread_sd: float = 0.02
    motor_spread_max: float = 0.05
    trim_max_deg: float = 1.0
    motor_tau_range_s: tuple[float, float] = (0.03, 0.05)
    internal_resistance_range_ohm: tuple[float, float] = (0.10, 0.20)


@dataclass(frozen=True)
class DroneParams:
    """Per-drone parameters, arrays over the drone axis."""

    mass_kg: np.ndarray  # (n,)
    motor_gain: np.ndarray  # (n, 4) thrust of each motor relative to the measured curve
    trim_rad: np.ndarray  # (n, 2) roll, pitch the drone flies at when its IMU reads level
    motor_tau_s: np.ndarray  # (n,)
    internal_resistance_ohm: np.ndarray  # (n,)

    @property
    def thrust_gain(self) -> np.ndarray:
        """(n,) total thrust relative to four nominal motors (the rate and angle integrators take
        out the torque of unequal motors: 5 % of hover thrust on one motor needs about 2 of the
        rate integrator's 33.3 deg/s s limit)."""
        gain: np.ndarray = self.motor_gain.mean(axis=1)
        return gain


def draw_drones(n: int, rng: np.random.Generator, variation: DroneVariation | None = None) -> DroneParams:
    v = variation or DroneVariation()
    mass = rng.uniform(*v.mass_range_kg, size=n)
    spread = np.clip(rng.normal(0.0, v.motor_spread_sd, size=(n, 4)), -v.motor_spread_max, v.motor_spread_max)
    magnitude = np.radians(rng.uniform(0.0, v.trim_max_deg, size=n))
    direction = rng.uniform(0.0, 2.0 * math.pi, size=n)
    trim = np.stack([magnitude * np.cos(direction), magnitude * np.sin(direction)], axis=1)
    tau = rng.uniform(*v.motor_tau_range_s, size=n)
    resistance = rng.uniform(*v.internal_resistance_range_ohm, size=n)
    return DroneParams(
        mass_kg=mass,
        motor_gain=1.0 + spread,
        trim_rad=trim,
        motor_tau_s=tau,
        internal_resistance_ohm=resistance,
    )


def hover_command(mass_kg: float, thrust_gain: float = 1.0) -> int:
    """The 16-bit thrust a battery-compensated drone of this mass hovers at (far from surfaces)."""
    per_motor = mass_kg * GRAVITY_M_S2 / (4.0 * thrust_gain)
    return round(per_motor / THRUST_MAX_N * PWM_MAX)
