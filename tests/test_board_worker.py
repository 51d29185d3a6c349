"""The board-read worker against the simulated clock: readings handed over in the same tick
whatever the reader's speed (simulation), a slow read never holding a tick (the real rig), one
slot and no queue, and a reader that raises or hangs turned into a state, not a crash.

Wall-clock waits here are anti-hang guards only; nothing asserts how long anything took."""

from __future__ import annotations

import random
import threading

import numpy as np
import pytest

from swarmplay_rt.adapters.board_worker import BoardReadWorker, ReadsState
from swarmplay_rt.adapters.camera_sim import SimCamera
from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.match.config import MatchCounters, MatchFault
from swarmplay_rt.match.frames import FRAME_TIMEOUT_INTERVALS, FramePoller, InlineBoardReads
from swarmplay_rt.ports import BoardReading, CellState
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.sim.human import HumanConfig
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.render import BoardScene

TICK_NS = 10_000_000
INTERVAL_NS = 250_000_000
GUARD_S = 30.0  # anti-hang bound of any wall-clock wait in these tests
CELLS = (1, -1, 0, 0, 0, -1, 0, 1, 0)


class SlowReader:
    """The real reader, made to take a seeded random wall time per frame (0-30 ms)."""

    def __init__(self, reader: BoardReader, seed: int) -> None:
        self._reader = reader
        self._pause = random.Random(seed)
        self.reads = 0

    def read(self, image: np.ndarray) -> BoardReading:
        threading.Event().wait(self._pause.uniform(0.0, 0.03))
        self.reads += 1
        return self._reader.read(image)


class GatedReader:
    """Reads only when let through (`gate.set()`); `entered` is set once a read has started."""

    def __init__(self, reader: BoardReader) -> None:
        self._reader = reader
        self.gate = threading.Event()
        self.entered = threading.Event()

    def read(self, image: np.ndarray) -> BoardReading:
        self.entered.set()
        assert self.gate.wait(GUARD_S), "the test never opened the gate"
        return self._reader.read(image)


class RaisingReader:
    def __init__(self, reader: BoardReader, fail_on: set[int]) -> None:
        self._reader = reader
        self._fail_on = fail_on
        self.calls = 0

    def read(self, image: np.ndarray) -> BoardReading:
        self.calls += 1
        if self.calls in self._fail_on:
            raise RuntimeError("lookup map corrupted")
        return self._reader.read(image)


def _scenes() -> list[BoardScene]:
    """A board that changes every few frames, a hand over it now and then."""
    out = []
    for k in range(12):
        cells = list(CELLS)
        cells[2] = -1 if k >= 6 else 0
        out.append(BoardScene(tuple(cells), hand_cell=5 if k % 4 == 3 else None))
    return out


Seen = list[tuple[int, tuple[CellState, ...], bool]]


def _poll_ticks(reads, ticks: int = 300) -> tuple[Seen, MatchCounters]:
    """Tick a frame poller on the simulated clock; the (tick, cells, hand) of each reading."""
    clock = SimClock()
    scenes = _scenes()
    shown = {"k": 0}
    camera = SimCamera(lambda: scenes[shown["k"] % len(scenes)], clock, np.random.default_rng(5))
    counters = MatchCounters()
    poller = FramePoller(camera, None, INTERVAL_NS, counters, reads=reads)  # type: ignore[arg-type]
    seen = []
    for tick in range(ticks):
        clock.sleep_until(tick * TICK_NS)
        reading = poller.poll(clock.now_ns())
        if reading is not None:
            seen.append((tick, reading.cells, reading.hand_over_board))
            shown["k"] += 1
    return seen, counters


def _camera_reader() -> BoardReader:
    return BoardReader(SimCamera(lambda: BoardScene(CELLS), SimClock(), np.random.default_rng(0)).calibration)


def _still_board_poller(reads) -> tuple[SimClock, SimCamera, MatchCounters, FramePoller]:
    """A frame poller over a camera that always shows the same board, on a fresh simulated clock."""
    clock = SimClock()
    camera = SimCamera(lambda: BoardScene(CELLS), clock, np.random.default_rng(1))
    counters = MatchCounters()
    poller = FramePoller(camera, None, INTERVAL_NS, counters, reads=reads)  # type: ignore[arg-type]
    return clock, camera, counters, poller


def test_simulation_hands_each_reading_over_in_the_tick_after_its_frame_whatever_the_reader_takes() -> None:
    runs = []
    for seed in (1, 2):
        worker = BoardReadWorker(SlowReader(_camera_reader(), seed), handover_after_ns=TICK_NS)
        try:
            runs.append(_poll_ticks(worker))
        finally:
            worker.close()
        assert worker.waits > 0  # the reader was slower than the ticks, and the tick waited for it
    inline = _poll_ticks(InlineBoardReads(_camera_reader()))
    (a, counters), (b, _) = runs
    assert a == b == inline[0]  # the same readings in the same ticks: on the worker or on the tick
    # a frame every 250 ms, requested on the tick it is due, read by the next one
    assert [tick for tick, _, _ in a] == [1 + 25 * k for k in range(len(a))]
    assert any(hand for _, _, hand in a) and any(cells[2] is CellState.HUMAN for _, cells, _ in a)
    assert counters.frames_read == len(a) and counters.read_failures == 0


def test_a_longer_simulated_handover_is_just_as_repeatable() -> None:
    ticks = []
    for seed in (3, 4):
        worker = BoardReadWorker(SlowReader(_camera_reader(), seed), handover_after_ns=5 * TICK_NS)
        try:
            seen, _ = _poll_ticks(worker)
        finally:
            worker.close()
        ticks.append([tick for tick, _, _ in seen])
    assert ticks[0] == ticks[1] == [5 + 25 * k for k in range(len(ticks[0]))]


def test_on_the_rig_a_slow_read_never_holds_a_tick_and_the_one_slot_refuses_a_second_frame() -> None:
    gated = GatedReader(_camera_reader())
    worker = BoardReadWorker(gated)  # the real rig: picked up when done, never waited for
    clock, camera, counters, poller = _still_board_poller(worker)
    try:
        assert poller.poll(0) is None and poller.reading  # requested, delivered, with the reader
        assert gated.entered.wait(GUARD_S)
        # The read is stuck behind the gate, and the ticks go on without a reading: had `take`
        # waited for the reader, this loop would never finish.
        for tick in range(1, 3 * 25):
            clock.sleep_until(tick * TICK_NS)
            assert poller.poll(clock.now_ns()) is None
        assert worker.state is ReadsState.READING
        other = camera.latest()
        assert other is not None and worker.submit(clock.now_ns(), other.image) is None  # one slot
        gated.gate.set()
        reading = None
        for tick in range(3 * 25, 3 * 25 + 10_000):
            clock.sleep_until(tick * TICK_NS)
            reading = poller.poll(clock.now_ns())
            if reading is not None:
                break
            threading.Event().wait(0.001)  # let the worker finish (wall time, bounded by the range)
        assert reading is not None and reading.cells[0] is CellState.DRONE
        assert worker.state is ReadsState.IDLE and counters.frames_read == 1
    finally:
        gated.gate.set()
        worker.close()


def test_a_reader_that_never_answers_is_given_up_and_its_slot_freed_once_it_does() -> None:
    gated = GatedReader(_camera_reader())
    worker = BoardReadWorker(gated)
    clock, _, counters, poller = _still_board_poller(worker)
    faults: list[MatchFault] = []
    poller.faults = faults
    try:
        assert poller.poll(0) is None and gated.entered.wait(GUARD_S)  # the read has started
        give_up = FRAME_TIMEOUT_INTERVALS * INTERVAL_NS // TICK_NS + 2
        for tick in range(1, give_up):
            clock.sleep_until(tick * TICK_NS)
            assert poller.poll(clock.now_ns()) is None
        assert not poller.reading and counters.read_failures == 1
        assert [f.kind for f in faults] == ["board_reader"] and "did not answer" in faults[0].detail
        assert worker.state is ReadsState.STUCK  # no second read is queued behind the stuck one
        gated.gate.set()
        for _ in range(10_000):
            if worker.state is ReadsState.IDLE:
                break
            threading.Event().wait(0.001)
        assert worker.state is ReadsState.IDLE
        clock.advance(INTERVAL_NS)
        assert poller.poll(clock.now_ns()) is None  # a fresh request, read by the free worker
    finally:
        gated.gate.set()
        worker.close()


def test_a_simulated_wait_that_times_out_is_an_unreadable_frame_not_a_hang() -> None:
    gated = GatedReader(_camera_reader())
    worker = BoardReadWorker(gated, handover_after_ns=TICK_NS, wait_timeout_s=0.05)
    image = np.zeros((240, 320, 3), np.uint8)
    try:
        ticket = worker.submit(0, image)
        assert ticket is not None and gated.entered.wait(GUARD_S)
        reading = worker.take(TICK_NS, ticket)
        assert reading is not None and reading.problem is not None and "did not answer" in reading.problem
        assert reading.cells == (CellState.UNKNOWN,) * 9
        assert worker.failures == 1 and worker.state is ReadsState.STUCK
        assert worker.submit(TICK_NS, image) is None
    finally:
        gated.gate.set()
        worker.close()


@pytest.mark.parametrize("on_worker", [True, False])
def test_a_reader_that_raises_gives_an_unreadable_frame_a_fault_once_and_goes_on(on_worker: bool) -> None:
    raising = RaisingReader(_camera_reader(), fail_on={2, 3})
    reads = BoardReadWorker(raising, handover_after_ns=TICK_NS) if on_worker else InlineBoardReads(raising)
    clock, _, counters, poller = _still_board_poller(reads)
    faults: list[MatchFault] = []
    poller.faults = faults
    readings = []
    try:
        for tick in range(4 * 25 + 2):
            clock.sleep_until(tick * TICK_NS)
            reading = poller.poll(clock.now_ns())
            if reading is not None:
                readings.append(reading)
    finally:
        if isinstance(reads, BoardReadWorker):
            reads.close()
    assert len(readings) == 5
    problems = [r.problem for r in readings]
    assert problems[0] is None and problems[3] is None and problems[4] is None
    assert problems[1] == problems[2] == "the board reader failed (RuntimeError: lookup map corrupted)"
    assert readings[1].cells == (CellState.UNKNOWN,) * 9 and readings[3].cells[0] is CellState.DRONE
    assert counters.read_failures == 2 and reads.failures == 2
    assert [(f.kind, f.detail) for f in faults] == [("board_reader", problems[1])]  # told once


def test_a_cancelled_read_frees_the_slot_and_its_reading_is_never_handed_over() -> None:
    worker = BoardReadWorker(_camera_reader(), handover_after_ns=TICK_NS)
    image = np.zeros((240, 320, 3), np.uint8)
    try:
        first = worker.submit(0, image)
        assert first is not None
        worker.abandon(first)
        for _ in range(10_000):
            if worker.state is ReadsState.IDLE:
                break
            threading.Event().wait(0.001)
        assert worker.state is ReadsState.IDLE and worker.take(TICK_NS, first) is None
        second = worker.submit(TICK_NS, image)
        assert second is not None and second != first
        assert worker.take(2 * TICK_NS, second) is not None
    finally:
        worker.close()
    assert worker.state is ReadsState.CLOSED and worker.submit(0, image) is None


@pytest.mark.slow
def test_the_simulated_rig_plays_the_same_game_with_the_reads_on_the_worker_or_on_the_tick() -> None:
    texts = []
    for mode in ("worker", "tick", "worker"):
        options = SimOptions(seed=3, games=1, board_reads=mode, human=HumanConfig(think_s=(0.3, 0.8)))
        rig = build_sim_world(options)
        try:
            rig.run()
        finally:
            rig.stop_workers()
        assert rig.session.games_finished == 1
        texts.append((rig.records.text(), rig.telemetry.to_bytes()))  # type: ignore[attr-defined]
    assert texts[0] == texts[1] == texts[2]
