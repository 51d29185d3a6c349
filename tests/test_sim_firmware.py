"""Conformance of the simulated radio and firmware with cflib and crazyflie-firmware.

The bytes are compared with what the real cflib `Commander` hands to a link (`Crazyflie(link=...)`
with a recording link), and the decode mirrors crazyflie-firmware (tag 2026.08):
- src/modules/src/crtp_commander_rpyt.c:38-39 (MIN_THRUST, MAX_THRUST), 44-50 (packet layout),
  125-139 (thrust lock and thrust), 192-194 and 202-204 (roll, pitch unchanged in angle mode),
  211-218 (yaw rate negated in rate mode);
- src/modules/src/controller/position_controller_pid.c:251-252 (attitude.pitch < 0 accelerates +x,
  attitude.roll < 0 accelerates +y);
- src/modules/src/supervisor.c:58-59, 481-487, 625-634 and supervisor_state_machine.c:195-234,
  286-324 (level after 500 ms, locked after 2000 ms in flight).
"""

from __future__ import annotations

import struct
import threading

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie

from swarmplay_rt.arena import load_arena
from swarmplay_rt.flight.control import SwarmPositionController
from swarmplay_rt.ports import SetpointBatch, SetpointMode
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.sim import SwarmSim
from swarmplay_rt.sim.firmware import (
    MAX_THRUST,
    MIN_THRUST,
    RPYT_HEADER,
    WDT_SHUTDOWN_NS,
    WDT_STABILIZE_NS,
    cflib_setpoint_payload,
    decode_rpyt,
    setpoint_thrust,
)


class RecordingLink:
    """The link interface cflib's Crazyflie uses (send_packet, receive_packet, close,
    needs_resending); it keeps every packet as cflib encoded it."""

    needs_resending = False

    def __init__(self) -> None:
        self.sent: list[tuple[int, bytes]] = []
        self._closed = threading.Event()

    def send_packet(self, pk) -> None:
        self.sent.append((pk.header, bytes(pk.data)))

    def receive_packet(self, wait: float = 0):
        self._closed.wait(min(wait, 0.05) if wait else 0)

    def close(self) -> None:
        self._closed.set()


@pytest.fixture
def cflib_commander():
    link = RecordingLink()
    cf = Crazyflie(link=link)
    yield cf.commander, link
    link.close()
    cf.incoming.stop()


SETPOINTS = [
    (0.0, 0.0, 0.0, 0),
    (0.0, 8.0, 0.0, 40000),
    (-3.25, -12.5, 45.0, 65535),
    (20.0, -20.0, -90.0, 1),
    (1e-9, -0.0, 359.9, 36000),
]


@pytest.mark.parametrize("roll, pitch, yaw_rate, thrust", SETPOINTS)
def test_the_simulated_radio_sends_exactly_the_bytes_of_cflibs_commander(
    cflib_commander, roll, pitch, yaw_rate, thrust
):
    commander, link = cflib_commander
    commander.send_setpoint(roll, pitch, yaw_rate, thrust)
    assert link.sent == [(RPYT_HEADER, cflib_setpoint_payload(roll, pitch, yaw_rate, thrust))]
    assert RPYT_HEADER == 0x3C


def test_random_setpoints_encode_as_cflib_does(cflib_commander):
    commander, link = cflib_commander
    rng = np.random.default_rng(0)
    for _ in range(200):
        r, p, y = (float(v) for v in rng.normal(0.0, 30.0, 3))
        t = int(rng.integers(0, 65536))
        commander.send_setpoint(r, p, y, t)
        assert link.sent[-1] == (RPYT_HEADER, cflib_setpoint_payload(r, p, y, t))


def test_thrust_outside_uint16_is_refused_as_by_cflib(cflib_commander):
    commander, _ = cflib_commander
    for bad in (-1, 65536):
        with pytest.raises(ValueError):
            commander.send_setpoint(0.0, 0.0, 0.0, bad)
        with pytest.raises(ValueError):
            cflib_setpoint_payload(0.0, 0.0, 0.0, bad)


def test_the_firmware_decode_keeps_roll_and_pitch_and_negates_the_yaw_rate(cflib_commander):
    """crtp_commander_rpyt.c:192-194, 202-204 (attitude = packet), 215 (rate = -packet yaw)."""
    commander, link = cflib_commander
    commander.send_setpoint(5.0, 8.0, 30.0, 40000)
    _, payload = link.sent[-1]
    assert struct.unpack("<fffH", payload) == (5.0, -8.0, 30.0, 40000)  # cflib negates pitch
    assert decode_rpyt(payload) == (5.0, -8.0, -30.0, 40000)


def test_thrust_rules_of_the_rpyt_decode():
    """crtp_commander_rpyt.c:38-39 and 135-139."""
    assert (MIN_THRUST, MAX_THRUST) == (1000, 60000)
    assert setpoint_thrust(50000, thrust_locked=True) == 0
    assert setpoint_thrust(999, thrust_locked=False) == 0
    assert setpoint_thrust(1000, thrust_locked=False) == 1000
    assert setpoint_thrust(65535, thrust_locked=False) == 60000


def test_watchdog_times_of_the_supervisor():
    """supervisor.c:58-59: M2T(500) and M2T(2000)."""
    assert WDT_STABILIZE_NS == 500_000_000
    assert WDT_SHUTDOWN_NS == 2_000_000_000


def test_the_controller_asking_for_plus_x_and_plus_y_sends_what_moves_a_crazyflie_there():
    """position_controller_pid.c:251-252: +x needs attitude.pitch < 0, +y needs attitude.roll < 0.
    The controller's cflib setpoint, through cflib's bytes and the firmware's decode, must match."""
    ctrl = SwarmPositionController(1)
    out = SetpointBatch.zeros(1)
    z = np.zeros((1, 3))
    ref = np.array([[0.2, 0.3, 0.5]])
    ctrl.compute(
        dt_s=0.01,
        ref_p=ref,
        ref_v=z,
        ref_a=z,
        ref_j=z,
        est_p=np.array([[0.0, 0.0, 0.5]]),
        est_v=z,
        yaw_rad=np.array([0.3]),  # turned counter-clockwise: the yaw-rate command turns it back
        integrate=np.zeros(1, dtype=bool),
        roll_deg=out.roll_deg,
        pitch_deg=out.pitch_deg,
        yaw_rate_dps=out.yaw_rate_dps,
        thrust=out.thrust,
    )
    payload = cflib_setpoint_payload(
        float(out.roll_deg[0]), float(out.pitch_deg[0]), float(out.yaw_rate_dps[0]), int(out.thrust[0])
    )
    roll, pitch, yaw_rate, _ = decode_rpyt(payload)
    # At yaw 0.3 rad the body axes are turned; in the body frame the error is still +x and +y.
    assert pitch < 0.0 and roll < 0.0
    assert yaw_rate < 0.0  # clockwise, back towards yaw 0


def test_a_tick_of_cflib_setpoints_moves_the_simulated_drone_the_firmware_way():
    clock = SimClock()
    sim = SwarmSim(load_arena(), 1, np.random.default_rng(1))
    clock.add_listener(sim.advance_to)
    sp = SetpointBatch.zeros(1)

    def send(seconds: float, mode: SetpointMode, thrust: int, pitch: float = 0.0) -> None:
        sp.mode[:] = mode
        sp.thrust[:] = thrust
        sp.pitch_deg[:] = pitch
        for _ in range(round(seconds * 100)):
            sim.radio.submit(clock.now_ns(), sp)
            clock.sleep_until(clock.now_ns() + 10_000_000)

    send(0.05, SetpointMode.MOTORS_OFF, 0)
    send(0.5, SetpointMode.FLY, 42000)
    x0 = float(sim.positions_m[0, 0])
    send(0.3, SetpointMode.FLY, 38000, pitch=10.0)  # cflib: positive pitch
    assert sim.positions_m[0, 0] > x0 + 0.01  # nose down, towards +x


def test_a_link_lost_in_flight_levels_the_drone_at_500_ms_and_drops_it_at_2_s():
    # supervisor.c:482-487 (setpoint age past 500 ms: warning, past 2000 ms: timeout), 625-634
    # (warning: roll = pitch = 0, yaw rate 0, "Keep Z as it is": the last thrust), 639 (otherwise the
    # null setpoint: motors stop); supervisor_state_machine.c:195-207 and 286-295 (timeout in
    # flight: exception free fall), 316-333 (then locked; nothing leaves it but a reboot).
    from swarmplay_rt.flight import DronePhase
    from swarmplay_rt.sim.runner import FlightRun

    run = FlightRun(load_arena(), 1, seed=2)
    run.run_s(0.3)
    assert run.stack.fly_to_cell(0, 5)
    phys = run.sim.physics
    assert run.until(
        lambda: run.stack.phase(0) is DronePhase.TRANSIT and phys.pos_m[0, 2] > 0.3, timeout_s=10
    )
    run.sim.radio.link_up[0] = False
    run.run_s(0.45)
    assert phys.motors_on()[0]
    thrust_before = float(phys.sp_thrust[0])
    run.run_s(0.6)  # 1.05 s of silence: levelled on its last thrust
    assert abs(phys.att_rad[0, 0]) < np.radians(1.5) and abs(phys.att_rad[0, 1]) < np.radians(1.5)
    assert phys.motors_on()[0] and float(phys.sp_thrust[0]) == thrust_before
    run.run_s(1.0)  # 2.05 s: free fall, motors off
    assert phys.estopped[0] and not phys.motors_on()[0]
    assert run.until(lambda: phys.in_contact[0], timeout_s=3)
    run.sim.radio.link_up[0] = True  # the link back: zero-thrust and flying setpoints do not unlock it
    run.run_s(1.0)
    assert phys.estopped[0] and not phys.motors_on()[0]


def test_a_restarted_drone_answers_again_once_its_restart_is_over():
    # cflib's PowerSwitch.stm_power_cycle: no link while the STM32 reboots, then a fresh firmware.
    from swarmplay_rt.sim.firmware import RESTART_NS

    clock = SimClock()
    sim = SwarmSim(load_arena(), 2, np.random.default_rng(1))
    clock.add_listener(sim.advance_to)
    sp = SetpointBatch.zeros(2)

    def send(seconds: float) -> list[bool]:
        for _ in range(round(seconds * 100)):
            sim.radio.submit(clock.now_ns(), sp)
            clock.sleep_until(clock.now_ns() + 10_000_000)
        return sim.radio.link_status().link_ok.tolist()

    sp.mode[:] = SetpointMode.MOTORS_OFF
    assert send(0.1) == [True, True]
    sp.mode[0] = SetpointMode.RESTART
    assert send(0.1) == [False, True]  # rebooting
    sp.mode[0] = SetpointMode.MOTORS_OFF
    assert send(RESTART_NS / 1e9 - 0.3) == [False, True]
    assert send(0.3) == [True, True]  # booted: answering again
