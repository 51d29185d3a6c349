"""The identified Crazyflie model: its numbers against their sources, and each effect's direction."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.ports import SetpointBatch, SetpointMode
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.sim import SwarmSim
from swarmplay_rt.sim import crazyflie_model as cf
from swarmplay_rt.sim.attitude_loop import firmware_step_response, fit_second_order
from swarmplay_rt.sim.physics import FULL_THRUST_N, thrust_fraction

P = 10_000_000


def test_the_published_numbers():
    assert cf.ARM_LENGTH_M == 0.046  # platform_defaults_cf2.h:47
    assert cf.INERTIA_KG_M2 == (16.571710e-6, 16.655602e-6, 29.261652e-6)  # Förster 2015
    assert cf.THRUST_MAX_N == 0.12  # platform_defaults_cf2.h:74
    # Bitcraze's measured curve: about 0.12 N per motor at 3.1 V, none below about 0.45 V
    assert cf.motor_thrust_n(3.1) == pytest.approx(0.122, abs=0.005)
    assert cf.motor_thrust_n(0.3) == 0.0


def test_the_attitude_constants_are_the_fit_of_the_ported_firmware_loop():
    response = firmware_step_response(10.0, motor_tau_s=0.04)
    wn, zeta, rms = fit_second_order(response, 10.0)
    assert (wn, zeta) == pytest.approx((cf.ATTITUDE_WN_RAD_S, cf.ATTITUDE_ZETA))
    assert rms < 0.05 * 10.0
    t63 = response.t_s[np.argmax(response.roll_deg >= 6.32)]
    assert 0.12 < t63 < 0.18  # dominated by the angle loop's kp = 6 /s
    assert response.peak_rate_output < 32767  # a 10 degree step stays inside the int16 output


def test_compensated_thrust_holds_with_the_battery_until_it_cannot_supply_the_voltage():
    command = 40000.0
    full = thrust_fraction(command, 4.1, 4.1, 1.0, True)
    assert full == pytest.approx(command / 65535, rel=1e-6)  # 16-bit thrust means newtons
    assert thrust_fraction(command, 3.5, 3.5, 1.0, True) == pytest.approx(full, rel=1e-6)
    # 60000 asks 0.11 N a motor: about 3.0 V at the motor, more than a 2.9 V battery under load gives
    assert thrust_fraction(60000.0, 2.9, 2.9, 1.0, True) < 0.97 * 60000 / 65535
    # without compensation (an older build) thrust falls with the battery voltage at fixed PWM
    assert thrust_fraction(command, 3.5, 3.5, 1.0, False) < 0.85 * thrust_fraction(
        command, 4.1, 4.1, 1.0, False
    )
    # the firmware compensates with its filtered reading: a fresh sag is not compensated yet
    assert thrust_fraction(command, 4.1, 3.7, 1.0, True) < full


def test_the_array_thrust_equals_the_float_thrust():
    from swarmplay_rt.sim.physics import thrust_fractions

    rng = np.random.default_rng(0)
    cmd = rng.uniform(0, 65535, 200)
    cmd[:10] = 0.0
    cmd[10:20] = 500.0  # below the compensated minimum
    vf, sv, gain = rng.uniform(2.8, 4.2, 200), rng.uniform(2.8, 4.2, 200), rng.uniform(0.95, 1.05, 200)
    for comp in (True, False):
        arr = thrust_fractions(cmd, vf, sv, gain, comp)
        one = [thrust_fraction(*args, comp) for args in zip(cmd, vf, sv, gain, strict=True)]
        assert np.allclose(arr, one, rtol=1e-12, atol=0.0)


def test_ground_effect_adds_thrust_near_a_surface_and_fades_within_rotor_radii():
    near = float(cf.ground_effect_factor(np.array(0.0))[()])
    assert 1.03 < near < 1.2
    assert float(cf.ground_effect_factor(np.array(0.3))[()]) == pytest.approx(1.0, abs=0.001)


def test_downwash_takes_thrust_from_a_drone_below_and_not_beside():
    upper = 0.3
    below = cf.downwash_velocity_m_s(np.array(0.2), np.array(0.0), np.array(upper))
    beside = cf.downwash_velocity_m_s(np.array(0.2), np.array(0.3), np.array(upper))
    assert float(below) > 2.0  # close to the rotors' induced velocity (about 4 m/s)
    assert float(beside) < 0.05 * float(below)
    assert float(cf.downwash_thrust_factor(below, np.array(upper))) < 0.8


def test_the_float_downwash_equals_the_array_one():
    for dz, dr, t in ((0.2, 0.0, 0.3), (0.7, 0.05, 0.25), (0.05, 0.1, 0.4), (-0.1, 0.0, 0.3)):
        arr = float(cf.downwash_velocity_m_s(np.array(dz), np.array(dr), np.array(t)))
        assert cf.downwash_velocity_one(dz, dr, t) == pytest.approx(arr, rel=1e-12, abs=1e-15)
        w = max(arr, 0.0)
        assert cf.downwash_thrust_factor_one(w, t) == pytest.approx(
            float(cf.downwash_thrust_factor(np.array(w), np.array(t))), rel=1e-12
        )


def test_per_drone_variation_is_seeded_and_within_its_ranges():
    a = cf.draw_drones(50, np.random.default_rng(1))
    b = cf.draw_drones(50, np.random.default_rng(1))
    assert np.array_equal(a.mass_kg, b.mass_kg) and np.array_equal(a.motor_gain, b.motor_gain)
    v = cf.DroneVariation()
    assert np.all((a.mass_kg >= v.mass_range_kg[0]) & (a.mass_kg <= v.mass_range_kg[1]))
    assert np.all(np.abs(a.motor_gain - 1.0) <= v.motor_spread_max + 1e-12)
    assert np.degrees(np.hypot(*a.trim_rad.T)).max() <= v.trim_max_deg
    assert np.degrees(np.hypot(*a.trim_rad.T)).max() > 0.5 * v.trim_max_deg
    assert np.all((a.motor_tau_s >= 0.03) & (a.motor_tau_s <= 0.05))


class Rig:
    def __init__(self, n: int = 2, **physics) -> None:
        self.clock = SimClock()
        self.sim = SwarmSim(load_arena(), n, np.random.default_rng(5), physics_options=physics or None)
        self.clock.add_listener(self.sim.advance_to)
        self.sp = SetpointBatch.zeros(n)

    def send(self, seconds: float, mode: SetpointMode, thrust: int | list[int] = 0) -> None:
        self.sp.mode[:] = mode
        self.sp.thrust[:] = thrust
        for _ in range(round(seconds * 1e9 / P)):
            self.sim.radio.submit(self.clock.now_ns(), self.sp)
            self.clock.sleep_until(self.clock.now_ns() + P)


def test_the_battery_sags_under_load_and_recovers_at_rest():
    rig = Rig(n=1)
    rig.send(0.1, SetpointMode.MOTORS_OFF)
    rest = float(rig.sim.radio.link_status().battery_v[0])
    hover = int(rig.sim.physics.hover_command_frac()[0] * 65535)
    rig.send(1.0, SetpointMode.FLY, thrust=int(hover * 1.1))
    flying = float(rig.sim.radio.link_status().battery_v[0])
    assert 0.15 < rest - flying < 0.6  # about 2 A through 0.1-0.2 ohm
    rig.send(3.0, SetpointMode.MOTORS_OFF)
    again = float(rig.sim.radio.link_status().battery_v[0])
    assert flying < again < rest  # back up, less the charge used


def test_a_drone_at_its_hover_command_holds_height_out_of_ground_effect():
    rig = Rig(n=1)
    ph = rig.sim.physics
    rig.send(0.05, SetpointMode.MOTORS_OFF)
    hover = ph.hover_command_frac()[0]
    rig.send(0.8, SetpointMode.FLY, thrust=int(hover * 1.2 * 65535))
    rig.send(0.3, SetpointMode.FLY, thrust=int(hover * 0.95 * 65535))  # brake the climb
    v0 = float(rig.sim.velocities_m_s[0, 2])
    rig.send(0.5, SetpointMode.FLY, thrust=round(ph.hover_command_frac()[0] * 65535))
    # no vertical acceleration beyond the drag on what speed it had (0.5 s, drag about 0.2 /s)
    dv = float(rig.sim.velocities_m_s[0, 2]) - v0
    assert dv == pytest.approx(-ph.drag_per_s[0, 2] * v0 * 0.5, abs=0.05)
    assert ph.thrust_frac[0] * FULL_THRUST_N == pytest.approx(ph.mass_kg[0] * cf.GRAVITY_M_S2, rel=0.02)


def test_the_motor_voltage_of_a_command_is_solved_once_and_the_cache_is_bounded(monkeypatch):
    from swarmplay_rt.sim import thrust

    monkeypatch.setattr(thrust, "_MOTOR_V_OF_COMMAND", {})
    monkeypatch.setattr(thrust, "MOTOR_V_CACHE_MAX", 3)
    first = [thrust.thrust_fraction(c, 3.9, 3.8, 1.02, True) for c in (30000, 36000, 42000)]
    again = [thrust.thrust_fraction(c, 3.9, 3.8, 1.02, True) for c in (30000, 36000, 42000)]
    assert first == again and len(thrust._MOTOR_V_OF_COMMAND) == 3
    thrust.thrust_fraction(50000, 3.9, 3.8, 1.02, True)
    assert len(thrust._MOTOR_V_OF_COMMAND) == 1  # full: cleared, then this one
    arrays = thrust.thrust_fractions(
        np.array([30000.0, 36000.0, 42000.0]), np.full(3, 3.9), np.full(3, 3.8), np.full(3, 1.02), True
    )
    assert np.allclose(arrays, first, rtol=1e-12, atol=0)
