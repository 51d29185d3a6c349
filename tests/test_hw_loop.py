"""The tick loop drives the real adapters: FlightStack -> CflibRadio (real cflib, fake firmware
behind a registered link driver) with poses from MotionCaptureMocap (the motioncapture package's
mock system, bodies on their pads), on the wall clock. Nothing here asserts timing."""

from __future__ import annotations

import struct

import numpy as np
from test_hw_drones import CALIB as DRONES_FILE
from test_hw_drones import shipped
from test_hw_radio import SETPOINT_HEADER, fake_driver, make_radio, wait_for  # noqa: F401 (fixture)

from swarmplay_rt.adapters.hardware import build_mocap
from swarmplay_rt.adapters.mocap_motioncapture import MotionCaptureMocap
from swarmplay_rt.arena import load_arena
from swarmplay_rt.drones import parse_drones
from swarmplay_rt.flight import FlightStack
from swarmplay_rt.ports import SetpointBatch
from swarmplay_rt.rt.clock import WallClock
from swarmplay_rt.rt.loop import TickLoop


def mock_mocap(n: int, clock) -> MotionCaptureMocap:
    data = shipped()
    data["mocap"] = {"type": "mock", "expected_rate_hz": 100}
    data["drone"] = data["drone"][:n]
    return build_mocap(parse_drones(data), load_arena(DRONES_FILE.parent / "arena.toml"), clock)


def test_the_loop_streams_a_take_off_through_cflib(fake_driver) -> None:  # noqa: F811
    n = 3
    radio, firmwares, _ = make_radio(n)
    clock = WallClock()
    radio.clock = clock  # link answers on the loop's clock
    mocap = mock_mocap(n, clock)
    flight = FlightStack(load_arena(DRONES_FILE.parent / "arena.toml"), n)
    setpoints = SetpointBatch.zeros(n)
    context: dict = {}
    faults: list = []

    def inputs(tick) -> None:
        context["frame"] = mocap.latest()
        context["link"] = radio.link_status()

    stages = [
        ("inputs", inputs),
        ("flight", lambda tick: flight.step(tick.start_ns, context["frame"], context["link"], setpoints)),
        ("radio", lambda tick: radio.submit(tick.start_ns, setpoints)),
    ]
    loop = TickLoop(clock, stages, on_fault=lambda stage, exc: faults.append((stage, exc)))
    try:
        wait_for(lambda: all(radio.is_ready(i) for i in range(n)), "three connections")
        wait_for(lambda: mocap.latest() is not None, "a mocap frame")
        loop.run(max_ticks=50)
        assert all(flight.phase(i).value == "on_pad" for i in range(n))
        assert flight.fly_to_cell(1, 5)
        thrusts: list[int] = []

        def flying_thrusts() -> bool:
            loop.run(max_ticks=10)
            thrusts[:] = [struct.unpack("<fffH", p)[3] for p in firmwares[1].packets(SETPOINT_HEADER)]
            return any(t > 0 for t in thrusts)

        wait_for(flying_thrusts, "drone 2's take-off thrust on its link")
        first_thrust = next(k for k, t in enumerate(thrusts) if t > 0)
        assert first_thrust > 0 and thrusts[first_thrust - 1] == 0  # the thrust lock was released first
        assert not any(
            struct.unpack("<fffH", p)[3] > 0
            for fw in (firmwares[0], firmwares[2])
            for p in fw.packets(SETPOINT_HEADER)
        )  # the others stay on their pads
        assert faults == [] and loop.stats.stage_faults == 0
        assert np.all(radio.link_status().link_ok)
    finally:
        for fw in firmwares:
            fw.gate.set()
        mocap.close()
        radio.close()
