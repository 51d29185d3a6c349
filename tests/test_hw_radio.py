"""The cflib radio adapter, tested at cflib's boundary with the real cflib in the loop.

A fake Crazyflie firmware (`swarmplay_rt.adapters.crtp_loopback`) sits behind a CRTP link driver
registered for "fake://" URIs, so the adapter runs exactly its production path:
`Crazyflie.open_link(uri)` -> `cflib.crtp.get_link_driver` -> the driver's
connect/send_packet/receive_packet, and cflib's own threads (incoming packet handler, parameter
updater, ping) do the real connection setup (protocol version, log and parameter tables,
memories, parameter values). Packets are checked as cflib encodes them, byte for byte.
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable, Iterator

import cflib.crtp
import numpy as np
import pytest
from cflib.crazyflie import Crazyflie

from swarmplay_rt.adapters.cflib_radio import CflibRadio
from swarmplay_rt.adapters.crtp_loopback import (
    FIRMWARES,
    LOG_FLOAT,
    PORT_COMMANDER,
    PORT_GENERIC,
    PORT_LOCALIZATION,
    PORT_PARAM,
    PORT_SUPERVISOR,
    FakeFirmware,
    FakeLink,
)
from swarmplay_rt.ports import SetpointBatch, SetpointMode
from swarmplay_rt.rt.clock import SimClock

WAIT_S = 10.0  # liveness bound for conditions that happen on cflib's threads (never a timing claim)


def wait_for(condition: Callable[[], object], what: str, timeout_s: float = WAIT_S) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.002)


@pytest.fixture
def fake_driver() -> Iterator[None]:
    cflib.crtp.CLASSES.insert(0, FakeLink)
    try:
        yield
    finally:
        cflib.crtp.CLASSES.remove(FakeLink)
        FIRMWARES.clear()


def make_radio(
    n: int = 1, protocol_version: int = 12, **kwargs
) -> tuple[CflibRadio, list[FakeFirmware], SimClock]:
    clock = SimClock(start_ns=1_000_000_000)
    firmwares = []
    for i in range(n):
        fw = FakeFirmware(protocol_version=protocol_version)
        FIRMWARES[f"fake://cf{i + 1}"] = fw
        firmwares.append(fw)
    kwargs.setdefault("reconnect_interval_s", 0.05)
    kwargs.setdefault("submit_timeout_s", 3600.0)  # tests submit once and watch the stream
    radio = CflibRadio([f"fake://cf{i + 1}" for i in range(n)], clock, **kwargs)
    return radio, firmwares, clock


@pytest.fixture
def radio_one(fake_driver) -> Iterator[tuple[CflibRadio, FakeFirmware, SimClock]]:
    radio, (fw,), clock = make_radio(1)
    try:
        wait_for(lambda: radio.is_ready(0), "the connection setup")
        yield radio, fw, clock
    finally:
        fw.gate.set()
        radio.close()


def batch(mode: SetpointMode, *, roll=0.0, pitch=0.0, yaw=0.0, thrust=0, n: int = 1) -> SetpointBatch:
    b = SetpointBatch.zeros(n)
    b.mode[:] = int(mode)
    b.roll_deg[:] = roll
    b.pitch_deg[:] = pitch
    b.yaw_rate_dps[:] = yaw
    b.thrust[:] = thrust
    return b


SETPOINT_HEADER = 0x3C  # port 3 (commander), channel 0, with the two legacy bits set
NOTIFY_STOP_HEADER = (PORT_GENERIC << 4) | 0x0C | 1
SUPERVISOR_COMMAND_HEADER = (PORT_SUPERVISOR << 4) | 0x0C | 1
LOCALIZATION_GENERIC_HEADER = (PORT_LOCALIZATION << 4) | 0x0C | 1
PARAM_WRITE_HEADER = (PORT_PARAM << 4) | 0x0C | 2


def setpoint_bytes(roll: float, pitch: float, yaw: float, thrust: int) -> bytes:
    # cflib negates pitch on the wire, so a pitch of 0 goes out as -0.0 (sign bit set).
    return struct.pack("<fffH", float(roll), -float(pitch), float(yaw), thrust)


# ---------------------------------------------------------------------------------------------


def test_crazyflie_with_a_link_object_encodes_setpoints_as_documented() -> None:
    """Crazyflie(link=...) takes any link object; cflib's own encodings, byte for byte."""
    fw = FakeFirmware()
    cf = Crazyflie(link=FakeLink(fw))
    try:
        cf.commander.send_setpoint(1.5, 2.5, -30.0, 40000)
        cf.commander.send_notify_setpoint_stop()
        with pytest.warns(UserWarning, match="protocol version 12"):
            cf.supervisor.send_emergency_stop()  # not connected: protocol unknown, legacy packet
    finally:
        cf.close_link()
    sent = fw.sent
    assert sent[0] == (0x3C, struct.pack("<fffH", 1.5, -2.5, -30.0, 40000))
    assert sent[1] == (NOTIFY_STOP_HEADER, struct.pack("<BI", 0, 0))
    assert sent[2] == (LOCALIZATION_GENERIC_HEADER, b"\x03")
    # close_link's last setpoint: cflib passes integer zeros, so its pitch is +0.0.
    assert sent[3] == (0x3C, struct.pack("<fffH", 0.0, 0.0, 0.0, 0))


def test_connects_through_cflib_and_streams_fly_setpoints(radio_one) -> None:
    radio, fw, _ = radio_one
    assert radio.stats()[0].state == "ready"
    radio.submit(0, batch(SetpointMode.FLY, roll=2.0, pitch=3.0, yaw=10.0, thrust=30000))
    fly = setpoint_bytes(2.0, 3.0, 10.0, 30000)
    wait_for(lambda: fly in fw.packets(SETPOINT_HEADER), "a FLY setpoint on the link")
    setpoints = fw.packets(SETPOINT_HEADER)
    # The firmware ignores thrust until it has seen a zero-thrust setpoint: one goes first.
    assert setpoints[: setpoints.index(fly)] == [setpoint_bytes(0, 0, 0, 0)]
    wait_for(lambda: fw.packets(SETPOINT_HEADER).count(fly) >= 3, "a stream of FLY setpoints")


def test_motors_off_streams_zero_thrust_and_silent_hands_back_once(radio_one) -> None:
    radio, fw, _ = radio_one
    zero = setpoint_bytes(0, 0, 0, 0)
    radio.submit(0, batch(SetpointMode.MOTORS_OFF))
    wait_for(lambda: fw.packets(SETPOINT_HEADER).count(zero) >= 3, "zero-thrust setpoints")
    radio.submit(0, batch(SetpointMode.FLY, thrust=20000))
    wait_for(lambda: setpoint_bytes(0, 0, 0, 20000) in fw.packets(SETPOINT_HEADER), "FLY")
    radio.submit(0, batch(SetpointMode.SILENT))
    wait_for(lambda: fw.packets(NOTIFY_STOP_HEADER), "the notify-setpoint-stop")
    assert fw.packets(NOTIFY_STOP_HEADER) == [struct.pack("<BI", 0, 0)]
    n_setpoints = len(fw.packets(SETPOINT_HEADER))
    cycles = radio.stats()[0].cycles
    wait_for(lambda: radio.stats()[0].cycles >= cycles + 5, "five more sender periods")
    assert len(fw.packets(SETPOINT_HEADER)) == n_setpoints  # SILENT sends nothing
    assert len(fw.packets(NOTIFY_STOP_HEADER)) == 1  # and hands back only once


def test_submit_returns_while_the_link_is_blocked_in_a_send(radio_one) -> None:
    radio, fw, _ = radio_one
    fw.gate.clear()
    fw.block_port = PORT_COMMANDER
    radio.submit(0, batch(SetpointMode.FLY, roll=1.0, thrust=11111))
    assert fw.blocked_in_send.wait(WAIT_S), "the sender thread never reached the link"
    # The sender thread is now stuck inside send_packet; the tick thread's calls still return.
    radio.submit(0, batch(SetpointMode.FLY, roll=2.0, thrust=22222))
    radio.submit(0, batch(SetpointMode.FLY, roll=3.0, thrust=33333))
    status = radio.link_status()
    radio.set_params(0, {"ring.effect": 7})
    assert fw.blocked_in_send.is_set() and not fw.gate.is_set(), "the link was released early"
    assert status.link_ok.shape == (1,)
    fw.gate.set()
    latest = setpoint_bytes(3.0, 0.0, 0.0, 33333)
    wait_for(lambda: latest in fw.packets(SETPOINT_HEADER), "the latest setpoint")
    assert setpoint_bytes(2.0, 0.0, 0.0, 22222) not in fw.packets(SETPOINT_HEADER)  # latest value won


def test_link_loss_is_reported_within_the_link_timeout(radio_one) -> None:
    radio, fw, clock = radio_one
    t0 = clock.now_ns() + 5_000_000_000
    clock.sleep_until(t0)  # every answer from now on is stamped t0
    wait_for(lambda: fw.started_blocks, "the battery log block")
    fw.emit_log()
    wait_for(lambda: radio.link_status().battery_v[0] == np.float32(4.05), "the battery log")
    fw.go_silent()
    wait_for(lambda: fw.idle_receives >= 2, "cflib's incoming thread to find the link quiet")
    assert radio.link_status().link_ok[0]
    clock.sleep_until(t0 + 90_000_000)
    assert radio.link_status().link_ok[0]
    clock.sleep_until(t0 + 100_000_001)
    status = radio.link_status()
    assert not status.link_ok[0]
    assert status.link_quality[0] == 0.0


def test_link_error_is_a_fault_at_once_and_the_adapter_reconnects(radio_one) -> None:
    radio, fw, _ = radio_one
    wait_for(lambda: fw.started_blocks, "the battery log block")
    fw.emit_log()
    wait_for(lambda: radio.link_status().battery_v[0] > 0, "a battery reading")
    fw.fail_link()
    assert not radio.link_status().link_ok[0]
    assert np.isnan(radio.link_status().battery_v[0])  # not known again until the new link says
    assert radio.stats()[0].connection_losses == 1
    wait_for(lambda: radio.stats()[0].connects == 2 and radio.is_ready(0), "the reconnection")
    fw.report_link_quality(100.0)
    assert radio.link_status().link_ok[0]
    messages = radio.drain_messages()
    assert any("link lost" in m for m in messages)


def test_battery_and_link_quality_come_from_log_and_link_statistics(radio_one) -> None:
    radio, fw, _ = radio_one
    assert np.isnan(radio.link_status().battery_v[0])  # nothing logged yet
    fw.log_vars[0] = ("pm", "vbat", LOG_FLOAT, 3.71)
    wait_for(lambda: fw.started_blocks, "the battery log block")
    fw.emit_log()
    wait_for(lambda: radio.link_status().battery_v[0] == np.float32(3.71), "pm.vbat")
    fw.report_link_quality(87.0)
    assert radio.link_status().link_quality[0] == pytest.approx(0.87)


def test_led_ring_and_buzzer_parameters_are_written_asynchronously(radio_one) -> None:
    radio, fw, _ = radio_one
    radio.set_params(0, {"ring.effect": 7, "ring.solidRed": 255, "sound.freq": 3000, "nope.missing": 1})
    wait_for(lambda: fw.param_value("sound", "freq") == 3000, "the buzzer frequency")
    assert fw.param_value("ring", "effect") == 7
    assert fw.param_value("ring", "solidRed") == 255
    writes = fw.packets(PARAM_WRITE_HEADER)
    assert struct.pack("<H", 0) + struct.pack("<B", 7) in writes  # ring.effect is TOC id 0, uint8
    assert struct.pack("<H", 5) + struct.pack("<H", 3000) in writes  # sound.freq is TOC id 5, uint16
    wait_for(lambda: any("nope.missing" in m for m in radio._messages), "the unknown-parameter message")
    radio.set_params(0, {"nope.missing": 2, "ring.effect": 3})
    wait_for(lambda: fw.param_value("ring", "effect") == 3, "the second ring effect")
    assert sum("nope.missing" in m for m in radio.drain_messages()) == 1  # told once, then ignored


def test_emergency_stop_goes_through_the_supervisor_and_latches(radio_one) -> None:
    radio, fw, _ = radio_one
    radio.submit(0, batch(SetpointMode.FLY, thrust=30000))
    wait_for(lambda: setpoint_bytes(0, 0, 0, 30000) in fw.packets(SETPOINT_HEADER), "FLY")
    radio.emergency_stop(0)
    wait_for(lambda: fw.packets(SUPERVISOR_COMMAND_HEADER), "the emergency stop")
    assert set(fw.packets(SUPERVISOR_COMMAND_HEADER)) == {b"\x03"}  # CMD_EMERGENCY_STOP
    wait_for(lambda: radio.stats()[0].estops_sent >= 3, "the repeated emergency stops")
    n_setpoints = len(fw.packets(SETPOINT_HEADER))
    radio.submit(0, batch(SetpointMode.FLY, thrust=30000))
    cycles = radio.stats()[0].cycles
    wait_for(lambda: radio.stats()[0].cycles >= cycles + 5, "five more sender periods")
    assert len(fw.packets(SETPOINT_HEADER)) == n_setpoints  # latched: no more setpoints


def test_emergency_stop_on_old_firmware_uses_the_localization_packet(fake_driver) -> None:
    radio, (fw,), _ = make_radio(1, protocol_version=7)
    try:
        wait_for(lambda: radio.is_ready(0), "the connection setup")
        with pytest.warns(UserWarning, match="protocol version 12"):
            radio.emergency_stop(0)
            wait_for(lambda: fw.packets(LOCALIZATION_GENERIC_HEADER), "the legacy emergency stop")
        assert fw.packets(LOCALIZATION_GENERIC_HEADER)[0] == b"\x03"
        assert not fw.packets(SUPERVISOR_COMMAND_HEADER)
    finally:
        radio.close()


def test_each_drone_streams_its_own_setpoint(fake_driver) -> None:
    radio, fws, _ = make_radio(3)
    try:
        wait_for(lambda: all(radio.is_ready(i) for i in range(3)), "three connections")
        b = batch(SetpointMode.FLY, n=3)
        b.thrust[:] = [10000, 20000, 30000]
        b.roll_deg[:] = [np.nan, 1.0, 2.0]  # a non-finite attitude is flown level
        radio.submit(0, b)
        expected = [
            setpoint_bytes(0, 0, 0, 10000),
            setpoint_bytes(1, 0, 0, 20000),
            setpoint_bytes(2, 0, 0, 30000),
        ]
        for fw, packet in zip(fws, expected, strict=True):
            wait_for(
                lambda fw=fw, packet=packet: packet in fw.packets(SETPOINT_HEADER), "per-drone setpoints"
            )
        assert all(expected[0] != p for fw in fws[1:] for p in fw.packets(SETPOINT_HEADER))
        assert radio.stats()[0].non_finite_setpoints == 1
    finally:
        radio.close()


def test_unreachable_drone_is_reported_not_raised(fake_driver) -> None:
    clock = SimClock()
    radio = CflibRadio(["fake://nobody"], clock, reconnect_interval_s=0.05)
    try:
        wait_for(lambda: radio.stats()[0].connect_failures >= 3, "three failed connections")
        assert not radio.link_status().link_ok[0]
        assert sum("cannot connect" in m for m in radio.drain_messages()) == 1  # the same reason, told once
    finally:
        radio.close()


def test_a_connection_that_never_completes_is_closed_and_retried(fake_driver) -> None:
    clock = SimClock()
    fw = FakeFirmware()
    fw.answer_tables = False
    FIRMWARES["fake://slow"] = fw
    radio = CflibRadio(["fake://slow"], clock, connect_timeout_s=0.2, reconnect_interval_s=0.05)
    try:
        wait_for(lambda: radio.stats()[0].connect_failures >= 1, "the connection timeout")
        assert not radio.is_ready(0)
        assert "no complete answer within 0.2 s" in radio.stats()[0].last_error
        fw.answer_tables = True
        wait_for(lambda: radio.is_ready(0), "the connection on a later attempt")
    finally:
        radio.close()


def test_fly_streaming_stops_when_the_loop_stops_submitting(fake_driver) -> None:
    radio, (fw,), _ = make_radio(1, submit_timeout_s=0.05)
    try:
        wait_for(lambda: radio.is_ready(0), "the connection setup")
        radio.submit(0, batch(SetpointMode.FLY, thrust=25000))
        wait_for(lambda: radio.stats()[0].stale_stops == 1, "the stale-setpoint stop")
        n_setpoints = len(fw.packets(SETPOINT_HEADER))
        cycles = radio.stats()[0].cycles
        wait_for(lambda: radio.stats()[0].cycles >= cycles + 5, "five more sender periods")
        assert len(fw.packets(SETPOINT_HEADER)) == n_setpoints  # nothing repeated blind
        assert any("no setpoints from the loop" in m for m in radio.drain_messages())
        radio.submit(0, batch(SetpointMode.FLY, thrust=26000))  # the loop is back
        wait_for(lambda: setpoint_bytes(0, 0, 0, 26000) in fw.packets(SETPOINT_HEADER), "streaming again")
    finally:
        radio.close()


def test_close_returns_while_a_link_is_stuck_in_a_send(fake_driver) -> None:
    radio, (fw,), _ = make_radio(1, close_timeout_s=0.05)
    try:
        wait_for(lambda: radio.is_ready(0), "the connection setup")
        fw.gate.clear()
        fw.block_port = PORT_COMMANDER
        radio.submit(0, batch(SetpointMode.MOTORS_OFF))
        assert fw.blocked_in_send.wait(WAIT_S)
        radio.close()  # returns although the drone's thread is stuck in send_packet
        assert fw.blocked_in_send.is_set()
        assert any("did not close" in m for m in radio.drain_messages())
    finally:
        fw.gate.set()
    # Once the link frees, nothing of cflib's is left running (its ping thread is not a daemon).
    wait_for(lambda: not any(t.name == "ping_thread" and t.is_alive() for t in threading.enumerate()), "ping")
