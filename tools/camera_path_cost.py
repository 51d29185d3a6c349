#!/usr/bin/env python3
"""CPU time of the camera path: the board reader on the benchmark's hard frames, and the
simulated camera's rendering and reading inside a seeded demo.

    python tools/camera_path_cost.py reads [--reads 300]   # CPU ms per read, 720p and 1080p
    python tools/camera_path_cost.py demo [--games 3 --seed 1]

`reads` reads the four hard frames `swarmplay bench --only vision` times, one after the other
through one reader, OpenCV held to one thread, and prints the median and the mean CPU time of a
read (the thread's CPU time: the whole cost). `demo` plays `swarmplay demo --games N --seed S`
in this process and prints the process's CPU time, and the CPU time spent in the renderer
(`BoardRenderer.render`, on the tick's thread) and in the reader (`BoardReader.read`, on the
board-read worker's thread), with how many frames showed a hand. Comparing two versions of the
code: run each in turn, several times, and compare the medians (a shared machine's load varies).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections import Counter
from typing import Any

import cv2
import numpy as np


def _reads(count: int) -> dict[str, dict[str, float]]:
    from swarmplay_rt.bench.vision import SEED
    from swarmplay_rt.vision.camera_model import overhead_camera
    from swarmplay_rt.vision.dataset import random_scene
    from swarmplay_rt.vision.reader import BoardReader
    from swarmplay_rt.vision.render import render_board

    cv2.setNumThreads(1)
    out = {}
    for size in ((1280, 720), (1920, 1080)):
        rng = np.random.default_rng([SEED, size[0]])  # the frames of `swarmplay bench --only vision`
        cam = overhead_camera(size, tilt_x_rad=0.08, yaw_rad=0.05, dist=(-0.08, 0.0, 0.0, 0.0, 0.0))
        frames = [render_board(random_scene(rng, "hard"), cam, rng, "hard") for _ in range(4)]
        reader = BoardReader(cam)
        reader.read(frames[0])  # the remap tables are built once per frame size
        cpu = []
        for i in range(count):
            c0 = time.thread_time_ns()
            reader.read(frames[i % len(frames)])
            cpu.append(time.thread_time_ns() - c0)
        out[f"{size[0]}x{size[1]}"] = {
            "cpu_median_ms": round(statistics.median(cpu) / 1e6, 3),
            "cpu_mean_ms": round(statistics.mean(cpu) / 1e6, 3),
        }
    return out


def _timed(cls: type, name: str, spent: Counter[str], calls: Counter[str], hands: Counter[str]) -> None:
    """Wrap cls.name so the calling thread's CPU time in it is added up (and, for a reading
    returned, whether it shows a hand)."""
    inner = getattr(cls, name)

    def timed(self: object, *args: Any, **kwargs: Any) -> Any:
        c0 = time.thread_time_ns()
        try:
            out = inner(self, *args, **kwargs)
        finally:
            spent[name] += time.thread_time_ns() - c0
            calls[name] += 1
        if hasattr(out, "hand_over_board"):
            hands["hand" if out.hand_over_board else "no_hand"] += 1
        return out

    setattr(cls, name, timed)


def _demo(games: int, seed: int) -> dict[str, Any]:
    from swarmplay_rt.cli import main
    from swarmplay_rt.vision.reader import BoardReader
    from swarmplay_rt.vision.render import BoardRenderer

    spent: Counter[str] = Counter()
    calls: Counter[str] = Counter()
    hands: Counter[str] = Counter()
    _timed(BoardRenderer, "render", spent, calls, hands)
    _timed(BoardReader, "read", spent, calls, hands)
    c0 = time.process_time()
    main(["demo", "--games", str(games), "--seed", str(seed)])  # its summary first, then ours
    return {
        "process_cpu_s": round(time.process_time() - c0, 3),
        "render_cpu_s": round(spent["render"] / 1e9, 3),
        "frames_rendered": calls["render"],
        "read_cpu_s": round(spent["read"] / 1e9, 3),
        "frames_read": calls["read"],
        "frames_with_a_hand": hands["hand"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("what", choices=("reads", "demo"))
    parser.add_argument("--reads", type=int, default=300)
    parser.add_argument("--games", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    result = _reads(args.reads) if args.what == "reads" else _demo(args.games, args.seed)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
