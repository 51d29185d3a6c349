"""Benchmark: the 100 Hz loop's wall-clock lateness beside the real adapters' threads.

Three conditions, run interleaved in one process (bare, adapters, adapters + board, then again),
so a busy host weighs on all of them alike:

- bare: the loop with an empty stage, nothing else running.
- adapters: the loop's inputs and radio stages on the real adapters: `CflibRadio` (real cflib, one
  `Crazyflie` and one sender thread per drone, streaming FLY setpoints at 100 Hz over cflib's
  links to the in-process firmware stand-in of `adapters/crtp_loopback.py`, cflib's own incoming,
  parameter and ping threads behind it) and `MotionCaptureMocap` on the motioncapture package's
  "mock" system (its own thread, poses of five bodies at about 100 Hz).
- adapters + board: as adapters, and at every turn boundary (every 250 ms, the match's camera
  interval) a 1280x720 board image is read by `BoardReader` on the product's board-read worker
  (`adapters/board_worker.py`, as the real rig runs it); the tick only hands the frame over and
  picks the reading up, never waits for it.
- adapters + board, short switch interval: the same with the interpreter's switch interval at
  0.5 ms instead of 5 ms, so a thread running Python gives the GIL up sooner to the waking tick.
- adapters + board in the tick: the same read done in the tick itself, as the match does it at
  a turn boundary (`Match._poll_camera`): one tick carries the whole read.

Beside the lateness: the CPU time the other threads used (the process's CPU time minus the tick
thread's), as a share of one core; CPU time, unlike wall time, hardly depends on the host's load.

Lateness = tick start minus its absolute deadline (the loop's own meter); overruns and skipped
ticks from the loop's counters. The garbage collector is frozen as in flight.
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmplay_rt.adapters.board_worker import BoardReadWorker
from swarmplay_rt.ports import SetpointBatch, SetpointMode
from swarmplay_rt.rt.clock import WallClock
from swarmplay_rt.rt.gc_policy import freeze_after_startup, restore
from swarmplay_rt.rt.loop import Stage, Tick, TickLoop
from swarmplay_rt.rt.stats import nearest_rank
from swarmplay_rt.units import NS_PER_MS

TITLE = "Tick loop beside the real adapters' threads"

N_DRONES = 5
CONDITIONS = ("bare", "adapters", "adapters_board", "adapters_board_short_switch", "adapters_board_in_tick")
LABELS = {
    "bare": "bare loop",
    "adapters": "cflib radio (5 drones, 100 Hz) + motioncapture mock",
    "adapters_board": "the same + a board read on a worker thread every 250 ms",
    "adapters_board_short_switch": "the same, the interpreter's switch interval 0.5 ms",
    "adapters_board_in_tick": "the same, the board read in the tick (as the match does)",
}
# CPython hands the GIL to a waiting thread after at most this long (sys.setswitchinterval): a
# thread running Python can hold the tick thread's wake-up back by up to the interval (5 ms by
# default). The short-switch condition measures the loop with a tenth of it.
SHORT_SWITCH_INTERVAL_S = 0.0005
BOARD_EVERY_TICKS = 25  # 250 ms: the match's camera interval at turn boundaries
READY_TIMEOUT_S = 20.0  # anti-hang bound for the connections (cflib's set-up is tens of ms here)
# The mock sleeps a whole period per frame on top of its own work: ask for more than 100 Hz
# (as adapters/hardware.py does for a dry run).
MOCK_FREQUENCY_HZ = 125


@dataclass
class _Series:
    lateness_ns: list[np.ndarray] = field(default_factory=list)
    ticks: int = 0
    overruns: int = 0
    skipped: int = 0
    board_reads: int = 0
    board_read_ms: list[float] = field(default_factory=list)
    wall_s: float = 0.0
    other_threads_cpu_s: float = 0.0
    setpoints_sent: int = 0  # by the radio adapter, over all drones (its own counters)
    mocap_frames: int = 0  # delivered by the motioncapture mock to the adapter


class _TimedRead:
    """The board reader's `read`, timed on the thread that runs it."""

    def __init__(self, read: Callable[[np.ndarray], Any]) -> None:
        self._read = read
        self.read_ms: list[float] = []

    def read(self, image: np.ndarray) -> Any:
        t0 = time.perf_counter_ns()
        try:
            return self._read(image)
        finally:
            self.read_ms.append((time.perf_counter_ns() - t0) / NS_PER_MS)


def _board_image() -> tuple[np.ndarray, Callable[[np.ndarray], Any]]:
    """A hard 1280x720 board image and its reader (lookup maps built by one read)."""
    from swarmplay_rt.vision.dataset import make_sample
    from swarmplay_rt.vision.reader import BoardReader

    sample = make_sample(np.random.default_rng(7), "hard", (1280, 720))
    reader = BoardReader(sample.camera)
    reader.read(sample.image)
    return sample.image, reader.read


def _fly_batch() -> SetpointBatch:
    batch = SetpointBatch.zeros(N_DRONES)
    batch.mode[:] = int(SetpointMode.FLY)
    batch.thrust[:] = 38_000  # near hover (held on the bench: the stand-in firmware has no motors)
    batch.roll_deg[:] = 0.5
    batch.pitch_deg[:] = -0.5
    return batch


def _run_block(
    condition: str, ticks: int, series: _Series, board: tuple[np.ndarray, Any], toc_cache_dir: str
) -> None:
    from swarmplay_rt.adapters.cflib_radio import CflibRadio
    from swarmplay_rt.adapters.mocap_motioncapture import MotionCaptureMocap, mock_rigid_bodies

    clock = WallClock()
    closers: list[Callable[[], None]] = []
    stages: list[Stage]
    try:
        if condition == "bare":
            stages = [("idle", lambda tick: None)]
        else:
            uris = [f"fake://bench{i + 1}" for i in range(N_DRONES)]
            # A TOC cache as on the rig (calib/drones.toml toc_cache_dir): reconnects read it.
            radio = CflibRadio(uris, clock, send_rate_hz=100.0, toc_cache_dir=toc_cache_dir)
            closers.append(radio.close)
            names = [f"cf{i + 1}" for i in range(N_DRONES)]
            bodies = mock_rigid_bodies({name: (0.3 * i, 0.0, 0.02) for i, name in enumerate(names)})
            mocap = MotionCaptureMocap(
                names,
                clock,
                kind="mock",
                options={"rigid_bodies": bodies, "frequency": str(MOCK_FREQUENCY_HZ)},
            )
            closers.append(mocap.close)
            end = time.monotonic() + READY_TIMEOUT_S
            while not (all(radio.is_ready(i) for i in range(N_DRONES)) and mocap.latest() is not None):
                if time.monotonic() > end:
                    raise RuntimeError("the benchmark's radio links or mocap did not come up")
                time.sleep(0.01)
            setpoints = _fly_batch()
            seen: dict[str, Any] = {}

            def inputs(tick: Tick) -> None:
                seen["frame"] = mocap.latest()
                seen["link"] = radio.link_status()

            def radio_stage(tick: Tick) -> None:
                radio.submit(tick.start_ns, setpoints)

            stages = [("inputs", inputs), ("radio", radio_stage)]
            image, read = board
            if condition in ("adapters_board", "adapters_board_short_switch"):
                # The product's worker as the real rig runs it: picked up when done, never waited for.
                timed = _TimedRead(read)
                worker = BoardReadWorker(timed)
                closers.append(worker.close)
                ticket: list[int | None] = [None]

                def board_stage(tick: Tick) -> None:
                    if ticket[0] is not None:
                        reading = worker.take(tick.start_ns, ticket[0])
                        if reading is not None:
                            seen["reading"], ticket[0] = reading, None
                    if tick.index % BOARD_EVERY_TICKS == 0 and ticket[0] is None:
                        ticket[0] = worker.submit(tick.start_ns, image)

                stages.append(("board", board_stage))
            elif condition == "adapters_board_in_tick":

                def board_in_tick(tick: Tick) -> None:
                    if tick.index % BOARD_EVERY_TICKS == 0:
                        t0 = time.perf_counter_ns()
                        seen["reading"] = read(image)
                        series.board_read_ms.append((time.perf_counter_ns() - t0) / NS_PER_MS)
                        series.board_reads += 1

                stages.append(("board", board_in_tick))
        loop = TickLoop(clock, stages)
        switch_interval_s = sys.getswitchinterval()
        if condition == "adapters_board_short_switch":
            sys.setswitchinterval(SHORT_SWITCH_INTERVAL_S)
            closers.append(lambda: sys.setswitchinterval(switch_interval_s))
        freeze_after_startup()
        wall0, process0, thread0 = time.perf_counter(), time.process_time(), time.thread_time()
        try:
            stats = loop.run(max_ticks=ticks)
        finally:
            restore()
        series.wall_s += time.perf_counter() - wall0
        series.other_threads_cpu_s += (time.process_time() - process0) - (time.thread_time() - thread0)
        series.lateness_ns.append(stats.lateness_series())
        series.ticks += stats.ticks
        series.overruns += stats.overruns
        series.skipped += stats.skipped_ticks
        if condition != "bare":
            series.setpoints_sent += sum(s.setpoints_sent for s in radio.stats())
            series.mocap_frames += mocap.stats().frames
        if condition in ("adapters_board", "adapters_board_short_switch"):
            series.board_reads += worker.reads
            series.board_read_ms += timed.read_ms
    finally:
        for close in reversed(closers):
            close()


def run(quick: bool) -> dict[str, Any]:
    from swarmplay_rt.adapters.crtp_loopback import fake_crazyflies

    block_ticks = 300 if quick else 1000
    rounds = 1 if quick else 3
    board = _board_image()
    series = {name: _Series() for name in CONDITIONS}
    uris = [f"fake://bench{i + 1}" for i in range(N_DRONES)]
    with fake_crazyflies(uris), tempfile.TemporaryDirectory(prefix="swarmplay-toc-") as toc_cache_dir:
        for _ in range(rounds):
            for name in CONDITIONS:
                _run_block(name, block_ticks, series[name], board, toc_cache_dir)
    rows = []
    for name in CONDITIONS:
        s = series[name]
        lateness = np.concatenate(s.lateness_ns) if s.lateness_ns else np.zeros(0, dtype=np.int64)
        rows.append(
            {
                "condition": name,
                "ticks": s.ticks,
                "lateness_p50_us": nearest_rank(lateness, 50) / 1e3,
                "lateness_p99_us": nearest_rank(lateness, 99) / 1e3,
                "lateness_max_us": float(lateness.max()) / 1e3 if lateness.size else 0.0,
                "overruns": s.overruns,
                "skipped_ticks": s.skipped,
                "board_reads": s.board_reads,
                "board_read_ms_p50": float(np.median(s.board_read_ms)) if s.board_read_ms else None,
                "other_threads_cpu_percent": 100.0 * s.other_threads_cpu_s / s.wall_s if s.wall_s else 0.0,
                "setpoints_sent": s.setpoints_sent,
                "mocap_frames": s.mocap_frames,
            }
        )
    return {
        "drones": N_DRONES,
        "rounds": rounds,
        "block_ticks": block_ticks,
        "switch_interval_ms": sys.getswitchinterval() * 1e3,
        "rows": rows,
    }


def markdown(result: dict[str, Any]) -> str:
    lines = [
        f"{result['rounds']} round(s) of {result['block_ticks']} ticks per condition at 100 Hz on the wall",
        "clock, the conditions interleaved in one run; garbage collector frozen. Lateness = tick start",
        "minus its absolute deadline. The adapters are the real ones: cflib's Crazyflie over a",
        f"link to an in-process firmware stand-in for {result['drones']} drones (setpoints at 100 Hz)",
        "and the motioncapture package's mock system.",
        "",
        "| condition | ticks | lateness p50 | lateness p99 | lateness max | overruns | skipped ticks "
        "| other threads' CPU |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in result["rows"]:
        lines.append(
            f"| {LABELS[row['condition']]} | {row['ticks']} | {row['lateness_p50_us']:.1f} us | "
            f"{row['lateness_p99_us']:.1f} us | {row['lateness_max_us']:.1f} us | {row['overruns']} | "
            f"{row['skipped_ticks']} | {row['other_threads_cpu_percent']:.1f}% |"
        )
    rows = {r["condition"]: r for r in result["rows"]}
    worker, in_tick = rows["adapters_board"], rows["adapters_board_in_tick"]
    if worker["board_read_ms_p50"] is not None and in_tick["board_read_ms_p50"] is not None:
        lines += [
            "",
            f"Board reads: {worker['board_reads']} on the worker thread (median "
            f"{worker['board_read_ms_p50']:.1f} ms each), {in_tick['board_reads']} in the tick (median "
            f"{in_tick['board_read_ms_p50']:.1f} ms); the interpreter's switch interval was "
            f"{result['switch_interval_ms']:g} ms.",
        ]
    return "\n".join(lines)
