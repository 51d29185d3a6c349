"""The motioncapture adapter: the real package's "mock" system, and a fake at the same interface."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from types import SimpleNamespace

import motioncapture
import numpy as np
import pytest

from swarmplay_rt.adapters.mocap_motioncapture import MotionCaptureMocap, mock_rigid_bodies
from swarmplay_rt.rt.clock import SimClock

WAIT_S = 10.0  # liveness bound for the adapter's thread (never a timing claim)


def wait_for(condition: Callable[[], object], what: str) -> None:
    end = time.monotonic() + WAIT_S
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.002)


def body(name: str, xyz, wxyz=(1.0, 0.0, 0.0, 0.0)) -> SimpleNamespace:
    w, x, y, z = wxyz
    return SimpleNamespace(
        name=name, position=np.array(xyz, dtype=np.float32), rotation=SimpleNamespace(w=w, x=x, y=y, z=z)
    )


class ScriptedMocap:
    """The motioncapture.MotionCapture interface; each waitForNextFrame() waits for the test's next frame."""

    def __init__(self) -> None:
        self._frames: list[dict] = []
        self._ready = threading.Semaphore(0)
        self.rigidBodies: dict = {}
        self.fail_next = False

    def push(self, *bodies: SimpleNamespace) -> None:
        self._frames.append({b.name: b for b in bodies})
        self._ready.release()

    def waitForNextFrame(self) -> None:  # noqa: N802 (the package's name)
        self._ready.acquire()
        if self.fail_next:
            self.fail_next = False
            raise RuntimeError("socket closed")
        self.rigidBodies = self._frames.pop(0)


def test_real_mock_system_frames_reach_the_loop() -> None:
    rigid = "cf1(0.1,0.2,0.3,0.70710678,0,0,0.70710678);cf2(1,2,nan,1,0,0,0);wand(0,0,1,1,0,0,0)"
    clock = SimClock(start_ns=7_000_000_000)
    mocap = MotionCaptureMocap(
        ["cf1", "cf2", "cf3"], clock, kind="mock", options={"rigid_bodies": rigid, "frequency": "500"}
    )
    try:
        wait_for(lambda: mocap.latest() is not None and mocap.latest().seq >= 3, "frames from the mock")
        frame = mocap.latest()
        assert frame.timestamp_ns == 7_000_000_000  # arrival time on the loop's clock
        assert frame.seen.tolist() == [True, False, False]
        np.testing.assert_allclose(frame.positions_m[0], [0.1, 0.2, 0.3], atol=1e-6)  # float32 in the package
        np.testing.assert_allclose(frame.quaternions_xyzw[0], [0, 0, 0.70710678, 0.70710678], atol=1e-6)
        assert np.isnan(frame.positions_m[1:]).all() and np.isnan(frame.quaternions_xyzw[1:]).all()
        stats = mocap.stats()
        assert stats.connected and stats.connect_attempts == 1
        assert stats.nan_poses[1] >= 3 and stats.nan_poses[2] == 0  # cf2 streams NaN
        assert stats.missing[2] >= 3 and stats.missing[1] == 0  # cf3 is absent
        assert stats.unknown_bodies == ("wand",)
        messages = mocap.drain_messages()
        assert sum("'wand'" in m for m in messages) == 1  # reported once
        assert any("'cf2' (drone 2) has a NaN" in m for m in messages)
        assert any("'cf3' (drone 3) is not seen" in m for m in messages)
    finally:
        mocap.close()


def test_mock_rigid_bodies_string_is_read_by_the_package() -> None:
    text = mock_rigid_bodies({"cf1": (0.5, -0.25, 0.05), "cf2": (-0.9, 0.3, 0.05)})
    system = motioncapture.connect("mock", {"rigid_bodies": text, "frequency": "1000"})
    system.waitForNextFrame()
    bodies = system.rigidBodies
    assert sorted(bodies) == ["cf1", "cf2"]
    np.testing.assert_allclose(bodies["cf1"].position, [0.5, -0.25, 0.05], atol=1e-6)


def test_frames_are_stamped_on_the_loop_clock_minus_latency_and_transitions_are_told() -> None:
    fake = ScriptedMocap()
    clock = SimClock(start_ns=1_000_000_000)
    mocap = MotionCaptureMocap(["cf1", "cf2"], clock, connect=lambda kind, cfg: fake, latency_ns=3_000_000)
    try:
        clock.sleep_until(2_000_000_000)
        fake.push(body("cf1", (0.0, 0.0, 0.1)), body("cf2", (1.0, 0.0, 0.1)))
        wait_for(lambda: mocap.latest() is not None, "frame 1")
        assert mocap.latest().timestamp_ns == 1_997_000_000
        assert mocap.latest().seen.all()
        clock.sleep_until(2_010_000_000)
        fake.push(body("cf1", (0.0, 0.0, 0.2)), body("cf2", (np.nan, 0.0, 0.1)))
        wait_for(lambda: mocap.latest().seq == 2, "frame 2")
        clock.sleep_until(2_020_000_000)
        fake.push(body("cf1", (0.0, 0.0, 0.3)), body("cf2", (1.0, 0.0, 0.1), wxyz=(0.0, 0.0, 0.0, 0.0)))
        wait_for(lambda: mocap.latest().seq == 3, "frame 3")
        clock.sleep_until(2_030_000_000)
        fake.push(body("cf1", (0.0, 0.0, 0.4)))
        wait_for(lambda: mocap.latest().seq == 4, "frame 4")
        clock.sleep_until(2_040_000_000)
        fake.push(body("cf1", (0.0, 0.0, 0.5)), body("cf2", (1.0, 0.0, 0.1)))
        wait_for(lambda: mocap.latest().seq == 5, "frame 5")
        frame = mocap.latest()
        assert frame.timestamp_ns == 2_037_000_000 and frame.seen.all()
        stats = mocap.stats()
        assert stats.nan_poses.tolist() == [0, 2]  # a NaN position, then a zero quaternion
        assert stats.missing.tolist() == [0, 1]
        assert stats.rate_hz == pytest.approx(100.0)
        assert stats.seen_fraction.tolist() == [1.0, 0.4]
        messages = mocap.drain_messages()
        assert [m for m in messages if "cf2" in m] == [
            "mocap: rigid body 'cf2' (drone 2) has a NaN or invalid pose; check its markers",
            "mocap: rigid body 'cf2' (drone 2) is not seen; is it in view and enabled in the mocap software?",
            "mocap: rigid body 'cf2' (drone 2) is seen again",
        ]
    finally:
        fake.push()
        mocap.close()


def test_a_host_that_never_answers_blocks_only_the_adapter_thread() -> None:
    release = threading.Event()
    entered = threading.Event()
    fake = ScriptedMocap()

    def hanging_connect(kind: str, config: dict) -> ScriptedMocap:
        assert kind == "vicon" and config["hostname"] == "10.0.0.99"
        entered.set()
        release.wait()
        return fake

    mocap = MotionCaptureMocap(
        ["cf1"], SimClock(), host="10.0.0.99", connect=hanging_connect, connect_timeout_s=0.02
    )
    try:
        assert entered.wait(WAIT_S)
        assert mocap.latest() is None and not mocap.connected  # the caller was never held up
        wait_for(lambda: any("does not answer" in m for m in mocap._messages), "the no-answer message")
        assert mocap.stats().connect_attempts == 1  # told, not retried in parallel
        release.set()
        fake.push(body("cf1", (0, 0, 0)))
        wait_for(lambda: mocap.latest() is not None, "the first frame after the late answer")
    finally:
        release.set()
        fake.push()
        mocap.close()


def test_connection_errors_and_lost_streams_are_retried() -> None:
    fake = ScriptedMocap()
    calls = []

    def flaky_connect(kind: str, config: dict) -> ScriptedMocap:
        calls.append(kind)
        if len(calls) <= 2:
            raise RuntimeError("Connection refused")
        return fake

    mocap = MotionCaptureMocap(
        ["cf1"], SimClock(), kind="qualisys", host="qtm", connect=flaky_connect, retry_interval_s=0.01
    )
    try:
        wait_for(lambda: mocap.connected, "the third attempt")
        assert mocap.stats().connect_attempts == 3
        assert "Connection refused" in mocap.stats().last_error
        fake.fail_next = True
        fake.push()
        wait_for(lambda: mocap.stats().connect_attempts == 4 and mocap.connected, "the reconnection")
        messages = mocap.drain_messages()
        assert sum("cannot connect to qualisys at qtm" in m for m in messages) == 2
        assert any("lost qualisys at qtm (RuntimeError: socket closed)" in m for m in messages)
    finally:
        fake.push()
        mocap.close()


def test_message_queue_is_bounded() -> None:
    fake = ScriptedMocap()
    mocap = MotionCaptureMocap(["cf1"], SimClock(), connect=lambda kind, cfg: fake)
    try:
        for k in range(100):
            fake.push(body(f"stray{k}", (0, 0, 0)), *(() if k % 2 else (body("cf1", (0, 0, 0)),)))
        wait_for(lambda: mocap.stats().frames == 100, "100 frames")
        assert len(mocap.drain_messages()) <= 64
        assert mocap.messages_dropped > 0
        assert len(mocap.stats().unknown_bodies) == 32
    finally:
        fake.push()
        mocap.close()
