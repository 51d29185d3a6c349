"""Simulated Crazyflies: firmware behaviour (thrust lock, watchdogs, e-stop), signs, ground contact."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.ports import SetpointBatch, SetpointMode
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.sim import SwarmSim
from swarmplay_rt.sim.firmware import cflib_setpoint_payload

P = 10_000_000


class Bench:
    """One simulated drone fed setpoints by hand on the simulated clock."""

    def __init__(self, n: int = 1, seed: int = 0) -> None:
        self.arena = load_arena()
        self.clock = SimClock()
        self.sim = SwarmSim(self.arena, n, np.random.default_rng(seed))
        self.clock.add_listener(self.sim.advance_to)
        self.sp = SetpointBatch.zeros(n)

    def send(
        self, seconds: float, mode: SetpointMode, thrust: int = 0, roll: float = 0.0, pitch: float = 0.0
    ):
        self.sp.mode[:] = mode
        self.sp.thrust[:] = thrust
        self.sp.roll_deg[:] = roll
        self.sp.pitch_deg[:] = pitch
        for _ in range(round(seconds * 1e9 / P)):
            t = self.clock.now_ns() + P
            self.sim.radio.submit(self.clock.now_ns(), self.sp)
            self.clock.sleep_until(t)

    def send_packets(self, seconds: float, payload: bytes) -> None:
        """The same cflib setpoint packet to every drone's firmware each period, bypassing the radio
        adapter (which sends a zero-thrust setpoint first)."""
        for _ in range(round(seconds * 1e9 / P)):
            t = self.clock.now_ns() + P
            for i in range(self.sim.n):
                self.sim.physics.receive(self.clock.now_ns(), i, payload)
            self.clock.sleep_until(t)

    @property
    def z(self) -> float:
        return float(self.sim.positions_m[0, 2])


def test_resting_drone_stays_on_its_pad():
    b = Bench()
    z0 = b.z
    b.send(1.0, SetpointMode.SILENT)
    assert b.z == pytest.approx(z0)
    assert z0 == pytest.approx(b.arena.pads_m[0, 2] + b.arena.rest_offset_m)
    assert not b.sim.airborne[0]


def test_thrust_is_locked_until_a_zero_thrust_setpoint():
    b = Bench()
    z0 = b.z
    b.send_packets(0.5, cflib_setpoint_payload(0.0, 0.0, 0.0, 50000))
    assert b.z == pytest.approx(z0)  # locked since boot: nothing happens
    b.send_packets(0.05, cflib_setpoint_payload(0.0, 0.0, 0.0, 0))
    b.send_packets(0.5, cflib_setpoint_payload(0.0, 0.0, 0.0, 50000))
    assert b.z > z0 + 0.1


def test_the_radio_sends_a_zero_thrust_setpoint_before_the_first_flight_setpoint():
    b = Bench()  # as the cflib adapter does on a link that has not carried one
    z0 = b.z
    b.send(0.5, SetpointMode.FLY, thrust=50000)
    assert b.z > z0 + 0.1


def test_hover_thrust_is_where_real_crazyflies_hover():
    """Crazyflie 2.x hover at about 36-50k of 65535 depending on mass and battery."""
    b = Bench(n=5)
    ph = b.sim.physics
    hover = ph.hover_command_frac() * 65535
    assert np.all((hover > 36000) & (hover < 50000))
    assert np.all((ph.mass_kg >= 0.027) & (ph.mass_kg <= 0.034))


def test_cflib_pitch_positive_moves_towards_plus_x_and_roll_positive_towards_minus_y():
    """The signs of crazyflie-firmware position_controller_pid.c:251-252 with cflib's negated pitch."""
    b = Bench()
    b.send(0.05, SetpointMode.MOTORS_OFF)
    hover = int(b.sim.physics.hover_command_frac()[0] * 65535)
    b.send(0.6, SetpointMode.FLY, thrust=int(hover * 1.3))
    x0 = float(b.sim.positions_m[0, 0])
    b.send(0.6, SetpointMode.FLY, thrust=int(hover * 1.05), pitch=8.0)
    assert b.sim.positions_m[0, 0] > x0 + 0.05
    assert np.degrees(b.sim.attitudes_rad[0, 1]) < -6.5  # the firmware's attitude.pitch: nose down
    y1 = float(b.sim.positions_m[0, 1])
    b.send(0.6, SetpointMode.FLY, thrust=int(hover * 1.05), pitch=0.0, roll=8.0)
    assert b.sim.positions_m[0, 1] < y1 - 0.05


def test_cflib_yaw_rate_positive_turns_clockwise():
    """crtp_commander_rpyt.c:215 negates the packet's yaw rate; yaw is counter-clockwise."""
    b = Bench()
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.sp.yaw_rate_dps[:] = 30.0
    b.send(1.0, SetpointMode.FLY, thrust=40000)
    assert np.degrees(b.sim.attitudes_rad[0, 2]) == pytest.approx(-30.0, abs=0.5)


def test_thrust_above_60000_is_capped_and_below_1000_is_zero():
    b = Bench()
    b.send_packets(0.02, cflib_setpoint_payload(0.0, 0.0, 0.0, 0))
    b.send_packets(0.01, cflib_setpoint_payload(0.0, 0.0, 0.0, 65535))
    assert b.sim.physics.sp_thrust[0] == 60000
    b.send_packets(0.01, cflib_setpoint_payload(0.0, 0.0, 0.0, 999))
    assert b.sim.physics.sp_thrust[0] == 0


def test_attitude_follows_the_set_point_as_the_firmware_loop_does():
    """About 0.15 s to 63 % of a step (tools/fit_attitude_loop.py), settling at the set-point plus
    the drone's trim."""
    b = Bench()
    trim_deg = float(np.degrees(b.sim.physics.trim_rad[0, 0]))
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.send(0.6, SetpointMode.FLY, thrust=42000)  # airborne
    start = float(np.degrees(b.sim.attitudes_rad[0, 0]))
    assert start == pytest.approx(trim_deg, abs=0.1)
    b.send(0.05, SetpointMode.FLY, thrust=42000, roll=10.0)
    assert np.degrees(b.sim.attitudes_rad[0, 0]) - start < 3.0  # lagging after 50 ms
    b.send(0.10, SetpointMode.FLY, thrust=42000, roll=10.0)
    assert 4.5 < np.degrees(b.sim.attitudes_rad[0, 0]) - start < 8.0  # about 63 % after 0.15 s
    b.send(0.6, SetpointMode.FLY, thrust=42000, roll=10.0)
    assert np.degrees(b.sim.attitudes_rad[0, 0]) == pytest.approx(10.0 + trim_deg, abs=0.2)


def test_watchdogs_level_after_half_a_second_and_stop_the_motors_after_two():
    b = Bench()
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.send(0.6, SetpointMode.FLY, thrust=45000, roll=5.0)
    b.send(0.4, SetpointMode.SILENT)  # 0.4 s: still tilted, motors on
    assert np.degrees(b.sim.attitudes_rad[0, 0]) > 3.5
    assert b.sim.motors_on[0]
    b.send(0.3, SetpointMode.SILENT)  # past 0.5 s: levelled, thrust kept
    assert abs(np.degrees(b.sim.attitudes_rad[0, 0])) < 1.0
    assert b.sim.motors_on[0]
    b.send(1.5, SetpointMode.SILENT)  # past 2 s: motors off, drone falls
    assert not b.sim.motors_on[0]
    b.send(3.0, SetpointMode.SILENT)
    assert not b.sim.airborne[0]
    # the supervisor is locked: no setpoint, not even after a zero-thrust one, starts the motors
    z = b.z
    b.send(0.1, SetpointMode.MOTORS_OFF)
    b.send(0.3, SetpointMode.FLY, thrust=50000)
    assert b.z == pytest.approx(z)
    b.sim.physics.estopped[0] = False  # rebooted by hand
    b.send(0.5, SetpointMode.FLY, thrust=50000)
    assert b.z > z + 0.05


def test_a_drone_left_silent_on_its_pad_is_not_locked():
    b = Bench()
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.send(3.0, SetpointMode.SILENT)
    z = b.z
    b.send(0.5, SetpointMode.FLY, thrust=50000)
    assert b.z > z + 0.05


def test_emergency_stop_cuts_the_motors_at_once():
    b = Bench()
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.send(0.5, SetpointMode.FLY, thrust=40000)
    assert b.sim.motors_on[0]
    b.sim.radio.emergency_stop(0)
    b.send(0.05, SetpointMode.FLY, thrust=40000)
    assert not b.sim.motors_on[0]


def test_same_seed_same_flight_byte_for_byte():
    def fly(seed: int) -> bytes:
        b = Bench(n=3, seed=seed)
        b.send(0.05, SetpointMode.MOTORS_OFF)
        b.send(0.5, SetpointMode.FLY, thrust=38000, pitch=2.0)
        frame = b.sim.mocap.latest()
        return b.sim.positions_m.tobytes() + frame.positions_m.tobytes()

    assert fly(5) == fly(5)
    assert fly(5) != fly(6)


def test_battery_drains_with_flight_and_params_are_recorded():
    b = Bench()
    v0 = float(b.sim.radio.link_status().battery_v[0])
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.send(5.0, SetpointMode.FLY, thrust=32000)
    assert b.sim.radio.link_status().battery_v[0] < v0
    b.sim.radio.set_params(0, {"ring.effect": 7, "ring.solidRed": 255})
    assert b.sim.radio.params[0]["ring.solidRed"] == 255
    assert b.sim.radio.param_log[-1][1:] == (0, {"ring.effect": 7, "ring.solidRed": 255})


def test_lost_link_delivers_nothing():
    b = Bench()
    b.sim.radio.link_up[0] = False
    assert not b.sim.radio.link_status().link_ok[0]
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.send(0.5, SetpointMode.FLY, thrust=50000)
    assert not b.sim.airborne[0]


def test_collisions_and_geofence_exits_are_counted():
    b = Bench(n=2)
    b.send(0.05, SetpointMode.MOTORS_OFF)
    b.send(0.4, SetpointMode.FLY, thrust=42000)  # both take off from their pads
    p0 = b.sim.positions_m[0].copy()
    b.sim.physics.pos_m[1] = p0 + np.array([0.05, 0.0, 0.0])
    b.send(0.02, SetpointMode.FLY, thrust=42000)
    assert b.sim.collisions == 1
    assert b.sim.min_separation_m < 0.1
    assert b.sim.separation_violations > 0
    b.sim.physics.pos_m[0] = (5.0, 0.0, 1.0)
    b.send(0.02, SetpointMode.FLY, thrust=42000)
    assert b.sim.geofence_violations == 1


def test_scheduled_faults_start_and_end_on_time():
    b = Bench(n=2)
    b.sim.schedule_fault("occlusion", 1, start_ns=100_000_000, duration_ns=200_000_000)
    b.sim.schedule_fault("link_loss", 0, start_ns=150_000_000, duration_ns=100_000_000)
    b.sim.schedule_fault("battery_sag", 0, start_ns=50_000_000, magnitude=0.5)
    with pytest.raises(ValueError):
        b.sim.schedule_fault("meteor", 0, start_ns=0)
    b.send(0.12, SetpointMode.SILENT)
    assert b.sim.mocap.blocked[1] and b.sim.radio.link_up[0]
    assert b.sim.battery_v[0] < 3.7
    b.send(0.05, SetpointMode.SILENT)
    assert not b.sim.radio.link_up[0]
    b.send(0.2, SetpointMode.SILENT)
    assert not b.sim.mocap.blocked[1] and b.sim.radio.link_up[0]
    assert [k for _, k, _ in b.sim.faults_applied] == ["battery_sag", "occlusion", "link_loss"]


def _flying_physics(seed: int):
    import copy

    from swarmplay_rt.sim.physics import QuadrotorPhysics

    rng = np.random.default_rng(seed)
    ph = QuadrotorPhysics(load_arena(), 5, rng)
    ph.pos_m[:] = rng.uniform(-0.5, 0.5, (5, 3))
    ph.pos_m[:, 2] = rng.uniform(0.3, 1.0, 5)
    ph.vel_m_s[:] = rng.normal(0, 0.5, (5, 3))
    ph.att_rad[:] = rng.normal(0, 0.2, (5, 3))
    ph.thrust_frac[:] = rng.uniform(0.3, 0.6, 5)
    ph.in_contact[:] = False
    ph.sp_roll_deg[:] = rng.normal(0, 10, 5)
    ph.sp_pitch_deg[:] = rng.normal(0, 10, 5)
    ph.sp_yaw_rate_dps[:] = rng.normal(0, 30, 5)
    ph.sp_thrust[:] = rng.uniform(20000, 40000, 5)
    ph.sp_time_ns[:] = 0
    ph.thrust_locked[:] = False
    ph.update_floor()
    ph.latch_commands(0)
    return ph, copy.deepcopy(ph)


def test_a_tick_of_free_flight_integrated_at_once_equals_ten_single_steps():
    fast, ref = _flying_physics(3)
    for _ in range(10):
        ref.step(0.001)
    assert fast._free_flight(np.arange(5), 0.001, 10).all()  # the closed form, many drones at once
    for name in ("pos_m", "vel_m_s", "att_rad", "thrust_frac"):
        assert np.max(np.abs(getattr(fast, name) - getattr(ref, name))) < 1e-12, name


def test_one_drone_stepped_in_floats_equals_the_array_steps_also_on_the_ground():
    fast, ref = _flying_physics(4)
    for ph in (fast, ref):
        ph.pos_m[1, 2] = ph._floor_z[1] + 0.002  # touches down within the tick
        ph.vel_m_s[1, 2] = -0.5
        ph._cmd_thrust[1] = ph._cmd_thrust[3] = 0.0  # motors stopping
    for _ in range(30):
        ref.step(0.001)
    for _ in range(3):
        for i in range(5):
            fast._steps_of_one(i, 0.001, 10)
    for name in ("pos_m", "vel_m_s", "att_rad", "thrust_frac", "in_contact"):
        assert np.allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-12), name
    assert fast.in_contact[1]


def test_resting_drones_are_at_a_fixed_point_and_wake_on_a_command():
    b = Bench(n=2)
    b.send(0.5, SetpointMode.MOTORS_OFF)
    ph = b.sim.physics
    assert ph.resting.all() and ph.active.size == 0
    state = [a.copy() for a in (ph.pos_m, ph.vel_m_s, ph.att_rad, ph.thrust_frac)]
    ph.step(0.001)  # the full step leaves a resting drone bit for bit as it was
    for before, after in zip(state, (ph.pos_m, ph.vel_m_s, ph.att_rad, ph.thrust_frac), strict=True):
        assert np.array_equal(before, after)
    b.send(0.3, SetpointMode.FLY, thrust=50000)
    assert not ph.resting.any() and b.z > state[0][0, 2] + 0.02
    b.send(2.0, SetpointMode.MOTORS_OFF)  # falls back, motors stop, settles: resting again
    assert ph.resting.all() and ph.thrust_frac.max() == 0.0


def test_the_latch_in_floats_equals_the_array_latch(monkeypatch):
    import copy

    from swarmplay_rt.sim import physics

    b = Bench(n=5)
    ph = b.sim.physics
    ph.sp_roll_deg[:] = [0, 3, 0, 0, -2]
    ph.sp_thrust[:] = [0, 30000, 0, 0, 20000]
    ph.sp_time_ns[:] = [0, 0, -3_000_000_000, -600_000_000, 0]
    ph.thrust_locked[:] = [False, False, False, False, True]
    ph.estopped[3] = True
    ph.thrust_frac[1] = 0.3
    few, many = copy.deepcopy(ph), copy.deepcopy(ph)
    few.latch_commands(0)
    monkeypatch.setattr(physics, "SCALAR_MAX_DRONES", 0)
    many.latch_commands(0)
    for name in ("thrust_locked", "estopped", "_cmd_att", "_cmd_thrust", "_torque", "resting", "active"):
        assert np.array_equal(getattr(few, name), getattr(many, name)), name
    assert few.active.tolist() == [1, 4]
    # the thrust factors matter for the drones integrated in the period
    assert np.allclose(few._thrust_to_acc[few.active], many._thrust_to_acc[few.active], rtol=1e-12)


def test_safety_accounting_in_arrays_equals_the_float_version(monkeypatch):
    from swarmplay_rt.bench.flight import grid_arena
    from swarmplay_rt.sim import world

    def run() -> tuple:
        arena = grid_arena(12, spacing_m=0.3)
        b = Bench.__new__(Bench)
        b.arena = arena
        b.sim = SwarmSim(arena, 12, np.random.default_rng(3))
        b.clock = SimClock()
        b.clock.add_listener(b.sim.advance_to)
        b.sp = SetpointBatch.zeros(12)
        b.send(0.05, SetpointMode.MOTORS_OFF)
        b.sp.thrust[::2] = 42000  # every other drone takes off, beside resting neighbours
        b.sp.mode[:] = SetpointMode.MOTORS_OFF
        b.sp.mode[::2] = SetpointMode.FLY
        for _ in range(40):
            t = b.clock.now_ns() + P
            b.sim.radio.submit(b.clock.now_ns(), b.sp)
            b.clock.sleep_until(t)
        b.sim.physics.pos_m[2] = b.sim.physics.pos_m[0] + (0.05, 0.0, 0.0)  # a collision
        b.clock.sleep_until(b.clock.now_ns() + 3 * P)
        s = b.sim
        return s.collisions, s.separation_violations, round(s.min_separation_m, 12), s.geofence_violations

    floats = run()
    monkeypatch.setattr(world, "PAIRS_IN_FLOATS_MAX_DRONES", 0)
    arrays = run()
    assert floats == arrays
    assert floats[0] == 1 and floats[1] > 0


def test_skipping_the_latch_of_a_swarm_at_rest_changes_no_number():
    """The shortcut of `latch_commands` for a swarm that stays at rest, against the full latch every
    period: the same states bit for bit, through rest, a push at rest (which must wake the drone),
    flight and landing."""

    def run(shortcut: bool) -> list[np.ndarray]:
        b = Bench(n=3, seed=4)
        ph = b.sim.physics
        if not shortcut:
            ph._still_at_rest = lambda: False
        b.sim.schedule_fault("gust", 1, 700_000_000, magnitude=0.3)
        got = []
        for seconds, mode, thrust in (
            (0.5, SetpointMode.MOTORS_OFF, 0),
            (0.5, SetpointMode.MOTORS_OFF, 0),
            (0.4, SetpointMode.FLY, 48000),
            (2.5, SetpointMode.MOTORS_OFF, 0),
        ):
            b.send(seconds, mode, thrust=thrust)
            frame = b.sim.mocap.latest()
            got += [a.copy() for a in (ph.pos_m, ph.vel_m_s, ph.att_rad, ph.thrust_frac, ph.in_contact)]
            got += [ph.estopped.copy(), frame.positions_m.copy(), frame.quaternions_xyzw.copy()]
        return got

    fast, full = run(True), run(False)
    assert len(fast) == len(full)
    for a, b in zip(fast, full, strict=True):
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    assert not np.array_equal(fast[0], fast[8])  # the push moved the resting drone


def test_several_drones_stepped_together_equal_each_stepped_alone():
    """`_steps_of_few` (every array read and written once) against `_steps_of_one` per drone: the
    same numbers bit for bit, with a touchdown and stopping motors in the period."""
    fast, ref = _flying_physics(5)
    for ph in (fast, ref):
        ph.pos_m[1, 2] = ph._floor_z[1] + 0.002
        ph.vel_m_s[1, 2] = -0.5
        ph._cmd_thrust[1] = ph._cmd_thrust[3] = 0.0
        ph._cmd_att[2, 2] = 0.0  # one drone not turning (its yaw's sine and cosine taken once)
    for _ in range(3):
        fast._steps_of_few([0, 1, 2, 4], 0.001, 10)
        for i in (0, 1, 2, 4):
            ref._steps_of_one(i, 0.001, 10)
    for name in ("pos_m", "vel_m_s", "att_rad", "att_rate_rad_s", "thrust_frac", "in_contact"):
        assert np.array_equal(getattr(fast, name), getattr(ref, name)), name
    assert fast.in_contact[1] and not np.array_equal(fast.pos_m[3], fast.pos_m[0])


def test_a_drone_not_turning_keeps_its_yaw_bit_for_bit():
    fast, _ = _flying_physics(6)
    for yaw_rate in (0.0, -0.0):
        fast._cmd_att[0, 2] = yaw_rate
        before = fast.att_rad[0, 2]
        fast._steps_of_one(0, 0.001, 10)
        assert fast.att_rad[0, 2] == before + yaw_rate * 0.001


def test_settled_batteries_skipped_give_the_same_voltages():
    """The battery period skips a drone whose motors are stopped and whose last period changed
    nothing; against computing every drone every period: the same voltages bit for bit, through
    rest, one drone's flight beside resting ones, a battery sag at rest and landing."""

    def run(skip: bool) -> tuple[list[np.ndarray], int]:
        b = Bench(n=3, seed=5)
        original = b.sim._battery_period
        skipped = [0]

        def period(period_s: float) -> None:
            if not skip:
                b.sim._battery_settled[:] = [False] * b.sim.n
            skipped[0] += sum(b.sim._battery_settled)
            original(period_s)

        b.sim._battery_period = period
        b.sim.schedule_fault("battery_sag", 2, 900_000_000, magnitude=0.2)
        got = []
        for seconds, thrust in ((0.6, 0), (0.8, 48000), (2.5, 0)):
            b.sp.mode[:] = SetpointMode.MOTORS_OFF
            b.sp.mode[0] = SetpointMode.FLY if thrust else SetpointMode.MOTORS_OFF
            b.sp.thrust[0] = thrust  # drone 0 flies, the others rest
            for _ in range(round(seconds * 1e9 / P)):
                t = b.clock.now_ns() + P
                b.sim.radio.submit(b.clock.now_ns(), b.sp)
                b.clock.sleep_until(t)
            ph = b.sim.physics
            got += [a.copy() for a in (b.sim.battery_v, ph.supply_v, ph.vbat_filtered, ph.pos_m)]
        return got, skipped[0]

    (fast, skipped), (full, _) = run(True), run(False)
    for a, b in zip(fast, full, strict=True):
        assert np.array_equal(a, b)
    assert skipped > 0


def test_the_floor_held_inside_its_circle_is_the_arenas_own_answer():
    """FloorLookup asks the arena again only on leaving the circle where the answer cannot change:
    along random walks over pads, board edges and floor, its heights equal the arena's at every
    point, bit for bit, and most moves need no lookup."""
    from swarmplay_rt.sim.floor import FloorLookup

    arena = load_arena()
    rng = np.random.default_rng(11)
    lookup = FloorLookup(arena, 1)
    floor = np.zeros(1)
    asked = [0]
    surface = arena.surface_z_at

    def counting(x: float, y: float) -> float:
        asked[0] += 1
        return surface(x, y)

    lookup.arena = type(
        "Counted", (), {"surface_z_at": staticmethod(counting), "rest_offset_m": arena.rest_offset_m}
    )()
    starts = np.vstack([arena.pads_m[:, :2], arena.cells_m[:, :2], rng.uniform(-1.5, 1.5, (20, 2))])
    moves = 0
    for start in starts:
        x, y = (float(v) for v in start)
        lookup.forget(0)
        for _ in range(200):
            x += float(rng.normal(0.0, 0.01))
            y += float(rng.normal(0.0, 0.01))
            lookup.refresh(0, x, y, floor)
            moves += 1
            assert floor[0] == surface(x, y) + arena.rest_offset_m, (x, y)
    assert asked[0] < moves / 2
